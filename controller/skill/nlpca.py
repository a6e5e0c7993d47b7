"""Principal curve of several demonstrations by nonlinear PCA (Scholz's inverse NLPCA).

The curve is fitted in the joint space ``y = [alpha * phase, x]`` (phase = normalised time of each
demonstration, x standardised by one isotropic scale), so that the decoded curve carries a phase
coordinate and can be read back as x(phase). The model is the decoder half of Scholz's
bottleneck autoencoder: a scalar latent per sample, decoded by ``z -> tanh(W1 z + b1) -> W2 h +
b2``; latents and decoder weights are optimised jointly (the "inverse" NLPCA) by L-BFGS-B with
an analytic gradient and weight decay on W1, W2.

Departures from a free latent per sample, each forced by what the free version did on LASA:

- Latents are structured: a sample's latent is its normalised time (mapped to [-1, 1]) plus its
  demonstration's time warp, a few sine harmonics (ends fixed) bounded by ``max_warp``. Free
  per-sample latents let samples of one demonstration alternate between two groups of
  demonstrations, so the curve zig-zagged between them (LASA's multi-model shapes); a smooth
  warp per demonstration can only retime it, like DTW with a Sakoe-Chiba band.
- The decoder is first fitted with the warps at zero (a smoothed time-aligned mean, from a
  ridge-regression start), then jointly with them; this start avoids folded minima.
- The mean demonstrated start and end are two heavily weighted extra targets at phase 0 and 1,
  and the small remaining end offsets are removed afterwards: skills build their goal-change
  frame from the curve's ends, and a principal curve's ends are biased inwards.

The curve's timing is read back as the mean latent of the demonstrations at each phase.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import Bounds, minimize
from wary.controller.base.checks import check_array, check_dim
from wary.controller.base.errors import ArrayCheckError


@dataclass(frozen=True)
class PrincipalCurve:
    """A nominal path: ``x (n, d)`` m at ``phase (n,)`` in [0, 1]; ``duration`` s (mean demo)."""

    phase: np.ndarray
    x: np.ndarray
    duration: float

    @property
    def t(self) -> np.ndarray:
        """Times of the samples, ``phase * duration`` (n,), s."""
        return self.phase * self.duration


Demo = tuple[np.ndarray, np.ndarray]


def _check_demos(demos: Sequence[Demo]) -> list[Demo]:
    if len(demos) < 1:
        raise ArrayCheckError("demos: expected at least one demonstration")
    out = []
    dim = None
    for i, item in enumerate(demos):
        if len(item) != 2:
            raise ArrayCheckError(f"demos[{i}]: expected a (t, x) pair")
        t = check_array(f"demos[{i}].t", item[0], (None,))
        x = check_array(f"demos[{i}].x", item[1], (t.shape[0], None))
        check_dim(f"demos[{i}].x", x.shape[1])
        if dim is not None and x.shape[1] != dim:
            raise ArrayCheckError(f"demos[{i}].x: expected dimension {dim}, got {x.shape[1]}")
        dim = x.shape[1]
        if t.shape[0] < 2 or np.any(np.diff(t) <= 0.0):
            raise ArrayCheckError(f"demos[{i}].t: expected >= 2 strictly increasing times")
        out.append((t, x))
    return out


def _mean_duration(demos: list[Demo]) -> float:
    return float(np.mean([t[-1] - t[0] for t, _ in demos]))


def _resample(t: np.ndarray, x: np.ndarray, phase: np.ndarray) -> np.ndarray:
    """Positions (len(phase), d) at the given normalised times, by linear interpolation."""
    p = (t - t[0]) / (t[-1] - t[0])
    return np.stack([np.interp(phase, p, x[:, j]) for j in range(x.shape[1])], axis=1)


def time_aligned_mean(demos: Sequence[Demo], n_points: int = 200) -> PrincipalCurve:
    """Average of the demonstrations resampled on a common normalised-time grid (the ablation).

    Parameters
    ----------
    demos: (t (n_i,) s, x (n_i, d) m) pairs.  n_points: samples of the result.
    """
    demos = _check_demos(demos)
    phase = np.linspace(0.0, 1.0, n_points)
    x = np.mean([_resample(t, x, phase) for t, x in demos], axis=0)
    return PrincipalCurve(phase=phase, x=x, duration=_mean_duration(demos))


class _Decoder:
    """Packing, loss and gradient of the inverse-NLPCA objective for fixed data ``y (N, D)``.

    The latents are ``z = z0 + warp``, each demonstration's warp a sum of ``K`` sine harmonics
    of its normalised time with coefficients ``c (n_demos, K)``; in the first stage the warp is
    zero and only the decoder weights are free. Rows of ``y`` beyond the demonstrations' samples
    are end-point targets with fixed latents; ``w`` weighs every row in the squared error.
    """

    def __init__(self, y: np.ndarray, w: np.ndarray, hidden: int, weight_decay: float,
                 z0: np.ndarray, harmonics: np.ndarray, n_demos: int):
        self.y = y
        self.w = w[:, None] / (w.sum() * y.shape[1])
        self.h = hidden
        self.wd = weight_decay
        self.z0 = z0
        self.basis = harmonics
        self.nd = n_demos
        self.n_samples = n_demos * harmonics.shape[0]

    @property
    def n_warp(self) -> int:
        return self.nd * self.basis.shape[1]

    def weights(self, theta: np.ndarray) -> tuple[np.ndarray, ...]:
        """Split decoder weights (W1, b1, W2, b2) off the end of theta."""
        h, dd = self.h, self.y.shape[1]
        w = theta[theta.shape[0] - (2 * h + dd * h + dd) :]
        return w[:h], w[h : 2 * h], w[2 * h : 2 * h + dd * h].reshape(dd, h), w[2 * h + dd * h :]

    def latents(self, theta: np.ndarray, warped: bool) -> np.ndarray:
        if not warped:
            return self.z0
        c = theta[: self.n_warp].reshape(self.nd, -1)
        z = self.z0.copy()
        z[: self.n_samples] += np.einsum("dk,pk->dp", c, self.basis).ravel()
        return z

    def decode(self, z, w1, b1, w2, b2) -> tuple[np.ndarray, np.ndarray]:
        hid = np.tanh(z[:, None] * w1[None, :] + b1[None, :])
        # einsum, not @: these products are tiny, and a threaded BLAS call on a busy machine
        # costs milliseconds each (measured 50x slower under contention on 2 cores)
        return hid, np.einsum("nh,dh->nd", hid, w2) + b2[None, :]

    def loss_grad(self, theta: np.ndarray, warped: bool):
        """Loss and gradient w.r.t. theta = [warp coefficients (if warped), W1, b1, W2, b2]."""
        w1, b1, w2, b2 = self.weights(theta)
        z = self.latents(theta, warped)
        hid, out = self.decode(z, w1, b1, w2, b2)
        r = out - self.y
        wr = self.w * r
        loss = float(np.sum(wr * r)) + self.wd * float(w1 @ w1 + np.sum(w2 * w2))
        g_out = 2.0 * wr
        g_w2 = np.einsum("nd,nh->dh", g_out, hid) + 2.0 * self.wd * w2
        g_a = np.einsum("nd,dh->nh", g_out, w2) * (1.0 - hid * hid)
        g_w1 = np.einsum("nh,n->h", g_a, z) + 2.0 * self.wd * w1
        parts = [g_w1, g_a.sum(axis=0), g_w2.ravel(), g_out.sum(axis=0)]
        if warped:
            g_z = np.einsum("nh,h->n", g_a[: self.n_samples], w1).reshape(self.nd, -1)
            parts.insert(0, np.einsum("dp,pk->dk", g_z, self.basis).ravel())
        return loss, np.concatenate(parts)


def principal_curve(
    demos: Sequence[Demo],
    n_points: int = 200,
    *,
    hidden: int = 8,
    seed: int = 0,
    alpha: float = 1.0,
    weight_decay: float = 1e-5,
    max_warp: float = 0.05,
    n_harmonics: int = 2,
    end_weight: float = 1.0,
    samples_per_demo: int = 100,
    max_iter: int = 3000,
) -> PrincipalCurve:
    """Denoise several obstacle-free demonstrations into one principal curve x(phase).

    Parameters
    ----------
    demos: (t (n_i,) s, x (n_i, d) m) pairs; each is resampled to ``samples_per_demo`` points
        equally spaced in its own normalised time, so every demonstration weighs the same.
    n_points: samples of the result, equally spaced in phase.
    hidden: tanh units of the decoder (more units, more bends the curve can follow).
    seed: seeds the decoder's initial hidden-layer weights.
    alpha: weight of the phase coordinate relative to the (standardised) positions.
    weight_decay: L2 penalty on the decoder weights, relative to the mean squared
        reconstruction error in standardised units (1e-4 already cut LASA's corners).
    max_warp: largest shift (fraction of the duration) of a demonstration's time warp;
        0 reduces NLPCA to a smoothed time-aligned mean. Warps are what let the curve stay
        sharp when demonstrations differ in timing, but when they come in separate groups
        (LASA's multi-model shapes) warps let the curve lean towards one group: leave-one-out
        RMSE on Multi_Models_2 is 11.7 mm with no warp, 14.9 mm at 0.05 and worse beyond,
        while single-group LASA shapes do not change. Hence the narrow default; use 0 for
        multi-modal demonstration sets and more for single-mode ones with large timing
        differences.
    n_harmonics: sine harmonics per demonstration's warp (its ends stay fixed).
    end_weight: weight of the mean start and the mean end as fitting targets, in
        demonstrations (1: each counts as much as one whole demonstration).
    samples_per_demo: resampled points per demonstration.
    max_iter: L-BFGS iterations of the joint stage.

    Returns a ``PrincipalCurve`` whose duration is the mean demonstration duration.
    """
    demos = _check_demos(demos)
    if hidden < 1 or n_points < 2 or samples_per_demo < 2 or n_harmonics < 1:
        raise ArrayCheckError(
            "hidden, n_harmonics >= 1 and n_points, samples_per_demo >= 2 expected"
        )
    if not alpha > 0.0:
        raise ArrayCheckError(f"alpha: expected > 0, got {alpha}")
    if not 0.0 <= max_warp <= 1.0:
        raise ArrayCheckError(f"max_warp: expected a value in [0, 1], got {max_warp}")
    if not end_weight >= 0.0:
        raise ArrayCheckError(f"end_weight: expected >= 0, got {end_weight}")
    rng = np.random.default_rng(seed)
    grid = np.linspace(0.0, 1.0, samples_per_demo)
    xs = np.concatenate([_resample(t, x, grid) for t, x in demos])
    phase = np.tile(grid, len(demos))
    mean = xs.mean(axis=0)
    scale = float(np.sqrt(np.mean(np.sum((xs - mean) ** 2, axis=1)) / xs.shape[1]))
    scale = scale if scale > 0.0 else 1.0
    # sqrt(12) (phase - 1/2) has unit variance, like an average standardised coordinate
    pw = alpha * np.sqrt(12.0)
    x0 = np.mean([d[1][0] for d in demos], axis=0)
    x1 = np.mean([d[1][-1] for d in demos], axis=0)
    # the mean start and end, at phase 0 and 1, as two extra rows (by default each weighs as
    # much as a whole demonstration): skills build their goal-change frame from the curve's
    # ends, and a smooth decoder would otherwise miss them (by centimetres when demonstrations
    # start in separate groups); fitting them, not correcting afterwards, keeps it smooth
    ends = np.column_stack([pw * np.array([-0.5, 0.5]), (np.stack([x0, x1]) - mean) / scale])
    y = np.vstack([np.column_stack([pw * (phase - 0.5), (xs - mean) / scale]), ends])
    w = np.concatenate([np.ones(phase.shape[0]), np.full(2, end_weight * samples_per_demo)])
    n = y.shape[0]
    z0 = np.concatenate([2.0 * phase - 1.0, [-1.0, 1.0]])
    harmonics = np.sin(np.pi * np.outer(grid, np.arange(1, n_harmonics + 1)))
    model = _Decoder(y, w, hidden, weight_decay, z0, harmonics, len(demos))

    # hidden units switch at centres tiling the latent range, each over about two spacings,
    # so that together they form a well-conditioned basis for the first (linear) stage
    slope = max(2.0, 0.5 * (hidden - 1)) * rng.uniform(0.75, 1.25, hidden)
    w1 = slope * rng.choice([-1.0, 1.0], hidden)
    b1 = -w1 * np.linspace(-1.0, 1.0, hidden)
    hid = np.column_stack([np.tanh(z0[:, None] * w1 + b1), np.ones(n)])
    # output layer by ridge regression with the same penalty as the objective (none on the bias)
    pen = weight_decay * y.size * np.eye(hidden + 1)
    pen[-1, -1] = 0.0
    gram = np.einsum("ni,nj->ij", hid, hid)
    lin = np.linalg.solve(gram + pen, np.einsum("ni,nd->id", hid, y))
    w2, b2 = lin[:hidden].T, lin[hidden]
    theta = np.concatenate([w1, b1, w2.ravel(), b2])
    res = minimize(model.loss_grad, theta, args=(False,), jac=True, method="L-BFGS-B",
                   options={"maxiter": 500})
    # a time shift dp moves the latent by 2 dp; capping every coefficient at 2 max_warp / K
    # caps the whole warp at max_warp
    cap = np.full(model.n_warp, 2.0 * max_warp / n_harmonics)
    free = np.full(res.x.shape[0], np.inf)
    band = Bounds(np.concatenate([-cap, -free]), np.concatenate([cap, free]))
    theta = np.concatenate([np.zeros(model.n_warp), res.x])
    res = minimize(model.loss_grad, theta, args=(True,), jac=True, method="L-BFGS-B",
                   bounds=band, options={"maxiter": max_iter})
    z = model.latents(res.x, True)
    w1, b1, w2, b2 = model.weights(res.x)

    # timing: where along the curve the demonstrations are, on average, at each phase
    z_mean = z[: model.n_samples].reshape(len(demos), samples_per_demo).mean(axis=0)
    z_mean = np.maximum.accumulate(z_mean)
    target = np.linspace(0.0, 1.0, n_points)
    _, out = model.decode(np.interp(target, grid, z_mean), w1, b1, w2, b2)
    x = out[:, 1:] * scale + mean
    # the fit leaves the ends a hair off the targets; remove that, spread linearly over phase
    x += (1.0 - target)[:, None] * (x0 - x[0]) + target[:, None] * (x1 - x[-1])
    return PrincipalCurve(phase=target, x=x, duration=_mean_duration(demos))
