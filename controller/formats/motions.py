"""A recording of the tool cut into motions between rests (pure numpy: no I/O).

A teaching session is one long recording: the person moves the tool from P_I to P_G, holds it,
brings it back, holds it, and does it again. :func:`find_motions` cuts it:

1. **Speed.** At each sample the displacement over a centred window (``speed_window``, 0.1 s)
   divided by the window: a robust speed that 500 Hz sensor noise does not inflate.
2. **Rests.** Runs of samples slower than ``rest_speed`` lasting at least ``rest_time``. The
   recording's first and last samples bound motions too, so a recording of one demonstration
   that starts and stops with the motion is one motion.
3. **Motions.** From the last sample of one rest to the first sample of the next.
4. **Verdicts**, in order: a motion whose path length (on the path averaged over 20 ms) is below
   ``min_length`` is ``short`` (dropped); one that ends within ``return_radius`` of where the
   previous *kept* motion started is a ``return`` (the tool brought back for the next
   demonstration; skipped unless ``keep_returns``); the others are ``kept``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from wary.controller.base.checks import check_array
from wary.controller.formats.motion_options import MotionOptions

KEPT, SHORT, RETURN = "kept", "short", "return"
SMOOTHING = 0.02  # s: the path length is measured on the path averaged over this long


@dataclass(frozen=True)
class Motion:
    """One motion of a recording.

    Parameters
    ----------
    first, last: indices of its first and last samples (inclusive).
    start, end: their times, s.
    length: path length, m (of the path averaged over :data:`SMOOTHING`).
    verdict: ``kept``, ``short`` or ``return``.
    """

    first: int
    last: int
    start: float
    end: float
    length: float
    verdict: str

    @property
    def duration(self) -> float:
        return self.end - self.start


def speeds(t: np.ndarray, x: np.ndarray, window: float) -> np.ndarray:
    """Speed (n,) m/s: displacement over a centred window of ``window`` s (shorter at the ends).

    Parameters
    ----------
    t: (n,) strictly increasing times, s.  x: (n, d) positions, m.
    """
    lo = np.clip(t - window / 2, t[0], t[-1])
    hi = np.clip(t + window / 2, t[0], t[-1])
    a = np.column_stack([np.interp(lo, t, x[:, k]) for k in range(x.shape[1])])
    b = np.column_stack([np.interp(hi, t, x[:, k]) for k in range(x.shape[1])])
    span = np.maximum(hi - lo, 1e-9)
    return np.linalg.norm(b - a, axis=1) / span


def rests(t: np.ndarray, slow: np.ndarray, rest_time: float) -> list[tuple[int, int]]:
    """The runs ``(first, last)`` (inclusive indices) of ``slow`` samples lasting at least ``rest_time`` s."""
    out = []
    n = len(t)
    i = 0
    while i < n:
        if not slow[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and slow[j + 1]:
            j += 1
        if t[j] - t[i] >= rest_time:
            out.append((i, j))
        i = j + 1
    return out


def path_length(t: np.ndarray, x: np.ndarray) -> float:
    """Length (m) of the path (n, d) averaged over :data:`SMOOTHING` s, sampled every half of that."""
    if len(t) < 2:
        return 0.0
    grid = np.arange(t[0], t[-1] + 1e-12, SMOOTHING / 2)
    if grid[-1] < t[-1]:
        grid = np.append(grid, t[-1])
    # a moving average as the mean of the linear interpolant over each window
    offsets = np.linspace(-SMOOTHING / 2, SMOOTHING / 2, 5)
    pts = np.zeros((len(grid), x.shape[1]))
    for o in offsets:
        tt = np.clip(grid + o, t[0], t[-1])
        pts += np.column_stack([np.interp(tt, t, x[:, k]) for k in range(x.shape[1])])
    pts /= len(offsets)
    return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())


def find_motions(t: np.ndarray, x: np.ndarray, options: MotionOptions | None = None) -> list[Motion]:
    """The motions of a recording, each with its verdict (see the module docstring).

    Parameters
    ----------
    t: (n,) strictly increasing times, s (n >= 2).  x: (n, d) tool positions, m.
    options: the segmentation's parameters (defaults: :class:`MotionOptions`).
    """
    opt = options or MotionOptions()
    t = check_array("t", t, (None,))
    x = check_array("x", x, (len(t), None))
    if len(t) < 2:
        return []
    slow = speeds(t, x, opt.speed_window) < opt.rest_speed
    found = rests(t, slow, opt.rest_time)
    # motion bounds: the recording's ends, and each rest's two ends
    bounds: list[tuple[int, int]] = []
    cursor = 0  # where the next motion starts
    for a, b in found:
        if a > cursor:
            bounds.append((cursor, a))
        cursor = b
    if cursor < len(t) - 1:
        bounds.append((cursor, len(t) - 1))
    motions: list[Motion] = []
    previous_start: np.ndarray | None = None
    for first, last in bounds:
        length = path_length(t[first:last + 1], x[first:last + 1])
        if length < opt.min_length:
            verdict = SHORT
        elif (previous_start is not None and not opt.keep_returns
              and float(np.linalg.norm(x[last] - previous_start)) <= opt.return_radius):
            verdict = RETURN
        else:
            verdict = KEPT
            previous_start = x[first]
        motions.append(Motion(first, last, float(t[first]), float(t[last]), length, verdict))
    return motions
