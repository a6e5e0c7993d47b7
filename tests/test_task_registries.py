"""Tasks plug in by name: scene sections, simulator rigs and commands, a toy second task, duplicates.

The toy task ("post": a square post on the table beside the path, and a counter of physics steps)
is registered by these tests alone, through the same registries the sweeping task fills from its
entry points, without editing any generic module.
"""

from __future__ import annotations

import json
import re
import textwrap
from collections import Counter
from dataclasses import replace

import numpy as np
import pytest
from pydantic import BaseModel, ConfigDict, Field
from wary.controller.base.errors import InputError
from wary.controller.base.registry import Registry, RegistryError
from wary.controller.formats.scene import Scene, load_scene
from wary.controller.formats.sections import ENTRY_POINT_GROUP, SECTIONS, SceneSection, register_section
from wary.controller.wire import codec
from wary.sim.layout import BoxBody, layout_scene, plain_layout
from wary.sim.rigs import RIGS, NodeExtension, SimRig, WorldRig
from wary.sim.world import World

from tests.support.fake_session import FakeSession, Sample
from tests.support.paths import ROOT

TOY = "post"
SHIFT = np.array([0.001, 0.0, 0.0])  # m: where the toy rig says the obstacles have moved


class PostSetup(BaseModel):
    """The toy section: a post of ``side`` m, ``offset`` (2,) m from the start in plane coordinates."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    side: float = Field(0.01, gt=0, le=0.05)
    offset: tuple[float, float] = (0.05, 0.03)


def _planar_only(scene, setup) -> None:
    if scene.dim != 2:
        raise ValueError(f"post: the toy task is planar, but start has {scene.dim} coordinates")


def post_layout(scene, origin, geometry_for):
    """The plain layout plus the post, a fixture standing on the table."""
    setup = scene.section(TOY)
    base = plain_layout(scene, origin, geometry_for)
    top = base.table.center[2] + base.table.extents[2] / 2
    xy = base.start[:2] + np.array(setup.offset)
    post = BoxBody(np.array([xy[0], xy[1], top + setup.side / 2]), np.full(3, setup.side), name=TOY)
    return replace(base, fixtures=(post,), extra={"side": setup.side})


class PostRig(WorldRig):
    """Counts the hooks the world calls; says the obstacles have moved 1 mm along x."""

    def __init__(self, world):
        self.world = world
        self.calls: Counter = Counter()
        self.post = world.fixture_bodies[0]

    def reset(self) -> None:
        self.calls["reset"] += 1

    def before_step(self) -> None:
        self.calls["before"] += 1

    def after_step(self) -> None:
        self.calls["after"] += 1

    def moving_bodies(self) -> list[int]:
        return [self.post]

    def positions(self) -> np.ndarray:
        obs = self.world.layout.obstacles
        return np.array([ob.position + SHIFT for ob in obs]).reshape(-1, 3)


class PostNode(NodeExtension):
    """Answers every ``post/ping`` (a JSON string) with the physics steps so far, on ``post/pong``."""

    def __init__(self, context):
        self.ctx = context
        self.pings: list[str] = []
        self.published = 0

    def open(self) -> None:
        self.pong = self.ctx.declare_publisher("post/pong")
        self.ctx.declare_subscriber("post/ping", self._on_ping)

    def _on_ping(self, sample) -> None:
        self.ctx.received("post/ping")
        try:
            self.pings.append(json.loads(codec.decode_string(sample.payload.to_bytes()))["ask"])
        except Exception as exc:
            self.ctx.drop("post/ping", str(exc))

    def apply(self) -> bool:
        answered, self.pings = bool(self.pings), []
        return answered

    def publish(self) -> None:
        self.published += 1
        self.pong.put(codec.encode_string(json.dumps({"sim_time": self.ctx.sim_time()})))


SECTION = SceneSection(TOY, PostSetup, _planar_only)
RIG = SimRig(TOY, post_layout, PostRig, PostNode, ("post/ping",))


@pytest.fixture
def toy_task():
    """The toy task registered in the process-wide registries for one test."""
    register_section(SECTION)
    RIGS.register(RIG)
    try:
        yield
    finally:
        SECTIONS.remove(TOY)
        RIGS.remove(TOY)


def toy_scene(**post) -> Scene:
    return Scene.model_validate({
        "start": [0.0, 0.0], "goal": [0.1, 0.0], "obstacles": [{"class": "cat", "position": [0.05, -0.03]}],
        TOY: post,
    })


def test_a_toy_task_is_validated_laid_out_and_built_with_its_rig(toy_task):
    scene = toy_scene(side=0.02)
    assert scene.section(TOY) == PostSetup(side=0.02) and scene.post.side == 0.02
    assert scene.section("sweep") is None and list(scene.sections) == [TOY]
    lay = layout_scene(scene)
    assert lay.rig == TOY and lay.extra == {"side": 0.02} and lay.fixtures[0].name == TOY
    np.testing.assert_allclose(lay.fixtures[0].extents, [0.02] * 3)
    with World(lay) as world:
        assert isinstance(world.rig, PostRig) and len(world.fixture_bodies) == 1
        world.step(5)
        assert world.rig.calls == Counter(before=5, after=5)
        world.reset_joints(world.joint_state()[0])
        assert world.rig.calls["reset"] == 1
        assert len(world.body_poses()) == 1  # the rig's moving body
        np.testing.assert_allclose(world.obstacle_positions()[0], lay.obstacles[0].position + SHIFT)
    # without the section: the plain layout and no rig
    plain = layout_scene(Scene(start=(0.0, 0.0), goal=(0.1, 0.0)))
    assert plain.rig is None and plain.fixtures == ()


def test_a_toy_section_is_checked_like_a_field(toy_task, tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(json.dumps({"start": [0, 0], "goal": [0.1, 0], TOY: {"side": -1}}))
    with pytest.raises(InputError) as info:
        load_scene(path)
    assert info.value.field == "post.side" and str(path) in str(info.value)
    path.write_text(json.dumps({"start": [0, 0], "goal": [0.1, 0], TOY: {"colour": 1}}))
    with pytest.raises(InputError, match="unknown key") as info:
        load_scene(path)
    assert info.value.field == "post.colour"
    path.write_text(json.dumps({"start": [0, 0, 0], "goal": [0.1, 0, 0], TOY: {}}))
    with pytest.raises(InputError, match="the toy task is planar"):
        load_scene(path)
    path.write_text(json.dumps({"start": [0, 0], "goal": [0.1, 0], TOY: None}))
    assert load_scene(path).section(TOY) is None  # null: no section, as with an optional field


def test_an_unregistered_key_stays_an_unknown_key(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text(json.dumps({"start": [0, 0], "goal": [0.1, 0], TOY: {}}))
    with pytest.raises(InputError, match="unknown key") as info:
        load_scene(path)
    assert info.value.field == TOY
    path.write_text(json.dumps({"start": [0, 0], "goal": [0.1, 0], TOY: None}))
    with pytest.raises(InputError, match="unknown key"):  # even when null
        load_scene(path)
    # the scene's own errors come first, as pydantic lists fields before unknown keys
    path.write_text(json.dumps({"start": [0, 0], "goal": [0.1], "zzz": 1, "duration": -1}))
    with pytest.raises(InputError) as info:
        load_scene(path)
    assert info.value.field == "duration"


def test_a_toy_rig_extends_the_simulator_node(toy_task):
    from wary.sim.node import SimConfig, SimNode

    session = FakeSession()
    node = SimNode(SimConfig(scene=toy_scene()), session=session)
    try:
        ext = node.extension
        assert isinstance(ext, PostNode) and "PSM1/post/ping" in session.subs
        session.subs["PSM1/post/ping"].callback(Sample(codec.encode_string('{"ask": "steps"}')))
        session.subs["PSM1/post/ping"].callback(Sample(b"junk"))
        diag = node.diagnostics()
        assert diag["received"]["post/ping"] == 2 and diag["dropped"]["post/ping"] == 1
        # every registered rig's input topics, in the order of the rigs' names
        assert list(diag["received"]) == ["servo_cp", "move_cp", "state_command", "post/ping", "sim/place_objects"]
        node.process_inbox(0.0)  # the rig's apply() answered: the obstacles are published at once
        assert ext.published == 1 and len(session.sent["PSM1/post/pong"]) == 1
        dets = codec.decode_detections(session.sent["scene/obstacles"][-1]).detections
        assert dets[0].id == "cat_0" and dets[0].position[0] == pytest.approx(node.layout.obstacles[0].position[0]
                                                                              + 0.001)
    finally:
        node.close()
    assert {"PSM1/post/pong", "PSM1/post/ping", "PSM1/measured_cp"} <= set(session.undeclared)


def test_a_plain_scene_has_no_extension_and_the_same_status_document():
    from wary.sim.node import SimConfig, SimNode

    session = FakeSession()
    node = SimNode(SimConfig(scene=Scene(start=(0.0, 0.0), goal=(0.1, 0.0))), session=session)
    try:
        assert type(node.extension) is NodeExtension and node.world.rig is None
        assert sorted(session.subs) == ["PSM1/move_cp", "PSM1/servo_cp", "PSM1/state_command"]
        # the document's shape does not depend on the scene: the installed rigs' topics are counted
        doc = node.diagnostics()
        for counts in (doc["received"], doc["dropped"], doc["ignored"]):
            assert counts == {"servo_cp": 0, "move_cp": 0, "state_command": 0, "sim/place_objects": 0}
        assert list(doc) == ["arm", "state", "is_homed", "is_busy", "mode", "fault", "received", "dropped",
                             "ignored", "clamped", "sim_time", "wall_time", "physics_steps", "overruns",
                             "step_us_p50", "step_us_p99", "publish_us_p50", "publish_us_p99", "publish_hz",
                             "publish_gaps", "publish_gap_ms_max", "servo_cp_late", "servo_cp_delay_ms_max",
                             "cpu_pressure_us", "contacts"]
    finally:
        node.close()


def test_duplicate_registrations_are_errors(toy_task):
    with pytest.raises(RegistryError, match="duplicate scene section 'post'"):
        register_section(SceneSection(TOY, PostSetup))
    with pytest.raises(RegistryError, match="duplicate simulator rig 'post'"):
        RIGS.register(SimRig(TOY, post_layout))
    # the sweeping task's names come from its entry points: taking them is a duplicate too
    with pytest.raises(RegistryError, match="duplicate scene section 'sweep'"):
        register_section(SceneSection("sweep", PostSetup))
    with pytest.raises(RegistryError, match="duplicate simulator rig 'sweep'"):
        RIGS.register(SimRig("sweep", post_layout))
    for taken in ("walls", "dim", "section"):  # a field, a property, a method of the scene
        with pytest.raises(RegistryError, match="a scene's own key cannot be a section"):
            register_section(SceneSection(taken, PostSetup))
    with pytest.raises(RegistryError, match="plain word"):
        register_section(SceneSection("my.task", PostSetup))


def test_duplicate_and_built_in_command_names_are_errors():
    from wary.controller.cli import COMMANDS

    class Command:
        def __init__(self, name):
            self.name = name

        def add_parser(self, sub):
            sub.add_parser(self.name).set_defaults(func=lambda _args: 0)

    with pytest.raises(RegistryError, match="duplicate command 'sweep'"):
        COMMANDS.register(Command("sweep"))
    with pytest.raises(RegistryError, match="'sim' is a built-in command"):
        COMMANDS.register(Command("sim"))
    COMMANDS.register(Command(TOY))
    try:
        from wary.controller.cli import main

        assert main([TOY]) == 0
    finally:
        COMMANDS.remove(TOY)


def test_the_sweeping_task_comes_from_its_entry_points():
    from wary.controller.cli import COMMANDS, build_parser

    for registry in (SECTIONS, RIGS, COMMANDS):
        assert "sweep" in registry.names()
        assert registry.origin("sweep").startswith("entry point (wary: wary.controller.tasks.sweep")
    choices = list(build_parser()._subparsers._group_actions[0].choices)
    assert choices[choices.index("demo") + 1] == "sweep"  # where `wary --help` always listed it


def test_a_distribution_adds_a_task_by_entry_points(tmp_path, monkeypatch):
    pkg = tmp_path / "wary_posttask"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(textwrap.dedent('''
        from tests.test_task_registries import RIG, SECTION
        WRONG = type("W", (), {"name": "other"})()
    '''))
    info = tmp_path / "wary_posttask-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: wary-posttask\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[{ENTRY_POINT_GROUP}]\npost = wary_posttask:SECTION\n"
                                           "[wary.sim_rigs]\npost = wary_posttask:RIG\n"
                                           "[test.wrong]\npost = wary_posttask:WRONG\n"
                                           "[test.broken]\npost = wary_posttask:MISSING\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    sections = Registry(ENTRY_POINT_GROUP, "scene section")
    assert sections.get(TOY) is SECTION and sections.origin(TOY) == "entry point (wary-posttask: wary_posttask:SECTION)"
    assert Registry("wary.sim_rigs", "simulator rig").get(TOY) is RIG
    with pytest.raises(RegistryError, match="names a thing called 'other'; the two names must agree"):
        Registry("test.wrong", "thing").load_entry_points()
    with pytest.raises(RegistryError, match=r"'post' \(wary-posttask: wary_posttask:MISSING\) failed to load"):
        Registry("test.broken", "thing").get(TOY)
    with pytest.raises(RegistryError, match="unknown thing 'nothing'; registered: none"):
        Registry("test.none", "thing").get("nothing")


def test_generic_modules_name_no_task():
    """Only a task's own package may name it (its scene section's name), not even in a comment."""
    tasks = [n for n in SECTIONS.names() if n != TOY]
    assert "sweep" in tasks
    pattern = re.compile("|".join(tasks), re.IGNORECASE)
    named = []
    for top in ("controller", "obstacle_classes", "sim", "wary"):
        for path in sorted((ROOT / top).rglob("*")):
            rel = path.relative_to(ROOT)
            if not path.is_file() or path.suffix in (".pyc", ".nbi", ".nbc") or "__pycache__" in rel.parts:
                continue
            if rel.parts[:2] == ("controller", "tasks") and len(rel.parts) > 3 and rel.parts[2] in tasks:
                continue
            if pattern.search(path.read_text(errors="replace")) or pattern.search(path.name):
                named.append(str(rel))
    assert named == []
