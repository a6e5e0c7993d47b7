"""Test helpers for the deployment tests: ``wary`` commands in their own process groups, a PKI in a
temporary directory, and Zenoh client sessions opened with the shipped configuration files.

The shipped configurations (``deploy/zenoh/*.json5``) name their certificates relative to the working
directory (``certs/ca.crt``, ...), as the systemd units run them in ``/etc/wary``; so every process
here runs in the temporary PKI directory, and in-process sessions are opened with that directory as
the working directory.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import threading
import time
from pathlib import Path

import zenoh
from wary.controller.client import processes as launch
from wary.controller.client.controller import wait_until
from wary.controller.client.processes import free_tcp_port
from wary.controller.wire.session import zenoh_config

from tests.support.paths import ROOT

DEPLOY = ROOT / "deploy" / "zenoh"


@contextlib.contextmanager
def working_directory(path: Path):
    """Run the body with ``path`` as the working directory (restored after)."""
    old = Path.cwd()
    os.chdir(path)
    try:
        yield
    finally:
        os.chdir(old)


class WaryProcess(launch.WaryProcess):
    """:class:`wary.controller.client.processes.WaryProcess` run in ``cwd`` (the PKI directory), which
    can wait for a line of its output."""

    def __init__(self, *args: str, cwd: Path, env: dict | None = None):
        super().__init__(*args, name="proc", cwd=Path(cwd), env=env)

    def wait_for(self, pattern: str, timeout: float = 30.0) -> re.Match:
        """Wait until the output matches ``pattern`` (regex); fails with the log if it never does."""
        found: list[re.Match] = []

        def seen() -> bool:
            m = re.search(pattern, self.log_text())
            if m:
                found.append(m)
            return bool(m) or not self.alive()

        wait_until(seen, timeout, period=0.05)
        assert found, f"wary {' '.join(self.args)} never printed {pattern!r}:\n{self.log_text()}"
        return found[0]


def client_config(name: str, pki: Path, connect: str, **inserts):
    """The shipped ``deploy/zenoh/<name>.json5`` pointed at ``connect``, with JSON values inserted.

    ``inserts`` maps a config path with ``__`` for ``/`` (``transport__auth__usrpwd``) to a value.
    """
    with working_directory(pki):
        config = zenoh_config([connect], (), DEPLOY / f"{name}.json5")
    for path, value in inserts.items():
        config.insert_json5(path.replace("__", "/"), json.dumps(value))
    return config


def open_in(pki: Path, config):
    """Open a session with ``pki`` as the working directory (relative certificate paths)."""
    with working_directory(pki):
        return zenoh.open(config)


class Inbox:
    """Collects the payloads a subscriber receives, thread-safely."""

    def __init__(self, session, key: str):
        self._lock = threading.Lock()
        self.payloads: list[bytes] = []
        self.sub = session.declare_subscriber(key, self._on)

    def _on(self, sample) -> None:
        with self._lock:
            self.payloads.append(sample.payload.to_bytes())

    def __len__(self) -> int:
        with self._lock:
            return len(self.payloads)

    def last(self) -> bytes | None:
        with self._lock:
            return self.payloads[-1] if self.payloads else None


def settle(seconds: float = 0.3) -> None:
    """Give messages in flight time to arrive (never part of an assertion's condition)."""
    time.sleep(seconds)


def start_router(pki, config: str) -> tuple[WaryProcess, int]:
    port = free_tcp_port()
    router = WaryProcess(
        "router", "--config", str(DEPLOY / config), "--listen", f"tls/127.0.0.1:{port}", cwd=pki
    ).start()
    try:
        router.wait_for(r"wary router: \w+ listening on tls/127\.0\.0\.1:\d+")
    except BaseException:
        router.cleanup()
        raise
    return router, port


class ServiceProcess(launch.WaryProcess):
    """A command line run as a systemd unit would (any program, not ``python -m wary``), in ``cwd``
    with ``env`` added, in its own process group, with its output in a log file."""

    def __init__(self, argv: list[str], *, cwd: Path, env: dict | None = None, name: str = "service"):
        super().__init__(*argv[1:], name=name, cwd=Path(cwd), env=env)
        self.program = argv[0]

    def start(self) -> ServiceProcess:
        import subprocess

        env = {**os.environ, "PYTHONUNBUFFERED": "1", **self.env}
        self.proc = subprocess.Popen([self.program, *self.args], cwd=self.cwd, stdin=subprocess.DEVNULL,
                                     stdout=self._log, stderr=subprocess.STDOUT, start_new_session=True, env=env)
        return self

    def wait_for(self, pattern: str, timeout: float = 30.0) -> re.Match:
        """Wait until the output matches ``pattern`` (regex); fails with the log if it never does."""
        return WaryProcess.wait_for(self, pattern, timeout)
