"""Zenoh key expressions for the wire contract; the key format lives in :func:`key` only.

With ``zenoh-bridge-ros2dds`` (the default style, ``"bridge"``) a ROS 2 topic ``/PSM1/measured_cp``
is the Zenoh key ``PSM1/measured_cp``: the topic name without its leading ``/``. A bridge started
with ``--namespace /ns`` prefixes every key with ``ns/``; pass ``namespace="ns"`` for that. Another
format (e.g. rmw_zenoh's ``<domain>/<topic>/<type>/<hash>``) would be added here as a new style.
"""

from __future__ import annotations

import re

from wary.controller.base.errors import InputError

#: Key styles :func:`key` knows.
STYLES = ("bridge",)

#: The arm a command talks to unless told otherwise: the dVRK's first patient-side manipulator.
DEFAULT_ARM = "PSM1"

# Topics of the contract (docs/wire.md, "The keys of the contract"). Arm topics take the arm name first.
MEASURED_CP = "measured_cp"
MEASURED_JS = "measured_js"
SETPOINT_CP = "setpoint_cp"
OPERATING_STATE = "operating_state"
STATE_COMMAND = "state_command"
SERVO_CP = "servo_cp"
MOVE_CP = "move_cp"
SCENE_OBSTACLES = "scene/obstacles"
CONTROLLER_GOAL = "controller/goal"
CONTROLLER_STATUS = "controller/status"
#: The controller's plan (nav_msgs/Path, 20 Hz while moving) and the motion's nominal (once per goal).
CONTROLLER_PLAN = "controller/plan"
CONTROLLER_NOMINAL = "controller/nominal"
#: Simulator diagnostics (std_msgs/String, one JSON object): not a dVRK topic. A task's simulator
#: rig names its own keys (:mod:`wary.sim.rigs`).
SIM_STATUS = "sim/status"

_SEGMENT = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_\-.~]*$")


def _check_path(value: str, what: str) -> str:
    parts = value.split("/")
    if not value or any(not _SEGMENT.match(p) for p in parts):
        raise InputError(
            f"{value!r} is not a valid topic path "
            "(segments of letters, digits, '_', '-', '.', '~'; "
            "no leading '/', no wildcards)",
            field=what,
        )
    return value


def key(arm: str | None, topic: str, *, namespace: str | None = None, style: str = "bridge") -> str:
    """Build the Zenoh key for ``topic`` of ``arm`` (or a global topic when ``arm`` is None).

    Parameters
    ----------
    arm: the arm's ROS namespace, e.g. ``"PSM1"``; ``None`` for topics like ``scene/obstacles``.
    topic: the topic name relative to the arm, e.g. ``"measured_cp"`` (no leading ``/``).
    namespace: a bridge-wide namespace (``zenoh-bridge-ros2dds --namespace``), or None.
    style: the key format; only ``"bridge"`` (zenoh-bridge-ros2dds) exists so far.

    Examples: ``key("PSM1", "measured_cp") == "PSM1/measured_cp"``,
    ``key(None, "scene/obstacles") == "scene/obstacles"``.
    """
    if style not in STYLES:
        raise InputError(
            f"unknown key style {style!r}, expected one of {', '.join(STYLES)}", field="style"
        )
    parts = []
    if namespace:
        parts.append(_check_path(namespace.strip("/"), "namespace"))
    if arm is not None:
        parts.append(_check_path(arm, "arm"))
    parts.append(_check_path(topic, "topic"))
    return "/".join(parts)
