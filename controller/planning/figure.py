"""Figures like the paper's Fig. 2-4: the learned reward field with demonstrations and planned paths.

The field is drawn with the paper's nominal point (the foot of the perpendicular on the nominal
path); the controller itself uses the time-indexed nominal point. For a 3-D model the field is
the slice through the start's height, and paths are drawn in their x-y projection.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from wary.controller.planning.field import reward_field


def plot_scene(out: str | Path, **scene) -> Path:
    """Write :func:`scene_figure`'s figure of ``scene`` to the PNG ``out`` (atomically); returns its path."""
    import matplotlib.pyplot as plt

    fig = scene_figure(**scene)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp.png")
    fig.savefig(tmp, dpi=DPI)
    plt.close(fig)
    tmp.replace(out)
    return out


DPI = 110


def scene_figure(*, nominal: np.ndarray, Q: np.ndarray, terms, obstacles: Sequence[tuple[str, np.ndarray]],
                 planned: np.ndarray | None = None, demos: Sequence[np.ndarray] = (),
                 walls: Sequence[np.ndarray] = (), title: str = "", extra: Sequence[tuple[str, np.ndarray]] = ()):
    """The reward field, walls, demonstrations (light green), the nominal (thick green), the plan (black
    dashed) and each obstacle (a white dot with its name) as a matplotlib Figure (Agg), its one axes in data
    units (m).

    Parameters
    ----------
    nominal: (K+1, d) m. Q: (d, d) tracking weight. terms: :func:`~.field.reward_field`'s. obstacles:
    (name, position (d,) m). planned, demos, walls, extra's paths: (n, >= 2) m, drawn in x-y.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = [nominal[:, :2]] + [p[:, :2] for p in demos] + ([planned[:, :2]] if planned is not None else [])
    pts += [np.asarray(p)[None, :2] for _, p in obstacles] + [np.asarray(w)[:, :2] for w in walls]
    allp = np.concatenate(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    pad = 0.15 * float(np.max(hi - lo)) + 0.01
    xs = np.linspace(lo[0] - pad, hi[0] + pad, 220)
    ys = np.linspace(lo[1] - pad, hi[1] + pad, 220)
    z = float(nominal[0, 2]) if nominal.shape[1] == 3 else 0.0
    R = reward_field(xs, ys, nominal, Q, terms, z)
    fig, ax = plt.subplots(figsize=(6.4, 5.6))
    # Clip the quadratic far field so that the obstacle terms set the colour scale.
    floor = np.percentile(R, 5)
    cs = ax.contourf(xs, ys, np.maximum(R, floor), levels=30, cmap="jet")
    fig.colorbar(cs, ax=ax, label="reward")
    for w in walls:
        ax.plot(w[:, 0], w[:, 1], color="0.15", lw=3)
    for i, p in enumerate(demos):
        ax.plot(p[:, 0], p[:, 1], color="lime", lw=1.2, label="demonstration" if i == 0 else None)
    ax.plot(nominal[:, 0], nominal[:, 1], color="green", lw=3, label="nominal (DMP)")
    for label, p in extra:
        ax.plot(p[:, 0], p[:, 1], lw=1.5, label=label)
    if planned is not None:
        ax.plot(planned[:, 0], planned[:, 1], "k--", lw=2, label="wary plan")
    for name, p in obstacles:
        ax.plot(p[0], p[1], "wo", mec="k", ms=8)
        ax.annotate(name, (p[0], p[1]), textcoords="offset points", xytext=(6, 6), color="w", fontweight="bold")
    ax.plot(*nominal[0, :2], "ks")
    ax.annotate("P_I", nominal[0, :2], textcoords="offset points", xytext=(-14, -14))
    ax.plot(*nominal[-1, :2], "k*", ms=10)
    ax.annotate("P_G", nominal[-1, :2], textcoords="offset points", xytext=(6, -12))
    ax.set_xlabel("x1 [m]")
    ax.set_ylabel("x2 [m]")
    ax.set_aspect("equal")
    ax.set_title(title)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.set_dpi(DPI)
    return fig
