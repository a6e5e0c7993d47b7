"""Reading skill-model dictionaries (``to_dict`` output or hand-edited YAML) with clear errors."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np
from wary.controller.base.errors import InputError


def check_keys(
    d: object, kind: str, required: Iterable[str], optional: Iterable[str] = ()
) -> dict:
    """Check that ``d`` is a ``kind`` mapping with exactly the required (+ optional) keys."""
    if not isinstance(d, dict):
        raise InputError(f"expected a mapping, got {type(d).__name__}", field=kind)
    if d.get("kind") != kind:
        raise InputError(f"expected {kind!r}, got {d.get('kind')!r}", field="kind")
    req = set(required)
    allowed = req | set(optional) | {"kind"}
    missing = sorted(req - d.keys())
    if missing:
        raise InputError(f"missing field(s) {missing}", field=kind)
    unknown = sorted(set(d) - allowed)
    if unknown:
        raise InputError(f"unknown field(s) {unknown}", field=kind)
    return d


def read_array(d: dict, key: str, shape: tuple[int | None, ...]) -> np.ndarray:
    """Return ``d[key]`` as a finite float array of ``shape`` (None = any), else raise."""
    try:
        arr = np.asarray(d[key], dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:  # OverflowError: an int beyond float
        raise InputError(f"expected numbers, got {d[key]!r}", field=key) from exc
    ok = arr.ndim == len(shape) and all(
        s is None or s == n for s, n in zip(shape, arr.shape, strict=True)
    )
    if not ok:
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise InputError(f"expected shape {want}, got {arr.shape}", field=key)
    if not np.all(np.isfinite(arr)):
        raise InputError("expected finite values", field=key)
    return arr


def read_float(d: dict, key: str, *, positive: bool = False) -> float:
    """Return ``d[key]`` as a finite float (optionally > 0), or raise naming the key."""
    value: Any = d[key]
    try:
        f = float(value)
    except (TypeError, ValueError, OverflowError) as exc:  # OverflowError: an int beyond float
        raise InputError(f"expected a number, got {value!r}", field=key) from exc
    if not np.isfinite(f) or (positive and f <= 0.0):
        what = "a finite positive" if positive else "a finite"
        raise InputError(f"expected {what} number, got {value!r}", field=key)
    return f


def read_int(d: dict, key: str, *, minimum: int) -> int:
    """Return ``d[key]`` as an int >= ``minimum``, or raise naming the key."""
    value = d[key]
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise InputError(f"expected an integer >= {minimum}, got {value!r}", field=key)
    return int(value)
