"""A development certificate authority and TLS certificates for Zenoh (``wary certs``).

Zenoh's TLS link (rustls) needs X.509 v3 certificates: a CA with ``basicConstraints CA:true`` and
leaf certificates signed by it. Each leaf has one **role**, written into its extended key usage:

* the **router** (identity ``router``, :data:`ROUTER`) is the only TLS *server*: its certificate
  has ``serverAuth`` only and a subjectAltName with the host names and addresses clients dial
  (:data:`DEFAULT_HOSTS` plus ``--host``); rustls checks that name (``verify_name_on_connect``);
* every other identity (``controller``, ``sim``, ``operator``, ``dvrk``, ``perception``, ...) is a
  *client*: ``clientAuth`` only, its identity as the subject's common name and no host names. The
  router's access control knows a client by that common name (``cert_common_names``). A client's
  key therefore cannot stand in for the router: a TLS client refuses a server certificate without
  ``serverAuth``, and there is no host name in it to match.

Files in the output directory (created mode 0700; private keys PKCS#8 PEM, mode 0600 whatever the
umask; certificates 0644)::

    ca.crt  ca.key                 the development CA (``ca.key`` may be kept offline: --ca-key)
    <name>.crt  <name>.key         one leaf per identity, signed by the CA

Nothing here destroys or silently replaces a key. An identity that exists is issued again only
with ``renew`` (a new key and certificate, the router keeping its host names); the CA is made on
the first run only, and a new one only with ``new_ca``, which overwrites nothing without
``force``. A CA certificate without its key, a key without its certificate, or a key that does not
belong to the certificate is an error that names the file.

Leaf certificates are short-lived (:data:`DEFAULT_DAYS`): Zenoh 1.x has no certificate revocation,
so a leaked key is withdrawn by not renewing its certificate, and the router
(``close_link_on_expiration``) drops the link the moment it expires (deploy/README.md, "Withdrawing
a key"). Keys are ECDSA P-256. This is for development and lab use: a site with its own PKI issues
the same roles and common names there. Never commit the ``.key`` files.

Only the standard library is imported at module level (the command line reads the defaults);
``cryptography`` is imported inside the functions.
"""

from __future__ import annotations

import datetime as dt
import ipaddress
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from wary.controller.base.atomic import atomic_write_bytes
from wary.controller.base.errors import InputError

#: The identity whose certificate serves TLS (the Zenoh router); every other identity is a client.
ROUTER = "router"
#: The identities the shipped configurations in ``deploy/zenoh/`` name.
DEFAULT_NAMES: tuple[str, ...] = (ROUTER, "controller", "sim", "operator")
#: Host names and addresses the router's certificate is always valid for; ``--host`` adds to them.
DEFAULT_HOSTS: tuple[str, ...] = ("localhost", "127.0.0.1", "::1")
#: How long a leaf certificate is valid by default, days: the longest a leaked key stays usable.
DEFAULT_DAYS = 30
#: How long the CA certificate is valid by default, days.
DEFAULT_CA_DAYS = 3650
#: Tolerated clock difference between machines: certificates are valid from this long ago.
BACKDATE = dt.timedelta(minutes=5)

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.\-]*$")
_LABEL = r"[A-Za-z0-9]([A-Za-z0-9\-]{0,61}[A-Za-z0-9])?"
_HOST = re.compile(rf"^(?=.{{1,253}}$){_LABEL}(\.{_LABEL})*\.?$")


@dataclass(frozen=True)
class Identity:
    """Paths of one identity's certificate and private key (PEM)."""

    name: str
    cert: Path
    key: Path


def check_name(name: str) -> str:
    """``name`` if it can be an identity (a file name and a common name), else an InputError."""
    if not _NAME.match(name):
        raise InputError(
            f"{name!r} is not a usable identity name (letters, digits, '_', '-', '.')", field="--name"
        )
    if name == "ca":
        raise InputError("'ca' is the authority's own file name; choose another", field="--name")
    return name


def _san(hosts: Sequence[str]):
    from cryptography import x509

    entries: list = []
    for h in dict.fromkeys(hosts):
        try:
            entries.append(x509.IPAddress(ipaddress.ip_address(h)))
        except ValueError:
            if not _HOST.match(h):
                raise InputError(f"{h!r} is not a host name or IP address", field="--host") from None
            entries.append(x509.DNSName(h))
    return x509.SubjectAlternativeName(entries)


def _pem_key(key) -> bytes:
    from cryptography.hazmat.primitives import serialization

    return key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
    )


def _pem_cert(cert) -> bytes:
    from cryptography.hazmat.primitives import serialization

    return cert.public_bytes(serialization.Encoding.PEM)


def _public_der(public_key) -> bytes:
    from cryptography.hazmat.primitives import serialization

    return public_key.public_bytes(serialization.Encoding.DER, serialization.PublicFormat.SubjectPublicKeyInfo)


def _read_cert(path: Path, what: str):
    from cryptography import x509

    try:
        return x509.load_pem_x509_certificate(path.read_bytes())
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read the {what} ({exc})", file=path) from None


def _read_key(path: Path, what: str):
    from cryptography.hazmat.primitives import serialization

    try:
        return serialization.load_pem_private_key(path.read_bytes(), password=None)
    except (OSError, ValueError, TypeError) as exc:
        raise InputError(f"cannot read the {what} ({exc})", file=path) from None


def prepare_directory(directory: str | Path) -> Path:
    """Create ``directory`` mode 0700 (missing parents 0755) whatever the umask; refuse one others may write.

    An existing directory keeps its mode (an installation may open it to its services, 0711),
    but one that group or others may write to is an error: they could replace the files in it.
    """
    directory = Path(directory)
    missing = []
    for p in (directory, *directory.parents):
        if p.exists():
            break
        missing.append(p)
    for p in reversed(missing):
        p.mkdir()
        os.chmod(p, 0o700 if p == directory else 0o755)  # chmod, not mkdir's mode: the umask can't widen it
    if not directory.is_dir():
        raise InputError("is not a directory", file=directory)
    if directory.stat().st_mode & 0o022:
        raise InputError(
            f"group or others may write to this directory (mode {directory.stat().st_mode & 0o777:04o}); "
            f"chmod go-w {directory}", file=directory,
        )
    return directory


@dataclass(frozen=True)
class Authority:
    """A loaded CA: its certificate, its private key and where they came from."""

    cert: object
    key: object
    cert_path: Path
    key_path: Path


def load_ca(cert_path: str | Path, key_path: str | Path) -> Authority:
    """Read a CA certificate and its private key; errors name the file.

    The key must be the certificate's (their public keys are compared), and the certificate must
    be a CA that has not expired.
    """
    from cryptography import x509

    cert_path, key_path = Path(cert_path), Path(key_path)
    cert = _read_cert(cert_path, "CA certificate")
    key = _read_key(key_path, "CA private key")
    if _public_der(cert.public_key()) != _public_der(key.public_key()):
        raise InputError(
            f"this private key does not belong to the CA certificate {cert_path}; "
            "give the CA's own key (--ca-key FILE)", file=key_path,
        )
    try:
        is_ca = cert.extensions.get_extension_for_class(x509.BasicConstraints).value.ca
    except x509.ExtensionNotFound:
        is_ca = False
    if not is_ca:
        raise InputError("is not a CA certificate (basicConstraints CA:true)", file=cert_path)
    if cert.not_valid_after_utc <= dt.datetime.now(dt.UTC):
        raise InputError(
            f"the CA certificate expired on {cert.not_valid_after_utc:%Y-%m-%d %H:%M} UTC; --new-ca --force "
            "starts over", file=cert_path,
        )
    return Authority(cert, key, cert_path, key_path)


def make_ca(directory: str | Path, *, days: float = DEFAULT_CA_DAYS, common_name: str = "wary development CA",
            force: bool = False) -> Identity:
    """Create ``ca.crt``/``ca.key`` in ``directory``; returns their paths. ``days``: validity.

    Refuses to overwrite an existing ``ca.crt`` or ``ca.key`` unless ``force``.
    """
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import NameOID

    directory = prepare_directory(directory)
    out = Identity("ca", directory / "ca.crt", directory / "ca.key")
    if not force:
        for path in (out.cert, out.key):
            if path.exists():
                raise InputError(
                    "exists: a new CA would replace it and every certificate it signed would stop "
                    "verifying; add --force to do that", file=path,
                )
    key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, common_name)])
    now = dt.datetime.now(dt.UTC)
    cert = (
        x509.CertificateBuilder()
        .subject_name(name)
        .issuer_name(name)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - BACKDATE)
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
    atomic_write_bytes(out.key, _pem_key(key), mode=0o600)  # never readable by others, not even briefly
    atomic_write_bytes(out.cert, _pem_cert(cert), mode=0o644)
    return out


def is_router(name: str) -> bool:
    """True for the identity whose certificate serves TLS (the router)."""
    return name == ROUTER


def certificate_hosts(cert) -> list[str]:
    """The DNS names and IP addresses of a certificate's subjectAltName, in order (empty without one)."""
    from cryptography import x509

    try:
        san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    except x509.ExtensionNotFound:
        return []
    return [str(v) for v in san.get_values_for_type(x509.DNSName)] + [
        str(v) for v in san.get_values_for_type(x509.IPAddress)
    ]


def issue(ca: Authority, directory: str | Path, name: str, *, hosts: Sequence[str] = (),
          days: float = DEFAULT_DAYS) -> Identity:
    """Write ``<name>.crt``/``<name>.key`` (a new key; CN = ``name``) signed by ``ca``, replacing any.

    The router (:func:`is_router`) gets ``serverAuth`` and the subjectAltName
    :data:`DEFAULT_HOSTS` + ``hosts``; every other identity ``clientAuth`` and no host names.
    ``days``: validity (may be a fraction). Callers decide whether replacing is allowed.
    """
    from cryptography import x509
    from cryptography.hazmat.primitives import hashes
    from cryptography.hazmat.primitives.asymmetric import ec
    from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

    directory = Path(directory)
    check_name(name)
    if not days > 0:
        raise InputError(f"expected a positive number of days, got {days}", field="--days")
    key = ec.generate_private_key(ec.SECP256R1())
    now = dt.datetime.now(dt.UTC)
    server = is_router(name)
    builder = (
        x509.CertificateBuilder()
        .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, name)]))
        .issuer_name(ca.cert.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - BACKDATE)
        .not_valid_after(min(now + dt.timedelta(days=days), ca.cert.not_valid_after_utc))
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(
            x509.KeyUsage(
                digital_signature=True, content_commitment=False, key_encipherment=False,
                data_encipherment=False, key_agreement=False, key_cert_sign=False, crl_sign=False,
                encipher_only=False, decipher_only=False,
            ),
            critical=True,
        )
        .add_extension(
            x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH if server else ExtendedKeyUsageOID.CLIENT_AUTH]),
            critical=True,
        )
        .add_extension(x509.AuthorityKeyIdentifier.from_issuer_public_key(ca.key.public_key()), critical=False)
    )
    if server:
        builder = builder.add_extension(_san([*DEFAULT_HOSTS, *hosts]), critical=False)
    cert = builder.sign(ca.key, hashes.SHA256())
    out = Identity(name, directory / f"{name}.crt", directory / f"{name}.key")
    atomic_write_bytes(out.key, _pem_key(key), mode=0o600)
    atomic_write_bytes(out.cert, _pem_cert(cert), mode=0o644)
    return out


def _authority(directory: Path, ca_key: str | Path | None) -> Authority | None:
    """The CA of ``directory`` (its key from ``ca_key`` if given); None if there is none at all."""
    cert_path, key_path = directory / "ca.crt", directory / "ca.key"
    if ca_key is not None:
        if not cert_path.is_file():
            raise InputError("missing: --ca-key needs the CA's certificate beside the identities", file=cert_path)
        return load_ca(cert_path, ca_key)
    if cert_path.is_file() and key_path.is_file():
        return load_ca(cert_path, key_path)
    if cert_path.is_file():
        raise InputError(
            "the CA's private key is not here (kept offline?): give it with --ca-key FILE; "
            "--new-ca starts a new CA", file=key_path,
        )
    if key_path.exists():
        raise InputError(
            f"missing beside {key_path.name}: restore it; --new-ca --force starts over and discards this key",
            file=cert_path,
        )
    return None


def issued_names(directory: str | Path) -> list[str]:
    """The identities that have a certificate in ``directory`` (``<name>.crt`` other than ``ca.crt``)."""
    return sorted(p.stem for p in Path(directory).glob("*.crt") if p.stem != "ca" and _NAME.match(p.stem))


def make_dev_certs(
    directory: str | Path,
    names: Sequence[str] | None = None,
    *,
    hosts: Sequence[str] = (),
    days: float = DEFAULT_DAYS,
    ca_days: float = DEFAULT_CA_DAYS,
    new_ca: bool = False,
    force: bool = False,
    renew: bool = False,
    ca_key: str | Path | None = None,
) -> dict[str, Identity]:
    """The CA of ``directory`` (made on the first run) and one certificate per identity in ``names``.

    Parameters
    ----------
    directory: the output directory (created 0700). names: identities to issue; default
        :data:`DEFAULT_NAMES`, or with ``renew`` every identity already in ``directory``.
    hosts: host names or addresses the router's certificate is valid for besides :data:`DEFAULT_HOSTS`.
    days: leaf validity, days. ca_days: validity of a new CA, days.
    new_ca: make a new CA; with ``force`` it may overwrite ``ca.crt``/``ca.key`` and the identities' files.
    renew: issue identities that exist again (a new key and certificate each); the router keeps the
        host names of its old certificate.
    ca_key: the CA's private key, where it is kept outside ``directory``.

    Returns the identities by name, with ``"ca"`` for the authority. Raises InputError (naming the
    file or option) before writing anything when a file would be replaced without being asked to.
    """
    directory = Path(directory)
    if not days > 0:
        raise InputError(f"expected a positive number of days, got {days}", field="--days")
    if not ca_days > 0:
        raise InputError(f"expected a positive number of days, got {ca_days}", field="--ca-days")
    if force and not new_ca:
        raise InputError("--force only goes with --new-ca (use --renew to issue an identity again)", field="--force")
    if new_ca and (renew or ca_key is not None):
        raise InputError("a new CA renews nothing and needs no --ca-key", field="--new-ca")
    if names is None:
        names = issued_names(directory) if renew and directory.is_dir() else DEFAULT_NAMES
        if not names:
            raise InputError("holds no identity to renew", file=directory)
    names = list(dict.fromkeys(check_name(n) for n in names))
    if hosts and not any(is_router(n) for n in names):
        raise InputError(f"host names go into the {ROUTER!r} certificate only; add --name {ROUTER}", field="--host")
    _san([*DEFAULT_HOSTS, *hosts])  # a bad --host is an error before anything is written
    directory = prepare_directory(directory)

    from cryptography.exceptions import InvalidSignature

    ca = None if new_ca else _authority(directory, ca_key)
    if renew and ca is None:
        raise InputError("no CA here to renew with", file=directory / "ca.crt")
    old_hosts: dict[str, list[str]] = {}
    for n in names:
        crt, key = directory / f"{n}.crt", directory / f"{n}.key"
        exists = [p for p in (crt, key) if p.exists()]
        if renew:
            if not crt.is_file():
                raise InputError("no certificate to renew; leave out --renew to issue it", file=crt)
            old = _read_cert(crt, "certificate")
            try:
                old.verify_directly_issued_by(ca.cert)
            except (ValueError, TypeError, InvalidSignature):
                raise InputError(f"was not issued by the CA in {directory}", file=crt) from None
            if is_router(n):
                old_hosts[n] = certificate_hosts(old)
        elif exists and not (new_ca and force):
            hint = "add --force to replace it with the new CA" if new_ca else "--renew issues a new key and certificate"
            raise InputError(f"exists: {n!r} is already issued; {hint}", file=exists[0])

    if ca is None:
        made = make_ca(directory, days=ca_days, force=force)
        ca = load_ca(made.cert, made.key)
        out = {"ca": made}
    else:
        out = {"ca": Identity("ca", ca.cert_path, ca.key_path)}
    for n in names:
        extra = [*old_hosts.get(n, []), *hosts] if is_router(n) else []
        out[n] = issue(ca, directory, n, hosts=[h for h in extra if h not in DEFAULT_HOSTS], days=days)
    return out


def common_name(cert_path: str | Path) -> str:
    """The subject common name of a PEM certificate (what the router's ACL matches)."""
    from cryptography.x509.oid import NameOID

    cert = _read_cert(Path(cert_path), "certificate")
    attrs = cert.subject.get_attributes_for_oid(NameOID.COMMON_NAME)
    return str(attrs[0].value) if attrs else ""


def expires(cert_path: str | Path) -> dt.datetime:
    """When a PEM certificate stops being valid (UTC)."""
    return _read_cert(Path(cert_path), "certificate").not_valid_after_utc
