"""From perceived obstacles to the solver's obstacle terms, once per control step.

Each obstacle (a class label, a position and optionally a detected size) is resolved in the class
catalogue (unknown labels get the default class), given a
:class:`~wary.controller.geometry.shapes.Shape`, and turned into a reward term for the solver's
:class:`~wary.controller.problem.obstacle_set.ObstacleSet`. Every control step,
:meth:`HorizonObstacles.build` takes the tool positions the previous plan predicts for the horizon
and linearises the features there:

* a Gaussian or keep-out term gets, per horizon step, the anchor of its shape-aware feature (the
  nearest point of the geometry to the predicted position; see
  :mod:`wary.controller.geometry.features`); the solver then evaluates the compiled kernel on
  ``x - anchor`` in every iteration;
* a ``KIND_QUADRATIC`` term (a third-party plugin's Python ``evaluate``) is evaluated once at the
  predicted feature ``f0``; its gradient and PSD-projected Hessian fill ``quad_g``/``quad_H`` and
  its anchor is the predicted position itself, so the solver's feature ``x - anchor`` is the offset
  ``f - f0`` from the linearisation point, as :func:`wary.controller.problem.reward.obstacle_term` expects.

No FCL call happens inside solver iterations: primitives are closed form and meshes take at most
``fcl_budget`` FCL queries per step in total.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from wary.controller.base.checks import check_array, check_dim
from wary.controller.base.errors import WaryError
from wary.controller.geometry.clearance import KIND_CODES
from wary.controller.geometry.collision import CollisionWorld, HorizonCheck, ToolModel
from wary.controller.geometry.features import (
    NearestPoints,
    anchors_from_nearest,
    radial_anchors,
    tiebreak_anchors,
    way_round,
)
from wary.controller.geometry.shapes import embed, rotation_of
from wary.controller.geometry.surface_anchors import FEATURE_CODES, SURFACE, primitive_anchors
from wary.controller.problem.obstacle_set import ObstacleSet
from wary.controller.problem.path_frame import path_frames, to_world
from wary.controller.problem.reward import KIND_GAUSSIAN, KIND_KEEPOUT, KIND_QUADRATIC
from wary.controller.problem.shaft import instrument_kinds

if TYPE_CHECKING:
    from wary.obstacle_classes.catalogue import ClassCatalogue

# Below this value (cost units) a Gaussian term is negligible: the influence radius where exact
# mesh distances stop being worth an FCL query.
NEGLIGIBLE = 1e-6
# the share of a new linearisation in each build's shape-aware anchors, per model step (see _relaxed)
ANCHOR_RELAX = 0.5


class PluginOutputError(WaryError, ValueError):
    """A plugin's ``evaluate`` returned arrays of the wrong shape or non-finite values."""


@dataclass(frozen=True)
class SceneObstacle:
    """One perceived obstacle.

    Parameters
    ----------
    label: its class name (as perception reports it).
    position: (d,) centre, m, in the arm base frame.
    size: (3,) detected bounding-box extents (in the object's axes), m, or None.
    orientation: (4,) the object's orientation in the arm base frame, a unit quaternion
        ``[x, y, z, w]``, or None (the base frame's axes).
    """

    label: str
    position: np.ndarray
    size: np.ndarray | None = None
    orientation: np.ndarray | None = None


def object_frame(rotation: np.ndarray | None, dim: int) -> np.ndarray:
    """The object's axes (d, d) as the columns of a frame in task coordinates.

    ``rotation`` (3, 3) the object's axes in the base frame (None: the base frame's). A planar
    task (``dim`` 2) takes the rotation about z that brings x onto the object's x axis projected on
    the plane (its y axis' when x is vertical): a planar task sees only the object's yaw.
    """
    R = np.eye(3) if rotation is None else np.asarray(rotation, float)
    if dim == 3:
        return R.copy()
    axis = R[:2, 0] if np.linalg.norm(R[:2, 0]) > 1e-6 else R[:2, 1]
    c, s = axis / np.linalg.norm(axis)
    return np.array([[c, -s], [s, c]])


def influence_radius(kind: int, weight: float, precision: np.ndarray, margin: float) -> float:
    """Distance (m) from the anchor beyond which a term is negligible (np.inf if unknown)."""
    if kind == KIND_GAUSSIAN:
        lam = float(np.linalg.eigvalsh(precision).min())
        ratio = abs(weight) / NEGLIGIBLE
        return float(np.sqrt(np.log(ratio) / lam)) if ratio > 1.0 and lam > 0 else 0.0
    if kind == KIND_KEEPOUT:
        return float(margin)
    return np.inf


def psd_project(H: np.ndarray) -> np.ndarray:
    """Nearest symmetric PSD matrices (n, d, d) of square matrices (n, d, d): negative eigenvalues clipped."""
    S = 0.5 * (H + np.swapaxes(H, -1, -2))
    w, V = np.linalg.eigh(S)
    return np.einsum("...ij,...j,...kj->...ik", V, np.maximum(w, 0.0), V)


class HorizonObstacles:
    """Builds each control step's :class:`ObstacleSet` from scene obstacles, the class catalogue and the previous plan.

    Parameters
    ----------
    obstacles: the scene's obstacles (n).
    catalogue: a :class:`wary.obstacle_classes.catalogue.ClassCatalogue`.
    dim: 2 or 3, the task's dimension.
    horizon: H; :meth:`build` takes H+1 predicted positions.
    fcl_budget: the most FCL queries per control step for mesh features (shared by all meshes).
    tool: the tool's collision geometry, for :meth:`check`; in 3-D with its shaft, the repelling centre terms
        of classes with ``instrument: true`` are evaluated at the instrument's point nearest the object's
        centre (``SHAFT_FLAG``).
    shaft_terms: False keeps every 3-D term at the tip (the tip-only problem, for comparison).
    use_detected_size: let a detected bounding box give shape to classes without geometry.
    """

    def __init__(
        self,
        obstacles: Sequence[SceneObstacle],
        catalogue: ClassCatalogue,
        dim: int,
        horizon: int,
        *,
        fcl_budget: int = 24,
        tool: ToolModel | None = None,
        use_detected_size: bool = True,
        shaft_terms: bool = True,
    ):
        self.dim = check_dim("dim", dim)
        self.horizon = int(horizon)
        self.fcl_budget = int(fcl_budget)
        self.obstacles = list(obstacles)
        self.entries = [catalogue.resolve(o.label) for o in self.obstacles]
        self.shapes = []
        self.rotations: list[np.ndarray | None] = []  # each object's axes (3, 3), None: the base frame's
        for ob, entry in zip(self.obstacles, self.entries, strict=True):
            pos = check_array(f"obstacle {ob.label!r} position", ob.position, (dim,))
            size = None
            if ob.size is not None and use_detected_size:
                size = check_array(f"obstacle {ob.label!r} size", ob.size, (3,))
                if np.any(size <= 0):
                    size = None  # an empty bounding box carries no shape information
            rotation = None if ob.orientation is None else rotation_of(ob.orientation)
            self.rotations.append(rotation)
            self.shapes.append(entry.shape(pos, size, rotation))
        self.terms = [e.term(dim) for e in self.entries]
        self.frames = np.broadcast_to(np.eye(dim), (len(self.terms), dim, dim)).copy()
        self.feature = [e.spec.feature for e in self.entries]
        # centre and push features are anchored at (or across) the object's centre, not at its surface
        self.centre_feature = np.array([f in ("centre", "push") for f in self.feature], bool)
        # m behind the centre along the path frame's first axis; m to either side of it (push only)
        self.standoff = np.array([e.spec.standoff if f in ("centre", "push") else 0.0
                                  for e, f in zip(self.entries, self.feature, strict=True)], float)
        self.catch = np.array([e.spec.catch if f == "push" else 0.0
                               for e, f in zip(self.entries, self.feature, strict=True)], float)
        n = len(self.entries)
        self.kind = np.array([t.kind for t in self.terms], np.int64)
        self.weight = np.array([t.weight for t in self.terms], float)
        self.local_precision = np.array([t.precision for t in self.terms], float).reshape(n, dim, dim)
        self.precision = self.local_precision.copy()
        for o, term in enumerate(self.terms):
            if term.frame == "object":  # the covariance is in the object's own axes
                self.frames[o] = object_frame(self.rotations[o], dim)
                self.precision[o] = to_world(self.local_precision[o], self.frames[o])
        self.margin = np.array([t.margin for t in self.terms], float)
        self.reach = np.array(
            [influence_radius(t.kind, t.weight, t.precision, t.margin) for t in self.terms], float
        )
        self.nearest = NearestPoints(self.shapes)
        # the surface and radial features of primitives: one compiled pass per build (surface_anchors)
        self._primitive = np.array([not c and sh.kind != "mesh" for c, sh in
                                    zip(self.centre_feature, self.shapes, strict=True)], bool)
        self._primitive_rows = np.flatnonzero(self._primitive).astype(np.int64)
        self._kind_codes = np.array([KIND_CODES.get(sh.kind, -1) for sh in self.shapes], np.int64)
        self._dims = np.array([sh.dims for sh in self.shapes], float).reshape(n, 3)
        self._centres = np.array([sh.centre for sh in self.shapes], float).reshape(n, 3)
        self._axes = np.array([np.eye(3) if r is None else r for r in self.rotations], float).reshape(n, 3, 3)
        self._feature_codes = np.array([FEATURE_CODES.get(f, SURFACE) for f in self.feature], np.int64)
        # the nominal's direction where it passes each object and the way round it (set by orient):
        # the surface feature's tie-break for a face met head-on (features.tiebreak_anchors)
        self.along = np.zeros((n, 3))
        self.side = np.zeros((n, 3))
        self._prev_anchors: np.ndarray | None = None  # the last build's anchors (H+1, n, d), for _relaxed
        margins = np.array([e.spec.safety_margin for e in self.entries], float)
        checked = np.array([e.spec.collision_check for e in self.entries], bool)
        tool = tool or ToolModel()
        self.world = CollisionWorld(self.shapes, margins, tool, dim, checked=checked)
        # At the instrument (a class with instrument: true, problem/shaft.instrument_kinds): a term on the object's
        # centre, whose anchor is a fixed point, so that the instrument's point nearest it is well defined. A
        # surface or radial feature's anchor is the geometry's point nearest the tip (linearised at the tip every
        # tick) and a push anchor follows the tip across the path: those stay at the tip.
        at_instrument = np.array([dim == 3 and tool.shaft and shaft_terms and e.spec.instrument and f == "centre"
                                  for e, f in zip(self.entries, self.feature, strict=True)], bool)
        self.set_kind = instrument_kinds(self.kind, self.weight, at_instrument)
        self.fcl_calls = 0

    @property
    def count(self) -> int:
        return len(self.entries)

    def move(self, index: int, position: np.ndarray) -> None:
        """Move obstacle ``index`` to ``position`` (d,), m, keeping its FCL objects (no BVH rebuild).

        Every FCL object sits at the identity in its obstacle's own frame, so a move only changes
        the centre that tool positions are expressed against.
        """
        pos = check_array("position", position, (self.dim,))
        shape = replace(self.shapes[index], centre=embed(pos))
        self.shapes[index] = shape
        self.obstacles[index] = replace(self.obstacles[index], position=pos)
        self.nearest.shapes[index] = shape
        self._centres[index] = shape.centre
        self.world.move(index, shape.centre)
        self._prev_anchors = None  # anchors of the old place must not linger

    def orient(self, path: np.ndarray) -> None:
        """Turn path-frame terms into the arm's axes along a nominal path (K+1, d), m.

        Terms whose class gives its covariance in the path frame (``frame: path``) get the frame
        of the nominal path where it passes the obstacle; world-frame terms are unchanged.
        """
        pos = np.array([s.centre[: self.dim] for s in self.shapes]).reshape(self.count, self.dim)
        frames = path_frames(path, pos)
        for o, term in enumerate(self.terms):
            if term.frame == "path":
                self.frames[o] = frames[o]
                self.precision[o] = to_world(self.local_precision[o], frames[o])
            self.along[o] = embed(frames[o][:, 0])
            across = embed(frames[o][:, 1])  # a planar task goes round in its plane, whatever the object
            self.side[o] = way_round(self.shapes[o], self.along[o], across) if self.dim == 3 else across

    def centre_anchors(self) -> np.ndarray:
        """(n, d) m: each obstacle's centre, moved ``standoff`` behind it along its path frame's first axis."""
        c = np.array([s.centre[: self.dim] for s in self.shapes], float).reshape(self.count, self.dim)
        return c - self.standoff[:, None] * self.frames[:, :, 0]

    def build(self, predicted: np.ndarray, shift: float | None = None) -> ObstacleSet:
        """The horizon's obstacle terms, linearised at predicted tool positions (H+1, d), m.

        ``shift``: model steps since the previous build (1 in a closed loop of model steps,
        :meth:`obstacles_at`; the elapsed fraction of a step between two ticks of the service);
        None (the default, a new stream) builds afresh, with no relaxation (:meth:`_relaxed`).
        """
        H1, d = self.horizon + 1, self.dim
        X0 = check_array("predicted", predicted, (H1, d))
        P = embed(X0)
        n = self.count
        anchors = np.empty((H1, n, d))
        quad_g = np.zeros((H1, n, d))
        quad_H = np.zeros((H1, n, d, d))
        meshes = [o for o, s in enumerate(self.shapes) if s.kind == "mesh" and not self.centre_feature[o]]
        per_mesh = max(1, self.fcl_budget // max(1, len(meshes)))
        calls = 0
        centres = self.centre_anchors()
        if self._primitive_rows.shape[0]:
            near = np.empty((H1, n, 3))
            primitive_anchors(np.ascontiguousarray(P, float), self._primitive_rows, self._kind_codes, self._dims,
                              self._centres, self._axes, self._feature_codes, self.along, self.side, near)
        for o in range(n):
            if self._primitive[o]:
                a = near[:, o]
            elif self.centre_feature[o]:
                a = np.broadcast_to(embed(centres[o]), (H1, 3))
                if self.catch[o] > 0:  # push: the nearest point of the segment across the path
                    e2 = embed(self.frames[o][:, 1])
                    u = np.clip((P - a) @ e2, -self.catch[o], self.catch[o])
                    a = a + u[:, None] * e2
            else:
                s, phi, c = self.nearest.horizon(o, P, float(self.reach[o]), per_mesh)
                calls += c
                if self.feature[o] == "radial":
                    a = radial_anchors(P, phi, self.shapes[o].centre)
                elif self.along[o].any():
                    a = tiebreak_anchors(P, s, phi, self.shapes[o].centre, self.along[o], self.side[o])
                else:
                    a = anchors_from_nearest(P, s, phi)
            a = a[:, :d]
            if self.kind[o] != KIND_QUADRATIC:
                anchors[:, o] = a
                continue
            term = self.terms[o]
            f0 = X0 - a
            out = term.evaluate(np.ascontiguousarray(f0))
            name = term.plugin.name if term.plugin is not None else "?"
            try:
                g = check_array(f"plugin {name!r} gradient", out[1], (H1, d))
                Hq = check_array(f"plugin {name!r} Hessian", out[2], (H1, d, d))
            except WaryError as exc:
                raise PluginOutputError(str(exc)) from None
            anchors[:, o] = X0
            quad_g[:, o] = g
            quad_H[:, o] = psd_project(Hq)
        self.fcl_calls = calls
        anchors = self._relaxed(anchors, shift)
        return ObstacleSet(self.set_kind, self.weight, self.precision, self.margin, anchors, quad_g, quad_H)

    def _relaxed(self, anchors: np.ndarray, shift: float | None) -> np.ndarray:
        """The shape-aware anchors (H+1, n, d) blended with the previous build's, advanced by ``shift`` steps.

        The anchors of a surface or radial feature are linearised at the previous plan's positions,
        so a plan that turns one way moves them, and the next plan turns back: near a face the
        commanded acceleration flips sign every step (a period-2 oscillation of the linearisation;
        measured on a face met head-on and a tall cylinder: 8 to 15 sign changes a second without this,
        3 to 5 with it, ``tests/test_head_on.py``). Each build keeps ``(1 - ANCHOR_RELAX) ** shift`` of
        the previous anchors (the same time constant whatever the tick rate); centre, push and plugin
        terms, whose anchors do not follow the plan that way, are left as built. A blend of two nearest
        points of a convex shape lies on or inside it, so the feature is at most slightly longer than
        the distance; the FCL check is what keeps the tool out.
        """
        prev = self._prev_anchors
        self._prev_anchors = None
        relax = np.array([not c and k != KIND_QUADRATIC for c, k in zip(self.centre_feature, self.kind, strict=True)],
                         bool)
        if shift is not None and prev is not None and prev.shape == anchors.shape and relax.any():
            keep = (1.0 - ANCHOR_RELAX) ** max(float(shift), 0.0)
            advanced = shift_rows(prev, float(shift))
            anchors = anchors.copy()
            anchors[:, relax] = (1.0 - keep) * anchors[:, relax] + keep * advanced[:, relax]
        self._prev_anchors = anchors.copy()
        return anchors

    def obstacles_at(self, initial: np.ndarray) -> Callable[[int, np.ndarray | None], ObstacleSet]:
        """An ``obstacles_at(k, previous_plan_X)`` for :func:`wary.controller.mpc.closed_loop.run`.

        Parameters
        ----------
        initial: (H+1, d) positions to linearise at before there is a plan (e.g. the reference window), m.
        """
        first = check_array("initial", initial, (self.horizon + 1, self.dim))

        def at(k: int, plan: np.ndarray | None) -> ObstacleSet:
            if plan is None:
                return self.build(first)
            return self.build(predicted_from_plan(plan, self.dim), shift=1.0)  # one model step later

        return at

    def check(self, positions: np.ndarray) -> HorizonCheck:
        """FCL safety check of planned tool positions (H+1, d): first colliding step, minimum clearance."""
        return self.world.check(positions)


def shift_rows(rows: np.ndarray, shift: float) -> np.ndarray:
    """``rows`` (H+1, ...) advanced by ``shift`` (>= 0) steps: row k is row k + shift, linearly interpolated,
    the last row held beyond the end."""
    n = rows.shape[0]
    idx = np.arange(n) + shift
    lo = np.minimum(np.floor(idx).astype(np.int64), n - 1)
    hi = np.minimum(lo + 1, n - 1)
    w = np.clip(idx - np.floor(idx), 0.0, 1.0).reshape((n,) + (1,) * (rows.ndim - 1))
    w = np.where((lo == n - 1).reshape(w.shape), 0.0, w)
    return (1.0 - w) * rows[lo] + w * rows[hi]


def predicted_from_plan(plan_X: np.ndarray, dim: int) -> np.ndarray:
    """The previous plan's positions advanced one step (H+1, d): step h of the new horizon is h+1 of the old."""
    p = np.asarray(plan_X, float)[:, :dim]
    return np.concatenate([p[1:], p[-1:]], axis=0)
