"""The view's parts without processes: scene state, entities, reward field, inbox, Foxglove messages, MCAP file."""

from __future__ import annotations

import json

import numpy as np
import pytest
from wary.controller.base.errors import InputError
from wary.controller.geometry.shapes import Shape
from wary.controller.view import colours
from wary.controller.view.entities import CUBE, CYLINDER, SPHERE, TEXT, TRIANGLES
from wary.controller.view.hint import view_hint
from wary.controller.view.inputs import NOMINAL, OBSTACLES, PLAN, POSE, STATUS, ViewInbox, view_keys
from wary.controller.view.mcap_file import McapLog, partial_path
from wary.controller.view.reward import reward_cloud, reward_grid
from wary.controller.view.scene import PLAN_EXPIRES, ViewState, obstacle_entity, resolve_obstacles, shape_primitives
from wary.controller.wire import codec
from wary.obstacle_classes.catalogue import load_catalogue

from tests.support.foxglove_client import protobuf_class_of


@pytest.fixture(scope="module")
def catalogue():
    return load_catalogue(None)


def det(cls, pos, id="", size=(0, 0, 0)):
    return codec.Detection(cls, np.array(pos, float), np.array(size, float), id=id)


def path(points, t0=100.0, dt=0.02):
    points = np.asarray(points, float)
    return codec.TimedPath(points, t0 + dt * np.arange(len(points)), None, t0, "PSM1_base")


# ---------------------------------------------------------------------------------------------- entities


def test_obstacles_take_their_class_geometry_margin_and_colour_and_the_controllers_ids(catalogue):
    obs = resolve_obstacles([det("cat", [0.01, 0.02, -0.15], "cat_0"), det("chair", [0.05, 0, -0.15]),
                             det("dragon", [0.1, 0, -0.15], "d")], catalogue)
    assert [o.id for o in obs] == ["cat_0", "chair#1", "d"]  # tracking id, else label#index, as the controller
    cat = obs[0]
    assert cat.cls == "cat" and cat.shape.kind == "sphere" and cat.shape.dims[0] == pytest.approx(0.015)
    assert cat.margin == pytest.approx(0.010) and np.allclose(cat.position, [0.01, 0.02, -0.15])
    assert obs[2].label == "dragon" and obs[2].cls == catalogue.default_name  # an unknown label: the default class
    e = obstacle_entity(cat, clearance=0.0123)
    kinds = [p.kind for p in e.primitives]
    assert kinds == [SPHERE, SPHERE, TEXT]
    solid, zone, label = e.primitives
    assert solid.size[0] == pytest.approx(0.030) and zone.size[0] == pytest.approx(0.050)  # diameter, + 2 margins
    assert solid.colour[:3] == zone.colour[:3] == colours.class_colour("cat")[:3] and zone.colour[3] < solid.colour[3]
    assert "12 mm" in label.text and label.centre[2] > solid.centre[2] + 0.025
    assert e.id == "obstacle/cat_0" and e.metadata["class"] == "cat" and e.metadata["clearance_m"] == "0.0123"
    assert "dragon -> " in obstacle_entity(obs[2]).primitives[-1].text


def test_every_shape_kind_is_drawn_and_grown_by_the_margin():
    c = np.array([0.1, 0.2, 0.3])
    box = shape_primitives(Shape("box", c, [0.01, 0.02, 0.03]), colours.TEXT, 0.005)
    assert [p.kind for p in box] == [CUBE] and np.allclose(box[0].size, [0.03, 0.05, 0.07])
    cyl = shape_primitives(Shape("cylinder", c, [0.01, 0.05, 0]), colours.TEXT, 0.002)
    assert [p.kind for p in cyl] == [CYLINDER] and np.allclose(cyl[0].size, [0.024, 0.024, 0.104])
    cap = shape_primitives(Shape("capsule", c, [0.01, 0.05, 0]), colours.TEXT)
    assert [p.kind for p in cap] == [CYLINDER, SPHERE, SPHERE]
    assert sorted(p.centre[2] for p in cap[1:]) == pytest.approx([0.25, 0.35])
    v = np.array([[0, 0, 0], [0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]], float)
    f = np.array([[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])
    mesh = Shape("mesh", c, vertices=v, faces=f)
    tri = shape_primitives(mesh, colours.TEXT)
    assert [p.kind for p in tri] == [TRIANGLES] and tri[0].points.shape == (12, 3)
    assert np.allclose(tri[0].points[:3], v[f[0]] + c)
    assert shape_primitives(mesh, colours.TEXT, 0.01) == []  # a mesh's keep-out zone is not drawn


def test_class_colours_are_stable_and_tell_the_shipped_classes_apart():
    names = ["cat", "chair", "marker", "crumb", "vase"]
    assert len({colours.class_colour(n) for n in names}) == len(names)
    assert colours.class_colour("cat", 0.3) == (*colours.class_colour("cat")[:3], 0.3)


# ---------------------------------------------------------------------------------------------- scene state


def test_the_scene_sends_what_changed_everything_every_refresh_and_deletes_what_went(catalogue):
    st = ViewState(catalogue, trail_seconds=1.0, refresh=2.0)
    first = [det("cat", [0, 0, -0.15], "a"), det("chair", [0.05, 0, -0.15], "b")]
    assert st.on_obstacles(resolve_obstacles(first, catalogue))
    st.on_pose([0.0, 0.01, -0.15], 0.0)
    changed, gone = st.take_update(0.0)  # the first update carries everything
    assert {e.id for e in changed} == {"instrument", "obstacle/a", "obstacle/b"} and gone == []
    assert not st.on_obstacles(resolve_obstacles(first, catalogue))  # republished, unchanged
    assert st.take_update(0.1) == ([], [])
    moved = [det("cat", [0.001, 0, -0.15], "a")]  # b disappears, a moves
    assert st.on_obstacles(resolve_obstacles(moved, catalogue))
    changed, gone = st.take_update(0.2)
    assert [e.id for e in changed] == ["obstacle/a"] and gone == ["obstacle/b"]
    st.on_plan(path([[0, 0, -0.15], [0.001, 0, -0.15]]), 0.3)
    st.on_nominal(path([[0, 0, -0.15], [0.1, 0, -0.15]]))
    changed, _ = st.take_update(0.3)
    assert {e.id for e in changed} == {"plan", "nominal"}
    plan = next(e for e in changed if e.id == "plan")
    assert plan.metadata["stamp"] == repr(100.0) and plan.metadata["points"] == "2"
    st.expire(0.3 + PLAN_EXPIRES + 0.01)  # no new plan: the controller holds or stopped
    assert st.take_update(0.9) == ([], ["plan"])
    assert {e.id for e in st.take_update(2.5)[0]} == {"instrument", "obstacle/a", "nominal"}  # the refresh


def test_the_trail_keeps_the_last_seconds_and_the_labels_follow_the_controllers_clearances(catalogue):
    st = ViewState(catalogue, trail_seconds=1.0)
    for k in range(80):  # 2 s at 40 Hz, 1 mm per step: the trail takes a point every 40 ms at most
        st.on_pose([0.001 * k, 0, -0.15], 0.025 * k)
        st.expire(0.025 * k)
    trail = st.entities()["trail"].primitives[0].points
    assert 13 <= len(trail) <= 26 and 0.076 <= trail[-1][0] <= 0.079  # a point every 50 ms or so
    assert 0.035 <= trail[-1][0] - trail[0][0] <= 0.040 + 1e-9  # the last second: 40 mm at 40 mm/s
    st.on_obstacles(resolve_obstacles([det("cat", [0, 0, -0.15], "cat_0")], catalogue))
    st.take_update(10.0)
    st.on_status({"obstacles": [{"id": "cat_0", "clearance_m": 0.02}, {"id": 3}, "junk",
                                {"id": "x", "clearance_m": "?"}]})
    changed, _ = st.take_update(10.1)
    assert [e.id for e in changed] == ["obstacle/cat_0"] and changed[0].metadata["clearance_m"] == "0.02"
    st.on_status({"obstacles": [{"id": "cat_0", "clearance_m": 0.0203}]})  # less than a millimetre: no resend
    assert st.take_update(10.2) == ([], [])


# ---------------------------------------------------------------------------------------------- reward


def test_the_planar_reward_grid_is_lowest_at_the_obstacle_and_zero_tracking_cost_on_the_nominal(catalogue):
    nominal = np.column_stack([np.linspace(0, 0.1, 51), np.zeros(51), np.full(51, -0.15)])
    cat = np.array([[0.05, 0.02, -0.15]])
    Q = np.eye(2) * 1000.0
    g = reward_grid(nominal, ["cat"], cat, catalogue, Q)
    rows, cols = g.reward.shape
    assert g.reward.dtype == np.float32 and rows * cols > 1000 and max(rows, cols) <= 81
    assert g.origin[2] == pytest.approx(-0.15) and g.cell >= 0.002
    i, j = np.unravel_index(np.argmin(g.obstacle_reward), g.obstacle_reward.shape)
    centre = g.origin[:2] + (np.array([j, i]) + 0.5) * g.cell
    assert np.linalg.norm(centre - cat[0, :2]) <= g.cell
    tracking = g.reward - g.obstacle_reward  # the cells along the nominal are at most half a cell off it
    assert -1000.0 * (g.cell / 2) ** 2 * 1.01 <= tracking.max() <= 0 and tracking.min() < -1.0
    lo = g.origin[:2]
    hi = lo + g.cell * np.array([cols, rows])
    assert np.all(lo <= nominal[:, :2].min(axis=0)) and np.all(hi >= nominal[:, :2].max(axis=0))


def test_the_field_is_wary_plots_within_the_nominals_resampling(catalogue):
    from wary.controller.planning.field import reward_field
    from wary.controller.view.reward import PATH_SPACING, field_at, field_terms

    t = np.linspace(0, 1, 40)
    nominal = np.column_stack([0.1 * t, 0.03 * np.sin(3 * t)])  # curved, unevenly long segments
    obs = np.array([[0.05, 0.02], [0.02, -0.01]])
    terms, _ = field_terms(["cat", "chair"], obs, catalogue, nominal)
    xs, ys = np.linspace(-0.03, 0.13, 41), np.linspace(-0.05, 0.07, 31)
    Q = np.diag([2000.0, 2000.0])  # isotropic: the nearest sample is then never cheaper than the foot
    exact = reward_field(xs, ys, nominal, Q, terms)
    X, Y = np.meshgrid(xs, ys)
    reward, obstacle = field_at(np.column_stack([X.ravel(), Y.ravel()]), nominal, Q, terms)
    tracking_exact = exact - reward_field(xs, ys, nominal, np.zeros((2, 2)), terms)
    tracking = (reward - obstacle).reshape(X.shape)
    # the nearest sample is at most half a spacing along the path from the foot of the perpendicular
    dist = np.sqrt(-tracking_exact / 2000.0)
    bound = 2000.0 * ((dist + PATH_SPACING / 2) ** 2 - dist**2)
    assert np.all(tracking <= tracking_exact + 1e-12) and np.all(tracking >= tracking_exact - bound - 1e-9)
    assert np.abs(tracking - tracking_exact).max() > 0  # they differ: not a function compared with itself
    assert np.allclose(obstacle.reshape(X.shape), exact - tracking_exact)


def test_the_3d_reward_cloud_surrounds_each_obstacle_within_its_reach(catalogue):
    nominal = np.column_stack([np.linspace(0, 0.1, 51), np.zeros(51), np.full(51, -0.15)])
    obs = np.array([[0.05, 0.02, -0.15], [0.02, -0.03, -0.14]])
    c = reward_cloud(nominal, ["cat", "marker"], obs, catalogue, np.eye(3) * 1000.0)
    assert len(c.points) > 100 and c.points.shape[1] == 3
    near = np.min(np.linalg.norm(c.points[:, None, :] - obs[None], axis=2), axis=1)
    assert near.max() < 0.07 and np.all(c.obstacle_reward < 0) and np.all(c.reward <= c.obstacle_reward + 1e-6)
    empty = reward_cloud(nominal, [], np.zeros((0, 3)), catalogue, np.eye(3))
    assert len(empty.points) == 0
    import foxglove.messages as m
    from wary.controller.view.foxglove_messages import cloud_message

    schema = m.PointCloud.get_schema()
    msg = protobuf_class_of(schema.name, schema.data).FromString(cloud_message(c, "PSM1_base", 1.7e9).encode())
    assert [f.name for f in msg.fields] == ["x", "y", "z", "reward", "obstacle_reward"] and msg.point_stride == 20
    data = np.frombuffer(msg.data, "<f4").reshape(-1, 5)
    assert np.allclose(data[:, :3], c.points, atol=1e-7) and np.array_equal(data[:, 4], c.obstacle_reward)


# ---------------------------------------------------------------------------------------------- the inbox


def test_the_inbox_drops_and_counts_malformed_and_foreign_messages_and_keeps_the_rest():
    inbox = ViewInbox(view_keys("PSM1", None, "scene/obstacles"), "PSM1_base")
    inbox.put(POSE, b"\x00\x01\x00\x00garbage")
    inbox.put(OBSTACLES, codec.encode_detections(codec.DetectionArray((det("cat", [0, 0, 0]),), 1.0, "world")))
    inbox.put(STATUS, codec.encode_string("[1, 2]"))
    inbox.put(PLAN, codec.encode_path(path([[0, 0, 0]])))
    inbox.put(NOMINAL, b"")
    rec = inbox.take()
    assert rec.pose is None and rec.obstacles is None and rec.status is None and rec.nominal is None
    assert rec.plan is not None and rec.plan.frame_id == "PSM1_base"
    assert inbox.dropped_snapshot() == {POSE: {"malformed": 1}, OBSTACLES: {"wrong frame": 1},
                                        STATUS: {"malformed": 1}, PLAN: {}, NOMINAL: {"malformed": 1}}
    inbox.put(STATUS, codec.encode_string(json.dumps({"state": "idle"})))
    inbox.put(POSE, codec.encode_pose_stamped(codec.PoseStamped([0.01, 0, -0.1], stamp=2.0, frame_id="")))
    rec = inbox.take()
    assert rec.status == {"state": "idle"} and rec.status_text == '{"state": "idle"}'
    assert rec.pose is not None and inbox.take().pose is None  # only what is new
    assert inbox.received.snapshot()[STATUS] == 2


# ---------------------------------------------------------------------------------------------- foxglove


def test_scene_updates_decode_with_the_schema_the_server_advertises(catalogue):
    import foxglove.messages as m
    from wary.controller.view.foxglove_messages import grid_message, scene_update

    st = ViewState(catalogue)
    st.on_obstacles(resolve_obstacles([det("chair", [0.05, 0, -0.15], "chair_1")], catalogue))
    st.on_plan(path([[0, 0, -0.15], [0.0011, 0.0002, -0.15], [0.003, 0.0005, -0.15]]), 0.0)
    st.on_pose([0, 0, -0.15], 0.0)
    entities, _ = st.take_update(0.0)
    msg = scene_update(entities, ["obstacle/old"], "PSM1_base", 1.7e9)
    schema = m.SceneUpdate.get_schema()
    decoded = protobuf_class_of(schema.name, schema.data).FromString(msg.encode())
    by_id = {e.id: e for e in decoded.entities}
    assert set(by_id) == {"obstacle/chair_1", "plan", "instrument"}
    assert [d.id for d in decoded.deletions] == ["obstacle/old"]
    chair = by_id["obstacle/chair_1"]
    assert {kv.key: kv.value for kv in chair.metadata}["class"] == "chair" and len(chair.cubes) == 2
    points = [[p.x, p.y, p.z] for p in by_id["plan"].lines[0].points]
    assert np.array_equal(points, st.plan.positions)  # doubles, exactly
    g = reward_grid(np.array([[0, 0, -0.15], [0.1, 0, -0.15]]), ["chair"], np.array([[0.05, 0.01, -0.15]]),
                    catalogue, np.eye(2) * 1000)
    gs = m.Grid.get_schema()
    grid = protobuf_class_of(gs.name, gs.data).FromString(grid_message(g, "PSM1_base", 1.7e9).encode())
    values = np.frombuffer(grid.data, "<f4").reshape(g.reward.shape[0], grid.column_count, 2)
    assert np.array_equal(values[..., 0], g.reward) and grid.cell_stride == 8


# ---------------------------------------------------------------------------------------------- the MCAP file


def test_the_mcap_log_is_renamed_when_done_and_never_overwrites(tmp_path):
    import foxglove
    from mcap.reader import make_reader

    target = tmp_path / "a.mcap"
    ctx = foxglove.Context()
    log = McapLog(target, ctx)
    ch = foxglove.Channel("/x", schema={"title": "t", "type": "object"}, context=ctx)
    assert partial_path(target).exists() and not target.exists()
    for i in range(10):
        ch.log({"i": i})
    assert log.close() == target and not partial_path(target).exists()
    with open(target, "rb") as f:
        assert [json.loads(m.data)["i"] for _, _, m in make_reader(f).iter_messages()] == list(range(10))
    with pytest.raises(InputError, match="never overwrites") as err:
        McapLog(target, foxglove.Context())
    assert err.value.field == "--mcap"
    other = tmp_path / "b.mcap"
    partial_path(other).write_bytes(b"an earlier run")
    with pytest.raises(InputError, match="unfinished log"):
        McapLog(other, foxglove.Context())
    assert partial_path(other).read_bytes() == b"an earlier run"
    with pytest.raises(InputError, match="does not exist"):
        McapLog(tmp_path / "nowhere" / "c.mcap", foxglove.Context())
    late = tmp_path / "late.mcap"
    log = McapLog(late, foxglove.Context())
    late.write_bytes(b"someone else's")
    assert log.close() == partial_path(late) and late.read_bytes() == b"someone else's"


def test_wary_view_refuses_bad_options_with_exit_2_naming_them(tmp_path, capsys):
    import socket

    from wary.controller.cli import main

    existing = tmp_path / "old.mcap"
    existing.write_bytes(b"keep me")
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        busy = str(taken.getsockname()[1])
        for args, named in ((["--port", "70000"], "--port"), (["--model", str(tmp_path)], "--model"),
                            (["--port", "0", "--mcap", str(existing)], str(existing)),
                            (["--port", busy, "--mcap", str(tmp_path / "new.mcap")], "--port"),
                            (["--rate", "0"], "--rate"), (["--obstacles-key", "a/*"], "--obstacles-key"),
                            (["--nice", "25"], "--nice")):
            # --nice 0: in this process, the default would lower the test run's own priority
            assert main(["view", "--nice", "0", *args]) == 2, args
            err = capsys.readouterr().err
            assert "wary view: error:" in err and named in err, (args, err)
    assert existing.read_bytes() == b"keep me" and not partial_path(existing).exists()
    assert not (tmp_path / "new.mcap").exists() and not partial_path(tmp_path / "new.mcap").exists()


def test_the_hint_names_what_to_connect_to():
    assert view_hint(["tcp/0.0.0.0:7447"]) == ("live view: wary view --connect tcp/127.0.0.1:7447, then open Foxglove "
                                               "on ws://localhost:8765")
    line = view_hint(["tcp/127.0.0.1:1", "tcp/127.0.0.1:2"], model="m", arm="PSM2")
    assert "--connect tcp/127.0.0.1:1 --connect tcp/127.0.0.1:2 --arm PSM2 --model m" in line
    assert "--config deploy/zenoh/operator.json5" in view_hint([], config="deploy/zenoh/operator.json5")


def test_a_top_view_of_the_entities_is_drawn(tmp_path, catalogue):
    from wary.controller.view.top_view import draw_top_view

    st = ViewState(catalogue)
    st.on_obstacles(resolve_obstacles([det("cat", [0.05, 0.02, -0.15], "cat_0")], catalogue))
    st.on_nominal(path([[0, 0, -0.15], [0.1, 0, -0.15]]))
    st.on_pose([0.02, 0.0, -0.15], 0.0)
    g = reward_grid(st.nominal.positions, ["cat"], np.array([[0.05, 0.02, -0.15]]), catalogue, np.eye(2) * 1000)
    out = draw_top_view(tmp_path / "top.png", list(st.entities().values()), g, "test")
    assert out.stat().st_size > 10_000
