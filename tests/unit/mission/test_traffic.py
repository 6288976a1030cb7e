"""mission.traffic: where a fixed wing steps aside to, its way onto the orbit included."""

from __future__ import annotations

import math

import numpy as np

from mission.geometry import Ellipse, EllipseArray
from mission.orbit_capture import Orbit, orbit_capture_m
from mission.traffic import Track, TrafficParams, TrafficReport, escape_place

PARAMS = TrafficParams(300.0, 100.0, 10.0, 60.0, 3.0, 100.0)
#: far off to the north and flying away: every candidate is clear of it
FAR = Track(TrafficReport(1, 0.0, (0.0, 9000.0), (0.0, 60.0), 0.0), 0.0, 1)


def test_a_planes_way_onto_its_orbit_is_kept_out_of_the_known_obstacles() -> None:
    """Simulated traffic flights 134 and 138: a plane asked to orbit round the point it
    reaches after the lead meets the circle off its tangent and swings out 150 m past it.
    An obstacle out there, clear of the circle itself, is entered unless the way onto the
    orbit is checked (``turn_radius_m``)."""
    ahead = (40.0, 0.0)
    swing = np.asarray(orbit_capture_m(ahead, 0.0, Orbit(ahead, 250.0, True), 200.0,
                                       step_m=20.0))
    out = np.hypot(swing[:, 0] - ahead[0], swing[:, 1] - ahead[1])
    k = int(np.argmax(out))
    assert out[k] > 380.0  # the swing goes far past the 250 m circle
    ang = math.atan2(swing[k, 1], swing[k, 0] - ahead[0])
    known = EllipseArray([Ellipse(ahead[0] + 360.0 * math.cos(ang), 360.0 * math.sin(ang),
                                  60.0, 60.0, 0.0)])
    kw = {"known": known, "bounds_m": None, "speed_mps": 20.0, "lead_s": 2.0,
          "stay_radius_m": 250.0}

    def way_clear(center: tuple[float, float]) -> bool:
        way = orbit_capture_m(ahead, 0.0, Orbit(center, 250.0, True), 200.0, step_m=20.0)
        return known.polyline_min_value(np.asarray(way)) >= 1.0

    blind = escape_place((0.0, 0.0), (20.0, 0.0), 0.0, [FAR], PARAMS, **kw)
    assert blind.clear and blind.center_m == ahead and not way_clear(blind.center_m)
    seen = escape_place((0.0, 0.0), (20.0, 0.0), 0.0, [FAR], PARAMS, turn_radius_m=200.0,
                        **kw)
    assert seen.clear and seen.center_m != ahead and way_clear(seen.center_m)
