"""``wary certs DIR``: a development CA and one TLS certificate per identity (see ``controller/wire/certs.py``)."""

from __future__ import annotations

import argparse

from wary.controller.commands import options
from wary.controller.wire.certs import DEFAULT_DAYS, DEFAULT_HOSTS, DEFAULT_NAMES


def add_parser(sub) -> None:
    """Register ``wary certs``."""
    summary = "make a development CA and TLS certificates for the Zenoh router and its clients"
    p = options.add_command(sub, "certs", run, summary, """
        Write DIR/ca.crt, DIR/ca.key and, per identity, DIR/<name>.crt and DIR/<name>.key (CN = <name>, ECDSA
        P-256, keys mode 0600). An existing CA in DIR is reused unless --new-ca. The router's access control
        identifies clients by these common names. For development and labs; never commit the .key files.
        """)
    p.add_argument("directory", metavar="DIR", help="output directory (e.g. /etc/wary/certs)")
    p.add_argument(
        "--name", action="append", metavar="NAME",
        help=f"identity to issue (repeatable; default: {', '.join(DEFAULT_NAMES)})",
    )
    p.add_argument(
        "--host", action="append", metavar="HOST",
        help="host name or IP address the certificates are valid for (repeatable; default: "
        f"{', '.join(DEFAULT_HOSTS)}); add the router machine's name",
    )
    p.add_argument("--days", type=int, default=DEFAULT_DAYS, help="validity in days (default %(default)s)")
    p.add_argument("--new-ca", action="store_true", help="replace an existing CA in DIR")


def run(args: argparse.Namespace) -> int:
    from wary.controller.wire.certs import make_dev_certs

    ids = make_dev_certs(
        args.directory,
        args.name or DEFAULT_NAMES,
        hosts=args.host or DEFAULT_HOSTS,
        days=args.days,
        new_ca=args.new_ca,
    )
    for name, ident in ids.items():
        print(f"{name}: {ident.cert} {ident.key}")
    return 0
