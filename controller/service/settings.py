"""The service's options (``wary run``), validated: unknown keys and bad values name the field."""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field, field_validator
from wary.controller.formats.plane import DEFAULT_PLANE_ORIGIN


class ServiceSettings(BaseModel):
    """Options of the controller service. Times in s, distances in m, rates in Hz.

    Parameters
    ----------
    arm: the arm's name, the first part of its keys (``PSM1/measured_cp``).
    namespace: a key prefix (``zenoh-bridge-ros2dds --namespace``), or None.
    rate: control rate, Hz: ``servo_cp`` setpoints per second while moving.
    horizon, max_iter: override the model's MPC horizon (steps) and iLQR iteration cap.
    plane_origin: (3,) where a planar model's origin sits in ``<arm>_base`` (default: the
        simulator's default plane, :data:`wary.controller.formats.plane.DEFAULT_PLANE_ORIGIN`).
    stale_after: arm state older than this (since the last ``measured_cp`` arrival) stops the motion.
    servo_lag: from sending a setpoint to the arrival of a measurement that shows it (see
        :mod:`.estimator`); 3 ms measured against ``wary sim``.
    adapt_lag: use the lag measured during motions (:mod:`.lag`) instead of ``servo_lag`` once one
        is measured; it is measured and reported in ``controller/status`` either way.
    max_servo_lag: the longest lag the measurement tries, s.
    filter_time: the state estimate's filter time constant (0: use each measurement fully).
    goal_tolerance: arrival: measured and commanded positions this close to the goal.
    plane_tolerance: a planar task accepts a goal only with the tool (and the goal) this close to the plane.
    settle_timeout: after the nominal duration, how long to try to arrive before stopping.
    max_tracking_error: a measured position this far from where the commands put it stops the motion.
    min_duration: shortest nominal motion, s.
    collision_window: a planned contact (FCL, with margins) this soon is a protective stop; a later one
        is only reported (the plan is solved again every tick before it is reached). 0.2 s is about
        twice the time to brake from the velocity limit at the acceleration limit; anything at least
        the horizon (``H dt``) checks the whole horizon.
    obstacles_key: the perception key (Detection3DArray), ``scene/obstacles`` by default.
    status_rate: ``controller/status`` publications per second (besides one on every change).
    arm_wait: a goal that arrives before the arm's first ``measured_cp`` and ``operating_state`` is
        held this long for them, s, and started when they arrive; after it, it is rejected with the
        missing input as the reason (:mod:`.inbox`). Meanwhile the node asks the arm for its state
        (a Zenoh query, which ``wary sim`` answers) every ``state_query_period`` s (0: never).
    plan_rate: ``controller/plan`` publications per second while a motion streams (0: no plan, and no
        ``controller/nominal``, is published).
    max_obstacles: the most obstacles in the solver: the nearest by clearance along the plan, of those
        within reach of the horizon (:mod:`.perception`); the FCL check sees every one within reach.
    max_detections: the most detections read of one ``scene/obstacles`` message; the rest are
        dropped unread, and counted (``perception.truncated``).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    arm: str = "PSM1"
    namespace: str | None = None
    rate: float = Field(500.0, gt=0.0, le=5000.0)
    horizon: int | None = Field(None, ge=2, le=500)
    max_iter: int | None = Field(None, ge=1, le=1000)
    plane_origin: tuple[float, float, float] = DEFAULT_PLANE_ORIGIN
    stale_after: float = Field(0.05, gt=0.0)
    servo_lag: float = Field(0.003, ge=0.0, le=0.5)
    adapt_lag: bool = False
    max_servo_lag: float = Field(0.1, gt=0.0, le=0.5)
    filter_time: float = Field(0.03, ge=0.0, le=10.0)
    goal_tolerance: float = Field(0.001, gt=0.0)
    plane_tolerance: float = Field(0.005, gt=0.0)
    settle_timeout: float = Field(3.0, gt=0.0)
    max_tracking_error: float = Field(0.005, gt=0.0)
    min_duration: float = Field(0.5, gt=0.0)
    collision_window: float = Field(0.2, gt=0.0)
    obstacles_key: str = "scene/obstacles"
    status_rate: float = Field(10.0, gt=0.0, le=1000.0)
    plan_rate: float = Field(20.0, ge=0.0, le=500.0)
    arm_wait: float = Field(2.0, ge=0.0, le=60.0)
    state_query_period: float = Field(0.2, ge=0.0, le=60.0)
    max_obstacles: int = Field(16, ge=1, le=256)
    max_detections: int = Field(1000, ge=1, le=100_000)

    @field_validator("plane_origin")
    @classmethod
    def _finite(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        if not all(math.isfinite(x) for x in v):
            raise ValueError("expected three finite coordinates")
        return v

    @property
    def period(self) -> float:
        """Control period, s."""
        return 1.0 / self.rate
