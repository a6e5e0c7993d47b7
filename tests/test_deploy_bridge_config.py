"""The shipped zenoh-bridge-ros2dds configuration routes exactly the wire contract's topics."""

from __future__ import annotations

import json

import zenoh
from wary.controller.wire import keys

from tests.support.paths import ROOT

CONFIG = ROOT / "deploy" / "zenoh-bridge-dvrk.json5"


def test_bridge_allow_lists_match_the_contract():
    config = zenoh.Config.from_file(str(CONFIG))
    allow = json.loads(config.get_json("plugins/ros2dds/allow"))
    arm_out = (keys.MEASURED_CP, keys.MEASURED_JS, keys.SETPOINT_CP, keys.OPERATING_STATE)
    arm_in = (keys.SERVO_CP, keys.MOVE_CP, keys.STATE_COMMAND)
    published = {"/" + keys.key("PSM1", t) for t in arm_out} | {
        "/" + keys.key(None, keys.SCENE_OBSTACLES)
    }
    subscribed = {"/" + keys.key("PSM1", t) for t in arm_in} | {
        "/" + keys.key(None, t) for t in (keys.CONTROLLER_PLAN, keys.CONTROLLER_NOMINAL, keys.CONTROLLER_STATUS)
    }  # the controller's plan, nominal and status reach ROS 2 (ros2 topic echo /controller/plan)
    assert set(allow["publishers"]) == published
    assert set(allow["subscribers"]) == subscribed
    assert json.loads(config.get_json("mode")) == "router"
