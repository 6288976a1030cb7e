"""The in-flight controller's view of ADS-B traffic: tracks in vehicle time, and conflicts.

Pure (no clock, no I/O): :class:`~companion.flight_controller.FlightController` feeds it
every :class:`~companion.flight_events.TrafficHeard` and asks, at every position report,
whether the path the vehicle is about to fly keeps the profile's ``traffic_protection_m``
from every aircraft in the altitude band over ``traffic_horizon_s``
(:func:`mission.traffic.first_loss`: time-parameterised, traffic predicted on straight
lines, its uncertainty growing with the age of its last report).

Reports are placed in **vehicle time** (``time_boot``): a report's arrival on our clock is
mapped through the last position report and the vehicle's time scale, less its ``tslc``.
At a SITL speed-up of 20, a report placed in wall time would be 20 times too young, and an
aircraft at 50 m/s misplaced by a kilometre per wall second.
"""

from __future__ import annotations

from companion.flight_events import TrafficHeard
from companion.flight_record import TrafficLog, TrafficPoint
from mission.geometry import EllipseArray, Point
from mission.setg_tg import Bounds
from mission.traffic import (
    Encounter,
    EscapePlace,
    Track,
    TrackMap,
    TrafficParams,
    TrafficReport,
    escape_place,
    first_loss,
)
from mission.vehicle import VehicleProfile, VehicleType

__all__ = ["TRAFFIC_MAX_SPEED_MPS", "TRAFFIC_SPEED_SIGMA_MPS", "TrafficGuard",
           "traffic_params"]

#: How fast a track's position uncertainty grows per second of age when its velocity is
#: valid (a heading and speed error, and the turns a straight prediction misses)
TRAFFIC_SPEED_SIGMA_MPS = 3.0
#: ... and when it is not: it could be flying anywhere at this speed (about 200 kt)
TRAFFIC_MAX_SPEED_MPS = 100.0
#: a track's positions are kept for the flight record at most this often (vehicle s)
_LOG_PERIOD_S = 1.0


def traffic_params(vehicle: VehicleProfile) -> TrafficParams:
    """The profile's traffic keys as :class:`TrafficParams`."""
    return TrafficParams(protection_m=vehicle.traffic_protection_m,
                         band_m=vehicle.traffic_band_m, stale_s=vehicle.traffic_stale_s,
                         horizon_s=vehicle.traffic_horizon_s,
                         speed_sigma_mps=TRAFFIC_SPEED_SIGMA_MPS,
                         max_speed_mps=TRAFFIC_MAX_SPEED_MPS)


class TrafficGuard:
    """Tracks (:class:`mission.traffic.TrackMap`) and the conflict checks of one flight."""

    def __init__(self, vehicle: VehicleProfile, *, bounds_m: Bounds | None = None) -> None:
        self.vehicle = vehicle
        self.params = traffic_params(vehicle)
        self.map = TrackMap(self.params)
        self.bounds_m = bounds_m
        self.logs: dict[int, TrafficLog] = {}

    @property
    def stay_radius_m(self) -> float:
        """How far from a hold's centre the vehicle may be while it holds: a fixed wing's
        orbit (its loiter radius), a multirotor's stop (0)."""
        if self.vehicle.type is VehicleType.FIXED_WING:
            return self.vehicle.loiter_radius_m
        return 0.0

    def hear(self, ev: TrafficHeard, *, boot_s: float, state_time_s: float,
             scale: float) -> str | None:
        """Place ``ev`` in vehicle time — when it was sent (``sent_boot_s``), or else by
        its arrival from the last position report (``boot_s`` at ``state_time_s`` on our
        clock) and the vehicle's time scale —; the text to log when it starts a track.
        (ADSB_VEHICLE has no time stamp. By arrival, at a SITL speed-up of 10 on a busy
        machine, 0.1-0.3 s of our event loop's lag became 1-3 s of vehicle time: a fast
        aircraft misplaced by up to 300 m, and a closest approach judged 67 m off.)"""
        sent_s = (ev.sent_boot_s if ev.sent_boot_s is not None
                  else boot_s + scale * (ev.time_s - state_time_s))
        at_boot_s = sent_s - ev.age_s
        report = TrafficReport(icao=ev.icao, time_s=at_boot_s, position_m=ev.position_m,
                               velocity_mps=ev.velocity_mps, rel_alt_m=ev.rel_alt_m,
                               callsign=ev.callsign)
        new = self.map.update(report)
        log = self.logs.get(ev.icao)
        if log is None:
            log = self.logs[ev.icao] = TrafficLog(ev.icao, ev.callsign)
        if not log.points or at_boot_s - log.points[-1].boot_s >= _LOG_PERIOD_S:
            log.points.append(TrafficPoint(at_boot_s, ev.position_m[0], ev.position_m[1],
                                           ev.rel_alt_m, ev.velocity_mps))
        if not new:
            return None
        speed = ("velocity not valid" if ev.velocity_mps is None else
                 f"{(ev.velocity_mps[0] ** 2 + ev.velocity_mps[1] ** 2) ** 0.5:.0f} m/s")
        alt = "altitude not valid" if ev.rel_alt_m is None else f"{ev.rel_alt_m:.0f} m"
        name = f" {ev.callsign}" if ev.callsign else ""
        return (f"traffic {ev.icao:06X}{name} heard at ({ev.position_m[0]:.0f}, "
                f"{ev.position_m[1]:.0f}) m, {speed}, {alt} above home")

    def tracks(self, boot_s: float, own_rel_alt_m: float | None) -> tuple[Track, ...]:
        """The tracks in the band now (stale ones dropped first)."""
        self.map.expire(boot_s)
        return self.map.tracks(own_rel_alt_m)

    def conflict(self, path_m: list[Point], boot_s: float, own_rel_alt_m: float | None, *,
                 holding: bool = False) -> Encounter | None:
        """The first predicted loss of separation over the horizon on ``path_m`` flown from
        ``boot_s`` at cruise speed (then stayed at its end; ``holding``: the vehicle holds
        there now, as on its orbit)."""
        tracks = self.tracks(boot_s, own_rel_alt_m)
        if not tracks or not path_m:
            return None
        return first_loss(path_m, self.vehicle.cruise_speed_mps, boot_s, tracks, self.params,
                          stay_radius_m=self.stay_radius_m if holding or len(path_m) == 1
                          else 0.0)

    def escape(self, position_m: Point, velocity_mps: Point, boot_s: float,
               own_rel_alt_m: float | None, *, known: EllipseArray, lead_s: float,
               goal_m: Point) -> EscapePlace:
        """Where to step aside to and hold until the traffic has passed
        (:func:`mission.traffic.escape_place`; a fixed wing's way onto the orbit, clockwise
        as the controller holds, at its minimum turn radius)."""
        turn = (self.vehicle.min_turn_radius_m
                if self.vehicle.type is VehicleType.FIXED_WING else 0.0)
        return escape_place(position_m, velocity_mps, boot_s,
                            self.tracks(boot_s, own_rel_alt_m), self.params, known=known,
                            bounds_m=self.bounds_m, speed_mps=self.vehicle.cruise_speed_mps,
                            lead_s=lead_s, stay_radius_m=self.stay_radius_m, goal_m=goal_m,
                            turn_radius_m=turn, clockwise=True)
