"""The option groups that several ``wary`` commands share: one ``add_*`` helper per group.

``add_*(parser, ...)`` adds a group to a sub-command's parser; ``*_from_args(args)`` turns the
parsed values into what the library takes, validated, raising an
:class:`~wary.controller.base.errors.InputError` that names the option. The defaults shown in the
help are the library's (:data:`~wary.controller.wire.keys.DEFAULT_ARM`,
:data:`~wary.controller.formats.default_plane.DEFAULT_PLANE_ORIGIN`), read from modules that import
only the standard library, so that building the parser stays cheap.

* arm:      ``--arm``, ``--namespace``                (run, sim, record, move, goal, status);
* network:  ``--connect``, ``--listen``, ``--config`` (the same, and router);
* plane:    ``--plane-origin``                        (run, sim, record);
* duration: ``--duration``                            (run, sim, record);
* timeout:  ``--timeout``                             (move, goal, status);
* target:   positional ``X Y Z``                      (move, goal);
* client:   the arm and the network as an operator's client of the controller (move, goal, status).

Besides: :func:`add_command` adds a sub-command itself (its summary, description and ``run``);
:func:`from_args` and :func:`given` pass on only what the user gave, so that the library's
defaults apply to the rest; :func:`check_positive` checks a number of one command's own options.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Mapping, Sequence
from typing import TypeVar

from wary.controller.base.errors import InputError
from wary.controller.formats.default_plane import DEFAULT_PLANE_ORIGIN
from wary.controller.wire import keys

T = TypeVar("T")


def add_command(sub, name: str, run: Callable[[argparse.Namespace], int], summary: str,
                description: str | None = None) -> argparse.ArgumentParser:
    """Add the sub-command ``wary name`` and return its parser, for the command's options.

    Parameters
    ----------
    sub: the sub-parsers of ``wary``. run: called with the parsed arguments; returns the exit code.
    summary: its line in ``wary --help``. description: the text of ``wary name --help``; argparse
        wraps it again, so a triple-quoted paragraph prints as one.
    """
    parser = sub.add_parser(name, help=summary, description=description)
    parser.set_defaults(func=run)
    return parser


def given(**values) -> dict:
    """The ``values`` that are not None: what the command line gave (the library's defaults apply to the rest)."""
    return {k: v for k, v in values.items() if v is not None}


def from_args(make: Callable[..., T], args: argparse.Namespace, flags: Mapping[str, str], **values) -> T:
    """``make(**options)`` of the options given: ``flags`` maps a field (the option's ``dest``) to its flag.

    ``values`` (already converted) take the place of the parsed ones. What is None is left out, so
    that ``make``'s defaults apply. An InputError on a field (``rate`` or ``rate.x``) is raised again
    naming its flag.
    """
    try:
        return make(**given(**({f: getattr(args, f, None) for f in flags} | values)))
    except InputError as exc:
        field = (exc.field or "").split(".")[0]
        raise InputError(exc.reason, field=flags.get(field, exc.field)) from None


def check_positive(value: float | None, option: str, unit: str = "") -> float | None:
    """``value`` if it is None or a positive number; else an InputError naming ``option``.

    Parameters
    ----------
    value: the parsed value. option: its flag, e.g. ``"--timeout"``. unit: e.g. ``" of seconds"``.
    """
    if value is not None and not value > 0:  # also refuses NaN
        raise InputError(f"expected a positive number{unit}, got {value:g}", field=option)
    return value


# ---------------------------------------------------------------------------- --arm, --namespace


def add_arm_options(parser: argparse.ArgumentParser, *, serves: bool = False) -> None:
    """``--arm`` and ``--namespace``; ``serves``: the command publishes the keys (run, sim), not reads them."""
    parser.add_argument("--arm", default=keys.DEFAULT_ARM,
                        help=f"arm name, the first part of its keys (default {keys.DEFAULT_ARM})")
    parser.add_argument("--namespace", help="prefix every key, as zenoh-bridge-ros2dds --namespace does" if serves
                        else "key prefix of a bridge or controller started with --namespace")


def arm_from_args(args: argparse.Namespace) -> tuple[str, str | None]:
    """``(arm, namespace)``, checked to make valid keys (an InputError naming ``--arm`` or ``--namespace``)."""
    try:
        keys.key(args.arm, keys.MEASURED_CP, namespace=args.namespace)
    except InputError as exc:
        raise InputError(exc.reason, field=f"--{exc.field}") from None
    return args.arm, args.namespace


# ---------------------------------------------------------------------------- --connect, --listen, --config


def add_network_options(parser: argparse.ArgumentParser) -> None:
    """``--connect``, ``--listen`` and ``--config`` (the rules: :mod:`wary.controller.wire.session`)."""
    parser.add_argument("--connect", "-e", action="append", default=[], metavar="ENDPOINT",
                        help="Zenoh endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable)")
    parser.add_argument("--listen", "-l", action="append", default=[], metavar="ENDPOINT",
                        help="Zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable)")
    parser.add_argument("--config", metavar="FILE", help="Zenoh JSON5 configuration file")


def network_where(args: argparse.Namespace) -> str:
    """The endpoints named on the command line, for messages."""
    return ", ".join(args.connect) or ("the configuration file" if args.config else "Zenoh defaults")


# ---------------------------------------------------------------------------- --plane-origin


def format_point(p: Sequence[float]) -> str:
    """``-0.05 -0.05 -0.15``: a point as the command line takes it."""
    return " ".join(f"{v:g}" for v in p)


def add_plane_origin_option(parser: argparse.ArgumentParser, what: str, *, from_scene: bool,
                            note: str = "") -> None:
    """``--plane-origin X Y Z``: where ``what`` (``"a 2-D scene's"``) origin sits in ``<arm>_base``.

    ``from_scene``: the command's scene gives the default before the library's; ``note`` ends the help.
    """
    origin = format_point(DEFAULT_PLANE_ORIGIN)
    default = f"the scene's, else {origin}" if from_scene else f"{origin}, the simulator's default plane"
    parser.add_argument("--plane-origin", type=float, nargs=3, metavar=("X", "Y", "Z"),
                        help=f"where {what} origin sits in <arm>_base, m (default: {default}){note}")


def plane_origin_from_args(args: argparse.Namespace) -> tuple[float, float, float] | None:
    """The ``--plane-origin`` given (three finite numbers, m), or None."""
    if args.plane_origin is None:
        return None
    origin = tuple(float(v) for v in args.plane_origin)
    if len(origin) != 3 or not all(math.isfinite(v) for v in origin):
        raise InputError(f"expected three finite coordinates in m, got {format_point(origin)}", field="--plane-origin")
    return origin


# ---------------------------------------------------------------------------- --duration, --timeout


def add_duration_option(parser: argparse.ArgumentParser, help: str) -> None:
    """``--duration S``: how long the command runs; ``help`` says what happens then."""
    parser.add_argument("--duration", type=float, metavar="S", help=help)


def duration_from_args(args: argparse.Namespace) -> float | None:
    """The ``--duration`` given (a positive number of seconds), or None."""
    return check_positive(args.duration, "--duration", " of seconds")


def add_timeout_option(parser: argparse.ArgumentParser, default: float, help: str) -> None:
    """``--timeout S`` with its default; ``help`` may use ``%(default)g``."""
    parser.add_argument("--timeout", type=float, default=default, metavar="S", help=help)


def timeout_from_args(args: argparse.Namespace) -> float:
    """The ``--timeout`` (a positive number of seconds)."""
    return check_positive(args.timeout, "--timeout", " of seconds")


# ---------------------------------------------------------------------------- X Y Z


def add_target_arguments(parser: argparse.ArgumentParser, what: str) -> None:
    """Positional ``X Y Z`` (m, ``<arm>_base``); ``what`` names them in the help (``goal``, ``target``)."""
    for axis in ("x", "y", "z"):
        parser.add_argument(axis, type=float, metavar=axis.upper(), help=f"{what} {axis} in <arm>_base, m")


def target_from_args(args: argparse.Namespace) -> list[float]:
    """The ``X Y Z`` given, checked finite (an InputError naming them otherwise)."""
    target = [args.x, args.y, args.z]
    if not all(math.isfinite(v) for v in target):
        raise InputError(f"expected three finite coordinates in m, got {target}", field="X Y Z")
    return target


# ---------------------------------------------------------------------------- the operator's client


def add_client_options(parser: argparse.ArgumentParser) -> None:
    """The arm and the network options of an operator's tool (move, goal, status)."""
    add_arm_options(parser)
    add_network_options(parser)


def client_from_args(args: argparse.Namespace):
    """A :class:`~wary.controller.client.controller.ControllerClient` of the arm and network given."""
    from wary.controller.client.controller import ControllerClient

    arm, namespace = arm_from_args(args)
    return ControllerClient(args.connect, arm=arm, config_file=args.config, namespace=namespace)
