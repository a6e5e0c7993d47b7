"""The sweeping task's scene: the ``sweep:`` schema, its layout, and its physics in PyBullet (no Zenoh)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from wary.controller.base.errors import InputError
from wary.controller.formats.plane import to_base
from wary.controller.formats.scene import Scene, load_scene
from wary.controller.tasks.sweep.scene import CRUMB, VASE, PanSpec
from wary.controller.tasks.sweep.sim.layout import in_pan, pan_region
from wary.controller.tasks.sweep.wire import PlacementError, parse_placement
from wary.sim import kinematics as kin
from wary.sim.layout import Box, Cylinder, layout_scene
from wary.sim.world import World

from tests.support.paths import ROOT

SCENE_FILE = ROOT / "examples" / "sweep" / "scene.yaml"
ORIGIN = (-0.065, 0.0, -0.15)


def sweep_scene(crumb=(0.05, 0.0), vase=(0.09, 0.04), **sweep) -> Scene:
    return Scene.model_validate({
        "start": [0.0, 0.0], "goal": [0.142, 0.0], "plane_origin": list(ORIGIN),
        "obstacles": [{"class": CRUMB, "position": list(crumb)}, {"class": VASE, "position": list(vase)}],
        "sweep": sweep,
    })


def push(world: World, start: np.ndarray, goal: np.ndarray, seconds: float = 3.0, settle: float = 1.0) -> None:
    """A scripted straight push: the tip's servo target moves start -> goal (minimum jerk), then holds."""
    q = world.joint_state()[0]
    n = int(seconds / world.time_step)
    for k in range(n + int(settle / world.time_step)):
        s = min(1.0, k / n)
        s = 10 * s**3 - 15 * s**4 + 6 * s**5
        world.set_joint_targets(kin.inverse_kinematics(start + s * (goal - start), q[3:]).q)
        world.step()


def report(world: World) -> dict:
    return {o["id"]: o for o in world.rig.report(0.0)["objects"]}


def test_shipped_scene_and_defaults():
    scene = load_scene(SCENE_FILE)
    assert scene.sweep is not None and scene.dim == 2
    assert {o.class_name for o in scene.obstacles} == {CRUMB, VASE}
    crumb, vase = scene.sweep.object_for(CRUMB), scene.sweep.object_for(VASE)
    assert 0.001 <= crumb.mass <= 0.005 and 0.01 <= vase.mass <= 0.1  # grams, a few cm
    assert scene.sweep.object_for("cat") is None
    pan = scene.sweep.pan
    assert pan.contains(np.array([0.15, 0.0])) and not pan.contains(np.array([0.12, 0.0]))
    assert not pan.contains(np.array([0.15, pan.width]))


@pytest.mark.parametrize(("doc", "field"), [
    ({"brush": {"width": -0.01}}, "sweep.brush.width"),
    ({"pan": {"mouth": [0.1]}}, "sweep.pan.mouth"),
    ({"objects": {"crumb": {"shape": "sphere", "radius": 0.01, "mass": 0.001}}}, "sweep.objects.crumb"),
    ({"objects": {"vase": {"shape": "cylinder", "radius": 0.01, "height": 0.03, "mass": 0.03, "colour": 1}}},
     "sweep.objects.vase.cylinder.colour"),
    ({"table": 1}, "sweep.table"),
])
def test_bad_sweep_sections_name_the_field(tmp_path, doc, field):
    path = tmp_path / "s.yaml"
    path.write_text(json.dumps({"start": [0, 0], "goal": [0.1, 0], "sweep": doc}))
    with pytest.raises(InputError) as info:
        load_scene(path)
    assert info.value.field.startswith(field) and str(path) in str(info.value)


def test_a_sweep_scene_is_planar(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(json.dumps({"start": [0, 0, 0], "goal": [0.1, 0, 0], "sweep": {}}))
    with pytest.raises(InputError, match="planar"):
        load_scene(path)


def test_layout_pan_flush_with_the_table_and_objects_on_it():
    scene = sweep_scene()
    lay = layout_scene(scene)
    top = lay.table.center[2] + lay.table.extents[2] / 2
    assert top == pytest.approx(ORIGIN[2] - scene.sweep.table_below_plane)
    floor = lay.fixtures[0]
    assert floor.center[2] + floor.extents[2] / 2 == pytest.approx(top)  # no step into the pan
    lo, hi, floor_z = pan_region(lay)
    np.testing.assert_allclose(lo, to_base(np.array([0.13, -0.03]), ORIGIN)[0][:2])
    np.testing.assert_allclose(hi, to_base(np.array([0.18, 0.03]), ORIGIN)[0][:2])
    crumb, vase = lay.obstacles
    assert isinstance(crumb.geometry, Box) and isinstance(vase.geometry, Cylinder)
    assert crumb.mass > 0 and vase.mass > 0
    assert crumb.position[2] == pytest.approx(top + 0.004) and vase.position[2] == pytest.approx(top + 0.015)
    brush = lay.extra  # the sweep layout's own part: the brush
    assert brush.offset[2] - brush.extents[2] / 2 == pytest.approx(-scene.sweep.table_below_plane - 0.0003)
    assert in_pan(np.array([*(lo + hi) / 2, top + 0.004]), top, (lo, hi, floor_z))
    assert not in_pan(np.array([*(lo + hi) / 2, top + 0.02]), top + 0.016, (lo, hi, floor_z))  # on a wall


def test_a_straight_push_slides_the_crumb_into_the_pan():
    scene = sweep_scene(crumb=(0.05, 0.008))
    lay = layout_scene(scene)
    with World(lay, q0=kin.inverse_kinematics(lay.start).q) as world:
        world.step(200)
        before = report(world)
        assert not before["crumb_0"]["in_pan"] and before["crumb_0"]["touches"] == {}
        push(world, lay.start, lay.goal)
        after = report(world)
        assert after["crumb_0"]["in_pan"], after
        assert after["crumb_0"]["touches"].get("brush", 0) > 100 and "arm" not in after["crumb_0"]["touches"]
        assert after["vase_1"]["touches"] == {}
        moved = np.linalg.norm(np.array(after["vase_1"]["position"]) - lay.obstacles[1].position)
        assert moved < 1e-4
        # the brush stayed level and under the tip
        pos, orn = world._p.getBasePositionAndOrientation(world.rig.brush, physicsClientId=world.cid)
        assert abs(orn[0]) < 0.01 and abs(orn[1]) < 0.01
        np.testing.assert_allclose(pos[:2], lay.goal[:2], atol=1e-3)
        np.testing.assert_allclose(world.obstacle_positions()[0], after["crumb_0"]["position"], atol=1e-6)


def test_the_sweep_world_solves_contacts_with_the_rigs_iterations_and_other_worlds_keep_pybullets():
    from wary.controller.tasks.sweep.sim.rig import SOLVER_ITERATIONS

    lay = layout_scene(sweep_scene())
    q0 = kin.inverse_kinematics(lay.start).q
    with World(lay, q0=q0) as world:
        assert world._p.getPhysicsEngineParameters(physicsClientId=world.cid)["numSolverIterations"] \
            == SOLVER_ITERATIONS == 20
    with World(layout_scene(Scene(start=(0, 0), goal=(0.1, 0))), q0=q0) as plain:
        assert plain._p.getPhysicsEngineParameters(physicsClientId=plain.cid)["numSolverIterations"] == 50


def test_touching_the_vase_is_counted_and_moves_it():
    scene = sweep_scene(crumb=(0.05, 0.045), vase=(0.09, 0.0))  # the vase right on the stroke
    lay = layout_scene(scene)
    with World(lay, q0=kin.inverse_kinematics(lay.start).q) as world:
        world.step(200)
        push(world, lay.start, lay.goal)
        vase = report(world)["vase_1"]
        assert vase["touches"].get("brush", 0) > 0
        assert np.linalg.norm(np.array(vase["position"][:2]) - lay.obstacles[1].position[:2]) > 0.01
        assert not report(world)["crumb_0"]["in_pan"]


def test_placing_objects_puts_them_at_rest_and_resets_the_counters():
    scene = sweep_scene(crumb=(0.05, 0.0))
    lay = layout_scene(scene)
    with World(lay, q0=kin.inverse_kinematics(lay.start).q) as world:
        push(world, lay.start, lay.start + np.array([0.05, 0.0, 0.0]), seconds=1.0, settle=0.2)
        assert report(world)["crumb_0"]["touches"]
        ids = {"crumb_0": 0, "vase_1": 1}
        seq, items = parse_placement(json.dumps({"seq": 4, "objects": {
            "crumb_0": {"position": [0.0, 0.03], "yaw": 0.5}, "vase_1": {"position": [0.02, -0.03]}}}), ids, {0, 1})
        world.rig.place(seq, items)
        world.step(300)
        r = world.rig.report(0.3)
        assert r["placement"] == 4
        crumb = {o["id"]: o for o in r["objects"]}["crumb_0"]
        np.testing.assert_allclose(crumb["position"][:2], [0.0, 0.03], atol=1e-4)
        assert crumb["yaw"] == pytest.approx(0.5, abs=1e-3) and crumb["touches"] == {} and crumb["speed"] < 1e-3


@pytest.mark.parametrize(("text", "match"), [
    ("{", "not JSON"),
    ('{"objects": {"cat_9": {"position": [0, 0]}}}', "no such obstacle"),
    ('{"objects": {"wall_2": {"position": [0, 0]}}}', "static obstacle"),
    ('{"objects": {"crumb_0": {"position": [0, 0, 0]}}}', "two finite numbers"),
    ('{"objects": {"crumb_0": {"position": [1.0, 0]}}}', "off the table"),
    ('{"objects": {"crumb_0": {"where": [0, 0]}}}', "expected"),
    ('{"seq": "x", "objects": {}}', "seq"),
    ('{"objects": {}, "extra": 1}', "expected"),
])
def test_bad_placements_say_why(text, match):
    with pytest.raises(PlacementError, match=match):
        parse_placement(text, {"crumb_0": 0, "wall_2": 1}, {0})


def test_pan_spec_inner_rectangle():
    pan = PanSpec(mouth=(0.1, 0.01), depth=0.04, width=0.05)
    lo, hi = pan.inner()
    np.testing.assert_allclose(lo, [0.1, -0.015])
    np.testing.assert_allclose(hi, [0.14, 0.035])


def test_gui_copy_follows_the_moving_bodies():
    scene = sweep_scene(crumb=(0.05, 0.0))
    lay = layout_scene(scene)
    q0 = kin.inverse_kinematics(lay.start).q
    with World(lay, q0=q0) as world, World(lay, q0=q0) as copy:
        push(world, lay.start, lay.start + np.array([0.06, 0.0, 0.0]), seconds=1.0, settle=0.1)
        copy.set_body_poses(world.body_poses())
        np.testing.assert_allclose(copy.obstacle_positions(), world.obstacle_positions(), atol=1e-9)
        assert len(world.body_poses()) == 3  # the brush and both loose objects
    with World(layout_scene(Scene(start=(0, 0), goal=(0.1, 0))), q0=q0) as plain:
        assert plain.rig is None and plain.body_poses() is None


def test_wary_sweep_refuses_a_scene_without_a_sweep_section(capsys):
    from wary.controller.cli import main

    scene = ROOT / "examples" / "planar" / "heldout" / "scenes" / "cat.yaml"
    assert main(["sweep", "--trials", "1", "--scene", str(scene)]) == 2
    err = capsys.readouterr().err
    assert str(scene) in err and "sweep" in err and "no sweep: section" in err
    assert main(["sweep", "--trials", "0"]) == 2
    assert "--trials" in capsys.readouterr().err
    assert main(["sweep", "--trials", "3", "--only", "1", "3"]) == 2  # a trial not drawn
    err = capsys.readouterr().err
    assert "--only" in err and "got 3" in err
    assert main(["sweep", "--trials", "3", "--only", "1", "--plot-trial", "0", "--plot", "x.png"]) == 2
    assert "--plot-trial" in capsys.readouterr().err


def test_the_simulator_node_places_objects_and_reports_them():
    """The sweep's node extension without a network: sim/place_objects in, sim/objects out, drops counted."""
    from wary.controller.wire import codec
    from wary.sim.node import SimConfig, SimNode

    from tests.support.fake_session import FakeSession, Sample

    session = FakeSession()
    node = SimNode(SimConfig(scene=sweep_scene()), session=session)
    try:
        place = session.subs["PSM1/sim/place_objects"].callback
        place(Sample(codec.encode_string(json.dumps({"seq": 5, "objects": {"crumb_0": {"position": [0.0, 0.03]}}}))))
        place(Sample(codec.encode_string('{"objects": {"vase_1": {"position": [1.0, 0]}}}')))  # off the table
        place(Sample(b"junk"))
        node.process_inbox(0.0)  # places, then publishes scene/obstacles and sim/objects at once
        doc = json.loads(codec.decode_string(session.sent["PSM1/sim/objects"][-1]))
        assert doc["placement"] == 5 and {o["id"] for o in doc["objects"]} == {"crumb_0", "vase_1"}
        crumb = {o["id"]: o for o in doc["objects"]}["crumb_0"]
        np.testing.assert_allclose(crumb["position"][:2], [0.0, 0.03], atol=1e-3)
        dets = codec.decode_detections(session.sent["scene/obstacles"][-1]).detections
        np.testing.assert_allclose(dets[0].position, crumb["position"], atol=1e-5)
        status = node.diagnostics()
        assert status["received"]["sim/place_objects"] == 3 and status["dropped"]["sim/place_objects"] == 2
    finally:
        node.close()
    assert "PSM1/sim/objects" in session.undeclared and "PSM1/sim/place_objects" in session.undeclared


def test_sigterm_ends_a_sweep_the_way_ctrl_c_does():
    """``wary sweep`` under SIGTERM: KeyboardInterrupt in the main thread, so that the pool closes its pairs (their
    processes) instead of leaving them running; the handler before it is back afterwards."""
    import os
    import signal
    import time

    from wary.controller.tasks.sweep.command import sigterm_as_interrupt

    before = signal.getsignal(signal.SIGTERM)
    closed = []
    with pytest.raises(KeyboardInterrupt, match="signal 15"):
        with sigterm_as_interrupt():
            try:
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(5)  # interrupted well before
            finally:
                closed.append(True)
    assert closed == [True] and signal.getsignal(signal.SIGTERM) is before
