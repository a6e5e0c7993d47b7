"""Compilations after warm-up: numba kernels compiled while the service runs, counted and named.

A numba kernel that meets a new argument signature is compiled on that call (a second or more,
holding the GIL), unless numba's on-disk cache already holds it. The service compiles what a tick
needs before it streams (:meth:`~wary.controller.service.control.Controller.warm_up`); a signature
the warm-up missed would be compiled inside a motion, on a fresh install only (the cache is warm
afterwards), and starve the 500 Hz loop long enough for a stale-state stop. :class:`CompileWatch`
makes that visible in ``controller/status`` (``compiles``: count, seconds, the last kernels' names)
so that a test can require zero and a user can see why a first motion stopped.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque

from numba.core import event

KEEP_NAMES = 8  # the last kernels compiled, by name
log = logging.getLogger(__name__)


class CompileWatch(event.Listener):
    """Counts numba compilations from :meth:`start` until :meth:`close` (thread-safe)."""

    def __init__(self):
        self._lock = threading.Lock()
        self._started: dict[int, float] = {}
        self.count = 0
        self.seconds = 0.0
        self.names: deque[str] = deque(maxlen=KEEP_NAMES)
        self._on = False

    def start(self) -> CompileWatch:
        """Begin counting (after the warm-up)."""
        if not self._on:
            event.register("numba:compile", self)
            self._on = True
        return self

    def close(self) -> None:
        """Stop counting."""
        if self._on:
            event.unregister("numba:compile", self)
            self._on = False

    def on_start(self, ev) -> None:
        with self._lock:
            self._started[threading.get_ident()] = time.perf_counter()

    def on_end(self, ev) -> None:
        now = time.perf_counter()
        dispatcher = (ev.data or {}).get("dispatcher")
        name = getattr(getattr(dispatcher, "py_func", None), "__qualname__", "?")
        args = (ev.data or {}).get("args", ())
        with self._lock:
            began = self._started.pop(threading.get_ident(), now)
            self.count += 1
            self.seconds += now - began
            self.names.append(f"{name}{tuple(str(a) for a in args)}")
        log.warning("numba compiled %s while running (%.2f s): the warm-up missed this signature", name, now - began)

    def summary(self) -> dict:
        """``{"count", "seconds", "last"}``: compilations since :meth:`start`, their time (s), the last names."""
        with self._lock:
            return {"count": self.count, "seconds": round(self.seconds, 3), "last": list(self.names)}
