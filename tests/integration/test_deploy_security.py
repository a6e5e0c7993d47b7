"""The shipped router configurations over real processes: mutual TLS, access control, usrpwd.

A ``wary router --config deploy/zenoh/router.json5`` process, a ``wary sim --config
deploy/zenoh/sim.json5`` process connected to it as a client, and in-process client sessions opened
with the shipped ``controller``/``operator`` configurations (and one with an ``intruder`` certificate
from the same CA). Whether a ``servo_cp`` reached the simulator is read from its own diagnostics
(``PSM1/sim/status``: ``received.servo_cp``) and from the arm's ``measured_cp``.
"""

from __future__ import annotations

import json
import signal
import time

import numpy as np
import pytest
import zenoh
from wary.controller.wire import codec, keys
from wary.controller.wire.certs import DEFAULT_NAMES, common_name, make_dev_certs
from wary.controller.wire.session import zenoh_config
from wary.sim.launch import free_tcp_port, wait_until

from tests.support.deploy_harness import (
    DEPLOY,
    Inbox,
    WaryProcess,
    client_config,
    open_in,
    settle,
    start_router,
    working_directory,
)

pytestmark = pytest.mark.integration

SERVO = keys.key("PSM1", keys.SERVO_CP)
STATE_COMMAND = keys.key("PSM1", keys.STATE_COMMAND)
MEASURED_CP = keys.key("PSM1", keys.MEASURED_CP)
SIM_STATUS = keys.key("PSM1", keys.SIM_STATUS)
GOAL = keys.key(None, keys.CONTROLLER_GOAL)
PASSWORDS = {"sim": "sim-pw", "controller": "ctl-pw", "operator": "op-pw"}
BLOCK = {"congestion_control": zenoh.CongestionControl.BLOCK}


def pose_bytes(position) -> bytes:
    return codec.encode_pose_stamped(
        codec.PoseStamped(np.asarray(position, float), stamp=time.time(), frame_id="PSM1_base")
    )


def command_bytes(text: str) -> bytes:
    return codec.encode_string_stamped(codec.StringStamped(text, time.time()))


# ------------------------------------------------------------------------------------ fixtures


@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    """certs/ (the CA, the default identities and an 'intruder'), rogue/ (another CA), users.txt."""
    root = tmp_path_factory.mktemp("pki")
    make_dev_certs(root / "certs", (*DEFAULT_NAMES, "intruder"))
    make_dev_certs(root / "rogue", ("operator",))
    (root / "users.txt").write_text("".join(f"{u}:{p}\n" for u, p in PASSWORDS.items()))
    (root / "users.txt").chmod(0o600)
    return root


@pytest.fixture(scope="module")
def mtls_router(pki):
    router, port = start_router(pki, "router.json5")
    try:
        yield port
    finally:
        router.cleanup()


@pytest.fixture(scope="module")
def sim(pki, mtls_router):
    proc = WaryProcess(
        "sim", "--config", str(DEPLOY / "sim.json5"), "--connect", f"tls/127.0.0.1:{mtls_router}",
        "--enabled", "--rate", "200", cwd=pki,
    ).start()
    try:
        yield proc
    finally:
        proc.cleanup()


@pytest.fixture(scope="module")
def sessions(pki, mtls_router, sim):
    """operator, controller and intruder sessions (mTLS clients of the router)."""
    ep = f"tls/127.0.0.1:{mtls_router}"
    intruder_tls = {
        "transport__link__tls__connect_certificate": "certs/intruder.crt",
        "transport__link__tls__connect_private_key": "certs/intruder.key",
    }
    opened = {}
    try:
        opened["operator"] = open_in(pki, client_config("operator", pki, ep))
        opened["controller"] = open_in(pki, client_config("controller", pki, ep))
        opened["intruder"] = open_in(pki, client_config("operator", pki, ep, **intruder_tls))
        yield opened
    finally:
        for s in opened.values():
            s.close()


class SimWatch:
    """The operator's view of the simulator: its status (1 Hz) and measured_cp."""

    def __init__(self, session, sim: WaryProcess):
        self.status = Inbox(session, SIM_STATUS)
        self.cp = Inbox(session, MEASURED_CP)
        assert wait_until(lambda: len(self.cp) > 0, 60.0), (
            f"no measured_cp through the router:\n{sim.log_text()}"
        )

    def fresh_status(self, timeout: float = 5.0) -> dict:
        n = len(self.status)
        assert wait_until(lambda: len(self.status) > n, timeout), "no PSM1/sim/status"
        return json.loads(codec.decode_string(self.status.last()))

    def position(self) -> np.ndarray:
        return np.array(codec.decode_pose_stamped(self.cp.last()).position)


@pytest.fixture(scope="module")
def watch(sessions, sim):
    w = SimWatch(sessions["operator"], sim)
    yield w
    w.status.sub.undeclare()
    w.cp.sub.undeclare()


# ------------------------------------------------------------------------------- access control


def test_only_the_controller_identity_moves_the_arm(sessions, watch):
    pubs = {n: sessions[n].declare_publisher(SERVO, **BLOCK) for n in ("operator", "intruder", "controller")}
    here = watch.position()
    before = watch.fresh_status()
    base = before["received"]["servo_cp"]
    assert before["state"] == "ENABLED" and before["is_homed"]
    for _ in range(50):  # operator and an unknown identity stream a 1 cm move
        for n in ("operator", "intruder"):
            pubs[n].put(pose_bytes(here + np.array([0.01, 0.0, 0.0])))
        time.sleep(0.005)
    settle()
    after = watch.fresh_status()
    assert after["received"]["servo_cp"] == base, "an unauthorised servo_cp reached the simulator"
    assert np.linalg.norm(watch.position() - here) < 1e-4

    target = here + np.array([0.005, 0.0, 0.0])
    sent = 0
    while sent < 400 and np.linalg.norm(watch.position() - target) > 5e-4:
        pubs["controller"].put(pose_bytes(target))
        sent += 1
        time.sleep(0.005)
    assert np.linalg.norm(watch.position() - target) < 5e-4, "the controller's servo_cp did not move the arm"
    assert wait_until(lambda: watch.fresh_status()["received"]["servo_cp"] - base >= sent, 10.0, 0.1)
    settle()
    assert watch.fresh_status()["received"]["servo_cp"] - base == sent
    for p in pubs.values():
        p.undeclare()


def test_only_an_operator_sends_state_commands(sessions, watch):
    base = watch.fresh_status()["received"]["state_command"]
    for n in ("controller", "intruder"):
        for _ in range(3):
            sessions[n].put(STATE_COMMAND, command_bytes("disable"), **BLOCK)
    settle()
    status = watch.fresh_status()
    assert status["received"]["state_command"] == base
    assert status["state"] == "ENABLED"
    for _ in range(2):
        sessions["operator"].put(STATE_COMMAND, command_bytes("enable"), **BLOCK)
    assert wait_until(lambda: watch.fresh_status()["received"]["state_command"] - base >= 2, 10.0, 0.1)
    settle()
    assert watch.fresh_status()["received"]["state_command"] - base == 2


def test_only_an_operator_sets_the_controller_goal(pki, mtls_router, sessions):
    goals = Inbox(sessions["controller"], GOAL)
    # a second controller-identity session (a session's own puts reach its own subscribers locally)
    other = open_in(pki, client_config("controller", pki, f"tls/127.0.0.1:{mtls_router}"))
    try:
        settle()
        for s in (sessions["intruder"], other):
            s.put(GOAL, pose_bytes([0.0, 0.0, -0.1]), **BLOCK)
        sessions["operator"].put(GOAL, pose_bytes([0.01, 0.0, -0.1]), **BLOCK)
        assert wait_until(lambda: len(goals) >= 1, 5.0)
        settle()
        assert len(goals) == 1
        assert codec.decode_pose_stamped(goals.last()).position[0] == pytest.approx(0.01)
    finally:
        other.close()
        goals.sub.undeclare()


@pytest.mark.parametrize("topic", [keys.CONTROLLER_PLAN, keys.CONTROLLER_NOMINAL])
def test_only_the_controller_identity_publishes_the_plan_and_the_nominal(pki, mtls_router, sessions, topic):
    key = keys.key(None, topic)
    received = Inbox(sessions["operator"], key)
    ep = f"tls/127.0.0.1:{mtls_router}"
    # an arm and a second operator (a session's own puts reach its own subscribers locally)
    others = [open_in(pki, client_config(name, pki, ep)) for name in ("sim", "operator")]
    try:
        settle()

        def path(x: float) -> bytes:
            return codec.encode_path(codec.TimedPath([[x, 0.0, -0.1]], [time.time()], stamp=time.time(),
                                                     frame_id="PSM1_base"))

        for s in (sessions["intruder"], *others):
            s.put(key, path(0.0), **BLOCK)
        sessions["controller"].put(key, path(0.01), **BLOCK)
        assert wait_until(lambda: len(received) >= 1, 5.0)
        settle()
        assert len(received) == 1
        assert codec.decode_path(received.last()).positions[0, 0] == pytest.approx(0.01)
    finally:
        for s in others:
            s.close()
        received.sub.undeclare()


def test_an_unknown_identity_receives_nothing(sessions, watch):
    spy = Inbox(sessions["intruder"], MEASURED_CP)
    n = len(watch.cp)
    assert wait_until(lambda: len(watch.cp) >= n + 100, 10.0)
    assert len(spy) == 0
    spy.sub.undeclare()


# --------------------------------------------------------------------------------------- TLS


def refused(config) -> bool:
    """True if a client session cannot be opened (its link is refused)."""
    try:
        session = zenoh.open(config)
    except zenoh.ZError:
        return True
    session.close()
    return False


def plain_tcp_client_sees_nothing(port: int) -> bool:
    """A plain TCP client of a TLS port: refused, or (if it were not) no data."""
    config = zenoh_config([f"tcp/127.0.0.1:{port}"], mode="client")
    try:
        session = zenoh.open(config)
    except zenoh.ZError:
        return True
    try:
        box = Inbox(session, "**")
        settle(1.0)
        return len(box) == 0
    finally:
        session.close()


def test_mtls_router_refuses_plain_tcp_and_clients_without_a_good_certificate(pki, mtls_router):
    ep = f"tls/127.0.0.1:{mtls_router}"
    assert plain_tcp_client_sees_nothing(mtls_router)
    no_cert = zenoh_config([ep], mode="client")
    no_cert.insert_json5("transport/link/tls", json.dumps({"root_ca_certificate": str(pki / "certs/ca.crt")}))
    assert refused(no_cert), "mTLS accepted a client without a certificate"
    rogue_cert = client_config(
        "operator", pki, ep,
        transport__link__tls__connect_certificate="rogue/operator.crt",
        transport__link__tls__connect_private_key="rogue/operator.key",
    )
    with_good = client_config("operator", pki, ep)
    with working_directory(pki):
        assert refused(rogue_cert), "mTLS accepted a certificate from another CA"
        assert not refused(with_good), "the operator's own certificate was refused"


@pytest.fixture(scope="module")
def usrpwd_router(pki):
    router, port = start_router(pki, "router-usrpwd.json5")
    try:
        yield port
    finally:
        router.cleanup()


def usrpwd_client(pki, port: int, user: str | None, password: str | None, ca: str = "certs/ca.crt"):
    config = zenoh_config([f"tls/127.0.0.1:{port}"], mode="client")
    config.insert_json5("transport/link/tls", json.dumps({"root_ca_certificate": str(pki / ca)}))
    if user is not None:
        config.insert_json5("transport/auth/usrpwd", json.dumps({"user": user, "password": password}))
    return config


def test_tls_router_with_usernames(pki, usrpwd_router):
    port = usrpwd_router
    assert plain_tcp_client_sees_nothing(port)
    assert refused(usrpwd_client(pki, port, "controller", "wrong")), "a wrong password was accepted"
    assert refused(usrpwd_client(pki, port, None, None)), "a client without credentials was accepted"
    assert refused(usrpwd_client(pki, port, "controller", "ctl-pw", ca="rogue/ca.crt")), (
        "a client trusting another CA connected"
    )
    opened = {u: zenoh.open(usrpwd_client(pki, port, u, p)) for u, p in PASSWORDS.items()}
    try:
        arrived = Inbox(opened["sim"], SERVO)
        settle()
        opened["operator"].put(SERVO, pose_bytes([0.0, 0.0, -0.1]), **BLOCK)
        opened["controller"].put(SERVO, pose_bytes([0.02, 0.0, -0.1]), **BLOCK)
        assert wait_until(lambda: len(arrived) >= 1, 5.0), "the controller's servo_cp never arrived"
        settle()
        assert len(arrived) == 1
        assert codec.decode_pose_stamped(arrived.last()).position[0] == pytest.approx(0.02)
    finally:
        for s in opened.values():
            s.close()


# ------------------------------------------------------------------------------ wary router


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_router_serves_then_exits_cleanly_on_a_signal(tmp_path, sig):
    port = free_tcp_port()
    router = WaryProcess("router", "--listen", f"tcp/127.0.0.1:{port}", cwd=tmp_path).start()
    try:
        router.wait_for(rf"listening on tcp/127\.0\.0\.1:{port}")
        a = zenoh.open(zenoh_config([f"tcp/127.0.0.1:{port}"], mode="client"))
        b = zenoh.open(zenoh_config([f"tcp/127.0.0.1:{port}"], mode="client"))
        try:
            box = Inbox(b, "demo/x")
            settle()
            a.put("demo/x", b"hello")
            assert wait_until(lambda: len(box) == 1, 5.0)
        finally:
            a.close()
            b.close()
        router.proc.send_signal(sig)
        assert router.proc.wait(10.0) == 0, router.log_text()
    finally:
        router.cleanup()


def test_certificates_name_their_identity_and_keep_keys_private(pki):
    for name in (*DEFAULT_NAMES, "intruder"):
        assert common_name(pki / "certs" / f"{name}.crt") == name
        assert (pki / "certs" / f"{name}.key").stat().st_mode & 0o077 == 0
    assert (pki / "certs" / "ca.key").stat().st_mode & 0o077 == 0
