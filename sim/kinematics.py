"""Kinematics of the da Vinci Classic PSM with a large needle driver (pure numpy, no I/O).

Modified (Craig) Denavit-Hartenberg parameters of the public dVRK kinematics (Classic PSM,
tool 400006). Frame ``i`` follows frame ``i-1`` by ``Rx(alpha) Tx(a) Rz(theta) Tz(d)``; a revolute
joint adds ``q + offset`` to ``theta``, a prismatic one adds ``q + offset`` to ``d``.

==  ===========  ========  =======  =====  =======  ============
i   joint        alpha     a (m)    theta  d (m)    offset
==  ===========  ========  =======  =====  =======  ============
1   yaw          +pi/2     0        q1     0        +pi/2
2   pitch        -pi/2     0        q2     0        -pi/2
3   insertion    +pi/2     0        0      q3       -0.4318 m
4   roll         0         0        q4     0.4162   0
5   wrist_pitch  -pi/2     0        q5     0        -pi/2
6   wrist_yaw    -pi/2     0.0091   q6     0        -pi/2
==  ===========  ========  =======  =====  =======  ============

The base frame ``PSM1_base`` has its origin at the remote centre of motion (RCM): the first
three joint axes pass through it, so the instrument shaft (the z axis of frame 3) always does.
The tool tip is the origin of frame 6 (the wrist-yaw axis, where the jaws pivot), as the dVRK
reports it; the fixed ``TOOLTIP_ROTATION`` turns frame 6 into the ISI tool-tip convention.
With the wrist straight (q4 = q5 = q6 = 0) the tip lies on the shaft, ``q3 - 0.0065`` m from
the RCM, and at q = 0 the shaft points along -z of the base frame.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

JOINT_NAMES: tuple[str, ...] = ("yaw", "pitch", "insertion", "roll", "wrist_pitch", "wrist_yaw")
JOINT_TYPES: tuple[str, ...] = (
    "revolute",
    "revolute",
    "prismatic",
    "revolute",
    "revolute",
    "revolute",
)
N_JOINTS = 6


@dataclass(frozen=True)
class DHLink:
    """One modified-DH link: ``alpha`` rad, ``a`` m, ``theta`` rad, ``d`` m, joint ``offset``."""

    name: str
    joint_type: str
    alpha: float
    a: float
    theta: float
    d: float
    offset: float
    lower: float
    upper: float


_PI2 = math.pi / 2

#: The PSM's links, base to wrist yaw.
PSM_DH: tuple[DHLink, ...] = (
    DHLink("yaw", "revolute", +_PI2, 0.0, 0.0, 0.0, +_PI2, -1.588, 1.588),
    DHLink("pitch", "revolute", -_PI2, 0.0, 0.0, 0.0, -_PI2, -0.925, 0.925),
    DHLink("insertion", "prismatic", +_PI2, 0.0, 0.0, 0.0, -0.4318, 0.0, 0.240),
    DHLink("roll", "revolute", 0.0, 0.0, 0.0, 0.4162, 0.0, -4.538, 4.538),
    DHLink("wrist_pitch", "revolute", -_PI2, 0.0, 0.0, 0.0, -_PI2, -1.396, 1.396),
    DHLink("wrist_yaw", "revolute", -_PI2, 0.0091, 0.0, 0.0, -_PI2, -1.396, 1.396),
)

#: Joint limits (6,): rad, except insertion in m.
JOINT_LOWER = np.array([link.lower for link in PSM_DH])
JOINT_UPPER = np.array([link.upper for link in PSM_DH])
#: Joint speed limits (6,) of the simulated servo: rad/s, except insertion in m/s.
JOINT_VELOCITY_LIMITS = (2.0, 2.0, 0.4, 4.0, 4.0, 4.0)

#: Fixed rotation from frame 6 to the ISI tool-tip frame (no translation).
TOOLTIP_ROTATION = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]])

#: Distance (m) along the shaft from the RCM to the shaft end (wrist-pitch axis) is q3 - this.
SHAFT_END_BEHIND = -(PSM_DH[2].offset + PSM_DH[3].d)  # 0.0156 m
#: Distance (m) from the wrist-pitch axis to the tool tip (wrist-yaw axis).
WRIST_LENGTH = PSM_DH[5].a
#: Cartesian commands keep the shaft end at least this far (m) past the RCM, as the dVRK does.
MIN_SHAFT_DEPTH = 0.045
#: The insertion lower bound (m) that follows from ``MIN_SHAFT_DEPTH``.
INSERTION_MIN_CARTESIAN = MIN_SHAFT_DEPTH + SHAFT_END_BEHIND

#: Home pose (6,): shaft straight down, tip 0.1135 m below the RCM, wrist straight.
HOME_JOINTS = np.array([0.0, 0.0, 0.12, 0.0, 0.0, 0.0])

# frame 3 in base = Ry(-q1) Rx(-q2) R03_ZERO (checked against the DH chain in the tests)
_R03_ZERO = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def dh_transform(alpha: float, a: float, theta: float, d: float) -> np.ndarray:
    """Modified-DH transform ``Rx(alpha) Tx(a) Rz(theta) Tz(d)`` as a (4, 4) matrix (m, rad)."""
    ca, sa = math.cos(alpha), math.sin(alpha)
    ct, st = math.cos(theta), math.sin(theta)
    return np.array(
        [
            [ct, -st, 0.0, a],
            [st * ca, ct * ca, -sa, -sa * d],
            [st * sa, ct * sa, ca, ca * d],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def link_transform(link: DHLink, q: float) -> np.ndarray:
    """Transform (4, 4) from frame ``i-1`` to frame ``i`` for joint value ``q`` (rad or m)."""
    if link.joint_type == "revolute":
        return dh_transform(link.alpha, link.a, link.theta + q + link.offset, link.d)
    return dh_transform(link.alpha, link.a, link.theta, link.d + q + link.offset)


def _check_q(q: np.ndarray | list[float]) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape != (N_JOINTS,):
        raise ValueError(f"q: expected shape (6,), got {q.shape}")
    return q


def forward_frames(q: np.ndarray) -> np.ndarray:
    """Poses of frames 1..6 and of the tool tip in ``PSM1_base``.

    Parameters
    ----------
    q: (6,) joint values: yaw, pitch (rad), insertion (m), roll, wrist pitch, wrist yaw (rad).

    Returns
    -------
    (7, 4, 4) homogeneous transforms; index 6 is the tool tip (frame 6 with ``TOOLTIP_ROTATION``).
    """
    q = _check_q(q)
    out = np.empty((7, 4, 4))
    t = np.eye(4)
    for i, link in enumerate(PSM_DH):
        t = t @ link_transform(link, q[i])
        out[i] = t
    tip = np.eye(4)
    tip[:3, :3] = TOOLTIP_ROTATION
    out[6] = t @ tip
    return out


def _mul3(a: tuple, b: tuple) -> tuple:
    """The product of two 3x3 matrices given as row tuples (at the publish rate numpy's call overhead is most
    of the time of a 3x3 product)."""
    (a0, a1, a2), (a3, a4, a5), (a6, a7, a8) = a
    (b0, b1, b2), (b3, b4, b5), (b6, b7, b8) = b
    return ((a0 * b0 + a1 * b3 + a2 * b6, a0 * b1 + a1 * b4 + a2 * b7, a0 * b2 + a1 * b5 + a2 * b8),
            (a3 * b0 + a4 * b3 + a5 * b6, a3 * b1 + a4 * b4 + a5 * b7, a3 * b2 + a4 * b5 + a5 * b8),
            (a6 * b0 + a7 * b3 + a8 * b6, a6 * b1 + a7 * b4 + a8 * b7, a6 * b2 + a7 * b5 + a8 * b8))


def _rz_rows(theta: float) -> tuple:
    c, s = math.cos(theta), math.sin(theta)
    return ((c, -s, 0.0), (s, c, 0.0), (0.0, 0.0, 1.0))


def _rows(m: np.ndarray) -> tuple:
    return tuple(tuple(float(v) for v in row) for row in m)


_R03_ZERO_ROWS = _rows(_R03_ZERO)
_LOWER = tuple(float(v) for v in JOINT_LOWER)
_UPPER = tuple(float(v) for v in JOINT_UPPER)
_RX_MINUS_PI2_ROWS = ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.0, -1.0, 0.0))
_TOOLTIP_ROWS = _rows(TOOLTIP_ROTATION)


def _shaft_rows(yaw: float, pitch: float) -> tuple:
    """:func:`shaft_rotation` as 3 row tuples: Ry(-yaw) Rx(-pitch) R03(0)."""
    cy, sy = math.cos(yaw), math.sin(yaw)
    cp, sp = math.cos(pitch), math.sin(pitch)
    ry = ((cy, 0.0, -sy), (0.0, 1.0, 0.0), (sy, 0.0, cy))  # Ry(-yaw)
    rx = ((1.0, 0.0, 0.0), (0.0, cp, sp), (0.0, -sp, cp))  # Rx(-pitch)
    return _mul3(_mul3(ry, rx), _R03_ZERO_ROWS)


def tip_pose_rows(q) -> tuple[tuple[float, float, float], tuple]:
    """Tool-tip position (x, y, z) m and rotation (3 row tuples) in ``PSM1_base`` for joints ``q`` (6,), in
    floats: :func:`forward_kinematics` without numpy (the simulator computes two at 500 Hz)."""
    q0, q1, q2, q3, q4, q5 = (float(v) for v in q)
    r3 = _shaft_rows(q0, q1)
    r5 = _mul3(_mul3(_mul3(r3, _rz_rows(q3)), _RX_MINUS_PI2_ROWS), _rz_rows(q4 - _PI2))
    rot = _mul3(_mul3(_mul3(r5, _RX_MINUS_PI2_ROWS), _rz_rows(q5 - _PI2)), _TOOLTIP_ROWS)
    depth = q2 - SHAFT_END_BEHIND
    # frames 4 and 5 share the shaft end; the tip is WRIST_LENGTH along frame 5's x from there
    pos = tuple(depth * r3[i][2] + WRIST_LENGTH * r5[i][0] for i in range(3))
    return pos, rot


def forward_kinematics(q: np.ndarray) -> np.ndarray:
    """Tool-tip pose (4, 4) in ``PSM1_base`` for joints ``q`` (6,).

    The same result as ``forward_frames(q)[6]``, computed from the shaft's closed form with
    3x3 products in floats (:func:`tip_pose_rows`; several times faster, used at the publish rate).
    """
    pos, rot = tip_pose_rows(_check_q(q))
    return np.array([[*rot[0], pos[0]], [*rot[1], pos[1]], [*rot[2], pos[2]], [0.0, 0.0, 0.0, 1.0]])


def rotation_rows_to_quaternion(r: tuple) -> tuple[float, float, float, float]:
    """:func:`rotation_to_quaternion` of a rotation given as 3 row tuples, in floats ``(x, y, z, w)``."""
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = r
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = ((r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s, 0.25 * s)
    elif r00 > r11 and r00 > r22:
        s = math.sqrt(1.0 + r00 - r11 - r22) * 2.0
        q = (0.25 * s, (r01 + r10) / s, (r02 + r20) / s, (r21 - r12) / s)
    elif r11 > r22:
        s = math.sqrt(1.0 + r11 - r00 - r22) * 2.0
        q = ((r01 + r10) / s, 0.25 * s, (r12 + r21) / s, (r02 - r20) / s)
    else:
        s = math.sqrt(1.0 + r22 - r00 - r11) * 2.0
        q = ((r02 + r20) / s, (r12 + r21) / s, 0.25 * s, (r10 - r01) / s)
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    sign = -1.0 if q[3] < 0 else 1.0
    return (sign * q[0] / n, sign * q[1] / n, sign * q[2] / n, sign * q[3] / n)


def tip_position(q: np.ndarray) -> np.ndarray:
    """Tool-tip position (3,) in m in ``PSM1_base`` for joints ``q`` (6,)."""
    return forward_kinematics(q)[:3, 3].copy()


def shaft_rotation(yaw: float, pitch: float) -> np.ndarray:
    """Orientation (3, 3) of frame 3 (z = shaft direction) in ``PSM1_base``."""
    return np.array(_shaft_rows(float(yaw), float(pitch)))


def shaft_direction(q: np.ndarray) -> np.ndarray:
    """Unit vector (3,) along the shaft, from the RCM towards the tip, in ``PSM1_base``."""
    q = _check_q(q)
    return shaft_rotation(q[0], q[1])[:, 2].copy()


def shaft_depth(q: np.ndarray) -> float:
    """Distance (m) along the shaft from the RCM to the shaft end; negative if behind the RCM."""
    return float(_check_q(q)[2] - SHAFT_END_BEHIND)


def clamp_joints(q: np.ndarray) -> np.ndarray:
    """Clamp joints (6,) to the PSM's limits."""
    return np.clip(_check_q(q), JOINT_LOWER, JOINT_UPPER)


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class IKSolution:
    """Result of :func:`inverse_kinematics`: joints ``q`` (6,) and whether the target was reached.

    ``exact`` is False when the target had to be moved to respect the joint limits or the
    minimum shaft depth; ``q`` then reaches the closest point this closed form finds.
    """

    q: np.ndarray
    exact: bool


def inverse_kinematics(
    position: np.ndarray,
    wrist: np.ndarray | tuple[float, float, float] = (0.0, 0.0, 0.0),
    *,
    min_shaft_depth: float = MIN_SHAFT_DEPTH,
) -> IKSolution:
    """Closed-form yaw, pitch and insertion that put the tool tip at ``position``.

    The wrist joints (roll, wrist pitch, wrist yaw) are held at ``wrist``; the tip offset they
    cause is accounted for exactly. Insertion is bounded so that the shaft end stays at least
    ``min_shaft_depth`` past the RCM, and every joint is clamped to its limits.

    Parameters
    ----------
    position: (3,) tool-tip target in m in ``PSM1_base``.
    wrist: (3,) roll, wrist pitch, wrist yaw in rad.
    min_shaft_depth: m, lower bound on the shaft end's distance from the RCM.
    """
    p = np.asarray(position, dtype=float).reshape(3)
    w = np.asarray(wrist, dtype=float).reshape(3)
    # floats from here: at 500 Hz (every servo_cp) numpy's per-call overhead was most of the time
    px, py, pz = (float(v) for v in p)
    w0, w1, w2 = (float(v) for v in w)
    if not all(math.isfinite(v) for v in (px, py, pz, w0, w1, w2)):
        raise ValueError("inverse_kinematics: position and wrist must be finite")
    # tip offset from the shaft end, in frame 3 coordinates
    u0 = WRIST_LENGTH * math.cos(w0) * math.sin(w1)
    u1 = WRIST_LENGTH * math.sin(w0) * math.sin(w1)
    u2 = WRIST_LENGTH * math.cos(w1)
    u_perp2 = u0 ** 2 + u1 ** 2
    r = math.sqrt(px * px + py * py + pz * pz)
    exact = True
    s_min = max(min_shaft_depth, _LOWER[2] - SHAFT_END_BEHIND)
    s_max = _UPPER[2] - SHAFT_END_BEHIND
    if r * r >= u_perp2:
        s = -u2 + math.sqrt(r * r - u_perp2)
    else:
        s, exact = s_min, False
    if s < s_min or s > s_max:
        s, exact = min(max(s, s_min), s_max), False
    m = (u0, u1, u2 + s)
    n = tuple(row[0] * m[0] + row[1] * m[1] + row[2] * m[2] for row in _R03_ZERO_ROWS)
    reach = math.sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2])
    if r < 1e-12:
        target = (0.0, 0.0, -reach)  # no direction given: straight down
        exact = False
    elif not exact:
        target = (px * (reach / r), py * (reach / r), pz * (reach / r))
    else:
        target = (px, py, pz)
    # pitch: target_y = n_y cos(q2) + n_z sin(q2)
    big_r = math.hypot(n[1], n[2])
    phi = math.atan2(n[2], n[1])
    c = target[1] / big_r if big_r > 0 else 0.0
    if abs(c) > 1.0:
        c, exact = max(-1.0, min(1.0, c)), False
    delta = math.acos(c)
    candidates = []
    for q2 in (_wrap(phi + delta), _wrap(phi - delta)):
        cp, sp = math.cos(q2), math.sin(q2)
        wx, wz = n[0], -n[1] * sp + n[2] * cp  # Rx(-q2) n, x and z components
        q1 = _wrap(math.atan2(target[2], target[0]) - math.atan2(wz, wx))
        inside = _LOWER[0] <= q1 <= _UPPER[0] and _LOWER[1] <= q2 <= _UPPER[1]
        candidates.append((not inside, abs(q2) + abs(q1), q1, q2))
    candidates.sort()
    outside, _, q1, q2 = candidates[0]
    q = (q1, q2, s + SHAFT_END_BEHIND, w0, w1, w2)
    if outside:
        exact = False
    clamped = tuple(min(max(v, lo), hi) for v, lo, hi in zip(q, _LOWER, _UPPER, strict=True))
    if any(abs(a - b) > 1e-12 for a, b in zip(clamped, q, strict=True)):
        exact = False
    return IKSolution(np.array(clamped), exact)


def rotation_to_quaternion(r: np.ndarray) -> np.ndarray:
    """Rotation matrix (3, 3) -> unit quaternion (4,) ``(x, y, z, w)`` with ``w >= 0``
    (:func:`rotation_rows_to_quaternion`)."""
    return np.array(rotation_rows_to_quaternion(_rows(np.asarray(r, dtype=float)[:3, :3])))


def quaternion_to_rotation(q: np.ndarray) -> np.ndarray:
    """Quaternion (4,) ``(x, y, z, w)`` (normalised here) -> rotation matrix (3, 3)."""
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
