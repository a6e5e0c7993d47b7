"""``kill -9`` during ``wary learn`` and ``wary record`` never leaves a half-written model or demonstration.

Two kinds of kill, each on a real ``wary`` subprocess:

* at random moments (seeded delays spread over the command's measured run time), from outside;
* at every ``fsync`` of the command's writes (``tests/fault_wrapper.py``: the process SIGKILLs itself
  just before its K-th fsync), which puts a kill between each step of the atomic writes.

After each kill the output must be the old content or the complete new one: a model directory that
``read_model`` reads with the old or the new files (never a mix), demonstrations that
``load_demo_dir`` reads, the old ones byte for byte; leftovers only hidden ``.tmp`` files that no
reader looks at.
"""

from __future__ import annotations

import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from wary.controller.formats.demonstrations import load_demo_dir, load_demonstration, read_trajectory_csv
from wary.controller.model.files import read_model
from wary.sim.launch import SimProcess

from tests.support.paths import ROOT

DEMOS = ROOT / "examples" / "planar" / "demos"
WRAPPER = ROOT / "tests" / "support" / "fault_wrapper.py"
LEARN = ("--denoise", "mean", "-q")
OLD_HORIZON, NEW_HORIZON = 10, 12

pytestmark = pytest.mark.integration


def wary(*args: str, kill_at: int = 0) -> list[str]:
    return [sys.executable, str(WRAPPER), str(kill_at), *args]


def run(cmd: list[str], timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, stdin=subprocess.DEVNULL)


def fsync_count(result: subprocess.CompletedProcess) -> int:
    assert result.returncode == 0, result.stderr
    line = [x for x in result.stderr.splitlines() if x.startswith("fsync calls: ")][-1]
    return int(line.split(": ")[1])


def kill_after(cmd: list[str], delay: float) -> int:
    """Start ``cmd``, SIGKILL its process group after ``delay`` s (if still running); its exit code."""
    proc = subprocess.Popen(
        cmd, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        proc.wait(delay)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
    return proc.wait(30.0)


def hidden_leftovers(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir() if p.name.startswith("."))


# ------------------------------------------------------------------------------------- learn


def model_files(directory: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(directory)): p.read_bytes() for p in sorted(directory.rglob("*")) if p.is_file()
    }


@pytest.fixture(scope="module")
def learned(tmp_path_factory):
    """Demonstrations, an old model (horizon 10) and a reference new one (horizon 12); the new
    learn's fsync count and wall time (the span of the random kills)."""
    root = tmp_path_factory.mktemp("learn_kill")
    demos = root / "demos"
    demos.mkdir()
    for name in ("nominal_01", "cat_01"):
        for ext in ("yaml", "csv"):
            shutil.copy(DEMOS / f"{name}.{ext}", demos)
    old = root / "old"
    fsync_count(run(wary("learn", str(demos), "-o", str(old), *LEARN, "--horizon", str(OLD_HORIZON))))
    new = root / "new"
    t0 = time.monotonic()
    n = fsync_count(run(wary("learn", str(demos), "-o", str(new), *LEARN, "--horizon", str(NEW_HORIZON))))
    span = time.monotonic() - t0
    return {"root": root, "demos": demos, "old": model_files(old), "new": model_files(new), "fsyncs": n,
            "span": span}


def assert_old_or_new(model: Path, learned: dict, *, existed: bool) -> str:
    """The model directory is the old model, the complete new one, or (if it did not exist) absent."""
    if not model.exists():
        assert not existed, "the old model disappeared"
        return "absent"
    m = read_model(model)  # complete and readable
    files = model_files(model)
    assert set(files) == set(learned["new"]) == set(learned["old"]), sorted(files)
    if m.settings.horizon == OLD_HORIZON:
        assert existed and files == learned["old"], "a mix of old and new files"
        return "old"
    assert m.settings.horizon == NEW_HORIZON
    assert files["obstacle_classes/cat.yaml"] == learned["new"]["obstacle_classes/cat.yaml"], "a mix"
    new_skill = yaml.safe_load(files["skill.yaml"])
    ref_skill = yaml.safe_load(learned["new"]["skill.yaml"])
    new_skill.pop("training")  # a report holding timings
    ref_skill.pop("training")
    assert new_skill == ref_skill
    return "new"


def restore_old(model: Path, learned: dict) -> None:
    if model.exists():
        shutil.rmtree(model)
    for rel, data in learned["old"].items():
        (model / rel).parent.mkdir(parents=True, exist_ok=True)
        (model / rel).write_bytes(data)


@pytest.mark.slow  # 15 s
def test_learn_killed_at_every_write_step_leaves_old_or_new_model(learned):
    model = learned["root"] / "at_fsync"
    outcomes = []
    for k in range(1, learned["fsyncs"] + 1):
        restore_old(model, learned)
        cmd = wary("learn", str(learned["demos"]), "-o", str(model), *LEARN, "--horizon", str(NEW_HORIZON),
                   kill_at=k)
        assert run(cmd).returncode == -signal.SIGKILL
        outcomes.append(assert_old_or_new(model, learned, existed=True))
        for name in hidden_leftovers(model.parent):
            assert name.startswith(".at_fsync.tmp-"), name  # a temporary tree no reader opens
    assert "old" in outcomes and "new" in outcomes, outcomes  # kills fell before and after the swap
    # the next learn completes and removes what the killed ones left
    assert run(wary("learn", str(learned["demos"]), "-o", str(model), *LEARN, "--horizon",
                    str(NEW_HORIZON))).returncode == 0
    assert assert_old_or_new(model, learned, existed=True) == "new"
    assert hidden_leftovers(model.parent) == []


@pytest.mark.slow  # 19 s with its fixture: make test-all; the model's atomic write is tests/test_atomic.py, a kill
# at random moments through the processes the recording test below
def test_learn_killed_at_random_moments_leaves_old_or_new_model(learned):
    rng = random.Random(7)
    for i in range(4):
        for existed in (True, False):
            model = learned["root"] / f"random_{i}_{existed}"
            if existed:
                restore_old(model, learned)
            delay = rng.uniform(0.1, 1.1 * learned["span"])
            cmd = wary("learn", str(learned["demos"]), "-o", str(model), *LEARN, "--horizon", str(NEW_HORIZON))
            kill_after(cmd, delay)
            assert_old_or_new(model, learned, existed=existed)
            leftovers = hidden_leftovers(model.parent)
            assert all(".tmp-" in n for n in leftovers), leftovers


# ------------------------------------------------------------------------------------ record


@pytest.fixture(scope="module")
def sim():
    with SimProcess("--rate", "200") as proc:
        yield proc


@pytest.fixture()
def demo_dir(tmp_path):
    for ext in ("yaml", "csv"):
        shutil.copy(DEMOS / f"nominal_01.{ext}", tmp_path)
    return tmp_path


def record_cmd(sim, out: Path, kill_at: int = 0) -> list[str]:
    return wary("record", "-o", str(out), "--name", "new", "--duration", "0.3", "--dims", "2", "--no-trim",
                "--wait", "30", "--connect", sim.endpoint, kill_at=kill_at)


def assert_demos_intact(directory: Path, old: dict[str, bytes]) -> str:
    """Old demonstrations unchanged; the new one absent or complete; stray files only hidden .tmp ones."""
    for name, data in old.items():
        assert (directory / name).read_bytes() == data
    demos = {d.name: d for d in load_demo_dir(directory)}
    for p in directory.iterdir():
        assert p.name in old or p.name in ("new.yaml", "new.csv") or (
            p.name.startswith(".") and p.name.endswith(".tmp")
        ), p.name
    if (directory / "new.csv").exists():
        t, _ = read_trajectory_csv(directory / "new.csv")  # never truncated
        assert len(t) >= 2
    if "new" in demos:
        assert len(load_demonstration(directory / "new.yaml").t) >= 2
        return "new"
    return "absent"


@pytest.mark.slow  # 14-16 s: make test-all; the atomic writer wary record uses is tests/test_atomic.py
def test_record_killed_at_every_write_step_and_at_random_moments(sim, demo_dir):
    old = {p.name: p.read_bytes() for p in demo_dir.iterdir()}
    t0 = time.monotonic()
    complete = run(record_cmd(sim, demo_dir))
    span = time.monotonic() - t0
    n = fsync_count(complete)
    assert assert_demos_intact(demo_dir, old) == "new"
    outcomes = []
    for k in range(1, n + 1):
        for p in demo_dir.glob("new.*"):
            p.unlink()
        assert run(record_cmd(sim, demo_dir, kill_at=k)).returncode == -signal.SIGKILL
        outcomes.append(assert_demos_intact(demo_dir, old))
    assert outcomes[0] == "absent"
    rng = random.Random(11)
    for _ in range(4):
        for p in demo_dir.glob("new.*"):
            p.unlink()
        kill_after(record_cmd(sim, demo_dir), rng.uniform(0.2, 1.1 * span))
        outcomes.append(assert_demos_intact(demo_dir, old))
    assert sim.alive()
