"""The simulator's measure of how late each servo_cp reached it (``servo_cp_late`` in sim/status)."""

from __future__ import annotations

import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from wary.controller.wire import codec
from wary.sim.inbox import DELAY_WINDOW, LATE_COMMAND, DeliveryDelays, Inbox

from tests.support.fake_session import Sample


def test_a_steady_stream_with_any_clock_offset_is_never_late():
    d = DeliveryDelays()
    for k in range(2000):  # 500 Hz, the receiver's clock 3.7 s ahead, 0.2-0.6 ms of delivery jitter
        t = 100.0 + 0.002 * k
        d.arrived(t, t + 3.7 + 0.0002 + 0.0004 * ((k * 7) % 11) / 10)
    assert d.late == 0 and d.max_ms(100.0 + 0.002 * 1999 + 3.7) < 0.5


def test_a_command_held_up_past_the_threshold_is_counted_and_shown_for_a_second():
    d = DeliveryDelays()
    for k in range(500):
        d.arrived(0.002 * k, 0.002 * k + 0.001)
    d.arrived(1.0, 1.0 + 0.001 + LATE_COMMAND + 0.008)  # 18 ms late
    d.arrived(1.002, 1.002 + 0.001 + LATE_COMMAND - 0.002)  # 8 ms late: not counted
    assert d.late == 1
    assert d.max_ms(1.02) == pytest.approx(1000 * (LATE_COMMAND + 0.008), abs=1e-6)
    assert d.max_ms(2.1) == 0.0  # more than a second later


def test_the_loop_reads_the_delays_while_zenohs_thread_adds_to_them():
    """The two threads of the simulator at once: reading the last second's delays while commands arrive
    raised "deque mutated during iteration" in the loop and ended the simulator (a fresh-clone make test,
    2026-12-25). Thread switches every microsecond make the overlap certain within the 2 s."""
    import sys
    import threading

    d = DeliveryDelays()
    stop = threading.Event()

    def feed():
        t = 1000.0
        while not stop.is_set():
            t += 0.002
            d.arrived(t - 0.001, t)

    previous = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    feeder = threading.Thread(target=feed)
    feeder.start()
    reads = 0
    try:
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            d.max_ms(1e9)
            reads += 1
    finally:
        stop.set()
        feeder.join()
        sys.setswitchinterval(previous)
    assert reads > 0 and len(d._recent) > 0


def test_the_best_delivery_is_forgotten_after_the_window():
    # one lucky fast delivery long ago must not make every later command look late
    d = DeliveryDelays()
    d.arrived(0.0, 0.0)  # lag 0
    for k in range(1, 50):
        t = DELAY_WINDOW + 0.1 + 0.002 * k
        d.arrived(t, t + 0.030)  # a steady 30 ms path from then on
    assert d.late == 0


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0.0, 0.1), min_size=1, max_size=200))
def test_the_count_matches_a_brute_force_window_minimum(lags):
    d = DeliveryDelays()
    arrivals = [0.01 * i + lag for i, lag in enumerate(lags)]
    lags = [a - 0.01 * i for i, a in enumerate(arrivals)]  # as the receiver computes them (0.04 - 0.03 > 0.01)
    late = 0
    for i, (a, lag) in enumerate(zip(arrivals, lags, strict=True)):
        best = min(x for j, x in enumerate(lags[:i + 1]) if arrivals[j] >= a - DELAY_WINDOW)
        late += lag - best > LATE_COMMAND
        d.arrived(0.01 * i, a)
    assert d.late == late


def test_the_inbox_measures_servo_cp_only():
    inbox = Inbox("PSM1_base", lambda t: t)
    now = time.time()
    for stamp in (now - 0.001, now - 0.0005, now - 0.2):  # the last one 0.2 s on the way
        pose = codec.PoseStamped(np.zeros(3), stamp=stamp, frame_id="PSM1_base")
        inbox.on_servo_cp(Sample(codec.encode_pose_stamped(pose)))
        inbox.on_move_cp(Sample(codec.encode_pose_stamped(pose)))
    assert inbox.delays.late == 1
