"""The pure control step: latest inputs + time -> the next ``servo_cp`` setpoint.

:class:`Controller` does no I/O and reads no clock: the node passes every input sample (with its
arrival time on the receiver's monotonic clock, :mod:`.inputs`) and the current time, so the whole
behaviour is testable without Zenoh. Its parts: the state machine (:mod:`.states`) over what is in
progress (:mod:`.motion`), the goal checks (:mod:`.goals`), the per-tick pipeline
(:mod:`.pipeline`), the model hot-swap (:mod:`.model_swap`) and the status document (:mod:`.status`).

**On a goal** (``controller/goal``, 3-D in ``PSM1_base``) the controller checks the arm (fresh,
ENABLED, homed, not busy), the goal and the tool (inside the model's workspace; for a planar model,
both within ``plane_tolerance`` of the plane; the goal outside every obstacle's keep-out,
:func:`~.goals.obstacle_problem`), then rolls the nominal skill out from the current position to
the goal (on the planner, :mod:`.planner`: in the node a worker thread, so the loop keeps ticking;
the motion starts on the first tick after the rollout is ready; a new goal while moving keeps the
stream going and switches nominal then; obstacles whose reach covers the goal are said then,
:func:`~.goals.reach_claims`). Its duration is the model's demonstrated
duration scaled by distance (:func:`~.goals.nominal_duration`), at least ``min_duration``. The
obstacle terms are oriented along that nominal (learned classes give their covariance in the path
frame).

**Each tick** takes the new inputs (a clock jump, a model offered, obstacles, a goal) and, while a
motion is in progress and the arm can be commanded, runs the tick pipeline: estimate, solve, check,
emit (:mod:`.pipeline`, which also says how a motion arrives, settles short or pauses). Every stop
or pause of a stream in progress is a controlled stop: the following ticks send the brake's points
(:mod:`.brake`) until the commanded velocity is zero, before anything else runs. A stale arm
(no ``measured_cp`` for ``stale_after``) or an arm not ENABLED/homed or busy stops the motion
("stopped", with the reason; a new goal is needed) and ends the stream, or a brake in progress, at
once. An exception in a tick is a "fault" (the node reports it; a new goal tries again; no brake).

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

import numpy as np
from wary.controller.model.types import Model
from wary.controller.service.frames import TaskFrame
from wary.controller.service.goals import (
    fmt_mm,
    goal_problem,
    nominal_duration,
    obstacle_problem,
    reach_claims,
    tool_problem,
)
from wary.controller.service.inputs import ArmSample, ClockJumpEvent, Inputs, arm_problem
from wary.controller.service.lag import LagTracker
from wary.controller.service.model_swap import ModelRuntime, ModelSwap
from wary.controller.service.motion import Motion, PendingGoal, Stream
from wary.controller.service.perception import ObstacleTracker, loop_hint
from wary.controller.service.pipeline import Command, TickPipeline
from wary.controller.service.planner import InlinePlanner, RolloutRequest
from wary.controller.service.settings import ServiceSettings
from wary.controller.service.states import State, StateMachine
from wary.controller.service.status import controller_status
from wary.obstacle_classes.catalogue import ClassCatalogue

log = logging.getLogger("wary.service")

#: the event counts of ``controller/status``, in the order the document shows them
COUNTS = ("goals", "rejected", "stops", "pauses", "faults", "clamped", "arrivals", "obstacle_updates", "restarts",
          "clock_jumps", "model_reloads", "brakes")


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

    def __init__(self, model: Model, catalogue: ClassCatalogue, settings: ServiceSettings, planner=None):
        self.planner = planner if planner is not None else InlinePlanner(model.skill)
        self.settings = settings
        self.counts = dict.fromkeys(COUNTS, 0)
        self.machine = StateMachine(self.counts)
        self.lag = LagTracker(max_lag=settings.max_servo_lag, tick=settings.period)
        self.pipeline = TickPipeline(settings, self.machine, self.lag, self.counts)
        self.swap = ModelSwap()
        self._use_model(model, catalogue)
        self.model_info: dict | None = None  # what the node says about the loaded model (digest, ...)
        self.goal_base: np.ndarray | None = None
        self.goal_task: np.ndarray | None = None
        self.position: np.ndarray | None = None
        self.arm: ArmSample | None = None
        self.arm_problem = "no measured_cp received yet"
        self.pose_age = float("inf")
        self.last_clock_jump: dict | None = None
        self._goal_seq = -1
        self._jump_seq = -1

    # ------------------------------------------------------------------------------ read only: state, motion, model

    @property
    def state(self) -> State:
        """The state (a ``str``: ``"idle"``, ``"moving"``, ...)."""
        return self.machine.state

    @property
    def reason(self) -> str:
        """Why the controller is in its state ("" when there is nothing to say)."""
        return self.machine.reason

    @property
    def changes(self) -> int:
        """Bumped whenever the state, the reason, the goal or the model change (the node publishes then)."""
        return self.machine.changes

    @property
    def motion(self) -> Motion | None:
        """The motion in progress, if any."""
        return self.machine.motion

    @property
    def pending(self) -> PendingGoal | None:
        """The goal whose nominal is being rolled out, if any."""
        return self.machine.pending

    @property
    def stream(self) -> Stream | None:
        """The setpoint stream in progress, if any."""
        return self.machine.stream

    @property
    def model(self) -> Model:
        """The model in use."""
        return self.runtime.model

    @property
    def dt(self) -> float:
        """The model step, s."""
        return self.runtime.dt

    @property
    def frame(self) -> TaskFrame:
        """The task frame (:class:`~.frames.TaskFrame`)."""
        return self.runtime.frame

    @property
    def tracker(self) -> ObstacleTracker:
        """The obstacles, by class."""
        return self.runtime.tracker

    # ------------------------------------------------------------------------------ model hot-swap

    def _use_model(self, model: Model, catalogue: ClassCatalogue) -> None:
        """Take ``model`` and its class catalogue: everything that depends on them is rebuilt."""
        self.runtime = ModelRuntime.build(model, catalogue, self.settings)
        self.planner.skill = model.skill
        self.pipeline.use(self.runtime)
        self._obstacles_seq = -1  # the next tick gives the new tracker the current obstacles

    def offer_model(self, model: Model, catalogue: ClassCatalogue, info: dict | None = None) -> None:
        """A new model (a changed model directory): installed at the next goal that arrives while no
        motion is in progress (never mid-motion); a later offer replaces an earlier one."""
        self.swap.offer(model, catalogue, info)
        self.machine.changed()

    @property
    def model_pending(self) -> bool:
        """True while an offered model waits for the next goal."""
        return self.swap.pending

    def _install_model(self) -> None:
        offered = self.swap.take()
        self._use_model(offered.model, offered.catalogue)
        self.model_info = offered.info
        self.machine.arrived = None
        self.counts["model_reloads"] += 1
        log.info("new model installed for this goal%s", f": {offered.info}" if offered.info else "")

    def warm_up(self) -> None:
        """Compile and load every kernel a tick uses (numba, FCL bounds), so the first tick is on time."""
        self.runtime.warm_up()

    # ------------------------------------------------------------------------------ the node's commands

    def fault(self, reason: str) -> None:
        """Stop everything after an internal error (the node calls this on an exception in a tick)."""
        self.machine.fault(reason)

    def shutdown(self, reason: str = "controller shutting down") -> None:
        """Stop streaming for good (the node calls this when it exits)."""
        if self.machine.busy:
            self.machine.stop(reason, brake=False)  # the node exits: nothing would send the brake's points

    def status(self) -> dict:
        """The controller's part of ``controller/status`` (:func:`~.status.controller_status`)."""
        return controller_status(self.machine, self.pipeline, goal_base=self.goal_base, goal_task=self.goal_task,
                                 position=self.position, arm=self.arm, arm_problem=self.arm_problem,
                                 pose_age=self.pose_age, last_clock_jump=self.last_clock_jump,
                                 model_info=self.model_info, model_pending=self.model_pending)

    # ------------------------------------------------------------------------------ the tick

    def tick(self, inp: Inputs, now: float) -> Command | None:
        """Advance one tick at time ``now`` (s, monotonic); returns the setpoint to send, or None."""
        machine = self.machine
        self._observe(inp, now)
        new_goal = inp.goal is not None and inp.goal.seq != self._goal_seq
        if new_goal and self.swap.pending and not machine.busy:
            self._install_model()
        self._take_obstacles(inp)
        self.arm_problem = arm_problem(inp, now, self.settings.stale_after)
        if new_goal:
            self._goal_seq = inp.goal.seq
            self._on_goal(inp, now)
        if machine.pending is not None:
            self._install_nominal()
        if machine.braking:
            return self._brake_step(now)
        if machine.motion is None and machine.pending is None:
            return None
        if self.arm_problem:
            machine.stop(self.arm_problem, brake=False)
            return None
        if machine.motion is None:  # waiting for the nominal of a new goal
            return None
        return self.pipeline.run(inp, now)

    def _brake_step(self, now: float) -> Command | None:
        """The controlled stop's next point (meant one period ahead, as a stream's), or None when it ends.

        An arm that cannot be commanded (stale, not ENABLED, ...) ends the brake at once: the controller
        no longer knows where the arm is, so the arm's own hold takes over.
        """
        machine, brake = self.machine, self.machine.brake
        if self.arm_problem:
            if machine.busy:
                machine.stop(self.arm_problem, brake=False)
            else:
                machine.cut_brake(self.arm_problem)
            return None
        p = brake.step(now + self.settings.period)
        if p is None:
            machine.changed()
            log.info("stopped braking after %.1f mm (from %.0f mm/s)", 1000 * brake.travelled, 1000 * brake.start_speed)
            return None
        return Command(self.frame.to_base(p, brake.z if self.frame.dim == 2 else None), brake.orientation, False)

    def _observe(self, inp: Inputs, now: float) -> None:
        """Note the arm's pose, age and state for the status; a new clock jump of the arm's streams."""
        if inp.pose is not None:
            self.position = inp.pose.position
            self.pose_age = now - inp.pose.arrival
        self.arm = inp.arm
        if inp.clock_jump is not None and inp.clock_jump.seq != self._jump_seq:
            self._on_clock_jump(inp.clock_jump)

    def _take_obstacles(self, inp: Inputs) -> None:
        """A new message to the perception worker; its finished scene swapped in (:mod:`.perception`)."""
        table = None
        if inp.obstacles is not None and inp.obstacles.seq != self._obstacles_seq:
            self._obstacles_seq = inp.obstacles.seq
            table = inp.obstacles.as_table()
        rt = self.runtime
        hint = loop_hint(None if inp.pose is None else inp.pose.position, rt.frame, self.machine, rt.dt, rt.horizon)
        if self.tracker.advance(table, hint, self.planner.perception, self.machine.stream is not None):
            self.counts["obstacle_updates"] += 1

    def _on_clock_jump(self, j: ClockJumpEvent) -> None:
        """The arm's clock jumped (confirmed): a motion in progress stops; a new goal is needed."""
        self._jump_seq = j.seq
        self.counts["clock_jumps"] += 1
        self.last_clock_jump = {"key": j.key, "offset_s": round(j.offset_s, 6), "seq": j.seq}
        self.machine.changed()
        if self.machine.busy:
            # at once, no brake: an arm whose clock changed may have restarted, its stream is not trusted
            self.machine.stop(f"clock jump: {j.key} stamps jumped by {j.offset_s:+.3f} s (the arm's clock changed); "
                              "a new goal is needed", brake=False)

    def _on_goal(self, inp: Inputs, now: float) -> None:
        """Check the new goal and, when it can be reached, request its nominal rollout."""
        rt, st, machine = self.runtime, self.settings, self.machine
        g3 = np.asarray(inp.goal.position, float)
        self.goal_base = g3
        self.goal_task = goal = rt.frame.to_task(g3)
        machine.new_goal()
        why = goal_problem(rt.frame, rt.limits, g3, st) or obstacle_problem(rt.tracker, goal, rt.weights.Q) \
            or self.arm_problem
        if not why:
            # a goal while streaming starts from the last command; else from the measured position
            stream = machine.stream
            if stream is not None:
                start = stream.limiter.c1.copy()
            elif machine.braking:  # the next stream starts where this stop ends
                start = machine.brake.stop_point
            else:
                start = rt.frame.to_task(inp.pose.position)
            why = tool_problem(rt.frame, rt.limits, inp.pose.position, start, st.plane_tolerance)
        if why:
            machine.reject(why)
            return
        self.counts["goals"] += 1
        if float(np.linalg.norm(goal - start)) <= st.goal_tolerance and machine.stream is None:
            machine.hold()
            return
        n = max(1, round(nominal_duration(rt.model, start, goal, st.min_duration) / rt.dt))
        key = int(inp.goal.seq)
        pending = PendingGoal(key, goal, g3, start, n * rt.dt, now, np.array(inp.pose.orientation, float))
        self.planner.request(RolloutRequest(key, start, goal, n * rt.dt, rt.dt))
        machine.plan(pending)

    def _install_nominal(self) -> None:
        """Start the motion of the pending goal once its rollout is ready."""
        done = self.planner.poll()
        pg = self.machine.pending
        if done is None or done[0] != pg.key:
            return
        nominal = done[1]
        if isinstance(nominal, Exception):
            self.machine.fault(f"nominal rollout failed: {type(nominal).__name__}: {nominal}")
            return
        self.tracker.orient(nominal.x)
        self.machine.start(nominal, reach_claims(self.tracker, pg.goal, self.runtime.weights.Q))
        log.info("goal %s: nominal %.2f s from %s", fmt_mm(pg.goal), pg.duration, fmt_mm(pg.start))
