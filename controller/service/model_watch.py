"""The model directory while ``wary run`` runs: noticed when it changes or vanishes, reloaded safely.

``wary run`` loads the model once at start. Afterwards a :class:`ModelWatcher` thread looks at the
directory every ``period`` s (``stat`` only: no reading while nothing changed):

* **changed** (a new ``wary learn`` swapped the whole directory in one step, or a file of it was
  edited): the watcher reads the new model on its own thread (:func:`load_consistently`: the
  identity before and after the read must agree, so a swap during the read is read again) and
  *stages* it; the node offers it to the controller, which installs it at the **next goal that
  arrives while no motion is in progress** (:meth:`.control.Controller.offer_model`): a motion
  always finishes on the model it started with;
* **invalid** (the new files do not load): the service keeps the loaded model, reports the error,
  and tries again when the directory changes again;
* **missing** (the directory or its ``skill.yaml`` was deleted): the service keeps running on the
  loaded model and reports it; when a model appears there again, it is loaded as a change.

The status (``controller/status`` ``model_watch``) gives the loaded model's digest (SHA-256 of
``skill.yaml``, first 12 hex digits), what is on disk (``loaded``, ``staged``, ``invalid``,
``missing``), the error, and how many times a model was staged.
"""

from __future__ import annotations

import hashlib
import logging
import os
import threading
import time
from dataclasses import dataclass
from pathlib import Path

log = logging.getLogger("wary.service")

LOADED, STAGED, INVALID, MISSING = "loaded", "staged", "invalid", "missing"


def model_identity(model_dir: str | Path) -> tuple | None:
    """What identifies the directory's current contents without reading them, or None if its
    ``skill.yaml`` is missing: (device, inode) of the directory and, for ``skill.yaml`` and every
    ``obstacle_classes/*.yaml``, (name, inode, mtime ns, size)."""
    d = Path(model_dir)
    try:
        top = os.stat(d)
        skill = os.stat(d / "skill.yaml")
    except OSError:
        return None
    files = [("skill.yaml", skill.st_ino, skill.st_mtime_ns, skill.st_size)]
    try:
        with os.scandir(d / "obstacle_classes") as it:
            for e in it:
                if e.name.endswith((".yaml", ".yml")):
                    st = e.stat()
                    files.append((e.name, st.st_ino, st.st_mtime_ns, st.st_size))
    except OSError:
        pass
    return (top.st_dev, top.st_ino, tuple(sorted(files)))


@dataclass(frozen=True)
class LoadedModel:
    """A model read from disk: the model, its class catalogue, the directory's identity when read,
    the digest of its ``skill.yaml`` (12 hex digits) and when it was read (wall clock, s)."""

    model: object
    catalogue: object
    identity: tuple
    digest: str
    read_at: float

    def info(self) -> dict:
        return {"digest": self.digest, "dim": int(self.model.dim), "duration_s": float(self.model.duration),
                "read_at": round(self.read_at, 3)}


def load_consistently(model_dir: str | Path, attempts: int = 3) -> LoadedModel:
    """Read the model and its catalogue; retried while the directory changes under the read.

    Raises :class:`~wary.controller.base.errors.InputError` (missing, invalid, or never still).
    """
    from wary.controller.base.errors import InputError
    from wary.controller.model.files import read_model
    from wary.obstacle_classes.catalogue import load_catalogue

    d = Path(model_dir)
    for _ in range(attempts):
        before = model_identity(d)
        if before is None:
            read_model(d)  # raises the precise error (no directory, no skill.yaml)
            raise InputError("model directory or its skill.yaml not found", file=d)
        digest = hashlib.sha256((d / "skill.yaml").read_bytes()).hexdigest()[:12]
        model = read_model(d)
        catalogue = load_catalogue(d)
        if model_identity(d) == before:
            return LoadedModel(model, catalogue, before, digest, time.time())
    raise InputError(f"the model directory changed during each of {attempts} reads", file=d)


class ModelWatcher:
    """Polls a model directory on a daemon thread and stages a changed model (see the module doc).

    Parameters
    ----------
    model_dir: the directory ``wary run`` loaded.
    loaded: what it loaded at start.
    period: s between two looks.
    """

    def __init__(self, model_dir: str | Path, loaded: LoadedModel, period: float = 1.0):
        self.model_dir = Path(model_dir)
        self.period = float(period)
        self._lock = threading.Lock()
        self._loaded = loaded  # what the controller runs (or will, once installed)
        self._staged: LoadedModel | None = None
        self._seen = loaded.identity  # the identity last handled (loaded, staged or failed)
        self.on_disk = LOADED
        self.error = ""
        self.stages = 0
        self.checks = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._work, name="wary-model-watch", daemon=True)

    def start(self) -> ModelWatcher:
        """Start the thread (once; later calls do nothing)."""
        if not self._thread.is_alive() and not self._stop.is_set() and self._thread.ident is None:
            self._thread.start()
        return self

    def check(self) -> None:
        """One look at the directory (the thread calls this every ``period`` s; tests may call it)."""
        from wary.controller.base.errors import InputError

        ident = model_identity(self.model_dir)
        with self._lock:
            self.checks += 1
            if ident is None:
                if self.on_disk != MISSING:
                    log.warning("model directory %s is gone: running on the loaded model (%s)", self.model_dir,
                                self._loaded.digest)
                self.on_disk, self._seen = MISSING, None
                return
            if ident == self._seen:
                return
        try:
            new = load_consistently(self.model_dir)
        except (InputError, OSError) as exc:
            with self._lock:
                self._seen = ident
                self.on_disk = INVALID
                self.error = str(exc)
            log.warning("model directory %s changed but does not load (%s): keeping model %s", self.model_dir,
                        exc, self._loaded.digest)
            return
        with self._lock:
            self._seen = new.identity
            self.error = ""
            if new.digest == self._loaded.digest and self._staged is None:
                self.on_disk = LOADED  # the same model again (e.g. the directory came back)
                return
            self._staged = new
            self.stages += 1
            self.on_disk = STAGED
        log.info("model directory %s changed: model %s staged for the next goal", self.model_dir, new.digest)

    def take_staged(self) -> LoadedModel | None:
        """The staged model, once (the caller offers it to the controller); None if there is none."""
        with self._lock:
            new, self._staged = self._staged, None
            if new is not None:
                self._loaded = new
                if self.on_disk == STAGED:
                    self.on_disk = LOADED
            return new

    def status(self) -> dict:
        """``{"dir", "on_disk", "error", "staged_models", "latest"}``: plain JSON types."""
        with self._lock:
            return {"dir": str(self.model_dir), "on_disk": self.on_disk, "error": self.error,
                    "staged_models": self.stages, "latest": self._loaded.digest}

    def _work(self) -> None:
        while not self._stop.wait(self.period):
            try:
                self.check()
            except Exception:  # never let the watcher die: it is only a convenience
                log.exception("model watcher")

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)
