"""``wary import``: real rosbag2 bags (sqlite3 and MCAP, written by rosbags' writer) read back into demonstrations."""

from __future__ import annotations

import sqlite3

import numpy as np
import pytest
import yaml
from hypothesis import given
from hypothesis import strategies as st
from wary.controller.base.errors import InputError
from wary.controller.cli import main
from wary.controller.formats.demonstrations import load_demo_dir
from wary.controller.formats.motion_options import MotionOptions
from wary.controller.formats.motions import KEPT, RETURN, SHORT, find_motions
from wary.controller.wire import codec

from tests.support.bags import detection_messages, pose_messages, write_bag
from tests.support.fuzzing import fuzz_settings, mutated_bytes

RATE = 500.0
A = np.array([-0.03, -0.02, -0.14])
B = np.array([0.05, 0.04, -0.16])
VASE = np.array([0.01, 0.012, -0.15])
T0 = 1_700_000_000.0  # the arm's wall clock


class Session:
    """A person at the console: rests and minimum-jerk motions, sampled at 500 Hz with 20 um of sensor noise."""

    def __init__(self, seed: int = 0):
        self.t: list[np.ndarray] = []
        self.x: list[np.ndarray] = []
        self.now = 0.0
        self.marks: dict[str, float] = {}
        self.rng = np.random.default_rng(seed)

    def rest(self, p, seconds: float) -> Session:
        t = np.arange(0.0, seconds, 1 / RATE)
        self.t.append(self.now + t)
        self.x.append(np.repeat(np.asarray(p, float)[None], len(t), 0))
        self.now += seconds
        return self

    def move(self, a, b, seconds: float, mark: str | None = None) -> Session:
        if mark:
            self.marks[mark] = self.now
        t = np.arange(0.0, seconds, 1 / RATE)
        s = t / seconds
        s = 10 * s**3 - 15 * s**4 + 6 * s**5
        a, b = np.asarray(a, float), np.asarray(b, float)
        self.t.append(self.now + t)
        self.x.append(a + s[:, None] * (b - a))
        self.now += seconds
        return self

    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        t = np.concatenate(self.t)
        x = np.concatenate(self.x)
        return T0 + t, x + self.rng.normal(0.0, 2e-5, x.shape)


def teaching_session() -> Session:
    """Two demonstrations A -> B (the second with a vase placed before it), a return between them, a nudge."""
    return (Session().rest(A, 1.0).move(A, B, 3.0, "first").rest(B, 1.0).move(B, A, 2.0, "return")
            .rest(A, 1.0).move(A, B, 3.0, "second").rest(B, 1.0).move(B, B + np.array([0.006, 0, 0]), 0.5).rest(B, 1.0))


def bag_of(tmp_path, name, storage, session: Session, *, frame="PSM1_base", obstacles=True, vase_from="return"):
    t, x = session.arrays()
    topics = {"/PSM1/measured_cp": (codec.POSE_STAMPED, pose_messages(t, x, frame))}
    if obstacles:
        appear = T0 + session.marks[vase_from] + 0.5

        def schedule(tt):  # the vase is put down while the tool is brought back
            return [("vase", VASE + np.array([1e-4, 0, 0]) * np.sin(tt))] if tt >= appear else []

        topics["/scene/obstacles"] = (codec.DETECTION3D_ARRAY,
                                      detection_messages(np.arange(t[0], t[-1], 0.1), schedule=schedule, frame=frame))
    return write_bag(tmp_path / name, storage, topics)


def run(*argv) -> int:
    return main(["import", *map(str, argv)])


# ---------------------------------------------------------------------------- the segmentation (pure)


def test_motions_between_rests_with_the_return_and_the_nudge_left_out():
    t, x = teaching_session().arrays()
    motions = find_motions(t - T0, x)
    assert [m.verdict for m in motions] == [KEPT, RETURN, KEPT, SHORT]
    first, _, second, nudge = motions
    assert first.start == pytest.approx(1.0, abs=0.3) and first.end == pytest.approx(4.0, abs=0.3)
    assert second.start == pytest.approx(8.0, abs=0.3)
    assert first.length == pytest.approx(np.linalg.norm(B - A), rel=0.05)
    assert nudge.length < 0.02
    kept = find_motions(t - T0, x, MotionOptions(keep_returns=True))
    assert [m.verdict for m in kept] == [KEPT, KEPT, KEPT, SHORT]


def test_a_recording_without_rests_is_one_motion_and_a_still_one_none():
    s = Session().move(A, B, 2.0)
    t, x = s.arrays()
    motions = find_motions(t, x)
    assert len(motions) == 1 and motions[0].verdict == KEPT and motions[0].first == 0
    t, x = Session().rest(A, 3.0).arrays()
    assert find_motions(t, x) == []


def test_a_longer_rest_time_merges_motions_separated_by_short_pauses():
    s = Session().rest(A, 1.0).move(A, B, 2.0).rest(B, 0.2).move(B, A, 2.0).rest(A, 1.0)
    t, x = s.arrays()
    assert len(find_motions(t, x, MotionOptions(rest_time=0.1, keep_returns=True))) == 2
    assert len(find_motions(t, x, MotionOptions(rest_time=0.5))) == 1


def test_bad_segmentation_options_name_the_option():
    with pytest.raises(InputError, match="rest_speed"):
        MotionOptions(rest_speed=0.0)
    assert run("b", "-o", "d", "--min-length", "-1") == 2


# ---------------------------------------------------------------------------- real bags


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_a_teaching_session_becomes_one_demonstration_per_motion(tmp_path, storage, capsys):
    bag = bag_of(tmp_path, "session", storage, teaching_session())
    out = tmp_path / "demos"
    assert run(bag, "-o", out) == 0
    printed = capsys.readouterr().out
    demos = load_demo_dir(out)
    assert [d.name for d in demos] == ["session_01", "session_02"]
    for d in demos:
        assert d.dim == 3 and d.frame == "PSM1_base"
        assert np.linalg.norm(d.x[0] - A) < 0.002 and np.linalg.norm(d.x[-1] - B) < 0.002
        assert 2.0 < d.duration < 3.1 and d.t[0] == 0.0
        assert np.all(np.diff(d.t)[:-1] >= 0.01 - 1e-6)  # thinned to 100 Hz (the last sample is always kept)
    # the vase was put down during the return: the first demonstration has no obstacle, the second has it
    assert demos[0].obstacles == ()
    (vase,) = demos[1].obstacles
    assert vase.class_name == "vase" and np.allclose(vase.position, VASE, atol=2e-4)
    assert "session_01" in printed and "vase (10, 12, -150) mm" in printed
    assert "a return to where the previous demonstration started" in printed
    assert "shorter than --min-length" in printed


def test_a_single_storage_file_reads_like_its_bag_directory(tmp_path):
    bag = bag_of(tmp_path, "session", "mcap", teaching_session())
    (mcap,) = bag.glob("*.mcap")
    assert run(mcap, "-o", tmp_path / "demos") == 0
    assert [d.name for d in load_demo_dir(tmp_path / "demos")] == ["session_01", "session_02"]


def test_keep_returns_and_the_segmentation_options(tmp_path):
    bag = bag_of(tmp_path, "session", "sqlite3", teaching_session())
    assert run(bag, "-o", tmp_path / "all", "--keep-returns") == 0
    demos = load_demo_dir(tmp_path / "all")
    assert len(demos) == 3 and np.linalg.norm(demos[1].x[-1] - A) < 0.002
    assert run(bag, "-o", tmp_path / "short", "--min-length", "0.003") == 0
    assert len(load_demo_dir(tmp_path / "short")) == 3  # the 6 mm nudge counts now


def test_several_bags_one_demonstration_each_with_the_scene_obstacles(tmp_path, capsys):
    scene = tmp_path / "scene.yaml"
    scene.write_text(yaml.safe_dump({"start": A.tolist(), "goal": B.tolist(),
                                     "obstacles": [{"class": "vase", "position": VASE.tolist()}]}))
    bags = [bag_of(tmp_path, f"trial{i}", storage, Session(i).rest(A, 0.8).move(A, B, 2.5).rest(B, 0.8),
                   obstacles=False)
            for i, storage in enumerate(["sqlite3", "mcap", "sqlite3"])]
    out = tmp_path / "demos"
    assert run(*bags, "-o", out, "--scene", scene) == 0
    demos = load_demo_dir(out)
    assert [d.name for d in demos] == ["trial0_01", "trial1_01", "trial2_01"]
    assert all(d.obstacles[0].class_name == "vase" and np.allclose(d.obstacles[0].position, VASE) for d in demos)
    # without --scene and without an obstacles topic: obstacle-free demonstrations (the nominal skill)
    assert run(*bags, "-o", tmp_path / "free") == 0
    assert all(d.is_nominal for d in load_demo_dir(tmp_path / "free"))


def test_an_existing_demonstration_is_not_overwritten_unless_asked(tmp_path, capsys):
    bag = bag_of(tmp_path, "session", "sqlite3", teaching_session())
    out = tmp_path / "demos"
    assert run(bag, "-o", out) == 0
    before = (out / "session_01.csv").read_bytes()
    (out / "session_01.csv").write_text("t,x,y,z\n0,0,0,0\n1,0,0,0\n")
    assert run(bag, "-o", out) == 2
    assert "session_01.yaml already exists" in capsys.readouterr().err
    assert run(bag, "-o", out, "--overwrite") == 0
    assert (out / "session_01.csv").read_bytes() == before


# ---------------------------------------------------------------------------- bad bags: one line, exit 2, no output


def _fails(capsys, *argv) -> str:
    assert run(*argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert err.startswith("wary import: error: ")
    return err


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_a_wrong_frame_names_the_topic_and_the_frame(tmp_path, storage, capsys):
    good = bag_of(tmp_path, "good", storage, teaching_session())
    bad = bag_of(tmp_path, "bad", storage, teaching_session(), frame="world", obstacles=False)
    out = tmp_path / "demos"
    err = _fails(capsys, good, bad, "-o", out)
    assert f"{bad}: /PSM1/measured_cp: message 0 is in frame 'world', expected 'PSM1_base' (--frame)" in err
    assert not out.exists()  # the good bag's demonstrations are not written either
    assert run(bad, "-o", out, "--frame", "world") == 0  # the frame the user expects
    perceived = bag_of(tmp_path, "camera", storage, teaching_session(), frame="camera")
    err = _fails(capsys, perceived, "-o", tmp_path / "other", "--frame", "PSM1_base")
    assert f"{perceived}: /scene/obstacles: message 0 is in frame 'camera'" in err


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_a_missing_topic_names_the_bag_and_the_topic(tmp_path, storage, capsys):
    bag = bag_of(tmp_path, "session", storage, teaching_session(), obstacles=False)
    out = tmp_path / "demos"
    err = _fails(capsys, bag, "-o", out, "--arm", "PSM2")
    assert f"{bag}: /PSM2/measured_cp: no such topic in this bag (topics: /PSM1/measured_cp)" in err
    err = _fails(capsys, bag, "-o", out, "--obstacles-topic", "/scene/obstacles")
    assert f"{bag}: /scene/obstacles: no such topic" in err
    assert not out.exists()


def test_a_topic_of_another_type_and_an_empty_topic(tmp_path, capsys):
    wrong = write_bag(tmp_path / "wrong", "mcap", {
        "/PSM1/measured_cp": (codec.STRING, [(1.0, codec.encode_string("hello"))])})
    err = _fails(capsys, wrong, "-o", tmp_path / "d")
    assert "/PSM1/measured_cp: has type std_msgs/msg/String, expected geometry_msgs/msg/PoseStamped" in err
    empty = write_bag(tmp_path / "empty", "sqlite3", {"/PSM1/measured_cp": (codec.POSE_STAMPED, [])})
    err = _fails(capsys, empty, "-o", tmp_path / "d")
    assert f"{empty}: /PSM1/measured_cp: expected at least 2 poses, found 0" in err
    assert not (tmp_path / "d").exists()


def test_corrupt_bags_and_messages(tmp_path, capsys):
    garbage = tmp_path / "garbage.mcap"
    garbage.write_bytes(b"\x89MCAP0\r\n" + bytes(range(256)) * 4)
    assert "cannot read the bag" in _fails(capsys, garbage, "-o", tmp_path / "d")
    bag = bag_of(tmp_path, "session", "sqlite3", teaching_session())
    (db,) = bag.glob("*.db3")
    with sqlite3.connect(db) as con:  # one pose's CDR cut short
        con.execute("UPDATE messages SET data = X'00010000ff' WHERE id = (SELECT MIN(id) + 5 FROM messages "
                    "WHERE topic_id = (SELECT id FROM topics WHERE name = '/PSM1/measured_cp'))")
    err = _fails(capsys, bag, "-o", tmp_path / "d")
    assert f"{bag}: /PSM1/measured_cp: message 5 does not decode" in err
    truncated = bag_of(tmp_path, "cut", "mcap", teaching_session())
    (mcap,) = truncated.glob("*.mcap")
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    assert "cannot read the bag" in _fails(capsys, truncated, "-o", tmp_path / "d")
    assert "bag not found" in _fails(capsys, tmp_path / "nowhere", "-o", tmp_path / "d")
    assert not (tmp_path / "d").exists()


# ---------------------------------------------------------------------------- fuzzing: only InputError, naming the bag

_FUZZ_BAGS: dict[str, bytes] = {}


def _real_bag(storage: str) -> bytes:
    """A small real bag's storage file (its bytes), made once per storage."""
    if storage not in _FUZZ_BAGS:
        import tempfile
        from pathlib import Path

        with tempfile.TemporaryDirectory() as tmp:
            s = Session().rest(A, 0.2).move(A, B, 0.4, "first").rest(B, 0.2)
            bag = bag_of(Path(tmp), "b", storage, s, vase_from="first")
            (data,) = [p.read_bytes() for p in bag.iterdir() if p.suffix in (".db3", ".mcap")]
            _FUZZ_BAGS[storage] = data
    return _FUZZ_BAGS[storage]


@pytest.mark.parametrize("storage,suffix", [("sqlite3", ".db3"), ("mcap", ".mcap")])
@fuzz_settings(40)
@given(data=st.data())
def test_a_mutated_storage_file_raises_only_input_error_naming_it(tmp_path_factory, storage, suffix, data):
    from wary.controller.formats.bags import read_bag

    raw = data.draw(mutated_bytes(_real_bag(storage)))
    path = tmp_path_factory.mktemp("fuzz") / f"bag{suffix}"
    path.write_bytes(raw)
    try:
        read_bag(path, "/PSM1/measured_cp", "/scene/obstacles", obstacles_required=False)
    except InputError as exc:
        assert str(exc).startswith(str(path)), exc
