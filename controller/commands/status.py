"""``wary status``: print the controller's ``controller/status``, once or on every change.

One line per status (:func:`wary.controller.service.status_text.status_line`: state and reason,
distance to the goal, obstacles with their class and clearance, the servo lag in use and measured,
loop rate and latency, dropped messages), or the whole JSON object with ``--json``. ``--follow``
prints every status whose state, reason or goal differ from the previous one (and, with
``--json``, every status) until Ctrl-C.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from wary.controller.commands import options


def add_parser(sub) -> None:
    """Register ``wary status``."""
    summary = "print the controller's status (controller/status), once or with --follow"
    p = options.add_command(sub, "status", run, summary, """
        Print the status that 'wary run' publishes on controller/status.
        """)
    p.add_argument("--follow", "-f", action="store_true", help="keep printing changes until Ctrl-C")
    p.add_argument("--json", action="store_true", help="the whole JSON object instead of one line")
    options.add_timeout_option(p, 10.0, "wait at most S seconds for the first status (default %(default)g)")
    options.add_client_options(p)


def run(args: argparse.Namespace) -> int:
    from wary.controller.client.controller import wait_until
    from wary.controller.service.status_text import status_line

    options.timeout_from_args(args)
    client = options.client_from_args(args)
    try:
        if not wait_until(lambda: client.status is not None, args.timeout):
            print(f"wary status: no controller/status within {args.timeout:g} s: is wary run reachable "
                  f"({options.network_where(args)})?", file=sys.stderr)
            return 1
        last_seq, last_key = None, None
        while True:
            s = client.status
            key = (s.get("state"), s.get("reason"), str(s.get("goal")))
            if s.get("seq") != last_seq and (args.json or key != last_key):
                print(json.dumps(s) if args.json else status_line(s), flush=True)
                last_key = key
            last_seq = s.get("seq")
            if not args.follow:
                return 0
            time.sleep(0.05)
    finally:
        client.close()
