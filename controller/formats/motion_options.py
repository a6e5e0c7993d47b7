"""How ``wary import`` cuts a recording into demonstrations (:class:`MotionOptions`), validated.

Standard library only, so that the command line shows the defaults in its help without loading
numpy; the segmentation itself is :mod:`wary.controller.formats.motions`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from wary.controller.base.errors import InputError


@dataclass(frozen=True)
class MotionOptions:
    """The segmentation's parameters; a bad value raises an :class:`InputError` naming the field.

    Parameters
    ----------
    rest_speed: m/s; the tool is at rest while slower than this (its speed over ``speed_window``).
    rest_time: s; a rest lasts at least this long. A motion is the time between two rests.
    min_length: m; shorter motions (path length) are dropped and reported.
    return_radius: m; a motion that ends this close to where the previous kept motion started is
        the person bringing the tool back for the next demonstration: skipped.
    keep_returns: keep those motions as demonstrations too.
    speed_window: s; the speed is the displacement over this window (centred) divided by it, so
        that sensor noise at 500 Hz does not read as motion.
    """

    rest_speed: float = 0.005
    rest_time: float = 0.5
    min_length: float = 0.02
    return_radius: float = 0.01
    keep_returns: bool = False
    speed_window: float = 0.1

    def __post_init__(self) -> None:
        for name in ("rest_speed", "rest_time", "speed_window"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InputError(f"expected a positive number, got {value!r}", field=name)
        for name in ("min_length", "return_radius"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise InputError(f"expected a number >= 0, got {value!r}", field=name)
