"""``wary record`` as a real process, stopped the way a user stops it."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

from wary.sim.launch import kill_process_group


class Recorder:
    """``python -m wary record ...`` in its own process group, output to a file."""

    def __init__(self, tmp_path: Path, *args: str):
        self.log = tmp_path / f"record-{time.monotonic_ns()}.log"
        self._fh = open(self.log, "wb")  # closed in stop()
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "wary", "record", *args],
            stdin=subprocess.DEVNULL,
            stdout=self._fh,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )

    def text(self) -> str:
        return self.log.read_text(errors="replace")

    def recording(self) -> bool:
        return "recording PSM1/measured_cp" in self.text()

    def wait(self, timeout: float = 30.0) -> int:
        try:
            return self.proc.wait(timeout)
        finally:
            self.stop()

    def stop(self) -> None:
        kill_process_group(self.proc)
        self._fh.close()
