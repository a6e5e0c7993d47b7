"""``check_*`` helpers: validate arrays at module boundaries, with errors that say expected vs got."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from wary.controller.base.errors import ArrayCheckError


def check_array(
    name: str,
    value: object,
    shape: Sequence[int | None] | None = None,
    *,
    finite: bool = True,
    dtype: type = np.float64,
) -> np.ndarray:
    """Return ``value`` as a contiguous array of ``dtype``, checking its shape and finiteness.

    Parameters
    ----------
    name: the argument's name, used in the error message.
    value: anything ``np.asarray`` accepts.
    shape: expected shape; ``None`` entries match any length.
    finite: reject NaN and infinities.
    """
    try:
        arr = np.ascontiguousarray(value, dtype=dtype)
    except (TypeError, ValueError) as exc:
        raise ArrayCheckError(f"{name}: expected an array of {dtype.__name__}, got {value!r}") from exc
    if shape is not None:
        ok = arr.ndim == len(shape) and all(s is None or s == n for s, n in zip(shape, arr.shape, strict=False))
        if not ok:
            want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
            raise ArrayCheckError(f"{name}: expected shape {want}, got {arr.shape}")
    if finite and not np.all(np.isfinite(arr)):
        raise ArrayCheckError(f"{name}: expected finite values, got NaN or infinity")
    return arr


def check_dim(name: str, dim: int) -> int:
    """Check a spatial dimension (2 for planar tasks, 3 for spatial ones)."""
    if dim not in (2, 3):
        raise ArrayCheckError(f"{name}: expected dimension 2 or 3, got {dim}")
    return dim


def check_spd(name: str, value: object, dim: int | None = None) -> np.ndarray:
    """Return a symmetric positive-definite matrix, or raise naming ``name``.

    Parameters
    ----------
    value: (d, d) matrix.
    dim: expected d, or ``None`` for any.
    """
    m = check_array(name, value, (dim, dim))
    if m.shape[0] != m.shape[1]:
        raise ArrayCheckError(f"{name}: expected a square matrix, got {m.shape}")
    if not np.allclose(m, m.T, rtol=1e-9, atol=1e-12 * max(1.0, float(np.abs(m).max()))):
        raise ArrayCheckError(f"{name}: expected a symmetric matrix")
    try:
        np.linalg.cholesky(m)
    except np.linalg.LinAlgError:
        eig = np.linalg.eigvalsh(m)
        raise ArrayCheckError(
            f"{name}: expected a positive-definite matrix, smallest eigenvalue is {eig.min():.3g}"
        ) from None
    return m
