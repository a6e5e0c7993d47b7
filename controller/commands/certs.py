"""``wary certs DIR``: a development CA and one TLS certificate per identity (see ``controller/wire/certs.py``)."""

from __future__ import annotations

import argparse

from wary.controller.commands import options
from wary.controller.wire.certs import DEFAULT_CA_DAYS, DEFAULT_DAYS, DEFAULT_HOSTS, DEFAULT_NAMES, ROUTER


def add_parser(sub) -> None:
    """Register ``wary certs``."""
    summary = "make a development CA and TLS certificates for the Zenoh router and its clients"
    p = options.add_command(sub, "certs", run, summary, f"""
        Write DIR/ca.crt, DIR/ca.key (first run only) and, per identity, DIR/<name>.crt and DIR/<name>.key
        (CN = <name>, ECDSA P-256; DIR 0700, keys 0600). Only '{ROUTER}' is a TLS server (serverAuth, the host
        names clients dial); every other identity is a client (clientAuth, no host names), known to the router's
        access control by its common name. Nothing is replaced silently: an issued identity needs --renew, a new CA
        --new-ca (and --force to overwrite one). For development and labs; never commit the .key files.
        """)
    p.add_argument("directory", metavar="DIR", help="output directory (e.g. /etc/wary/certs)")
    p.add_argument(
        "--name", action="append", metavar="NAME",
        help=f"identity to issue (repeatable; default: {', '.join(DEFAULT_NAMES)}; with --renew: every one in DIR)",
    )
    p.add_argument(
        "--host", action="append", metavar="HOST", default=[],
        help=f"host name or IP address the {ROUTER!r} certificate is valid for, besides "
        f"{', '.join(DEFAULT_HOSTS)} (repeatable): add the router machine's name and address",
    )
    p.add_argument("--days", type=int, default=DEFAULT_DAYS, help="validity in days (default %(default)s)")
    p.add_argument("--ca-days", type=int, default=DEFAULT_CA_DAYS,
                   help="validity of a new CA in days (default %(default)s)")
    p.add_argument("--ca-key", metavar="FILE", help="the CA's private key, where it is kept outside DIR (offline)")
    p.add_argument("--renew", action="store_true",
                   help="issue identities that exist again: a new key and certificate each (the router keeps its "
                   "host names); the old ones stay valid until they expire")
    p.add_argument("--new-ca", action="store_true", help="make a new CA in DIR (refuses to overwrite without --force)")
    p.add_argument("--force", action="store_true",
                   help="with --new-ca: overwrite the old CA and the named identities' files")


def run(args: argparse.Namespace) -> int:
    from wary.controller.wire.certs import expires, make_dev_certs

    ids = make_dev_certs(
        args.directory,
        args.name,
        hosts=args.host,
        days=args.days,
        ca_days=args.ca_days,
        new_ca=args.new_ca,
        force=args.force,
        renew=args.renew,
        ca_key=args.ca_key,
    )
    for name, ident in ids.items():
        print(f"{name}: {ident.cert} {ident.key} (valid until {expires(ident.cert):%Y-%m-%d %H:%M} UTC)")
    return 0
