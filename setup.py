"""Package discovery for what pyproject.toml cannot say by itself.

The top-level folders ``controller/``, ``obstacle_classes/`` and ``sim/`` are installed as
``wary.controller``, ``wary.obstacle_classes`` and ``wary.sim`` (``package-dir`` in pyproject.toml),
and ``examples/`` as the data package ``wary.examples``;
every package below them is found here rather than listed, so that none can be left out of a wheel.
"""

from setuptools import find_packages, setup

ROOTS = ("controller", "obstacle_classes", "sim")

found = find_packages(include=[pattern for root in ROOTS for pattern in (root, f"{root}.*")])
# wary.examples is data (the shipped demonstrations and scenes, pyproject's package-data), not code
setup(packages=["wary", *(f"wary.{name}" for name in found), "wary.examples"])
