"""Error types that name what was wrong and where: a file, a field, a line or a key."""

from __future__ import annotations

from pathlib import Path


class WaryError(Exception):
    """Base class of every error the project raises on purpose."""


class InputError(WaryError, ValueError):
    """Bad user input: names the file (if any), the field or line, and what was expected.

    Parameters
    ----------
    message: what is wrong and what was expected.
    file: the file the input came from, if any.
    field: dotted field name (``obstacles[1].position``) or ``line 7``.
    """

    def __init__(self, message: str, *, file: str | Path | None = None, field: str | None = None):
        self.file = None if file is None else str(file)
        self.field = field
        self.reason = message
        where = []
        if self.file is not None:
            where.append(self.file)
        if field:
            where.append(field)
        prefix = ": ".join(where)
        super().__init__(f"{prefix}: {message}" if prefix else message)


class ArrayCheckError(WaryError, ValueError):
    """An array argument of the wrong shape, dtype or values (raised by ``check_*`` helpers)."""
