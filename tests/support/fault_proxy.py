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
