"""The installed package behaves like the source checkout: build the wheel, install it into a fresh venv, run
``wary demo`` from a directory outside the checkout.

The wheel is built (``pip wheel``, PEP 517 with build isolation) from a copy of the working tree, so
that the build's ``build/`` and ``*.egg-info`` never touch the checkout. The fresh venv gets the
wheel and nothing else of wary; its third-party dependencies (numpy, PyBullet, Zenoh, ...) come
from the project's ``.venv`` through a ``.pth`` file listing a folder of links to them, leaving out
``.venv``'s own (editable) wary, so that the test takes seconds, not the minutes of downloading and
building them again. ``WARY_WHEEL_FULL=1`` installs the wheel with its dependencies from the
package index instead (a true fresh install; needs the network).

``wary demo`` finds the shipped demonstrations and scene inside the installed package
(``wary/examples``). Its learning is cached (``--cache-dir``): the test puts the session's planar
model in the cache under the key of the demonstrations' bytes, so a wheel whose demonstrations
differ from the checkout's learns again and one without them fails.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from wary.controller.learning.cache import demos_key

from tests.support.paths import EXAMPLES, ROOT

pytestmark = [pytest.mark.integration, pytest.mark.slow]  # 75-95 s: WARY_SLOW_TESTS=1

FULL = os.environ.get("WARY_WHEEL_FULL") == "1"


def _run(argv, *, cwd, timeout, env=None) -> subprocess.CompletedProcess:
    proc = subprocess.Popen(argv, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, 9)
        out, _ = proc.communicate()
        pytest.fail(f"{argv[:3]} timed out after {timeout} s:\n{out[-3000:]}")
    return subprocess.CompletedProcess(argv, proc.returncode, out, "")


def _tree_copy(dest: Path) -> Path:
    """The working tree's files (tracked and untracked, not ignored) copied to ``dest``."""
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT, check=True,
                           capture_output=True).stdout.decode().split("\0")
    for name in filter(None, files):
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)
    return dest


def _dependency_links(venv: Path, dest: Path) -> None:
    """A ``.pth`` in ``venv`` naming a folder of links to the project venv's packages, wary's own left out."""
    import sysconfig

    ours = Path(sysconfig.get_paths()["purelib"])
    dest.mkdir()
    for entry in ours.iterdir():
        if entry.name.startswith(("wary", "__editable__")) or entry.suffix == ".pth":
            continue
        (dest / entry.name).symlink_to(entry)
    site = next((venv / "lib").glob("python3*/site-packages"))
    (site / "wary-test-dependencies.pth").write_text(f"{dest}\n")


def test_the_built_wheel_installed_in_a_fresh_venv_runs_wary_demo(tmp_path, planar_model_dir):
    source = _tree_copy(tmp_path / "source")
    dist = tmp_path / "dist"
    built = _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(source)],
                 cwd=tmp_path, timeout=600)
    assert built.returncode == 0, built.stdout[-3000:]
    (wheel,) = dist.glob("wary-*.whl")
    venv = tmp_path / "venv"
    made = _run([sys.executable, "-m", "venv", str(venv)], cwd=tmp_path, timeout=300)
    assert made.returncode == 0, made.stdout
    pip = [str(venv / "bin" / "python"), "-m", "pip", "install", "-q"]
    if FULL:
        installed = _run([*pip, str(wheel)], cwd=tmp_path, timeout=1800)
    else:
        _dependency_links(venv, tmp_path / "dependencies")
        installed = _run([*pip, "--no-deps", "--no-index", str(wheel)], cwd=tmp_path, timeout=300)
    assert installed.returncode == 0, installed.stdout[-3000:]

    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["OPENBLAS_NUM_THREADS"] = "1"
    where = _run([str(venv / "bin" / "python"), "-c", "import wary, wary.controller.tasks.demo as d; "
                  "print(wary.__file__); print(d.examples_root())"], cwd=elsewhere, timeout=120, env=env)
    package, examples = where.stdout.split()
    assert Path(package).is_relative_to(venv), where.stdout  # the wheel's wary, not the checkout's
    assert Path(examples).is_relative_to(venv) and (Path(examples) / "demos" / "cat_01.yaml").is_file()

    cache = tmp_path / "cache"
    shutil.copytree(planar_model_dir, cache / "models" / demos_key(EXAMPLES / "demos"))
    demo = _run([str(venv / "bin" / "wary"), "demo", "--cache-dir", str(cache), "-o", "out/demo.png"],
                cwd=elsewhere, timeout=900, env=env)
    assert demo.returncode == 0, demo.stdout[-4000:]
    assert "(cached)" in demo.stdout and "PyBullet contacts with obstacles: 0" in demo.stdout, demo.stdout[-3000:]
    assert (elsewhere / "out" / "demo.png").is_file() and (elsewhere / "out" / "demo.json").is_file()
