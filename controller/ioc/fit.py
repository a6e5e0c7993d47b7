"""Fitting the reward: a coarse grid, then Levenberg-Marquardt with exact closed-loop Jacobians.

The loss is multimodal in the width and weight of each class's term, so a coarse global stage
(weight x isotropic width, each candidate scored by the closed loop on every demonstration)
picks starting points; Levenberg-Marquardt then refines the full anisotropic parameters from the
best few of them (restarts). Its Jacobian comes from implicit differentiation of every MPC solve
along the closed loop (:mod:`wary.controller.mpc.sensitivity`), so one iteration costs about one
and a half loss evaluations instead of the dozens a stochastic search needs.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from wary.controller.ioc.loss import DemoProblem, demo_slices, loss, residuals
from wary.controller.ioc.params import ParamLayout
from wary.controller.model.types import ClassParams, ControllerSettings

Progress = Callable[[str, int, int, float], None]

# The default's coarse grid per class: weights x isotropic widths (m), geometric.
GRID_WEIGHTS = np.geomspace(0.3, 300.0, 5)
GRID_WIDTHS = np.geomspace(0.005, 0.08, 4)

LOG_SIGMA_RANGE = (np.log(0.002), np.log(0.3))
LOG_WEIGHT_RANGE = (np.log(1e-3), np.log(1e5))
RHO_RANGE = (-3.0, 3.0)
LOG_Q_RANGE = (np.log(1.0), np.log(1e7))


@dataclass
class FitResult:
    """Outcome of a fit: theta, its loss (m^2), evaluations, wall time and the best-so-far history."""

    theta: np.ndarray
    loss: float
    evaluations: int
    seconds: float
    history: list[tuple[float, float]] = field(default_factory=list)

    @property
    def rms(self) -> float:
        return float(np.sqrt(self.loss))


def bounds(layout: ParamLayout) -> tuple[np.ndarray, np.ndarray]:
    """Box on theta keeping widths between 2 mm and 30 cm and weights, Q in sane ranges."""
    lo = np.empty(layout.size)
    hi = np.empty(layout.size)
    d = layout.dim
    for name in layout.classes:
        sl = layout.class_slice(name)
        lo[sl.start], hi[sl.start] = LOG_WEIGHT_RANGE
        lo[sl.start + 1 : sl.start + 1 + d], hi[sl.start + 1 : sl.start + 1 + d] = LOG_SIGMA_RANGE
        lo[sl.start + 1 + d : sl.stop], hi[sl.start + 1 + d : sl.stop] = RHO_RANGE
    if layout.learn_q:
        lo[layout.q_slice()], hi[layout.q_slice()] = LOG_Q_RANGE
    return lo, hi


class _Counter:
    """Counts loss evaluations and records the best loss against wall time."""

    def __init__(self) -> None:
        self.t0 = time.perf_counter()
        self.n = 0
        self.best = np.inf
        self.history: list[tuple[float, float]] = []

    def record(self, value: float) -> None:
        self.n += 1
        if value < self.best:
            self.best = value
            self.history.append((time.perf_counter() - self.t0, value))

    @property
    def seconds(self) -> float:
        return time.perf_counter() - self.t0


def grid_candidates(layout: ParamLayout, name: str, weights: np.ndarray, widths: np.ndarray,
                    theta_base: np.ndarray) -> list[np.ndarray]:
    """theta vectors for every (weight, isotropic width) pair of one class, others from theta_base."""
    sl = layout.class_slice(name)
    d = layout.dim
    out = []
    for w in weights:
        for s in widths:
            th = theta_base.copy()
            th[sl] = 0.0
            th[sl.start] = np.log(w)
            th[sl.start + 1 : sl.start + 1 + d] = np.log(s)
            out.append(th)
    return out


def _robust_weights(r: np.ndarray, slices: list[slice], c: float | None) -> np.ndarray:
    """Per-entry weights of a Cauchy loss on each demonstration's RMS error (all ones if c is None)."""
    w = np.ones_like(r)
    if c is None:
        return w
    for sl in slices:
        e2 = float(r[sl] @ r[sl]) / max(1e-300, (sl.stop - sl.start))
        w[sl] = 1.0 / (1.0 + e2 / c**2)
    return w


def _robust_value(r: np.ndarray, slices: list[slice], c: float | None) -> float:
    if c is None:
        return float(r @ r)
    total = 0.0
    for sl in slices:
        n = sl.stop - sl.start
        e2 = float(r[sl] @ r[sl]) / n
        total += n * c**2 * np.log1p(e2 / c**2)
    return total


def levenberg_marquardt(problems: list[DemoProblem], settings: ControllerSettings, layout: ParamLayout,
                        theta0: np.ndarray, q_default: np.ndarray, *, fixed=None, signs=None,
                        max_iter: int = 25, tol: float = 1e-4, robust: float | None = None,
                        counter: _Counter | None = None, progress: Progress | None = None,
                        label: str = "lm") -> tuple[np.ndarray, float]:
    """Minimise the IOC loss from theta0 by Levenberg-Marquardt on the exact closed-loop Jacobian.

    With ``robust`` = c (m), each demonstration's mean squared error e^2 enters as
    ``c^2 log(1 + e^2 / c^2)`` (a Cauchy loss, solved by reweighting): a demonstration whose
    closed loop sits in another mode (passing an obstacle on the other side) then cannot hold the
    others back, and usually falls into place once they fit. Returns theta and its plain loss.
    """
    lo, hi = bounds(layout)
    slices = demo_slices(problems, layout.dim)
    theta = np.clip(theta0, lo, hi)
    r, J = residuals(problems, settings, layout, theta, q_default, fixed, signs, jacobian=True)
    f = _robust_value(r, slices, robust)
    if counter:
        counter.record(float(r @ r))
    lam = 1e-2
    for it in range(max_iter):
        w = np.sqrt(_robust_weights(r, slices, robust))
        Jw = J * w[:, None]
        g = Jw.T @ (w * r)
        Hm = Jw.T @ Jw
        diag = np.maximum(np.diag(Hm), 1e-12 * max(1.0, float(np.max(np.diag(Hm)))))
        improved = False
        rel = 0.0
        for _ in range(8):
            step = -np.linalg.solve(Hm + lam * np.diag(diag), g)
            step *= min(1.0, 1.0 / max(1e-12, float(np.max(np.abs(step)))))  # trust radius 1 in theta
            trial = np.clip(theta + step, lo, hi)
            r_t, J_t = residuals(problems, settings, layout, trial, q_default, fixed, signs, jacobian=True)
            f_t = _robust_value(r_t, slices, robust)
            if counter:
                counter.record(float(r_t @ r_t))
            if f_t < f:
                rel = (f - f_t) / max(f, 1e-30)
                theta, r, J, f = trial, r_t, J_t, f_t
                lam = max(lam / 3.0, 1e-7)
                improved = True
                break
            lam *= 4.0
        if progress:
            progress(label, it + 1, max_iter, float(r @ r))
        if not improved or rel < tol:
            break
    return theta, float(r @ r)


def refine(problems: list[DemoProblem], settings: ControllerSettings, layout: ParamLayout, theta0: np.ndarray,
           q_default: np.ndarray, *, fixed=None, signs=None, max_iter: int = 25, robust_rounds: int = 1,
           counter: _Counter | None = None, progress: Progress | None = None,
           label: str = "refine") -> tuple[np.ndarray, float]:
    """Robust LM rounds (Cauchy scale from the current per-demo errors), then a plain LM round."""
    slices = demo_slices(problems, layout.dim)
    theta = theta0
    for _round in range(robust_rounds):
        r = residuals(problems, settings, layout, theta, q_default, fixed, signs)
        per_demo = np.array([np.sqrt(float(r[sl] @ r[sl]) / (sl.stop - sl.start)) for sl in slices])
        c = max(float(np.median(per_demo)), 1e-5)
        theta, _ = levenberg_marquardt(problems, settings, layout, theta, q_default, fixed=fixed, signs=signs,
                                       max_iter=max_iter, robust=c, counter=counter, progress=progress,
                                       label=f"{label} (robust)")
    return levenberg_marquardt(problems, settings, layout, theta, q_default, fixed=fixed, signs=signs,
                               max_iter=max_iter, counter=counter, progress=progress, label=label)


def fit(problems: list[DemoProblem], settings: ControllerSettings, layout: ParamLayout, q_default: np.ndarray,
        *, fit_classes: tuple[str, ...] | None = None, theta_init: np.ndarray | None = None,
        fixed: dict[str, ClassParams] | None = None, signs: dict[str, float] | None = None,
        grid_weights: np.ndarray | None = None, grid_widths: np.ndarray | None = None,
        restarts: int = 2, max_iter: int = 25, robust_rounds: int = 1,
        progress: Progress | None = None) -> FitResult:
    """The default IOC: grid per class (coordinate-wise over classes), then LM from the best restarts.

    Parameters
    ----------
    problems: the demonstrations. layout: what theta holds. q_default: diag(Q) when Q is not learned.
    fit_classes: the classes to grid over (default: all in the layout). theta_init: starting theta
        for classes not gridded. restarts: how many of the best grid points LM starts from.
    """
    counter = _Counter()
    grid_weights = GRID_WEIGHTS if grid_weights is None else grid_weights
    grid_widths = GRID_WIDTHS if grid_widths is None else grid_widths
    fit_classes = layout.classes if fit_classes is None else fit_classes
    theta = np.zeros(layout.size) if theta_init is None else theta_init.copy()
    if layout.learn_q and theta_init is None:
        theta[layout.q_slice()] = np.log(q_default)
    starts: list[tuple[float, np.ndarray]] = []
    for name in fit_classes:
        cands = grid_candidates(layout, name, grid_weights, grid_widths, theta)
        scored = []
        for i, th in enumerate(cands):
            val = loss(problems, settings, layout, th, q_default, fixed, signs)
            counter.record(val)
            scored.append((val, th))
            if progress:
                progress(f"grid {name}", i + 1, len(cands), counter.best)
        scored.sort(key=lambda s: s[0])
        theta = scored[0][1]
        starts = scored[:restarts]
    if not starts:
        starts = [(loss(problems, settings, layout, theta, q_default, fixed, signs), theta)]
    best_theta, best = starts[0][1], starts[0][0]
    for k, (_, th0) in enumerate(starts):
        th, f = refine(problems, settings, layout, th0, q_default, fixed=fixed, signs=signs,
                       max_iter=max_iter, robust_rounds=robust_rounds, counter=counter, progress=progress,
                       label=f"refine {k + 1}/{len(starts)}")
        if f < best:
            best_theta, best = th, f
    return FitResult(best_theta, best, counter.n, counter.seconds, counter.history)


def fit_cmaes(problems: list[DemoProblem], settings: ControllerSettings, layout: ParamLayout, q_default: np.ndarray,
              theta0: np.ndarray, *, sigma0: float = 1.0, seed: int = 0, max_evals: int = 3000,
              target: float | None = None, fixed=None, signs=None, restarts: int = 0,
              max_seconds: float | None = None, progress: Progress | None = None) -> FitResult:
    """The paper's stochastic baseline: CMA-ES (``cma``) on the same scaled theta and loss.

    Stops at ``max_evals`` evaluations or ``max_seconds``, or as soon as the loss reaches
    ``target`` (m^2) if given. Restarts (with doubled population) from the best point so far.
    """
    import cma

    counter = _Counter()
    lo, hi = bounds(layout)
    opts = {"seed": seed + 1, "bounds": [list(lo), list(hi)], "maxfevals": max_evals, "verbose": -9,
            "tolfun": 1e-12, "tolx": 1e-8}
    best_theta = np.asarray(theta0, float).copy()
    x0 = best_theta.copy()
    for _restart in range(restarts + 1):
        es = cma.CMAEvolutionStrategy(list(np.clip(x0, lo, hi)), sigma0, opts)
        while not es.stop() and counter.n < max_evals and (max_seconds is None or counter.seconds < max_seconds):
            xs = es.ask()
            vals = []
            for x in xs:
                v = loss(problems, settings, layout, np.asarray(x), q_default, fixed, signs)
                if v < counter.best:
                    best_theta = np.asarray(x).copy()
                counter.record(v)
                vals.append(v)
            es.tell(xs, vals)
            if progress:
                progress("cma-es", counter.n, max_evals, counter.best)
            if target is not None and counter.best <= target:
                break
        if (target is not None and counter.best <= target) or counter.n >= max_evals:
            break
        if max_seconds is not None and counter.seconds >= max_seconds:
            break
        opts["popsize"] = 2 * es.popsize
        x0 = best_theta
    return FitResult(best_theta, counter.best, counter.n, counter.seconds, counter.history)
