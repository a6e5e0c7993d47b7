"""The layering in pyproject.toml's import-linter contracts holds, and breaks when someone crosses it.

Each test copies the three source folders into the installed layout (``wary/controller``,
``wary/obstacle_classes``, ``wary/sim``), adds one import where the architecture forbids it, and
runs the real ``lint-imports`` on the copy: the contract that guards that boundary must report it.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.support.paths import ROOT

LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")
SOURCES = ("controller", "obstacle_classes", "sim")

LAYERS = "Layers: the command line on top, the base layer at the bottom"
RUNTIME = "The runtime (wary run) never imports the IOC or learning"
SIM = "The simulator never imports the service, MPC, learning or tasks"
CLASSES = "Obstacle classes depend on the base and math layers only"
ACYCLIC = "No import cycle between the controller's packages"


def lint_copy(tmp_path: Path, inject: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    """Run lint-imports on a copy of the sources with ``inject`` (file -> import line) appended."""
    root = tmp_path / "tree"
    package = root / "wary"
    shutil.copytree(ROOT / "wary", package, ignore=shutil.ignore_patterns("__pycache__"))
    for name in SOURCES:
        shutil.copytree(ROOT / name, package / name, ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    for rel, line in (inject or {}).items():
        path = package / rel
        path.write_text(path.read_text() + f"\n{line}\n")
    # lint-imports finds `wary` from its working directory: the copy, not the installed checkout
    return subprocess.run([str(LINT_IMPORTS), "--no-cache", str(ROOT / "pyproject.toml")], cwd=root,
                          capture_output=True, text=True, timeout=300)


def test_the_tree_as_shipped_keeps_every_contract(tmp_path):
    result = lint_copy(tmp_path)
    assert result.returncode == 0, result.stdout + result.stderr
    for name in (LAYERS, RUNTIME, SIM, CLASSES, ACYCLIC):
        assert f"{name} KEPT" in result.stdout, result.stdout


@pytest.mark.parametrize(
    ("module", "line", "contract"),
    [
        ("obstacle_classes/catalogue.py", "import wary.controller.service.node", CLASSES),
        ("sim/arm.py", "import wary.controller.mpc.ilqr", SIM),
        ("controller/service/estimator.py", "import wary.controller.ioc.fit", RUNTIME),
        ("controller/service/limiter.py", "import wary.controller.learning.pipeline", RUNTIME),
        ("controller/geometry/shapes.py", "import wary.controller.planning.plan", LAYERS),
        ("controller/base/errors.py", "import wary.controller.wire.keys", ACYCLIC),
    ],
    ids=["obstacle_classes->service", "sim->mpc", "runtime->ioc", "runtime->learning", "geometry->planning",
         "base->wire"],
)
def test_an_import_across_a_boundary_breaks_its_contract(tmp_path, module, line, contract):
    result = lint_copy(tmp_path, {module: line})
    assert result.returncode == 1, result.stdout + result.stderr
    assert f"{contract} BROKEN" in result.stdout, result.stdout
    imported = line.split()[1]
    assert imported in result.stdout, result.stdout  # the report names the offending import
