"""``wary sim --gui`` under a virtual display: the window opens and the keyboard drives the arm.

Needs ``xvfb-run`` and ``xdotool`` (Debian: ``apt-get install xvfb xdotool``); skipped without them.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest
from wary.sim.launch import free_tcp_port, kill_process_group

from tests.support.sim_harness import ArmClient, wait_until

pytestmark = [
    pytest.mark.integration,
    pytest.mark.skipif(
        not (shutil.which("xvfb-run") and shutil.which("xdotool")),
        reason="needs xvfb-run and xdotool",
    ),
]


def test_keyboard_homes_and_moves_the_tool(tmp_path):
    endpoint = f"tcp/127.0.0.1:{free_tcp_port()}"
    log = open(tmp_path / "gui.log", "wb")
    display_file = tmp_path / "display"
    # xvfb-run -a picks a free display; the inner shell writes it (and its auth file) down
    proc = subprocess.Popen(
        ["xvfb-run", "-a", "-s", "-screen 0 800x600x24", "sh", "-c",
         f'echo "$DISPLAY $XAUTHORITY" > {display_file}; '
         f'exec "{sys.executable}" -m wary sim --gui --listen {endpoint}'],
        stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, start_new_session=True,
    )  # fmt: skip
    client = None
    try:
        client = ArmClient(endpoint)
        assert client.wait_poses(1, timeout=40.0), (tmp_path / "gui.log").read_text(
            errors="replace"
        )
        display, xauthority = display_file.read_text().split()
        env = dict(os.environ, DISPLAY=display, XAUTHORITY=xauthority)

        def xdo(*args):
            return subprocess.run(
                ["xdotool", *args], env=env, capture_output=True, text=True, timeout=10
            )

        assert wait_until(
            lambda: xdo("search", "--name", "Bullet").stdout.strip() != "", 20.0, period=0.5
        )
        win = xdo("search", "--name", "Bullet").stdout.split()[0]

        def homed_after_h():  # a window that has just appeared may miss the first key press
            xdo("key", "--window", win, "h")
            return wait_until(lambda: client.state is not None and client.state.is_homed, 1.0)

        assert wait_until(homed_after_h, 15.0, period=0.0), client.state
        assert wait_until(lambda: not client.state.is_busy, 5.0)
        before = client.position()
        xdo("keydown", "--window", win, "Right")
        time.sleep(1.0)
        xdo("keyup", "--window", win, "Right")
        time.sleep(0.5)
        moved = client.position() - before
        assert moved[0] > 0.005 and abs(moved[1]) < 1e-3, moved
        assert np.isclose(moved[2], 0.0, atol=1e-3)
    finally:
        if client is not None:
            client.close()
        kill_process_group(proc)
        log.close()
