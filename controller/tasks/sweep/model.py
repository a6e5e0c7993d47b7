"""The sweep's model, learned once per set of demonstrations and class definitions, then cached.

Like ``wary demo``'s cache (:mod:`wary.controller.learning.cache`), keyed also on the built-in
class files of the demonstrated classes: the crumb's learned term is fitted with the built-in
crumb's ``standoff`` and ``feature``, so editing them must learn again. Models live in
``<cache root>/models/sweep-<key>/``; learning writes a temporary folder beside it and renames it,
so a crash never leaves half a model and two processes racing keep the first complete one.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path


def sweep_model_key(demo_dir: str | Path) -> str:
    """Hex key (16 digits) of the demonstrations, the wary version and the demonstrated classes' built-in files."""
    from importlib import resources

    from wary.controller.formats.demonstrations import load_demo_dir
    from wary.controller.learning.cache import demos_key

    h = hashlib.sha256(demos_key(demo_dir).encode())
    classes = sorted({o.class_name for d in load_demo_dir(demo_dir) for o in d.obstacles})
    builtin = resources.files("wary.obstacle_classes").joinpath("builtin")
    for c in classes:
        f = builtin.joinpath(f"{c}.yaml")
        h.update(c.encode() + b"\0" + (f.read_bytes() if f.is_file() else b"") + b"\0")
    return h.hexdigest()[:16]


def sweep_model(demo_dir: str | Path, cache_root: str | Path | None = None,
                on_stage: Callable[[str], None] | None = None) -> tuple[Path, bool]:
    """The model learned from ``demo_dir`` (default options), learning it on a cache miss; (dir, was cached)."""
    from wary.controller.learning.cache import cached_model

    return cached_model(demo_dir, cache_root, on_stage, key=f"sweep-{sweep_model_key(demo_dir)}")
