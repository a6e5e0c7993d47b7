"""Zenoh session configuration from the command line's ``--connect/--listen/--config``
(:func:`wary.controller.commands.options.add_network_options` adds them to a command).

Rules (shared by every ``wary`` command that talks to the network):

* ``--config FILE`` loads a Zenoh JSON5 configuration; the other options then override it.
* ``--connect EP`` / ``--listen EP`` (repeatable, e.g. ``tcp/127.0.0.1:7447``) set the endpoints.
* When an endpoint is given explicitly, multicast scouting is turned off, so that only the named
  peers are reached (tests and labs with several setups on one network do not cross-talk).
  With no endpoint and no file, Zenoh's defaults apply: peer mode, multicast discovery.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from wary.controller.base.errors import InputError


def zenoh_config(
    connect: Sequence[str] = (),
    listen: Sequence[str] = (),
    config_file: str | Path | None = None,
    *,
    mode: str | None = None,
):
    """Return a ``zenoh.Config`` built from the options above.

    Parameters
    ----------
    connect: endpoints to connect to.
    listen: endpoints to listen on.
    config_file: a Zenoh JSON5 configuration file, or None.
    mode: ``"peer"``, ``"client"`` or ``"router"``; None keeps the file's or Zenoh's default.
    """
    import zenoh

    if config_file is not None:
        path = Path(config_file)
        if not path.is_file():
            raise InputError("Zenoh configuration file not found", file=path)
        try:
            config = zenoh.Config.from_file(str(path))
        except Exception as exc:
            raise InputError(f"invalid Zenoh configuration ({exc})", file=path) from None
    else:
        config = zenoh.Config()
    try:
        if mode is not None:
            config.insert_json5("mode", json.dumps(mode))
        if connect:
            config.insert_json5("connect/endpoints", json.dumps(list(connect)))
        if listen:
            config.insert_json5("listen/endpoints", json.dumps(list(listen)))
        if connect or listen:
            config.insert_json5("scouting/multicast/enabled", "false")
    except Exception as exc:
        raise InputError(f"invalid Zenoh endpoint ({exc})", field="--connect/--listen") from None
    return config


def open_session(
    connect: Sequence[str] = (), listen: Sequence[str] = (), config_file=None, *, mode=None
):
    """Open a Zenoh session (see :func:`zenoh_config`); errors name the endpoint."""
    import zenoh

    config = zenoh_config(connect, listen, config_file, mode=mode)
    try:
        return zenoh.open(config)
    except Exception as exc:
        where = ", ".join([*connect, *listen]) or "default configuration"
        raise InputError(
            f"cannot open a Zenoh session on {where} ({exc})", field="--connect/--listen"
        ) from None

