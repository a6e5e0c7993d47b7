"""A learned model cached per set of demonstrations, so that ``wary demo`` learns only once.

The cache key is the SHA-256 of every demonstration file in the folder and every file of its own
class folder ``obstacle_classes/`` (names and bytes, sorted),
the wary version and the arrival fade the closed loop is learned with
(:data:`wary.controller.problem.arrival.FADE_TIME`): editing a demonstration, upgrading wary or
changing a class of the folder or how the loop arrives learns again. Models live in
``<cache root>/models/<key>/`` (the cache root is platformdirs' user cache dir for "wary",
e.g. ``~/.cache/wary``, unless given). A model is learned into a temporary folder beside its
final place and renamed into it, so a crash never leaves a half-written cached model, and two
processes racing keep the first complete one.
"""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path

from wary.controller.base.errors import InputError

log = logging.getLogger("wary.demo")

SUFFIXES = (".yaml", ".yml", ".csv")


def default_cache_root() -> Path:
    """platformdirs' user cache directory for wary."""
    from platformdirs import user_cache_dir

    return Path(user_cache_dir("wary"))


def demos_key(demo_dir: str | Path) -> str:
    """Hex key (first 16 hex digits of SHA-256) of a demonstration folder's files (with its own class folder's),
    the version, the arrival fade."""
    from wary.controller.learning.class_folder import demo_class_folder
    from wary.controller.problem.arrival import FADE_TIME

    from wary import __version__

    folder = Path(demo_dir)
    files = sorted(p for p in folder.iterdir() if p.is_file() and p.suffix in SUFFIXES) if folder.is_dir() else []
    if not files:
        raise InputError("no demonstration files (*.yaml, *.csv) found", file=folder)
    classes = demo_class_folder(folder)
    if classes is not None:  # the demonstrations' own classes and the meshes they name
        files += sorted(p for p in classes.iterdir() if p.is_file())
    h = hashlib.sha256(f"wary {__version__}\narrival fade {FADE_TIME!r} s\n".encode())
    for p in files:
        h.update(p.relative_to(folder).as_posix().encode() + b"\0" + p.read_bytes() + b"\0")
    return h.hexdigest()[:16]


def cached_model(demo_dir: str | Path, cache_root: str | Path | None = None,
                 on_stage: Callable[[str], None] | None = None, key: str | None = None,
                 class_dirs: Sequence[str | Path] = (), options=None) -> tuple[Path, bool]:
    """The model learned from ``demo_dir``, learning it on a cache miss; returns (model dir, was cached).

    key: the cache entry's name under ``<cache root>/models/`` (default :func:`demos_key`; a caller
    passing ``class_dirs`` keys it on them too).
    class_dirs: class folders to learn with (:func:`wary.controller.learning.pipeline.learn`).
    options: the :class:`~wary.controller.learning.options.LearnOptions` to learn with (default its
        defaults); a caller passing options that differ from the defaults keys the entry on them.
    """
    from wary.controller.formats.demonstrations import load_demo_dir
    from wary.controller.learning.pipeline import learn
    from wary.controller.model.files import write_model

    root = Path(cache_root) if cache_root is not None else default_cache_root()
    final = root / "models" / (key or demos_key(demo_dir))
    if (final / "skill.yaml").is_file():
        return final, True
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.parent / f".{final.name}.{os.getpid()}.tmp"
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        model = learn(load_demo_dir(demo_dir), options, on_stage=on_stage, class_dirs=class_dirs)
        write_model(tmp, model)
        try:
            tmp.rename(final)
        except OSError:
            if not (final / "skill.yaml").is_file():
                raise
            log.info("another process cached %s first", final)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return final, False
