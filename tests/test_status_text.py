"""``status_line``: one line for a ``controller/status``, from the real controller's status and from sparse ones."""

from __future__ import annotations

from wary.controller.service.states import HOLDING, MOVING, STOPPED
from wary.controller.service.status_text import status_line
from wary.controller.wire.codec import Detection

from tests.support.control_loop import Loop


def test_the_line_names_the_state_goal_obstacles_and_lag_of_a_real_status(planar_model_dir):
    loop = Loop(planar_model_dir, [0.0, 0.0])
    cat = Detection("cat", loop.frame.to_base([0.05, 0.0]), [0.01, 0.01, 0.01], id="cat_0")
    loop.set_detections([cat])
    loop.send_goal([0.12, 0.08])
    loop.run(0.5)
    assert loop.ctl.state == MOVING
    line = status_line(loop.ctl.status())
    assert line.startswith("moving; to goal ") and " mm" in line, line
    assert "obstacles cat=cat " in line and "servo lag 3.0 ms in use" in line, line
    loop.run(10.0, loop.until_state(HOLDING, STOPPED))
    assert status_line(loop.ctl.status()).startswith("holding; to goal 0.")


def test_missing_keys_and_a_reason_are_shown_not_raised():
    assert status_line({}) == "?"
    line = status_line({"state": "stopped", "reason": "goal rejected: arm is not homed", "goal": None,
                        "dropped": {"measured_cp": 0, "goal": 3}, "loop": {"run": {"rate_hz": None}}})
    assert line == "stopped (goal rejected: arm is not homed); dropped goal 3", line
