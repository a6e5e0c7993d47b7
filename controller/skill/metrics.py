"""Distances between paths: arc-length RMS, dynamic time warping, discrete Fréchet (pure numpy).

DTW and Fréchet fill their dynamic-programming tables one anti-diagonal at a time: every cell of
an anti-diagonal depends only on the two previous ones, so each diagonal is one vectorised step.
"""

from __future__ import annotations

import numpy as np
from wary.controller.base.checks import check_array
from wary.controller.base.errors import ArrayCheckError


def _path(name: str, x: object) -> np.ndarray:
    arr = check_array(name, x, (None, None))
    if arr.shape[0] < 1:
        raise ArrayCheckError(f"{name}: expected at least one point")
    return arr


def _pair(a: object, b: object) -> tuple[np.ndarray, np.ndarray]:
    a = _path("a", a)
    b = _path("b", b)
    if a.shape[1] != b.shape[1]:
        raise ArrayCheckError(
            f"a, b: expected the same dimension, got {a.shape[1]} and {b.shape[1]}"
        )
    return a, b


def arc_length_resample(x: np.ndarray, m: int) -> np.ndarray:
    """Resample a polyline at ``m`` points equally spaced along its length.

    Parameters
    ----------
    x: (n, d) points, m.  m: number of output points (>= 2, or 1 for the start only).

    Returns (m, d); the first and last points are x[0] and x[-1]. A path of zero length
    gives m copies of its first point.
    """
    x = _path("x", x)
    if m < 1:
        raise ArrayCheckError(f"m: expected >= 1, got {m}")
    seg = np.linalg.norm(np.diff(x, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0.0:
        return np.repeat(x[:1], m, axis=0)
    keep = np.concatenate([[True], seg > 0.0])
    s, pts = s[keep], x[keep]
    q = np.linspace(0.0, s[-1], m)
    return np.stack([np.interp(q, s, pts[:, j]) for j in range(x.shape[1])], axis=1)


def rms_distance(a: np.ndarray, b: np.ndarray, m: int | None = None) -> float:
    """RMS of the point-to-point distance after resampling both paths by arc length.

    Parameters
    ----------
    a: (n, d), b: (p, d) paths, m.  m: common point count (default max(n, p, 2)).
    """
    a, b = _pair(a, b)
    m = max(a.shape[0], b.shape[0], 2) if m is None else m
    ra = arc_length_resample(a, m)
    rb = arc_length_resample(b, m)
    return float(np.sqrt(np.mean(np.sum((ra - rb) ** 2, axis=1))))


def _antidiagonal_dp(a: np.ndarray, b: np.ndarray, combine: str) -> float:
    """D[i, j] = cost(i, j) (+ or max) min(D[i-1, j], D[i, j-1], D[i-1, j-1]); return D[-1, -1]."""
    n, p = a.shape[0], b.shape[0]
    inf = np.inf
    # diagonal k holds D[i, k - i]; stored at index i + 1 so that index 0 is the "i = -1" border
    prev2 = np.full(n + 1, inf)
    prev = np.full(n + 1, inf)
    for k in range(n + p - 1):
        lo, hi = max(0, k - p + 1), min(k, n - 1)
        i = np.arange(lo, hi + 1)
        cost = np.linalg.norm(a[i] - b[k - i], axis=1)
        cur = np.full(n + 1, inf)
        if k == 0:
            best = np.zeros(1)
        else:
            # (i-1, j) and (i, j-1) lie on diagonal k-1, (i-1, j-1) on k-2
            best = np.minimum(np.minimum(prev[i], prev[i + 1]), prev2[i])
        cur[i + 1] = cost + best if combine == "sum" else np.maximum(cost, best)
        prev2, prev = prev, cur
    return float(prev[n])


def dtw_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Dynamic-time-warping distance: least sum of Euclidean point distances over a warping path.

    Parameters
    ----------
    a: (n, d), b: (p, d) point sequences, m.  Returns the accumulated cost, m (not normalised:
    divide by a sample count to compare sequences of different lengths).
    """
    a, b = _pair(a, b)
    return _antidiagonal_dp(a, b, "sum")


def discrete_frechet(a: np.ndarray, b: np.ndarray) -> float:
    """Discrete Fréchet distance (Eiter & Mannila) between two polylines' vertex sequences.

    Parameters
    ----------
    a: (n, d), b: (p, d) point sequences, m.  Returns m.
    """
    a, b = _pair(a, b)
    return _antidiagonal_dp(a, b, "max")
