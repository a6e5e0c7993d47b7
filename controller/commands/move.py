"""``wary move X Y Z``: move the arm with its own ``move_cp`` (not the learned controller), e.g. onto
the task plane before a planar model's first goal.

An operator's tool: with ``--home`` it first sends ``enable`` and ``home`` on
``<arm>/state_command`` and waits for ENABLED, homed and not busy; then it sends ``move_cp`` to
the position (m, ``<arm>_base``) and waits until ``measured_cp`` is within ``--tolerance`` and the
arm is no longer busy. Exit 0 when there, 1 when the arm did not get there in ``--timeout`` s (or
sent no ``measured_cp``), 2 on bad input. The dVRK's (or the simulator's) own trajectory
generator makes the motion: it knows nothing of obstacles.
"""

from __future__ import annotations

import argparse
import sys

from wary.controller.commands import options


def add_parser(sub) -> None:
    """Register ``wary move``."""
    summary = "move the arm with its own move_cp (e.g. onto the task plane), optionally enabling and homing it"
    p = options.add_command(sub, "move", run, summary, """
        Send <arm>/move_cp and wait until the arm is there. The arm's own trajectory generator moves it;
        obstacles are not avoided.
        """)
    options.add_target_arguments(p, "target")
    p.add_argument("--home", action="store_true", help="enable and home the arm first")
    p.add_argument("--tolerance", type=float, default=5e-4, metavar="M", help="arrival tolerance, m (default 0.0005)")
    options.add_timeout_option(p, 30.0, "give up after S seconds (default %(default)g)")
    options.add_client_options(p)


def run(args: argparse.Namespace) -> int:
    from wary.controller.client.controller import wait_until

    target = options.target_from_args(args)
    options.check_positive(args.tolerance, "--tolerance")
    options.timeout_from_args(args)
    client = options.client_from_args(args)
    try:
        if not wait_until(lambda: client.pose is not None, min(args.timeout, 10.0)):
            print(f"wary move: no {args.arm}/measured_cp: is the arm reachable "
                  f"({options.network_where(args)})?", file=sys.stderr)
            return 1
        if args.home and not client.enable_and_home(args.timeout):
            print(f"wary move: the arm did not report ENABLED and homed within {args.timeout:g} s "
                  f"(last: {client.state})", file=sys.stderr)
            return 1
        if not client.move_to(target, args.tolerance, args.timeout):
            here = [round(float(v), 4) for v in client.position()]
            print(f"wary move: not within {1000 * args.tolerance:g} mm of the target after {args.timeout:g} s "
                  f"(at {here}, arm {client.state})", file=sys.stderr)
            return 1
        print(f"at {[round(float(v), 4) for v in client.position()]} m")
        return 0
    finally:
        client.close()
