"""The real controller service behind the secured router: ``wary run`` with the shipped controller
configuration drives ``wary sim`` to an operator's goal; the same service holding another
certificate gets nothing through (no arm state, no goal, its servo_cp never reaches the arm).

Processes: ``wary router --config deploy/zenoh/router.json5``, ``wary sim --config sim.json5``,
``wary run --config controller.json5`` (all mutual TLS); the operator is an in-process session
opened with ``operator.json5``, and ``wary goal --config operator.json5`` as its tool.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest
import zenoh
from wary.controller.formats.plane import DEFAULT_PLANE_ORIGIN, to_base
from wary.controller.model.files import write_model
from wary.controller.wire import codec, keys
from wary.controller.wire.certs import DEFAULT_NAMES, make_dev_certs
from wary.sim.launch import wait_until

from tests.support.deploy_harness import DEPLOY, Inbox, WaryProcess, client_config, open_in, settle, start_router
from tests.support.paths import EXAMPLES

pytestmark = pytest.mark.integration

ORIGIN = np.array(DEFAULT_PLANE_ORIGIN)
BLOCK = {"congestion_control": zenoh.CongestionControl.BLOCK}


def pose(position) -> bytes:
    return codec.encode_pose_stamped(
        codec.PoseStamped(np.asarray(position, float), stamp=time.time(), frame_id="PSM1_base")
    )


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    """PKI, a small learned model, router, simulator and the operator's view."""
    from wary.controller.formats.demonstrations import load_demonstration
    from wary.controller.learning.pipeline import LearnOptions, learn

    root = tmp_path_factory.mktemp("deploy_ctl")
    make_dev_certs(root / "certs", (*DEFAULT_NAMES, "intruder"))
    # a working directory where certs/controller.* hold the intruder's certificate: an impostor
    impostor = root / "impostor"
    (impostor / "certs").mkdir(parents=True)
    shutil.copy(root / "certs" / "ca.crt", impostor / "certs")
    for ext in ("crt", "key"):
        shutil.copy(root / "certs" / f"intruder.{ext}", impostor / "certs" / f"controller.{ext}")
    demos = [load_demonstration(EXAMPLES / "demos" / f"{n}.yaml") for n in ("nominal_01", "cat_01")]
    write_model(root / "model", learn(demos, LearnOptions(denoise="mean", horizon=10)))

    procs: list[WaryProcess] = []
    session = None
    try:
        router, port = start_router(root, "router.json5")
        procs.append(router)
        ep = f"tls/127.0.0.1:{port}"
        procs.append(WaryProcess("sim", "--config", str(DEPLOY / "sim.json5"), "--connect", ep, "--enabled",
                                 "--rate", "200", cwd=root).start())
        session = open_in(root, client_config("operator", root, ep))
        view = {
            "cp": Inbox(session, keys.key("PSM1", keys.MEASURED_CP)),
            "sim": Inbox(session, keys.key("PSM1", keys.SIM_STATUS)),
            "ctl": Inbox(session, keys.key(None, keys.CONTROLLER_STATUS)),
            "plan": Inbox(session, keys.key(None, keys.CONTROLLER_PLAN)),
            "nominal": Inbox(session, keys.key(None, keys.CONTROLLER_NOMINAL)),
        }
        assert wait_until(lambda: len(view["cp"]) > 0, 60.0), procs[-1].log_text()
        yield {"root": root, "impostor": impostor, "ep": ep, "session": session, "procs": procs, **view}
    finally:
        if session is not None:
            session.close()
        for p in reversed(procs):
            p.cleanup()


def position(setup) -> np.ndarray:
    return np.array(codec.decode_pose_stamped(setup["cp"].last()).position)


def servo_received(setup) -> int:
    n = len(setup["sim"])
    assert wait_until(lambda: len(setup["sim"]) > n, 5.0), "no PSM1/sim/status"
    return json.loads(codec.decode_string(setup["sim"].last()))["received"]["servo_cp"]


def controller_status(setup) -> dict | None:
    last = setup["ctl"].last()
    return None if last is None else json.loads(codec.decode_string(last))


def move_to(setup, target) -> None:
    setup["session"].put(keys.key("PSM1", keys.MOVE_CP), pose(target), **BLOCK)
    assert wait_until(lambda: np.linalg.norm(position(setup) - target) < 5e-4, 30.0), position(setup)


def run_controller(setup, cwd) -> WaryProcess:
    proc = WaryProcess("run", "--model", str(setup["root"] / "model"), "--config", str(DEPLOY / "controller.json5"),
                       "--connect", setup["ep"], cwd=cwd).start()
    setup["procs"].append(proc)
    return proc


def test_the_controller_identity_drives_the_arm_to_an_operators_goal(setup):
    ctl = run_controller(setup, setup["root"])
    try:
        assert wait_until(lambda: controller_status(setup) is not None, 90.0), ctl.log_text()
        start = to_base(np.array([0.0, 0.0]), ORIGIN)[0]
        goal = to_base(np.array([0.05, 0.04]), ORIGIN)[0]
        move_to(setup, start)
        assert wait_until(lambda: controller_status(setup)["arm_problem"] == "", 10.0), controller_status(setup)
        before = servo_received(setup)
        # the operator's tool: wary goal with the shipped operator configuration (mTLS, its certificate)
        done = subprocess.run([sys.executable, "-m", "wary", "goal", *(f"{v:.6f}" for v in goal), "--wait", "--json",
                               "--timeout", "60", "--config", str(DEPLOY / "operator.json5"), "--connect", setup["ep"]],
                              cwd=setup["root"], capture_output=True, text=True, timeout=120)
        assert done.returncode == 0, (done.stdout, done.stderr, ctl.log_text()[-2000:])
        assert json.loads(done.stdout)["state"] == "holding", done.stdout
        assert wait_until(lambda: controller_status(setup)["state"] == "holding", 5.0), controller_status(setup)
        assert np.linalg.norm(position(setup) - goal) < 2e-3, position(setup)
        assert servo_received(setup) > before
        # the controller's plan and nominal cross the router to the operator (only controller may put them)
        assert len(setup["plan"]) > 0 and len(setup["nominal"]) == 1
        assert codec.decode_path(setup["plan"].last()).frame_id == "PSM1_base"
    finally:  # a failure here must not leave it publishing into the next test
        ctl.cleanup()
        setup["procs"].remove(ctl)


@pytest.mark.slow  # 10 s: make test-all; an unknown identity gets nothing in test_deploy_security.py
def test_the_controller_service_with_another_certificate_gets_nothing_through(setup):
    here = to_base(np.array([0.0, 0.0]), ORIGIN)[0]
    move_to(setup, here)
    setup["ctl"].payloads.clear()
    before = servo_received(setup)
    impostor = run_controller(setup, setup["impostor"])
    impostor.wait_for(r"controlling PSM1 at .* on tls/", 60.0)  # it runs, connected to the router
    settle(2.0)
    setup["session"].put(keys.key(None, keys.CONTROLLER_GOAL),
                         pose(to_base(np.array([0.05, 0.04]), ORIGIN)[0]), **BLOCK)
    settle(3.0)
    assert impostor.proc.poll() is None, impostor.log_text()
    assert len(setup["ctl"]) == 0, "the impostor's controller/status reached the operator"
    assert servo_received(setup) == before, "the impostor's servo_cp reached the simulator"
    assert np.linalg.norm(position(setup) - here) < 1e-4
