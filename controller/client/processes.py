"""``wary <command>`` as a child process in its own process group, always cleaned up (demo, tests, bench).

Output goes to a temporary log file (:meth:`WaryProcess.log_text`), never to a pipe that could
fill up and block the child. :meth:`WaryProcess.stop` sends SIGTERM to the whole group, then
SIGKILL after a timeout.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

#: s a started ``wary sim`` or ``wary run`` may take to come up while it is alive: the first start after an
#: install compiles the controller's numba kernels into the fresh site-packages (a wheel in a new venv on
#: this 2-core machine: a task's first run stopped on "the controller did not start" after its 30 s stage
#: timeout; the same command then came up in seconds). A process that exits is reported at once.
START_TIMEOUT = 300.0


def came_up(proc, ready, timeout: float) -> bool:
    """Wait until ``ready()`` while ``proc`` (a :class:`WaryProcess`) lives, up to ``max(timeout, START_TIMEOUT)``
    s; whether it came up (False as soon as the process exits)."""
    from wary.controller.client.controller import wait_until

    wait_until(lambda: ready() or not proc.alive(), max(float(timeout), START_TIMEOUT))
    return proc.alive() and bool(ready())


def free_tcp_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def loopback(port: int) -> str:
    """The Zenoh endpoint ``tcp/127.0.0.1:<port>``."""
    return f"tcp/127.0.0.1:{port}"


def kill_process_group(proc: subprocess.Popen, timeout: float = 5.0) -> int | None:
    """SIGTERM ``proc``'s process group, then SIGKILL after ``timeout`` s; returns its exit code."""
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout)
    return proc.returncode


class WaryProcess:
    """``python -m wary ARGS...`` in a new process group.

    Parameters
    ----------
    args: the command line after ``wary``, e.g. ``("run", "--model", "m", "--listen", ep)``.
    name: for the log file's name.
    cwd: its working directory (default: this one's). env: variables to set on top of this environment.
    """

    def __init__(self, *args: str, name: str = "wary", cwd: Path | None = None, env: dict | None = None):
        self.args = [str(a) for a in args]
        self.cwd = cwd
        self.env = dict(env or {})
        self.proc: subprocess.Popen | None = None
        self._log = tempfile.NamedTemporaryFile(prefix=f"wary-{name}-", suffix=".log", delete=False)
        self.log_path = Path(self._log.name)

    def start(self) -> WaryProcess:
        # one BLAS thread: OpenBLAS workers spin on the other core after each call (see wary run)
        env = {**os.environ, "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "1"),
               "PYTHONUNBUFFERED": "1", **self.env}
        self.proc = subprocess.Popen([sys.executable, "-m", "wary", *self.args], cwd=self.cwd,
                                     stdin=subprocess.DEVNULL, stdout=self._log, stderr=subprocess.STDOUT,
                                     start_new_session=True, env=env)
        return self

    def alive(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def signal(self, sig: int = signal.SIGTERM) -> None:
        """Send ``sig`` to the process group."""
        if self.alive():
            with contextlib.suppress(ProcessLookupError):
                os.killpg(self.proc.pid, sig)

    def stop(self, timeout: float = 5.0) -> int | None:
        """SIGTERM the process group, then SIGKILL after ``timeout`` s; returns the exit code."""
        code = None if self.proc is None else kill_process_group(self.proc, timeout)
        self._log.flush()
        return code

    def log_text(self) -> str:
        self._log.flush()
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def log_tail(self, lines: int = 15) -> str:
        """The last ``lines`` lines of the log under a ``--- wary <command> log ---`` header ("" if empty)."""
        text = self.log_text().strip()
        if not text:
            return ""
        return f"--- wary {' '.join(self.args[:1])} log (last lines) ---\n" + "\n".join(text.splitlines()[-lines:])

    def cleanup(self) -> str:
        """Stop, close and delete the log file; returns what the process printed."""
        self.stop()
        text = self.log_text()
        self._log.close()
        with contextlib.suppress(OSError):
            self.log_path.unlink()
        return text

    def __enter__(self) -> WaryProcess:
        try:
            return self.start()
        except BaseException:
            self.cleanup()
            raise

    def __exit__(self, *exc) -> None:
        self.cleanup()
