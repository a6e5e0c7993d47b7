"""A development certificate authority and TLS certificates for Zenoh (``wary certs``).

Zenoh's TLS link (rustls) needs X.509 v3 certificates: a CA with ``basicConstraints CA:true``, and
leaf certificates whose subjectAltName lists every host name or IP address peers dial (rustls
checks the SAN, not the common name, when ``verify_name_on_connect`` is on). The router's access
control identifies a peer of a mutual-TLS link by its certificate's **common name**
(``cert_common_names`` in ``access_control.subjects``), so each role gets its own certificate:
``router``, ``controller``, ``sim`` (or the dVRK's bridge), ``operator``.

Files written into the output directory (private keys are PKCS#8 PEM, mode 0600)::

    ca.crt  ca.key                 the development CA (reused if present)
    <name>.crt  <name>.key         one leaf per identity, CN = <name>, signed by the CA

Keys are ECDSA P-256. This is for development and lab use: a site with its own PKI should issue
the certificates there, with the same common names. Never commit the ``.key`` files.
"""

from __future__ import annotations

import datetime as dt
import ipaddress
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from wary.controller.base.atomic import atomic_write_bytes
from wary.controller.base.errors import InputError

#: The identities the shipped configurations in ``deploy/zenoh/`` name.
DEFAULT_NAMES: tuple[str, ...] = ("router", "controller", "sim", "operator")
#: Host names and addresses every certificate is valid for by default.
DEFAULT_HOSTS: tuple[str, ...] = ("localhost", "127.0.0.1", "::1")
#: How long the certificates are valid by default, days.
DEFAULT_DAYS = 365

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")


@dataclass(frozen=True)
class Identity:
    """Paths of one identity's certificate and private key (PEM)."""

    name: str
    cert: Path
    key: Path


def _check_name(name: str) -> str:
    if not _NAME.match(name):
        raise InputError(
            f"{name!r} is not a usable identity name (letters, digits, '_', '-', '.')", field="--name"
        )
    return name


def _san(hosts: Sequence[str], name: str):
    from cryptography import x509

    entries: list = []
    seen: set[str] = set()
    for h in (name, *hosts):
        if h in seen:
            continue
        seen.add(h)
        try:
            entries.append(x509.IPAddress(ipaddress.ip_address(h)))
        except ValueError:
            try:
                entries.append(x509.DNSName(h))
            except ValueError as exc:
                raise InputError(f"{h!r} is not a host name or IP address ({exc})", field="--host") from None
    return x509.SubjectAlternativeName(entries)


def _write_key(path: Path, key) -> None:
    from cryptography.hazmat.primitives import serialization

    pem = key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
    )
    atomic_write_bytes(path, pem, mode=0o600)  # never readable by others, not even briefly


def _write_cert(path: Path, cert) -> None:
    from cryptography.hazmat.primitives import serialization

    atomic_write_bytes(path, cert.public_bytes(serialization.Encoding.PEM), mode=0o644)


def _load_ca(directory: Path):
    from cryptography import x509
    from cryptography.hazmat.primitives import serialization

    cert_path, key_path = directory / "ca.crt", directory / "ca.key"
    try:
        cert = x509.load_pem_x509_certificate(cert_path.read_bytes())
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read the CA certificate ({exc})", file=cert_path) from None
    try:
        key = serialization.load_pem_private_key(key_path.read_bytes(), password=None)
    except (OSError, ValueError, TypeError) as exc:
        raise InputError(f"cannot read the CA private key ({exc})", file=key_path) from None
    return cert, key


def make_ca(directory: str | Path, *, days: int = DEFAULT_DAYS, common_name: str = "wary development CA") -> Identity:
    """Create ``ca.crt``/``ca.key`` in ``directory``; returns their paths. ``days``: validity."""
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    directory = Path(directory)
    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, common_name)])
    now = dt.datetime.now(dt.UTC)
    cert = (
        x509.CertificateBuilder()
        .subject_name(name)
        .issuer_name(name)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5))
        .not_valid_after(now + dt.timedelta(days=days))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(
            x509.KeyUsage(
                digital_signature=True, content_commitment=False, key_encipherment=False,
                data_encipherment=False, key_agreement=False, key_cert_sign=True, crl_sign=True,
                encipher_only=False, decipher_only=False,
            ),
            critical=True,
        )
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
        .sign(key, hashes.SHA256())
    )
    out = Identity("ca", directory / "ca.crt", directory / "ca.key")
    _write_key(out.key, key)
    _write_cert(out.cert, cert)
    return out


def make_identity(
    directory: str | Path, name: str, *, hosts: Sequence[str] = DEFAULT_HOSTS, days: int = DEFAULT_DAYS
) -> Identity:
    """Create ``<name>.crt``/``<name>.key`` (CN = ``name``) signed by the CA in ``directory``.

    The certificate is valid for TLS servers and clients alike (a Zenoh node both listens and
    connects) and for the host names/addresses ``hosts`` plus ``name`` itself.
    """
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    directory = Path(directory)
    _check_name(name)
    if name == "ca":
        raise InputError("'ca' is the authority's own file name; choose another", field="--name")
    ca_cert, ca_key = _load_ca(directory)
    key = ec.generate_private_key(ec.SECP256R1())
    now = dt.datetime.now(dt.UTC)
    cert = (
        x509.CertificateBuilder()
        .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, name)]))
        .issuer_name(ca_cert.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5))
        .not_valid_after(now + dt.timedelta(days=days))
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(
            x509.KeyUsage(
                digital_signature=True, content_commitment=False, key_encipherment=False,
                data_encipherment=False, key_agreement=True, key_cert_sign=False, crl_sign=False,
                encipher_only=False, decipher_only=False,
            ),
            critical=True,
        )
        .add_extension(
            x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]),
            critical=False,
        )
        .add_extension(_san(hosts, name), critical=False)
        .add_extension(
            x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()), critical=False
        )
        .sign(ca_key, hashes.SHA256())
    )
    out = Identity(name, directory / f"{name}.crt", directory / f"{name}.key")
    _write_key(out.key, key)
    _write_cert(out.cert, cert)
    return out


def make_dev_certs(
    directory: str | Path,
    names: Sequence[str] = DEFAULT_NAMES,
    *,
    hosts: Sequence[str] = DEFAULT_HOSTS,
    days: int = DEFAULT_DAYS,
    new_ca: bool = False,
) -> dict[str, Identity]:
    """A CA (created unless one is already in ``directory``, or ``new_ca``) and one identity per name.

    Returns the identities by name, with ``"ca"`` for the authority.
    """
    directory = Path(directory)
    if not days > 0:
        raise InputError(f"expected a positive number of days, got {days}", field="--days")
    for n in names:
        _check_name(n)
    directory.mkdir(parents=True, exist_ok=True)
    if new_ca or not (directory / "ca.crt").is_file() or not (directory / "ca.key").is_file():
        ca = make_ca(directory, days=days)
    else:
        ca = Identity("ca", directory / "ca.crt", directory / "ca.key")
        _load_ca(directory)
    out = {"ca": ca}
    for n in names:
        out[n] = make_identity(directory, n, hosts=hosts, days=days)
    return out


def common_name(cert_path: str | Path) -> str:
    """The subject common name of a PEM certificate (what the router's ACL matches)."""
    from cryptography import x509
    from cryptography.x509.oid import NameOID

    path = Path(cert_path)
    try:
        cert = x509.load_pem_x509_certificate(path.read_bytes())
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read the certificate ({exc})", file=path) from None
    attrs = cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)
    return str(attrs[0].value) if attrs else ""
