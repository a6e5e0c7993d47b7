"""Atomic file and directory writes: a crash, ``kill -9`` or Ctrl-C leaves the old content or the
new one, never half of it.

* :func:`atomic_write_bytes` writes one file through a temporary file in the same directory
  (``.<name>.<random>.tmp``), fsyncs it, renames it over the target and fsyncs the directory.
* :func:`atomic_write_tree` replaces a whole directory (a model: ``skill.yaml`` and its class files)
  in one step: the new tree is written and fsynced in a hidden sibling directory
  (``.<name>.tmp-<pid>-<random>``), then swapped with the old one by ``renameat2(RENAME_EXCHANGE)``
  (Linux >= 3.15; one atomic step), and the old tree, now in the sibling, is deleted. Where the
  exchange is not supported, the old directory is first renamed aside, leaving a moment in which
  the target is absent (never half-written).

A process killed part-way leaves a hidden temporary file or directory whose name ends in ``.tmp`` or
contains ``.tmp-``: nothing in ``wary`` reads those (demonstrations are ``*.yaml``, models are read by
their directory's name), and :func:`atomic_write_tree` deletes the ones of dead processes.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import os
import re
import shutil
import tempfile
from collections.abc import Mapping
from pathlib import Path

_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def default_file_mode() -> int:
    """``0o666`` less the process umask: the mode ``open()`` would give a new file."""
    return 0o666 & ~_umask()


def fsync_directory(path: str | Path) -> None:
    """fsync a directory so that the renames in it survive a power loss."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def atomic_write_bytes(path: str | Path, data: bytes, *, mode: int | None = None) -> Path:
    """Write ``data`` to ``path`` through a temporary file in the same directory, then rename.

    The temporary file is fsynced before the rename and the directory after it, so the new
    content survives a power loss once this returns. ``mode`` (default: ``0o666`` less the
    umask, as for a new file) is set before the rename, so a private file is never readable by
    others, not even briefly.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fchmod(fh.fileno(), default_file_mode() if mode is None else mode)
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    fsync_directory(path.parent)
    return path


def atomic_write_text(path: str | Path, text: str, *, mode: int | None = None) -> Path:
    """Write ``text`` (UTF-8) atomically; see :func:`atomic_write_bytes`."""
    return atomic_write_bytes(path, text.encode("utf-8"), mode=mode)


def _exchange(a: Path, b: Path) -> bool:
    """Atomically swap two paths (``renameat2(RENAME_EXCHANGE)``); False where unsupported."""
    try:
        fn = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    fn.argtypes = (ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint)
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, f"cannot exchange {a} and {b}: {os.strerror(err)}")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_temporaries(directory: str | Path) -> list[Path]:
    """Delete the temporary siblings of ``directory`` left by dead writers; returns what was deleted."""
    directory = Path(directory)
    pattern = re.compile(rf"^\.{re.escape(directory.name)}\.(?:tmp|old)-(\d+)-")
    removed = []
    if not directory.parent.is_dir():
        return removed
    for entry in directory.parent.iterdir():
        m = pattern.match(entry.name)
        if m and entry.is_dir() and not entry.is_symlink() and int(m.group(1)) != os.getpid():
            if not _alive(int(m.group(1))):
                shutil.rmtree(entry, ignore_errors=True)
                removed.append(entry)
    return removed


def _write_files(root: Path, files: Mapping[str, bytes], file_mode: int) -> None:
    dirs = {root}
    for rel, data in files.items():
        rel_path = Path(rel)
        if rel_path.is_absolute() or ".." in rel_path.parts:
            raise ValueError(f"{rel!r}: expected a relative path inside the tree")
        target = root / rel_path
        target.parent.mkdir(parents=True, exist_ok=True)
        dirs.add(target.parent)
        with open(target, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fchmod(fh.fileno(), file_mode)
            os.fsync(fh.fileno())
    for d in sorted(dirs, key=lambda p: len(p.parts), reverse=True):
        fsync_directory(d)


def atomic_write_tree(directory: str | Path, files: Mapping[str, bytes]) -> Path:
    """Replace ``directory`` by a tree holding exactly ``files`` (relative path -> bytes), atomically.

    Readers see the old tree or the new one, never a mix (see the module docstring). A symbolic
    link is followed: the directory it points to is replaced. Returns the directory's path.
    """
    directory = Path(directory)
    if directory.is_symlink():
        directory = directory.resolve()
    parent = directory.parent
    parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(directory)
    file_mode = default_file_mode()
    tmp = Path(tempfile.mkdtemp(prefix=f".{directory.name}.tmp-{os.getpid()}-", dir=parent))
    try:
        # mkdtemp makes a 0700 directory: give it the old directory's mode, or a new one's
        os.chmod(tmp, directory.stat().st_mode & 0o7777 if directory.is_dir() else 0o777 & ~_umask())
        _write_files(tmp, files, file_mode)
        if not directory.exists():
            os.rename(tmp, directory)
        elif _exchange(tmp, directory):
            pass  # tmp now holds the old tree
        else:
            old = Path(tempfile.mkdtemp(prefix=f".{directory.name}.old-{os.getpid()}-", dir=parent))
            os.rmdir(old)
            os.rename(directory, old)
            os.rename(tmp, directory)
            tmp = old
        fsync_directory(parent)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return directory
