"""The demonstrations' own class folder, ``DEMO_DIR/obstacle_classes/*.yaml``: used by the fit, copied into the model.

A user who teaches a label of their own (``vase``, ``sponge``) says what the object is next to the
demonstrations: one obstacle-class file per label (geometry, safety margin, ...; the format of
``docs/formats.md``, "Obstacle classes"), in ``obstacle_classes/`` beside the demonstrations.
``wary learn`` puts that folder on top of the built-ins and plugins (the "supplied" layer of
:func:`wary.obstacle_classes.catalogue.load_catalogue`), so that it shapes the keep-out check and
the fit, and copies it into the model so that the model runs the same anywhere, without the folder:

* a class the demonstrations teach is learned, and its class file carries the folder's geometry,
  safety margin, collision check and catch (:func:`wary.controller.learning.pipeline.supplied_class_keys`);
* a class the demonstrations do not teach is copied as it is, its first line
  :data:`~wary.controller.model.files.COPIED_HEADER` saying from where (the next ``wary learn``
  replaces it like a learned class);
* a mesh a class names is copied beside it (``obstacle_classes/<file name>``) and the class refers
  to it by that name.
"""

from __future__ import annotations

from pathlib import Path

import yaml
from wary.controller.base.errors import InputError
from wary.controller.base.validation import read_text
from wary.controller.model.files import COPIED_HEADER
from wary.obstacle_classes.catalogue import ClassCatalogue

FOLDER = "obstacle_classes"


def demo_class_folder(demo_dir: str | Path | None) -> Path | None:
    """``demo_dir/obstacle_classes`` if it is a folder, else None."""
    if demo_dir is None:
        return None
    folder = Path(demo_dir) / FOLDER
    return folder if folder.is_dir() else None


def _mesh_name(mesh: Path, taken: dict[str, Path], cls: str) -> str:
    name = mesh.name
    if name in taken and taken[name] != mesh:
        raise InputError(f"two classes name different meshes called {name!r}; rename one", field=f"{cls}.geometry.file")
    taken[name] = mesh
    return name


def copied_classes(folder: Path, catalogue: ClassCatalogue, learned: set[str],
                   class_keys: dict[str, dict]) -> tuple[dict[str, bytes], dict[str, dict]]:
    """The files a model takes from the class ``folder``, and the learned classes' carried keys with mesh names.

    Parameters
    ----------
    folder: the demonstrations' class folder.
    catalogue: the catalogue learned with (the folder's classes are its "supplied" entries).
    learned: the classes the model learned. class_keys: their carried keys (YAML values), as
        :func:`~wary.controller.learning.pipeline.supplied_class_keys` gives them (absolute mesh paths).

    Returns
    -------
    (files, class_keys): ``obstacle_classes/`` file name -> bytes; ``class_keys`` with each mesh
    path replaced by the copied mesh's name.
    """
    files: dict[str, bytes] = {}
    meshes: dict[str, Path] = {}
    keys = {c: dict(v) for c, v in class_keys.items()}
    for path in sorted(folder.glob("*.yaml")):
        name = path.stem
        entry = catalogue.entries.get(name)
        if entry is None or entry.origin != "supplied" or entry.definition.file != path:
            continue  # a later layer replaced it; nothing of this file is used
        geometry = entry.spec.geometry
        own = entry.provenance.get("geometry", "").endswith(f"({path})")  # not inherited from a built-in
        mesh = Path(geometry.file) if own and geometry is not None and geometry.type == "mesh" else None
        mesh_name = None
        if mesh is not None:
            mesh_name = _mesh_name(mesh, meshes, name)
            files[mesh_name] = mesh.read_bytes()
        if name in learned:
            if mesh_name is not None and "geometry" in keys.get(name, {}):
                keys[name]["geometry"] = {**keys[name]["geometry"], "file": mesh_name}
            continue
        header = f"{COPIED_HEADER} from {path}\n"
        text = read_text(path, "class file")
        if mesh_name is not None:
            doc = yaml.safe_load(text)
            doc["geometry"]["file"] = mesh_name
            text = yaml.safe_dump(doc, sort_keys=False)
        files[path.name] = (header + text).encode("utf-8")
    return files, keys
