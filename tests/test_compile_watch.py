"""The service's count of numba compilations after its warm-up (``compiles`` in controller/status)."""

from __future__ import annotations

import numpy as np
from numba import njit
from wary.controller.service.compile_watch import CompileWatch


def test_compilations_after_start_are_counted_and_named_and_none_before_or_after():
    @njit  # no cache: a new function, compiled on its first call of each signature
    def scale(x, k):
        return x * k

    scale(np.ones(3), 2.0)  # before start: not counted
    watch = CompileWatch()
    try:
        watch.start()
        scale(np.ones(3), 3.0)  # compiled already: not a compilation
        assert watch.summary()["count"] == 0
        scale(np.ones(3, np.int64), 3)  # a new signature: compiled now
        doc = watch.summary()
        assert doc["count"] == 1 and doc["seconds"] > 0
        assert doc["last"][0].startswith("test_compilations_after_start_are_counted_and_named_and_none_before_or_after"
                                         ".<locals>.scale(") and "int64" in doc["last"][0]
    finally:
        watch.close()
    scale(np.ones(3, np.float32), 1.0)  # after close: not counted
    assert watch.summary()["count"] == 1
