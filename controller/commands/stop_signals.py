"""SIGINT and SIGTERM as a request to stop, for the long-running commands (sim, run, record, router)."""

from __future__ import annotations

import contextlib
import signal
from collections.abc import Callable, Iterator

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def on_stop_signals(handler: Callable[[], None]) -> Iterator[None]:
    """Call ``handler()`` on SIGINT or SIGTERM inside the block; the previous handlers are back after it."""
    previous = {}
    try:
        for sig in STOP_SIGNALS:
            previous[sig] = signal.signal(sig, lambda signum, frame: handler())
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
