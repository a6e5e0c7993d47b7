"""The systemd units in deploy/systemd: valid for systemd, and their ExecStart lines are valid wary commands
naming the shipped configurations."""

from __future__ import annotations

import configparser
import json
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import zenoh
from wary.controller.cli import COMMAND_MODULES, build_parser

from tests.support.deploy_harness import DEPLOY, ROOT

UNITS = sorted((ROOT / "deploy" / "systemd").glob("*.service"))
EXPECTED = {"wary-router.service": "router", "wary-sim.service": "sim", "wary-controller.service": "run"}


def unit(path: Path) -> configparser.ConfigParser:
    cp = configparser.ConfigParser(strict=False, interpolation=None, comment_prefixes=("#", ";"))
    cp.optionxform = str  # keys are case-sensitive
    cp.read_string(path.read_text())
    return cp


def test_the_three_units_are_shipped():
    assert {p.name for p in UNITS} == set(EXPECTED)


@pytest.mark.parametrize("path", UNITS, ids=lambda p: p.name)
def test_exec_start_is_a_wary_command_with_a_shipped_config(path):
    argv = shlex.split(unit(path)["Service"]["ExecStart"])
    assert argv[0] == "/opt/wary/bin/wary"
    command = argv[1]
    assert command == EXPECTED[path.name]
    config = argv[argv.index("--config") + 1]
    assert config.startswith("/etc/wary/zenoh/") and (DEPLOY / Path(config).name).is_file(), config
    if command not in COMMAND_MODULES:
        pytest.skip(f"'wary {command}' is not on this branch yet")
    args = build_parser().parse_args(argv[1:])
    assert args.config == config


#: Each unit's identity: its certificate and key, and its own system user ``wary-<identity>``.
IDENTITY = {"wary-router.service": "router", "wary-sim.service": "sim", "wary-controller.service": "controller"}


@pytest.mark.parametrize("path", UNITS, ids=lambda p: p.name)
def test_units_run_unprivileged_in_etc_wary_and_restart_on_failure(path):
    service = unit(path)["Service"]
    assert service["WorkingDirectory"] == "/etc/wary"
    assert service["Restart"] == "on-failure"
    assert service["NoNewPrivileges"] == "yes" and service["ProtectSystem"] == "strict"


@pytest.mark.parametrize("path", UNITS, ids=lambda p: p.name)
def test_each_service_runs_as_its_own_user_and_uses_only_its_own_key(path):
    service = unit(path)["Service"]
    identity = IDENTITY[path.name]
    assert service["User"] == f"wary-{identity}" and service["Group"] == f"wary-{identity}"
    argv = shlex.split(service["ExecStart"])
    config = zenoh.Config.from_file(str(DEPLOY / Path(argv[argv.index("--config") + 1]).name))
    tls = json.loads(config.get_json("transport/link/tls"))
    keys = {v for k, v in tls.items() if k.endswith("private_key") and v}
    assert keys == {f"certs/{identity}.key"}, keys


def test_no_two_services_share_a_user():
    users = [unit(p)["Service"]["User"] for p in UNITS]
    assert len(set(users)) == len(users) and "root" not in users


@pytest.mark.skipif(shutil.which("systemd-analyze") is None, reason="systemd-analyze is not installed")
def test_systemd_accepts_the_units(tmp_path):
    wary = Path(sys.executable).with_name("wary")
    for path in UNITS:  # systemd checks that the binary exists: point at this environment's
        (tmp_path / path.name).write_text(path.read_text().replace("/opt/wary/bin/wary", str(wary)))
    result = subprocess.run(
        ["systemd-analyze", "verify", *(str(tmp_path / p.name) for p in UNITS)],
        capture_output=True, text=True, timeout=60,
    )
    assert result.returncode == 0 and (result.stdout + result.stderr).strip() == "", result.stdout + result.stderr
