"""Write the PSM's URDF from the DH table in :mod:`wary.sim.kinematics` (pure text, no I/O).

Each URDF joint's fixed origin is the DH transform at zero joint value and its axis is the local
z axis, so every URDF link frame *is* the matching DH frame: the simulator's forward kinematics
equals :func:`wary.sim.kinematics.forward_frames` by construction (and the tests check it).

Link geometry is deliberately simple: boxes and cylinders for the arm (visual only), a 8.4 mm
instrument shaft, a short wrist and jaws (these collide with the scene). The shipped file
``sim/urdf/psm.urdf`` is the output of :func:`psm_urdf`; regenerate it with
``python -m wary.sim.psm_urdf > sim/urdf/psm.urdf`` after changing the DH table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from wary.sim.kinematics import JOINT_VELOCITY_LIMITS, PSM_DH, TOOLTIP_ROTATION, DHLink

SHAFT_RADIUS = 0.0042  # m, an 8.4 mm instrument
SHAFT_LENGTH = PSM_DH[3].d  # m, from the tool's roll joint to the wrist-pitch axis
JAW_LENGTH = 0.010  # m, jaws beyond the wrist-yaw axis (not part of the reported tip)

#: Link names, base first; link i+1 carries joint i.
LINK_NAMES = (
    "PSM1_base",
    "yaw_link",
    "pitch_link",
    "insertion_link",
    "roll_link",
    "wrist_pitch_link",
    "wrist_yaw_link",
    "tool_tip",
)

# mass (kg) and principal inertia (kg m^2) of each moving link
_INERTIA = {
    "PSM1_base": (1.0, (0.01, 0.01, 0.01)),
    "yaw_link": (1.0, (0.01, 0.01, 0.01)),
    "pitch_link": (1.0, (0.01, 0.01, 0.01)),
    "insertion_link": (0.3, (0.005, 0.005, 0.0005)),
    "roll_link": (0.05, (1e-4, 1e-4, 1e-4)),
    "wrist_pitch_link": (0.02, (1e-5, 1e-5, 1e-5)),
    "wrist_yaw_link": (0.02, (1e-5, 1e-5, 1e-5)),
    "tool_tip": (0.001, (1e-7, 1e-7, 1e-7)),
}
_EFFORT = (20.0, 20.0, 50.0, 2.0, 2.0, 2.0)  # N m or N


@dataclass(frozen=True)
class _Shape:
    kind: str  # "box" or "cylinder"
    dims: tuple[float, ...]  # box: sx, sy, sz; cylinder: radius, length
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    collide: bool
    color: str


def _fmt(v: float) -> str:
    v = float(v)
    if abs(v) < 1e-15:
        v = 0.0
    return repr(v)


def _vec(values) -> str:
    return " ".join(_fmt(v) for v in values)


def rotation_to_rpy(r: np.ndarray) -> tuple[float, float, float]:
    """URDF roll, pitch, yaw (rad) of a rotation (3, 3): ``R = Rz(yaw) Ry(pitch) Rx(roll)``."""
    r = np.asarray(r, dtype=float)
    cp = math.hypot(r[0, 0], r[1, 0])
    if cp > 1e-9:
        return (
            math.atan2(r[2, 1], r[2, 2]),
            math.atan2(-r[2, 0], cp),
            math.atan2(r[1, 0], r[0, 0]),
        )
    pitch = math.copysign(math.pi / 2, -r[2, 0])
    return (0.0, pitch, math.atan2(-r[0, 1], r[1, 1]))


def joint_origin(link: DHLink) -> tuple[np.ndarray, tuple[float, float, float]]:
    """Fixed origin (xyz (3,) m, rpy rad) of the URDF joint for a DH link at zero joint value."""
    theta = link.theta + (link.offset if link.joint_type == "revolute" else 0.0)
    d = link.d + (link.offset if link.joint_type == "prismatic" else 0.0)
    ca, sa = math.cos(link.alpha), math.sin(link.alpha)
    ct, st = math.cos(theta), math.sin(theta)
    rot = np.array([[ct, -st, 0.0], [st * ca, ct * ca, -sa], [st * sa, ct * sa, ca]])
    xyz = np.array([link.a, -sa * d, ca * d])
    return xyz, rotation_to_rpy(rot)


# Geometry per link, in the link's (DH) frame. Frame 3's z axis is the shaft, its origin
# 0.4318 - q3 m behind the RCM; frame 2 sees the shaft along -y; frame 6 the jaws along +y.
_PI2 = math.pi / 2
_GEOMETRY: dict[str, tuple[_Shape, ...]] = {
    "PSM1_base": (),
    "yaw_link": (_Shape("box", (0.03, 0.03, 0.08), (0.0, 0.0, 0.06), (0, 0, 0), False, "grey"),),
    "pitch_link": (
        _Shape("box", (0.025, 0.25, 0.025), (0.0, 0.175, 0.0), (0, 0, 0), False, "blue"),
        _Shape("cylinder", (0.0055, 0.04), (0.0, 0.0, 0.0), (_PI2, 0, 0), False, "white"),
    ),
    "insertion_link": (
        _Shape(
            "cylinder",
            (SHAFT_RADIUS, SHAFT_LENGTH),
            (0.0, 0.0, SHAFT_LENGTH / 2),
            (0, 0, 0),
            True,
            "black",
        ),
        _Shape("box", (0.04, 0.03, 0.06), (0.0, 0.0, -0.03), (0, 0, 0), False, "blue"),
    ),
    "roll_link": (
        _Shape("cylinder", (0.0035, 0.004), (0.0, 0.0, -0.002), (0, 0, 0), True, "silver"),
    ),
    "wrist_pitch_link": (
        _Shape(
            "box",
            (PSM_DH[5].a, 0.004, 0.004),
            (PSM_DH[5].a / 2, 0.0, 0.0),
            (0, 0, 0),
            True,
            "silver",
        ),
    ),
    "wrist_yaw_link": (
        _Shape(
            "box",
            (0.003, JAW_LENGTH, 0.0015),
            (0.0, JAW_LENGTH / 2, 0.001),
            (0, 0, 0),
            True,
            "silver",
        ),
        _Shape(
            "box",
            (0.003, JAW_LENGTH, 0.0015),
            (0.0, JAW_LENGTH / 2, -0.001),
            (0, 0, 0),
            True,
            "silver",
        ),
    ),
    "tool_tip": (),
}

_COLORS = {
    "grey": "0.6 0.6 0.6 1",
    "blue": "0.25 0.4 0.7 1",
    "white": "0.95 0.95 0.95 1",
    "black": "0.1 0.1 0.1 1",
    "silver": "0.8 0.8 0.85 1",
}


def _geometry_xml(shape: _Shape) -> str:
    if shape.kind == "box":
        return f'<box size="{_vec(shape.dims)}"/>'
    return f'<cylinder radius="{_fmt(shape.dims[0])}" length="{_fmt(shape.dims[1])}"/>'


def _link_xml(name: str) -> str:
    lines = [f'  <link name="{name}">']
    if name in _INERTIA:
        mass, (ixx, iyy, izz) = _INERTIA[name]
        lines += [
            "    <inertial>",
            '      <origin xyz="0 0 0" rpy="0 0 0"/>',
            f'      <mass value="{_fmt(mass)}"/>',
            f'      <inertia ixx="{_fmt(ixx)}" ixy="0" ixz="0" iyy="{_fmt(iyy)}" iyz="0" '
            f'izz="{_fmt(izz)}"/>',
            "    </inertial>",
        ]
    for shape in _GEOMETRY[name]:
        origin = f'<origin xyz="{_vec(shape.xyz)}" rpy="{_vec(shape.rpy)}"/>'
        geom = _geometry_xml(shape)
        lines += [
            "    <visual>",
            f"      {origin}",
            f"      <geometry>{geom}</geometry>",
            f'      <material name="{shape.color}">'
            f'<color rgba="{_COLORS[shape.color]}"/></material>',
            "    </visual>",
        ]
        if shape.collide:
            lines += [
                "    <collision>",
                f"      {origin}",
                f"      <geometry>{geom}</geometry>",
                "    </collision>",
            ]
    lines.append("  </link>")
    return "\n".join(lines)


def psm_urdf(robot_name: str = "psm") -> str:
    """Return the URDF text of the PSM (base link ``PSM1_base`` at the RCM)."""
    out = [
        '<?xml version="1.0"?>',
        "<!-- Generated by wary.sim.psm_urdf from the modified-DH table of the dVRK Classic PSM",
        "     with a large needle driver (400006). Do not edit by hand. -->",
        f'<robot name="{robot_name}">',
        _link_xml(LINK_NAMES[0]),
    ]
    for i, link in enumerate(PSM_DH):
        parent, child = LINK_NAMES[i], LINK_NAMES[i + 1]
        xyz, rpy = joint_origin(link)
        out += [
            _link_xml(child),
            f'  <joint name="{link.name}" type="{link.joint_type}">',
            f'    <parent link="{parent}"/>',
            f'    <child link="{child}"/>',
            f'    <origin xyz="{_vec(xyz)}" rpy="{_vec(rpy)}"/>',
            '    <axis xyz="0 0 1"/>',
            f'    <limit lower="{_fmt(link.lower)}" upper="{_fmt(link.upper)}" '
            f'effort="{_fmt(_EFFORT[i])}" velocity="{_fmt(JOINT_VELOCITY_LIMITS[i])}"/>',
            "  </joint>",
        ]
    rpy = rotation_to_rpy(TOOLTIP_ROTATION)
    out += [
        _link_xml(LINK_NAMES[7]),
        '  <joint name="tool_tip_fixed" type="fixed">',
        f'    <parent link="{LINK_NAMES[6]}"/>',
        f'    <child link="{LINK_NAMES[7]}"/>',
        f'    <origin xyz="0 0 0" rpy="{_vec(rpy)}"/>',
        "  </joint>",
        "</robot>",
        "",
    ]
    return "\n".join(out)


if __name__ == "__main__":
    print(psm_urdf(), end="")
