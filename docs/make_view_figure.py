"""Make ``docs/view_top.png``: a top view of what ``wary view`` serves, half-way through the cat/chair goal.

Runs ``wary sim`` (the cat/chair scene on the ``wary demo`` plane) and ``wary run`` as processes
with the model learned from ``examples/planar/demos`` (cached), and the view itself in this process
(:class:`wary.controller.view.node.ViewNode`, serving on a free port as ``wary view`` does). When the
motion is about half-way, the view is stopped and its scene entities and reward grid, the ones it
has just sent on ``/wary/scene`` and ``/wary/reward``, are drawn from above with matplotlib
(:mod:`wary.controller.view.top_view`).

    python docs/make_view_figure.py [-o docs/view_top.png] [--at 0.45]
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from pathlib import Path

import numpy as np
from wary.controller.client.controller import ControllerClient, wait_until
from wary.controller.client.processes import WaryProcess, free_tcp_port, loopback
from wary.controller.formats.plane import to_base
from wary.controller.formats.scene import load_scene
from wary.controller.learning.cache import cached_model
from wary.controller.tasks.demo import APPROACH_HEIGHT, DEMO_PLANE_ORIGIN, examples_root
from wary.controller.view.node import ViewNode, ViewSettings
from wary.controller.view.top_view import draw_top_view

TRAIL = 3.0  # s of trail


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", type=Path, default=Path(__file__).with_name("view_top.png"))
    ap.add_argument("--at", type=float, default=0.45, help="fraction of the nominal duration to draw at")
    args = ap.parse_args()
    model_dir, _ = cached_model(examples_root() / "demos", None)
    scene_file = examples_root() / "heldout" / "scenes" / "cat_chair.yaml"
    scene = load_scene(scene_file)
    origin = np.array(DEMO_PLANE_ORIGIN)
    po = [str(v) for v in DEMO_PLANE_ORIGIN]
    sim_port, ctl_port = free_tcp_port(), free_tcp_port()
    sim = WaryProcess("sim", "--scene", str(scene_file), "--plane-origin", *po, "--listen", loopback(sim_port),
                      name="sim")
    ctl = WaryProcess("run", "--model", str(model_dir), "--plane-origin", *po, "--listen", loopback(ctl_port),
                      "--connect", loopback(sim_port), name="run")
    client = node = thread = None
    try:
        sim.start()
        ctl.start()
        client = ControllerClient([loopback(sim_port), loopback(ctl_port)])
        if not wait_until(lambda: client.pose is not None and client.status is not None, 60):
            raise RuntimeError("the simulator or the controller did not start")
        node = ViewNode(ViewSettings(model_dir=str(model_dir), port=0, trail_seconds=TRAIL),
                        connect=[loopback(sim_port), loopback(ctl_port)])
        thread = threading.Thread(target=node.run, daemon=True)
        thread.start()
        if not client.enable_and_home(30):
            raise RuntimeError("the arm did not home")
        start, goal = (to_base(np.array(p), origin)[0] for p in (scene.start, scene.goal))
        for attempt in range(3):  # a loaded machine may stop the motion on a stale arm state: again from the start
            for target in (start + np.array([0.0, 0.0, APPROACH_HEIGHT]), start):
                if not client.move_to(target, 5e-4, 30):
                    raise RuntimeError("move_cp did not arrive")
            wait_until(lambda: client.status["arm_problem"] == "", 5)
            time.sleep(TRAIL)  # the trail then shows the motion alone, not the move onto the start
            client.send_goal(goal)
            if wait_until(lambda: client.status["state"] == "moving" and client.status["duration_s"]
                          and client.status["progress_s"] >= args.at * client.status["duration_s"], 30):
                break
            why = f"{client.status['state']}: {client.status['reason']}"
            if attempt == 2 or "stale" not in why:
                raise RuntimeError(f"the motion did not get there: {why}")
            print(f"again: {why}")
        time.sleep(0.1)
        node.stop()
        thread.join(5)
        entities = list(node.state.entities().values())
        progress = client.status["progress_s"]
        out = draw_top_view(args.output, entities, node.last_field,
                            f"wary view, {progress:.1f} s into the cat/chair goal: /wary/scene over /wary/reward")
        print(f"wrote {out} ({len(entities)} entities: {', '.join(sorted(e.id for e in entities))})")
    finally:
        if node is not None:
            node.stop()
            if thread is not None:
                thread.join(5)
            node.close()
        if client is not None:
            client.close()
        ctl.cleanup()
        sim.cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
