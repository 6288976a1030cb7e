"""The seeded channel and the virtual clock: determinism, fault rates, latency bounds."""

from __future__ import annotations

import itertools
import random

import pytest

from tests.sim.channel import (
    LinkFaults,
    LinkRandom,
    UploadOutcome,
    command_timeline,
    telemetry_delay_s,
    upload_timeline,
)
from tests.sim.clock import EventQueue, VirtualClock


def test_queue_runs_in_time_order_and_moves_the_clock() -> None:
    clock = VirtualClock()
    q = EventQueue(clock)
    seen: list[tuple[str, float]] = []
    q.at(3.0, lambda: seen.append(("c", clock.now_s())))
    q.at(1.0, lambda: q.after(0.5, lambda: seen.append(("b", clock.now_s()))))
    q.at(1.0, lambda: seen.append(("a", clock.now_s())))
    q.run_until(2.0)
    assert seen == [("a", 1.0), ("b", 1.5)]
    assert clock.now_s() == 2.0 and q.next_time_s() == 3.0
    q.run_until(10.0)
    assert seen[-1] == ("c", 3.0)
    with pytest.raises(ValueError, match="t_s must be finite"):
        clock.advance_to(5.0)


def test_same_seed_same_timelines() -> None:
    f = LinkFaults(loss=0.2, base_latency_s=0.5, jitter_s=2.0, ack_loss=0.1)
    a = [upload_timeline(random.Random(7), f, 0.0, 6) for _ in range(3)]
    assert a[0] == a[1] == a[2]
    other = {upload_timeline(random.Random(s), f, 0.0, 6) for s in range(20)}
    assert len(other) > 10


def test_clean_link_upload_is_accepted_after_its_round_trips() -> None:
    f = LinkFaults(base_latency_s=0.2)
    t = upload_timeline(random.Random(0), f, 5.0, 4)
    assert t.outcome is UploadOutcome.ACCEPTED and t.applied_at_s is not None
    # COUNT/request and 3 item/request exchanges (0.4 s each), the last item (0.2 s), ACK
    assert t.applied_at_s == pytest.approx(5.0 + 4 * 0.4 + 0.2)
    assert t.result_at_s == pytest.approx(t.applied_at_s + 0.2)


def test_telemetry_loss_rate_and_latency_bound() -> None:
    f = LinkFaults(loss=0.2, base_latency_s=1.0, jitter_s=2.0)
    rng = random.Random(3)
    delays = [telemetry_delay_s(rng, f) for _ in range(5000)]
    got = [d for d in delays if d is not None]
    assert 0.17 < 1 - len(got) / len(delays) < 0.23
    assert min(got) >= 1.0 and max(got) <= 3.0
    # samples 0.2 s apart with 2 s of jitter arrive out of order
    arrivals = [i * 0.2 + d for i, d in enumerate(delays) if d is not None]
    assert any(b < a for a, b in itertools.pairwise(arrivals))


def test_lossy_uploads_fail_or_lose_their_ack_sometimes() -> None:
    f = LinkFaults(loss=0.2, base_latency_s=0.3, jitter_s=1.0, ack_loss=0.3, max_retries=2)
    outs = [upload_timeline(random.Random(s), f, 0.0, 8) for s in range(400)]
    kinds = {o.outcome for o in outs}
    assert kinds == set(UploadOutcome)
    for o in outs:
        assert o.result_at_s >= 0.0
        if o.outcome is UploadOutcome.FAILED:
            assert o.applied_at_s is None  # a failed upload never half-applies
        else:
            assert o.applied_at_s is not None and o.applied_at_s <= o.result_at_s
        if o.outcome is UploadOutcome.UNKNOWN and o.settled_at_s is not None:
            assert o.settled_at_s > o.result_at_s


def test_vehicle_cancels_after_its_transfer_timeout() -> None:
    # every item needs ~4 s: more than a 3 s transfer timeout between items
    f = LinkFaults(base_latency_s=2.0, transfer_timeout_s=3.0)
    t = upload_timeline(random.Random(0), f, 0.0, 3)
    assert t.outcome is UploadOutcome.FAILED and t.applied_at_s is None


def test_command_lost_or_acked() -> None:
    f = LinkFaults(loss=0.3, base_latency_s=0.1)
    outs = [command_timeline(random.Random(s), f, 0.0) for s in range(300)]
    assert any(o.executed_at_s is None for o in outs)
    assert any(o.executed_at_s is not None and o.acked_at_s is None for o in outs)
    ok = [o for o in outs if o.acked_at_s is not None]
    assert ok and all(o.executed_at_s == pytest.approx(0.1) for o in ok)


def test_bad_faults_are_refused_with_the_field() -> None:
    with pytest.raises(ValueError, match="loss must be in"):
        LinkFaults(loss=1.0)
    with pytest.raises(ValueError, match="jitter_s must be"):
        LinkFaults(jitter_s=-1.0)


def test_burst_bound_limits_losses_in_a_row() -> None:
    f = LinkFaults(loss=0.6, max_burst=2)
    rng = LinkRandom(11)
    lost = [telemetry_delay_s(rng, f) is None for _ in range(3000)]
    run = longest = 0
    for x in lost:
        run = run + 1 if x else 0
        longest = max(longest, run)
    assert longest == 2 and 0.4 < sum(lost) / len(lost) < 0.6
