"""A human-like demonstrator for the planar two-wall task (and any centre-line task).

It stands in for a person at the da Vinci's console, to generate the demonstrations that ship in
``examples/``. The person follows the centre line of a board between two walls; near an object
they swerve away from it, sideways to the direction of travel, so that they pass it at the
clearance they keep for its class (far from a cat, close to a chair), starting the swerve earlier
for classes they are wary of; their progress along the task keeps its pace while they swerve.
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
    """The task: a cubic Bezier centre line (4 control points, m) and walls at +-half_width (m)."""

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


def _normals(path: np.ndarray) -> np.ndarray:
    tangent = np.gradient(path, axis=0)
    tangent /= np.linalg.norm(tangent, axis=1, keepdims=True)
    return np.column_stack([-tangent[:, 1], tangent[:, 0]])


def _arc_length_param(path: np.ndarray, n: int) -> np.ndarray:
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    u = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(u, s, path[:, i]) for i in range(path.shape[1])])


def similarity(start_from: np.ndarray, goal_from: np.ndarray, start_to: np.ndarray, goal_to: np.ndarray):
    """Rotation-and-scale map taking segment (start_from, goal_from) onto (start_to, goal_to), 2-D."""
    a = goal_from - start_from
    b = goal_to - start_to
    scale = np.linalg.norm(b) / np.linalg.norm(a)
    ang = np.arctan2(b[1], b[0]) - np.arctan2(a[1], a[0])
    R = scale * np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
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
        normal = _normals(centre)
        s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(centre, axis=0), axis=1))])
        lateral = np.zeros(n)
        for name, pos in obstacles:
            resp = self.responses[name]
            i = int(np.argmin(np.linalg.norm(centre - pos, axis=1)))
            offset = float((pos - centre[i]) @ normal[i])
            c = resp.clearance * clearance_scale
            if resp.attract:
                if abs(offset) <= c:
                    continue
                amplitude = offset - np.sign(offset) * c
            elif abs(offset) >= c:
                continue
            else:
                side = -np.sign(offset) if offset != 0.0 else 1.0
                amplitude = offset + side * c
            lateral += amplitude * np.exp(-(((s - s[i]) / resp.reach) ** 2))
        # A person leaves P_I and arrives at the goal whatever is on the way: fade the swerve
        # in over the first and out over the last centimetres.
        ramp = self.board.ramp
        u = np.clip(np.minimum(s, s[-1] - s) / ramp, 0.0, 1.0)
        return centre + (lateral * (3 * u**2 - 2 * u**3))[:, None] * normal

    def demonstrate(self, obstacles: list[tuple[str, np.ndarray]], goal: np.ndarray | None = None):
        """One demonstration: times (m,) s and positions (m, 2) m, with human-like variation."""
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
        x = np.column_stack([np.interp(phase, idx, path[:, i]) for i in range(2)])
        # Hand tremor: filtered white noise, tapered so that start and goal are held still.
        sigma = self.tremor_time * self.rate
        noise = gaussian_filter1d(rng.standard_normal((m, 2)), sigma, axis=0)
        noise *= self.tremor / max(1e-12, float(np.sqrt(np.mean(np.sum(noise**2, axis=1)))))
        taper = np.sin(np.pi * np.clip(tau, 0.0, 1.0)) ** 0.5
        x = x + noise * taper[:, None]
        # Start and goal are never hit exactly: blend two small offsets along the motion.
        d_start = rng.normal(0.0, self.endpoint_jitter, 2)
        d_goal = rng.normal(0.0, self.endpoint_jitter, 2)
        x = x + (1.0 - phase)[:, None] * d_start + phase[:, None] * d_goal
        return t, x

    def clearance(self, name: str) -> float:
        return self.responses[name].clearance

    def place(self, fraction: float, offset: float, goal: np.ndarray | None = None, n: int = 600) -> np.ndarray:
        """A point at ``fraction`` of the centre line's length, ``offset`` m along its left normal."""
        centre = _arc_length_param(self.board.centre(), n)
        if goal is not None:
            centre = similarity(self.board.start, self.board.goal, self.board.start, np.asarray(goal))(centre)
        i = round(fraction * (n - 1))
        return centre[i] + offset * _normals(centre)[i]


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
