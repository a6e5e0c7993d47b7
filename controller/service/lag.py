"""The servo lag, measured: the delay that best explains the measured positions by the commands sent.

The state estimate (:mod:`.estimator`) compares each measurement with the command sent ``lag``
seconds before it arrived. ``lag`` is 3 ms against ``wary sim`` on one computer; against a real
dVRK it is the servo's response plus the network both ways, which a user cannot easily measure.
A wrong lag shows as an innovation of about ``speed * lag error`` while the arm moves (at 5 cm/s
a 60 ms error is 3 mm, most of the 5 mm tracking-error budget).

:func:`fit_lag` tries every candidate delay on a window of recent measurements: the commands
are held between ticks (as :meth:`StateEstimator.command_at <.estimator.StateEstimator.command_at>`
holds them), and a constant offset (a real arm's steady-state servo error) is removed before the
residual is measured, since no delay can explain it. :class:`LagTracker` re-fits every few
measurements during a motion and keeps a fit only when it is trustworthy:

* the commands travelled far enough over the window (at rest every delay explains the data);
* the lag is well determined (standard error ``sigma`` at most ``max_sigma``): the velocity changed
  over the window, since along a straight line at constant speed a delay and an offset look alike;
* the residual is small: a pure delay explains the motion. An arm that is held back or blocked
  does not follow any delayed copy of the commands, so its residual is large and the fit is
  refused; a blocked arm stays a tracking error and never becomes a "long lag";
* the best delay is inside the candidates, more than a tick from their upper end (``max_lag`` was
  too short: the real lag is longer).

Resolution: commands are held for a tick, so a fit is good to about one tick (2 ms) plus ``sigma``.

The estimate is the median of the last few accepted fits (one odd window cannot move it).
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from numba import njit


@dataclass(frozen=True)
class LagFit:
    """One fit: ``lag`` s, ``rms`` m (residual after the mean offset), ``travel`` m of the commands
    over the window, ``sigma`` s (the lag's standard error: ``rms / (spread sqrt(samples))``, with
    ``spread`` the RMS deviation of the commands' velocity from its mean over the window), and
    ``samples`` measurements used."""

    lag: float
    rms: float
    travel: float
    sigma: float
    samples: int


@njit(cache=True, nogil=True)
def delay_residuals(cmd_t, cmd_x, arr_t, meas_x, cand, ms, covered):
    """Per candidate delay, the mean squared offset-free residual of the measurements against the held commands.

    Parameters
    ----------
    cmd_t: (n,) s increasing, cmd_x: (n, d) m: the commands. arr_t: (m,) s, meas_x: (m, d) m: the
    measurements. cand: (k,) s, the delays. ms: (k,) m^2 output. covered: (k,) bool output, False
    where a measurement would show a command older than the oldest.
    """
    m, d = meas_x.shape
    n = cmd_t.shape[0]
    r = np.empty(m)
    idx = np.empty(m, np.int64)
    for c in range(cand.shape[0]):
        ok = True
        for i in range(m):  # the last command sent at or before arr_t[i] - cand[c] (a bisection; -1: none)
            q = arr_t[i] - cand[c]
            lo, hi = 0, n
            while lo < hi:
                mid = (lo + hi) // 2
                if cmd_t[mid] <= q:
                    lo = mid + 1
                else:
                    hi = mid
            idx[i] = lo - 1
            if lo == 0:
                ok = False
        covered[c] = ok
        total = 0.0
        for j in range(d):
            mean = 0.0
            for i in range(m):
                r[i] = meas_x[i, j] - cmd_x[max(idx[i], 0), j]
                mean += r[i]
            mean /= m
            for i in range(m):
                total += (r[i] - mean) ** 2
        ms[c] = total / m


class _Ring:
    """The last ``capacity`` (time s, position (d,) m) pairs, in arrays (no per-fit conversion)."""

    def __init__(self, capacity: int):
        self.capacity = capacity
        self.t = np.empty(capacity)
        self.x: np.ndarray | None = None
        self.size = 0
        self._next = 0

    def clear(self) -> None:
        self.size = self._next = 0

    def __len__(self) -> int:
        return self.size

    def append(self, t: float, x: np.ndarray) -> None:
        if self.x is None or self.x.shape[1] != x.shape[0]:
            self.x = np.empty((self.capacity, x.shape[0]))
            self.size = self._next = 0
        self.t[self._next] = t
        self.x[self._next] = x
        self._next = (self._next + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def ordered(self) -> tuple[np.ndarray, np.ndarray]:
        """(times (n,), positions (n, d)), oldest first (copies)."""
        if self.size < self.capacity:
            return self.t[: self.size].copy(), self.x[: self.size].copy()
        k = self._next
        return np.concatenate([self.t[k:], self.t[:k]]), np.concatenate([self.x[k:], self.x[:k]])


def fit_lag(cmd_t: np.ndarray, cmd_x: np.ndarray, arr_t: np.ndarray, meas_x: np.ndarray,
            candidates: np.ndarray) -> LagFit | None:
    """The candidate delay with the smallest offset-free residual, or None if none covers the window.

    Parameters
    ----------
    cmd_t: (n,) s, increasing: when each command was sent. cmd_x: (n, d) m, the commands.
    arr_t: (m,) s: when each measurement arrived. meas_x: (m, d) m, the measurements.
    candidates: (k,) s >= 0, the delays to try.
    """
    cmd_t = np.asarray(cmd_t, float)
    cmd_x = np.asarray(cmd_x, float)
    arr_t = np.asarray(arr_t, float)
    meas_x = np.asarray(meas_x, float)
    cand = np.asarray(candidates, float)
    ms = np.empty(len(cand))
    covered = np.empty(len(cand), np.bool_)
    delay_residuals(cmd_t, np.ascontiguousarray(cmd_x), arr_t, np.ascontiguousarray(meas_x), cand, ms, covered)
    if not covered.any():  # a delay reaching before the oldest command cannot be judged
        return None
    ms[~covered] = np.inf
    # held commands make the cost flat over a tick: take the middle of the candidates that tie
    ties = np.flatnonzero(ms <= ms.min() * (1 + 1e-9) + 1e-18)
    best = int(ties[len(ties) // 2])
    lo, hi = np.searchsorted(cmd_t, [arr_t[0] - cand[best], arr_t[-1] - cand[best]], side="right") - 1
    lo = max(int(lo), 0)
    seg, seg_t = cmd_x[lo:hi + 1], cmd_t[lo:hi + 1]
    rms = float(np.sqrt(ms[best]))
    if len(seg) < 3:
        return LagFit(float(cand[best]), rms, 0.0, np.inf, len(arr_t))
    step = np.diff(seg, axis=0)
    travel = float(np.sum(np.linalg.norm(step, axis=1)))
    # along a straight line at constant speed a delay is an offset: only a change of velocity over
    # the window tells the lag (d residual / d lag = the velocity minus its mean)
    v = step / np.maximum(np.diff(seg_t), 1e-9)[:, None]
    spread = float(np.sqrt(np.mean(np.sum((v - v.mean(axis=0)) ** 2, axis=1))))
    sigma = rms / (spread * np.sqrt(len(arr_t))) if spread > 0 else np.inf
    return LagFit(float(cand[best]), rms, travel, float(sigma), len(arr_t))


class LagTracker:
    """Recent commands and measurements of one stream, re-fitted every ``every`` measurements.

    Parameters
    ----------
    max_lag: s, the longest delay tried. step: s between candidates (half a tick: held commands
        make a fit good to about a tick; a fit of 100 measurements at 101 candidates is one compiled pass).
    window: measurements per fit. every: measurements between fits.
    min_travel: m the commands must travel over a window. max_rms: m, the largest residual accepted.
    max_sigma: s, the largest standard error accepted. tick: s, the command period.
    keep: accepted fits the median is taken over.
    """

    def __init__(self, max_lag: float = 0.1, step: float = 0.001, window: int = 100, every: int = 25,
                 min_travel: float = 0.002, max_rms: float = 0.0003, max_sigma: float = 0.001,
                 tick: float = 0.002, keep: int = 5):
        if not (max_lag > 0 and 0 < step <= max_lag and window >= 10 and every >= 1 and keep >= 1):
            raise ValueError(f"LagTracker: expected max_lag > 0, 0 < step <= max_lag, window >= 10, every >= 1, "
                             f"keep >= 1; got {max_lag}, {step}, {window}, {every}, {keep}")
        self.candidates = np.arange(0.0, max_lag + 0.5 * step, step)
        self.window, self.every = window, every
        self.min_travel, self.max_rms, self.max_sigma, self.tick = min_travel, max_rms, max_sigma, tick
        # enough commands to cover a window of measurements up to 3 ticks apart, plus max_lag
        self._cmd = _Ring(3 * window + int(np.ceil(max_lag / tick)) + 16)
        self._meas = _Ring(window)
        self._accepted: deque[float] = deque(maxlen=keep)
        self._since = 0
        self.last: LagFit | None = None
        self.last_verdict = ""
        self.fits = 0
        self.accepted = 0

    @property
    def estimate(self) -> float | None:
        """s: the median of the last accepted fits (None before the first)."""
        return float(np.median(self._accepted)) if self._accepted else None

    def reset(self, position: np.ndarray, t: float) -> None:
        """A new stream from rest at ``position`` (d,) m at ``t`` s: the arm has shown it for a while."""
        self._cmd.clear()
        self._meas.clear()
        self._since = 0
        self._cmd.append(t - 10.0 * self.candidates[-1] - 1.0, np.asarray(position, float))

    def command(self, t: float, x: np.ndarray) -> None:
        """Remember the command (d,) m sent at ``t`` s (increasing)."""
        self._cmd.append(float(t), np.asarray(x, float))

    def measured(self, arrival: float, x: np.ndarray) -> LagFit | None:
        """Take a measurement (d,) m that arrived at ``arrival`` s; returns the fit if one was accepted now."""
        self._meas.append(float(arrival), np.asarray(x, float))
        self._since += 1
        if len(self._meas) < self.window or self._since < self.every:
            return None
        self._since = 0
        cmd_t, cmd_x = self._cmd.ordered()
        arr_t, meas_x = self._meas.ordered()
        fit = fit_lag(cmd_t, cmd_x, arr_t, meas_x, self.candidates)
        self.fits += 1
        self.last = fit
        if fit is None:
            self.last_verdict = "commands do not cover the window"
        elif fit.travel < self.min_travel:
            self.last_verdict = f"too little motion ({1000 * fit.travel:.1f} mm)"
        elif fit.rms > self.max_rms:
            self.last_verdict = f"not a delay (residual {1000 * fit.rms:.2f} mm)"
        elif fit.lag >= self.candidates[-1] - self.tick:
            self.last_verdict = "at the longest delay tried"
        elif fit.sigma > self.max_sigma:
            self.last_verdict = f"ill-determined (standard error {1000 * fit.sigma:.1f} ms)"
        else:
            self.last_verdict = "accepted"
            self.accepted += 1
            self._accepted.append(fit.lag)
            return fit
        return None

    def summary(self) -> dict:
        """Plain JSON: the estimate, the last fit and its verdict, counts (times ms, distances mm)."""
        f = self.last
        est = self.estimate
        last = None
        if f is not None:
            last = {"lag_ms": round(1000 * f.lag, 2), "rms_mm": round(1000 * f.rms, 4),
                    "travel_mm": round(1000 * f.travel, 2),
                    "sigma_ms": round(1000 * f.sigma, 3) if np.isfinite(f.sigma) else None,
                    "verdict": self.last_verdict}
        return {"estimate_ms": None if est is None else round(1000 * est, 2), "last_fit": last,
                "fits": self.fits, "accepted": self.accepted}
