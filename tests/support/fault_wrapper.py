"""Run ``wary ARGS...`` with ``kill -9`` injected at a chosen ``fsync`` (fault injection for tests).

    python tests/fault_wrapper.py K wary-args...

K >= 1: the process sends itself SIGKILL just before its K-th ``os.fsync`` call, i.e. at a chosen
point between the writes and renames of an atomic write. K = 0: no kill; the number of fsync calls
is printed to stderr at exit as ``fsync calls: N`` (to enumerate the kill points).
"""

from __future__ import annotations

import atexit
import os
import signal
import sys


def main() -> int:
    kill_at = int(sys.argv[1])
    real_fsync = os.fsync
    calls = 0

    def fsync(fd) -> None:
        nonlocal calls
        calls += 1
        if calls == kill_at:
            os.kill(os.getpid(), signal.SIGKILL)
        real_fsync(fd)

    os.fsync = fsync
    atexit.register(lambda: print(f"fsync calls: {calls}", file=sys.stderr, flush=True))
    from wary.controller.cli import main as wary_main

    return wary_main(sys.argv[2:])


if __name__ == "__main__":
    sys.exit(main())
