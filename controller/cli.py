"""The ``wary`` command line: a thin layer that parses arguments and calls the library."""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from wary.controller.base.errors import WaryError

# Sub-command modules in wary.controller.commands, in the order `wary --help` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "learn", "plan", "plot", "classes", "sim", "record", "run", "move", "goal", "status", "demo", "sweep",
    "router", "certs",
)


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every sub-command registered."""
    parser = argparse.ArgumentParser(
        prog="wary",
        description="Learn per-class obstacle responses from demonstrations; run them as an MPC.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(f"wary.controller.commands.{name}").add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``wary``; user errors print one line naming the file/field and exit with 2."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        return int(args.func(args) or 0)
    except WaryError as exc:
        print(f"wary {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"wary {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
