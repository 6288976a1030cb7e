"""A seeded MAVLink channel at the level the in-flight controller sees it.

No sockets and no bytes: what crosses the link is modelled by when (and whether) each
exchange completes, drawn from a :class:`random.Random` of its own, so a flight is the same
for the same seed.

* **Telemetry** (position / velocity / current seq): each sample is lost with probability
  ``loss`` or delivered after a one-way latency ``base_latency_s + U(0, jitter_s)``. Samples
  whose latencies differ by more than the report period arrive out of order.
* **Mission upload** (COUNT, the item requests and items, MISSION_ACK — the devguide's
  protocol, :mod:`companion.upload`): every request/reply exchange is retried every
  ``item_retry_s`` until both legs get through, at most ``max_retries`` more times; an
  exchange that never completes fails the upload (the vehicle keeps its mission). A gap of
  more than the flavour's transfer timeout between two items makes the vehicle cancel
  (MAV_MISSION_OPERATION_CANCELLED). The vehicle *applies* the mission when the last item
  arrives (uploads are atomic in both flavours). The MISSION_ACK can be lost: the last
  item is then re-sent every ``ack_timeout_s`` (the vehicle re-ACKs a duplicate); if no
  ACK gets through the outcome is **unknown** to the companion although the vehicle has
  the new mission. It is settled by a later exchange (a mission download's MISSION_COUNT),
  itself subject to the same faults.
* **Commands** (set current, hold, resume): one COMMAND_LONG and one COMMAND_ACK, each
  lost with probability ``loss``; the vehicle executes the command when it arrives. The
  controller does its own retries (a command is one attempt here).

Latencies are vehicle time; ``item_retry_s`` and ``ack_timeout_s`` are the companion's
timeouts already scaled to vehicle time (at a SITL speed-up of 20 a 1.5 s timeout is 30 s
of vehicle time — pass 30).
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass
from enum import Enum

__all__ = [
    "CommandTimeline",
    "LinkFaults",
    "LinkRandom",
    "UploadOutcome",
    "UploadTimeline",
    "command_timeline",
    "telemetry_delay_s",
    "upload_timeline",
]


@dataclass(frozen=True, slots=True)
class LinkFaults:
    """What the link does to messages; times are vehicle seconds."""

    #: Probability that one message (either way) is lost.
    loss: float = 0.0
    #: Fixed part of the one-way latency.
    base_latency_s: float = 0.0
    #: Random part of the one-way latency (uniform on [0, jitter_s]); reorders telemetry.
    jitter_s: float = 0.0
    #: Extra probability that an ACK (MISSION_ACK, COMMAND_ACK) is lost, on top of ``loss``.
    ack_loss: float = 0.0
    #: Probability that the vehicle refuses an upload outright (MISSION_ACK with an error).
    reject: float = 0.0
    item_retry_s: float = 0.25
    ack_timeout_s: float = 1.5
    max_retries: int = 5
    #: The vehicle abandons an upload after this long without the next item (PX4 5 s, AP 8 s).
    transfer_timeout_s: float = 5.0
    #: At most this many messages in a row are lost (None: no bound); needs a LinkRandom.
    max_burst: int | None = None

    def __post_init__(self) -> None:
        for name in ("loss", "ack_loss", "reject"):
            v = getattr(self, name)
            if not 0.0 <= v < 1.0:
                raise ValueError(f"{name} must be in [0, 1), got {v!r}")
        for name in ("base_latency_s", "jitter_s", "item_retry_s", "ack_timeout_s",
                     "transfer_timeout_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be a finite number >= 0, got {v!r}")
        if self.max_retries < 0:
            raise ValueError(f"max_retries must be >= 0, got {self.max_retries!r}")
        if self.max_burst is not None and self.max_burst < 0:
            raise ValueError(f"max_burst must be >= 0 or None, got {self.max_burst!r}")

    @property
    def max_latency_s(self) -> float:
        """Worst one-way latency of a message that gets through."""
        return self.base_latency_s + self.jitter_s


class LinkRandom(random.Random):
    """The channel's random stream; it also counts the messages lost in a row, so that
    :attr:`LinkFaults.max_burst` can bound a burst of losses."""

    def __init__(self, seed: int) -> None:
        super().__init__(seed)
        self.lost_in_a_row = 0


def _latency(rng: random.Random, f: LinkFaults) -> float:
    return f.base_latency_s + rng.random() * f.jitter_s


def _leg(rng: random.Random, f: LinkFaults, extra_loss: float = 0.0) -> float | None:
    """One message: its latency, or None when it is lost."""
    lost = rng.random() < f.loss
    if extra_loss > 0.0 and rng.random() < extra_loss:
        lost = True
    latency = _latency(rng, f)  # drawn either way, so the stream of draws does not branch
    if isinstance(rng, LinkRandom):
        if lost and f.max_burst is not None and rng.lost_in_a_row >= f.max_burst:
            lost = False
        rng.lost_in_a_row = rng.lost_in_a_row + 1 if lost else 0
    return None if lost else latency


def telemetry_delay_s(rng: random.Random, f: LinkFaults) -> float | None:
    """Delay of one telemetry sample, or None when it is lost."""
    return _leg(rng, f)


def _exchange(rng: random.Random, f: LinkFaults, start_s: float, retry_s: float,
              *, reply_extra_loss: float = 0.0) -> tuple[float, float] | None:
    """A request/reply exchange retried every ``retry_s``: (request arrival, reply arrival),
    or None when no attempt got both legs through."""
    best: tuple[float, float] | None = None
    for k in range(f.max_retries + 1):
        sent = start_s + k * retry_s
        if best is not None and sent >= best[1]:
            break  # the reply is in before this retry would be sent
        out = _leg(rng, f)
        back = _leg(rng, f, reply_extra_loss)
        if out is None or back is None:
            continue
        arrival = (sent + out, sent + out + back)
        if best is None or arrival[1] < best[1]:
            best = arrival
    return best


class UploadOutcome(Enum):
    """What the companion learns about an upload."""

    ACCEPTED = "accepted"
    #: The vehicle refused or cancelled it, or the companion gave up: the old mission is flown.
    FAILED = "failed"
    #: No MISSION_ACK got through: the vehicle may or may not hold the new mission.
    UNKNOWN = "unknown"


@dataclass(frozen=True, slots=True)
class UploadTimeline:
    """When an upload takes effect on the vehicle and when the companion hears of it."""

    #: Vehicle time the new mission becomes active (None: it never does).
    applied_at_s: float | None
    #: Vehicle time the companion learns ``outcome``.
    result_at_s: float
    outcome: UploadOutcome
    #: For an UNKNOWN outcome: when the companion learns the truth (None: never, in this run).
    settled_at_s: float | None = None
    #: Messages the transfer needed (attempts, for the figures).
    exchanges: int = 0


def upload_timeline(rng: random.Random, f: LinkFaults, start_s: float,
                    n_items: int) -> UploadTimeline:
    """Draw the timeline of one mission upload of ``n_items`` items started at ``start_s``.

    >>> t = upload_timeline(random.Random(1), LinkFaults(base_latency_s=0.1), 10.0, 3)
    >>> t.outcome, round(t.applied_at_s, 3), round(t.result_at_s, 3)
    (<UploadOutcome.ACCEPTED: 'accepted'>, 10.7, 10.8)
    """
    if n_items < 1:
        raise ValueError(f"n_items must be >= 1, got {n_items!r}")
    t = start_s
    last_progress = start_s
    # COUNT -> first request, then item i -> request i+1 (n_items - 1 times)
    for i in range(n_items):
        ex = _exchange(rng, f, t, f.item_retry_s)
        if ex is None or ex[0] - last_progress > f.transfer_timeout_s:
            fail_at = t + (f.max_retries + 1) * f.item_retry_s
            return UploadTimeline(None, fail_at, UploadOutcome.FAILED, exchanges=i + 1)
        last_progress = ex[0]
        t = ex[1]
    # the last item: the vehicle applies it on arrival and answers MISSION_ACK
    if rng.random() < f.reject:
        ex = _exchange(rng, f, t, f.ack_timeout_s)
        fail_at = ex[1] if ex is not None else t + (f.max_retries + 1) * f.ack_timeout_s
        return UploadTimeline(None, fail_at, UploadOutcome.FAILED, exchanges=n_items + 1)
    out = _leg(rng, f)
    if out is None:  # the last item is lost: resent after the ACK timeout
        ex = _exchange(rng, f, t + f.ack_timeout_s, f.ack_timeout_s,
                       reply_extra_loss=f.ack_loss)
        if ex is None:
            # the companion gives up; did a resend reach the vehicle? assume not (old mission)
            fail_at = t + (f.max_retries + 2) * f.ack_timeout_s
            return UploadTimeline(None, fail_at, UploadOutcome.FAILED, exchanges=n_items + 1)
        return UploadTimeline(ex[0], ex[1], UploadOutcome.ACCEPTED, exchanges=n_items + 1)
    applied = t + out
    back = _leg(rng, f, f.ack_loss)
    if back is not None:
        return UploadTimeline(applied, applied + back, UploadOutcome.ACCEPTED,
                              exchanges=n_items + 1)
    # ACK lost: the last item is re-sent after ack_timeout_s; the vehicle re-ACKs
    ex = _exchange(rng, f, t + f.ack_timeout_s, f.ack_timeout_s, reply_extra_loss=f.ack_loss)
    if ex is not None:
        return UploadTimeline(applied, ex[1], UploadOutcome.ACCEPTED, exchanges=n_items + 2)
    unknown_at = t + (f.max_retries + 2) * f.ack_timeout_s
    settle = _exchange(rng, f, unknown_at, f.ack_timeout_s)
    return UploadTimeline(applied, unknown_at, UploadOutcome.UNKNOWN,
                          settled_at_s=None if settle is None else settle[1],
                          exchanges=n_items + 2)


@dataclass(frozen=True, slots=True)
class CommandTimeline:
    """One COMMAND_LONG: when the vehicle executes it and when its COMMAND_ACK arrives."""

    #: Vehicle time it arrives and is executed (None: lost).
    executed_at_s: float | None
    #: Vehicle time its ACK arrives (None: the command or the ACK was lost).
    acked_at_s: float | None


def command_timeline(rng: random.Random, f: LinkFaults, start_s: float, *,
                     ack_rng: random.Random | None = None) -> CommandTimeline:
    """Draw one command attempt; the COMMAND_ACK from ``ack_rng`` when given (so that the
    burst bound of a :class:`LinkRandom` ``rng`` counts the commands alone).

    >>> command_timeline(random.Random(0), LinkFaults(base_latency_s=0.5), 1.0)
    CommandTimeline(executed_at_s=1.5, acked_at_s=2.0)
    """
    out = _leg(rng, f)
    back = _leg(rng if ack_rng is None else ack_rng, f, f.ack_loss)
    if out is None:
        return CommandTimeline(None, None)
    executed = start_s + out
    return CommandTimeline(executed, None if back is None else executed + back)
