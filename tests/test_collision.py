"""The FCL collision world: horizon checks are exact (against all-pairs FCL), tip and shaft, meshes."""

from __future__ import annotations

import fcl
import numpy as np
import trimesh
from hypothesis import given
from hypothesis import strategies as st
from wary.controller.geometry.collision import CollisionWorld, ToolModel, fcl_geometry
from wary.controller.geometry.shapes import Shape, embed

from tests.support.shape_strategies import COORD, primitive_shapes

coord = COORD
shapes = primitive_shapes


@st.composite
def horizons(draw):
    a = np.array([draw(coord), draw(coord), draw(st.floats(-0.15, -0.05))])
    b = np.array([draw(coord), draw(coord), draw(st.floats(-0.15, -0.05))])
    return a + np.linspace(0, 1, 31)[:, None] * (b - a)


def brute_force(world: CollisionWorld, P: np.ndarray, tool: ToolModel):
    """Every (step, obstacle, part) with independent FCL objects in the world frame."""
    clear = np.full((P.shape[0], len(world.shapes)), np.inf)
    for o, shape in enumerate(world.shapes):
        obj = fcl.CollisionObject(fcl_geometry(shape), fcl.Transform(shape.centre))
        for k, p in enumerate(P):
            tip = fcl.CollisionObject(fcl.Sphere(tool.tip_radius), fcl.Transform(p))
            d = fcl.distance(obj, tip, fcl.DistanceRequest(), fcl.DistanceResult())
            clear[k, o] = max(d, 0.0) - world.margins[o]
            if world.use_shaft:
                clear[k, o] = min(clear[k, o], world.clearance(1, p, o))
    return clear


@given(obstacles=st.lists(shapes(), min_size=1, max_size=5), P=horizons(),
       margins=st.lists(st.floats(0.0, 0.01), min_size=5, max_size=5))
def test_horizon_check_matches_all_pairs(obstacles, P, margins):
    tool = ToolModel()
    world = CollisionWorld(obstacles, np.array(margins[: len(obstacles)]), tool, dim=3)
    result = world.check(P)
    clear = brute_force(world, P, tool)
    if clear.min() <= world.clearance_range:
        np.testing.assert_allclose(result.min_clearance, clear.min(), atol=1e-7)
    else:  # beyond the broad phase's range only "that far at least" is said
        assert result.min_clearance > world.clearance_range
    hit = np.flatnonzero((clear <= 0).any(axis=1))
    if hit.size:
        assert result.first_collision == hit[0]
        assert clear[hit[0], result.collision_obstacle] <= 0
    else:
        assert result.first_collision is None and not result.collides
    assert result.queries <= clear.size * 2


def test_branch_and_bound_makes_few_queries_when_clear():
    obstacles = [Shape("sphere", [0.05 * i - 0.1, 0.05, -0.1], [0.01, 0, 0]) for i in range(5)]
    world = CollisionWorld(obstacles, np.full(5, 0.005), ToolModel(), dim=3)
    P = np.column_stack([np.linspace(-0.1, 0.1, 31), np.zeros(31), np.full(31, -0.1)])
    result = world.check(P)
    assert not result.collides
    assert result.queries < 10  # of 310 (step, obstacle, part) pairs
    # the shaft (radius 4.2 mm) passes as near as the tip (4 mm) at the step under each sphere
    np.testing.assert_allclose(result.min_clearance, 0.05 - 0.01 - 0.0042 - 0.005, atol=1e-9)


def test_shaft_collides_where_the_tip_is_clear():
    # An obstacle halfway along the shaft from the RCM (origin) to the tip.
    world = CollisionWorld([Shape("sphere", [0.0, 0.0, -0.05], [0.01, 0, 0])], np.array([0.002]), ToolModel(), dim=3)
    P = np.tile([0.0, 0.0, -0.12], (31, 1))
    result = world.check(P)
    assert result.collides and result.first_collision == 0 and result.min_part == "shaft"
    no_shaft = CollisionWorld(world.shapes, world.margins, ToolModel(shaft=False), dim=3)
    assert not no_shaft.check(P).collides


def test_planar_world_has_no_shaft_and_finds_the_first_step():
    world = CollisionWorld([Shape("box", [0.1, 0.0, 0.0], [0.01, 0.02, 0.02])], np.array([0.005]), ToolModel(), dim=2)
    P = np.column_stack([np.linspace(0.0, 0.15, 31), np.zeros(31)])
    result = world.check(P)
    # contact once x >= 0.1 - 0.01 - 0.005 - 0.004 = 0.081: steps of 5 mm -> step 17 (x = 0.085)
    assert result.first_collision == 17 and result.min_part == "tip"
    np.testing.assert_allclose(result.min_clearance, -0.005)


def test_tip_deep_inside_a_mesh_is_a_collision():
    ico = trimesh.creation.icosphere(subdivisions=2, radius=0.04)
    shape = Shape("mesh", [0.0, 0.0, -0.1], vertices=np.asarray(ico.vertices), faces=np.asarray(ico.faces))
    world = CollisionWorld([shape], np.array([0.0]), ToolModel(shaft=False), dim=3)
    inside = np.tile([0.0, 0.0, -0.1], (31, 1))  # 4 cm from every triangle, but inside
    assert world.check(inside).collides
    outside = inside + np.array([0.1, 0.0, 0.0])
    result = world.check(outside)
    assert not result.collides
    np.testing.assert_allclose(result.min_clearance, 0.1 - 0.04 - 0.004, atol=2e-3)


@given(obstacle=shapes(), P=horizons())
def test_bounds_are_below_fcl_and_tight_for_primitives(obstacle, P):
    world = CollisionWorld([obstacle], np.array([0.002]), ToolModel(), dim=3)
    lb = world.lower_bounds(embed(P))
    for k in range(0, P.shape[0], 5):
        for part in (0, 1):
            exact = world.clearance(part, P[k], 0)
            assert lb[part, k, 0] <= exact + 1e-12
            if exact > 0:  # (in contact both are clipped at minus the margin)
                # FCL's GJK for capsule-box is good to ~0.1 mm (an axis-flipped capsule can read 55 um far)
                assert exact - lb[part, k, 0] < 1e-4



def test_the_broad_phase_bounds_only_near_obstacles_and_still_finds_the_contact():
    rng = np.random.default_rng(5)
    centres = np.column_stack([rng.uniform(0.2, 1.4, 300), rng.uniform(-0.6, 0.6, 300), np.full(300, -0.1)])
    far = [Shape("sphere", c, [0.01, 0, 0]) for c in centres]
    near = Shape("box", [0.02, 0.0, -0.1], [0.005, 0.005, 0.005])
    P = np.column_stack([np.linspace(-0.05, 0.05, 31), np.zeros(31), np.full(31, -0.1)])
    for dim, tool in ((3, ToolModel()), (2, ToolModel(shaft=False))):
        shapes = [*far[:150], near, *far[150:]]
        Pd = P if dim == 3 else P[:, :2]
        if dim == 2:
            shapes = [Shape(s.kind, np.append(s.centre[:2], 0.0), s.dims) for s in shapes]
        world = CollisionWorld(shapes, np.full(301, 0.002), tool, dim)
        found = world.near(np.column_stack([Pd, np.zeros(31)]) if dim == 2 else Pd)
        assert 150 in found and found.shape[0] < 20  # the near box and a few, not 301
        hit = world.check(Pd)
        assert hit.collides and hit.collision_obstacle == 150
        alone = CollisionWorld([shapes[150]], np.full(1, 0.002), tool, dim).check(Pd)
        assert (hit.first_collision, hit.min_clearance) == (alone.first_collision, alone.min_clearance)
        world.move(150, np.array([0.02, 0.5, -0.1 if dim == 3 else 0.0]))  # out of the way: the tree follows
        assert not world.check(Pd).collides


def _sampled_shaft_clearance(shape: Shape, p: np.ndarray, tool: ToolModel, margin: float) -> float:
    """The shaft (the segment from the origin to p, plus its radius) against a primitive, by sampling the
    segment at 20001 points (within ~5 um of the exact distance) and FCL's point-versus-shape distances."""
    obj = fcl.CollisionObject(fcl_geometry(shape), fcl.Transform(shape.centre))
    point = fcl.Sphere(1e-9)

    def dist(q):
        return max(fcl.distance(obj, fcl.CollisionObject(point, fcl.Transform(q)), fcl.DistanceRequest(),
                                fcl.DistanceResult()), 0.0)

    along = np.linspace(0.0, 1.0, 2001)[:, None] * p
    coarse = np.array([dist(q) for q in along])
    k = int(np.argmin(coarse))  # refine around the coarse minimum (the distance is convex along the segment)
    lo, hi = max(k - 1, 0) / 2000, min(k + 1, 2000) / 2000
    fine = min(dist(t * p) for t in np.linspace(lo, hi, 401))
    return max(min(fine, coarse[k]) - tool.shaft_radius, 0.0) - margin


@given(obstacle=shapes(), P=horizons(), margin=st.floats(0.0, 0.01))
def test_closed_form_clearances_are_exact(obstacle, P, margin):
    """The tool against axis-aligned primitives is answered without FCL's narrow phase: the tip's clearance
    equals FCL's (FCL objects of the test's own); the shaft's equals the segment sampled densely against FCL's
    point distances (FCL's own capsule reads up to ~0.1 mm far when the shaft is nearly vertical)."""
    tool = ToolModel()
    world = CollisionWorld([obstacle], np.array([margin]), tool, dim=3)
    for p in P[::10]:
        tip = fcl.CollisionObject(fcl.Sphere(tool.tip_radius), fcl.Transform(p))
        obj = fcl.CollisionObject(fcl_geometry(obstacle), fcl.Transform(obstacle.centre))
        want = max(fcl.distance(obj, tip, fcl.DistanceRequest(), fcl.DistanceResult()), 0.0) - margin
        np.testing.assert_allclose(world.clearance(0, p, 0), want, atol=1e-7)
        np.testing.assert_allclose(world.clearance(1, p, 0), _sampled_shaft_clearance(obstacle, p, tool, margin),
                                   atol=2e-6)
