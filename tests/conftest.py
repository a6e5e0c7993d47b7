"""Shared pytest configuration: seeded hypothesis profile, one BLAS thread, the learned example models."""

import fcntl
import gc
import os
import shutil
import sys

# Before numpy loads: OpenBLAS worker threads spin on the second core after each call; on this
# 2-core machine under load the skill tests took 80 s with them and 9 s without.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from hypothesis import settings

settings.register_profile("wary", deadline=None, derandomize=True, max_examples=60)
settings.load_profile("wary")

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

from tests.support.paths import EXAMPLES, ROOT, SPATIAL  # noqa: E402, F401

INTEGRATION = Path(__file__).parent / "integration"


def _learned_once(tmp_path_factory, name: str, demo_dir: Path) -> Path:
    """``demo_dir`` learned into a model folder once per ``make test``.

    ``make test`` runs the unit tests on two xdist workers and then the integration tests in a second
    pytest process; all of them share the folder named by ``WARY_TEST_SHARED``, where the first to
    arrive learns the model under a file lock and the others wait for it. Without the variable (a plain
    ``pytest``) the model is learned into this session's temporary folder.
    """
    from wary.controller.formats.demonstrations import load_demo_dir
    from wary.controller.learning.pipeline import learn
    from wary.controller.model.files import write_model

    shared = os.environ.get("WARY_TEST_SHARED")
    if not shared:
        out = tmp_path_factory.mktemp(name)
        write_model(out, learn(load_demo_dir(demo_dir)))
        return out
    root = Path(shared)
    out, done = root / name, root / f"{name}.done"
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.exists():
            shutil.rmtree(out, ignore_errors=True)  # a worker killed half-way
            write_model(out, learn(load_demo_dir(demo_dir)))
            done.touch()
    return out


@pytest.fixture(scope="session", autouse=True)
def _responsive_test_process():
    """The tests' relays and clients of real processes (tests/support/fault_proxy.py, ControllerClient) run on
    Zenoh's callback threads in this process: hand them the GIL within 0.5 ms and keep the garbage collector's
    full passes off everything loaded so far (a 50 ms pause of the relay is a stale arm state to the controller,
    with nothing wrong in the simulator)."""
    previous = sys.getswitchinterval()
    sys.setswitchinterval(5e-4)
    gc.collect()
    gc.freeze()
    yield
    gc.unfreeze()
    sys.setswitchinterval(previous)


@pytest.fixture(scope="session")
def planar_model_dir(tmp_path_factory) -> Path:
    """The shipped planar demonstrations learned once per test run (about 30 s)."""
    return _learned_once(tmp_path_factory, "planar_model", EXAMPLES / "demos")


@pytest.fixture(scope="session")
def spatial_model_dir(tmp_path_factory) -> Path:
    """The shipped 3-D demonstrations (examples/spatial/demos, with their own vase class) learned once per
    test run (about a minute)."""
    return _learned_once(tmp_path_factory, "spatial_model", SPATIAL / "demos")


def pytest_collection_modifyitems(items):
    """Every test under tests/integration starts real processes: mark it so (``make test`` runs them
    after the unit tests, one at a time). Tests marked ``slow`` (a wheel built and installed, whole bags
    recorded, kill -9 campaigns: a minute or more each, or their guarantee held again by a quicker test)
    run only with ``WARY_SLOW_TESTS=1`` (``make test-all``), so that ``make test`` stays under 10 minutes
    on a 2-core machine."""
    slow = os.environ.get("WARY_SLOW_TESTS") == "1"
    skip = pytest.mark.skip(reason="slow: runs with WARY_SLOW_TESTS=1 (make test-all)")
    for item in items:
        if INTEGRATION in Path(str(item.fspath)).parents:
            item.add_marker(pytest.mark.integration)
        if not slow and item.get_closest_marker("slow") is not None:
            item.add_marker(skip)
    if os.environ.get("PYTEST_XDIST_WORKER"):
        items.sort(key=_compile_order)


#: Unit-test modules that compile the closed loop and the solver on their own (no learned model): run last, by
#: when the worker learning the planar model has put those kernels into numba's disk cache.
COMPILE_AFTER_LEARNING = ("test_arrival.py", "test_mpc.py", "test_shaft_in_solver.py", "test_ioc.py")


def _compile_order(item) -> int:
    """xdist hands each worker a run of consecutive tests: the tests that learn the planar model first (one worker
    compiles the IOC and MPC kernels while learning it), the modules of :data:`COMPILE_AFTER_LEARNING` last. In
    collection order both workers compiled the same kernels at once (55-60 s each on a 2-core machine)."""
    if "planar_model_dir" in getattr(item, "fixturenames", ()):
        return 0
    return 2 if Path(str(item.fspath)).name in COMPILE_AFTER_LEARNING else 1
