"""Start ``wary sim`` in its own process (group) and always clean it up: for tests and benches.

>>> with SimProcess("--enabled") as sim:          # doctest: +SKIP
...     connect_to(sim.endpoint)                    # tcp/127.0.0.1:<free port>

The simulator listens on a free loopback TCP port; multicast scouting is off (explicit endpoint),
so concurrent test runs do not see each other. Process handling (own process group, output to a
temporary log file, SIGTERM then SIGKILL) is :class:`wary.controller.client.processes.WaryProcess`'s.
"""

from __future__ import annotations

from wary.controller.client.controller import wait_until
from wary.controller.client.processes import WaryProcess, free_tcp_port, kill_process_group, loopback

__all__ = ["SimProcess", "free_tcp_port", "kill_process_group", "wait_until"]


class SimProcess(WaryProcess):
    """``python -m wary sim --listen tcp/127.0.0.1:PORT ARGS...`` in a new process group.

    Parameters
    ----------
    args: extra ``wary sim`` arguments, e.g. ``"--enabled"``, ``"--scene", "s.yaml"``.
    port: TCP port to listen on; a free one by default.
    """

    def __init__(self, *args: str, port: int | None = None):
        self.port = port or free_tcp_port()
        self.endpoint = loopback(self.port)
        super().__init__("sim", "--listen", self.endpoint, *args, name="sim")
