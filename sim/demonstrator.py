"""A human-like demonstrator for the planar two-wall task and for any centre-line task, 2-D or 3-D.

It stands in for a person at the da Vinci's console, to generate the demonstrations that ship in
``examples/``. The person follows the centre line of a board between two walls (or, in 3-D, a
curve in ``PSM1_base``); near an object they swerve away from it, sideways to the direction of
travel, so that they pass it at the clearance they keep for its class (far from a cat, close to a
chair), starting the swerve earlier for classes they are wary of; their progress along the task
keeps its pace while they swerve. In 3-D "sideways" is, at every point, the object's offset from
the centre line with the component along the line removed: the person moves straight away from
it, across the line, whichever way that is (:func:`spatial_board` is the shipped 3-D task).
On top of that: smooth hand tremor (low-pass filtered noise), timing variation (total duration
and an uneven speed profile), trial-to-trial variation of the clearance itself (the paper's
"noisy responses to the same obstacle"), and small start/goal errors. Everything is seeded;
positions are metres, times seconds.

This is *not* the reward model that ``wary`` learns, so the learner is tested on behaviour it
did not generate.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import gaussian_filter1d


@dataclass(frozen=True)
class Response:
    """How the demonstrator reacts to a class: clearance (m) and swerve half-length along the path (m).

    With ``attract`` the person goes *to* the object instead (an object the task is to touch): the path
    bends sideways onto the object's line, passing ``clearance`` m from its centre on the side it
    came from (0: straight through), over the same half-length ``reach``.
    """

    clearance: float
    reach: float
    attract: bool = False


@dataclass(frozen=True)
class Board:
    """The task: a cubic Bezier centre line (4 control points (4, d), m, d = 2 or 3) and, in 2-D, walls
    at +-half_width (m)."""

    control: np.ndarray
    half_width: float
    ramp: float = 0.02

    def centre(self, n: int = 400) -> np.ndarray:
        """(n, 2) points on the centre line, uniform in the Bezier parameter."""
        u = np.linspace(0.0, 1.0, n)[:, None]
        c = self.control
        return ((1 - u) ** 3) * c[0] + 3 * ((1 - u) ** 2) * u * c[1] + 3 * (1 - u) * u**2 * c[2] + u**3 * c[3]

    def walls(self, n: int = 60) -> list[np.ndarray]:
        """The two walls as (n, 2) polylines at +-half_width from the centre line."""
        path = self.centre(n)
        normal = _normals(path)
        return [path + self.half_width * normal, path - self.half_width * normal]

    @property
    def start(self) -> np.ndarray:
        return self.control[0].copy()

    @property
    def goal(self) -> np.ndarray:
        return self.control[3].copy()


def _tangents(path: np.ndarray) -> np.ndarray:
    tangent = np.gradient(path, axis=0)
    return tangent / np.linalg.norm(tangent, axis=1, keepdims=True)


def _normals(path: np.ndarray) -> np.ndarray:
    tangent = _tangents(path)
    return np.column_stack([-tangent[:, 1], tangent[:, 0]])


def cross_frame(tangent: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors (3,) across a 3-D tangent (3,): horizontal (to its left seen from above), then
    the one completing the frame (upward when the tangent is level)."""
    left = np.cross([0.0, 0.0, 1.0], tangent)
    if np.linalg.norm(left) < 1e-9:  # a vertical tangent: any horizontal direction
        left = np.array([0.0, 1.0, 0.0])
    left /= np.linalg.norm(left)
    return left, np.cross(tangent, left)


def _arc_length_param(path: np.ndarray, n: int) -> np.ndarray:
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    u = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(u, s, path[:, i]) for i in range(path.shape[1])])


def similarity(start_from: np.ndarray, goal_from: np.ndarray, start_to: np.ndarray, goal_to: np.ndarray):
    """Rotation-and-scale map taking segment (start_from, goal_from) onto (start_to, goal_to), 2-D or 3-D
    (in 3-D the smallest rotation that turns one direction onto the other)."""
    a = goal_from - start_from
    b = goal_to - start_to
    scale = np.linalg.norm(b) / np.linalg.norm(a)
    if len(a) == 2:
        ang = np.arctan2(b[1], b[0]) - np.arctan2(a[1], a[0])
        R = scale * np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
    else:
        from scipy.spatial.transform import Rotation

        rot, _ = Rotation.align_vectors([b], [a])
        R = scale * rot.as_matrix()
    return lambda x: (np.asarray(x) - start_from) @ R.T + start_to


@dataclass
class Demonstrator:
    """A seeded human-like demonstrator for a :class:`Board`.

    Parameters
    ----------
    board: the task. responses: class name -> :class:`Response`.
    duration: mean duration, s. duration_jitter: relative spread of the duration.
    tremor: RMS of the smooth hand noise, m. tremor_time: its correlation time, s.
    clearance_jitter: relative trial-to-trial spread of the clearance kept.
    rate: sampling rate of the recorded trajectory, Hz.
    """

    board: Board
    responses: dict[str, Response]
    duration: float = 4.0
    duration_jitter: float = 0.08
    tremor: float = 0.0008
    tremor_time: float = 0.12
    clearance_jitter: float = 0.06
    endpoint_jitter: float = 0.0008
    rate: float = 100.0
    seed: int = 0
    _rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self):
        self._rng = np.random.default_rng(self.seed)

    def path(self, obstacles: list[tuple[str, np.ndarray]], goal: np.ndarray | None = None,
             clearance_scale: float = 1.0, n: int = 600) -> np.ndarray:
        """The intended (noise-free) path (n, 2): the centre line bent away from each obstacle.

        With a ``goal`` other than the board's, the centre line is first mapped by the similarity
        that takes the board's start and goal onto the new ones (the way a person stretches and
        turns the same motion). Each obstacle adds a Gaussian swerve along the normal, sized so
        that the path passes the obstacle at its class's clearance on the side away from it (for an
        attracting class, on the side it came from, or through it with clearance 0).
        """
        centre = _arc_length_param(self.board.centre(), n)
        if goal is not None:
            centre = similarity(self.board.start, self.board.goal, self.board.start, np.asarray(goal))(centre)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(centre, axis=0), axis=1))])
        if centre.shape[1] == 2:
            normal = _normals(centre)
            lateral = np.zeros(n)
        else:
            tangent = _tangents(centre)
            swerve = np.zeros_like(centre)
        for name, pos in obstacles:
            resp = self.responses[name]
            i = int(np.argmin(np.linalg.norm(centre - pos, axis=1)))
            c = resp.clearance * clearance_scale
            bump = np.exp(-(((s - s[i]) / resp.reach) ** 2))
            if centre.shape[1] == 2:
                offset = float((pos - centre[i]) @ normal[i])
                amplitude = _amplitude(offset, c, resp.attract)
                if amplitude is not None:
                    lateral += amplitude * bump
                continue
            # sideways to the direction of travel at every point, as the 2-D normal turns with the line:
            # the object's offset from each point with its component along the line removed
            w = pos - centre
            across = w - np.sum(w * tangent, axis=1, keepdims=True) * tangent
            distance = float(np.linalg.norm(across[i]))
            norms = np.linalg.norm(across, axis=1, keepdims=True)
            fallback = cross_frame(tangent[i])[0]
            direction = np.where(norms > 1e-9, across / np.maximum(norms, 1e-12), fallback)
            amplitude = _amplitude(distance, c, resp.attract)
            if amplitude is not None:
                swerve += (amplitude * bump)[:, None] * direction
        # A person leaves P_I and arrives at the goal whatever is on the way: fade the swerve
        # in over the first and out over the last centimetres.
        ramp = self.board.ramp
        u = np.clip(np.minimum(s, s[-1] - s) / ramp, 0.0, 1.0)
        fade = 3 * u**2 - 2 * u**3
        if centre.shape[1] == 2:
            return centre + (lateral * fade)[:, None] * normal
        return centre + fade[:, None] * swerve

    def demonstrate(self, obstacles: list[tuple[str, np.ndarray]], goal: np.ndarray | None = None):
        """One demonstration: times (m,) s and positions (m, d) m, with human-like variation."""
        rng = self._rng
        T = self.duration * (1.0 + self.duration_jitter * rng.standard_normal())
        scale = 1.0 + self.clearance_jitter * rng.standard_normal()
        path = self.path(obstacles, goal, clearance_scale=scale)
        m = round(T * self.rate) + 1
        t = np.linspace(0.0, T, m)
        tau = t / T
        # An uneven but monotone speed profile: minimum jerk on a warped clock.
        eps = rng.uniform(-0.12, 0.12)
        warped = tau + eps * np.sin(2.0 * np.pi * tau) / (2.0 * np.pi)
        phase = 10 * warped**3 - 15 * warped**4 + 6 * warped**5
        # Progress is kept along the task (the centre line), the swerve is sideways to it: the
        # path's samples are uniform along the centre line, so the phase indexes them directly.
        idx = np.linspace(0.0, 1.0, path.shape[0])
        d = path.shape[1]
        x = np.column_stack([np.interp(phase, idx, path[:, i]) for i in range(d)])
        # Hand tremor: filtered white noise, tapered so that start and goal are held still.
        sigma = self.tremor_time * self.rate
        noise = gaussian_filter1d(rng.standard_normal((m, d)), sigma, axis=0)
        noise *= self.tremor / max(1e-12, float(np.sqrt(np.mean(np.sum(noise**2, axis=1)))))
        taper = np.sin(np.pi * np.clip(tau, 0.0, 1.0)) ** 0.5
        x = x + noise * taper[:, None]
        # Start and goal are never hit exactly: blend two small offsets along the motion.
        d_start = rng.normal(0.0, self.endpoint_jitter, d)
        d_goal = rng.normal(0.0, self.endpoint_jitter, d)
        x = x + (1.0 - phase)[:, None] * d_start + phase[:, None] * d_goal
        return t, x

    def clearance(self, name: str) -> float:
        return self.responses[name].clearance

    def place(self, fraction: float, offset, goal: np.ndarray | None = None, n: int = 600) -> np.ndarray:
        """A point at ``fraction`` of the centre line's length, moved across it by ``offset``.

        2-D: ``offset`` m along the left normal. 3-D: ``offset`` (2,) m along the two directions of
        :func:`cross_frame` (horizontal to the left, then the one completing the frame).
        """
        centre = _arc_length_param(self.board.centre(), n)
        if goal is not None:
            centre = similarity(self.board.start, self.board.goal, self.board.start, np.asarray(goal))(centre)
        i = round(fraction * (n - 1))
        if centre.shape[1] == 2:
            return centre[i] + offset * _normals(centre)[i]
        left, up = cross_frame(_tangents(centre)[i])
        a, b = offset
        return centre[i] + a * left + b * up


def _amplitude(offset: float, clearance: float, attract: bool) -> float | None:
    """The swerve (m, signed like ``offset``'s axis) that passes an object ``offset`` m across the line at
    ``clearance`` m (on its far side; for an attracting class, on the near side), or None for none."""
    if attract:
        if abs(offset) <= clearance:
            return None
        return offset - np.sign(offset) * clearance
    if abs(offset) >= clearance:
        return None
    side = -np.sign(offset) if offset != 0.0 else 1.0
    return offset + side * clearance


def paper_board() -> Board:
    """The two-wall board of the case study, scaled to the da Vinci's workspace (about 12 x 12 cm)."""
    control = np.array([[0.0, 0.0], [0.1, 0.0], [0.1, 0.15], [0.2, 0.15]])
    return Board(control, half_width=0.08)


def paper_responses() -> dict[str, Response]:
    """Keep far from the cat (4.5 cm from its centre, swerve early), pass close to the chair (2.5 cm).

    Clearances are to the object's centre; the built-in classes give the cat a 1.5 cm radius and the
    chair a 3 cm box, so both stay clear of the bodies the simulator builds.
    """
    return {"cat": Response(clearance=0.045, reach=0.04), "chair": Response(clearance=0.025, reach=0.025)}


def spatial_board() -> Board:
    """The 3-D task of ``examples/spatial``, in ``PSM1_base`` (m): a 20 cm reach below the RCM that rises
    2.5 cm over its middle, as a hand lifts the tool over the workspace (``half_width`` is unused)."""
    control = np.array([[-0.08, -0.06, -0.15], [-0.035, -0.065, -0.125], [0.035, 0.075, -0.125],
                        [0.08, 0.07, -0.15]])
    return Board(control, half_width=0.0)


def spatial_responses() -> dict[str, Response]:
    """Keep far from a cat (4.5 cm from its centre, swerve early; built-in class: a 15 mm sphere), pass close
    to a vase (2.5 cm, swerve late; ``examples/spatial``'s own class: a cylinder 12 mm across)."""
    return {"cat": Response(clearance=0.045, reach=0.04), "vase": Response(clearance=0.025, reach=0.025)}
