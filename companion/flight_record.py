"""What a flight did: the reported track, the routes, the replans, the holds and the verdict.

Plain values, filled in by :class:`companion.flight_controller.FlightController`; written by
``companion fly --track`` (:func:`companion.fly_cmd.report_json`) and drawn by
:mod:`companion.fly_plot`.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from companion.flight_events import FinishReason
from mission.flight_route import RouteReason
from mission.geometry import Ellipse, Point, path_length_m
from mission.track_check import TrackVerdict

__all__ = ["FlightReport", "HoldRecord", "ReplanRecord", "TrackPoint", "record_position"]

#: the flight record keeps a position every this many metres / vehicle seconds
_TRACK_SPACING_M = 25.0
_TRACK_PERIOD_S = 5.0


@dataclass(frozen=True, slots=True, kw_only=True)
class TrackPoint:
    """One reported position: wall seconds since the start command, the vehicle's own
    boot time, local metres, altitude above home, the mission item it flies to."""

    t_s: float
    boot_s: float
    x_m: float
    y_m: float
    rel_alt_m: float
    seq: int


@dataclass(frozen=True, slots=True, kw_only=True)
class ReplanRecord:
    """One replan attempt as logged (``ok``: the vehicle accepted the new mission).

    ``ack_ms`` from the start of the upload to the vehicle's MISSION_ACK; ``current_ms`` to
    MISSION_CURRENT showing the new item (NaN: not confirmed); ``attempt`` counts the
    attempts at the same conflict (1: the first)."""

    index: int
    t_s: float
    boot_s: float
    reason: RouteReason
    trigger: tuple[str, ...]
    position_m: Point
    plan_ms: float
    ack_ms: float
    current_ms: float
    verify_ms: float
    planner: str
    note: str
    items: int
    first_seq: int
    ok: bool = True
    message: str = ""
    attempt: int = 1


@dataclass(frozen=True, slots=True, kw_only=True)
class HoldRecord:
    """One hold the companion commanded: when, where the vehicle was, the hold's centre,
    why (the distance to the conflict and the budget it was below), and the command's
    latency (NaN: not accepted)."""

    t_s: float
    boot_s: float
    position_m: Point
    center_m: Point
    radius_m: float
    reason: str
    conflict_m: float
    budget_m: float
    accepted: bool
    ack_ms: float


@dataclass(frozen=True, slots=True)
class TrafficPoint:
    """One ADS-B report as placed: vehicle time, position, altitude above home and velocity
    (None: not valid)."""

    boot_s: float
    x_m: float
    y_m: float
    rel_alt_m: float | None
    velocity_mps: Point | None


@dataclass(frozen=True, slots=True)
class TrafficConflict:
    """A predicted loss of separation the companion stepped aside for: when it was seen
    (vehicle time), when it would have come, where the aircraft and we would have been."""

    boot_s: float
    at_boot_s: float
    traffic_m: Point
    own_m: Point
    separation_m: float
    required_m: float
    hold_center_m: Point


@dataclass(slots=True)
class TrafficLog:
    """One aircraft as the companion heard it (for the track file and the plot)."""

    icao: int
    callsign: str = ""
    points: list[TrafficPoint] = field(default_factory=list)
    conflicts: list[TrafficConflict] = field(default_factory=list)


@dataclass
class FlightReport:
    """What ``fly`` did (also after the flight ended early)."""

    flavour: str
    strategy: str
    reached_goal: bool = False
    message: str = ""
    finish_reason: FinishReason | None = None
    initial_route_m: list[Point] = field(default_factory=list)
    routes_m: list[list[Point]] = field(default_factory=list)
    track: list[TrackPoint] = field(default_factory=list)
    replans: list[ReplanRecord] = field(default_factory=list)
    holds: list[HoldRecord] = field(default_factory=list)
    sensed: list[str] = field(default_factory=list)
    #: every sensed obstacle, real outline (for the track file and the plot)
    sensed_real: list[tuple[str, Ellipse]] = field(default_factory=list)
    unsensed: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    time_scale: float = 1.0
    link_losses: int = 0
    #: times the vehicle was taken back into AUTO after its mission ran out
    mode_recoveries: int = 0
    #: set-current attempts that were not confirmed (each was retried)
    set_current_retries: int = 0
    #: the goal's closest approach by the reported track
    closest_goal_m: float = math.inf
    #: the companion's own judgement of its track against every obstacle it knows
    verdict: TrackVerdict | None = None
    #: every ADS-B aircraft heard, its reports as placed in vehicle time
    traffic: list[TrafficLog] = field(default_factory=list)
    #: holds the companion stepped aside to for traffic
    traffic_holds: int = 0
    #: ADS-B reports not used (their flags: companion.adsb)
    traffic_unused: int = 0

    @property
    def flown_m(self) -> float:
        """Length of the reported track."""
        return path_length_m(np.array([(p.x_m, p.y_m) for p in self.track]).reshape(-1, 2))

    @property
    def entered(self) -> tuple[str, ...]:
        """Labels of the known or sensed obstacles whose real outline the track entered."""
        return () if self.verdict is None else self.verdict.entered


@dataclass(frozen=True, slots=True)
class TrafficSeparation:
    """An aircraft's closest approach to the reported track: horizontal separation, when
    (vehicle s), and the altitude difference then (None: its altitude was not valid)."""

    icao: int
    callsign: str
    min_m: float
    boot_s: float
    vertical_m: float | None


def _traffic_at(points: Sequence[TrafficPoint], boot_s: float, max_gap_s: float
                ) -> tuple[Point, float | None] | None:
    """Where the aircraft was at ``boot_s`` by its reports: between two reports at most
    ``max_gap_s`` apart, interpolated; within ``max_gap_s`` after the last one (or one
    before a gap), carried on at its velocity; otherwise unknown (None)."""
    times = [p.boot_s for p in points]
    k = bisect.bisect_right(times, boot_s)
    if k == 0:
        return None
    a = points[k - 1]
    if k < len(points) and points[k].boot_s - a.boot_s <= max_gap_s:
        b = points[k]
        f = (boot_s - a.boot_s) / max(b.boot_s - a.boot_s, 1e-9)
        alt = (None if a.rel_alt_m is None or b.rel_alt_m is None
               else a.rel_alt_m + f * (b.rel_alt_m - a.rel_alt_m))
        return (a.x_m + f * (b.x_m - a.x_m), a.y_m + f * (b.y_m - a.y_m)), alt
    dt = boot_s - a.boot_s
    if dt > max_gap_s:
        return None
    vx, vy = a.velocity_mps if a.velocity_mps is not None else (0.0, 0.0)
    return (a.x_m + vx * dt, a.y_m + vy * dt), a.rel_alt_m


def _own_at(track: Sequence[TrackPoint], times: Sequence[float], boot_s: float
            ) -> tuple[Point, float]:
    """Our reported position and altitude at ``boot_s`` (within the track's span),
    interpolated between the two track points around it."""
    k = min(max(bisect.bisect_right(times, boot_s), 1), len(track) - 1)
    a, b = track[k - 1], track[k]
    f = 0.0 if b.boot_s <= a.boot_s else min(1.0, max(0.0, (boot_s - a.boot_s)
                                                        / (b.boot_s - a.boot_s)))
    return ((a.x_m + f * (b.x_m - a.x_m), a.y_m + f * (b.y_m - a.y_m)),
            a.rel_alt_m + f * (b.rel_alt_m - a.rel_alt_m))


def traffic_separations(track: Sequence[TrackPoint], logs: Sequence[TrafficLog], *,
                        max_gap_s: float) -> list[TrafficSeparation]:
    """Each heard aircraft's closest approach to the reported track, judged from the two
    sets of reports alone (the companion's own verdict; a SITL's ground truth may differ by
    the reports' noise and age). At every time either side reported, both are placed (our
    track interpolated; the aircraft by :func:`_traffic_at`, not judged where unknown), and
    between two such times both move in straight lines, so the closest approach of that
    piece is exact (a thinned track point every ~13 m missed 65 m of an aircraft closing
    at 70 m/s).

    >>> track = [TrackPoint(t_s=t, boot_s=t, x_m=10.0 * t, y_m=0.0, rel_alt_m=40.0, seq=1)
    ...          for t in (0, 10)]
    >>> log = TrafficLog(0xA1, points=[TrafficPoint(0.0, 50.0, 500.0, 40.0, (0.0, -100.0))])
    >>> s = traffic_separations(track, [log], max_gap_s=10.0)[0]
    >>> round(s.min_m), s.boot_s, s.vertical_m
    (0, 5.0, 0.0)
    """
    out: list[TrafficSeparation] = []
    if not track:
        return out
    own_times = [p.boot_s for p in track]
    t_first, t_last = own_times[0], own_times[-1]
    for log in logs:
        times = sorted({*own_times, *(p.boot_s for p in log.points
                                      if t_first <= p.boot_s <= t_last)})
        best: tuple[float, float, float | None] | None = None
        prev: tuple[float, Point, float, Point, float | None] | None = None
        for t in times:
            at = _traffic_at(log.points, t, max_gap_s)
            if at is None:
                prev = None
                continue
            own, own_alt = _own_at(track, own_times, t)
            cur = (t, own, own_alt, at[0], at[1])
            f = 1.0
            if prev is not None:  # the closest approach of the straight piece before t
                r0 = (prev[3][0] - prev[1][0], prev[3][1] - prev[1][1])
                dr = (cur[3][0] - cur[1][0] - r0[0], cur[3][1] - cur[1][1] - r0[1])
                dd = dr[0] * dr[0] + dr[1] * dr[1]
                f = 1.0 if dd <= 0.0 else min(1.0, max(0.0, -(r0[0] * dr[0] + r0[1] * dr[1])
                                                       / dd))
            a = prev if prev is not None else cur
            x0, y0 = a[3][0] - a[1][0], a[3][1] - a[1][1]
            x1, y1 = cur[3][0] - cur[1][0], cur[3][1] - cur[1][1]
            d = math.hypot(x0 + f * (x1 - x0), y0 + f * (y1 - y0))
            if best is None or d < best[0]:
                alt0, alt1 = a[4], cur[4]
                vertical = (None if alt0 is None or alt1 is None else
                            alt0 + f * (alt1 - alt0) - (a[2] + f * (cur[2] - a[2])))
                best = (d, a[0] + f * (t - a[0]), vertical)
            prev = cur
        if best is not None:
            out.append(TrafficSeparation(log.icao, log.callsign, *best))
    return out


def record_position(track: list[TrackPoint], point: TrackPoint) -> None:
    """Add a reported position to a flight record, thinned: the latest position is always
    the last entry, and it stays when the next one arrives if it lies ``_TRACK_SPACING_M``
    from the entry before, is ``_TRACK_PERIOD_S`` of vehicle time later, or the item flown
    to changes (10 Hz positions at 20 m/s were ~8 MB per flight hour; about a tenth now).

    >>> track: list[TrackPoint] = []
    >>> for i in range(101):
    ...     record_position(track, TrackPoint(t_s=i / 10, boot_s=i / 10, x_m=2.0 * i,
    ...                                       y_m=0.0, rel_alt_m=100.0, seq=1))
    >>> [p.x_m for p in track]
    [0.0, 26.0, 52.0, 78.0, 104.0, 130.0, 156.0, 182.0, 200.0]
    """
    if len(track) >= 2:
        kept, last = track[-2], track[-1]
        if (last.seq == kept.seq == point.seq
                and math.hypot(last.x_m - kept.x_m, last.y_m - kept.y_m) < _TRACK_SPACING_M
                and last.boot_s - kept.boot_s < _TRACK_PERIOD_S):
            track[-1] = point
            return
    track.append(point)
