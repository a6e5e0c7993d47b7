"""Reading YAML files into pydantic models, with errors that name the file and the field."""

from __future__ import annotations

from pathlib import Path
from typing import TypeVar

import yaml
from pydantic import BaseModel, ValidationError
from wary.controller.base.errors import InputError

M = TypeVar("M", bound=BaseModel)


def field_path(loc: tuple) -> str:
    """Format a pydantic error location, e.g. ``('obstacles', 1, 'position')`` -> ``obstacles[1].position``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(top level)"


def resolve_relative(
    base_dir: str | Path, name: str, *, file: str | Path | None = None, field: str | None = None
) -> Path:
    """``base_dir / name`` made absolute; an unusable path (NUL byte, too long, a symlink loop) is an
    :class:`InputError` naming the file and the field it came from."""
    try:
        return (Path(base_dir) / name).resolve()
    except (OSError, ValueError, RuntimeError) as exc:
        raise InputError(f"unusable path {name!r} ({exc})", file=file, field=field) from None


def is_file(path: str | Path, *, file: str | Path | None = None, field: str | None = None) -> bool:
    """``Path.is_file()``, except that an unusable path is an :class:`InputError` naming the field."""
    try:
        return Path(path).is_file()
    except (OSError, ValueError) as exc:
        raise InputError(f"unusable path {str(path)!r} ({exc})", file=file, field=field) from None


def read_text(path: str | Path, what: str = "file") -> str:
    """A UTF-8 text file's contents; a missing or unreadable file is an :class:`InputError` naming it.

    Parameters
    ----------
    what: how the message calls the file ("file", "trajectory CSV", ...).
    """
    try:
        return Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(f"{what} not found", file=path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read {what} ({exc})", file=path) from None


def read_yaml_mapping(path: str | Path) -> dict:
    """Load a YAML file whose top level must be a mapping; errors name the file and the line."""
    path = Path(path)
    text = read_text(path)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        problem = getattr(exc, "problem", None) or str(exc)
        raise InputError(f"invalid YAML: {problem}", file=path, field=where) from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise InputError(f"expected a mapping at the top level, got {type(data).__name__}", file=path)
    return data


def validate_model(model: type[M], data: object, *, file: str | Path | None = None, prefix: str = "") -> M:
    """Validate ``data`` against ``model``; the first error becomes an :class:`InputError`.

    Parameters
    ----------
    prefix: prepended to the field path, for models nested inside a larger document.
    """
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = field_path(tuple(err["loc"]))
        if prefix:
            loc = prefix if loc == "(top level)" else f"{prefix}.{loc}"
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        elif err["type"] == "missing":
            msg = "required key is missing"
        raise InputError(msg, file=file, field=loc) from None


def load_model(model: type[M], path: str | Path) -> M:
    """Read a YAML file and validate it against ``model``."""
    return validate_model(model, read_yaml_mapping(path), file=path)
