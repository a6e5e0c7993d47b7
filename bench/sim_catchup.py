"""Benchmark the simulator loop's catch-up on a loaded machine: ``measured_cp`` gaps with and without batches.

Prints one JSON object. In this process, the sweep scene's world (``examples/sweep/scene.yaml``:
the brush pressing on the table, loose crumbs and the vase; the real PyBullet world and arm
behaviour of ``wary sim``) is driven by ``sim/loop.run_loop`` at 1 kHz physics and 500 Hz
publishing, the arm moving the brush slowly back and forth over the table, while ``--burners``
processes spin (default 2: every core of a 2-core machine is contended, as when ``wary run``
and a test suite share it). Each publish encodes what ``wary sim`` puts on the wire (two
PoseStamped and a JointState, ``controller/wire/codec.py``) without sending it. Two policies, in
alternating rounds of ``--seconds`` each (``--rounds``):

* ``budget``: the loop as shipped, physics steps for at most ``sim/loop.CATCHUP_BUDGET`` (8 ms)
  between two looks at the publishers;
* ``unbudgeted``: the loop before (the baseline, ``budget=math.inf``): a backlog run back to back,
  up to ``MAX_CATCHUP_STEPS`` (50) steps.

Figures per policy (medians over its rounds): gaps between consecutive publishes (p50, p99, max,
ms), how many exceeded 25 ms and 50 ms (``wary run``'s default staleness limit), the publish rate,
the overruns (backlogs of more than 50 steps given up), and ``ratios`` budget / unbudgeted.

    python bench/sim_catchup.py [--seconds 10] [--rounds 2] [--burners 2]
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import sys
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _burn() -> None:
    while True:
        pass


class SweepWorldNode:
    """A :class:`wary.sim.loop.Paced` node over the sweep scene's real world; publishing only encodes."""

    def __init__(self):
        from wary.controller.formats.plane import to_base
        from wary.controller.formats.scene import load_scene
        from wary.sim import kinematics as kin
        from wary.sim.layout import layout_scene
        from wary.sim.world import World

        scene_file = ROOT / "examples" / "sweep" / "scene.yaml"
        scene = load_scene(scene_file)
        self.origin = np.array(scene.plane_origin, float)
        self.kin, self.to_base = kin, to_base
        layout = layout_scene(scene, plane_origin=tuple(self.origin))
        q0 = kin.inverse_kinematics(to_base(np.array([[-0.03, 0.05]]), self.origin)[0], kin.HOME_JOINTS[3:]).q
        self.world = World(layout, q0=q0)
        self.q_target = q0
        self.physics_steps = 0
        self.overruns = 0
        self.viewer = None
        self.published: list[float] = []
        self.t_start = time.monotonic()

    def process_inbox(self, now: float) -> None:
        # the brush goes back and forth along y at x = -30 mm (clear of the crumbs), 20 mm/s
        y = 0.05 * np.cos(0.4 * (now - self.t_start))
        target = self.to_base(np.array([[-0.03, y]]), self.origin)[0]
        self.q_target = self.kin.inverse_kinematics(target, self.q_target[3:]).q

    def physics_step(self, now: float) -> None:
        self.world.joint_state()  # read each step, as wary sim's arm behaviour does
        self.world.set_joint_targets(self.q_target)
        self.world.step()
        self.physics_steps += 1

    def publish_joints(self) -> None:
        from wary.controller.wire import codec

        q, qd = self.world.joint_state()
        stamp = time.time()
        for _ in range(2):
            pos, rot = self.kin.tip_pose_rows(q)
            codec.encode_pose_stamped(codec.PoseStamped(np.array(pos), self.kin.rotation_rows_to_quaternion(rot),
                                                        stamp, "PSM1_base"))
        codec.encode_joint_state(codec.JointState(self.kin.JOINT_NAMES, q, qd, (), stamp, ""))
        self.published.append(time.monotonic())

    def publish_state(self) -> None:
        pass

    def publish_obstacles(self) -> None:
        pass

    def publish_status(self) -> None:
        pass

    def arm_status(self) -> object:
        return "ENABLED"

    def teleop(self, dt: float) -> None:
        pass


def _round(node: SweepWorldNode, seconds: float, budget: float) -> dict:
    from wary.sim.loop import run_loop

    node.published.clear()
    node.overruns = 0
    node.physics_steps = 0  # run_loop counts the steps from its t0
    t0 = time.monotonic()
    run_loop(node, dt=0.001, rate=500.0, stop=threading.Event(), t0=t0, duration=seconds, budget=budget)
    gaps = np.diff(np.array(node.published)) * 1000.0
    return {"gap_p50_ms": float(np.median(gaps)), "gap_p99_ms": float(np.percentile(gaps, 99)),
            "gap_max_ms": float(gaps.max()), "gaps_over_25ms": int(np.sum(gaps > 25.0)),
            "gaps_over_50ms": int(np.sum(gaps > 50.0)), "publish_hz": len(node.published) / seconds,
            "physics_hz": node.physics_steps / seconds, "overruns": node.overruns}


def main() -> int:
    from wary.sim.loop import CATCHUP_BUDGET

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--burners", type=int, default=2)
    args = ap.parse_args()
    node = SweepWorldNode()
    for _ in range(300):  # the brush settles onto the table
        node.physics_step(time.monotonic())
    ctx = multiprocessing.get_context("spawn")
    burners = [ctx.Process(target=_burn, daemon=True) for _ in range(args.burners)]
    for b in burners:
        b.start()
    rounds: dict[str, list[dict]] = {"budget": [], "unbudgeted": []}
    try:
        time.sleep(0.5)
        for _ in range(args.rounds):
            rounds["budget"].append(_round(node, args.seconds, CATCHUP_BUDGET))
            rounds["unbudgeted"].append(_round(node, args.seconds, math.inf))
    finally:
        for b in burners:
            b.terminate()
        node.world.close()
    phases = {k: {f: round(float(np.median([r[f] for r in v])), 3) for f in v[0]} for k, v in rounds.items()}
    ratios = {f: round(phases["budget"][f] / phases["unbudgeted"][f], 3) if phases["unbudgeted"][f] else None
              for f in ("gap_p99_ms", "gap_max_ms", "publish_hz", "physics_hz")}
    print(json.dumps({"machine": {"cpus": os.cpu_count(), "burners": args.burners,
                                  "loadavg_1min": round(os.getloadavg()[0], 2)},
                      "seconds": args.seconds, "rounds": args.rounds, "phases": phases, "ratios": ratios,
                      "every_round": rounds}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
