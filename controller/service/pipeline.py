"""The per-tick pipeline of a motion in progress: estimate, solve, check, emit.

**Each tick** (one per ``measured_cp`` arrival, at most ``rate`` per second; see :mod:`.node`),
:class:`TickPipeline` runs:

1. :meth:`~TickPipeline.estimate`, the state estimate (:mod:`.estimator`): the previous plan at
   the current time, corrected by the latest measurement (only when it is new), servo-lag
   compensated (the lag is measured on every motion, :mod:`.lag`, and used with ``adapt_lag``). A
   stream with no tick for 5 periods (the process was not scheduled) restarts from rest at the
   measured position: the arm has held at the last setpoint meanwhile, so the plan's velocity is
   no longer its own. The *progress* time advances (a time-indexed nominal, so progress is not lost
   when the tool is pushed aside; the progress clock stops during a protective stop), and past the
   nominal duration the arrival test runs;
2. :meth:`~TickPipeline.solve`: the reference window at the progress time and one iLQR solve (the
   model's iteration cap bounds its time), warm-started from the previous plan shifted by the
   elapsed fraction of a model step;
3. :meth:`~TickPipeline.check`, the FCL check of the planned horizon (tool tip, and shaft for 3-D,
   against every obstacle's geometry plus its class's safety margin): a contact within
   ``collision_window`` (0.2 s, about twice the braking time at the limits) is a protective stop,
   and the motion resumes, from rest, as soon as a plan from the measured position is clear; a
   contact predicted later is reported (``predicted_contact``) but does not stop the motion, since
   the plan is solved again every tick before it is reached;
4. :meth:`~TickPipeline.emit`, the setpoint: the plan's position **one tick ahead**
   (``p0 + v0 tau + a0 tau^2 / 2`` with ``tau`` the control period: exact within the first model
   step, where the acceleration is constant), through the :mod:`.limiter` clamp. A planar model's
   setpoint lies in the plane; its height approaches the plane at the model's slowest velocity limit.

**At the goal** (progress past the nominal duration, measured and commanded positions within
``goal_tolerance``, at rest) streaming ends and the arm holds. The obstacle terms fade out over
0.3 s after the nominal's end (the motion's ``fade``, :mod:`wary.controller.problem.arrival`, the
mechanism the model was learned with), so from then on the plan tracks the goal alone and an
obstacle near the goal cannot hold the tool short of it. At rest for 0.3 s short of the goal all
the same, after the fade (the arm did not follow), it stops with that reason; so does a tracking
error (the measurements ``max_tracking_error`` from where the commands put them for
``TRACKING_ERROR_TIME``), a settle timeout, or an obstacle that moves or appears so that the goal
is inside its keep-out (a goal there could only end in a protective stop). A malformed or doubtful
``scene/obstacles`` pauses the motion. Each outcome is a transition of the :class:`~.states.StateMachine`.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from wary.controller.mpc.solution import Solution
from wary.controller.problem.arrival import ARRIVAL_SPEED, SETTLED_TIME, fade_window
from wary.controller.service.estimator import StateEstimator
from wary.controller.service.goals import fmt_mm, obstacle_problem
from wary.controller.service.inputs import Inputs
from wary.controller.service.lag import LagTracker
from wary.controller.service.limiter import SetpointLimiter, step_toward
from wary.controller.service.model_swap import ModelRuntime
from wary.controller.service.motion import Motion, Stream
from wary.controller.service.settings import ServiceSettings
from wary.controller.service.states import StateMachine
from wary.controller.service.trajectory import reference_at, shift_actions, state_at

log = logging.getLogger("wary.service")

MAX_GAP_PERIODS = 5  # a stream with no tick for longer than this many periods restarts from rest
# s the measurements must stay beyond max_tracking_error before the motion stops. On a loaded computer a
# receiving thread not scheduled for 40 ms hands over its backlog late: those few samples look speed x
# delay behind the commands (5 mm at 120 mm/s) although the arm followed, and the next ones are on
# time. A held or blocked arm stays behind: it is stopped 20 ms (ten 500 Hz samples) later, while it
# is held where it is. Stamps cannot tell the two apart: a sender's clock stepped by less than the
# jump threshold looks like a delay (inbox.StampFilter judges no age by stamps)
TRACKING_ERROR_TIME = 0.02


@dataclass(frozen=True)
class Command:
    """A setpoint to send: position (3,) m and orientation (4,) in the base frame."""

    position: np.ndarray
    orientation: np.ndarray
    clamped: bool


@dataclass(frozen=True)
class SolveStart:
    """Where a tick's solve starts (task coordinates).

    ``s`` (2d,) the state (m, m/s); ``U0`` (H, d) m/s^2 the warm start; ``predicted`` (H+1, d) m the
    positions the previous plan predicts over the horizon (None when planning from rest); ``shift``
    the model steps since that plan (the obstacle anchors' relaxation,
    :meth:`wary.controller.obstacles.terms.HorizonObstacles.build`; None: none).
    """

    s: np.ndarray
    U0: np.ndarray
    predicted: np.ndarray | None
    shift: float | None = None


class TickPipeline:
    """One tick of the motion in progress: measured position + time -> the next setpoint.

    The model's runtime (:class:`~.model_swap.ModelRuntime`) is given by :meth:`use`, before the
    first :meth:`run` and on every new model.

    Parameters
    ----------
    settings: the service's options.
    machine: the state machine: what is in progress, and where each outcome goes.
    lag: the servo lag measured online (:class:`~.lag.LagTracker`).
    counts: the controller's event counts (``restarts`` and ``clamped`` are bumped here).
    """

    def __init__(self, settings: ServiceSettings, machine: StateMachine, lag: LagTracker, counts: dict[str, int]):
        self.settings = settings
        self.period = settings.period
        self.max_gap = MAX_GAP_PERIODS * settings.period
        self.machine = machine
        self.lag = lag
        self.counts = counts
        self.rt: ModelRuntime | None = None
        self.last_iterations = 0
        self.last_min_clearance = float("inf")
        self.predicted_contact: dict | None = None  # the plan's first contact beyond the collision window
        self._pose_seq = -1
        self._obstacles_seen: tuple[int, int, int] | None = None  # (motion, rebuilds, moves) last checked

    def use(self, runtime: ModelRuntime) -> None:
        """Plan with ``runtime`` from now on (a new model): the plan's clearance and contact start afresh."""
        self.rt = runtime
        self.last_min_clearance = float("inf")
        self.predicted_contact = None

    @property
    def lag_in_use(self) -> float:
        """s: the servo lag the state estimate uses (the measured one with ``adapt_lag``, once there is one)."""
        est = self.lag.estimate
        return est if (self.settings.adapt_lag and est is not None) else self.settings.servo_lag

    def run(self, inp: Inputs, now: float) -> Command | None:
        """The motion's next setpoint at time ``now`` (s), or None when this tick ends, pauses or fails it."""
        mo = self.machine.motion
        m = self.rt.frame.to_task(inp.pose.position)
        mo.note_distances(self.rt.tracker, m)
        if not inp.perception_ok:
            self.machine.pause(inp.perception_problem or "scene/obstacles: malformed message; waiting for a valid one")
            return None
        if not self._goal_clear(mo):
            return None
        start = self.estimate(inp, m, now)
        if start is None:
            return None
        sol = self.solve(start, mo)
        if sol is None or not self.check(sol):
            return None
        return self.emit(start, sol, m, inp.pose.position, now)

    def _goal_clear(self, mo: Motion) -> bool:
        """False after stopping the motion because its goal is now inside an obstacle's keep-out.

        Checked only when the obstacles changed since the last check (a move or a rebuild).
        """
        tracker = self.rt.tracker
        seen = (id(mo), tracker.rebuilds, tracker.moves)
        if seen == self._obstacles_seen:
            return True
        self._obstacles_seen = seen
        why = obstacle_problem(tracker, mo.goal, self.rt.weights.Q)
        if why:
            self.machine.stop(f"goal claimed: {why}; a new goal is needed")
            return False
        return True

    # ------------------------------------------------------------------------------ estimate

    def estimate(self, inp: Inputs, m: np.ndarray, now: float) -> SolveStart | None:
        """Where the solve starts, given the measured position ``m`` (d,) m; None when the motion ended here."""
        d, dt = self.rt.dim, self.rt.dt
        fresh = inp.pose.seq != self._pose_seq
        self._pose_seq = inp.pose.seq
        st = self._restart_after_gap(now)
        if st is None:  # starting, resuming, or paused: plan from rest at the measured position
            return SolveStart(np.concatenate([m, np.zeros(d)]), np.zeros((self.rt.horizon, d)), None)
        mo = self.machine.motion
        dt_tick = now - st.t_last
        elapsed = now - st.t_plan
        p_pred, v_now = state_at(st.s0, st.U, dt, elapsed)
        if fresh:
            p_est = self._correct(st, p_pred, m, inp.pose.arrival, dt_tick)
            if p_est is None:
                return None
        else:  # no new measurement since the last tick: the prediction alone
            p_est = p_pred
        start = SolveStart(np.concatenate([p_est, v_now]), shift_actions(st.U, elapsed / dt),
                           shift_actions(st.X[:, :d], elapsed / dt), elapsed / dt)
        mo.progress += dt_tick
        if mo.progress >= mo.duration and self._ended(mo, st, m, v_now, now):
            return None
        return start

    def _restart_after_gap(self, now: float) -> Stream | None:
        """The stream in progress, or None (none, or dropped after a stall at time ``now``, s)."""
        st = self.machine.stream
        if st is not None and now - st.t_last > self.max_gap:
            # the loop stalled (scheduling, a long GC): the arm has held at the last setpoint since,
            # so the plan's velocity is no longer the arm's; restart from rest at the measured position
            self.counts["restarts"] += 1
            log.warning("no tick for %.0f ms: restarting the stream from rest", 1000 * (now - st.t_last))
            self.machine.motion.progress += self.max_gap
            st = self.machine.stream = None
        return st

    def _correct(self, st: Stream, p_pred: np.ndarray, m: np.ndarray, arrival: float,
                 dt_tick: float) -> np.ndarray | None:
        """The predicted position (d,) m corrected by a new measurement ``m`` that arrived at ``arrival`` s;
        None after a tracking error stopped the motion."""
        if self.lag.measured(arrival, m) is not None and self.settings.adapt_lag:
            st.estimator.lag = self.lag_in_use
        p_est = st.estimator.estimate(p_pred, m, arrival, dt_tick)
        err = float(np.linalg.norm(st.estimator.innovation))
        if err <= self.settings.max_tracking_error:
            st.over_since = None
            return p_est
        if st.over_since is None:
            st.over_since = arrival
        if arrival - st.over_since >= TRACKING_ERROR_TIME:
            expected = st.estimator.command_at(arrival - st.estimator.lag)
            self.machine.stop(f"tracking error: the arm is {1000 * err:.1f} mm from where the commands put it "
                              f"(measured {fmt_mm(m)}, commanded {fmt_mm(expected)})")
            return None
        return p_est

    def _ended(self, mo: Motion, st: Stream, m: np.ndarray, v_now: np.ndarray, now: float) -> bool:
        """Past the nominal duration: True when the motion ended at time ``now`` (s), at the goal or not.

        ``m`` (d,) m the measured position, ``v_now`` (d,) m/s the plan's velocity now.
        """
        opts = self.settings
        err_m = float(np.linalg.norm(m - mo.goal))
        err_c = float(np.linalg.norm(st.limiter.c1 - mo.goal))
        at_rest = float(np.linalg.norm(v_now)) <= ARRIVAL_SPEED
        if max(err_m, err_c) <= opts.goal_tolerance and at_rest:
            self.machine.arrive(now)
            return True
        faded = mo.progress >= (mo.fade.shape[0] - 1) * self.rt.dt  # rest counts once the terms are gone
        mo.rest_since = (mo.rest_since or now) if at_rest and faded else None
        if mo.rest_since is not None and now - mo.rest_since >= SETTLED_TIME:
            self.machine.stop(f"settled {1000 * err_m:.1f} mm from the goal: at rest for {SETTLED_TIME:.1f} s after "
                              f"the nominal motion and the fade (command {1000 * err_c:.1f} mm from it)")
            return True
        if mo.progress > mo.duration + opts.settle_timeout:
            # the command's distance and the plan's speed say which arrival test failed
            speed = float(np.linalg.norm(v_now))
            self.machine.stop(f"did not settle at the goal within {opts.settle_timeout:.1f} s "
                              f"after the nominal motion: {1000 * err_m:.1f} mm away (command "
                              f"{1000 * err_c:.1f} mm away, plan speed {1000 * speed:.1f} mm/s)")
            return True
        return False

    # ------------------------------------------------------------------------------ solve, check

    def solve(self, start: SolveStart, mo: Motion) -> Solution | None:
        """One iLQR solve toward the nominal's window at the motion's progress time; None (a fault) if not finite."""
        rt = self.rt
        rp, rv = reference_at(mo.nominal.x, mo.nominal.v, rt.dt, mo.progress, rt.horizon)
        obstacles = rt.tracker.obstacle_set(rp if start.predicted is None else start.predicted, start.shift)
        obstacles = obstacles.faded(fade_window(mo.fade, mo.progress / rt.dt, rt.horizon))
        sol = rt.solver.solve(start.s, start.U0, rp, rv, rt.weights, rt.limits, obstacles)
        if not (np.all(np.isfinite(sol.X)) and np.all(np.isfinite(sol.U))):
            self.machine.fault("the MPC returned non-finite values")
            return None
        self.last_iterations = sol.iterations
        return sol

    def check(self, sol: Solution) -> bool:
        """The planned horizon against every obstacle: False after a protective stop (a contact within the window)."""
        rt = self.rt
        check = rt.tracker.check(sol.X[:, :rt.dim])
        self.last_min_clearance = check.min_clearance
        self.predicted_contact = None
        if check.collides:
            o = rt.tracker.obstacles()[check.collision_obstacle]
            when = check.first_collision * rt.dt
            self.predicted_contact = {"id": o.key, "label": o.label, "class": o.cls, "in_s": round(when, 3)}
            if when <= self.settings.collision_window:
                self.machine.pause(f"protective stop: the planned path collides with {o.label!r} (class {o.cls}) "
                                   f"in {when:.2f} s")
                return False
        return True

    # ------------------------------------------------------------------------------ emit

    def emit(self, start: SolveStart, sol: Solution, m: np.ndarray, tool_base: np.ndarray, now: float) -> Command:
        """The setpoint one tick ahead on the plan ``sol``, clamped, in the base frame.

        ``m`` (d,) m and ``tool_base`` (3,) m: the measured position (task, base frame), where a new
        stream starts.
        """
        d = self.rt.dim
        st = self.machine.stream
        if st is None:
            st = self._start_stream(m, tool_base, now, sol)
            self.machine.resume(st)
        s = start.s
        st.s0, st.U, st.X, st.t_plan, st.t_last = s, sol.U, sol.X, now, now
        tau = self.period
        p = s[:d] + s[d:] * tau + 0.5 * sol.U[0] * tau * tau
        out = st.limiter.clamp(p, now + tau)
        self.counts["clamped"] += out.clamped
        st.estimator.record(now, out.position)
        self.lag.command(now, out.position)
        if d == 2:
            st.z = step_toward(st.z, self.rt.frame.plane_z, float(np.min(self.rt.limits.vel)) * tau)
        return Command(self.rt.frame.to_base(out.position, st.z if d == 2 else None), self.machine.motion.orientation,
                       out.clamped)

    def _start_stream(self, m: np.ndarray, tool_base: np.ndarray, now: float, sol: Solution) -> Stream:
        est = StateEstimator(self.lag_in_use, self.settings.filter_time)
        est.reset(m, now)
        self.lag.reset(m, now)
        lim = SetpointLimiter(self.rt.limits)
        lim.reset(m, now)
        z = float(tool_base[2]) if self.rt.dim == 2 else 0.0
        return Stream(est, lim, np.concatenate([m, np.zeros(self.rt.dim)]), sol.U, sol.X, now, now, z)
