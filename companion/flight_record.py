"""What a flight did: the reported track, the routes, the replans, the holds and the verdict.

Plain values, filled in by :class:`companion.flight_controller.FlightController`; written by
``companion fly --track`` (:func:`companion.fly_cmd.report_json`) and drawn by
:mod:`companion.fly_plot`.
"""

from __future__ import annotations

import math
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

    @property
    def flown_m(self) -> float:
        """Length of the reported track."""
        return path_length_m(np.array([(p.x_m, p.y_m) for p in self.track]).reshape(-1, 2))

    @property
    def entered(self) -> tuple[str, ...]:
        """Labels of the known or sensed obstacles whose real outline the track entered."""
        return () if self.verdict is None else self.verdict.entered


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
