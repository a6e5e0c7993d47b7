"""deploy/README.md's install steps, run as written, end with an arm that moves through the router
(issue 18, finding 4 and "The install section, tested").

The ``sh`` block under "Installing the services" is run by ``bash -e`` from a copy of the checkout with
every system path in it (``/etc/wary``, ``/opt/wary``, ``/var/lib/wary``, ``/etc/systemd/system``,
``/root``) moved into a temporary prefix. Stand-ins, because the real ones would change this
machine: ``sudo`` runs the command as the current user (with ``-u``'s home for ``-H``),
``useradd`` creates the home directory it is asked for, ``chown`` and ``systemctl`` only record
their arguments. Everything else is real: ``python3 -m venv`` and ``pip install .`` (the
dependencies come from this test environment through a ``.pth`` file, so nothing large is
downloaded), ``wary certs``, ``hostname -f``, ``wary learn`` on the shipped demonstrations.

Then the installed units are started the way systemd would (their ``ExecStart``,
``WorkingDirectory`` and ``Environment``, paths moved into the prefix; the router's port replaced by
a free one, the only change), and an operator with the installed ``operator.json5`` homes the arm
(``wary move --home``) and sends a goal (``wary goal --wait``): the controller must drive the arm
there through the access control. The records show that each key went to its own service's user.

The two tests that install take 4-7 minutes on the 2-core development machine (``pip install``,
then numba compiles every kernel of the fresh copy for ``wary learn`` and again for ``wary run``),
so they run only with ``WARY_INSTALL_TEST=1`` (``make test`` stays under its 10 minutes)::

    WARY_INSTALL_TEST=1 .venv/bin/python -m pytest -q tests/integration/test_deploy_install.py

The checks of the block's shape (every path moved, one command a line, no placeholder) always run.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import stat
import subprocess
import sys
import textwrap
import time
from configparser import ConfigParser
from pathlib import Path

import numpy as np
import pytest
from wary.controller.client.processes import free_tcp_port
from wary.controller.wire import codec, keys
from wary.sim.launch import wait_until

from tests.support.deploy_harness import ROOT, Inbox, ServiceProcess, working_directory

pytestmark = pytest.mark.integration
installs = pytest.mark.skipif(
    not os.environ.get("WARY_INSTALL_TEST"), reason="installs into a prefix for minutes: WARY_INSTALL_TEST=1"
)

README = ROOT / "deploy" / "README.md"
#: System paths the install block may touch, moved into the prefix (longest first).
MOVED = ("/etc/systemd/system", "/etc/wary", "/opt/wary", "/var/lib/wary", "/var/cache", "/root")
#: Absolute paths in the block that are arguments of a stand-in, not files it touches.
NOT_FILES = ("/usr/sbin/nologin",)
UNITS = ("wary-router", "wary-sim", "wary-controller")
START = (-0.03, -0.03, -0.15)  # README's quick start: home, then onto the task plane
GOAL = (0.04, 0.02, -0.15)


def install_block() -> str:
    text = README.read_text()
    section = text[text.index("### Installing the services"):]
    match = re.search(r"```sh\n(.*?)```", section, re.S)
    assert match, "no ```sh block under 'Installing the services' in deploy/README.md"
    return match.group(1)


def moved(text: str, prefix: Path) -> str:
    """``text`` with every system path of :data:`MOVED` under ``prefix``."""
    return re.sub(rf"(?<![\w./-])({'|'.join(re.escape(p) for p in MOVED)})(?=[/\s:\"']|$)",
                  lambda m: f"{prefix}{m.group(1)}", text)


STUB = """#!{python}
import json, os, sys
name, args = os.path.basename(sys.argv[0]), sys.argv[1:]
with open({log!r}, "a") as fh:
    fh.write(json.dumps([name, *args]) + "\\n")
if name == "sudo":
    home = None
    while args and args[0].startswith("-"):
        flag = args.pop(0)
        if flag == "-u":
            user = args.pop(0)
            homes = json.load(open({homes!r})) if os.path.exists({homes!r}) else {{}}
            home = homes.get(user)
        elif flag == "-H" and home:
            os.environ["HOME"] = home
    os.execvp(args[0], args)
if name == "useradd":
    user, home, create = args[-1], None, "--create-home" in args
    if "--home-dir" in args:
        home = args[args.index("--home-dir") + 1]
    if create and home:
        os.makedirs(home, exist_ok=True)
    homes = json.load(open({homes!r})) if os.path.exists({homes!r}) else {{}}
    homes[user] = home
    json.dump(homes, open({homes!r}, "w"))
if name == "chown":
    for path in args[1:]:
        if not os.path.exists(path):
            sys.exit(f"chown: cannot access '{{path}}': No such file or directory")
"""


def copy_of_checkout(dest: Path) -> Path:
    """The checkout's files as they are now (tracked and untracked, not ignored) under ``dest``."""
    files = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                           cwd=ROOT, capture_output=True, check=True).stdout.decode().split("\0")
    for name in filter(None, files):
        source = ROOT / name
        if source.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, dest / name)
    return dest


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """Run the install block in a prefix; returns (prefix, the stand-ins' records)."""
    prefix = tmp_path_factory.mktemp("install")
    stubs, log, homes = prefix / "stubs", prefix / "calls.jsonl", prefix / "homes.json"
    stubs.mkdir()
    for system in ("root", "etc/systemd/system"):  # there on every machine with systemd
        (prefix / system).mkdir(parents=True)
    for name in ("sudo", "useradd", "chown", "systemctl"):
        path = stubs / name
        path.write_text(STUB.format(python=sys.executable, log=str(log), homes=str(homes)))
        path.chmod(0o755)
    base = Path(os.path.realpath(sys.executable))  # this environment's interpreter, for `python3 -m venv`
    (stubs / "python3").symlink_to(base)

    block = install_block()
    # the dependencies of `pip install .` from this environment, not from the network
    subprocess.run([str(base), "-m", "venv", str(prefix / "opt/wary")], check=True, timeout=300)
    site = next((prefix / "opt/wary/lib").glob("python3.*/site-packages"))
    (site / "test-environment.pth").write_text(
        subprocess.run([sys.executable, "-c", "import site; print(site.getsitepackages()[0])"],
                       capture_output=True, text=True, check=True).stdout
    )
    script = prefix / "install.sh"
    script.write_text("set -euo pipefail\n" + moved(block, prefix))
    env = {**os.environ, "PATH": f"{stubs}:{os.environ['PATH']}", "OPENBLAS_NUM_THREADS": "1"}
    env.pop("VIRTUAL_ENV", None)
    checkout = copy_of_checkout(prefix / "src")  # `pip install .` builds in the tree: not in ours
    done = subprocess.run(["bash", str(script)], cwd=checkout, env=env, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, f"install block failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    calls = [json.loads(line) for line in log.read_text().splitlines()]
    return prefix, calls


@installs
def test_each_service_has_its_own_user_and_only_its_own_key(installed):
    prefix, calls = installed
    users = {c[-1] for c in calls if c[0] == "useradd"}
    assert users == set(UNITS)
    owner = {}
    for c in calls:
        if c[0] == "chown":
            for path in c[2:]:
                owner[Path(path).name] = c[1].rstrip(":")
    certs = prefix / "etc/wary/certs"
    for unit_name in UNITS:
        unit = ConfigParser(interpolation=None, strict=False)
        unit.optionxform = str
        unit.read(prefix / "etc/systemd/system" / f"{unit_name}.service")
        user = unit["Service"]["User"]
        argv = shlex.split(unit["Service"]["ExecStart"])
        config = Path(moved(argv[argv.index("--config") + 1], prefix)).read_text()
        key = re.search(r'(?:listen|connect)_private_key: "certs/([\w.-]+)"', config).group(1)
        assert owner.get(key) == user, (unit_name, key, owner)
        assert stat.S_IMODE((certs / key).stat().st_mode) == 0o600
    assert list(owner.values()).count("wary-controller") == 1 and "operator.key" not in owner
    assert stat.S_IMODE(certs.stat().st_mode) == 0o711
    assert not (certs / "ca.key").exists(), "ca.key left beside the certificates"
    assert stat.S_IMODE((prefix / "root/wary-ca.key").stat().st_mode) == 0o600
    assert ["systemctl", "enable", "--now", *UNITS] in calls


def unit_process(prefix: Path, name: str, port: int) -> ServiceProcess:
    """Start an installed unit as systemd would: its ExecStart, WorkingDirectory and Environment."""
    unit = ConfigParser(interpolation=None, strict=False)
    unit.optionxform = str
    unit.read(prefix / "etc/systemd/system" / f"{name}.service")
    service = unit["Service"]
    argv = [moved(a, prefix) for a in shlex.split(service["ExecStart"])]
    env = {}
    for line in service.get("Environment", "").splitlines():
        k, _, v = moved(line, prefix).partition("=")
        env[k] = v
    for directory in ("CacheDirectory",):
        if directory in service:
            (prefix / "var/cache" / service[directory]).mkdir(parents=True, exist_ok=True)
    argv += ["--listen", f"tls/0.0.0.0:{port}"] if argv[1] == "router" else ["--connect", f"tls/localhost:{port}"]
    return ServiceProcess(argv, cwd=Path(moved(service["WorkingDirectory"], prefix)), env=env, name=name).start()


@installs
def test_the_installed_services_move_the_arm_through_the_router(installed):
    import zenoh

    prefix, _ = installed
    etc, wary = prefix / "etc/wary", str(prefix / "opt/wary/bin/wary")
    port = free_tcp_port()
    procs: list[ServiceProcess] = []
    session = None
    try:
        router = unit_process(prefix, "wary-router", port)
        procs.append(router)
        router.wait_for(r"wary router: \w+ listening on tls/", 60.0)
        procs += [unit_process(prefix, "wary-sim", port), unit_process(prefix, "wary-controller", port)]
        with working_directory(etc):
            from wary.controller.wire.session import zenoh_config

            session = zenoh.open(zenoh_config([f"tls/localhost:{port}"], (), etc / "zenoh/operator.json5"))
        cp = Inbox(session, keys.key("PSM1", keys.MEASURED_CP))
        status = Inbox(session, keys.key(None, keys.CONTROLLER_STATUS))
        assert wait_until(lambda: len(cp) > 0 and len(status) > 0, 180.0), "\n".join(p.log_tail() for p in procs)
        operator = ["--config", str(etc / "zenoh/operator.json5"), "--connect", f"tls/localhost:{port}"]
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
        move = subprocess.run([wary, "move", *map(str, START), "--home", "--timeout", "60", *operator],
                              cwd=etc, env=env, capture_output=True, text=True, timeout=120)
        assert move.returncode == 0, (move.stdout, move.stderr)
        goal = subprocess.run([wary, "goal", *map(str, GOAL), "--wait", "--json", "--timeout", "90", *operator],
                              cwd=etc, env=env, capture_output=True, text=True, timeout=150)
        logs = "\n".join(p.log_tail() for p in procs)
        assert goal.returncode == 0, (goal.stdout, goal.stderr, logs)
        assert json.loads(goal.stdout)["state"] == "holding", goal.stdout
        time.sleep(0.2)
        here = np.array(codec.decode_pose_stamped(cp.last()).position)
        assert np.linalg.norm(here - np.array(GOAL)) < 3e-3, (here, logs)
        assert all(p.alive() for p in procs), logs
    finally:
        if session is not None:
            session.close()
        for p in reversed(procs):
            p.cleanup()


def test_the_block_is_one_command_a_line_without_placeholders():
    block = install_block()
    assert "<" not in block and ">" not in block, textwrap.shorten(block, 200)
    # `a && b` hides a's failure from `set -e`: every command stands alone, so a failed step stops the test
    assert "&&" not in block and "||" not in block and ";" not in block.replace("# ", "")


def test_every_system_path_the_block_touches_is_moved_into_the_prefix():
    block = install_block()
    touched = re.findall(r"(?<![\w.$-])/[\w./-]+", block)
    assert touched and all(t.startswith(MOVED) or t in NOT_FILES for t in touched), touched
    moved_block = moved(block, Path("/PREFIX"))
    assert all(t.startswith("/PREFIX") or t in NOT_FILES for t in re.findall(r"(?<![\w.$-])/[\w./-]+", moved_block))
