"""The pure control step: latest inputs + time -> the next ``servo_cp`` setpoint, and the state machine.

:class:`Controller` does no I/O and reads no clock: the node passes every input sample (with its
arrival time on the receiver's monotonic clock) and the current time, so the whole behaviour is
testable without Zenoh.

**On a goal** (``controller/goal``, 3-D in ``PSM1_base``) the controller checks the arm (fresh,
ENABLED, homed, not busy), the goal and the tool (inside the model's workspace; for a planar model,
both within ``plane_tolerance`` of the plane), then rolls the nominal skill out from the current
position to the goal (on the planner, :mod:`.planner`: in the node a worker thread, so the loop keeps
ticking; the motion starts on the first tick after the rollout is ready; a new goal while moving
keeps the stream going and switches nominal then). Its duration is the model's demonstrated
duration scaled by distance,
``T = model.duration * |goal - start| / |demo goal - demo start|``, at least ``min_duration``: a new
goal keeps the demonstrated speed (the DMP's similarity correction scales the shape the same
way). The obstacle terms are oriented along that nominal (learned classes give their covariance
in the path frame).

**Each tick** (one per ``measured_cp`` arrival, at most ``rate`` per second; see :mod:`.node`):

1. the state estimate (:mod:`.estimator`): the previous plan at the current time, corrected by
   the latest measurement (only when it is new), servo-lag compensated (the lag is measured on
   every motion, :mod:`.lag`, and used with ``adapt_lag``). A stream with no tick for
   5 periods (the process was not scheduled) restarts from rest at the measured position: the arm
   has held at the last setpoint meanwhile, so the plan's velocity is no longer its own;
2. the reference window at the current *progress* time (a time-indexed nominal, so progress is not
   lost when the tool is pushed aside; the progress clock stops during a protective stop);
3. one iLQR solve (the model's iteration cap bounds its time), warm-started from the previous
   plan shifted by the elapsed fraction of a model step;
4. the FCL check of the planned horizon (tool tip, and shaft for 3-D, against every obstacle's
   geometry plus its class's safety margin): a contact within ``collision_window`` (0.2 s, about
   twice the braking time at the limits) is a protective stop, and the motion resumes, from rest,
   as soon as a plan from the measured position is clear; a contact predicted later is reported
   (``predicted_contact``) but does not stop the motion, since the plan is solved again every tick
   before it is reached;
5. the setpoint: the plan's position **one tick ahead** (``p0 + v0 tau + a0 tau^2 / 2`` with
   ``tau`` the control period: exact within the first model step, where the acceleration is
   constant), through the :mod:`.limiter` clamp. A planar model's setpoint lies in the plane;
   its height approaches the plane at the model's slowest velocity limit.

**At the goal** (progress past the nominal duration, measured and commanded positions within
``goal_tolerance``, at rest) it stops streaming and the arm holds ("holding"). At rest for 0.3 s
short of the goal (an obstacle within reach of the goal: the learned reward balances the
tracking there) it stops with that reason. A stale arm (no ``measured_cp`` for ``stale_after``),
an arm not ENABLED/homed or busy, a tracking error (the measurement ``max_tracking_error`` from
where the commands put it) or a settle timeout stop the motion ("stopped", with the reason; a new
goal is needed). A malformed
``scene/obstacles`` message pauses the motion until a valid one arrives. An exception in a tick is
a "fault" (the node reports it; a new goal tries again).

**Faults of the inputs** (the inbox, :mod:`.inbox` and :mod:`.freshness`, drops duplicates,
out-of-order samples and suspected clock jumps before they get here):

* a confirmed **clock jump** of an arm stream (``measured_cp``, ``operating_state``: the arm's
  clock moved by more than a second) stops a motion in progress ("stopped", reason
  ``clock jump: <key> stamps jumped by <s> s ...``; a new goal is needed); at rest it is counted;
* ``operating_state`` **in doubt** (a sample on another clock, not yet confirmed or refuted) is an
  arm problem: goals are rejected and a motion stops until it is resolved;
* ``scene/obstacles`` in doubt pauses the motion like a malformed message (it resumes by itself).

**A new model** (:meth:`Controller.offer_model`, from the node's model-directory watcher,
:mod:`.model_watch`) is installed at the next goal that arrives while no motion is in progress,
never mid-motion: a goal that arrives while moving is still planned on the old model.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from wary.controller.mpc.ilqr_solver import ILQRSolver
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle
from wary.controller.service.estimator import StateEstimator
from wary.controller.service.frames import TaskFrame
from wary.controller.service.lag import LagTracker
from wary.controller.service.limiter import SetpointLimiter, step_toward
from wary.controller.service.perception import ObstacleTracker, detections_to_obstacles, obstacle_keys
from wary.controller.service.planner import InlinePlanner, RolloutRequest
from wary.controller.service.settings import ServiceSettings
from wary.controller.service.trajectory import reference_at, shift_actions, state_at
from wary.controller.skill import Rollout
from wary.controller.wire.codec import Detection

log = logging.getLogger("wary.service")

IDLE, MOVING, HOLDING, STOPPED, FAULT = "idle", "moving", "holding", "stopped", "fault"
STATES = (IDLE, MOVING, HOLDING, STOPPED, FAULT)
ARRIVAL_SPEED = 0.002  # m/s: "at rest" for arrival
SETTLED_TIME = 0.3  # s at rest after the nominal motion, short of the goal: settled elsewhere
WORKSPACE_SLACK = 0.001  # m: the tool may start this far outside the workspace box
MAX_GAP_PERIODS = 5  # a stream with no tick for longer than this many periods restarts from rest


# --------------------------------------------------------------------------------------------- inputs


@dataclass(frozen=True)
class PoseSample:
    """A ``measured_cp``: position (3,) m and orientation (4,) xyzw in the base frame.

    ``stamp`` is the sender's clock (s); ``arrival`` the receiver's monotonic clock (s); ``seq``
    counts valid samples.
    """

    position: np.ndarray
    orientation: np.ndarray
    stamp: float
    arrival: float
    seq: int


@dataclass(frozen=True)
class ArmSample:
    """An ``operating_state``: CRTK state, homed, busy; ``arrival`` s (monotonic)."""

    state: str
    is_homed: bool
    is_busy: bool
    arrival: float


@dataclass(frozen=True)
class DetectionsSample:
    """A ``scene/obstacles`` message: detections (3-D, base frame), ``arrival`` s, ``seq``."""

    detections: tuple[Detection, ...]
    arrival: float
    seq: int


@dataclass(frozen=True)
class GoalSample:
    """A ``controller/goal``: position (3,) m in the base frame, ``arrival`` s, ``seq``."""

    position: np.ndarray
    arrival: float
    seq: int


@dataclass(frozen=True)
class ClockJumpEvent:
    """A confirmed jump of an arm stream's clock (:mod:`.freshness`): the key, by how much (s, +:
    forward), its ``arrival`` (s, monotonic) and ``seq`` (counts jumps of all arm streams from 1)."""

    key: str
    offset_s: float
    arrival: float
    seq: int


@dataclass(frozen=True)
class Inputs:
    """The newest sample of every input (None: none yet).

    ``perception_ok`` is False from a malformed ``scene/obstacles`` message until the next valid
    one, and while that stream is in doubt; ``perception_problem`` says why. ``arm_doubt`` (not
    empty) says why ``operating_state`` cannot be trusted now (a suspected clock jump): the arm is
    not commanded then. ``clock_jump`` is the newest confirmed clock jump of an arm stream: a new
    one stops a motion in progress (see :mod:`.inbox`).
    """

    pose: PoseSample | None = None
    arm: ArmSample | None = None
    obstacles: DetectionsSample | None = None
    goal: GoalSample | None = None
    perception_ok: bool = True
    arm_doubt: str = ""
    perception_problem: str = ""
    clock_jump: ClockJumpEvent | None = None


@dataclass(frozen=True)
class Command:
    """A setpoint to send: position (3,) m and orientation (4,) in the base frame."""

    position: np.ndarray
    orientation: np.ndarray
    clamped: bool


# --------------------------------------------------------------------------------------------- state


@dataclass
class Motion:
    """The motion toward the current goal (task coordinates, m; times s)."""

    goal: np.ndarray
    goal_base: np.ndarray
    start: np.ndarray
    nominal: Rollout
    duration: float
    accepted_at: float
    orientation: np.ndarray
    progress: float = 0.0
    paused: str = ""
    rest_since: float | None = None
    min_distance: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class PendingGoal:
    """An accepted goal whose nominal rollout is being computed (task coordinates, m; times s)."""

    key: int
    goal: np.ndarray
    goal_base: np.ndarray
    start: np.ndarray
    duration: float
    accepted_at: float
    orientation: np.ndarray


@dataclass
class Stream:
    """What lives while setpoints stream without a break: the estimator, the clamp, the last plan."""

    estimator: StateEstimator
    limiter: SetpointLimiter
    s0: np.ndarray
    U: np.ndarray
    X: np.ndarray
    t_plan: float
    t_last: float
    z: float


def nominal_duration(model, start: np.ndarray, goal: np.ndarray, min_duration: float) -> float:
    """The nominal motion's duration, s: the model's duration scaled by distance (see the module doc)."""
    span = float(np.linalg.norm(np.asarray(model.skill.goal) - np.asarray(model.skill.start)))
    if span < 1e-6:
        return float(model.duration)
    return max(float(min_duration), float(model.duration) * float(np.linalg.norm(goal - start)) / span)


def _fmt(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{1000 * v:.1f}" for v in p) + ") mm"


class Controller:
    """The controller service's logic, without I/O.

    Parameters
    ----------
    model: a :class:`wary.controller.model.types.Model`.
    catalogue: its class catalogue (:func:`wary.obstacle_classes.catalogue.load_catalogue`).
    settings: the service's options.
    planner: computes nominal rollouts (:mod:`.planner`); default :class:`~.planner.InlinePlanner`
        (at once, in the tick); the node uses a :class:`~.planner.ThreadPlanner`.
    """

    def __init__(self, model, catalogue, settings: ServiceSettings, planner=None):
        self.planner = planner if planner is not None else InlinePlanner(model.skill)
        self.pending: PendingGoal | None = None
        self.settings = settings
        self.period = settings.period
        self.max_gap = MAX_GAP_PERIODS * settings.period
        self._set_model(model, catalogue)
        self.model_info: dict | None = None  # what the node says about the loaded model (digest, ...)
        self._offered: tuple | None = None  # (model, catalogue, info) to install at the next goal
        self.state = IDLE
        self.reason = ""
        self.motion: Motion | None = None
        self.stream: Stream | None = None
        self.goal_base: np.ndarray | None = None
        self.goal_task: np.ndarray | None = None
        self.position: np.ndarray | None = None
        self.arm: ArmSample | None = None
        self.arm_problem = "no measured_cp received yet"
        self.pose_age = float("inf")
        self.time_to_goal: float | None = None
        self._last_motion: Motion | None = None  # the motion that arrived, for the status
        self.last_iterations = 0
        self.last_min_clearance = float("inf")
        self.predicted_contact: dict | None = None  # the plan's first contact beyond the collision window
        self.last_clock_jump: dict | None = None
        self.lag = LagTracker(max_lag=settings.max_servo_lag, tick=settings.period)
        self.counts = {"goals": 0, "rejected": 0, "stops": 0, "pauses": 0, "faults": 0, "clamped": 0,
                       "arrivals": 0, "obstacle_updates": 0, "restarts": 0, "clock_jumps": 0, "model_reloads": 0}
        self.changes = 0  # bumped whenever state, reason or goal change (the node publishes then)
        self._goal_seq = -1
        self._obstacles_seq = -1
        self._pose_seq = -1
        self._jump_seq = -1
        self._now = 0.0

    def _set_model(self, model, catalogue) -> None:
        """Take ``model`` and its class catalogue: everything that depends on them is rebuilt."""
        s = model.settings
        settings = self.settings
        self.model = model
        self.dim = model.dim
        self.dt = s.dt
        self.horizon = settings.horizon or s.horizon
        self.solver = ILQRSolver(self.horizon, s.dt, settings.max_iter or s.max_iter, s.tol)
        self.weights = s.weights(model.q)
        self.limits = s.limits
        self.frame = TaskFrame(model.dim, np.array(settings.plane_origin, float))
        self.catalogue = catalogue
        self.tracker = ObstacleTracker(catalogue, model.dim, self.horizon)
        self.planner.skill = model.skill
        self._obstacles_seq = -1  # the next tick gives the new tracker the current obstacles
        self.last_min_clearance = float("inf")
        self.predicted_contact = None

    def offer_model(self, model, catalogue, info: dict | None = None) -> None:
        """A new model (a changed model directory): installed at the next goal that arrives while no
        motion is in progress (never mid-motion); a later offer replaces an earlier one."""
        self._offered = (model, catalogue, info)
        self.changes += 1

    @property
    def model_pending(self) -> bool:
        """True while an offered model waits for the next goal."""
        return self._offered is not None

    def _install_model(self) -> None:
        model, catalogue, info = self._offered
        self._offered = None
        self._set_model(model, catalogue)
        self.model_info = info
        self._last_motion = None
        self.counts["model_reloads"] += 1
        log.info("new model installed for this goal%s", f": {info}" if info else "")

    # ----------------------------------------------------------------------------------- helpers

    def _set_state(self, state: str, reason: str = "") -> None:
        if state != self.state or reason != self.reason:
            if state != self.state or reason:
                log.info("%s%s", state, f": {reason}" if reason else "")
            self.state, self.reason = state, reason
            self.changes += 1

    def _stop(self, reason: str) -> None:
        self.motion = None
        self.pending = None
        self.stream = None
        self.counts["stops"] += 1
        self._set_state(STOPPED, reason)

    def _pause(self, reason: str) -> None:
        mo = self.motion
        assert mo is not None
        if not mo.paused:
            self.counts["pauses"] += 1
        mo.paused = reason
        self.stream = None
        self._set_state(STOPPED, reason)

    def fault(self, reason: str) -> None:
        """Stop everything after an internal error (the node calls this on an exception in a tick)."""
        self.motion = None
        self.pending = None
        self.stream = None
        self.counts["faults"] += 1
        self._set_state(FAULT, reason)

    def shutdown(self, reason: str = "controller shutting down") -> None:
        """Stop streaming for good (the node calls this when it exits)."""
        if self.motion is not None or self.stream is not None or self.pending is not None:
            self._stop(reason)

    def warm_up(self) -> None:
        """Compile and load every kernel a tick uses (numba, FCL bounds), so the first tick is on time."""
        d, H = self.dim, self.horizon
        start = np.asarray(self.model.skill.start, float)
        goal = np.asarray(self.model.skill.goal, float)
        nominal = self.model.skill.rollout(start, goal, max(self.model.duration, 2 * self.dt), self.dt)
        probe = HorizonObstacles([SceneObstacle(self.catalogue.default_name, 0.5 * (start + goal))],
                                 self.catalogue, d, H)
        probe.orient(nominal.x)
        rp, rv = reference_at(nominal.x, nominal.v, self.dt, 0.0, H)
        sol = self.solver.solve(np.concatenate([start, np.zeros(d)]), np.zeros((H, d)), rp, rv, self.weights,
                                self.limits, probe.build(rp))
        probe.check(sol.X[:, :d])
        probe.world.clearance(0, np.zeros(3), 0)

    # ----------------------------------------------------------------------------------- the tick

    def tick(self, inp: Inputs, now: float) -> Command | None:
        """Advance one tick at time ``now`` (s, monotonic); returns the setpoint to send, or None."""
        self._now = now
        if inp.pose is not None:
            self.position = inp.pose.position
            self.pose_age = now - inp.pose.arrival
        self.arm = inp.arm
        if inp.clock_jump is not None and inp.clock_jump.seq != self._jump_seq:
            self._on_clock_jump(inp.clock_jump)
        new_goal = inp.goal is not None and inp.goal.seq != self._goal_seq
        if new_goal and self._offered is not None and self.motion is None and self.pending is None \
                and self.stream is None:
            self._install_model()
        self._take_obstacles(inp)
        self.arm_problem = self._arm_problem(inp, now)
        if new_goal:
            self._goal_seq = inp.goal.seq
            self._on_goal(inp, now)
        if self.pending is not None:
            self._install_nominal()
        if self.motion is None and self.pending is None:
            return None
        if self.arm_problem:
            self._stop(self.arm_problem)
            return None
        if self.motion is None:  # waiting for the nominal of a new goal
            return None
        return self._control(inp, now)

    def _take_obstacles(self, inp: Inputs) -> None:
        if inp.obstacles is not None and inp.obstacles.seq != self._obstacles_seq:
            self._obstacles_seq = inp.obstacles.seq
            dets = inp.obstacles.detections
            if self.tracker.update(detections_to_obstacles(dets, self.frame), obstacle_keys(dets)) != "unchanged":
                self.counts["obstacle_updates"] += 1

    def _on_clock_jump(self, j: ClockJumpEvent) -> None:
        """The arm's clock jumped (confirmed): a motion in progress stops; a new goal is needed."""
        self._jump_seq = j.seq
        self.counts["clock_jumps"] += 1
        self.last_clock_jump = {"key": j.key, "offset_s": round(j.offset_s, 6), "seq": j.seq}
        self.changes += 1
        if self.motion is not None or self.pending is not None or self.stream is not None:
            self._stop(f"clock jump: {j.key} stamps jumped by {j.offset_s:+.3f} s (the arm's clock changed); "
                       "a new goal is needed")

    def _install_nominal(self) -> None:
        """Start the motion of the pending goal once its rollout is ready."""
        done = self.planner.poll()
        pg = self.pending
        if done is None or done[0] != pg.key:
            return
        nominal = done[1]
        if isinstance(nominal, Exception):
            self.fault(f"nominal rollout failed: {type(nominal).__name__}: {nominal}")
            return
        self.pending = None
        self.tracker.orient(nominal.x)
        previous = self.motion
        self.motion = Motion(pg.goal, pg.goal_base, pg.start, nominal, pg.duration, pg.accepted_at, pg.orientation,
                             min_distance={} if previous is None else previous.min_distance)
        if self.stream is not None:
            self.stream.U = np.zeros_like(self.stream.U)  # the old plan chased the old goal
        log.info("goal %s: nominal %.2f s from %s", _fmt(pg.goal), pg.duration, _fmt(pg.start))

    def _arm_problem(self, inp: Inputs, now: float) -> str:
        """Why the arm cannot be commanded now ("" if it can)."""
        if inp.pose is None:
            return "no measured_cp received yet"
        age = now - inp.pose.arrival
        if age > self.settings.stale_after:
            return f"arm state stale: no measured_cp for {1000 * age:.0f} ms"
        if inp.arm is None:
            return "no operating_state received yet"
        if inp.arm_doubt:
            return inp.arm_doubt
        if inp.arm.state != "ENABLED":
            return f"arm is {inp.arm.state}"
        if not inp.arm.is_homed:
            return "arm is not homed"
        if inp.arm.is_busy:
            return "arm is busy (a move or homing is in progress)"
        return ""

    def _reject(self, why: str) -> None:
        self.counts["rejected"] += 1
        self.motion = None
        self.pending = None
        self.stream = None
        self._set_state(STOPPED, f"goal rejected: {why}")

    def _on_goal(self, inp: Inputs, now: float) -> None:
        st = self.settings
        g3 = np.asarray(inp.goal.position, float)
        self.goal_base = g3
        self.goal_task = self.frame.to_task(g3)
        self.time_to_goal = None
        self._last_motion = None
        self.changes += 1
        if self.frame.off_plane(g3) > st.plane_tolerance:
            return self._reject(f"the goal is {1000 * self.frame.off_plane(g3):.1f} mm off the task plane "
                                f"z = {1000 * self.frame.plane_z:.1f} mm (plane_origin {list(st.plane_origin)})")
        goal = self.goal_task
        lim = self.limits
        if not lim.contains(goal):
            return self._reject(f"the goal {_fmt(goal)} is outside the model's workspace "
                                f"[{_fmt(lim.lower)}, {_fmt(lim.upper)}] (task coordinates)")
        if self.arm_problem:
            return self._reject(self.arm_problem)
        p3 = inp.pose.position
        if self.frame.off_plane(p3) > st.plane_tolerance:
            return self._reject(f"the tool is {1000 * self.frame.off_plane(p3):.1f} mm off the task plane "
                                f"z = {1000 * self.frame.plane_z:.1f} mm; move it onto the plane first")
        start = self.stream.limiter.c1.copy() if self.stream is not None else self.frame.to_task(p3)
        if not lim.contains(start, WORKSPACE_SLACK):
            return self._reject(f"the tool {_fmt(start)} is outside the model's workspace "
                                f"[{_fmt(lim.lower)}, {_fmt(lim.upper)}] (task coordinates)")
        self.counts["goals"] += 1
        if float(np.linalg.norm(goal - start)) <= st.goal_tolerance and self.stream is None:
            self.motion = None
            self.pending = None
            self.time_to_goal = 0.0
            self._set_state(HOLDING, "")
            return None
        duration = nominal_duration(self.model, start, goal, st.min_duration)
        n = max(1, round(duration / self.dt))
        key = int(inp.goal.seq)
        self.pending = PendingGoal(key, goal, g3, start, n * self.dt, now, np.array(inp.pose.orientation, float))
        self.planner.request(RolloutRequest(key, start, goal, n * self.dt, self.dt))
        self._set_state(MOVING, "")
        return None

    def _track_distances(self, m: np.ndarray) -> None:
        mo = self.motion
        if self.tracker.count == 0:
            return
        dist = np.linalg.norm(self.tracker.positions() - m, axis=1)
        for key, dd in zip(self.tracker.keys, dist, strict=True):
            old = mo.min_distance.get(key)
            if old is None or dd < old:
                mo.min_distance[key] = float(dd)

    @property
    def lag_in_use(self) -> float:
        """s: the servo lag the state estimate uses (the measured one with ``adapt_lag``, once there is one)."""
        est = self.lag.estimate
        return est if (self.settings.adapt_lag and est is not None) else self.settings.servo_lag

    def _start_stream(self, m: np.ndarray, now: float, sol) -> Stream:
        est = StateEstimator(self.lag_in_use, self.settings.filter_time)
        est.reset(m, now)
        self.lag.reset(m, now)
        lim = SetpointLimiter(self.limits)
        lim.reset(m, now)
        z = float(self.position[2]) if self.dim == 2 else 0.0
        return Stream(est, lim, np.concatenate([m, np.zeros(self.dim)]), sol.U, sol.X, now, now, z)

    def _control(self, inp: Inputs, now: float) -> Command | None:
        mo = self.motion
        d, dt, H = self.dim, self.dt, self.horizon
        m = self.frame.to_task(inp.pose.position)
        self._track_distances(m)
        if not inp.perception_ok:
            self._pause(inp.perception_problem or "scene/obstacles: malformed message; waiting for a valid one")
            return None
        st = self.stream
        fresh = inp.pose.seq != self._pose_seq
        self._pose_seq = inp.pose.seq
        if st is not None and now - st.t_last > self.max_gap:
            # the loop stalled (scheduling, a long GC): the arm has held at the last setpoint since,
            # so the plan's velocity is no longer the arm's; restart from rest at the measured position
            self.counts["restarts"] += 1
            log.warning("no tick for %.0f ms: restarting the stream from rest", 1000 * (now - st.t_last))
            mo.progress += self.max_gap
            st = self.stream = None
        if st is None:  # starting, resuming, or paused: plan from rest at the measured position
            s = np.concatenate([m, np.zeros(d)])
            U0 = np.zeros((H, d))
            predicted = None
            v_now = np.zeros(d)
        else:
            dt_tick = now - st.t_last
            elapsed = now - st.t_plan
            p_pred, v_now = state_at(st.s0, st.U, dt, elapsed)
            if fresh:
                if self.lag.measured(inp.pose.arrival, m) is not None and self.settings.adapt_lag:
                    st.estimator.lag = self.lag_in_use
                p_est = st.estimator.estimate(p_pred, m, inp.pose.arrival, dt_tick)
                err = float(np.linalg.norm(st.estimator.innovation))
                if err > self.settings.max_tracking_error:
                    expected = st.estimator.command_at(inp.pose.arrival - st.estimator.lag)
                    self._stop(f"tracking error: the arm is {1000 * err:.1f} mm from where the commands put it "
                               f"(measured {_fmt(m)}, commanded {_fmt(expected)})")
                    return None
            else:  # no new measurement since the last tick: the prediction alone
                p_est = p_pred
            s = np.concatenate([p_est, v_now])
            U0 = shift_actions(st.U, elapsed / dt)
            predicted = shift_actions(st.X[:, :d], elapsed / dt)
            mo.progress += dt_tick
            if mo.progress >= mo.duration:
                err_m = float(np.linalg.norm(m - mo.goal))
                err_c = float(np.linalg.norm(st.limiter.c1 - mo.goal))
                at_rest = float(np.linalg.norm(v_now)) <= ARRIVAL_SPEED
                if max(err_m, err_c) <= self.settings.goal_tolerance and at_rest:
                    self._arrive(now)
                    return None
                mo.rest_since = (mo.rest_since or now) if at_rest else None
                if mo.rest_since is not None and now - mo.rest_since >= SETTLED_TIME:
                    self._stop(f"settled {1000 * err_m:.1f} mm from the goal: the obstacle terms balance the "
                               "tracking there (the goal is within an obstacle's reach)")
                    return None
                if mo.progress > mo.duration + self.settings.settle_timeout:
                    # the command's distance and the plan's speed say which arrival test failed
                    speed = float(np.linalg.norm(v_now))
                    self._stop(f"did not settle at the goal within {self.settings.settle_timeout:.1f} s "
                               f"after the nominal motion: {1000 * err_m:.1f} mm away (command "
                               f"{1000 * err_c:.1f} mm away, plan speed {1000 * speed:.1f} mm/s)")
                    return None
        rp, rv = reference_at(mo.nominal.x, mo.nominal.v, dt, mo.progress, H)
        obstacles = self.tracker.obstacle_set(rp if predicted is None else predicted)
        sol = self.solver.solve(s, U0, rp, rv, self.weights, self.limits, obstacles)
        if not (np.all(np.isfinite(sol.X)) and np.all(np.isfinite(sol.U))):
            self.fault("the MPC returned non-finite values")
            return None
        self.last_iterations = sol.iterations
        check = self.tracker.check(sol.X[:, :d])
        self.last_min_clearance = check.min_clearance
        self.predicted_contact = None
        if check.collides:
            o = self.tracker.obstacles()[check.collision_obstacle]
            when = check.first_collision * dt
            self.predicted_contact = {"id": o.key, "label": o.label, "class": o.cls, "in_s": round(when, 3)}
            if when <= self.settings.collision_window:
                self._pause(f"protective stop: the planned path collides with {o.label!r} (class {o.cls}) "
                            f"in {when:.2f} s")
                return None
        if st is None:
            st = self.stream = self._start_stream(m, now, sol)
            if mo.paused:
                log.info("path clear: resuming")
                mo.paused = ""
            self._set_state(MOVING, "")
        st.s0, st.U, st.X, st.t_plan, st.t_last = s, sol.U, sol.X, now, now
        tau = self.period
        p = s[:d] + s[d:] * tau + 0.5 * sol.U[0] * tau * tau
        out = st.limiter.clamp(p, now + tau)
        self.counts["clamped"] += out.clamped
        st.estimator.record(now, out.position)
        self.lag.command(now, out.position)
        if d == 2:
            st.z = step_toward(st.z, self.frame.plane_z, float(np.min(self.limits.vel)) * tau)
        return Command(self.frame.to_base(out.position, st.z if d == 2 else None), mo.orientation, out.clamped)

    def _arrive(self, now: float) -> None:
        mo = self.motion
        self.time_to_goal = now - mo.accepted_at
        self.counts["arrivals"] += 1
        self.stream = None
        self._last_motion = mo
        self.motion = None
        log.info("at the goal after %.2f s", self.time_to_goal)
        self._set_state(HOLDING, "")

    # ----------------------------------------------------------------------------------- status

    def status(self) -> dict:
        """The controller's part of ``controller/status`` (plain JSON types; distances m, times s)."""
        mo = self.motion if self.motion is not None else self._last_motion
        pos = self.position
        m = None if pos is None else self.frame.to_task(pos)
        doc: dict = {
            "state": self.state,
            "reason": self.reason,
            "goal": None if self.goal_base is None else [float(v) for v in self.goal_base],
            "distance_to_goal_m": None if (m is None or self.goal_task is None)
            else float(np.linalg.norm(m - self.goal_task)),
            "position": None if pos is None else [float(v) for v in pos],
            "progress_s": None if mo is None else round(mo.progress, 4),
            "duration_s": None if mo is None else round(mo.duration, 4),
            "time_to_goal_s": None if self.time_to_goal is None else round(self.time_to_goal, 4),
            "arm": None if self.arm is None else {"state": self.arm.state, "is_homed": self.arm.is_homed,
                                                  "is_busy": self.arm.is_busy},
            "arm_problem": self.arm_problem,
            "measured_cp_age_ms": None if not np.isfinite(self.pose_age) else round(1000 * self.pose_age, 2),
            "planning": self.pending is not None,
            "iterations": int(self.last_iterations),
            "plan_min_clearance_m": None if not np.isfinite(self.last_min_clearance)
            else float(self.last_min_clearance),
            "predicted_contact": self.predicted_contact,
            "last_clock_jump": self.last_clock_jump,
            "model_loaded": self.model_info,
            "model_pending": self.model_pending,
            "counts": dict(self.counts),
            "servo_lag": {"in_use_ms": round(1000 * self.lag_in_use, 2), "adapt": self.settings.adapt_lag,
                          **self.lag.summary()},
        }
        obstacles = []
        tracked = self.tracker.obstacles()
        clear = self.tracker.clearances(m) if (m is not None and tracked) else np.full(len(tracked), np.nan)
        for o, c in zip(tracked, clear, strict=True):
            dist = None if m is None else float(np.linalg.norm(m - o.position))
            obstacles.append({
                "id": o.key, "label": o.label, "class": o.cls,
                "position": [float(v) for v in self.frame.to_base(o.position)],
                "distance_m": dist,
                "min_distance_m": None if mo is None or o.key not in mo.min_distance else mo.min_distance[o.key],
                "clearance_m": None if not np.isfinite(c) else float(c),
            })
        doc["obstacles"] = obstacles
        return doc
