"""What ``companion fly`` says about ADS-B traffic: summary lines, the track file's
``traffic`` entry, and whether separation was lost (exit status 9).

The verdict is the companion's own: its reported positions against the aircraft's reports
(:func:`companion.flight_record.traffic_separations`). Separation is lost when an aircraft
in the altitude band (or of unknown altitude) came closer than ``traffic_protection_m``.
"""

from __future__ import annotations

import math
from typing import Any

from companion.flight_record import FlightReport, TrafficSeparation, traffic_separations
from mission.vehicle import VehicleProfile

__all__ = ["separation_lost", "traffic_json", "traffic_lines"]


def _separations(report: FlightReport, vehicle: VehicleProfile) -> list[TrafficSeparation]:
    return traffic_separations(report.track, report.traffic, max_gap_s=vehicle.traffic_stale_s)


def _lost(s: TrafficSeparation, vehicle: VehicleProfile) -> bool:
    in_band = s.vertical_m is None or abs(s.vertical_m) <= vehicle.traffic_band_m
    return in_band and s.min_m < vehicle.traffic_protection_m


def separation_lost(report: FlightReport, vehicle: VehicleProfile) -> list[TrafficSeparation]:
    """The aircraft whose separation was lost (empty: none)."""
    return [s for s in _separations(report, vehicle) if _lost(s, vehicle)]


def traffic_lines(report: FlightReport, vehicle: VehicleProfile) -> list[str]:
    """One line for the traffic heard, one per aircraft; nothing when none was heard."""
    if not report.traffic and not report.traffic_unused:
        return []
    unused = (f", {report.traffic_unused} reports not used (their flags)"
              if report.traffic_unused else "")
    lines = [f"traffic: {len(report.traffic)} aircraft heard, {report.traffic_holds} steps "
             f"aside; protection {vehicle.traffic_protection_m:.0f} m within "
             f"+-{vehicle.traffic_band_m:.0f} m of our altitude{unused}"]
    for s in _separations(report, vehicle):
        name = f" {s.callsign}" if s.callsign else ""
        vert = "altitude unknown" if s.vertical_m is None else f"{s.vertical_m:+.0f} m vertically"
        lost = "  SEPARATION LOST" if _lost(s, vehicle) else ""
        lines.append(f"traffic {s.icao:06X}{name}: closest {s.min_m:.0f} m (reported "
                     f"positions) at vehicle time {s.boot_s:.1f} s, {vert}{lost}")
    return lines


def traffic_json(report: FlightReport, vehicle: VehicleProfile) -> dict[str, Any]:
    """The track file's ``traffic`` entry."""

    def num(x: float | None) -> float | None:
        return None if x is None or not math.isfinite(x) else round(x, 3)

    seps = {s.icao: s for s in _separations(report, vehicle)}
    aircraft = []
    for log in report.traffic:
        s = seps.get(log.icao)
        aircraft.append({
            "icao": log.icao, "callsign": log.callsign,
            "min_separation_m": None if s is None else num(s.min_m),
            "at_vehicle_time_s": None if s is None else num(s.boot_s),
            "vertical_m": None if s is None else num(s.vertical_m),
            "lost": s is not None and _lost(s, vehicle),
            "reports": [[num(p.boot_s), round(p.x_m, 2), round(p.y_m, 2), num(p.rel_alt_m),
                         None if p.velocity_mps is None else [round(v, 2)
                                                              for v in p.velocity_mps]]
                        for p in log.points],
            "conflicts": [{"vehicle_time_s": num(c.boot_s), "predicted_at_s": num(c.at_boot_s),
                           "traffic_m": [num(c.traffic_m[0]), num(c.traffic_m[1])],
                           "own_m": [num(c.own_m[0]), num(c.own_m[1])],
                           "separation_m": num(c.separation_m),
                           "required_m": num(c.required_m),
                           "hold_center_m": [num(c.hold_center_m[0]),
                                             num(c.hold_center_m[1])]}
                          for c in log.conflicts]})
    return {"protection_m": vehicle.traffic_protection_m, "band_m": vehicle.traffic_band_m,
            "steps_aside": report.traffic_holds, "reports_not_used": report.traffic_unused,
            "report_columns": ["vehicle_time_s", "x_m", "y_m", "rel_alt_m", "velocity_mps"],
            "aircraft": aircraft}
