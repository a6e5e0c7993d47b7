"""The sweep's model, learned once per set of demonstrations and class definitions, then cached.

Learned with the task's own classes (:mod:`.classes`: the crumb's learned term is fitted with its
``standoff`` and ``feature``, and the model's class files carry the crumb's and the vase's geometry,
margins, collision check and catch), and keyed like ``wary demo``'s cache
(:mod:`wary.controller.learning.cache`) but also on those class files, so that editing them learns
again. Models live in ``<cache root>/models/sweep-<key>/``; learning writes a temporary folder
beside it and renames it, so a crash never leaves half a model and two processes racing keep the
first complete one.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path

from wary.controller.tasks.sweep.classes import CLASS_DIR

# Part of the key: a model cached before the task's classes were written into its class files
# (they then came from the built-in catalogue) must not be reused.
KEY_SALT = b"sweep model: task classes carried in the model\0"

#: The nominal skill ``wary sweep`` learns by default (``--skill``): DS-GMR, as the paper proposes, and it
#: measured at least as well as the DMP (README, "The sweeping task": ``bench/sweep_offline.py``).
DEFAULT_SKILL = "dsgmr"


def sweep_model_key(demo_dir: str | Path, skill: str = DEFAULT_SKILL) -> str:
    """Hex key (16 digits) of the demonstrations, the wary version, the demonstrated classes' task files and the
    nominal skill's kind."""
    from wary.controller.formats.demonstrations import load_demo_dir
    from wary.controller.learning.cache import demos_key

    h = hashlib.sha256(demos_key(demo_dir).encode())
    h.update(KEY_SALT)
    if skill != "dmp":  # the DMP's models keep the keys they were cached under
        h.update(b"skill " + skill.encode() + b"\0")
    classes = sorted({o.class_name for d in load_demo_dir(demo_dir) for o in d.obstacles})
    for c in classes:
        f = CLASS_DIR / f"{c}.yaml"
        h.update(c.encode() + b"\0" + (f.read_bytes() if f.is_file() else b"") + b"\0")
    return h.hexdigest()[:16]


def sweep_model(demo_dir: str | Path, cache_root: str | Path | None = None,
                on_stage: Callable[[str], None] | None = None, skill: str = DEFAULT_SKILL) -> tuple[Path, bool]:
    """The model learned from ``demo_dir`` (default options but the nominal ``skill``: ``dmp`` or ``dsgmr``; the
    task's classes), learning it on a cache miss; (dir, was cached)."""
    from wary.controller.learning.cache import cached_model
    from wary.controller.learning.options import LearnOptions

    return cached_model(demo_dir, cache_root, on_stage, key=f"sweep-{sweep_model_key(demo_dir, skill)}",
                        class_dirs=(CLASS_DIR,), options=LearnOptions(skill=skill))
