"""``wary certs``: roles in the certificates, and no key is ever destroyed or silently replaced.

Each case of issue 18's finding 3 (and 4, 5) runs the real command line (``wary.controller.cli.main``)
on a temporary directory and checks the exit status, that the error names the file, and that every
file is byte for byte what it was.
"""

from __future__ import annotations

import os
import stat

import pytest
from cryptography import x509
from cryptography.x509.oid import ExtendedKeyUsageOID
from wary.controller.cli import main
from wary.controller.wire.certs import DEFAULT_HOSTS, common_name


def load(path) -> x509.Certificate:
    return x509.load_pem_x509_certificate(path.read_bytes())


def snapshot(directory) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir()) if p.is_file()}


def eku(cert: x509.Certificate) -> set:
    return set(cert.extensions.get_extension_for_class(x509.ExtendedKeyUsage).value)


def hosts(cert: x509.Certificate) -> list[str]:
    try:
        san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    except x509.ExtensionNotFound:
        return []
    return [*san.get_values_for_type(x509.DNSName), *(str(ip) for ip in san.get_values_for_type(x509.IPAddress))]


def test_only_the_router_is_a_server_and_clients_carry_no_host_names(tmp_path):
    assert main(["certs", str(tmp_path), "--host", "robot.lab", "--host", "10.0.0.7"]) == 0
    ca = load(tmp_path / "ca.crt")
    assert ca.extensions.get_extension_for_class(x509.BasicConstraints).value.ca
    router = load(tmp_path / "router.crt")
    router.verify_directly_issued_by(ca)
    assert eku(router) == {ExtendedKeyUsageOID.SERVER_AUTH}
    assert hosts(router) == ["localhost", "robot.lab", "127.0.0.1", "::1", "10.0.0.7"]  # --host adds
    for name in ("controller", "sim", "operator"):
        leaf = load(tmp_path / f"{name}.crt")
        leaf.verify_directly_issued_by(ca)
        assert common_name(tmp_path / f"{name}.crt") == name
        assert eku(leaf) == {ExtendedKeyUsageOID.CLIENT_AUTH}, name
        assert hosts(leaf) == [], name
        assert not leaf.extensions.get_extension_for_class(x509.BasicConstraints).value.ca


def test_default_host_names_without_host(tmp_path):
    assert main(["certs", str(tmp_path), "--name", "router"]) == 0
    assert hosts(load(tmp_path / "router.crt")) == ["localhost", *DEFAULT_HOSTS[1:]]


def test_host_without_the_router_is_an_error(tmp_path, capsys):
    assert main(["certs", str(tmp_path), "--name", "dvrk", "--host", "robot.lab"]) == 2
    assert "--host" in capsys.readouterr().err
    assert not tmp_path.joinpath("ca.key").exists()


def test_the_ca_is_reused_and_an_issued_identity_is_never_replaced_without_renew(tmp_path, capsys):
    assert main(["certs", str(tmp_path)]) == 0
    before = snapshot(tmp_path)
    assert main(["certs", str(tmp_path), "--name", "dvrk", "--name", "perception"]) == 0
    after = snapshot(tmp_path)
    assert {k: after[k] for k in before} == before  # CA and the first identities untouched
    load(tmp_path / "dvrk.crt").verify_directly_issued_by(load(tmp_path / "ca.crt"))
    capsys.readouterr()
    assert main(["certs", str(tmp_path), "--name", "controller"]) == 2
    err = capsys.readouterr().err
    assert "controller.crt" in err and "--renew" in err
    assert snapshot(tmp_path) == after


def test_renew_issues_a_new_key_and_the_router_keeps_its_host_names(tmp_path):
    assert main(["certs", str(tmp_path), "--host", "robot.lab"]) == 0
    before = snapshot(tmp_path)
    assert main(["certs", str(tmp_path), "--renew", "--name", "router", "--name", "sim"]) == 0
    after = snapshot(tmp_path)
    for name in ("router", "sim"):
        assert after[f"{name}.key"] != before[f"{name}.key"] and after[f"{name}.crt"] != before[f"{name}.crt"]
        assert (tmp_path / f"{name}.key").stat().st_mode & 0o777 == 0o600
    for name in ("ca.crt", "ca.key", "controller.crt", "controller.key", "operator.crt", "operator.key"):
        assert after[name] == before[name], name
    assert "robot.lab" in hosts(load(tmp_path / "router.crt"))
    assert main(["certs", str(tmp_path), "--renew"]) == 0  # every identity in DIR
    renewed = snapshot(tmp_path)
    assert all(renewed[f"{n}.key"] != after[f"{n}.key"] for n in ("router", "controller", "sim", "operator"))
    assert main(["certs", str(tmp_path), "--renew", "--name", "dvrk"]) == 2  # nothing to renew
    assert snapshot(tmp_path) == renewed


def test_a_ca_certificate_without_its_key_needs_ca_key(tmp_path, capsys):
    certs, offline = tmp_path / "certs", tmp_path / "offline"
    assert main(["certs", str(certs)]) == 0
    offline.mkdir()
    os.replace(certs / "ca.key", offline / "ca.key")  # as deploy/README.md advises
    before = snapshot(certs)
    capsys.readouterr()
    assert main(["certs", str(certs), "--name", "dvrk"]) == 2
    err = capsys.readouterr().err
    assert "ca.key" in err and "--ca-key" in err
    assert snapshot(certs) == before  # no new CA, ca.crt not overwritten
    assert main(["certs", str(certs), "--name", "dvrk", "--ca-key", str(offline / "ca.key")]) == 0
    load(certs / "dvrk.crt").verify_directly_issued_by(load(certs / "ca.crt"))
    assert not (certs / "ca.key").exists()  # the offline key is not copied in
    assert main(["certs", str(certs), "--renew", "--name", "sim", "--ca-key", str(offline / "ca.key")]) == 0


def test_a_key_that_does_not_match_the_ca_certificate_is_an_error(tmp_path, capsys):
    certs, other = tmp_path / "certs", tmp_path / "other"
    assert main(["certs", str(certs), "--name", "sim"]) == 0
    assert main(["certs", str(other), "--name", "sim"]) == 0
    before = snapshot(certs)
    capsys.readouterr()
    assert main(["certs", str(certs), "--name", "dvrk", "--ca-key", str(other / "ca.key")]) == 2
    assert str(other / "ca.key") in capsys.readouterr().err
    (certs / "ca.key").write_bytes((other / "ca.key").read_bytes())  # a mismatched key in DIR itself
    before["ca.key"] = (certs / "ca.key").read_bytes()
    assert main(["certs", str(certs), "--name", "dvrk"]) == 2
    err = capsys.readouterr().err
    assert "ca.key" in err and "does not belong" in err
    assert snapshot(certs) == before


def test_a_ca_key_without_its_certificate_is_an_error(tmp_path, capsys):
    assert main(["certs", str(tmp_path), "--name", "sim"]) == 0
    (tmp_path / "ca.crt").unlink()
    before = snapshot(tmp_path)
    capsys.readouterr()
    assert main(["certs", str(tmp_path), "--name", "dvrk"]) == 2
    assert "ca.crt" in capsys.readouterr().err
    assert snapshot(tmp_path) == before  # the old CA key is kept


def test_new_ca_refuses_to_overwrite_without_force(tmp_path, capsys):
    assert main(["certs", str(tmp_path)]) == 0
    before = snapshot(tmp_path)
    capsys.readouterr()
    assert main(["certs", str(tmp_path), "--new-ca"]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["certs", str(tmp_path), "--force"]) == 2  # --force alone is not a way to start over
    assert main(["certs", str(tmp_path), "--name", "dvrk", "--new-ca"]) == 2
    assert snapshot(tmp_path) == before
    assert main(["certs", str(tmp_path), "--new-ca", "--force"]) == 0
    after = snapshot(tmp_path)
    assert after["ca.crt"] != before["ca.crt"] and after["ca.key"] != before["ca.key"]
    load(tmp_path / "controller.crt").verify_directly_issued_by(load(tmp_path / "ca.crt"))


def test_fresh_directory_in_a_fresh_place_starts_a_ca_with_new_ca(tmp_path):
    assert main(["certs", str(tmp_path / "d"), "--new-ca", "--name", "sim"]) == 0
    assert (tmp_path / "d" / "ca.key").is_file()


def test_modes_whatever_the_umask(tmp_path):
    old = os.umask(0)
    try:
        assert main(["certs", str(tmp_path / "etc" / "certs")]) == 0
    finally:
        os.umask(old)
    certs = tmp_path / "etc" / "certs"
    assert stat.S_IMODE(certs.stat().st_mode) == 0o700
    assert stat.S_IMODE((tmp_path / "etc").stat().st_mode) == 0o755  # a created parent: not world-writable
    for p in certs.iterdir():
        assert stat.S_IMODE(p.stat().st_mode) == (0o600 if p.suffix == ".key" else 0o644), p.name


def test_a_directory_others_may_write_to_is_refused(tmp_path, capsys):
    open_dir = tmp_path / "certs"
    open_dir.mkdir()
    open_dir.chmod(0o777)
    assert main(["certs", str(open_dir)]) == 2
    assert "chmod go-w" in capsys.readouterr().err
    assert list(open_dir.iterdir()) == []


def test_bad_options_are_one_line_errors(tmp_path, capsys):
    assert main(["certs", str(tmp_path), "--name", "../evil"]) == 2
    assert main(["certs", str(tmp_path), "--name", "ca"]) == 2
    assert main(["certs", str(tmp_path), "--days", "0"]) == 2
    assert main(["certs", str(tmp_path), "--name", "router", "--host", "not a host!"]) == 2
    err = capsys.readouterr().err
    assert "--name" in err and "--days" in err and "--host" in err
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "ca.crt").write_text("not a certificate")
    (tmp_path / "ca.key").write_text("not a key")
    assert main(["certs", str(tmp_path), "--name", "x"]) == 2
    assert "ca.crt" in capsys.readouterr().err


@pytest.mark.parametrize("days", [1, 30])
def test_leaf_lifetime_is_days_and_never_outlives_the_ca(tmp_path, days):
    assert main(["certs", str(tmp_path), "--name", "sim", "--days", str(days), "--ca-days", "10"]) == 0
    leaf, ca = load(tmp_path / "sim.crt"), load(tmp_path / "ca.crt")
    span = (leaf.not_valid_after_utc - leaf.not_valid_before_utc).total_seconds() / 86400
    assert leaf.not_valid_after_utc <= ca.not_valid_after_utc
    assert span == pytest.approx(min(days, 10), abs=0.01)
