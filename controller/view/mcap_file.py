"""The view's MCAP log: written beside its name as ``FILE.partial``, renamed to ``FILE`` when the view exits.

* **Nothing is overwritten.** ``FILE`` or ``FILE.partial`` already there is an error that names
  ``--mcap`` (before anything else starts); the final rename is a hard link that fails rather
  than replace a ``FILE`` created meanwhile (the log then stays ``FILE.partial``, and the view says so).
* **Atomic on exit.** On a normal exit (Ctrl-C, SIGTERM, ``--duration``) the writer finishes the
  file (summary, indexes), it is fsynced, and only then does it appear under ``FILE``.
* **Readable after a crash.** Every ``flush_period`` (1 s) the current chunk is finished and handed
  to the operating system, so after ``kill -9`` ``FILE.partial`` holds every message up to the last
  flush: a streaming reader (``mcap.stream_reader.StreamReader``, Foxglove) reads them, and stops
  at the unfinished chunk behind them.

Chunks are zstd-compressed on the writing thread (no compression threads on a 2-core machine).
"""

from __future__ import annotations

import contextlib
import os
from pathlib import Path

from wary.controller.base.atomic import fsync_directory
from wary.controller.base.errors import InputError

FLUSH_PERIOD = 1.0  # s
CHUNK_SIZE = 256 * 1024  # bytes: a chunk also ends at every flush


def partial_path(path: str | Path) -> Path:
    """Where the log of ``path`` is written until the view exits."""
    p = Path(path)
    return p.with_name(p.name + ".partial")


class McapLog:
    """An MCAP file that records every channel of ``context``.

    Parameters
    ----------
    path: the final file name. context: the ``foxglove.Context`` whose channels are recorded.
    flush_period: s between two chunk flushes (what a crash may lose at most).
    """

    def __init__(self, path: str | Path, context, flush_period: float = FLUSH_PERIOD):
        import foxglove
        from foxglove.mcap import MCAPWriteOptions

        self.path = Path(path)
        self.partial = partial_path(self.path)
        self.flush_period = float(flush_period)
        if not self.path.parent.is_dir():
            raise InputError(f"the folder {self.path.parent} does not exist", file=self.path, field="--mcap")
        for p, what in ((self.path, "the file exists (wary view never overwrites a log)"),
                        (self.partial, "an unfinished log of an earlier run is there: rename or delete it")):
            if p.exists():
                raise InputError(what, file=p, field="--mcap")
        try:
            self._file = open(self.partial, "xb")  # closed in close() or discard()
        except OSError as exc:
            raise InputError(f"cannot create it ({exc.strerror})", file=self.partial, field="--mcap") from None
        options = MCAPWriteOptions(chunk_size=CHUNK_SIZE, compression_threads=0, profile="")
        self._writer = foxglove.open_mcap(self._file, context=context, writer_options=options)
        self._next_flush = 0.0
        self.final: Path | None = None

    def tick(self, now: float) -> None:
        """Flush the current chunk when ``flush_period`` passed since the last flush (``now``: s, monotonic)."""
        if now >= self._next_flush:
            self._next_flush = now + self.flush_period
            self._writer.flush()
            self._file.flush()

    def discard(self) -> None:
        """Close and delete the unfinished file (the view could not start: there is nothing to keep)."""
        if self.final is None:
            with contextlib.suppress(Exception):
                self._writer.close()
            self._file.close()
            with contextlib.suppress(FileNotFoundError):
                os.unlink(self.partial)
            self.final = self.partial

    def close(self) -> Path:
        """Finish the file, fsync it and give it its name; returns where the log is (``FILE``, or
        ``FILE.partial`` when ``FILE`` appeared meanwhile)."""
        if self.final is not None:
            return self.final
        try:
            self._writer.close()
        finally:
            self._file.flush()
            os.fsync(self._file.fileno())
            self._file.close()
        try:
            os.link(self.partial, self.path)
        except FileExistsError:
            self.final = self.partial
            return self.partial
        except OSError:  # a filesystem without hard links: rename, having looked first
            if self.path.exists():
                self.final = self.partial
                return self.partial
            os.rename(self.partial, self.path)
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.partial)
        fsync_directory(self.path.parent)
        self.final = self.path
        return self.path
