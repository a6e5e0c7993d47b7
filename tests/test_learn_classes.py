"""``wary learn`` and the class catalogue: the demonstrations' own classes, the per-class report, the keep-out check."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
import yaml
from wary.controller.cli import main
from wary.controller.formats.demonstrations import load_demo_dir, write_demonstration
from wary.controller.formats.scene import ObstacleSpec
from wary.controller.learning.class_report import class_origins, origin_lines
from wary.controller.learning.keepout import KeepOutError, demonstrated_clearances
from wary.controller.learning.options import LearnOptions
from wary.controller.learning.pipeline import learn
from wary.controller.model.files import read_model, write_model
from wary.obstacle_classes.catalogue import BUILTIN_DIR, load_catalogue
from wary.sim.demonstrator import Demonstrator, Response, paper_board, spatial_board

FAST = LearnOptions(denoise="mean", horizon=10)


def _demos(folder, board, responses, classes_at, seed=3, nominal=1, **kw):
    """Write ``nominal`` obstacle-free demonstrations and one per (class, fraction, offset) of ``classes_at``."""
    person = Demonstrator(board, responses, seed=seed, **kw)
    for i in range(nominal):
        t, x = person.demonstrate([])
        write_demonstration(folder, f"nominal_{i + 1:02d}", t, x, frame="PSM1_base")
    for i, (name, f, off) in enumerate(classes_at):
        p = person.place(f, off)
        t, x = person.demonstrate([(name, p)])
        spec = ObstacleSpec.model_validate({"class": name, "position": [float(v) for v in p]})
        write_demonstration(folder, f"{name}_{i + 1:02d}", t, x, [spec], frame="PSM1_base")
    return folder


def _class_file(folder, name, **keys):
    doc = {"name": name, "plugin": "gaussian",
           "parameters": {"weight": 5.0, "covariance": (np.eye(3) * 1e-4).tolist()}, **keys}
    (folder / "obstacle_classes").mkdir(exist_ok=True)
    (folder / "obstacle_classes" / f"{name}.yaml").write_text(yaml.safe_dump(doc))


def test_the_keepout_check_measures_like_the_controller():
    # a 2-D demonstration passing 20 mm from a cat's centre: the built-in cat stops the tool at 29 mm
    # (15 mm sphere + 10 mm margin + 4 mm tip)
    t = np.linspace(0.0, 2.0, 201)
    x = np.column_stack([np.linspace(-0.05, 0.05, 201), np.full(201, 0.02)])
    from wary.controller.formats.demonstrations import Demonstration

    demo = Demonstration("close", t, x, (ObstacleSpec.model_validate({"class": "cat", "position": [0.0, 0.0]}),))
    (c,) = demonstrated_clearances([demo], load_catalogue()).values()
    assert c.cls == "cat" and c.demo == "close" and c.part == "tip"
    assert c.centre_distance == pytest.approx(0.020, abs=1e-6)
    assert c.keepout == pytest.approx(0.029, abs=1e-6) and c.extent == pytest.approx(0.015, abs=1e-6)
    assert c.clearance == pytest.approx(0.020 - 0.029, abs=1e-6) and c.inside
    assert c.source == f"the built-in class {BUILTIN_DIR / 'cat.yaml'}"
    # a label no class knows is a point: only the tool's radius keeps it away
    demo = Demonstration("other", t, x, (ObstacleSpec.model_validate({"class": "sponge", "position": [0.0, 0.0]}),))
    (c,) = demonstrated_clearances([demo], load_catalogue()).values()
    assert c.keepout == pytest.approx(0.004) and not c.inside and c.geometry == "point"


def test_a_built_in_label_with_a_larger_keepout_fails_before_fitting_with_one_line(tmp_path, capsys):
    demos = _demos(tmp_path / "demos", paper_board(), {"cat": Response(0.02, 0.03)},
                   [("cat", 0.4, 0.005), ("cat", 0.6, -0.004)])
    stages = []
    with pytest.raises(KeepOutError):
        learn(load_demo_dir(demos), FAST, on_stage=stages.append)
    assert stages == []  # before the nominal skill, the first stage
    assert main(["learn", str(demos), "-o", str(tmp_path / "model"), "-q"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0] == (f"wary learn: error: {demos}: the demonstrations pass inside the keep-out of 1 class, "
                      "where the controller would make a protective stop:")
    assert len(err) == 2 and err[1].startswith("  cat: the demonstrations bring the tool tip ")
    assert "inside its keep-out of 29.0 mm there (sphere r 15.0 mm: 15.0 mm + safety margin 10.0 mm" in err[1]
    assert f"from the built-in class {BUILTIN_DIR / 'cat.yaml'}" in err[1]
    assert f"give 'cat' its own geometry and safety_margin in {demos / 'obstacle_classes' / 'cat.yaml'}" in err[1]
    assert not (tmp_path / "model").exists()


def test_the_demonstrations_own_class_is_used_reported_and_carried_into_the_model(tmp_path, capsys):
    demos = _demos(tmp_path / "demos", paper_board(), {"cat": Response(0.02, 0.03)},
                   [("cat", 0.4, 0.005), ("cat", 0.6, -0.004)])
    _class_file(demos, "cat", geometry={"type": "sphere", "radius": 0.005}, safety_margin=0.002)
    # a class the demonstrations do not show, with a mesh in a sub-folder: copied, mesh beside it
    (demos / "obstacle_classes" / "meshes").mkdir()
    trimesh.creation.box((0.02, 0.02, 0.02)).export(demos / "obstacle_classes" / "meshes" / "crate.stl")
    _class_file(demos, "crate", geometry={"type": "mesh", "file": "meshes/crate.stl"}, safety_margin=0.004)
    out = tmp_path / "model"
    assert main(["learn", str(demos), "-o", str(out)]) == 0
    err = capsys.readouterr().err
    folder = demos / "obstacle_classes"
    line = next(x for x in err.splitlines() if x.startswith("  cat: "))
    assert line.startswith("  cat: geometry sphere r 5.0 mm, safety margin 2.0 mm: from "
                           f"{folder / 'cat.yaml'} (copied into the model's class file); keep-out 11.0 mm")
    learned = yaml.safe_load((out / "obstacle_classes" / "cat.yaml").read_text())
    assert learned["geometry"] == {"type": "sphere", "radius": 0.005} and learned["safety_margin"] == 0.002
    copied = (out / "obstacle_classes" / "crate.yaml").read_text()
    assert copied.startswith(f"# copied by wary learn from {folder / 'crate.yaml'}\n")
    assert yaml.safe_load(copied)["geometry"]["file"] == "crate.stl"
    assert (out / "obstacle_classes" / "crate.stl").read_bytes() == (folder / "meshes" / "crate.stl").read_bytes()
    # the model runs the same without the demonstrations' folder
    moved = tmp_path / "elsewhere" / "model"
    moved.parent.mkdir()
    out.rename(moved)
    catalogue = load_catalogue(moved)
    assert catalogue["cat"].spec.safety_margin == 0.002 and catalogue["cat"].origin == "model"
    assert catalogue["crate"].spec.geometry.type == "mesh" and catalogue["crate"].definition.faces is not None
    info = read_model(moved).training["classes"]["cat"]["keys"]
    assert info["carried"] and info["from"]["geometry"] == f"supplied ({folder / 'cat.yaml'})"
    # a new learn after the folder lost the crate drops the copy (like a learned class)
    (folder / "crate.yaml").unlink()
    model = learn(load_demo_dir(demos), FAST)
    write_model(moved, model)
    assert not (moved / "obstacle_classes" / "crate.yaml").exists()


def test_the_report_says_what_a_built_in_gives_and_what_a_new_label_lacks(tmp_path):
    demos = _demos(tmp_path / "demos", paper_board(), {"cat": Response(0.045, 0.04), "sponge": Response(0.02, 0.02)},
                   [("cat", 0.4, 0.005), ("sponge", 0.6, -0.004)])
    loaded = load_demo_dir(demos)
    catalogue = load_catalogue()
    origins = class_origins(["cat", "sponge"], catalogue, demonstrated_clearances(loaded, catalogue))
    assert not origins["cat"]["carried"] and origins["cat"]["from"]["safety_margin"].startswith("built-in (")
    lines = origin_lines(origins)
    assert lines[0].startswith(f"  cat: geometry sphere r 15.0 mm, safety margin 10.0 mm: from the built-in class "
                               f"{BUILTIN_DIR / 'cat.yaml'} (inherited whenever the model is read); keep-out 29.0 mm")
    assert lines[1].startswith("  sponge: geometry point, safety margin 0.0 mm: no class of this name: the defaults")
    model = learn(loaded, FAST)
    assert model.training["classes"]["sponge"]["keys"]["keepout_m"] == pytest.approx(0.004)


def test_a_3d_demonstration_whose_shaft_passes_inside_the_keepout_is_found(tmp_path):
    # the object sits between the tool and the remote centre of motion: the tip keeps its distance, the shaft not
    board = spatial_board()
    person = Demonstrator(board, {"cat": Response(0.02, 0.03)}, seed=1)
    t, x = person.demonstrate([])
    mid = x[len(x) // 2]
    above = mid * 0.80  # on the line from the tip to the RCM, 20 % of the way up
    from wary.controller.formats.demonstrations import Demonstration

    demo = Demonstration("under", t, x, (ObstacleSpec.model_validate({"class": "cat", "position": list(above)}),))
    (c,) = demonstrated_clearances([demo], load_catalogue()).values()
    assert c.part == "shaft" and c.inside
