"""The ``wary`` command line: a thin layer that parses arguments and calls the library.

The built-in sub-commands are the modules of :mod:`wary.controller.commands` named in
:data:`COMMAND_MODULES`. A task adds its own through the entry-point group ``wary.commands``
(:data:`COMMANDS`, a :class:`~wary.controller.base.registry.Registry`): the entry point names a
module (or any object) with ``name``, the sub-command, and ``add_parser(subparsers)``::

    [project.entry-points."wary.commands"]
    mytask = "my_pkg.command"

so that this module never names a task. A task's command may not reuse a built-in's name.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from wary.controller.base.errors import WaryError
from wary.controller.base.registry import Registry, RegistryError

# Sub-command modules in wary.controller.commands, in the order `wary --help` lists them.
COMMAND_MODULES: tuple[str, ...] = (
    "learn", "plan", "plot", "classes", "sim", "record", "import_bags", "run", "move", "goal", "status", "view",
    "demo", "router", "certs",
)
#: The sub-command of a module whose name differs (``import`` is a Python keyword).
COMMAND_NAMES: dict[str, str] = {"import_bags": "import"}
#: The tasks' commands (`wary --help` lists them after this built-in one, the built-in task).
TASK_COMMANDS_AFTER = "demo"


def _not_built_in(command) -> None:
    if command.name in {COMMAND_NAMES.get(m, m) for m in COMMAND_MODULES}:
        raise RegistryError(f"command {command.name!r} is a built-in command of wary")
    if not callable(getattr(command, "add_parser", None)):
        raise RegistryError(f"command {command.name!r} has no add_parser(subparsers)")


#: Commands of tasks, from the entry-point group ``wary.commands`` (or ``COMMANDS.register``).
COMMANDS: Registry = Registry("wary.commands", "command", check=_not_built_in)


def build_parser() -> argparse.ArgumentParser:
    """Build the top-level parser with every sub-command registered (built-in, then the tasks')."""
    parser = argparse.ArgumentParser(
        prog="wary",
        description="Learn per-class obstacle responses from demonstrations; run them as an MPC.",
    )
    parser.add_argument("-v", "--verbose", action="store_true", help="log debug messages")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    at = COMMAND_MODULES.index(TASK_COMMANDS_AFTER) + 1 if TASK_COMMANDS_AFTER in COMMAND_MODULES else None
    for name in COMMAND_MODULES[:at]:
        importlib.import_module(f"wary.controller.commands.{name}").add_parser(sub)
    for name in COMMANDS.names():
        COMMANDS.get(name).add_parser(sub)
    for name in COMMAND_MODULES[at:] if at is not None else ():
        importlib.import_module(f"wary.controller.commands.{name}").add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``wary``; user errors print one line naming the file/field and exit with 2."""
    try:
        parser = build_parser()
    except RegistryError as exc:  # a broken or clashing task command: say which, as for any user error
        print(f"wary: error: {exc}", file=sys.stderr)
        return 2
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
