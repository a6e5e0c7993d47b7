"""The controller's plan and the motion's nominal as ``nav_msgs/Path`` messages, and when they go out.

``controller/plan`` (:meth:`PlanOutbox.plan`): H+1 poses in ``<arm>_base``. Pose 0 is the
setpoint that tick sent on ``servo_cp``, with its stamp ``stamp`` (the path's header stamp too);
poses 1..H are the positions the plan just solved reaches at ``stamp + h dt`` (a planar model's
at the height of that setpoint). The solve starts from the estimated state, which the clamp may
keep the setpoint from (by about a millimetre against a busy arm): pose 0 shows what the arm was
told, not the estimate. At most ``plan_rate`` per second (20 Hz), only while setpoints stream
(nothing while holding, paused or stopped).

``controller/nominal`` (:meth:`PlanOutbox.nominal`): the nominal rollout of a motion (K+1
positions; a planar model's on its plane), pose k at ``stamp + t_k``, once when the motion
starts: once per goal, also for a goal that replaces another mid-motion.

Orientations are the motion's (the ``servo_cp`` orientation). Both are built from what the
controller already holds, after the tick: the control step itself is unchanged, and encoding a
31-pose plan costs about 0.05 ms (:func:`wary.controller.wire.codec.encode_path`), once every 25 ticks.
"""

from __future__ import annotations

import numpy as np
from wary.controller.service.motion import Motion
from wary.controller.wire.codec import TimedPath


class PlanOutbox:
    """Decides when the plan and the nominal are due and builds their messages.

    Parameters
    ----------
    frame_id: the arm's base frame (``PSM1_base``).
    rate: plans per second while streaming, Hz; 0 publishes neither plans nor nominals.
    """

    def __init__(self, frame_id: str, rate: float):
        self.frame_id = frame_id
        self.period = 1.0 / rate if rate > 0 else None
        self._next = -np.inf
        self._motion: Motion | None = None

    @property
    def enabled(self) -> bool:
        return self.period is not None

    def plan(self, ctl, now: float, stamp: float, setpoint: np.ndarray) -> TimedPath | None:
        """The plan of the tick at ``now`` (s, monotonic) when one is due, else None.

        ``ctl``: the :class:`~.control.Controller` after its tick; ``setpoint`` (3,) m and ``stamp``
        (wall clock, s): the ``servo_cp`` that tick sent.
        """
        st, mo = ctl.stream, ctl.motion
        if self.period is None or st is None or mo is None or now < self._next:
            return None
        # keep the average rate when ticks do not fall on the period; restart the phase after a break
        self._next = max(self._next + self.period, now)
        frame, dt = ctl.frame, ctl.dt
        n = st.X.shape[0]
        positions = frame.points_to_base(st.X[:, :frame.dim], st.z if frame.dim == 2 else None)
        positions[0] = setpoint
        return TimedPath(positions, stamp + dt * np.arange(n), np.tile(mo.orientation, (n, 1)), stamp, self.frame_id)

    def nominal(self, ctl, stamp: float) -> TimedPath | None:
        """The nominal of a motion that started since the last call (``stamp``: wall clock, s), else None."""
        mo = ctl.motion
        if self.period is None or mo is None or mo is self._motion:
            return None
        self._motion = mo
        x, t = mo.nominal.x, mo.nominal.t
        positions = ctl.frame.points_to_base(x)
        return TimedPath(positions, stamp + np.asarray(t, float), np.tile(mo.orientation, (len(x), 1)), stamp,
                         self.frame_id)
