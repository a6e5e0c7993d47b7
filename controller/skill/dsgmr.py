"""DS-GMR: a spring-damper tracking an attractor path regressed from a GMM over [phase, target].

Following Calinon et al., the demonstration is turned into the path of a virtual attractor
``xh = x + (x'' + 2 w x') / w^2`` that a critically damped spring-damper of natural frequency
``w`` would have to follow to reproduce it; a Gaussian mixture over ``[phase, xh]`` (EM written
here) encodes it, and Gaussian mixture regression gives ``xh(phase)`` at run time. Phase is the
normalised time ``t / duration`` and ``w = omega / duration``, so the model is duration-free.

A new start and goal map the attractor path by the same similarity as the DMP's goal-change
correction (rotation + uniform scale of the demonstrated ``goal - start``), and a smooth ramp
removes the regression's small end-point offset so that the attractor ends exactly at the goal.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from wary.controller.base.checks import check_dim
from wary.controller.base.errors import ArrayCheckError, InputError
from wary.controller.skill.base import AttractorSkill, Rollout, check_trajectory, track
from wary.controller.skill.dicts import check_keys, read_array, read_float
from wary.controller.skill.frames import similarity_between


@dataclass(frozen=True)
class DSGMR(AttractorSkill):
    """A fitted DS-GMR model; build it with ``DSGMR.fit`` or ``DSGMR.from_dict``.

    Attributes
    ----------
    priors: (K,) mixture weights.  means: (K, 1+d) over [phase, target - start] (m).
    covs: (K, 1+d, 1+d).  start, goal: (d,) demonstrated, m.  demo_duration: s.
    omega: natural frequency of the spring-damper times the duration (dimensionless).
    min_span: m; a demonstrated |goal - start| at or below it counts as start == goal.
    """

    priors: np.ndarray
    means: np.ndarray
    covs: np.ndarray
    start: np.ndarray
    goal: np.ndarray
    demo_duration: float
    omega: float
    min_span: float

    kind: ClassVar[str] = "dsgmr"

    def rollout(self, start: np.ndarray, goal: np.ndarray, duration: float, dt: float, *,
                v0: np.ndarray | None = None) -> Rollout:
        """Track the attractor from ``start`` to ``goal``, ending exactly at the goal and at rest.

        Parameters
        ----------
        start, goal: (d,) m.  duration: s (timed to K*dt, K = round(duration/dt)).  dt: s.
        v0: (d,) initial velocity, m/s (default at rest).

        The spring-damper lags the regressed attractor, which reaches the goal only at the end; the
        rollout corrects the attractor by two terms that vanish at both ends so that it ends at rest on the goal
        (:func:`~wary.controller.skill.base.track`, ``end_at_rest``), as the DMP's does by itself.
        """
        return track(self, start, goal, duration, dt, v0, end_at_rest=True)


    @classmethod
    def fit(
        cls,
        t: np.ndarray,
        x: np.ndarray,
        *,
        n_components: int = 12,
        omega: float = 40.0,
        reg: float = 1e-5,
        n_iter: int = 200,
        tol: float = 1e-7,
    ) -> DSGMR:
        """Fit the mixture by EM to one trajectory's attractor path.

        Parameters
        ----------
        t: (n,) strictly increasing times, s.  x: (n, d) positions, m.
        n_components: Gaussians K (initialised on K equal phase slices, so no randomness).
        omega: spring-damper natural frequency times the duration.
        reg: covariance floor, relative to each coordinate's variance.
        n_iter, tol: EM iteration cap and relative log-likelihood tolerance.
        """
        t, x = check_trajectory(t, x)
        if n_components < 1 or n_components > t.shape[0]:
            raise ArrayCheckError(f"n_components: expected 1..{t.shape[0]}, got {n_components}")
        if not omega > 0.0:
            raise ArrayCheckError(f"omega: expected > 0, got {omega}")
        tau = float(t[-1] - t[0])
        p = (t - t[0]) / tau
        xp = np.gradient(x, p, axis=0, edge_order=2)
        xpp = np.gradient(xp, p, axis=0, edge_order=2)
        target = x + (xpp + 2.0 * omega * xp) / omega**2
        data = np.column_stack([p, target - x[0]])
        priors, means, covs = _em(data, n_components, reg, n_iter, tol)
        extent = float(np.max(np.linalg.norm(x - x[0], axis=1)))
        return cls(
            priors=priors,
            means=means,
            covs=covs,
            start=x[0].copy(),
            goal=x[-1].copy(),
            demo_duration=tau,
            omega=float(omega),
            min_span=max(1e-9, 1e-3 * extent),
        )

    def regress(self, phase: np.ndarray) -> np.ndarray:
        """Gaussian mixture regression: attractor ``(n, d)`` (m, relative to the demo start)."""
        mp = self.means[:, 0]
        vp = self.covs[:, 0, 0]
        logw = np.log(self.priors)[None, :] - 0.5 * (
            (phase[:, None] - mp[None, :]) ** 2 / vp[None, :] + np.log(2.0 * np.pi * vp)[None, :]
        )
        logw -= logw.max(axis=1, keepdims=True)
        h = np.exp(logw)
        h /= h.sum(axis=1, keepdims=True)
        slope = self.covs[:, 1:, 0] / vp[:, None]
        offset = phase[:, None, None] - mp[None, :, None]
        cond = self.means[None, :, 1:] + slope[None, :, :] * offset
        return np.einsum("nk,nkd->nd", h, cond)

    def attractor(
        self, start: np.ndarray, goal: np.ndarray, duration: float, t: np.ndarray
    ) -> np.ndarray:
        """Return the mapped attractor path ``(n, d)`` (m) at times ``t (n,)`` s."""
        phase = np.clip(t / duration, 0.0, 1.0)
        s = similarity_between(self.goal - self.start, goal - start, self.min_span)
        u = start[None, :] + np.einsum("nd,ed->ne", self.regress(phase), s)
        end = start + s @ self.regress(np.ones(1))[0]
        # smoothstep ramp: moves the attractor's end exactly onto the goal, zero slope at 0 and 1
        ramp = phase**3 * (10.0 - 15.0 * phase + 6.0 * phase**2)
        return u + ramp[:, None] * (goal - end)[None, :]

    def gains(self, duration: float) -> tuple[float, float]:
        """Return (stiffness w^2 in 1/s^2, damping 2 w in 1/s), w = omega / duration."""
        w = self.omega / duration
        return w * w, 2.0 * w

    def to_dict(self) -> dict[str, Any]:
        """Return plain floats and lists (YAML-serialisable)."""
        return {
            "kind": self.kind,
            "priors": self.priors.tolist(),
            "means": self.means.tolist(),
            "covs": self.covs.tolist(),
            "start": self.start.tolist(),
            "goal": self.goal.tolist(),
            "duration": self.demo_duration,
            "omega": self.omega,
            "min_span": self.min_span,
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> DSGMR:
        """Rebuild from ``to_dict`` output; raises ``InputError`` naming the bad field."""
        check_keys(d, cls.kind, ("priors", "means", "covs", "start", "goal", "duration", "omega",
                                 "min_span"))
        start = read_array(d, "start", (None,))
        try:
            check_dim("start", start.shape[0])
        except ArrayCheckError as exc:
            raise InputError(str(exc), field="start") from None
        dim = start.shape[0]
        priors = read_array(d, "priors", (None,))
        k = priors.shape[0]
        if k < 1 or np.any(priors <= 0.0):
            raise InputError("expected at least one positive weight", field="priors")
        covs = read_array(d, "covs", (k, dim + 1, dim + 1))
        if np.any(covs[:, 0, 0] <= 0.0):
            raise InputError("expected positive phase variances", field="covs")
        return cls(
            priors=priors / priors.sum(),
            means=read_array(d, "means", (k, dim + 1)),
            covs=covs,
            start=start,
            goal=read_array(d, "goal", (dim,)),
            demo_duration=read_float(d, "duration", positive=True),
            omega=read_float(d, "omega", positive=True),
            min_span=read_float(d, "min_span"),
        )


def _em(
    data: np.ndarray, k: int, reg: float, n_iter: int, tol: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fit a full-covariance GMM to ``data (N, D)`` by EM, initialised on phase slices."""
    n = data.shape[0]
    floor = reg * np.diag(np.maximum(data.var(axis=0), 1e-300))
    edges = np.linspace(data[:, 0].min(), data[:, 0].max(), k + 1)
    labels = np.clip(np.searchsorted(edges, data[:, 0], side="right") - 1, 0, k - 1)
    resp = np.zeros((n, k))
    resp[np.arange(n), labels] = 1.0
    last = -np.inf
    for _ in range(n_iter):
        priors, means, covs = _m_step(data, resp, floor)
        logp = _log_gauss(data, means, covs) + np.log(priors)[None, :]
        top = logp.max(axis=1, keepdims=True)
        ll_n = top[:, 0] + np.log(np.exp(logp - top).sum(axis=1))
        resp = np.exp(logp - ll_n[:, None])
        ll = float(ll_n.mean())
        if abs(ll - last) <= tol * max(1.0, abs(ll)):
            break
        last = ll
    priors, means, covs = _m_step(data, resp, floor)
    return priors, means, covs


def _m_step(data: np.ndarray, resp: np.ndarray, floor: np.ndarray):
    nk = resp.sum(axis=0) + 1e-12
    priors = nk / nk.sum()
    means = (resp.T @ data) / nk[:, None]
    diff = data[None, :, :] - means[:, None, :]
    covs = np.einsum("nk,kni,knj->kij", resp, diff, diff) / nk[:, None, None] + floor[None]
    return priors, means, covs


def _log_gauss(data: np.ndarray, means: np.ndarray, covs: np.ndarray) -> np.ndarray:
    """log N(data_n; mean_k, cov_k) as (N, K)."""
    chol = np.linalg.cholesky(covs)
    diff = data[None, :, :] - means[:, None, :]
    # inverting the small factors and applying them with einsum avoids a batched solve with
    # N right-hand sides, which goes to threaded level-3 BLAS
    sol = np.einsum("kij,knj->kni", np.linalg.inv(chol), diff)
    maha = np.sum(sol * sol, axis=2).T
    logdet = 2.0 * np.log(np.diagonal(chol, axis1=1, axis2=2)).sum(axis=1)
    return -0.5 * (maha + logdet[None, :] + data.shape[1] * np.log(2.0 * np.pi))
