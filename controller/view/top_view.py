"""A top view (x-y of ``PSM1_base``) of the scene's entities and the reward grid, drawn with matplotlib.

What the README shows of the view is this picture of the same :class:`~.entities.Entity` list and
:class:`~.reward.RewardGrid` that ``/wary/scene`` and ``/wary/reward`` carry: spheres, cubes and
cylinders as their outlines seen from above, lines as lines, texts as labels.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from wary.controller.view.entities import CUBE, CYLINDER, LINE, SPHERE, TEXT, TRIANGLES, Entity
from wary.controller.view.reward import RewardGrid

MM = 1000.0  # the figure's axes are in mm


def draw_top_view(out: str | Path, entities: Sequence[Entity], grid: RewardGrid | None = None, title: str = "",
                  floor_percentile: float = 5.0) -> Path:
    """Write a PNG of ``entities`` seen from above, over ``grid`` (its ``reward``, clipped below at a percentile)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.patches as mpatches
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 5.6))
    ax.set_facecolor((0.12, 0.12, 0.14))
    if grid is not None:
        rows, cols = grid.reward.shape
        extent = [MM * grid.origin[0], MM * (grid.origin[0] + cols * grid.cell),
                  MM * grid.origin[1], MM * (grid.origin[1] + rows * grid.cell)]
        shown = np.maximum(grid.reward, np.percentile(grid.reward, floor_percentile))
        im = ax.imshow(shown, origin="lower", extent=extent, cmap="turbo", alpha=0.85, interpolation="bilinear")
        fig.colorbar(im, ax=ax, label="reward (/wary/reward)")
    for e in entities:
        for p in e.primitives:
            c = p.colour
            x, y = MM * p.centre[0], MM * p.centre[1]
            if p.kind in (SPHERE, CYLINDER):
                ax.add_patch(mpatches.Circle((x, y), MM * p.size[0] / 2, color=c[:3], alpha=c[3], lw=0))
            elif p.kind == CUBE:
                w, h = MM * p.size[0], MM * p.size[1]
                ax.add_patch(mpatches.Rectangle((x - w / 2, y - h / 2), w, h, color=c[:3], alpha=c[3], lw=0))
            elif p.kind == LINE and p.points is not None and len(p.points) > 1:
                width = 1.0 + 0.3 * MM * p.thickness  # points; the shaft stays thin enough to see past
                ax.plot(MM * p.points[:, 0], MM * p.points[:, 1], color=c[:3], alpha=c[3], lw=width,
                        solid_capstyle="round", label=e.id if e.id in ("plan", "nominal", "trail") else None)
            elif p.kind == TRIANGLES and p.points is not None:
                for tri in p.points.reshape(-1, 3, 3):
                    ax.add_patch(mpatches.Polygon(MM * tri[:, :2], color=c[:3], alpha=c[3], lw=0))
            elif p.kind == TEXT:
                ax.annotate(p.text, (x, y), color="white", fontsize=8, ha="center", va="bottom",
                            xytext=(0, 8), textcoords="offset points")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x in PSM1_base (mm)")
    ax.set_ylabel("y in PSM1_base (mm)")
    ax.legend(loc="upper left", fontsize=8, facecolor=(0.2, 0.2, 0.22), labelcolor="white")
    if title:
        ax.set_title(title, fontsize=10)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=130)
    plt.close(fig)
    return out
