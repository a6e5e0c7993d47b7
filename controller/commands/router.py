"""``wary router``: a Zenoh router (a Python session in router mode) until SIGINT/SIGTERM.

``zenohd`` is not on PyPI; this runs the same router from the ``eclipse-zenoh`` package and takes
the same JSON5 configuration (``--config deploy/zenoh/router.json5`` works with ``zenohd -c`` too).
It prints one line ``wary router: <zid> listening on <endpoint>, ...`` once it serves (the actual
endpoints, port 0 resolved, when the admin space is readable, else the configured ones), and exits
with 0 on SIGINT or SIGTERM after closing the session.

Without ``--config`` the read-only admin space is turned on, as zenohd does by default; with a
file, the file decides. In the shipped configuration the access control (default deny) also
refuses remote queries on the admin space.

Before it opens anything, the secret files the configuration names are checked
(:func:`wary.controller.wire.session.check_secret_files`): the router's private key and a usrpwd
``users.txt`` must be readable by their owner only, and ``users.txt`` must hold a ``user:password``
line (an empty dictionary turns Zenoh's password check off); otherwise the command exits with
status 2, naming the file and the fix.
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import threading

from wary.controller.commands import options
from wary.controller.commands.stop_signals import on_stop_signals

log = logging.getLogger("wary.router")


def add_parser(sub) -> None:
    """Register ``wary router``."""
    summary = "run a Zenoh router (what zenohd does), e.g. with deploy/zenoh/router.json5"
    p = options.add_command(sub, "router", run, summary, """
        Run a Zenoh router until SIGINT/SIGTERM. Every wary node (simulator, controller, operator tools)
        connects to it as a client, so its access control and TLS settings apply to every message. The
        configuration file is the one zenohd takes.
        """)
    options.add_network_options(p)


def listening_endpoints(session, config) -> list[str]:
    """The router's listening locators from its admin space, else the configured endpoints."""
    try:
        for reply in session.get(f"@/{session.zid()}/router", timeout=2.0):
            if reply.ok is not None:
                locators = json.loads(reply.ok.payload.to_string()).get("locators")
                if locators:
                    return [str(x) for x in locators]
    except Exception as exc:  # the admin space is optional; fall back to the configuration
        log.debug("admin space query failed: %s", exc)
    try:
        return [str(x) for x in json.loads(config.get_json("listen/endpoints"))]
    except Exception:
        return []


def run(args: argparse.Namespace) -> int:
    """Serve until SIGINT/SIGTERM; returns 0."""
    import zenoh
    from wary.controller.base.errors import InputError
    from wary.controller.wire.session import zenoh_config

    config = zenoh_config(args.connect, args.listen, args.config, mode="router")
    if args.config is None:
        config.insert_json5("adminspace", json.dumps({"enabled": True, "permissions": {"read": True, "write": False}}))
    stop = threading.Event()
    with on_stop_signals(stop.set):
        try:
            session = zenoh.open(config)
        except Exception as exc:
            where = ", ".join(args.listen) or args.config or "the default endpoint"
            raise InputError(f"cannot start a Zenoh router on {where} ({exc})", field="--listen") from None
        try:
            endpoints = listening_endpoints(session, config)
            print(f"wary router: {session.zid()} listening on {', '.join(endpoints) or '(nothing)'}", flush=True)
            log.info("router %s up; SIGINT or SIGTERM stops it", session.zid())
            while not stop.wait(0.5):
                pass
        finally:
            session.close()
    print("wary router: stopped", file=sys.stderr, flush=True)
    return 0
