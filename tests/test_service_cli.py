"""``wary run`` / ``wary demo`` command lines: clear errors that name the option or file; sim contact counts."""

from __future__ import annotations

import numpy as np
from wary.controller.cli import main


def test_run_without_a_model_directory_names_it(tmp_path, capsys):
    missing = tmp_path / "nope"
    assert main(["run", "--model", str(missing)]) == 2
    err = capsys.readouterr().err
    assert "wary run: error:" in err and str(missing) in err and "model directory not found" in err


def test_run_with_a_bad_option_value_names_the_option(tmp_path, capsys):
    assert main(["run", "--model", str(tmp_path), "--rate", "0"]) == 2
    assert "--rate: Input should be greater than 0" in capsys.readouterr().err
    assert main(["run", "--model", str(tmp_path), "--plane-origin", "0", "nan", "0"]) == 2
    assert "--plane-origin" in capsys.readouterr().err


def test_the_lag_options_reach_the_settings_and_bad_ones_name_the_option(tmp_path, capsys):
    from wary.controller.cli import build_parser
    from wary.controller.commands.run import settings_from_args

    args = build_parser().parse_args(["run", "--model", str(tmp_path), "--adapt-lag", "--max-servo-lag", "0.2",
                                      "--servo-lag", "0.01"])
    s = settings_from_args(args)
    assert (s.adapt_lag, s.max_servo_lag, s.servo_lag) == (True, 0.2, 0.01)
    s = settings_from_args(build_parser().parse_args(["run", "--model", str(tmp_path)]))
    assert (s.adapt_lag, s.max_servo_lag, s.servo_lag) == (False, 0.1, 0.003)
    assert main(["run", "--model", str(tmp_path), "--max-servo-lag", "0"]) == 2
    assert "--max-servo-lag: Input should be greater than 0" in capsys.readouterr().err


def test_demo_with_a_missing_scene_says_so(tmp_path, capsys):
    assert main(["demo", "--scene", str(tmp_path / "none.yaml"), "--model", str(tmp_path)]) == 2
    assert "the scene file is missing" in capsys.readouterr().err


def test_the_simulator_counts_contacts_with_obstacles():
    from wary.controller.formats.scene import Scene
    from wary.sim import kinematics as kin
    from wary.sim.layout import layout_scene
    from wary.sim.world import World

    scene = Scene(start=(0.0, 0.0), goal=(0.1, 0.1), obstacles=({"class": "cat", "position": (0.05, 0.05)},))
    layout = layout_scene(scene, plane_origin=(-0.05, -0.05, -0.15))
    with World(layout) as world:
        centre = layout.obstacles[0].position
        world.reset_joints(kin.inverse_kinematics(centre, np.zeros(3)).q)
        world.step()
        assert world.obstacle_contacts() == [0]
        world.reset_joints(kin.inverse_kinematics(centre + np.array([0.03, 0.0, 0.0]), np.zeros(3)).q)
        world.step()
        assert world.obstacle_contacts() == []
