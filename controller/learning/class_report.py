"""What each learned class takes from elsewhere, and from where: the report ``wary learn`` prints.

A learned class brings its reward (the fitted weight and covariance, on the feature it was fitted
with). Its geometry, safety margin and collision check, which decide where the controller stops,
come from the class of the same name in the catalogue it was learned with (see
:mod:`wary.obstacle_classes.catalogue`, "Where classes come from"):

* from the demonstrations' own class folder (or a task's): written into the model's class file;
* from a built-in or a plugin's class: not written; the model inherits them whenever it is read,
  so a built-in that changes changes the model;
* from nowhere (a label no class knows): the defaults, a point with no safety margin, which only
  the tool's own radius keeps away.

:func:`class_origins` gives this per class as plain data (it goes into ``skill.yaml``'s
``training`` report), with the keep-out and the demonstrations' closest approach
(:mod:`.keepout`); :func:`origin_lines` as the lines ``wary learn`` prints.
"""

from __future__ import annotations

from wary.controller.learning.keepout import ClassClearance, provenance_text
from wary.obstacle_classes.catalogue import ClassCatalogue

CLOSE = 0.003  # m: a closest approach this near the keep-out is said (the fit's typical error)


def _where(provenance: str) -> tuple[str, str]:
    """(origin, source) of a provenance string ``origin (source)``, or ("default", "")."""
    if provenance == "default" or " (" not in provenance:
        return "default", ""
    origin, _, rest = provenance.partition(" (")
    return origin, rest[:-1]


def class_origins(classes: list[str], catalogue: ClassCatalogue,
                  clearances: dict[str, ClassClearance]) -> dict[str, dict]:
    """Per learned class: where its geometry, safety margin and collision check come from, and its keep-out.

    Parameters
    ----------
    classes: the learned classes. catalogue: the catalogue learned with (built-ins, plugins,
        the class folders). clearances: :func:`~.keepout.demonstrated_clearances`.

    Returns ``{class: {"geometry", "safety_margin_m", "collision_check", "from": {key: "origin (source)" or
    "default"}, "carried": bool, "keepout_m", "closest_m", "closest_demo", "part"}}`` (``carried``: the
    model's class file holds them; else they are inherited whenever the model is read).
    """
    out = {}
    for c in classes:
        entry = catalogue.entries.get(c)
        keys = ("geometry", "safety_margin", "collision_check")
        origin = {k: entry.provenance.get(k, "default") if entry is not None else "default" for k in keys}
        info: dict = {"from": origin,
                      "carried": any(_where(v)[0] == "supplied" for v in origin.values()),
                      "safety_margin_m": float(entry.spec.safety_margin) if entry is not None else 0.0,
                      "collision_check": bool(entry.spec.collision_check) if entry is not None else True}
        seen = clearances.get(c)
        if seen is not None:
            info.update(geometry=seen.geometry, keepout_m=round(seen.keepout, 6),
                        closest_m=round(seen.centre_distance, 6), closest_demo=seen.demo, part=seen.part)
        out[c] = info
    return out


def origin_lines(origins: dict[str, dict]) -> list[str]:
    """One line per class: what it inherited and from where, its keep-out, the demonstrations' closest approach."""
    lines = []
    for c, info in origins.items():
        sources = {_where(v) for v in info["from"].values()}
        margin = f"safety margin {1000 * info['safety_margin_m']:.1f} mm"
        what = f"geometry {info.get('geometry', '?')}, {margin}"
        if not info["collision_check"]:
            what += ", left out of the collision check"
        if sources == {("default", "")}:
            where = "no class of this name: the defaults (only the tool's radius keeps it away)"
        else:
            named = sorted({provenance_text(f"{o} ({s})") for o, s in sources if o != "default"})
            how = "copied into the model's class file" if info["carried"] else "inherited whenever the model is read"
            where = f"from {', '.join(named)} ({how})"
        line = f"  {c}: {what}: {where}"
        if "keepout_m" in info:
            line += (f"; keep-out {1000 * info['keepout_m']:.1f} mm from its centre, the demonstrations "
                     f"come to {1000 * info['closest_m']:.1f} mm ({info['closest_demo']}"
                     f"{', the shaft' if info['part'] == 'shaft' else ''})")
            if info["collision_check"] and info["closest_m"] - info["keepout_m"] < CLOSE:
                line += ": close to it, a run may stop there"
        lines.append(line)
    return lines
