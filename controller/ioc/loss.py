"""The IOC loss (paper eq. 5): how far the closed-loop controller's path is from each demonstration.

For each demonstration the controller that ``wary plan`` runs (the compiled closed loop of
:mod:`wary.controller.mpc.closed_loop`) starts at the demonstration's first sample and follows
the nominal skill rolled out for the demonstration's start, goal and duration. Corresponding
points are matched by arc length (:mod:`.arclength`): both paths are resampled at N+1 points
equally spaced along them, N the number of control steps, and the residual is their difference.
The loss is the mean squared residual (m^2) over all points of all demonstrations; the paper sums
norms instead, which weighs outliers differently but has the same optimum for a well-fitted
model, and squares give the Gauss-Newton structure the default optimiser uses. Every optimiser
here (Levenberg-Marquardt, CMA-ES, the grid) minimises this same loss.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from wary.controller.ioc.arclength import resample, resample_with_jacobian
from wary.controller.ioc.params import ParamLayout
from wary.controller.model.types import ClassParams, ControllerSettings
from wary.controller.mpc.closed_loop import run_static
from wary.controller.problem.path_frame import to_world
from wary.controller.problem.reward import KIND_GAUSSIAN
from wary.controller.problem.shaft import instrument_kinds


@dataclass(frozen=True)
class DemoProblem:
    """One demonstration as an IOC data point.

    Parameters
    ----------
    name: for reports. s0: (2d,) initial state. ref_p, ref_v: (K+1, d) nominal rollout at dt.
    target: (N+1, d) demonstrated positions at t = k dt, m. classes: class of each obstacle.
    positions: (n, d) obstacle positions, m.
    frames: (n, d, d) path-frame axes of each obstacle (see :mod:`wary.controller.problem.path_frame`):
        class covariances are learned in that frame; None means world axes.
    tracks: optional (N+1, n, d) obstacle positions at each control step (m), when the demonstration
        recorded its obstacles' motion: the closed loop replays them (step k plans with entry k over its
        whole horizon, as the controller holds the latest detection). None: they stand at ``positions``.
    track_frames: (N+1, n, d, d) the path frames at each step's positions (the controller re-orients a
        term whenever its obstacle moves); required with ``tracks`` unless ``frames`` is None.
    """

    name: str
    s0: np.ndarray
    ref_p: np.ndarray
    ref_v: np.ndarray
    target: np.ndarray
    classes: tuple[str, ...]
    positions: np.ndarray
    frames: np.ndarray | None = None
    tracks: np.ndarray | None = None
    track_frames: np.ndarray | None = None
    instrument: tuple[bool, ...] | None = None

    @property
    def n_steps(self) -> int:
        return self.target.shape[0] - 1

    @cached_property
    def target_arc(self) -> np.ndarray:
        """The demonstration resampled at n_steps + 1 points equally spaced in arc length (m)."""
        return resample(self.target, self.n_steps + 1)


def _obstacle_arrays(problem: DemoProblem, layout: ParamLayout, theta: np.ndarray,
                     fixed: dict[str, ClassParams], signs: dict[str, float], derivs: bool):
    # with recorded motion, precisions (and their derivatives) are per step: (T, n, d, d[, P])
    d = layout.dim
    n = len(problem.classes)
    learned = layout.unpack(theta, signs)
    if problem.frames is None:
        frames = np.broadcast_to(np.eye(d), (1, n, d, d))
    elif problem.tracks is not None:
        frames = problem.track_frames
    else:
        frames = problem.frames[None]
    T = frames.shape[0]
    weight = np.zeros(n)
    prec = np.zeros((T, n, d, d))
    dW = np.zeros((n, layout.size))
    dP = np.zeros((T, n, d, d, layout.size))
    for o, c in enumerate(problem.classes):
        params = learned.get(c) or fixed[c]
        E = frames[:, o]
        weight[o] = params.weight
        for t in range(T):  # step by step: bit for bit the planner's to_world
            prec[t, o] = to_world(params.precision, E[t])
        if derivs and c in learned:
            dW[o], dP_local = layout.class_derivatives(theta, c, signs.get(c, 1.0))
            for t in range(T):
                dP[t, o] = np.einsum("ij,jkp,lk->ilp", E[t], dP_local, E[t])
    return weight, prec, dW, dP


def term_kinds(weight: np.ndarray, dim: int, instrument: tuple[bool, ...] | None) -> np.ndarray:
    """The kind codes (n,) of the learned classes' terms: Gaussians on the centre, at the instrument in 3-D for
    classes with ``instrument: true`` (:func:`~wary.controller.problem.shaft.instrument_kinds`, as the controller)."""
    n = np.asarray(weight).shape[0]
    at_instrument = np.asarray(instrument if instrument is not None and dim == 3 else [False] * n, bool)
    return instrument_kinds(np.full(n, KIND_GAUSSIAN), weight, at_instrument)


def simulate(problem: DemoProblem, settings: ControllerSettings, layout: ParamLayout, theta: np.ndarray,
             q_default: np.ndarray, fixed: dict[str, ClassParams] | None = None,
             signs: dict[str, float] | None = None, derivs: bool = False):
    """Closed-loop trajectory for one demonstration's scene under parameters ``theta``."""
    fixed = fixed or {}
    signs = signs or {}
    weight, prec, dW, dP = _obstacle_arrays(problem, layout, theta, fixed, signs, derivs)
    n = len(problem.classes)
    q = layout.q_diag(theta, q_default)
    return run_static(
        problem.s0, problem.ref_p, problem.ref_v, problem.n_steps,
        horizon=settings.horizon, dt=settings.dt, weights=settings.weights(q), limits=settings.limits,
        kind=term_kinds(weight, layout.dim, problem.instrument), weight=weight, precision=prec, margin=np.zeros(n),
        positions=problem.positions if problem.tracks is None else problem.tracks,
        max_iter=settings.max_iter, tol=settings.tol,
        param_derivs=(layout.q_derivatives(theta), dW, dP) if derivs else None,
    )


def demo_slices(problems: list[DemoProblem], dim: int) -> list[slice]:
    """Where each demonstration's residuals sit in the stacked vector of :func:`residuals`."""
    out, start = [], 0
    for p in problems:
        n = (p.n_steps + 1) * dim
        out.append(slice(start, start + n))
        start += n
    return out


def residuals(problems: list[DemoProblem], settings: ControllerSettings, layout: ParamLayout, theta: np.ndarray,
              q_default: np.ndarray, fixed: dict[str, ClassParams] | None = None,
              signs: dict[str, float] | None = None, jacobian: bool = False):
    """Stacked residuals r (M,) in m, scaled so that ``r @ r`` is the loss; and optionally J (M, P).

    Each demonstration contributes its steps' position errors divided by sqrt(total steps), so the
    loss is the mean squared distance over all steps of all demonstrations
    (:func:`demo_slices` tells which entries belong to which demonstration).
    """
    total = sum(p.n_steps + 1 for p in problems)
    scale = 1.0 / np.sqrt(total)
    d = layout.dim

    def one(prob: DemoProblem):
        tr = simulate(prob, settings, layout, theta, q_default, fixed, signs, derivs=jacobian)
        m = prob.n_steps + 1
        if jacobian:
            q, dq = resample_with_jacobian(tr.p, tr.S[:, :d, :], m)
        else:
            q, dq = resample(tr.p, m), None
        r = ((q - prob.target_arc) * scale).reshape(-1)
        return r, (dq * scale).reshape(-1, layout.size) if jacobian else None

    # The compiled closed loop releases the GIL: demonstrations run in parallel threads.
    with ThreadPoolExecutor(max_workers=workers()) as pool:
        out = list(pool.map(one, problems))
    r = np.concatenate([o[0] for o in out])
    return (r, np.concatenate([o[1] for o in out])) if jacobian else r


def workers() -> int:
    """Threads for the per-demonstration closed loops: the CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def loss(problems, settings, layout, theta, q_default, fixed=None, signs=None) -> float:
    """Mean squared distance (m^2) between the closed-loop paths and the demonstrations."""
    r = residuals(problems, settings, layout, theta, q_default, fixed, signs)
    return float(r @ r)
