"""The top view of one sweep trial (matplotlib): the pan, the brush's path, each crumb's path, the vase.

Everything in plane coordinates (mm): the pan's walls and floor, the nominal sweep the skill rolls out
for this start and goal (thin dashed), the measured tool tip (line) with the brush's footprint drawn
along it, each crumb's track from ``scene/obstacles`` (dots, start and end marked), the vase where it
stood with the keep-out ring the controller checks (its radius plus its class's safety margin plus
the tool tip), and the trial's outcome in the title.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from wary.controller.tasks.sweep.scene import CRUMB, VASE, sweep_setup


def brush_outline(brush) -> np.ndarray:
    """The brush's footprint (k, 2) m about the tool tip: a block whose front face is a V (``v_angle``)."""
    d, w = brush.depth, brush.width
    ahead = (w / 2) * np.tan(brush.v_angle)
    return np.array([[-d / 2, -w / 2], [d / 2 + ahead, -w / 2], [d / 2, 0.0], [d / 2 + ahead, w / 2],
                     [-d / 2, w / 2]])


def plot_trial(out: str | Path, scene, data: dict, result, model_dir: str | Path | None = None) -> Path:
    """Write the PNG ``out`` for one trial; ``data`` is what the runner recorded; returns the path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle, Polygon, Rectangle
    from wary.controller.base.atomic import atomic_write_bytes

    mm = 1000.0
    setup = sweep_setup(scene)
    pan = setup.pan
    fig, ax = plt.subplots(figsize=(8.0, 5.2))
    lo, hi = pan.inner()
    th = pan.wall_thickness
    ax.add_patch(Rectangle(lo * mm, (hi - lo)[0] * mm, (hi - lo)[1] * mm, color="0.88", zorder=0,
                           label="dust pan floor"))
    for x, y, w, h in ((hi[0], lo[1] - th, th, hi[1] - lo[1] + 2 * th), (lo[0], hi[1], hi[0] - lo[0], th),
                       (lo[0], lo[1] - th, hi[0] - lo[0], th)):
        ax.add_patch(Rectangle((x * mm, y * mm), w * mm, h * mm, color="0.35", zorder=1))
    start, goal = np.array(scene.start), np.array(scene.goal)
    if model_dir is not None:
        from wary.controller.model.files import read_model

        model = read_model(model_dir)
        firsts = [np.asarray(s)[0] for s in data.get("strokes", []) if len(s)] or [start]
        for i, s0 in enumerate(firsts):
            nominal = model.skill.rollout(s0, goal, scene.duration or model.duration, model.settings.dt).x
            ax.plot(nominal[:, 0] * mm, nominal[:, 1] * mm, "--", color="green", lw=1.0,
                    label="nominal sweep (skill) from each start" if i == 0 else None)
    strokes = [np.asarray(s) for s in data.get("strokes", [data["tool"]]) if len(s)]
    b = setup.brush
    outline = brush_outline(b)
    colours = ["darkorange", "purple", "teal", "saddlebrown"]
    for i, tool in enumerate(strokes):
        colour = colours[i % len(colours)]
        for p in tool[:: max(1, len(tool) // 25)]:
            ax.add_patch(Polygon((outline + p) * mm, closed=True, fill=False, ec=colour, lw=0.5, alpha=0.45,
                                 zorder=2))
        ax.plot(tool[:, 0] * mm, tool[:, 1] * mm, color=colour, lw=1.8, zorder=3,
                label=f"pass {i + 1}: tool tip (measured_cp), brush outline" if len(strokes) > 1
                else "tool tip (measured_cp), brush outline")
        ax.plot(tool[0, 0] * mm, tool[0, 1] * mm, "o", color=colour, ms=5, zorder=3)
    for pl in data["placements"]:
        if getattr(pl, "parked", False):
            continue
        track = np.asarray(data["tracks"].get(pl.id, np.zeros((0, 2))))
        if pl.cls == CRUMB:
            if len(track):
                ax.plot(track[:, 0] * mm, track[:, 1] * mm, ".", color="royalblue", ms=3, zorder=4,
                        label=f"{pl.id} (scene/obstacles)")
                ax.plot(track[-1, 0] * mm, track[-1, 1] * mm, "s", color="royalblue", ms=7, mec="k", zorder=5)
            ax.plot(pl.xy[0] * mm, pl.xy[1] * mm, "s", mfc="none", mec="royalblue", ms=7, zorder=5)
        elif pl.cls == VASE:
            obj = setup.object_for(VASE)
            r = getattr(obj, "radius", 0.01)
            ax.add_patch(Circle(pl.xy * mm, r * mm, color="crimson", zorder=4, label=f"{pl.id}"))
            ring = r + 0.017 + 0.004  # the vase class's safety margin and the tool tip's radius
            ax.add_patch(Circle(pl.xy * mm, ring * mm, fill=False, ls=":", ec="crimson", zorder=4,
                                label="protective-stop ring (tip)"))
    ax.plot(*(start * mm), "ks", ms=6)
    ax.annotate("P_I", start * mm, textcoords="offset points", xytext=(-18, -14))
    ax.plot(*(goal * mm), "k*", ms=10)
    ax.annotate("goal", goal * mm, textcoords="offset points", xytext=(-10, -16))
    crumbs = ", ".join(f"{k} {'in' if v else 'NOT in'}" for k, v in result.crumbs_in_pan.items())
    ax.set_title(f"wary sweep, trial {result.index}: {crumbs} the pan; vase touched {result.vase_contacts} steps; "
                 f"{len(result.passes) or 1} pass(es), {result.time_s:.1f} s", fontsize=10)
    ax.set_xlabel("x [mm] (task plane)")
    ax.set_ylabel("y [mm]")
    ax.set_aspect("equal")
    ax.set_xlim(-20, (hi[0] + 0.015) * mm)
    ax.set_ylim(-55, 55)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower left", fontsize=7, ncol=2)
    fig.tight_layout()
    import io

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=130)
    plt.close(fig)
    out = Path(out)
    atomic_write_bytes(out, buf.getvalue())
    return out
