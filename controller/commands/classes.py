"""``wary classes [--model DIR]``: list the obstacle classes, where each comes from, and their parameters."""

from __future__ import annotations

import argparse
import json

from wary.controller.commands import options


def add_parser(sub) -> None:
    """Register ``wary classes``."""
    p = options.add_command(sub, "classes", run, "list obstacle classes and plugins", """
        List the obstacle classes the controller knows (built-in, from plugins, from a model), where each comes
        from, its parameters, and the default class used for unknown labels.
        """)
    p.add_argument("--model", metavar="DIR", help="a model directory written by `wary learn`")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")


def describe(catalogue, registry) -> dict:
    """The catalogue as plain data: classes, plugins and the default class."""
    classes = []
    for name in catalogue.names():
        e = catalogue[name]
        g = e.spec.geometry
        classes.append({
            "name": name,
            "origin": e.origin,
            "source": e.source,
            "overrides": e.overrides,
            "plugin": e.spec.plugin,
            "parameters": None if e.params is None else e.params.model_dump(),
            "learned": e.spec.learned,
            "geometry": None if g is None else g.model_dump(),
            "safety_margin": e.spec.safety_margin,
            "feature": e.spec.feature,
            "standoff": e.spec.standoff,
            "catch": e.spec.catch,
            "collision_check": e.spec.collision_check,
            "reach": e.reach,
        })
    plugins = [{"name": n, "origin": registry.origin(n)} for n in registry.names()]
    return {
        "classes": classes,
        "plugins": plugins,
        "default_class": catalogue.default_name,
        "default_reason": catalogue.default_reason,
    }


def _geometry(g: dict | None) -> str:
    if g is None:
        return "point"
    return g["type"] + "(" + ", ".join(f"{k}={v}" for k, v in g.items() if k != "type") + ")"


def run(args: argparse.Namespace) -> int:
    from wary.obstacle_classes.catalogue import load_catalogue
    from wary.obstacle_classes.registry import REGISTRY

    info = describe(load_catalogue(args.model, registry=REGISTRY), REGISTRY)
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    for c in info["classes"]:
        mark = "  (default for unknown labels)" if c["name"] == info["default_class"] else ""
        print(f"{c['name']}{mark}")
        print(f"  from      {c['origin']}: {c['source']}")
        if c["overrides"]:
            print(f"  overrides {c['overrides']}")
        params = json.dumps(c["parameters"])
        print(f"  plugin    {c['plugin']} {params}")
        extra = "".join([f", standoff {c['standoff']} m" if c["standoff"] else "",
                         f", catch {c['catch']} m" if c["catch"] else "",
                         "" if c["collision_check"] else ", not in the collision check"])
        print(f"  geometry  {_geometry(c['geometry'])}, safety margin {c['safety_margin']} m, feature {c['feature']}"
              + extra)
    print(f"default class: {info['default_class']} ({info['default_reason']})")
    print("plugins: " + ", ".join(f"{p['name']} [{p['origin']}]" for p in info["plugins"]))
    return 0
