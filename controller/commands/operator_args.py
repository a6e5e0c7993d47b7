"""The command-line pieces that ``wary move``, ``wary goal`` and ``wary status`` share: a target
position, the arm and its keys, and the operator's client on the network."""

from __future__ import annotations

import argparse
import math

from wary.controller.wire.session import add_network_arguments


def add_target_arguments(parser: argparse.ArgumentParser, what: str) -> None:
    """Positional ``X Y Z`` (m, ``<arm>_base``); ``what`` names them in the help (``goal``, ``target``)."""
    for axis in ("x", "y", "z"):
        parser.add_argument(axis, type=float, metavar=axis.upper(), help=f"{what} {axis} in <arm>_base, m")


def target_from_args(args: argparse.Namespace) -> list[float]:
    """The ``X Y Z`` given, checked finite (an InputError naming them otherwise)."""
    from wary.controller.base.errors import InputError

    target = [args.x, args.y, args.z]
    if not all(math.isfinite(v) for v in target):
        raise InputError(f"expected three finite coordinates in m, got {target}", field="X Y Z")
    return target


def add_client_arguments(parser: argparse.ArgumentParser) -> None:
    """``--arm``, ``--namespace`` and the network options (``--connect``, ``--listen``, ``--config``)."""
    parser.add_argument("--arm", default="PSM1", help="arm name (default PSM1)")
    parser.add_argument("--namespace", help="key prefix of a bridge or controller started with --namespace")
    add_network_arguments(parser)


def open_client(args: argparse.Namespace):
    """A :class:`~wary.controller.client.controller.ControllerClient` from the options above."""
    from wary.controller.client.controller import ControllerClient

    return ControllerClient(args.connect, arm=args.arm, config_file=args.config, namespace=args.namespace)


def where(args: argparse.Namespace) -> str:
    """The endpoints named on the command line, for messages."""
    return ", ".join(args.connect) or ("the configuration file" if args.config else "Zenoh defaults")
