"""The simulated arm's behaviour as a dVRK shows it from outside (pure: no Zenoh, no PyBullet).

:class:`ArmBehaviour` turns commands (``state_command``, ``servo_cp``, ``move_cp``) and the
measured joints into a joint setpoint for the physics servo, every physics step. Time is
passed in (seconds on the receiver's monotonic clock), so the logic is testable without clocks.

Operating states (CRTK): ``DISABLED`` (start, unless ``enabled=True``), ``ENABLED``, ``PAUSED``,
``FAULT``; plus ``is_homed`` and ``is_busy``. Commands:

* ``enable``: DISABLED or FAULT -> ENABLED.   ``disable``: any -> DISABLED (holds where it is).
* ``home``: enables if DISABLED, then moves to ``kinematics.HOME_JOINTS`` (busy), then homed.
* ``pause``: ENABLED -> PAUSED (holds).        ``resume``: PAUSED -> ENABLED.
* ``unhome``: clears ``is_homed``.

Motion is accepted only when ENABLED and homed (as on a dVRK). ``servo_cp`` sets a goal that the
setpoint approaches at no more than the joint speed limits; with no ``servo_cp`` for
``hold_timeout`` (100 ms) the arm holds the pose it has reached. ``move_cp`` is an interpolated
(minimum-jerk, joint-space) move that needs no streaming. Positions are the tool tip in
``PSM1_base``; the commanded orientation is ignored, the wrist is held, and each position goes
through the closed-form IK with the 45 mm minimum shaft depth and the joint limits. A sustained
tracking error (the arm blocked by a body) is a ``FAULT``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from wary.sim import kinematics as kin

DISABLED, ENABLED, PAUSED, FAULT = "DISABLED", "ENABLED", "PAUSED", "FAULT"
COMMANDS = ("enable", "disable", "home", "unhome", "pause", "resume")

HOLD_TIMEOUT = 0.100  # s without servo_cp before the arm holds
FAULT_TRACKING_ERROR = 0.02  # m of tool-tip error ...
FAULT_TRACKING_TIME = 0.5  # ... sustained this long (s) is a FAULT
MOVE_SPEED_FRACTION = 0.5  # interpolated moves use this fraction of the joint speed limits
MIN_MOVE_DURATION = 0.1  # s


@dataclass(frozen=True)
class Status:
    """Operating state as published on ``operating_state``."""

    state: str
    is_homed: bool
    is_busy: bool


def min_jerk(s: float) -> tuple[float, float]:
    """Minimum-jerk profile: position and d/ds at phase ``s`` in [0, 1]."""
    s = min(max(s, 0.0), 1.0)
    return s**3 * (10 - 15 * s + 6 * s * s), 30 * s * s * (1 - s) ** 2


class ArmBehaviour:
    """Operating state, command handling and the joint setpoint of the simulated PSM.

    Parameters
    ----------
    q0: (6,) measured joints at start.
    enabled: start ENABLED and homed (``wary sim --enabled``) instead of DISABLED.
    dt: physics step, s.
    hold_timeout: s without ``servo_cp`` before holding.
    """

    def __init__(
        self,
        q0: np.ndarray,
        *,
        enabled: bool = False,
        dt: float = 1e-3,
        hold_timeout: float = HOLD_TIMEOUT,
    ):
        self.dt = float(dt)
        self.hold_timeout = float(hold_timeout)
        self.vmax = np.array(kin.JOINT_VELOCITY_LIMITS)
        self.q_set = kin.clamp_joints(q0)
        self.qd_set = np.zeros(kin.N_JOINTS)
        self.state = ENABLED if enabled else DISABLED
        self.is_homed = bool(enabled)
        self.mode = "hold"  # hold | servo | move
        self._goal = self.q_set.copy()
        self._last_servo = -np.inf
        self._move: tuple[np.ndarray, np.ndarray, float, float, bool] | None = None
        self._err_since: float | None = None
        self._steps = 0
        self.fault_reason = ""
        self.clamped = 0  # commands the IK had to move inside the limits

    # ------------------------------------------------------------------------------ status

    @property
    def is_busy(self) -> bool:
        return self.mode == "move"

    def status(self) -> Status:
        return Status(self.state, self.is_homed, self.is_busy)

    @property
    def accepts_motion(self) -> bool:
        return self.state == ENABLED and self.is_homed

    # ------------------------------------------------------------------------------ inputs

    def command(self, cmd: str, q_meas: np.ndarray, now: float) -> str | None:
        """Apply a ``state_command``; returns None, or why it was refused."""
        cmd = cmd.strip().lower()
        if cmd not in COMMANDS:
            return f"unknown command {cmd!r}, expected one of {', '.join(COMMANDS)}"
        if cmd == "disable":
            self.state = DISABLED
            self._hold(q_meas)
        elif cmd == "enable":
            if self.state in (DISABLED, FAULT):
                self.state, self.fault_reason = ENABLED, ""
                self._hold(q_meas)
            elif self.state == PAUSED:
                return "paused: use resume"
        elif cmd == "home":
            if self.state == DISABLED:
                self.state = ENABLED
                self._hold(q_meas)
            if self.state != ENABLED:
                return f"cannot home while {self.state}"
            self._start_move(kin.HOME_JOINTS.copy(), now, homing=True)
        elif cmd == "unhome":
            self.is_homed = False
        elif cmd == "pause":
            if self.state != ENABLED:
                return f"cannot pause while {self.state}"
            self.state = PAUSED
            self._hold(q_meas)
        elif cmd == "resume":
            if self.state != PAUSED:
                return f"cannot resume while {self.state}"
            self.state = ENABLED
            self._hold(q_meas)
        return None

    def _ik(self, position: np.ndarray) -> np.ndarray:
        sol = kin.inverse_kinematics(position, self.q_set[3:])
        if not sol.exact:
            self.clamped += 1
        return sol.q

    def servo_cp(self, position: np.ndarray, now: float) -> str | None:
        """Stream a tool-tip goal (3,) m in ``PSM1_base``; returns None, or why it was ignored."""
        if not self.accepts_motion:
            return f"servo_cp ignored: arm is {self.state}{'' if self.is_homed else ', not homed'}"
        self._goal = self._ik(position)
        self._last_servo = now
        self.mode = "servo"
        self._move = None
        return None

    def move_cp(self, position: np.ndarray, now: float) -> str | None:
        """Interpolated move to a tool-tip goal (3,) m; returns None, or why it was ignored."""
        if not self.accepts_motion:
            return f"move_cp ignored: arm is {self.state}{'' if self.is_homed else ', not homed'}"
        self._start_move(self._ik(position), now, homing=False)
        return None

    # ------------------------------------------------------------------------------ internals

    def _hold(self, q_meas: np.ndarray) -> None:
        self.mode = "hold"
        self._move = None
        self.q_set = kin.clamp_joints(q_meas)
        self.qd_set = np.zeros(kin.N_JOINTS)
        self._err_since = None

    def _start_move(self, q_end: np.ndarray, now: float, *, homing: bool) -> None:
        q_start = self.q_set.copy()
        dq = np.abs(q_end - q_start)
        duration = max(
            MIN_MOVE_DURATION, float(np.max(1.875 * dq / (MOVE_SPEED_FRACTION * self.vmax)))
        )
        self._move = (q_start, q_end, now, duration, homing)
        self.mode = "move"

    def _fault(self, reason: str, q_meas: np.ndarray) -> None:
        self.state = FAULT
        self.fault_reason = reason
        self._hold(q_meas)

    # ------------------------------------------------------------------------------ step

    def update(self, q_meas: np.ndarray, now: float) -> tuple[np.ndarray, np.ndarray]:
        """Advance one physics step; returns the servo setpoint: positions (6,), velocities (6,)."""
        self._steps += 1
        if self.state != ENABLED:
            return self.q_set, self.qd_set
        if self.mode == "servo":
            if now - self._last_servo > self.hold_timeout:
                self._hold(q_meas)
            else:
                step = np.clip(self._goal - self.q_set, -self.vmax * self.dt, self.vmax * self.dt)
                self.q_set = self.q_set + step
                self.qd_set = step / self.dt
        elif self.mode == "move" and self._move is not None:
            q_start, q_end, t0, duration, homing = self._move
            s = (now - t0) / duration
            pos, vel = min_jerk(s)
            self.q_set = q_start + (q_end - q_start) * pos
            self.qd_set = (q_end - q_start) * vel / duration
            if s >= 1.0:
                self.mode = "hold"
                self._move = None
                self.qd_set = np.zeros(kin.N_JOINTS)
                if homing:
                    self.is_homed = True
        if self._steps % 10 == 0:
            self._check_tracking(q_meas, now)
        return self.q_set, self.qd_set

    def _check_tracking(self, q_meas: np.ndarray, now: float) -> None:
        err = float(np.linalg.norm(kin.tip_position(q_meas) - kin.tip_position(self.q_set)))
        if err <= FAULT_TRACKING_ERROR:
            self._err_since = None
        elif self._err_since is None:
            self._err_since = now
        elif now - self._err_since > FAULT_TRACKING_TIME:
            self._fault(f"tracking error {err * 1000:.1f} mm for {FAULT_TRACKING_TIME} s", q_meas)
