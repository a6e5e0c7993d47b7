"""The sweeping task's obstacle classes: ``crumb`` (object A, pushed into the pan) and ``vase`` (object B).

They live with the task (``obstacle_classes/crumb.yaml`` and ``vase.yaml`` beside this module), not
in the generic built-in catalogue: a plain ``wary learn`` with a label ``vase`` knows nothing of
this task's brush-sized vase. The task supplies them to learning (:mod:`.model`:
``learn(..., class_dirs=(CLASS_DIR,))``), which writes their geometry, safety margins, collision
check and catch into the model's class files, so that ``wary run`` and ``wary plan`` with the
task's model see exactly these classes without being told about the task.
"""

from __future__ import annotations

from pathlib import Path

#: The folder of the task's class files (package data).
CLASS_DIR = Path(__file__).resolve().parent / "obstacle_classes"


def sweep_catalogue(model_dir: str | Path | None = None, **kw):
    """The class catalogue with the task's classes over the built-ins (and a model's over both)."""
    from wary.obstacle_classes.catalogue import load_catalogue

    return load_catalogue(model_dir, class_dirs=(CLASS_DIR,), **kw)
