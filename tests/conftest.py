"""Shared pytest configuration: seeded hypothesis profile, one BLAS thread."""

import os

# Before numpy loads: OpenBLAS worker threads spin on the second core after each call; on this
# 2-core machine under load the skill tests took 80 s with them and 9 s without.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from hypothesis import settings

settings.register_profile("wary", deadline=None, derandomize=True, max_examples=60)
settings.load_profile("wary")

from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

from tests.support.paths import EXAMPLES, ROOT, SPATIAL  # noqa: E402, F401


@pytest.fixture(scope="session")
def planar_model_dir(tmp_path_factory) -> Path:
    """The shipped planar demonstrations learned once per test session (about 30 s)."""
    from wary.controller.formats.demonstrations import load_demo_dir
    from wary.controller.learning.pipeline import learn
    from wary.controller.model.files import write_model

    out = tmp_path_factory.mktemp("planar_model")
    write_model(out, learn(load_demo_dir(EXAMPLES / "demos")))
    return out


@pytest.fixture(scope="session")
def spatial_model_dir(tmp_path_factory) -> Path:
    """The shipped 3-D demonstrations (examples/spatial/demos, with their own vase class) learned once per
    test session (about a minute)."""
    from wary.controller.formats.demonstrations import load_demo_dir
    from wary.controller.learning.pipeline import learn
    from wary.controller.model.files import write_model

    out = tmp_path_factory.mktemp("spatial_model")
    write_model(out, learn(load_demo_dir(SPATIAL / "demos")))
    return out
