"""ADS-B traffic from the vehicle: ADSB_VEHICLE in, :class:`TrafficHeard` (or why not) out.

An autopilot with an ADS-B receiver (ArduPilot's ``ADSB_TYPE``; the SITL stub's ``traffic``
world key) forwards every aircraft it hears as ADSB_VEHICLE. ``flags`` say which fields are
valid, and nothing else in a report is trusted:

* no ``VALID_COORDS`` (or a latitude/longitude outside the globe): the report is dropped;
* no ``VALID_ALTITUDE``: the aircraft is taken to be at our altitude (kept in any band);
* no ``VALID_HEADING`` or no ``VALID_VELOCITY``: the velocity is unknown, and the track's
  uncertainty grows at the fastest speed traffic is assumed to fly
  (:data:`companion.traffic_guard.TRAFFIC_MAX_SPEED_MPS`);
* ``tslc`` (whole seconds since the receiver last heard it, rounded up) ages the position
  by ``tslc - 1`` seconds: ArduPilot sends 1 for an aircraft heard within the last second
  (its SITL's positions, placed at their arrival, matched an independent observer's within
  0.3 s; aged by a whole second they would be 40-120 m behind its simulated aircraft).

The altitude is above mean sea level (geometric, ``altitude_type`` 1, or pressure/QNH, 0:
the two differ by the weather, tens of metres, which the altitude band must allow for);
it is made relative to home's altitude, as our own ``relative_alt`` is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from companion import messages as m
from companion.flight_events import TrafficHeard
from companion.frames import LocalFrame, e7_to_deg

__all__ = ["ADSB_FLAGS_SIMULATED", "ADSB_FLAGS_VALID_ALTITUDE", "ADSB_FLAGS_VALID_COORDS",
           "ADSB_FLAGS_VALID_HEADING", "ADSB_FLAGS_VALID_VELOCITY", "AdsbDropped",
           "traffic_from_message"]

ADSB_FLAGS_VALID_COORDS = 1
ADSB_FLAGS_VALID_ALTITUDE = 2
ADSB_FLAGS_VALID_HEADING = 4
ADSB_FLAGS_VALID_VELOCITY = 8
ADSB_FLAGS_SIMULATED = 64


@dataclass(frozen=True, slots=True)
class AdsbDropped:
    """A report that was not used, and why."""

    icao: int
    why: str


def traffic_from_message(msg: m.AdsbVehicle, *, time_s: float, frame: LocalFrame,
                         home_alt_amsl_m: float, sent_boot_s: float | None = None
                         ) -> TrafficHeard | AdsbDropped:
    """``msg``, received at ``time_s`` (our clock; sent at vehicle time ``sent_boot_s`` if
    known), in the world's local frame (module notes).

    >>> from mission.world import GeoOrigin
    >>> frame = LocalFrame.from_origin(GeoOrigin(47.0, 8.0, 400.0))
    >>> def msg(flags):
    ...     return m.AdsbVehicle(0xA1B2C3, 470000000, 80010000, 1, 450_000, 9000, 4000, 0,
    ...                          "N1", 1, 2, flags, 1200)
    >>> t = traffic_from_message(msg(15), time_s=10.0, frame=frame, home_alt_amsl_m=400.0)
    >>> round(t.position_m[0]), [round(v, 6) for v in t.velocity_mps], t.rel_alt_m, t.age_s
    (76, [40.0, 0.0], 50.0, 1.0)
    >>> traffic_from_message(msg(1), time_s=10.0, frame=frame, home_alt_amsl_m=400.0).velocity_mps
    >>> traffic_from_message(msg(14), time_s=10.0, frame=frame, home_alt_amsl_m=400.0).why
    'its position is not valid (flags 0x000e lack VALID_COORDS)'
    """
    icao = int(msg.ICAO_address)
    flags = int(msg.flags)
    if not flags & ADSB_FLAGS_VALID_COORDS:
        return AdsbDropped(icao, f"its position is not valid (flags 0x{flags:04x} lack "
                                 f"VALID_COORDS)")
    lat_deg, lon_deg = e7_to_deg(msg.lat), e7_to_deg(msg.lon)
    if not (abs(lat_deg) <= 90.0 and abs(lon_deg) <= 180.0):
        return AdsbDropped(icao, f"its position ({lat_deg}, {lon_deg}) deg is off the globe")
    position_m = frame.to_local(lat_deg, lon_deg)
    velocity_mps = None
    if flags & ADSB_FLAGS_VALID_HEADING and flags & ADSB_FLAGS_VALID_VELOCITY:
        speed_mps = msg.hor_velocity / 100.0
        course_rad = math.radians(msg.heading / 100.0)
        velocity_mps = (speed_mps * math.sin(course_rad), speed_mps * math.cos(course_rad))
    rel_alt_m = None
    if flags & ADSB_FLAGS_VALID_ALTITUDE:
        rel_alt_m = msg.altitude / 1000.0 - home_alt_amsl_m
    return TrafficHeard(time_s=time_s, icao=icao, position_m=position_m,
                        velocity_mps=velocity_mps, rel_alt_m=rel_alt_m,
                        age_s=max(0.0, float(msg.tslc) - 1.0),
                        callsign=msg.callsign.strip("\x00 "), sent_boot_s=sent_boot_s)
