"""The integration tests' rerun rule (tests/support/service_rig.py): a stop on a stale arm state is
rerun only with the simulator's own evidence that it was starved, and never in a test whose subject
is staleness, freshness, clock jumps or delays."""

from __future__ import annotations

import importlib
import inspect
import re
import subprocess
import sys

import pytest
from wary.controller.client.starvation import starvation_evidence

from tests.support.service_rig import (
    RERUN_ON_STALL,
    LoadStall,
    StallEvidence,
    raise_if_starved,
)

NO_COMPILES = {"count": 0, "seconds": 0.0, "last": []}
STALE_END = {"state": "stopped", "reason": "arm state stale: no measured_cp for 50 ms", "compiles": NO_COMPILES}


def status(overruns: int = 0, gaps: int = 0, wall: float = 10.0) -> dict:
    """The fields of a ``PSM1/sim/status`` document the rule reads."""
    return {"overruns": overruns, "publish_gaps": gaps, "publish_gap_ms_max": 2.1, "wall_time": wall}


class FakeClient:
    """Stands in for ControllerClient: the sim/status published after the stop."""

    def __init__(self, after: dict | None):
        self.after = after

    def fresh_sim_status(self, timeout: float) -> dict | None:
        return self.after


def test_evidence_is_an_overrun_or_a_publish_gap_between_the_two_documents():
    assert starvation_evidence(status(3, 7), status(3, 7, 12.0)) is None
    assert "overruns +1" in starvation_evidence(status(3, 7), status(4, 7, 12.0))
    assert "publish gaps over 25 ms +2" in starvation_evidence(status(3, 7), status(3, 9, 12.0))
    late = {**status(3, 7, 12.0), "servo_cp_late": 4, "servo_cp_delay_ms_max": 31.0}
    assert "servo_cp delivered over 10 ms late +4" in starvation_evidence({**status(3, 7), "servo_cp_late": 0}, late)
    assert starvation_evidence({**status(3, 7), "servo_cp_late": 4}, late) is None  # none since the start
    # no document, no evidence
    assert starvation_evidence(None, status(9, 9)) is None
    assert starvation_evidence(status(), None) is None


def test_a_stale_stop_with_the_simulators_overruns_is_a_load_stall_shown_with_its_evidence():
    with pytest.warns(StallEvidence, match=r"LoadStall \(rerun .*\): arm state stale.*overruns \+2"), \
            pytest.raises(LoadStall, match=r"the simulator was starved: sim/status overruns \+2"):
        raise_if_starved(STALE_END, FakeClient(status(2, 1, 11.0)), status(0, 1))


def test_a_stale_stop_without_the_simulators_evidence_is_a_failure_not_a_load_stall():
    with pytest.raises(AssertionError, match="without the simulator's evidence") as err:
        raise_if_starved(STALE_END, FakeClient(status(2, 1, 11.0)), status(2, 1))
    assert not isinstance(err.value, LoadStall)
    with pytest.raises(AssertionError, match="before none") as err:  # no status before the motion
        raise_if_starved(STALE_END, FakeClient(status(2, 1)), None)
    assert not isinstance(err.value, LoadStall)


def test_other_ends_pass_through():
    for end in ({"state": "holding", "reason": ""}, {"state": "stopped", "reason": "tracking error 6.1 mm"},
                {"state": "fault", "reason": "arm FAULT"}):
        raise_if_starved({**end, "compiles": NO_COMPILES}, FakeClient(None), None)


def test_a_kernel_compiled_while_the_service_ran_is_a_failure_whatever_the_end():
    late = {"count": 1, "seconds": 1.4, "last": ["fit_lag(array(float64, 2d, C),)"]}
    for end in ({"state": "holding", "reason": ""}, STALE_END):
        with pytest.raises(AssertionError, match=r"compiled numba kernels while running: .*fit_lag") as err:
            raise_if_starved({**end, "compiles": late}, FakeClient(status(2, 1, 11.0)), status(0, 1))
        assert not isinstance(err.value, LoadStall)


# What a test's name says its subject is, when a stale stop may be that subject.
SUBJECT = re.compile(r"stale|fresh|clock|delay|lag|late|duplicat|older|out_of_order|killing_the_sim|router_killed")
MODULES = ["tests.integration.test_service_faults", "tests.integration.test_service_integration",
           "tests.integration.test_spatial_run",
           "tests.integration.test_view"]


def _rerun(fn) -> bool:
    return any(m.name == "flaky" for m in getattr(fn, "pytestmark", []))


def test_freshness_tests_are_never_rerun_and_every_rerun_test_is_about_something_else():
    seen: dict[str, list[str]] = {"never": [], "rerun": [], "plain": []}
    for name in MODULES:
        module = importlib.import_module(name)
        for fname, fn in inspect.getmembers(module, inspect.isfunction):
            if not fname.startswith("test_"):
                continue
            never = getattr(fn, "never_rerun", False)
            assert not (never and _rerun(fn)), f"{name}.{fname}: NEVER_RERUN and RERUN_ON_STALL"
            if SUBJECT.search(fname):
                assert never and not _rerun(fn), f"{name}.{fname} is about staleness/freshness/delays: NEVER_RERUN"
            seen["never" if never else "rerun" if _rerun(fn) else "plain"].append(fname)
    # the rule has something to hold: the freshness, delay, clock-jump and killed-process tests
    assert len(seen["never"]) >= 8 and len(seen["rerun"]) >= 5, seen
    assert "test_a_deleted_model_directory_is_reported_and_the_service_keeps_running" in seen["rerun"]


RIG_USER = """
import warnings

import pytest

class LoadStall(AssertionError):
    pass

RERUN_ON_STALL = pytest.mark.flaky(**{kwargs!r})
ATTEMPTS = []

@RERUN_ON_STALL
def test_starved_once():
    ATTEMPTS.append(1)
    if len(ATTEMPTS) == 1:
        warnings.warn(UserWarning("LoadStall (rerun ...): the simulator was starved: overruns +1"))
        raise LoadStall("arm state stale: no measured_cp for 52 ms; the simulator was starved: overruns +1")

@RERUN_ON_STALL
def test_stale_without_evidence():
    raise AssertionError("stopped on a stale arm state without the simulator's evidence of starvation")
"""


def test_only_a_load_stall_is_rerun_by_the_marker(tmp_path):
    # pytest-rerunfailures in a pytest of its own, with RERUN_ON_STALL's own arguments (the child
    # does not import the rig, whose imports take seconds): a LoadStall is rerun, no other failure
    assert RERUN_ON_STALL.name == "flaky"
    path = tmp_path / "test_rig_user.py"
    path.write_text(RIG_USER.format(kwargs=dict(RERUN_ON_STALL.kwargs)))
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-p", "no:randomly",
                          "-rRf", str(path)], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    out = run.stdout
    assert "1 failed, 1 passed, 1 warning, 1 rerun" in out, out
    assert re.search(r"FAILED .*test_stale_without_evidence", out), out
    assert re.search(r"RERUN .*test_starved_once", out), out
    # the first attempt's warning (raise_if_starved's StallEvidence) is in the output after the rerun
    assert "warnings summary" in out and "the simulator was starved: overruns +1" in out, out
