"""The controller service's Zenoh node: subscribers, the paced control loop, ``servo_cp`` and status.

Subscribes to ``<arm>/measured_cp``, ``<arm>/operating_state``, ``scene/obstacles`` (or
``obstacles_key``) and ``controller/goal``; the callbacks only store the newest sample
(:mod:`.inbox`). Publishes ``<arm>/servo_cp`` (priority REAL_TIME, express, congestion control
DROP) and ``controller/status`` (std_msgs/String with one JSON object, on every change and at
``status_rate``), and, after the ticks that are due, ``controller/plan`` and ``controller/nominal``
(nav_msgs/Path, priority DATA_LOW, congestion control DROP: they never hold up the loop;
:mod:`.plan_wire`).

**The loop** runs on the main thread. A tick is driven by the arrival of a new ``measured_cp``
(the loop waits on an event set by the callback: it sleeps, never spins), at most one per half
period; with no new sample it ticks on its own clock 1.25 periods after a driven tick (one period
after an undriven one), so commands keep flowing, staleness is noticed, and the status goes out
even when the arm is silent. Driving ticks by arrivals keeps the ``measured_cp -> servo_cp``
latency to the compute time instead of up to a period of waiting.

The status JSON holds the controller's part (:meth:`.control.Controller.status`: state, reason,
goal, distance to goal, obstacles with class, distance and clearance, ...) and ``loop`` (rate,
latency p50/p99, gaps, deadline misses; see :mod:`.figures`), ``received`` and ``dropped``
message counts per input, ``perception`` (the detections of the message in use: received, read,
culled, in the solver, in the safety check; messages truncated at ``max_detections``:
:mod:`.perception`), ``inputs`` (per input: the stamp filter's verdict counts, clock jumps,
doubt, lag excess and drops by reason, and for goals the last ``held`` one; :mod:`.inbox`),
``model`` (the directory) and ``model_watch`` (what is on disk: :mod:`.model_watch`),
``arm_name``, ``seq`` and ``stamp`` (sender's wall clock).

The model directory is looked at every second by a :class:`~.model_watch.ModelWatcher` thread;
a changed model is read there and offered to the controller, which installs it at the next goal
that arrives while no motion is in progress. A vanished directory leaves the loaded model running.
"""

from __future__ import annotations

import gc
import json
import logging
import sys
import threading
import time
from pathlib import Path

from wary.controller.service.compile_watch import CompileWatch
from wary.controller.service.control import Controller
from wary.controller.service.figures import LoopFigures
from wary.controller.service.inbox import GOAL, MEASURED_CP, OBSTACLES, OPERATING_STATE, FreshnessOptions, Inbox
from wary.controller.service.model_watch import ModelWatcher, load_consistently
from wary.controller.service.plan_wire import PlanOutbox
from wary.controller.service.settings import ServiceSettings
from wary.controller.wire import codec, keys
from wary.controller.wire.detections import decode_detection_table

log = logging.getLogger("wary.service")

MIN_SPACING = 0.5  # periods between two ticks, at least
HOLDOVER_AFTER_FRESH = 1.25  # periods without a new sample before ticking anyway
HOLDOVER = 1.0  # periods between two undriven ticks
MODEL_CHECK_PERIOD = 1.0  # s between two looks at the model directory


class ServiceNode:
    """The service: a :class:`Controller` on the wire. Call :meth:`run`, then :meth:`close`.

    Parameters
    ----------
    model_dir: the model directory (``wary learn``'s output).
    settings: the service's options.
    connect, listen, config_file: the Zenoh session (see :mod:`wary.controller.wire.session`).
    session: an open Zenoh session to use instead (not closed by :meth:`close`).
    """

    def __init__(self, model_dir: str | Path, settings: ServiceSettings, *, connect=(), listen=(),
                 config_file=None, session=None):
        from wary.controller.service.planner import ThreadPlanner

        self.settings = settings
        self.model_dir = str(model_dir)
        loaded = load_consistently(model_dir)
        model = loaded.model
        self.watcher = ModelWatcher(model_dir, loaded, MODEL_CHECK_PERIOD)
        self.planner = ThreadPlanner(model.skill)
        self.controller = Controller(model, loaded.catalogue, settings, planner=self.planner)
        self.controller.model_info = loaded.info()
        self.figures = LoopFigures(settings.period)
        self.frame_id = f"{settings.arm}_base"
        self.keys = {
            MEASURED_CP: self._key(keys.MEASURED_CP),
            OPERATING_STATE: self._key(keys.OPERATING_STATE),
            OBSTACLES: keys.key(None, settings.obstacles_key, namespace=settings.namespace),
            GOAL: keys.key(None, keys.CONTROLLER_GOAL, namespace=settings.namespace),
        }
        self.servo_key = self._key(keys.SERVO_CP)
        self.status_key = keys.key(None, keys.CONTROLLER_STATUS, namespace=settings.namespace)
        self.plan_key = keys.key(None, keys.CONTROLLER_PLAN, namespace=settings.namespace)
        self.nominal_key = keys.key(None, keys.CONTROLLER_NOMINAL, namespace=settings.namespace)
        self.plans = PlanOutbox(self.frame_id, settings.plan_rate)
        self.inbox = Inbox(self.frame_id, self.keys, FreshnessOptions(late_after=settings.stale_after),
                           arm_wait=settings.arm_wait, max_detections=settings.max_detections)
        self._next_state_query = 0.0  # s, monotonic: when to ask the arm for its state again
        self._stop = threading.Event()
        self._status_seq = 0
        self._owns_session = session is None
        self._session = session
        self._subs: list = []
        self._servo = None
        self._status_pub = None
        self._plan_pub = self._nominal_pub = None
        self._plan_failed = False
        self.compiles = CompileWatch()  # counts from the end of the warm-up
        t = time.perf_counter()
        codec.typestore()
        # the compiled detections reader loads (or compiles) on its first call: not in the first message's callback
        decode_detection_table(codec.encode_detections(codec.DetectionArray((), 1.0, self.frame_id)))
        self.controller.warm_up()
        self.compiles.start()
        runtime = self.controller.runtime
        log.info("model %s (%d-D, H=%d, dt=%g s, max_iter %d) ready in %.1f s", self.model_dir, model.dim,
                 runtime.horizon, runtime.dt, runtime.solver.max_iter, time.perf_counter() - t)
        try:
            self._open_wire(connect, listen, config_file)
        except BaseException:
            self.close()
            raise

    def _key(self, topic: str) -> str:
        return keys.key(self.settings.arm, topic, namespace=self.settings.namespace)

    def _open_wire(self, connect, listen, config_file) -> None:
        import zenoh
        from wary.controller.wire.session import open_session

        if self._session is None:
            self._session = open_session(list(connect), list(listen), config_file)
        s = self._session
        self._servo = s.declare_publisher(self.servo_key, priority=zenoh.Priority.REAL_TIME, express=True,
                                          congestion_control=zenoh.CongestionControl.DROP)
        self._status_pub = s.declare_publisher(self.status_key)
        if self.plans.enabled:
            low = {"priority": zenoh.Priority.DATA_LOW, "congestion_control": zenoh.CongestionControl.DROP}
            self._plan_pub = s.declare_publisher(self.plan_key, **low)
            self._nominal_pub = s.declare_publisher(self.nominal_key, **low)
        handlers = {MEASURED_CP: self.inbox.on_measured_cp, OPERATING_STATE: self.inbox.on_operating_state,
                    OBSTACLES: self.inbox.on_obstacles, GOAL: self.inbox.on_goal}
        self._subs = [s.declare_subscriber(self.keys[t], h) for t, h in handlers.items()]
        self._ask_arm_state(time.monotonic())
        log.info("controlling %s at %g Hz on %s; goals on %s, status on %s", self.settings.arm,
                 self.settings.rate, ", ".join([*listen, *connect]) or "Zenoh defaults", self.keys[GOAL],
                 self.status_key)

    def _ask_arm_state(self, now: float) -> None:
        """Until the arm's first ``operating_state``, ask for its latest one (a Zenoh query, every
        ``state_query_period`` s from ``now``): the simulator answers at once, so a controller started
        next to a running arm is ready within a ``measured_cp`` period, not at the arm's next 1 Hz state.
        Where nothing answers (a bridge without a cache), the state comes with the arm's next publication."""
        period = self.settings.state_query_period
        if period <= 0 or not self.inbox.arm_state_missing or now < self._next_state_query or self._session is None:
            return
        self._next_state_query = now + period
        try:
            self._session.get(self.keys[OPERATING_STATE], self._on_state_reply, timeout=max(period, 0.1))
        except Exception as exc:  # a closed session or a denied query: the publications still come
            log.debug("asking for %s failed: %s", self.keys[OPERATING_STATE], exc)

    def _on_state_reply(self, reply) -> None:
        sample = getattr(reply, "ok", None)
        if sample is not None:
            self.inbox.on_operating_state_answer(sample)

    # ------------------------------------------------------------------------------ status

    def status(self, now: float) -> dict:
        """The full ``controller/status`` document."""
        doc = self.controller.status()
        doc["loop"] = self.figures.summary(now)
        doc["received"] = self.inbox.received.snapshot()
        doc["dropped"] = self.inbox.dropped.snapshot()
        doc["inputs"] = self.inbox.freshness()
        doc["perception"] = {**self.controller.tracker.summary(), "truncated": self.inbox.truncated_messages,
                             "truncated_detections": self.inbox.truncated_detections}
        doc["arm_name"] = self.settings.arm
        doc["model"] = self.model_dir
        doc["model_watch"] = self.watcher.status()
        doc["compiles"] = self.compiles.summary()
        self._status_seq += 1
        doc["seq"] = self._status_seq
        doc["stamp"] = time.time()
        return doc

    def _publish_status(self, now: float) -> None:
        self._status_pub.put(codec.encode_string(json.dumps(self.status(now), allow_nan=False)))

    # ------------------------------------------------------------------------------ loop

    def stop(self) -> None:
        """Ask :meth:`run` to return (safe from signal handlers and other threads)."""
        self._stop.set()

    def run(self, duration: float | None = None) -> None:
        """Run the control loop until :meth:`stop` (or ``duration`` s)."""
        previous_interval = sys.getswitchinterval()
        sys.setswitchinterval(2e-4)  # hand the GIL over quickly between the loop and the callbacks
        gc.collect()
        gc.freeze()  # the model, numba and Zenoh objects never need scanning again
        self.watcher.start()
        try:
            self._loop(None if duration is None else time.monotonic() + duration)
        finally:
            sys.setswitchinterval(previous_interval)
            gc.unfreeze()
            # one last status, so that listeners see the service is no longer streaming
            try:
                self.controller.shutdown()
                self._publish_status(time.monotonic())
            except Exception:
                pass

    def _loop(self, t_end: float | None) -> None:
        """Tick when due (see the module doc) until :meth:`stop` or ``t_end`` (s, monotonic); publish the status
        on every change and at ``status_rate``."""
        status_period = 1.0 / self.settings.status_rate
        ctl = self.controller
        last_tick = -1e9
        last_driven = True
        consumed = -1
        changes = -1
        next_status = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if t_end is not None and now >= t_end:
                break
            self._ask_arm_state(now)
            if not self._due(now, last_tick, last_driven, consumed):
                continue
            driven, consumed = self._tick(now, consumed)
            last_tick, last_driven = now, driven
            if ctl.changes != changes or now >= next_status:
                changes = ctl.changes
                next_status = now + status_period
                self._publish_status(now)

    def _due(self, now: float, last_tick: float, last_driven: bool, consumed: int) -> bool:
        """True when a tick is due at ``now`` (s); else wait (sleep, or on the next ``measured_cp``) and say False.

        ``last_tick`` s and ``last_driven``: the last tick, and whether a new sample drove it;
        ``consumed``: the ``measured_cp`` sequence number it used.
        """
        period = self.settings.period
        inbox = self.inbox
        fresh = inbox.pose_seq != consumed
        since = now - last_tick
        holdover = (HOLDOVER_AFTER_FRESH if last_driven else HOLDOVER) * period
        if (fresh and since >= MIN_SPACING * period) or since >= holdover:
            return True
        if fresh:
            time.sleep(MIN_SPACING * period - since)
        else:
            inbox.wake.clear()
            if inbox.pose_seq == consumed:
                inbox.wake.wait(holdover - since)
        return False

    def _tick(self, now: float, consumed: int) -> tuple[bool, int]:
        """One tick at ``now`` (s): a staged model offered, the controller ticked, its setpoint sent.

        Returns whether a new ``measured_cp`` drove it, and the sequence number of the one it used
        (``consumed`` when none arrived).
        """
        ctl, fig = self.controller, self.figures
        staged = self.watcher.take_staged()
        if staged is not None:
            ctl.offer_model(staged.model, staged.catalogue, staged.info())
        inp = self.inbox.snapshot(now)
        driven = inp.pose is not None and inp.pose.seq != consumed
        if inp.pose is not None:
            consumed = inp.pose.seq
        try:
            cmd = ctl.tick(inp, now)
        except Exception as exc:  # a bug must not leave the arm streaming
            log.exception("tick failed")
            ctl.fault(f"{type(exc).__name__}: {exc}")
            cmd = None
        if cmd is not None:
            stamp = time.time()
            self._servo.put(codec.encode_pose_stamped(codec.PoseStamped(cmd.position, cmd.orientation, stamp,
                                                                        self.frame_id)))
            fig.sent(time.monotonic(), now, inp.pose.arrival if driven else None)
            if self._plan_pub is not None:
                self._send_plans(now, stamp, cmd.position)
        else:
            fig.stream_ended()
        fig.tick(driven)
        return driven, consumed

    def _send_plans(self, now: float, stamp: float, setpoint) -> None:
        """``controller/nominal`` of a motion that just started and ``controller/plan`` when due (after the
        setpoint went out, so that they never delay it)."""
        try:
            nominal = self.plans.nominal(self.controller, stamp)
            if nominal is not None:
                self._nominal_pub.put(codec.encode_path(nominal))
            plan = self.plans.plan(self.controller, now, stamp, setpoint)
            if plan is not None:
                self._plan_pub.put(codec.encode_path(plan))
        except Exception:  # what the controller is doing matters more than showing it
            if not self._plan_failed:
                log.exception("publishing the plan failed (said once)")
            self._plan_failed = True

    def close(self) -> None:
        """Undeclare everything, stop the planner and watcher threads, close the session (if this node opened it)."""
        self.planner.close()
        self.watcher.close()
        self.compiles.close()
        for sub in self._subs:
            try:
                sub.undeclare()
            except Exception:
                pass
        self._subs = []
        for pub in (self._servo, self._status_pub, self._plan_pub, self._nominal_pub):
            if pub is not None:
                try:
                    pub.undeclare()
                except Exception:
                    pass
        self._servo = self._status_pub = self._plan_pub = self._nominal_pub = None
        if self._owns_session and self._session is not None:
            try:
                self._session.close()
            except Exception:
                pass
            self._session = None
        log.info("stopped; dropped %s", self.inbox.dropped.snapshot())
