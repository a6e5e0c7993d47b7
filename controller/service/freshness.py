"""Order, duplicates and clock jumps of one stamped input stream (pure: no clock, no I/O).

Every sample carries the **sender's** stamp (s, its own clock) and its **arrival** time on the
receiver's monotonic clock (s). Stamps are used only to order samples and to recognise copies;
how old the data is stays judged by arrival time (the staleness watchdog, :mod:`.control`). So
the two clocks are never compared directly, only their *offset* ``lag = arrival - stamp``: an
arbitrary constant (the clocks' offset) plus the transport delay.

:meth:`StampFilter.check` gives each sample one verdict:

``INVALID``
    a zero, negative or non-finite stamp (docs/wire.md: "a zero stamp means invalid data"): dropped.
``DUPLICATE``
    the stamp of one of the last ``memory`` accepted (or held) samples: a copy, dropped.
``OUT_OF_ORDER``
    older than the newest accepted stamp, by at most ``jump`` s: a late or reordered message
    (e.g. a copy delayed on a second path), dropped. Accepting it would step the input back in time.
``SUSPECT``
    a possible **clock jump** of the sender, dropped *and held*: a stamp more than ``jump`` s
    older than the newest accepted one (the sender's clock went back; stamps "from the past"), or
    a lag more than ``jump`` s below the smallest lag of the last ``window`` to ``2 window`` s
    (the stamp is ahead of where the sender's clock has been, beyond any delay: "from the
    future"). While samples are held the stream is **in doubt** (:attr:`StampFilter.in_doubt`).
``ACCEPT``
    newer than every accepted sample and consistent with the sender's clock. It also **refutes**
    a doubt: the held samples were outliers (a glitch, a replay, a second sender), and stay dropped.
``ACCEPT_JUMP``
    the ``confirm``-th held sample in a row that agrees with the ones before it (increasing
    stamps, lags within ``jump`` s of each other): the sender's clock really jumped. The filter
    re-baselines on the new clock, records a :class:`ClockJump`, and accepts this sample (the
    ones before it stay dropped).

So a single sample from the future or the past never moves the input, a real jump costs
``confirm - 1`` samples, and a receiver stall (a burst of late arrivals) is not a jump: the
arrival-based rule only flags stamps *ahead* of the sender's clock, and a burst's stamps still
increase. A backward step smaller than ``jump`` s is not a jump: its samples are out of order
until the sender's clock passes the newest stamp again (the stream is then silent for the step's
length, which the staleness watchdog judges).

``late`` counts accepted samples whose lag exceeds the window's smallest by more than
``late_after`` s: delivered later than the stream's best (a figure only; stamps do not judge age).
Stamps are compared as float64 seconds (resolution about 0.24 us for present-day Unix times).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

ACCEPT, ACCEPT_JUMP = "accept", "accept_jump"
INVALID, DUPLICATE, OUT_OF_ORDER, SUSPECT = "invalid", "duplicate", "out_of_order", "suspect"
VERDICTS = (ACCEPT, ACCEPT_JUMP, INVALID, DUPLICATE, OUT_OF_ORDER, SUSPECT)
DROPPED = (INVALID, DUPLICATE, OUT_OF_ORDER, SUSPECT)


@dataclass(frozen=True)
class ClockJump:
    """A confirmed jump of the sender's clock.

    ``offset_s``: how far the sender's clock moved relative to the receiver's, s (+: forward,
    stamps from the future); ``arrival`` of the sample that confirmed it (receiver's monotonic
    clock, s); ``stamp`` that sample's stamp (s); ``seq`` counts jumps of this stream from 1.
    """

    offset_s: float
    arrival: float
    stamp: float
    seq: int


class StampFilter:
    """The verdicts above for one stream.

    Parameters
    ----------
    jump: s; a stamp this much behind the newest, or ahead of the sender's clock, is a suspected
        clock jump (default 1 s: well above delivery jitter, well below an NTP step worth noting).
    confirm: consecutive consistent held samples that confirm a jump (>= 1).
    memory: accepted stamps remembered to recognise duplicates (>= 1).
    window: s; the smallest lag is taken over the last ``window`` to ``2 window`` s of arrivals,
        so a slow drift between the clocks is followed.
    late_after: s; an accepted sample delivered this much later than the window's best is ``late``.
    """

    def __init__(self, jump: float = 1.0, confirm: int = 3, memory: int = 256, window: float = 10.0,
                 late_after: float = 0.05):
        if not jump > 0 or confirm < 1 or memory < 1 or not window > 0 or not late_after > 0:
            raise ValueError("StampFilter: jump, window and late_after must be > 0, confirm and memory >= 1")
        self.jump = float(jump)
        self.confirm = int(confirm)
        self.window = float(window)
        self.late_after = float(late_after)
        self.newest: float | None = None  # newest accepted stamp, s (sender's clock)
        self.newest_arrival: float | None = None  # its arrival, s (receiver's monotonic clock)
        self._recent: deque[float] = deque(maxlen=memory)
        self._recent_set: set[float] = set()
        self._min_cur = math.inf  # smallest lag of the current window bucket, s
        self._min_prev = math.inf  # ... of the previous one
        self._bucket_start: float | None = None
        self._held: list[tuple[float, float]] = []  # (stamp, lag) of held samples, in arrival order
        self.counts = dict.fromkeys((*VERDICTS, "late", "refuted"), 0)
        self.jumps: list[ClockJump] = []  # the last few confirmed jumps
        self.jump_count = 0
        self.last_excess = 0.0  # s: the last accepted sample's lag above the window's best
        self.max_excess = 0.0

    # ------------------------------------------------------------------------------------ queries

    @property
    def in_doubt(self) -> bool:
        """True while samples are held as a possible clock jump (neither confirmed nor refuted)."""
        return bool(self._held)

    @property
    def min_lag(self) -> float:
        """The smallest ``arrival - stamp`` of the recent window, s (inf before the first sample)."""
        return min(self._min_cur, self._min_prev)

    def doubt(self) -> str:
        """Why the stream is in doubt ("" when it is not), for status and stop reasons."""
        if not self._held:
            return ""
        off = self.min_lag - self._held[0][1]
        return (f"{len(self._held)} sample(s) with stamps {off:+.3f} s off the sender's clock (a clock jump?); "
                f"waiting for {self.confirm} in a row on the new clock, or one on the old clock")

    def last_jump(self) -> ClockJump | None:
        return self.jumps[-1] if self.jumps else None

    def summary(self) -> dict:
        """Counts per verdict, jumps, doubt and lag excess (plain JSON types; times s)."""
        j = self.last_jump()
        return {
            **self.counts,
            "clock_jumps": self.jump_count,
            "last_jump_s": None if j is None else round(j.offset_s, 6),
            "in_doubt": self.doubt(),
            "lag_excess_ms": round(1000 * self.last_excess, 3),
            "lag_excess_max_ms": round(1000 * self.max_excess, 3),
        }

    # ------------------------------------------------------------------------------------ the check

    def check(self, stamp: float, arrival: float) -> str:
        """The verdict on a sample stamped ``stamp`` (s, sender) arriving at ``arrival`` (s, receiver)."""
        verdict = self._verdict(float(stamp), float(arrival))
        self.counts[verdict] += 1
        return verdict

    def _verdict(self, stamp: float, arrival: float) -> str:
        if not math.isfinite(stamp) or stamp <= 0.0 or not math.isfinite(arrival):
            return INVALID
        if self.newest is None:
            self._accept(stamp, arrival)
            return ACCEPT
        if stamp in self._recent_set or any(stamp == s for s, _ in self._held):
            return DUPLICATE
        lag = arrival - stamp
        past = stamp < self.newest - self.jump
        future = lag < self.min_lag - self.jump
        if not (past or future):
            if stamp < self.newest:
                return OUT_OF_ORDER
            if self._held:
                self.counts["refuted"] += 1
                self._held = []
            self._accept(stamp, arrival)
            return ACCEPT
        return self._hold(stamp, arrival, lag)

    def _hold(self, stamp: float, arrival: float, lag: float) -> str:
        h = self._held
        if h and not (stamp > h[-1][0] and abs(lag - h[0][1]) <= self.jump):
            h.clear()  # disagrees with the held ones: start again from this one
        h.append((stamp, lag))
        if len(h) < self.confirm:
            return SUSPECT
        self._held = []
        offset = self.min_lag - min(x for _, x in h)  # + : the sender's clock moved forward
        self.jump_count += 1
        self.jumps = [*self.jumps[-7:], ClockJump(offset, arrival, stamp, self.jump_count)]
        # re-baseline on the new clock: forget the old clock's stamps and lags
        self._recent.clear()
        self._recent_set.clear()
        self._min_cur = min(x for _, x in h)
        self._min_prev = math.inf
        self._bucket_start = None
        for s, _ in h[:-1]:
            self._remember(s)
        self._accept(stamp, arrival)
        return ACCEPT_JUMP

    def _remember(self, stamp: float) -> None:
        if len(self._recent) == self._recent.maxlen:
            self._recent_set.discard(self._recent[0])
        self._recent.append(stamp)
        self._recent_set.add(stamp)

    def _accept(self, stamp: float, arrival: float) -> None:
        self.newest, self.newest_arrival = stamp, arrival
        self._remember(stamp)
        lag = arrival - stamp
        if self._bucket_start is None:
            self._bucket_start = arrival
        elif arrival - self._bucket_start >= self.window:
            # rotate on arrivals only: after a long silence the last bucket is still the reference
            if math.isfinite(self._min_cur):
                self._min_prev = self._min_cur
            self._min_cur = math.inf
            self._bucket_start = arrival
        self._min_cur = min(self._min_cur, lag)
        self.last_excess = lag - self.min_lag
        if self.last_excess > self.max_excess:
            self.max_excess = self.last_excess
        if self.last_excess > self.late_after:
            self.counts["late"] += 1
