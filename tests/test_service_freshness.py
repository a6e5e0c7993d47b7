"""The stamp filter (:mod:`wary.controller.service.freshness`): order, duplicates, clock jumps.

Streams are simulated: a sender stamping with its own clock (an offset from the receiver's
monotonic clock, which can jump) and a transport delay per sample.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st
from wary.controller.service.freshness import (
    ACCEPT,
    ACCEPT_JUMP,
    DROPPED,
    DUPLICATE,
    INVALID,
    OUT_OF_ORDER,
    SUSPECT,
    StampFilter,
)

WALL = 1.7e9  # s: a present-day Unix time, the sender's clock at receiver time 0
PERIOD = 0.002  # s: measured_cp at 500 Hz


def stream(n: int, t0: float = 100.0, offset: float = WALL, delay: float = 3e-4, period: float = PERIOD):
    """(stamp, arrival) of n samples sent every ``period`` s from receiver time ``t0``."""
    return [(offset + t0 + i * period, t0 + i * period + delay) for i in range(n)]


def verdicts(f: StampFilter, samples) -> list[str]:
    return [f.check(s, a) for s, a in samples]


def test_a_clean_stream_is_accepted_whole():
    f = StampFilter()
    assert set(verdicts(f, stream(2000))) == {ACCEPT}
    assert f.jump_count == 0 and not f.in_doubt and f.counts["late"] == 0


@pytest.mark.parametrize("stamp", [0.0, -1.0, math.nan, math.inf, -math.inf])
def test_zero_negative_and_non_finite_stamps_are_invalid(stamp):
    f = StampFilter()
    f.check(WALL, 0.0)
    assert f.check(stamp, 0.001) == INVALID
    assert f.newest == WALL
    assert StampFilter().check(stamp, 0.0) == INVALID  # also as the first sample


def test_copies_are_duplicates_and_late_older_samples_are_out_of_order():
    f = StampFilter()
    s = stream(100)
    verdicts(f, s[:50])
    assert f.check(*s[49]) == DUPLICATE  # a copy right after
    assert f.check(s[10][0], s[49][1] + 0.1) == DUPLICATE  # a copy 100 ms later
    assert f.check(s[10][0] + 1e-4, s[49][1]) == OUT_OF_ORDER  # a stamp between two old ones
    assert verdicts(f, s[50:]) == [ACCEPT] * 50  # the stream goes on untouched
    assert f.counts[DUPLICATE] == 2 and f.counts[OUT_OF_ORDER] == 1


@pytest.mark.parametrize("jump", [3600.0, -3600.0, 5.0, -2.0])
def test_a_clock_jump_costs_confirm_minus_one_samples_then_rebaselines(jump):
    f = StampFilter(confirm=3)
    before = stream(100)
    after = stream(100, t0=100.0 + 100 * PERIOD, offset=WALL + jump)
    assert set(verdicts(f, before)) == {ACCEPT}
    v = verdicts(f, after)
    assert v[:3] == [SUSPECT, SUSPECT, ACCEPT_JUMP] and set(v[3:]) == {ACCEPT}
    assert f.jump_count == 1 and f.last_jump().offset_s == pytest.approx(jump, abs=1e-3)
    assert f.newest == after[-1][0] and not f.in_doubt


def test_a_single_sample_from_the_future_or_the_past_never_moves_the_stream():
    f = StampFilter()
    s = stream(200)
    verdicts(f, s[:100])
    assert f.check(s[100][0] + 3600, s[100][1]) == SUSPECT
    assert f.in_doubt and "clock jump" in f.doubt()
    assert f.newest == s[99][0]
    assert f.check(*s[101]) == ACCEPT  # the old clock speaks: refuted
    assert not f.in_doubt and f.counts["refuted"] == 1
    assert f.check(s[102][0] - 3600, s[102][1]) == SUSPECT
    assert verdicts(f, s[103:]) == [ACCEPT] * 97
    assert f.jump_count == 0


def test_two_senders_with_different_clocks_interleaved_never_confirm_a_jump():
    f = StampFilter(confirm=3)
    good, other = stream(300), stream(300, offset=WALL - 3600)
    out = []
    for a, b in zip(good, other, strict=True):
        out += [f.check(*a), f.check(b[0], b[1] + 1e-5)]
    assert out[0::2] == [ACCEPT] * 300 and set(out[1::2]) == {SUSPECT}
    assert f.jump_count == 0


def test_a_receiver_stall_is_a_burst_of_late_but_accepted_samples_not_a_jump():
    f = StampFilter()
    s = stream(400)
    verdicts(f, s[:100])
    # the receiver did not run for 1.5 s: 750 samples arrive at once, then the stream goes on
    t = s[99][1] + 1.5
    burst = [(WALL + 100.0 + i * PERIOD, t + 1e-6 * i) for i in range(100, 850)]
    assert set(verdicts(f, burst)) == {ACCEPT}
    assert set(verdicts(f, stream(100, t0=100 + 850 * PERIOD + 1.5))) == {ACCEPT}
    assert f.jump_count == 0 and f.counts["late"] > 0 and f.max_excess > 1.0


def test_a_long_silence_then_the_same_clock_is_no_jump():
    f = StampFilter(window=10.0)
    verdicts(f, stream(100))
    assert set(verdicts(f, stream(100, t0=400.0))) == {ACCEPT}  # 5 minutes later, router back
    assert f.jump_count == 0


def test_a_slow_drift_between_the_clocks_is_followed():
    f = StampFilter(window=10.0)
    # the sender's clock runs 500 ppm slow for 30 min at 100 Hz: 0.9 s drift, more than half the threshold
    out = set()
    for i in range(180_000):
        t = 100.0 + 0.01 * i
        out.add(f.check(WALL + t * (1 - 5e-4), t + 3e-4))
    assert out == {ACCEPT}


def test_parameters_are_checked():
    for bad in ({"jump": 0}, {"confirm": 0}, {"memory": 0}, {"window": -1}, {"late_after": 0}):
        with pytest.raises(ValueError):
            StampFilter(**bad)


# ------------------------------------------------------------------------------------- properties

events = st.lists(
    st.one_of(
        st.tuples(st.just("ok"), st.floats(0.0, 0.02)),  # a normal sample, delay s
        st.tuples(st.just("dup"), st.integers(0, 50)),  # a copy of the k-th last accepted
        st.tuples(st.just("old"), st.floats(1e-4, 0.9)),  # stamped this much before the newest
        st.tuples(st.just("jump"), st.sampled_from([-3600.0, -30.0, 30.0, 3600.0])),  # the clock jumps
        st.tuples(st.just("glitch"), st.sampled_from([-3600.0, 3600.0])),  # one sample off the clock
        st.tuples(st.just("junk"), st.sampled_from([0.0, -5.0, math.nan, math.inf])),
    ),
    max_size=300,
)


@given(events)
def test_accepted_stamps_increase_between_jumps_and_nothing_raises(evs):
    f = StampFilter(confirm=3)
    t, offset = 100.0, WALL
    accepted: list[float] = []
    jumps = checks = 0
    for kind, x in evs:
        t += PERIOD
        if kind == "ok":
            stamp, arrival = offset + t, t + x
        elif kind == "dup":
            if not accepted:
                continue
            stamp, arrival = accepted[-1 - min(x, len(accepted) - 1)], t
        elif kind == "old":
            if f.newest is None:
                continue
            stamp, arrival = f.newest - x, t
        elif kind == "jump":
            offset += x
            stamp, arrival = offset + t, t
        elif kind == "glitch":
            stamp, arrival = offset + t + x, t
        else:
            stamp, arrival = x, t
        v = f.check(stamp, arrival)
        assert v in (ACCEPT, ACCEPT_JUMP, *DROPPED)
        if v == ACCEPT_JUMP:
            jumps += 1
            accepted = [stamp]
        elif v == ACCEPT:
            assert not accepted or stamp > accepted[-1], "an accepted stamp went back in time"
            accepted.append(stamp)
        if kind == "dup" and v != DUPLICATE:
            pytest.fail(f"a copy was not a duplicate: {v}")
        if kind == "junk":
            assert v == INVALID
        checks += 1
    assert f.jump_count == jumps
    assert sum(f.counts[k] for k in (ACCEPT, ACCEPT_JUMP, *DROPPED)) == checks  # one verdict per sample


@given(st.lists(st.floats(0.0, 0.04), min_size=1, max_size=400), st.floats(-1e6, 1e6))
def test_any_delay_jitter_below_the_threshold_loses_nothing(delays, offset):
    f = StampFilter(jump=1.0)
    out = [f.check(WALL + offset + 100 + i * PERIOD, 100 + i * PERIOD + d) for i, d in enumerate(delays)]
    # reordering can happen (a later sample delayed less): only out-of-order drops, never a jump
    assert set(out) <= {ACCEPT, OUT_OF_ORDER} and out[0] == ACCEPT
    assert f.jump_count == 0 and not f.in_doubt


@given(st.sampled_from([-3600.0, -2.0, 2.0, 3600.0]), st.integers(1, 5), st.integers(1, 200))
def test_any_real_jump_is_confirmed_after_confirm_samples(jump, confirm, n_before):
    f = StampFilter(confirm=confirm)
    verdicts(f, stream(n_before))
    v = verdicts(f, stream(confirm + 5, t0=100 + n_before * PERIOD, offset=WALL + jump))
    assert v[:confirm] == [SUSPECT] * (confirm - 1) + [ACCEPT_JUMP] and set(v[confirm:]) == {ACCEPT}
    assert f.last_jump().offset_s == pytest.approx(jump, abs=1e-3)
