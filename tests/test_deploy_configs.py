"""The shipped Zenoh configurations load in Zenoh 1.x and say what deploy/README.md says they do."""

from __future__ import annotations

import json

import pytest
import zenoh
from wary.controller.wire import keys

from tests.support.deploy_harness import DEPLOY, ROOT

ROUTERS = ("router.json5", "router-usrpwd.json5")
CLIENTS = ("controller.json5", "sim.json5", "operator.json5")


def get(config, path: str):
    return json.loads(config.get_json(path))


def load(name: str):
    return zenoh.Config.from_file(str(DEPLOY / name))  # unknown keys are an error in Zenoh 1.x


def puts_allowed(acl: dict, subject: str) -> set[str]:
    rules = {r["id"]: r for r in acl["rules"]}
    out: set[str] = set()
    for policy in acl["policies"]:
        if subject not in policy["subjects"]:
            continue
        for rid in policy["rules"]:
            r = rules[rid]
            if r["permission"] == "allow" and "put" in r["messages"] and "ingress" in r["flows"]:
                out.update(r["key_exprs"])
    return out


@pytest.mark.parametrize("name", ROUTERS)
def test_router_is_tls_only_with_default_deny(name):
    config = load(name)
    assert get(config, "mode") == "router"
    assert get(config, "transport/link/protocols") == ["tls"]
    assert all(ep.startswith("tls/") for ep in get(config, "listen/endpoints"))
    acl = get(config, "access_control")
    assert acl["enabled"] is True and acl["default_permission"] == "deny"
    assert get(config, "transport/link/tls/enable_mtls") is (name == "router.json5")


@pytest.mark.parametrize("name", ROUTERS)
def test_only_the_controller_may_servo_and_only_an_operator_may_command(name):
    acl = get(load(name), "access_control")
    servo = keys.key("PSM1", keys.SERVO_CP)
    command = keys.key("PSM1", keys.STATE_COMMAND)
    goal = keys.key(None, keys.CONTROLLER_GOAL)
    plan = keys.key(None, keys.CONTROLLER_PLAN), keys.key(None, keys.CONTROLLER_NOMINAL)
    subjects = [s["id"] for s in acl["subjects"]]
    for subject in subjects:
        allowed = puts_allowed(acl, subject)
        assert "**" not in allowed and not any("*" in k for k in allowed), (subject, allowed)
        assert (servo in allowed) == (subject == "controller"), subject
        assert all((k in allowed) == (subject == "controller") for k in plan), subject
        assert (command in allowed) == (subject == "operator"), subject
        assert (goal in allowed) == (subject == "operator"), subject
    arm = puts_allowed(acl, "arm")
    for topic in (keys.MEASURED_CP, keys.MEASURED_JS, keys.SETPOINT_CP, keys.OPERATING_STATE, keys.SIM_STATUS):
        assert keys.key("PSM1", topic) in arm
    assert keys.key(None, keys.CONTROLLER_STATUS) in puts_allowed(acl, "controller")


def test_both_routers_grant_the_same_rights():
    a = get(load("router.json5"), "access_control")
    b = get(load("router-usrpwd.json5"), "access_control")
    assert a["rules"] == b["rules"] and a["policies"] == b["policies"]
    by_cn = {s["id"]: s["cert_common_names"] for s in a["subjects"]}
    by_user = {s["id"]: s["usernames"] for s in b["subjects"]}
    assert by_cn == by_user


@pytest.mark.parametrize("name", CLIENTS)
def test_clients_connect_over_mutual_tls_and_listen_on_nothing(name):
    config = load(name)
    role = name.removesuffix(".json5")
    assert get(config, "mode") == "client"
    listen = get(config, "listen/endpoints")  # a client never listens; only Zenoh's per-mode defaults
    assert isinstance(listen, dict) and "client" not in listen, listen
    assert all(ep.startswith("tls/") for ep in get(config, "connect/endpoints"))
    tls = get(config, "transport/link/tls")
    assert tls["connect_certificate"] == f"certs/{role}.crt"
    assert tls["connect_private_key"] == f"certs/{role}.key"
    assert tls["enable_mtls"] is True and tls["verify_name_on_connect"] is not False


def test_no_private_key_or_password_file_is_tracked():
    import subprocess

    tracked = subprocess.run(
        ["git", "ls-files"], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout.split()
    leaked = [f for f in tracked if f.endswith((".key", ".pem")) or f.endswith("users.txt")]
    assert leaked == []


def test_dvrk_bridge_is_a_tls_client_as_the_arm_with_the_contract_allow_lists():
    secure = load("dvrk-bridge.json5")
    plain = zenoh.Config.from_file(str(ROOT / "deploy" / "zenoh-bridge-dvrk.json5"))
    assert get(secure, "mode") == "client"
    assert all(ep.startswith("tls/") for ep in get(secure, "connect/endpoints"))
    assert get(secure, "transport/link/tls/connect_certificate") == "certs/dvrk.crt"
    assert get(secure, "plugins/ros2dds/allow") == get(plain, "plugins/ros2dds/allow")
    acl = get(load("router.json5"), "access_control")
    arm = next(s for s in acl["subjects"] if s["id"] == "arm")
    assert "dvrk" in arm["cert_common_names"]


@pytest.mark.parametrize("name", ROUTERS)
def test_routers_bound_unauthenticated_connections_and_drop_expired_certificates(name):
    config = load(name)
    unicast = get(config, "transport/unicast")
    assert unicast["accept_timeout"] == 2000 and unicast["accept_pending"] == 100 and unicast["max_sessions"] == 64
    assert get(config, "transport/link/tls/close_link_on_expiration") is True


@pytest.mark.parametrize("name", (*CLIENTS, "dvrk-bridge.json5"))
def test_every_client_verifies_the_routers_name_against_the_lab_ca(name):
    tls = get(load(name), "transport/link/tls")
    assert tls["verify_name_on_connect"] is True
    assert tls["root_ca_certificate"] == "certs/ca.crt"


def test_the_firewall_file_names_the_routers_port():
    import re

    rules = (ROOT / "deploy" / "firewall" / "wary-router.nft").read_text()
    port = int(re.search(r"define WARY_PORT = (\d+)", rules).group(1))
    for router in ROUTERS:
        assert all(ep.endswith(f":{port}") for ep in get(load(router), "listen/endpoints"))
    assert "ct count over" in rules and "limit rate over" in rules
