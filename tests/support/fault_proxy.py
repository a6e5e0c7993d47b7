"""A fault-injecting relay between ``wary sim`` and a ``wary run --namespace NS``, over real Zenoh.

The controller runs in a namespace, so it hears nothing from the simulator directly: this relay
carries every key it uses, in both directions, and can spoil them on the way:

============================  =====================================  =========================
from                          to                                     faults
============================  =====================================  =========================
``PSM1/measured_cp`` (sim)    ``NS/PSM1/measured_cp``                every one below
``PSM1/operating_state``      ``NS/PSM1/operating_state``            every one below
``controller/goal`` (client)  ``NS/controller/goal``                 every one below
``OBST`` (client)             ``NS/OBST``                            every one below
``NS/PSM1/servo_cp``          ``PSM1/servo_cp``                      none
``NS/controller/status``      ``controller/status``                  none
============================  =====================================  =========================

Faults per input topic (:class:`Faults`, changed at any time with :meth:`FaultProxy.set`):
``offset`` s added to every stamp (the sender's clock jumps), ``duplicate_every`` k (every k-th
message sent twice in a row), ``swap_every`` k (every k-th message held back and sent after the
next one: out of order), ``late_copy_every`` k with ``late_copy_delay`` s (a copy of every k-th
message sent again that much later, as over a second, slower path), ``delay`` s (every message,
copies included, goes out that much later, in order: a slow link). At most one of ``duplicate_every``,
``swap_every`` and ``late_copy_every`` happens to any one message; :attr:`FaultProxy.injected`
counts what was done per topic and kind.

The relay listens on its own port: a test client connects to the simulator and to the relay.
"""

from __future__ import annotations

import dataclasses
import heapq
import threading
import time
from collections import Counter
from dataclasses import dataclass

import numpy as np
import zenoh
from wary.controller.wire import codec, keys
from wary.controller.wire.session import zenoh_config

MEASURED_CP, OPERATING_STATE, GOAL, OBSTACLES = "measured_cp", "operating_state", "goal", "obstacles"

CODECS = {
    MEASURED_CP: (codec.decode_pose_stamped, codec.encode_pose_stamped),
    OPERATING_STATE: (codec.decode_operating_state, codec.encode_operating_state),
    GOAL: (codec.decode_pose_stamped, codec.encode_pose_stamped),
    OBSTACLES: (codec.decode_detections, codec.encode_detections),
}


@dataclass(frozen=True)
class Faults:
    """What happens to one topic's messages on the way (see the module doc); times s."""

    offset: float = 0.0
    duplicate_every: int = 0
    swap_every: int = 0
    late_copy_every: int = 0
    late_copy_delay: float = 0.1
    delay: float = 0.0


class FaultProxy:
    """The relay.

    Parameters
    ----------
    connect: the simulator's and the controller's listening endpoints.
    listen: this relay's endpoint (for the test client).
    namespace: the controller's ``--namespace``. obstacles_key: its ``--obstacles-key``.
    """

    def __init__(self, connect, listen: str, namespace: str, obstacles_key: str, arm: str = "PSM1"):
        # the codecs build their serializers on first use (about 0.1 s): before relaying anything, or the
        # first message re-stamped (a clock offset) would hold every pose behind it that long
        warm = {MEASURED_CP: codec.PoseStamped(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), 1.0, "PSM1_base"),
                GOAL: codec.PoseStamped(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), 1.0, "PSM1_base"),
                OPERATING_STATE: codec.OperatingState("ENABLED", True, False, 1.0),
                OBSTACLES: codec.DetectionArray((), 1.0, "PSM1_base")}
        for topic, msg in warm.items():
            decode, encode = CODECS[topic]
            decode(encode(msg))
        cfg = zenoh_config(list(connect), [listen], mode="peer")
        cfg.insert_json5("scouting/gossip/enabled", "false")
        self.session = zenoh.open(cfg)
        ns = namespace
        self.routes = {
            MEASURED_CP: (keys.key(arm, keys.MEASURED_CP), keys.key(arm, keys.MEASURED_CP, namespace=ns)),
            OPERATING_STATE: (keys.key(arm, keys.OPERATING_STATE),
                              keys.key(arm, keys.OPERATING_STATE, namespace=ns)),
            GOAL: (keys.CONTROLLER_GOAL, keys.key(None, keys.CONTROLLER_GOAL, namespace=ns)),
            OBSTACLES: (obstacles_key, keys.key(None, obstacles_key, namespace=ns)),
        }
        back = {
            "servo_cp": (keys.key(arm, keys.SERVO_CP, namespace=ns), keys.key(arm, keys.SERVO_CP)),
            "status": (keys.key(None, keys.CONTROLLER_STATUS, namespace=ns), keys.CONTROLLER_STATUS),
        }
        block = zenoh.CongestionControl.BLOCK
        self.faults = {t: Faults() for t in self.routes}
        self.injected = {t: Counter() for t in self.routes}
        self.forwarded = Counter()
        self._lock = threading.Lock()
        # the longest time (s) between two arrivals of a topic at this relay since mark_gaps(): a relay that
        # this test process stalls (its GIL, a garbage collection) starves the controller, not the simulator
        self.gap_max: dict[str, float] = {}
        self._last: dict[str, float] = {}
        self._held: dict[str, bytes | None] = dict.fromkeys(self.routes)
        self._n = Counter()
        self._pubs = {t: self.session.declare_publisher(dst, congestion_control=block)
                      for t, (_, dst) in {**self.routes, **back}.items()}
        self._subs = [self.session.declare_subscriber(src, self._forwarder(t)) for t, (src, _) in self.routes.items()]
        self._subs += [self.session.declare_subscriber(src, self._passer(t)) for t, (src, _) in back.items()]
        self._queue: list[tuple[float, int, str, bytes]] = []
        self._cond = threading.Condition()
        self._closed = False
        self._seq = 0
        self._thread = threading.Thread(target=self._later, name="fault-proxy", daemon=True)
        self._thread.start()

    def mark_gaps(self) -> None:
        """Start measuring :attr:`gap_max` again."""
        with self._lock:
            self.gap_max = {}

    def gap_summary(self) -> str:
        """The relay's largest arrival gaps since :meth:`mark_gaps`, for a failure message."""
        with self._lock:
            return ", ".join(f"{t} {1000 * g:.1f} ms" for t, g in sorted(self.gap_max.items())) or "none"

    def set(self, topic: str, **faults) -> None:
        """Replace ``topic``'s faults (keywords of :class:`Faults`; none: no faults)."""
        with self._lock:
            self.faults[topic] = Faults(**faults)

    # ------------------------------------------------------------------ relaying

    def _passer(self, topic: str):
        pub = self._pubs[topic]

        def on(sample) -> None:
            pub.put(sample.payload.to_bytes())

        return on

    def _forwarder(self, topic: str):
        pub = self._pubs[topic]
        decode, encode = CODECS[topic]

        def on(sample) -> None:
            data = sample.payload.to_bytes()
            now = time.monotonic()
            with self._lock:
                last = self._last.get(topic)
                if last is not None:
                    self.gap_max[topic] = max(self.gap_max.get(topic, 0.0), now - last)
                self._last[topic] = now
                f = self.faults[topic]
                self._n[topic] += 1
                n = self._n[topic]
                if f.offset:
                    msg = decode(data)
                    data = encode(dataclasses.replace(msg, stamp=msg.stamp + f.offset))
                out = [data]
                kind = None
                held, self._held[topic] = self._held[topic], None
                if f.swap_every and n % f.swap_every == 0 and held is None:
                    self._held[topic] = data  # goes out after the next message
                    out, kind = [], "swapped"
                elif f.duplicate_every and n % f.duplicate_every == 0:
                    out, kind = [data, data], "duplicated"
                elif f.late_copy_every and n % f.late_copy_every == 0:
                    self._after(f.late_copy_delay, topic, data)
                    kind = "late_copy"
                if held is not None:
                    out.append(held)
                if kind:
                    self.injected[topic][kind] += 1
                if f.delay > 0:
                    for d in out:
                        self._after(f.delay, topic, d)
                    self.injected[topic]["delayed"] += len(out)
                    out = []
                self.forwarded[topic] += 1
            for d in out:
                pub.put(d)

        return on

    def _after(self, delay: float, topic: str, data: bytes) -> None:
        with self._cond:
            self._seq += 1
            heapq.heappush(self._queue, (time.monotonic() + delay, self._seq, topic, data))
            self._cond.notify()

    def _later(self) -> None:
        while True:
            with self._cond:
                while not self._closed and (not self._queue or self._queue[0][0] > time.monotonic()):
                    self._cond.wait(None if not self._queue else max(0.0, self._queue[0][0] - time.monotonic()))
                if self._closed:
                    return
                _, _, topic, data = heapq.heappop(self._queue)
            self._pubs[topic].put(data)

    def close(self) -> None:
        with self._cond:
            self._closed = True
            self._cond.notify()
        self._thread.join(2.0)
        for s in self._subs:
            s.undeclare()
        for p in self._pubs.values():
            p.undeclare()
        self.session.close()


class FaultProxyProcess:
    """:class:`FaultProxy` in a process of its own, driven over its stdin and stdout (one JSON line each way).

    In the test's process the relay shares the GIL and the garbage collector with the test's clients: a
    pause there delays every pose it carries (a stale arm state, a tracking error) with nothing wrong in the
    simulator or the controller. Same parameters and methods as :class:`FaultProxy`; ``injected`` is read
    from the process (a dict of Counters per topic).
    """

    def __init__(self, connect, listen: str, namespace: str, obstacles_key: str, arm: str = "PSM1"):
        import json
        import subprocess
        import sys
        from pathlib import Path

        args = json.dumps([list(connect), listen, namespace, obstacles_key, arm])
        root = Path(__file__).resolve().parents[2]
        self._proc = subprocess.Popen([sys.executable, "-m", "tests.support.fault_proxy", args], cwd=root,
                                      stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
        assert self._call("ping") == "pong", "the fault proxy did not start"

    def _call(self, op: str, **kw):
        import json

        self._proc.stdin.write(json.dumps({"op": op, **kw}) + "\n")
        self._proc.stdin.flush()
        line = self._proc.stdout.readline()
        if not line:
            raise RuntimeError(f"the fault proxy process ended (exit {self._proc.poll()})")
        return json.loads(line)

    def set(self, topic: str, **faults) -> None:
        self._call("set", topic=topic, faults=faults)

    @property
    def injected(self) -> dict[str, Counter]:
        return {t: Counter(c) for t, c in self._call("injected").items()}

    def mark_gaps(self) -> None:
        self._call("mark_gaps")

    def gap_summary(self) -> str:
        return self._call("gap_summary")

    def close(self) -> None:
        import subprocess

        try:
            self._call("close")
        except (RuntimeError, OSError, ValueError):
            pass
        try:
            self._proc.wait(5.0)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            self._proc.wait(5.0)


def _serve(argv: list[str]) -> int:
    """The proxy process: a :class:`FaultProxy` with the JSON arguments ``argv[0]``, commands on stdin."""
    import json
    import sys

    connect, listen, namespace, obstacles_key, arm = json.loads(argv[0])
    proxy = FaultProxy(connect, listen, namespace, obstacles_key, arm)
    for line in sys.stdin:
        cmd = json.loads(line)
        op = cmd["op"]
        if op == "ping":
            out = "pong"
        elif op == "set":
            proxy.set(cmd["topic"], **cmd["faults"])
            out = None
        elif op == "injected":
            out = {t: dict(c) for t, c in proxy.injected.items()}
        elif op == "mark_gaps":
            proxy.mark_gaps()
            out = None
        elif op == "gap_summary":
            out = proxy.gap_summary()
        else:  # close
            proxy.close()
            print(json.dumps(None), flush=True)
            return 0
        print(json.dumps(out), flush=True)
    proxy.close()
    return 0


if __name__ == "__main__":
    import sys

    sys.exit(_serve(sys.argv[1:]))
