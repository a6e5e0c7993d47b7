"""``wary goal X Y Z``: send the controller a goal (``controller/goal``) and, with ``--wait``, report how it ended.

The goal is a ``geometry_msgs/PoseStamped`` in ``<arm>_base`` (m), stamped now, as an operator
tool would send it. The command first waits for a ``controller/status`` (so that a goal is never
sent into the void), sends the goal, and then either returns once the controller has taken it
(moving, or already holding there) or, with ``--wait``, follows it to its end: ``holding`` at the
goal (exit 0), or ``stopped``/``fault`` with the reason (exit 1). A protective stop is a pause,
not an end: the controller resumes by itself once the path is clear. A goal the controller
rejects (arm not ready, outside the workspace, off the plane) ends at once with its reason (exit 1).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from wary.controller.commands import options


def add_parser(sub) -> None:
    """Register ``wary goal``."""
    summary = "send the controller a goal (controller/goal) and optionally wait for the outcome"
    p = options.add_command(sub, "goal", run, summary, """
        Send a goal position (m, in <arm>_base) to a running 'wary run' and print how the controller took it;
        with --wait, follow the motion to its end. Exit 0: taken (or, with --wait, reached); 1: rejected,
        stopped or no controller answered.
        """)
    options.add_target_arguments(p, "goal")
    p.add_argument("--wait", action="store_true", help="follow the motion until it ends")
    options.add_timeout_option(p, 30.0, "give up after S seconds (default %(default)g; also the wait for a first "
                                        "status)")
    p.add_argument("--json", action="store_true", help="print the final controller/status as JSON")
    options.add_client_options(p)


def _same_goal(doc: dict, goal) -> bool:
    g = doc.get("goal")
    return g is not None and all(abs(float(a) - float(b)) <= 1e-6 for a, b in zip(g, goal, strict=True))


def run(args: argparse.Namespace) -> int:
    from wary.controller.client.controller import motion_ended, wait_until
    from wary.controller.service.status_text import status_line

    options.timeout_from_args(args)
    goal = options.target_from_args(args)
    client = options.client_from_args(args)
    try:
        t_end = time.monotonic() + args.timeout
        if not wait_until(lambda: client.status is not None, args.timeout):
            print(f"wary goal: no controller/status within {args.timeout:g} s: is wary run reachable "
                  f"({options.network_where(args)})?", file=sys.stderr)
            return 1
        before = client.status
        client.send_goal(goal)

        def answered() -> bool:
            s = client.status
            rejected = s["counts"]["rejected"] > before["counts"]["rejected"]
            return rejected or (s["seq"] > before["seq"] and _same_goal(s, goal)
                                and (s["state"] == "moving" or (not s["planning"] and motion_ended(s))))

        if not wait_until(answered, max(0.0, t_end - time.monotonic())):
            print(f"wary goal: the controller did not take the goal within {args.timeout:g} s "
                  f"(last status: {status_line(client.status)})", file=sys.stderr)
            return 1
        s = client.status
        if s["counts"]["rejected"] > before["counts"]["rejected"]:
            print(f"wary goal: {s['reason']}", file=sys.stderr)
            return 1
        if args.wait:
            ok = wait_until(lambda: (not client.status["planning"]) and motion_ended(client.status)
                            and _same_goal(client.status, goal), max(0.0, t_end - time.monotonic()), 0.005)
            s = client.status
            if not ok:
                print(f"wary goal: no end within {args.timeout:g} s (last status: {status_line(s)})",
                      file=sys.stderr)
                return 1
        print(json.dumps(s) if args.json else status_line(s))
        return 0 if (s["state"] in ("moving", "holding")) else 1
    finally:
        client.close()
