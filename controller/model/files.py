"""The model directory ``wary learn`` writes and ``wary plan``/``wary run`` read.

::

    MODEL_DIR/skill.yaml                 nominal skill, shared weights, limits, controller settings
    MODEL_DIR/obstacle_classes/<c>.yaml  one learned class per obstacle class seen in the demos

The whole directory is replaced in one atomic step (:func:`wary.controller.base.atomic.atomic_write_tree`:
the new model is written and fsynced in a hidden sibling directory, then exchanged with the old one),
so a crash or ``kill -9`` during ``wary learn`` leaves the old model or the new one, never a mix of
an old ``skill.yaml`` with new class files. Classes an older model learned or copied are dropped;
files of ``obstacle_classes/`` that ``wary learn`` did not write (hand-written classes, meshes) are
kept; the files a model carries from its demonstrations' own class folder (``Model.class_files``)
are written beside its learned classes. A directory holding anything else is refused rather than
replaced.
A learned class uses the paper's feature ``x - O`` (``feature: centre``), the feature it was
learned with, and gives its covariance in the path frame (``frame: path``,
:mod:`wary.controller.problem.path_frame`); it inherits geometry and safety margin from a
built-in class of the same name, so the collision check still sees the object's shape. A class
learned from a class definition the learner was given (a task's own class, ``Model.class_keys``)
carries that definition's keys of :data:`CARRIED_KEYS` in its file instead.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator
from wary.controller.base.atomic import atomic_write_tree
from wary.controller.base.errors import InputError
from wary.controller.base.validation import load_model
from wary.controller.model import defaults
from wary.controller.model.types import ClassParams, ControllerSettings, Model
from wary.controller.problem.limits import Limits
from wary.controller.skill import skill_from_dict
from wary.obstacle_classes.schema import load_definition

FORMAT = "wary-model/1"


def file_stem_problem(name: str) -> str | None:
    """Why a class name cannot name its file ``obstacle_classes/<name>.yaml``, or None if it can."""
    if not name or len(name) > 200 or name.startswith(".") or any(c in name for c in "/\\\x00"):
        return (f"{name!r} cannot name a file obstacle_classes/<name>.yaml "
                "(1-200 characters, no '/', '\\' or NUL, not starting with '.')")
    return None


class ControllerFile(BaseModel):
    """MPC settings: step (s), horizon (steps), iteration cap and tolerance."""

    model_config = ConfigDict(extra="forbid")
    dt: float = Field(defaults.DT, gt=0)
    horizon: int = Field(defaults.HORIZON, ge=2)
    max_iter: int = Field(defaults.MAX_ITER, ge=1)
    tol: float = Field(defaults.TOL, gt=0)


class WeightsFile(BaseModel):
    """Shared weights: Q (d, d) position tracking, 1/m^2; qv velocity tracking; ra effort."""

    model_config = ConfigDict(extra="forbid")
    Q: list[list[float]]
    qv: float = Field(gt=0)
    ra: float = Field(gt=0)


class LimitsFile(BaseModel):
    """Hard limits per axis: acceleration (m/s^2), velocity (m/s), workspace box (m)."""

    model_config = ConfigDict(extra="forbid")
    acc: list[float]
    vel: list[float]
    lower: list[float]
    upper: list[float]


class SkillFile(BaseModel):
    """``skill.yaml``."""

    model_config = ConfigDict(extra="forbid")
    format: Literal["wary-model/1"]
    dim: Literal[2, 3]
    frame: str | None = None
    duration: float = Field(gt=0)
    skill: dict[str, Any]
    controller: ControllerFile
    weights: WeightsFile
    limits: LimitsFile
    classes: list[str] = Field(default_factory=list)
    default_class: str | None = None
    training: dict[str, Any] = Field(default_factory=dict)

    @field_validator("classes")
    @classmethod
    def _file_stems(cls, names: list[str]) -> list[str]:
        for i, name in enumerate(names):
            problem = file_stem_problem(name)
            if problem:
                raise ValueError(f"classes[{i}]: {problem}")
        return names

    @model_validator(mode="after")
    def _shapes(self) -> SkillFile:
        d = self.dim
        if len(self.weights.Q) != d or any(len(r) != d for r in self.weights.Q):
            raise ValueError(f"weights.Q: expected a {d}x{d} matrix")
        for name in ("acc", "vel", "lower", "upper"):
            if len(getattr(self.limits, name)) != d:
                raise ValueError(f"limits.{name}: expected {d} values")
        return self


#: The keys of a class definition besides its reward that a learned class file may carry
#: (``Model.class_keys``), in the order they are written.
CARRIED_KEYS = ("geometry", "safety_margin", "collision_check", "catch", "instrument")


def class_document(name: str, params: ClassParams, standoff: float = 0.0, feature: str = "centre",
                   carried: dict | None = None) -> dict:
    """The YAML document of one learned class: a Gaussian term on the ``centre`` (or ``push``) feature,
    centred ``standoff`` m behind the object; ``carried``: its keys of :data:`CARRIED_KEYS` (YAML values)."""
    doc = {
        "name": name,
        "plugin": "gaussian",
        "parameters": {
            "weight": float(params.weight),
            "covariance": [[float(v) for v in row] for row in params.covariance],
            "frame": "path",
        },
        "feature": feature,
    }
    if standoff > 0:
        doc["standoff"] = float(standoff)
    doc.update({k: carried[k] for k in CARRIED_KEYS if k in (carried or {})})
    return doc


LEARNED_HEADER = "# learned by wary learn\n"
#: The first line of a class file ``wary learn`` copied from the demonstrations' class folder
#: (``Model.class_files``); like a learned one, it is replaced by the next ``wary learn``.
COPIED_HEADER = "# copied by wary learn"


def check_model_target(directory: str | Path) -> Path:
    """Raise unless ``directory`` is absent, empty or a model directory, so that replacing it loses nothing.

    A model directory holds ``skill.yaml`` and ``obstacle_classes/``, whose plain files (learned
    classes, hand-written classes, their mesh files) are all it may contain.
    """
    directory = Path(directory)
    if not directory.exists():
        return directory
    if not directory.is_dir():
        raise InputError("expected a model directory, found a file", file=directory, field="-o")
    foreign = []
    for entry in sorted(directory.iterdir()):
        if entry.name == "skill.yaml" and entry.is_file() and not entry.is_symlink():
            continue
        if entry.name == "obstacle_classes" and entry.is_dir() and not entry.is_symlink():
            foreign += [c for c in sorted(entry.iterdir()) if c.is_symlink() or not c.is_file()]
            continue
        foreign.append(entry)
    if foreign:
        names = ", ".join(str(p.relative_to(directory)) for p in foreign[:5])
        raise InputError(
            f"holds files that are not part of a wary model ({names}{', ...' if len(foreign) > 5 else ''}); "
            "writing the model replaces the directory: choose another output directory or move them",
            file=directory,
            field="-o",
        )
    return directory


def kept_files(directory: str | Path) -> dict[str, bytes]:
    """The files of ``directory/obstacle_classes`` that ``wary learn`` did not write (hand-written
    classes, meshes), by relative path: a new model keeps them; older learned classes it drops."""
    folder = Path(directory) / "obstacle_classes"
    out: dict[str, bytes] = {}
    if not folder.is_dir():
        return out
    for entry in sorted(folder.iterdir()):
        if entry.is_file() and not entry.is_symlink():
            data = entry.read_bytes()
            written = data.startswith(LEARNED_HEADER.encode()) or data.startswith(COPIED_HEADER.encode())
            if not (entry.suffix == ".yaml" and written):
                out[f"obstacle_classes/{entry.name}"] = data
    return out


def write_model(directory: str | Path, model: Model) -> Path:
    """Write ``model`` to ``directory`` atomically (see the module docstring); returns ``skill.yaml``'s path."""
    directory = check_model_target(directory)
    for name in model.classes:
        if file_stem_problem(name):
            raise InputError(f"class {file_stem_problem(name)}", file=directory, field="classes")
    files: dict[str, bytes] = kept_files(directory)
    files.update({f"obstacle_classes/{name}": data for name, data in sorted((model.class_files or {}).items())})
    for name, params in sorted(model.classes.items()):
        standoff = (model.standoffs or {}).get(name, 0.0)
        feature = (model.features or {}).get(name, "centre")
        doc = class_document(name, params, standoff, feature, (model.class_keys or {}).get(name))
        text = LEARNED_HEADER + yaml.safe_dump(doc, sort_keys=False)
        files[f"obstacle_classes/{name}.yaml"] = text.encode("utf-8")
    s = model.settings
    doc = {
        "format": FORMAT,
        "dim": model.dim,
        "frame": model.frame,
        "duration": float(model.duration),
        "skill": model.skill.to_dict(),
        "controller": {"dt": s.dt, "horizon": s.horizon, "max_iter": s.max_iter, "tol": s.tol},
        "weights": {"Q": np.diag(model.q).tolist(), "qv": s.qv, "ra": s.ra},
        "limits": {k: getattr(s.limits, k).tolist() for k in ("acc", "vel", "lower", "upper")},
        "classes": sorted(model.classes),
        "default_class": model.default_class,
        "training": model.training or {},
    }
    files["skill.yaml"] = yaml.safe_dump(doc, sort_keys=False).encode("utf-8")
    try:
        return atomic_write_tree(directory, files) / "skill.yaml"
    except OSError as exc:  # permissions, a full disk, ...: the old model (if any) is untouched
        raise InputError(f"cannot write the model ({exc.strerror or exc})", file=directory, field="-o") from None


def read_model(directory: str | Path) -> Model:
    """Read a model directory; errors name the file and the field."""
    directory = Path(directory)
    path = directory / "skill.yaml"
    if not directory.is_dir():
        raise InputError("model directory not found", file=directory)
    spec = load_model(SkillFile, path)
    try:
        skill = skill_from_dict(spec.skill)
    except (ValueError, KeyError, TypeError, ArithmeticError) as exc:
        raise InputError(f"invalid skill: {exc}", file=path, field="skill") from None
    d = spec.dim
    Q = np.array(spec.weights.Q, float)
    if not np.allclose(Q, np.diag(np.diag(Q))) or np.any(np.diag(Q) <= 0):
        raise InputError("expected a diagonal matrix with positive entries", file=path, field="weights.Q")
    try:
        limits = Limits(*(np.array(getattr(spec.limits, k), float) for k in ("acc", "vel", "lower", "upper")))
    except ValueError as exc:
        raise InputError(str(exc), file=path, field="limits") from None
    c = spec.controller
    settings = ControllerSettings(c.horizon, c.dt, c.max_iter, c.tol, limits, spec.weights.qv, spec.weights.ra)
    classes = {}
    standoffs = {}
    features = {}
    carried = {}
    for name in spec.classes:
        cpath = directory / "obstacle_classes" / f"{name}.yaml"
        if not cpath.is_file():
            raise InputError(f"class {name!r} is listed but {cpath} is missing", file=path, field="classes")
        definition = load_definition(cpath)
        params = definition.params
        cov = np.array(params.covariance, float)
        if cov.shape != (d, d):
            raise InputError(f"expected a {d}x{d} covariance for this {d}-D model", file=cpath,
                             field="parameters.covariance")
        classes[name] = ClassParams(float(params.weight), cov)
        if definition.spec.standoff > 0:
            standoffs[name] = float(definition.spec.standoff)
        if definition.spec.feature != "centre":
            features[name] = definition.spec.feature
        own = set(CARRIED_KEYS) & definition.spec.model_fields_set
        if own:
            dumped = definition.spec.model_dump(mode="json", include=own)
            carried[name] = {k: dumped[k] for k in CARRIED_KEYS if k in dumped}
    return Model(skill, d, spec.duration, settings, np.diag(Q).copy(), classes, spec.default_class, spec.frame,
                 spec.training, standoffs, features, carried or None)
