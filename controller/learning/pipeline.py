"""``wary learn``: demonstrations -> nominal skill -> per-class reward -> a model.

1. Obstacle-free demonstrations are denoised into one principal curve (NLPCA, or the time-aligned
   mean as the ablation) and a DMP (or DS-GMR) is fitted to it.
2. Every demonstration with obstacles becomes an IOC data point: the closed-loop controller starts
   at its first sample and follows the skill rolled out for its start, goal and duration.
3. Each class is fitted on the demonstrations that show only that class (grid, then robust
   Levenberg-Marquardt on exact closed-loop Jacobians); if some demonstrations mix classes, a
   final joint refinement fits all classes on all demonstrations together.
4. The default class (for unknown labels) is the repelling class demonstrated with the largest
   clearance.

**Attracting classes.** A class whose demonstrations go *towards* its objects (an object the task
is to push: the person brings the tool onto it) is learned with a negative weight: its Gaussian term
attracts. Which classes attract is inferred from the demonstrations (:func:`response_signs`: the
demonstrated paths pass closer to the object than the nominal skill does, by more than
``ATTRACT_THRESHOLD`` at the median) unless ``LearnOptions.attract`` names them.

**Standoffs.** A class with a ``standoff`` (e.g. where a tool's face meets the object it pushes)
is learned with its term centred that far behind the object along the nominal path, the same
anchor the controller uses (:meth:`wary.controller.obstacles.terms.HorizonObstacles.centre_anchors`),
and the model's class file records it. Standoffs come from the class catalogue (built-ins, plugins
and the caller's ``class_dirs``) unless ``LearnOptions.standoff`` gives them. A class the catalogue
gives ``feature: push`` is fitted with that centre anchor and written with ``feature: push``; its
``catch`` (the lateral dead zone) comes from the catalogue and is not part of the fit.

**A task's own classes.** ``learn(..., class_dirs=...)`` adds class folders (a task's classes, which
the generic catalogue does not hold) to the catalogue the fit reads; the learned class files then
carry those classes' own keys (:func:`supplied_class_keys`: geometry, safety margin, collision check,
catch), so that the model runs the same wherever it is read, without the folders. A class no
folder defines is learned as before: built-ins give it their keys when the model is read.

**The demonstrations' own classes** (``DEMO_DIR/obstacle_classes/``, :mod:`.class_folder`) are the
last of those folders, and the model takes them along (learned classes carry their keys, the others
are copied). Before anything is fitted, the demonstrations are checked against the keep-out of each
class they name (:mod:`.keepout`), and the report says where each class's keys come from
(:mod:`.class_report`).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np
from wary.controller.base.errors import InputError
from wary.controller.formats.demonstrations import Demonstration
from wary.controller.ioc.fit import FitResult, Progress, fit, refine
from wary.controller.ioc.loss import DemoProblem, loss
from wary.controller.ioc.params import ParamLayout
from wary.controller.learning.options import LearnOptions
from wary.controller.model.files import CARRIED_KEYS
from wary.controller.model.types import ClassParams, ControllerSettings, Model
from wary.controller.problem.limits import Limits
from wary.controller.problem.path_frame import path_frames
from wary.controller.skill import DMP, DSGMR, principal_curve, time_aligned_mean

log = logging.getLogger(__name__)

ATTRACT_THRESHOLD = 0.001  # m: demonstrations this much closer than the nominal (median) attract


def learn_skill(demos: list[Demonstration], options: LearnOptions):
    """Fit the nominal skill to the obstacle-free demonstrations; returns (skill, curve)."""
    nominal = [(d.t - d.t[0], d.x) for d in demos if d.is_nominal]
    if not nominal:
        raise InputError("no obstacle-free demonstration: the nominal skill needs at least one",
                         file=demos[0].source.parent if demos[0].source else None)
    if options.denoise == "nlpca" and len(nominal) >= 2:
        curve = principal_curve(nominal, seed=options.seed)
    else:
        curve = time_aligned_mean(nominal)
    cls = {"dmp": DMP, "dsgmr": DSGMR}[options.skill]
    return cls.fit(curve.t, curve.x), curve


def settings_for(demos: list[Demonstration], options: LearnOptions) -> ControllerSettings:
    """The closed-loop controller: limits from the options and the demonstrations' extent."""
    d = demos[0].dim
    pts = np.concatenate([dm.x for dm in demos] + [np.array([o.position for o in dm.obstacles]).reshape(-1, d)
                                                     for dm in demos])
    lower = pts.min(axis=0) - options.workspace_margin
    upper = pts.max(axis=0) + options.workspace_margin
    limits = Limits(np.full(d, options.acc), np.full(d, options.vel), lower, upper)
    return ControllerSettings(options.horizon, options.dt, options.max_iter, options.tol, limits,
                              options.qv, options.ra)


def demo_problem(demo: Demonstration, skill, settings: ControllerSettings,
                 instrument: frozenset[str] = frozenset()) -> DemoProblem:
    """One demonstration as an IOC data point (start, goal and duration from the demonstration);
    ``instrument``: the classes whose terms act on the whole instrument (``instrument: true``)."""
    dt = settings.dt
    t = demo.t - demo.t[0]
    n_steps = int(np.floor(t[-1] / dt + 1e-9))
    ref = skill.rollout(demo.x[0], demo.x[-1], n_steps * dt, dt)
    times = np.arange(n_steps + 1) * dt
    target = np.column_stack([np.interp(times, t, demo.x[:, i]) for i in range(demo.dim)])
    s0 = np.concatenate([demo.x[0], np.zeros(demo.dim)])
    classes = tuple(o.class_name for o in demo.obstacles)
    positions = np.array([o.position for o in demo.obstacles], float).reshape(len(classes), demo.dim)
    tracks = track_frames = None
    if demo.motions:  # the obstacles' recorded motion, replayed by the IOC's closed loop at each step
        at = demo.t[0] + times
        tracks = np.stack([np.broadcast_to(positions[o], (len(times), demo.dim)) if demo.motion(o) is None
                           else demo.motion(o).at(at, positions[o]) for o in range(len(classes))], axis=1)
        track_frames = np.stack([path_frames(ref.x, p) for p in tracks])
    return DemoProblem(demo.name, s0, ref.x, ref.v, target, classes, positions, path_frames(ref.x, positions),
                       tracks, track_frames, tuple(c in instrument for c in classes))


def min_clearance(path: np.ndarray, position: np.ndarray) -> float:
    """Smallest distance (m) from a path (n, d) to a point obstacle (d,)."""
    return float(np.min(np.linalg.norm(path - position, axis=1)))


def catalogue_standoffs(classes: list[str], class_dirs: Sequence[str | Path] = ()) -> dict[str, float]:
    """The standoff (m) of each class the catalogue knows (built-ins, plugins, ``class_dirs``); 0 for the others."""
    from wary.obstacle_classes.catalogue import load_catalogue

    cat = load_catalogue(class_dirs=class_dirs)
    return {c: float(cat[c].spec.standoff) if c in cat and cat[c].spec.feature in ("centre", "push") else 0.0
            for c in classes}


def catalogue_features(classes: list[str], class_dirs: Sequence[str | Path] = ()) -> dict[str, str]:
    """The feature a learned class runs with: ``push`` if the catalogue's class of that name pushes, else ``centre``.

    A ``push`` class is learned with its centre anchor (the standoff point): the demonstrations do
    not show the pushed object moving, so its lateral dead zone (``catch``) is not part of the fit.
    ``class_dirs``: further class folders, as for :func:`catalogue_standoffs`.
    """
    from wary.obstacle_classes.catalogue import load_catalogue

    cat = load_catalogue(class_dirs=class_dirs)
    return {c: "push" if c in cat and cat[c].spec.feature == "push" else "centre" for c in classes}


def supplied_class_keys(classes: list[str], class_dirs: Sequence[str | Path]) -> dict[str, dict]:
    """Per class defined in ``class_dirs``, the keys of :data:`CARRIED_KEYS` its definition sets (YAML values).

    These go into the learned class files (:func:`wary.controller.model.files.class_document`), so
    that a model learned with a task's classes carries their shape and margins; a mesh geometry is
    written with its file's absolute path.
    """
    if not class_dirs:
        return {}
    from wary.obstacle_classes.catalogue import load_catalogue

    cat = load_catalogue(class_dirs=class_dirs)
    out = {}
    for c in classes:
        if c in cat and cat[c].origin == "supplied":
            spec = cat[c].spec
            dumped = spec.model_dump(mode="json", include=set(CARRIED_KEYS) & spec.model_fields_set)
            out[c] = {k: dumped[k] for k in CARRIED_KEYS if k in dumped}
    return out


def with_standoffs(problem: DemoProblem, standoffs: dict[str, float]) -> DemoProblem:
    """The problem with each obstacle's anchor moved its class's standoff behind it along its path frame."""
    s = np.array([standoffs.get(c, 0.0) for c in problem.classes], float)
    if not np.any(s) or problem.frames is None:
        return problem
    tracks = None if problem.tracks is None else problem.tracks - s[None, :, None] * problem.track_frames[:, :, :, 0]
    return replace(problem, positions=problem.positions - s[:, None] * problem.frames[:, :, 0], tracks=tracks)


def response_signs(problems: list[DemoProblem], classes: list[str],
                   attract: tuple[str, ...] | None = None) -> dict[str, float]:
    """+1 (repel) or -1 (attract) per class.

    With ``attract`` given, exactly those classes attract. Otherwise a class attracts when, over the
    demonstrations that show only that class, the median of (demonstrated minimum distance to the
    obstacle - the nominal rollout's minimum distance to it) is below ``-ATTRACT_THRESHOLD``: the
    person went towards the object rather than away from it.
    """
    if attract is not None:
        return {c: (-1.0 if c in attract else 1.0) for c in classes}
    out = {}
    for c in classes:
        diffs = [min_clearance(p.target, p.positions[0]) - min_clearance(p.ref_p, p.positions[0])
                 for p in problems if set(p.classes) == {c} and len(p.classes) == 1]
        out[c] = -1.0 if diffs and float(np.median(diffs)) < -ATTRACT_THRESHOLD else 1.0
    return out


def learn(demos: list[Demonstration], options: LearnOptions | None = None,
          progress: Progress | None = None, on_stage: Callable[[str], None] | None = None, *,
          class_dirs: Sequence[str | Path] = (), own_classes: bool = True) -> Model:
    """Learn a model from demonstrations (see the module docstring).

    ``class_dirs``: class folders besides the built-ins and plugins (a task's own classes); they shape
    the fit and the learned class files carry their keys (see the module docstring).
    ``own_classes``: use the demonstrations' own class folder, ``obstacle_classes/`` in the folder of
    the first demonstration, if there is one (:mod:`.class_folder`): the last layer of classes; the
    model carries its classes (learned or copied) and their meshes.

    Before fitting, the demonstrations are checked against the keep-out of every class they name
    (:func:`.keepout.check_keepouts`: a :class:`~.keepout.KeepOutError` names each class they pass
    inside). The training report says, per class, where its geometry and margin come from
    (:func:`.class_report.class_origins`, under ``classes.<name>.keys``).
    """
    from wary.controller.learning.class_folder import FOLDER, copied_classes, demo_class_folder
    from wary.controller.learning.class_report import class_origins
    from wary.controller.learning.keepout import check_keepouts
    from wary.obstacle_classes.catalogue import load_catalogue

    options = options or LearnOptions()
    stage = on_stage or (lambda _msg: None)
    t0 = time.perf_counter()
    source = demos[0].source.parent if demos and demos[0].source is not None else None
    folder = demo_class_folder(source) if own_classes else None
    class_dirs = [*class_dirs, *([folder] if folder is not None else [])]
    classes = sorted({o.class_name for dm in demos for o in dm.obstacles})
    unknown = sorted(set(options.attract or ()) - set(classes))
    if unknown:
        raise InputError(f"attract: no demonstration shows class {', '.join(map(repr, unknown))} "
                         f"(classes: {', '.join(classes) or 'none'})", field="attract")
    catalogue = load_catalogue(class_dirs=class_dirs)
    closest = check_keepouts([dm for dm in demos if not dm.is_nominal], catalogue,
                             source / FOLDER if source is not None else None)
    stage("nominal skill")
    skill, curve = learn_skill(demos, options)
    settings = settings_for(demos, options)
    d = demos[0].dim
    q = np.full(d, options.q)
    instrument = frozenset(c for c in classes if catalogue.resolve(c).spec.instrument)
    problems = [demo_problem(dm, skill, settings, instrument) for dm in demos if not dm.is_nominal]
    signs = response_signs(problems, classes, options.attract)
    standoffs = dict(options.standoff) if options.standoff is not None else catalogue_standoffs(classes, class_dirs)
    standoffs = {c: float(standoffs.get(c, 0.0)) for c in classes}
    problems = [with_standoffs(p, standoffs) for p in problems]
    fitted: dict[str, ClassParams] = {}
    report: dict = {"skill_seconds": round(time.perf_counter() - t0, 2), "classes": {}}
    for name in classes:
        own = [p for p in problems if set(p.classes) == {name}]
        if not own:
            continue
        response = "attract" if signs[name] < 0 else "repel"
        stage(f"class {name} ({response}): {len(own)} demonstrations")
        layout = ParamLayout(d, (name,))
        res: FitResult = fit(own, settings, layout, q, restarts=options.restarts, progress=progress,
                             signs=signs)
        fitted[name] = layout.unpack(res.theta, signs)[name]
        report["classes"][name] = {"demonstrations": len(own), "response": response,
                                   "standoff_m": standoffs[name], "rms_m": res.rms,
                                   "evaluations": res.evaluations, "seconds": round(res.seconds, 2)}
    missing = [c for c in classes if c not in fitted]
    mixed = [p for p in problems if len(set(p.classes)) > 1]
    if missing or mixed or (options.learn_q and problems):
        stage(f"joint refinement of {', '.join(classes)} on {len(problems)} demonstrations")
        layout = ParamLayout(d, tuple(classes), learn_q=options.learn_q)
        init = {c: fitted.get(c, ClassParams(10.0 * signs[c], np.eye(d) * 0.02**2)) for c in classes}
        theta, f = refine(problems, settings, layout, layout.pack(init, q), q, signs=signs, progress=progress,
                          label="joint")
        fitted = layout.unpack(theta, signs)
        q = layout.q_diag(theta, q)
        report["joint_rms_m"] = float(np.sqrt(f))
    clearances = {c: [] for c in classes}
    for dm in demos:
        for o in dm.obstacles:
            clearances[o.class_name].append(min_clearance(dm.x, np.array(o.position)))
    for c in classes:
        report["classes"].setdefault(c, {})["demonstrated_clearance_m"] = float(np.mean(clearances[c]))
    repel = [c for c in classes if signs[c] > 0]
    default_class = max(repel, key=lambda c: np.mean(clearances[c])) if repel else None
    all_layout = ParamLayout(d, tuple(classes))
    if problems and classes:
        report["rms_m"] = float(np.sqrt(loss(problems, settings, all_layout, all_layout.pack(fitted), q,
                                             signs=signs)))
    report["seconds"] = round(time.perf_counter() - t0, 2)
    report["skill"] = options.skill
    report["denoise"] = options.denoise if len([x for x in demos if x.is_nominal]) >= 2 else "mean"
    features = catalogue_features(classes, class_dirs)
    for c, f in features.items():
        report["classes"].setdefault(c, {})["feature"] = f
    for c, info in class_origins(classes, catalogue, closest).items():
        report["classes"].setdefault(c, {})["keys"] = info
    class_keys = supplied_class_keys(classes, class_dirs)
    files = None
    if folder is not None:
        files, class_keys = copied_classes(folder, catalogue, set(fitted), class_keys)
    return Model(skill, d, curve.duration, settings, q, fitted, default_class, demos[0].frame, report,
                 {c: v for c, v in standoffs.items() if v > 0}, {c: f for c, f in features.items() if f != "centre"},
                 class_keys or None, files or None)
