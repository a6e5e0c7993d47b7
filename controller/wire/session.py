"""Zenoh session configuration from the command line's ``--connect/--listen/--config``
(:func:`wary.controller.commands.options.add_network_options` adds them to a command).

Rules (shared by every ``wary`` command that talks to the network):

* ``--config FILE`` loads a Zenoh JSON5 configuration; the other options then override it.
* ``--connect EP`` / ``--listen EP`` (repeatable, e.g. ``tcp/127.0.0.1:7447``) set the endpoints.
* When an endpoint is given explicitly, multicast scouting is turned off, so that only the named
  peers are reached (tests and labs with several setups on one network do not cross-talk).
  With no endpoint and no file, Zenoh's defaults apply: peer mode, multicast discovery.
* The secret files a configuration names (TLS private keys, the usrpwd ``dictionary_file``, a
  pubkey private key) must exist and be readable by their owner only (no group or other
  permission bits), and a ``dictionary_file`` must hold at least one ``user:password`` line
  (an empty one turns Zenoh's password check off): otherwise an InputError names the file and
  the fix, before any session opens (:func:`check_secret_files`).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

from wary.controller.base.errors import InputError

#: Configuration paths of files that hold secrets.
SECRET_FILES: tuple[str, ...] = (
    "transport/link/tls/listen_private_key",
    "transport/link/tls/connect_private_key",
    "transport/auth/usrpwd/dictionary_file",
    "transport/auth/pubkey/private_key_file",
)
PASSWORD_FILE = "transport/auth/usrpwd/dictionary_file"


def check_secret_file(path: str | Path, where: str) -> Path:
    """``path`` if it is a file that only its owner may read or write, else an InputError naming it.

    ``where`` says what names the file (a configuration path), for the message.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"not found ({where})", file=path)
    mode = path.stat().st_mode & 0o777
    if mode & 0o077:
        raise InputError(
            f"group or others may read or write this secret (mode {mode:04o}, {where}); it must be readable "
            f"by its service only: chmod 0600 {path} (and chown it to the service's user)", file=path,
        )
    return path


def check_password_file(path: str | Path) -> Path:
    """A usrpwd dictionary: owner-only (:func:`check_secret_file`) and at least one ``user:password`` line."""
    path = check_secret_file(path, PASSWORD_FILE)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the password file ({exc})", file=path) from None
    users = 0
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        user, sep, password = line.partition(":")
        if not (sep and user.strip() and password):
            raise InputError("expected 'user:password'", file=path, field=f"line {number}")
        users += 1
    if users == 0:
        raise InputError(
            "holds no 'user:password' line: with an empty dictionary Zenoh accepts clients without a password; "
            "add one line per identity (sim, controller, operator, ...)", file=path,
        )
    return path


def check_secret_files(config) -> None:
    """Check every secret file ``config`` (a ``zenoh.Config``) names; relative paths are from the working directory."""
    for where in SECRET_FILES:
        value = json.loads(config.get_json(where))
        if isinstance(value, str) and value:
            if where == PASSWORD_FILE:
                check_password_file(value)
            else:
                check_secret_file(value, where)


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
    check_secret_files(config)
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

