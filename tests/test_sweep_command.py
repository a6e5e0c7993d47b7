"""``wary sweep``'s own parts without processes: the trials shared among --jobs workers, the exit status, progress."""

from __future__ import annotations

import threading
import time
from contextlib import contextmanager

import numpy as np
import pytest
from wary.controller.tasks.sweep.command import progress_text
from wary.controller.tasks.sweep.pool import run_pooled
from wary.controller.tasks.sweep.trials import TrialResult, exit_status, summarise, thin_path


def _result(k, crumbs, vase_steps=0):
    return TrialResult(k, {}, {f"crumb_{i}": ok for i, ok in enumerate(crumbs)}, {"vase_9": {"tool": vase_steps}},
                       {"vase_9": 0.0}, 1.0, "holding")


def test_two_workers_share_the_trials_and_results_come_in_trial_order():
    opened, closed, ran = [], [], {}
    rng = np.random.default_rng(0)
    pauses = rng.uniform(0.0, 0.02, 12)

    @contextmanager
    def worker(j):
        opened.append(j)
        try:
            def run(k):
                time.sleep(pauses[k])  # trials end out of order
                ran[k] = (j, threading.current_thread().name)
                return ("result", k, j)

            yield run
        finally:
            closed.append(j)

    seen = []
    out = run_pooled(12, 2, worker, lambda k, j, r: seen.append(k))
    assert [r[1] for r in out] == list(range(12))
    assert sorted(opened) == [0, 1] and sorted(closed) == [0, 1]
    assert {j for j, _ in ran.values()} == {0, 1}  # both pairs used
    assert all(r[2] == ran[r[1]][0] for r in out)
    assert sorted(seen) == list(range(12))
    assert run_pooled(1, 4, worker)[0][1] == 0 and len(opened) == 3  # never more workers than trials


def test_a_failing_worker_stops_the_others_and_closes_them():
    closed = []

    @contextmanager
    def worker(j):
        try:
            def run(k):
                if k == 3:
                    raise RuntimeError("the simulator exited")
                time.sleep(0.005)
                return k

            yield run
        finally:
            closed.append(j)

    with pytest.raises(RuntimeError, match="simulator exited"):
        run_pooled(200, 2, worker)
    assert sorted(closed) == [0, 1]


def _sigterms_later(*delays):
    """SIGTERM to this process after each of ``delays`` s (from a timer thread; Python runs the handler in the
    main thread, which ``sigterm_as_interrupt`` turns into KeyboardInterrupt)."""
    import os
    import signal

    timers = [threading.Timer(d, os.kill, (os.getpid(), signal.SIGTERM)) for d in delays]
    for t in timers:
        t.start()
    return timers


def _pool_under_signals(delays, *args, **kw):
    """``run_pooled(*args, **kw)`` inside ``sigterm_as_interrupt`` with SIGTERMs after ``delays`` s; every signal is
    delivered before the handler is taken back (one after it would end pytest). Returns what the pool raised."""
    from wary.controller.tasks.sweep.command import sigterm_as_interrupt

    timers = _sigterms_later(*delays)
    raised = None
    with sigterm_as_interrupt():
        try:
            run_pooled(*args, **kw)
        except KeyboardInterrupt as exc:
            raised = exc
        for t in timers:
            while t.is_alive():
                try:
                    t.join(0.05)
                except KeyboardInterrupt:  # a signal the pool's wait did not see (none expected)
                    raised = raised or KeyboardInterrupt("late")
        time.sleep(0.05)  # the last handler has run
    return raised


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_first_sigterm_lets_each_worker_end_its_trial_and_close(jobs):
    """With one worker (``wary sweep``'s default) the pool used to return before it closed: a KeyboardInterrupt
    raised inside Thread.join marked the running thread finished, the interpreter exited, and the daemon
    worker died with its simulator and controller still running."""
    closed, finished, aborted = [], [], []

    @contextmanager
    def worker(j):
        try:
            def run(k):
                time.sleep(0.6)  # the trial under way when the signal comes
                finished.append(k)
                return k

            yield run
        finally:
            closed.append(j)

    raised = _pool_under_signals([0.2], 50, jobs, worker, on_abort=lambda: aborted.append(True))
    assert isinstance(raised, KeyboardInterrupt) and str(raised) == "signal 15"
    # no new trial, the one under way not cut, every worker closed before the pool raised
    assert sorted(closed) == list(range(jobs)) and sorted(finished) == list(range(jobs)) and not aborted


def test_a_second_sigterm_aborts_and_a_third_does_not_cut_the_closing_short():
    """Before, a second signal ended the wait at once and the workers' threads died with the interpreter,
    leaving the simulator and controller processes running: now it calls on_abort (the sweep stops its
    processes), and the workers still close."""
    closed, aborted = [], []
    released = threading.Event()

    @contextmanager
    def worker(j):
        try:
            def run(k):
                released.wait(10.0)  # a trial that ends only when its processes are stopped
                return k

            yield run
        finally:
            time.sleep(0.6)  # closing takes a while (0.5-1.1 s); the third signal comes meanwhile
            closed.append(j)

    def abort():
        aborted.append(time.monotonic())
        released.set()

    t0 = time.monotonic()
    raised = _pool_under_signals([0.2, 0.5, 0.8], 4, 2, worker, on_abort=abort)
    assert isinstance(raised, KeyboardInterrupt) and str(raised) == "signal 15"
    assert len(aborted) == 1 and aborted[0] - t0 < 2.0  # on the second signal, not after the trial's 10 s
    assert sorted(closed) == [0, 1]  # the third did not end the wait before the workers closed


def test_exit_status_below_min_success_or_on_a_vase_contact():
    good = summarise([_result(0, [True, True]), _result(1, [True])])
    assert good["crumbs"] == 3 and good["crumbs_in_pan"] == 3 and good["crumb_share"] == 1.0
    assert exit_status(good, 0.9) == 0
    # 9 of 10 crumbs: exactly 0.9 passes, 0.95 does not
    nine = summarise([_result(0, [True, True, True]), _result(1, [True, True, False]),
                      _result(2, [True, True]), _result(3, [True, True])])
    assert nine["crumb_share"] == 0.9 and nine["crumb_in_pan"] == 3  # trials with every crumb in
    assert exit_status(nine, 0.9) == 0 and exit_status(nine, 0.95) == 1
    # every crumb in, but one trial touched the vase: 1 whatever --min-success is
    touched = summarise([_result(0, [True]), _result(1, [True], vase_steps=2)])
    assert touched["crumb_share"] == 1.0 and exit_status(touched, 0.0) == 1


def test_progress_text_counts_crumbs_and_time_left():
    done = [_result(0, [True, False]), _result(1, [True], vase_steps=1)]
    text = progress_text(done, 10, 20.0)
    assert "crumbs in the pan 2/3" in text and "vase touched in 1" in text and "80 s left" in text
    assert "left" not in progress_text(done, 2, 20.0)


def test_thin_path_keeps_the_ends_and_millimetre_steps():
    p = np.column_stack([np.linspace(0, 0.01, 101), np.zeros(101)])
    out = thin_path(p)
    assert out[0] == [0.0, 0.0] and out[-1] == [0.01, 0.0] and len(out) == 11
    assert thin_path(np.zeros((0, 2))) == []


def test_the_model_cache_is_keyed_on_the_skill_and_dsgmr_is_the_default():
    from wary.controller.tasks.sweep.model import DEFAULT_SKILL, sweep_model_key
    from wary.controller.tasks.sweep.runner import SweepOptions, examples_root

    demos = examples_root() / "demos"
    assert DEFAULT_SKILL == "dsgmr" and SweepOptions().skill == "dsgmr"
    keys = {sweep_model_key(demos, s) for s in ("dmp", "dsgmr")}
    assert len(keys) == 2 and sweep_model_key(demos) == sweep_model_key(demos, "dsgmr")


def test_the_crumbs_standoff_is_where_the_brush_shape_seats_it():
    """The crumb class's standoff is not a tuned number: it is where the shipped brush's V seats the shipped crumb."""
    from wary.controller.formats.scene import load_scene
    from wary.controller.tasks.sweep.classes import sweep_catalogue
    from wary.controller.tasks.sweep.runner import examples_root
    from wary.controller.tasks.sweep.scene import BrushSpec, push_standoff, sweep_setup

    setup = sweep_setup(load_scene(examples_root() / "scene.yaml"))
    crumb = setup.object_for("crumb")
    derived = push_standoff(setup.brush, crumb.size[0] / 2)
    assert derived == pytest.approx(0.005 + 0.005 * np.tan(0.52) + 0.005)
    assert sweep_catalogue()["crumb"].spec.standoff == pytest.approx(derived, abs=0.0005)
    assert push_standoff(BrushSpec(v_angle=0.0), 0.005) == pytest.approx(0.010)  # a flat face: just touching


class _Proc:
    def __init__(self, alive=True):
        self.live = alive

    def alive(self):
        return self.live

    def log_tail(self):
        return ""


def test_the_start_up_wait_outlasts_the_stage_timeout_while_the_controller_lives_and_fails_fast_if_it_dies():
    """The first ``wary sweep`` after a pip install stopped on "the controller did not start" after its 30 s
    stage timeout while ``wary run`` compiled its kernels; the same command came up in seconds the second
    time. The start-up wait now lasts as long as the process lives (up to START_TIMEOUT)."""
    from types import SimpleNamespace

    from wary.controller.tasks.sweep.runner import SweepError, _Stack, _wait_up

    client = SimpleNamespace(pose=object(), objects={}, status=None)
    stack = _Stack(_Proc(), _Proc(), client)
    threading.Timer(0.5, setattr, (client, "status", {"state": "idle"})).start()
    t0 = time.monotonic()
    _wait_up(stack, 0.1)  # came up after 0.5 s, five times the stage timeout
    assert 0.4 < time.monotonic() - t0 < 5.0
    dead = _Stack(_Proc(), _Proc(alive=False), SimpleNamespace(pose=object(), objects={}, status=None))
    t0 = time.monotonic()
    with pytest.raises(SweepError, match="the controller did not start"):
        _wait_up(dead, 0.1)
    assert time.monotonic() - t0 < 1.0
