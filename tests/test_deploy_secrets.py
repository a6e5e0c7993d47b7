"""Secret files named by a Zenoh configuration: the usrpwd router refuses an empty or readable
``users.txt``, and every node refuses a private key that group or others may read (issue 18, finding 5).

The router is the real command line (``wary router --config deploy/zenoh/router-usrpwd.json5``) in
a working directory laid out as deploy/README.md describes (``certs/``, ``users.txt``); it must exit
with status 2 before it opens anything, naming the file and the fix.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from wary.controller.base.errors import InputError
from wary.controller.cli import main
from wary.controller.wire.certs import make_dev_certs
from wary.controller.wire.session import check_password_file, zenoh_config

from tests.support.deploy_harness import DEPLOY, working_directory


@pytest.fixture
def site(tmp_path):
    make_dev_certs(tmp_path / "certs")
    users = tmp_path / "users.txt"
    users.write_text("sim:a\ncontroller:b\noperator:c\n")
    users.chmod(0o600)
    return tmp_path


def router(site, capsys, config="router-usrpwd.json5") -> tuple[int, str]:
    with working_directory(site):
        code = main(["router", "--config", str(DEPLOY / config), "--listen", "tls/127.0.0.1:0"])
    return code, capsys.readouterr().err


@pytest.mark.parametrize("content", ["", "\n\n", "   \n"])
def test_an_empty_users_txt_stops_the_router(site, capsys, content):
    (site / "users.txt").write_text(content)
    code, err = router(site, capsys)
    assert code == 2
    assert "users.txt" in err and "without a password" in err and "user:password" in err


@pytest.mark.parametrize("mode", [0o644, 0o640, 0o604, 0o660])
def test_a_users_txt_others_may_read_stops_the_router(site, capsys, mode):
    (site / "users.txt").chmod(mode)
    code, err = router(site, capsys)
    assert code == 2
    assert "users.txt" in err and f"mode {mode:04o}" in err and "chmod 0600" in err


def test_a_missing_or_malformed_users_txt_stops_the_router(site, capsys):
    (site / "users.txt").write_text("sim:a\njust-a-name\n")
    code, err = router(site, capsys)
    assert code == 2 and "users.txt" in err and "line 2" in err
    (site / "users.txt").unlink()
    code, err = router(site, capsys)
    assert code == 2 and "users.txt" in err and "not found" in err


@pytest.mark.parametrize("config", ["router.json5", "router-usrpwd.json5"])
def test_a_readable_router_key_stops_the_router(site, capsys, config):
    (site / "certs" / "router.key").chmod(0o640)
    code, err = router(site, capsys, config)
    assert code == 2 and "router.key" in err and "listen_private_key" in err


@pytest.mark.parametrize("name", ["controller", "sim", "operator"])
def test_a_client_refuses_its_own_key_when_others_may_read_it(site, name):
    (site / "certs" / f"{name}.key").chmod(0o644)
    with working_directory(site), pytest.raises(InputError, match=rf"{name}\.key.*connect_private_key"):
        zenoh_config(["tls/127.0.0.1:1"], (), DEPLOY / f"{name}.json5")
    (site / "certs" / f"{name}.key").chmod(0o600)
    with working_directory(site):
        zenoh_config(["tls/127.0.0.1:1"], (), DEPLOY / f"{name}.json5")


def test_a_good_users_txt_passes(site):
    assert check_password_file(site / "users.txt") == site / "users.txt"


def test_the_router_process_exits_2_naming_the_file(site):
    (site / "users.txt").chmod(0o644)
    done = subprocess.run(
        [sys.executable, "-m", "wary", "router", "--config", str(DEPLOY / "router-usrpwd.json5"),
         "--listen", "tls/127.0.0.1:0"],
        cwd=site, capture_output=True, text=True, timeout=60, env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    assert done.returncode == 2, done.stderr
    assert "users.txt" in done.stderr and "chmod 0600" in done.stderr
    assert "listening" not in done.stdout
