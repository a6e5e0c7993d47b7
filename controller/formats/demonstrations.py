"""Demonstrations: a YAML file (scene, frame) with a CSV trajectory beside it, validated on load.

An obstacle of a demonstration may carry its recorded **motion** (``obstacles[i].motion``: a CSV of
``t,x,y[,z]`` beside the YAML, times on the trajectory's clock): an object the person moved during
the demonstration, such as a crumb the brush pushed. :class:`ObstacleMotion` holds it, and
:meth:`ObstacleMotion.at` says where the object was at any time: at ``position`` before its first
sample, then at each sample from its time on until the next (what a controller that receives the
positions as detections sees).
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field
from wary.controller.base.atomic import atomic_write_text
from wary.controller.base.errors import InputError
from wary.controller.base.validation import is_file, read_text, read_yaml_mapping, resolve_relative, validate_model
from wary.controller.formats.scene import ObstacleSpec

HEADERS = {2: ["t", "x", "y"], 3: ["t", "x", "y", "z"]}


class DemoObstacleSpec(ObstacleSpec):
    """An obstacle of a demonstration: a scene's obstacle (``position`` is where it stood when the
    demonstration began) and optionally ``motion``, its recorded positions over time (a CSV path,
    relative to the YAML file)."""

    motion: str | None = Field(default=None, min_length=1)

    def as_yaml(self) -> dict:
        out = super().as_yaml()
        if self.motion is not None:
            out["motion"] = self.motion
        return out


@dataclass(frozen=True)
class ObstacleMotion:
    """An obstacle's recorded motion: times ``t`` (m,) s on the demonstration's clock, positions ``x`` (m, d) m."""

    t: np.ndarray
    x: np.ndarray

    def at(self, times: np.ndarray, before: np.ndarray) -> np.ndarray:
        """Positions (n, d) m at ``times`` (n,) s: ``before`` (d,) until the first sample, then each sample
        from its time on (a zero-order hold, as a controller holds each detection until the next)."""
        times = np.asarray(times, float)
        i = np.searchsorted(self.t, times + 1e-9, side="right") - 1
        out = self.x[np.clip(i, 0, len(self.t) - 1)].copy()
        out[i < 0] = np.asarray(before, float)
        return out


class DemonstrationFile(BaseModel):
    """The YAML half of a demonstration (see docs/formats.md, "Demonstrations")."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    trajectory: str = Field(min_length=1)
    frame: str | None = None
    obstacles: tuple[DemoObstacleSpec, ...] = ()


@dataclass(frozen=True)
class Demonstration:
    """One demonstration: times ``t`` (n,) in s, positions ``x`` (n, d) in m, and its obstacles.

    ``motions``: per obstacle (same order), its recorded :class:`ObstacleMotion` or None (it stood
    still); empty when no obstacle moved.
    """

    name: str
    t: np.ndarray
    x: np.ndarray
    obstacles: tuple[ObstacleSpec, ...] = ()
    frame: str | None = None
    source: Path | None = field(default=None, compare=False)
    motions: tuple[ObstacleMotion | None, ...] = ()

    def motion(self, index: int) -> ObstacleMotion | None:
        """Obstacle ``index``'s recorded motion, or None if it stood still."""
        return self.motions[index] if index < len(self.motions) else None

    @property
    def dim(self) -> int:
        return int(self.x.shape[1])

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def is_nominal(self) -> bool:
        """True for an obstacle-free demonstration, which teaches the nominal skill."""
        return len(self.obstacles) == 0

    @property
    def classes(self) -> set[str]:
        return {o.class_name for o in self.obstacles}


def read_trajectory_csv(path: Path, what: str = "trajectory CSV") -> tuple[np.ndarray, np.ndarray]:
    """Read a ``t,x,y[,z]`` CSV into times (n,) and positions (n, d); errors name the line."""
    text = read_text(path, what)
    reader = csv.reader(io.StringIO(text))
    try:
        rows = list(reader)
    except csv.Error as exc:  # a NUL byte, a field beyond csv's size limit, ...
        raise InputError(f"malformed CSV ({exc})", file=path, field=f"line {reader.line_num}") from None
    if not rows:
        raise InputError("empty file, expected a header t,x,y or t,x,y,z", file=path, field="line 1")
    header = [h.strip() for h in rows[0]]
    dim = next((d for d, h in HEADERS.items() if h == header), None)
    if dim is None:
        raise InputError(
            f"expected header t,x,y or t,x,y,z, got {','.join(header)}", file=path, field="line 1"
        )
    values = []
    for lineno, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != dim + 1:
            raise InputError(f"expected {dim + 1} columns, got {len(row)}", file=path, field=f"line {lineno}")
        try:
            vals = [float(c) for c in row]
        except ValueError:
            raise InputError(f"expected numbers, got {','.join(row)}", file=path, field=f"line {lineno}") from None
        if not all(math.isfinite(v) for v in vals):
            raise InputError("NaN or infinite value", file=path, field=f"line {lineno}")
        if values and vals[0] <= values[-1][1][0]:
            raise InputError(
                f"time must increase: {vals[0]} after {values[-1][1][0]}", file=path, field=f"line {lineno}"
            )
        values.append((lineno, vals))
    if len(values) < 2:
        raise InputError(f"expected at least 2 samples, got {len(values)}", file=path)
    arr = np.array([v for _, v in values], dtype=float)
    return arr[:, 0].copy(), arr[:, 1:].copy()


def load_demonstration(path: str | Path) -> Demonstration:
    """Load one demonstration YAML and the CSV it names; every error names the file and field."""
    path = Path(path)
    spec = validate_model(DemonstrationFile, read_yaml_mapping(path), file=path)
    csv_path = resolve_relative(path.parent, spec.trajectory, file=path, field="trajectory")
    if not is_file(csv_path, file=path, field="trajectory"):
        raise InputError(f"trajectory CSV not found: {csv_path}", file=path, field="trajectory")
    t, x = read_trajectory_csv(csv_path)
    motions: list[ObstacleMotion | None] = []
    for i, ob in enumerate(spec.obstacles):
        if ob.dim != x.shape[1]:
            raise InputError(
                f"expected {x.shape[1]} coordinates like the trajectory, got {ob.dim}",
                file=path,
                field=f"obstacles[{i}].position",
            )
        motions.append(None if ob.motion is None else _read_motion(path, i, ob.motion, x.shape[1]))
    return Demonstration(path.stem, t, x, spec.obstacles, spec.frame, path,
                         tuple(motions) if any(m is not None for m in motions) else ())


def _read_motion(path: Path, index: int, name: str, dim: int) -> ObstacleMotion:
    field_name = f"obstacles[{index}].motion"
    csv_path = resolve_relative(path.parent, name, file=path, field=field_name)
    if not is_file(csv_path, file=path, field=field_name):
        raise InputError(f"motion CSV not found: {csv_path}", file=path, field=field_name)
    t, x = read_trajectory_csv(csv_path, "motion CSV")
    if x.shape[1] != dim:
        raise InputError(f"expected {dim} coordinates like the trajectory, got {x.shape[1]}", file=csv_path,
                         field="line 1")
    return ObstacleMotion(t, x)


def _csv_text(t: np.ndarray, x: np.ndarray) -> str:
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    lines = [",".join(HEADERS[x.shape[1]])]
    for row in np.column_stack([t, x]):
        lines.append(",".join([f"{row[0]:.6f}", *(f"{v:.7f}" for v in row[1:])]))
    return "\n".join(lines) + "\n"


def load_demo_dir(directory: str | Path) -> list[Demonstration]:
    """Load every ``*.yaml`` demonstration in ``directory`` (sorted by name); all share one dimension."""
    directory = Path(directory)
    if not directory.is_dir():
        raise InputError("demonstration directory not found", file=directory)
    demos = [load_demonstration(p) for p in sorted(directory.glob("*.yaml"))]
    if not demos:
        raise InputError("no *.yaml demonstrations found", file=directory)
    dim = demos[0].dim
    for d in demos[1:]:
        if d.dim != dim:
            raise InputError(
                f"trajectory is {d.dim}-D but {demos[0].name} is {dim}-D", file=d.source, field="trajectory"
            )
    return demos


def write_demonstration(
    directory: str | Path,
    name: str,
    t: np.ndarray,
    x: np.ndarray,
    obstacles: tuple[ObstacleSpec, ...] | list[ObstacleSpec] = (),
    frame: str | None = None,
    motions: tuple[ObstacleMotion | None, ...] | list[ObstacleMotion | None] = (),
) -> Path:
    """Write ``name.yaml`` and ``name.csv`` atomically (CSVs first, so the YAML never names a missing file).

    Parameters
    ----------
    t: (n,) strictly increasing times, s.
    x: (n, d) positions, m, d in {2, 3}.
    motions: per obstacle, its recorded motion (written as ``name_motion_<i>.csv``) or None.
    """
    directory = Path(directory)
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    atomic_write_text(directory / f"{name}.csv", _csv_text(t, x))
    entries = []
    for i, o in enumerate(obstacles):
        entry = o.as_yaml()
        entry.pop("motion", None)  # only the motions given here are written
        m = motions[i] if i < len(motions) else None
        if m is not None:
            entry["motion"] = f"{name}_motion_{i}.csv"
            atomic_write_text(directory / entry["motion"], _csv_text(m.t, m.x))
        entries.append(entry)
    doc: dict = {"trajectory": f"{name}.csv"}
    if frame:
        doc["frame"] = frame
    doc["obstacles"] = entries
    atomic_write_text(directory / f"{name}.yaml", yaml.safe_dump(doc, sort_keys=False))
    return directory / f"{name}.yaml"
