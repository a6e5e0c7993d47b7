"""The idle-connection attack of issue 18 (finding 2), run for real inside a private network namespace.

Run as ``unshare --net python -m tests.support.idle_attack --pki DIR [--nft FILE] ...`` (root):
the new namespace has its own loopback, ports and nftables ruleset, so nothing here touches the
machine's network or firewall. It brings ``lo`` up, loads the nftables file if given, starts
``wary router --config deploy/zenoh/<config>`` on ``tls/127.0.0.1:7447`` (the port the shipped
firewall file names), and then, for ``--duration`` s, an attacker on source address 127.0.0.2
holds ``--sockets`` idle TCP connections to the port (no byte sent), closing and reopening all of
them every ``--reopen`` s, while a legitimate client on 127.0.0.1 opens a session with the shipped
``operator.json5`` every ``--every`` s and closes it. It prints one JSON object: each attempt's
start (s), whether it opened and how long it took (s), and the firewall's reset counters.

Used by ``tests/integration/test_deploy_firewall.py`` and ``bench/idle_sockets.py``.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

PORT = 7447
ATTACKER = "127.0.0.2"


def namespace_available() -> str:
    """``""`` if this machine can run the probe (root, ``unshare``, ``nft``), else why not."""
    import os

    if os.geteuid() != 0:
        return "needs root (a private network namespace)"
    for tool in ("unshare", "nft", "ip"):
        if shutil.which(tool) is None:
            return f"needs {tool} (apt-get install nftables util-linux iproute2)"
    done = subprocess.run(["unshare", "--net", "true"], capture_output=True, text=True)
    if done.returncode != 0:
        return f"cannot make a network namespace: {done.stderr.strip()}"
    return ""


class IdleSockets:
    """``n`` idle TCP connections from ``source`` to ``port``, all reopened every ``reopen`` s."""

    def __init__(self, port: int, n: int, reopen: float, source: str = ATTACKER):
        self.port, self.n, self.reopen, self.source = port, n, reopen, source
        self.opened = self.refused = 0
        self._stop = threading.Event()
        self._socks: list[socket.socket] = []
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _close_all(self) -> None:
        for s in self._socks:
            s.close()
        self._socks.clear()

    def _run(self) -> None:
        while not self._stop.is_set():
            self._close_all()
            for _ in range(self.n):
                s = socket.socket()
                s.bind((self.source, 0))
                s.settimeout(1.0)
                try:
                    s.connect(("127.0.0.1", self.port))
                    self.opened += 1
                except OSError:
                    self.refused += 1  # the firewall's reset, or a full backlog
                self._socks.append(s)
            self._stop.wait(self.reopen)

    def __enter__(self) -> IdleSockets:
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._thread.join(10.0)
        self._close_all()


def resets(ruleset: str) -> int:
    """The packets the ruleset's ``reject`` rules counted."""
    return sum(int(m) for m in re.findall(r"counter packets (\d+) bytes \d+ reject", ruleset))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--pki", required=True, type=Path, help="directory holding certs/ (make_dev_certs)")
    p.add_argument("--config", default="router.json5", help="router configuration in deploy/zenoh/")
    p.add_argument("--nft", type=Path, help="nftables file to load first")
    p.add_argument("--sockets", type=int, default=200)
    p.add_argument("--reopen", type=float, default=8.0)
    p.add_argument("--duration", type=float, default=20.0)
    p.add_argument("--every", type=float, default=2.0)
    args = p.parse_args(argv)

    subprocess.run(["ip", "link", "set", "lo", "up"], check=True)
    if args.nft:
        subprocess.run(["nft", "-f", str(args.nft)], check=True)
    from tests.support.deploy_harness import DEPLOY, WaryProcess, client_config, open_in

    router = WaryProcess("router", "--config", str(DEPLOY / args.config), "--listen", f"tls/127.0.0.1:{PORT}",
                         cwd=args.pki).start()
    attempts = []
    try:
        router.wait_for(r"wary router: \w+ listening on tls/")
        with IdleSockets(PORT, args.sockets, args.reopen) as attack:
            t0 = time.monotonic()
            while time.monotonic() - t0 < args.duration:
                start = time.monotonic()
                try:
                    open_in(args.pki, client_config("operator", args.pki, f"tls/127.0.0.1:{PORT}")).close()
                    ok = True
                except Exception:
                    ok = False
                took = time.monotonic() - start
                attempts.append({"at_s": round(start - t0, 3), "ok": ok, "took_s": round(took, 3)})
                time.sleep(max(0.0, args.every - took))
        ruleset = subprocess.run(["nft", "list", "ruleset"], capture_output=True, text=True).stdout
        print(json.dumps({
            "config": args.config, "firewall": str(args.nft) if args.nft else None, "sockets": args.sockets,
            "reopen_s": args.reopen, "attacker_opened": attack.opened, "attacker_refused": attack.refused,
            "firewall_resets": resets(ruleset), "attempts": attempts, "router_alive": router.alive(),
        }), flush=True)
    finally:
        router.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
