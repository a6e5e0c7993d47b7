"""Demonstrations: a YAML file (scene, frame) with a CSV trajectory beside it, validated on load."""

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


class DemonstrationFile(BaseModel):
    """The YAML half of a demonstration (see docs/formats.md, "Demonstrations")."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    trajectory: str = Field(min_length=1)
    frame: str | None = None
    obstacles: tuple[ObstacleSpec, ...] = ()


@dataclass(frozen=True)
class Demonstration:
    """One demonstration: times ``t`` (n,) in s, positions ``x`` (n, d) in m, and its obstacles."""

    name: str
    t: np.ndarray
    x: np.ndarray
    obstacles: tuple[ObstacleSpec, ...] = ()
    frame: str | None = None
    source: Path | None = field(default=None, compare=False)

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


def read_trajectory_csv(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Read a ``t,x,y[,z]`` CSV into times (n,) and positions (n, d); errors name the line."""
    text = read_text(path, "trajectory CSV")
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
    for i, ob in enumerate(spec.obstacles):
        if ob.dim != x.shape[1]:
            raise InputError(
                f"expected {x.shape[1]} coordinates like the trajectory, got {ob.dim}",
                file=path,
                field=f"obstacles[{i}].position",
            )
    return Demonstration(path.stem, t, x, spec.obstacles, spec.frame, path)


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
) -> Path:
    """Write ``name.yaml`` and ``name.csv`` atomically (CSV first, so the YAML never names a missing file).

    Parameters
    ----------
    t: (n,) strictly increasing times, s.
    x: (n, d) positions, m, d in {2, 3}.
    """
    directory = Path(directory)
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    dim = x.shape[1]
    lines = [",".join(HEADERS[dim])]
    for row in np.column_stack([t, x]):
        lines.append(",".join([f"{row[0]:.6f}", *(f"{v:.7f}" for v in row[1:])]))
    atomic_write_text(directory / f"{name}.csv", "\n".join(lines) + "\n")
    doc: dict = {"trajectory": f"{name}.csv"}
    if frame:
        doc["frame"] = frame
    doc["obstacles"] = [o.as_yaml() for o in obstacles]
    atomic_write_text(directory / f"{name}.yaml", yaml.safe_dump(doc, sort_keys=False))
    return directory / f"{name}.yaml"
