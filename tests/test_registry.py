"""The plugin registry: decorator, entry points of a real (tiny) distribution, duplicates, names."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import BaseModel
from wary.controller.mpc.closed_loop import run
from wary.controller.mpc.ilqr_solver import ILQRSolver
from wary.controller.mpc.receding import RecedingHorizon, reference_window
from wary.controller.obstacles.terms import HorizonObstacles, SceneObstacle
from wary.controller.problem.limits import Limits
from wary.controller.problem.obstacle_set import ObstacleSet
from wary.controller.problem.weights import Weights
from wary.obstacle_classes.catalogue import load_catalogue
from wary.obstacle_classes.plugin import GaussianPlugin, ObstacleClassPlugin
from wary.obstacle_classes.registry import Registry, RegistryError

from tests.support.plugin_dist import make_distribution

GROUP = "wary.obstacle_classes"


class _Params(BaseModel):
    weight: float


def test_builtins_are_registered():
    reg = Registry()
    assert reg.names() == ["gaussian", "keepout"]
    assert reg.origin("gaussian").startswith("built-in")


def test_decorator_duplicate_is_an_error():
    reg = Registry()

    class Gauss2(ObstacleClassPlugin):
        name = "gaussian"
        Params = _Params

    with pytest.raises(RegistryError, match="duplicate obstacle-class plugin 'gaussian'"):
        reg.add(Gauss2)

    class Mine(ObstacleClassPlugin):
        name = "mine"
        Params = _Params

    reg.add(Mine)
    with pytest.raises(RegistryError, match="duplicate"):
        reg.add(Mine)


@pytest.mark.parametrize("name", ["my.plugin", "pkg:Class", "a/b", ""])
def test_plugin_names_are_plain_words(name):
    class Bad(ObstacleClassPlugin):
        Params = _Params

    Bad.name = name
    with pytest.raises(RegistryError):
        Registry().add(Bad)


def test_non_plugin_is_rejected():
    with pytest.raises(RegistryError, match="not a subclass"):
        Registry().add(dict)


def test_entry_point_plugin_is_found(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(make_distribution(tmp_path)))
    reg = Registry()
    assert "inverse_square" in reg.names()
    assert reg.origin("inverse_square") == "plugin (wary-testplugin: wary_testplugin:InverseSquarePlugin)"
    cat = load_catalogue(registry=reg)
    drone = cat["drone"]
    assert drone.origin == "plugin" and drone.plugin.name == "inverse_square"
    assert drone.plugin_origin.startswith("plugin (wary-testplugin")


def test_entry_point_duplicating_a_builtin_is_an_error(tmp_path, monkeypatch):
    src = "[wary.obstacle_classes]\ngaussian = wary_dupplugin:InverseSquarePlugin\n"
    monkeypatch.syspath_prepend(str(make_distribution(tmp_path, package="wary_dupplugin", entry_points=src)))
    # The entry point's name must match the plugin's name ...
    with pytest.raises(RegistryError, match="names a plugin called 'inverse_square'"):
        Registry().load_entry_points()


def test_two_distributions_with_one_name_are_an_error(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(make_distribution(tmp_path / "a", package="wary_plugin_a")))
    monkeypatch.syspath_prepend(str(make_distribution(tmp_path / "b", package="wary_plugin_b")))
    with pytest.raises(RegistryError, match="duplicate obstacle-class plugin 'inverse_square'"):
        Registry().load_entry_points()


def test_broken_entry_point_names_it(tmp_path, monkeypatch):
    src = "[wary.obstacle_classes]\ninverse_square = wary_brokenplugin:Missing\n"
    monkeypatch.syspath_prepend(str(make_distribution(tmp_path, package="wary_brokenplugin", entry_points=src)))
    with pytest.raises(RegistryError, match=r"'inverse_square' .*failed to load"):
        Registry().get("gaussian")


def _straight_scene(dim=2, T=2.4, dt=0.02):
    n = round(T / dt)
    t = np.arange(n + 1) * dt
    s = 0.5 - 0.5 * np.cos(np.pi * t / T)
    ref_p = np.zeros((n + 1, dim))
    ref_p[:, 0] = 0.15 * s
    ref_v = np.gradient(ref_p, dt, axis=0)
    return ref_p, ref_v, n


def test_mpc_uses_the_entry_point_plugins_term(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(make_distribution(tmp_path)))
    reg = Registry()
    cat = load_catalogue(registry=reg)
    plugin = reg.get("inverse_square")
    H, dt = 30, 0.02
    ref_p, ref_v, n = _straight_scene()
    limits = Limits.uniform(2, 2.0, 0.3, [-0.1, -0.1], [0.25, 0.15])
    weights = Weights.isotropic(2, 1e3, 1.0, 1e-3)
    ctl = RecedingHorizon(ILQRSolver(H, dt, 10), weights, limits)
    s0 = np.array([0.0, 0.0, 0.0, 0.0])
    free = run(s0, ref_p, ref_v, n + 20, ctl, lambda k, plan: ObstacleSet.empty(H + 1, 2))

    drone = np.array([0.075, 0.004])
    ho = HorizonObstacles([SceneObstacle("drone", drone)], cat, 2, H)
    assert ho.kind[0] == 2  # KIND_QUADRATIC
    before = type(plugin).calls
    rp, _ = reference_window(ref_p, ref_v, 0, H)
    traj = run(s0, ref_p, ref_v, n + 20, ctl, ho.obstacles_at(rp))
    assert type(plugin).calls - before == n + 20  # evaluated once per control step, not per iteration
    gap_free = np.linalg.norm(free.p - drone, axis=1).min()
    gap = np.linalg.norm(traj.p - drone, axis=1).min()
    assert gap_free < 0.005
    assert gap > 0.015  # the plugin's repulsion moved the closed-loop path off the drone
    assert traj.p[np.argmin(np.abs(traj.p[:, 0] - drone[0])), 1] < 0  # to the side away from it
    np.testing.assert_allclose(traj.p[-1], ref_p[-1], atol=0.005)


def test_quadratic_builder_convention(tmp_path, monkeypatch):
    """quad_g/quad_H are the plugin's derivatives at the predicted feature; the anchor is the predicted point."""
    monkeypatch.syspath_prepend(str(make_distribution(tmp_path)))
    reg = Registry()
    cat = load_catalogue(registry=reg)
    H = 4
    ho = HorizonObstacles([SceneObstacle("drone", np.array([0.0, 0.0]))], cat, 2, H)
    X0 = np.column_stack([np.linspace(0.02, 0.06, H + 1), np.full(H + 1, 0.01)])
    obs = ho.build(X0)
    np.testing.assert_allclose(obs.anchors[:, 0], X0)
    params = cat["drone"].params
    # feature at the predicted point: from the sphere's surface (radius 1 cm) to the tool
    r = np.linalg.norm(X0, axis=1, keepdims=True)
    f0 = X0 - 0.01 * X0 / r
    _, g, Hq = reg.get("inverse_square").evaluate(params, f0)
    np.testing.assert_allclose(obs.quad_g[:, 0], g, rtol=1e-9)
    np.testing.assert_allclose(obs.quad_H[:, 0], Hq, rtol=1e-9, atol=1e-12)


def test_gaussian_three_by_three_serves_a_planar_model():
    cov = np.array([[4e-4, 0, 1e-4], [0, 2e-4, 0], [1e-4, 0, 3e-4]])
    params = GaussianPlugin.Params(weight=1.0, covariance=cov.tolist())
    term = GaussianPlugin().term(params, 2)
    np.testing.assert_allclose(term.precision, np.linalg.inv(cov)[:2, :2])
    with pytest.raises(ValueError, match="cannot serve a 3-D model"):
        GaussianPlugin().term(GaussianPlugin.Params(weight=1.0, covariance=[[1e-4, 0], [0, 1e-4]]), 3)
