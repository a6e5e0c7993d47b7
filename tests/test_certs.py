"""``wary certs``: a development CA and per-identity certificates that Zenoh's TLS accepts."""

from __future__ import annotations

from cryptography import x509
from wary.controller.cli import main
from wary.controller.wire.certs import common_name


def load(path) -> x509.Certificate:
    return x509.load_pem_x509_certificate(path.read_bytes())


def test_issues_identities_signed_by_one_ca_and_reuses_it(tmp_path, capsys):
    assert main(["certs", str(tmp_path), "--name", "controller", "--host", "robot.lab", "--host", "10.0.0.7"]) == 0
    ca = load(tmp_path / "ca.crt")
    leaf = load(tmp_path / "controller.crt")
    leaf.verify_directly_issued_by(ca)
    assert common_name(tmp_path / "controller.crt") == "controller"
    san = leaf.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    assert set(san.get_values_for_type(x509.DNSName)) == {"controller", "robot.lab"}
    assert [str(ip) for ip in san.get_values_for_type(x509.IPAddress)] == ["10.0.0.7"]
    assert ca.extensions.get_extension_for_class(x509.BasicConstraints).value.ca
    assert (tmp_path / "controller.key").stat().st_mode & 0o777 == 0o600
    ca_bytes = (tmp_path / "ca.crt").read_bytes()
    assert main(["certs", str(tmp_path), "--name", "operator"]) == 0
    assert (tmp_path / "ca.crt").read_bytes() == ca_bytes  # the CA is reused ...
    load(tmp_path / "operator.crt").verify_directly_issued_by(ca)
    assert main(["certs", str(tmp_path), "--name", "operator", "--new-ca"]) == 0
    assert (tmp_path / "ca.crt").read_bytes() != ca_bytes  # ... unless told otherwise
    assert "operator:" in capsys.readouterr().out


def test_bad_options_are_one_line_errors(tmp_path, capsys):
    assert main(["certs", str(tmp_path), "--name", "../evil"]) == 2
    assert main(["certs", str(tmp_path), "--name", "ca"]) == 2
    assert main(["certs", str(tmp_path), "--days", "0"]) == 2
    err = capsys.readouterr().err
    assert "--name" in err and "--days" in err
    (tmp_path / "ca.crt").write_text("not a certificate")
    (tmp_path / "ca.key").write_text("not a key")
    assert main(["certs", str(tmp_path), "--name", "x"]) == 2
    assert "ca.crt" in capsys.readouterr().err
