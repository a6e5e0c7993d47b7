"""Colours of the view: one per obstacle class (stable across runs and machines), and the paths'.

Colours are RGBA in [0, 1]. A class's colour comes from its name alone (CRC-32 of the name into
the eight colours of Okabe and Ito's colour-blind-safe palette), so the same class has the same
colour in every view, figure and log; two classes may share one.
"""

from __future__ import annotations

import zlib

#: Okabe-Ito, with grey and brown instead of black and yellow (yellow is the trail's)
PALETTE: tuple[tuple[float, float, float], ...] = (
    (0.90, 0.62, 0.00),  # orange
    (0.34, 0.71, 0.91),  # sky blue
    (0.00, 0.62, 0.45),  # bluish green
    (0.55, 0.55, 0.55),  # grey
    (0.60, 0.40, 0.20),  # brown
    (0.00, 0.45, 0.70),  # blue
    (0.84, 0.37, 0.00),  # vermillion
    (0.80, 0.47, 0.65),  # reddish purple
)

PLAN = (0.10, 0.90, 1.00, 1.0)  # cyan: what the MPC is about to execute
NOMINAL = (0.20, 0.75, 0.25, 0.9)  # green: the skill's nominal (as in `wary plot`)
TRAIL = (1.00, 0.85, 0.10, 0.9)  # yellow: where the tip has been
INSTRUMENT = (0.85, 0.85, 0.88, 1.0)  # the shaft and the tip
TEXT = (1.0, 1.0, 1.0, 1.0)

SOLID_ALPHA = 0.9  # an obstacle's geometry
KEEP_OUT_ALPHA = 0.25  # its geometry grown by the safety margin


def class_colour(name: str, alpha: float = 1.0) -> tuple[float, float, float, float]:
    """The colour (RGBA) of obstacle class ``name``."""
    r, g, b = PALETTE[zlib.crc32(name.encode("utf-8")) % len(PALETTE)]
    return (r, g, b, float(alpha))
