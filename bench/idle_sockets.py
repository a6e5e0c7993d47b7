"""Benchmark: how long a new session takes to open while 200 idle sockets attack the router.

The attack of issue 18 (finding 2): 200 idle TCP connections from one address to the router's
port, all closed and reopened every 8 s, against a real ``wary router --config
deploy/zenoh/router.json5`` in a private network namespace (``tests/support/idle_attack.py``;
needs root, ``unshare`` and ``nft``). A client with the shipped ``operator.json5`` opens a session
every 0.5 s for 40 s. Two runs, same attack, same start: the **baseline** is the router alone
(the configuration settings only), the other has ``deploy/firewall/wary-router.nft`` loaded.
A failed open counts as the time it took to fail (Zenoh's 10 s open timeout).

Prints ONE JSON object: per run the attempts, how many opened, the open time's median, p99 and
max (s), and the ratio of the firewall's p99 to the baseline's; plus the machine.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from wary.controller.wire.certs import DEFAULT_NAMES, make_dev_certs

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.support.idle_attack import namespace_available  # noqa: E402

DURATION_S = 40.0


def run(pki: Path, nft: Path | None) -> dict:
    cmd = ["unshare", "--net", sys.executable, "-m", "tests.support.idle_attack", "--pki", str(pki),
           "--sockets", "200", "--reopen", "8", "--duration", str(DURATION_S), "--every", "0.5"]
    if nft is not None:
        cmd += ["--nft", str(nft)]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=DURATION_S + 120, check=True)
    result = json.loads(done.stdout.strip().splitlines()[-1])
    took = np.array([a["took_s"] for a in result["attempts"]])
    return {
        "attempts": len(took),
        "opened": sum(a["ok"] for a in result["attempts"]),
        "open_s_median": round(float(np.median(took)), 3),
        "open_s_p99": round(float(np.percentile(took, 99)), 3),
        "open_s_max": round(float(took.max()), 3),
        "attacker_connections_reaching_zenoh": result["attacker_opened"],
        "firewall_resets": result["firewall_resets"],
    }


def main() -> int:
    why = namespace_available()
    if why:
        print(json.dumps({"skipped": why}))
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        pki = Path(tmp)
        make_dev_certs(pki / "certs", DEFAULT_NAMES)
        baseline = run(pki, None)
        firewall = run(pki, ROOT / "deploy" / "firewall" / "wary-router.nft")
    print(json.dumps({
        "attack": {"sockets": 200, "reopen_s": 8, "source": "one address", "duration_s": DURATION_S},
        "baseline_router_only": baseline,
        "with_firewall": firewall,
        "p99_ratio_firewall_to_baseline": round(firewall["open_s_p99"] / baseline["open_s_p99"], 4),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "system": platform.platform()},
    }))
    return 0


if __name__ == "__main__":
    sys.exit(main())
