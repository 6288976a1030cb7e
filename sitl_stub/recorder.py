"""Ground truth: the track (CSV) and the report (JSON) the SITL tests judge by.

Track CSV, one row per simulation step, columns::

    t_s, x_<unit>, y_<unit>, lat_deg, lon_deg, alt_m, heading_deg, mode, armed, current_seq

x/y are local east/north in the world file's unit (``<unit>`` is ``m`` or ``km``), alt is AMSL,
heading is the compass course (0 = north, clockwise), mode is the stub's mode name
(MISSION, HOLD, RTL, ...), armed is 0/1 and current_seq the current mission item. When the
world has traffic, every aircraft's true position follows, three columns each after those:
``traffic_<ICAO>_x_<unit>, traffic_<ICAO>_y_<unit>, traffic_<ICAO>_alt_m`` (ICAO as six
upper-case hex digits, alt AMSL; at its start until the vehicle first arms).

The report (schema ``sitl_stub.report/1``) is described in :func:`Recorder.report`. Lengths
in the report are metres whatever the world unit (``world.unit_m`` converts).
"""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from sitl_stub.autopilot import Autopilot
from sitl_stub.clearance import ClearanceMonitor, ObstacleClearance
from sitl_stub.geo import LocalFrame
from sitl_stub.mission_store import MissionType
from sitl_stub.traffic import Separation, SeparationMonitor
from sitl_stub.world import World

__all__ = ["REPORT_SCHEMA", "Recorder", "write_json_atomic"]

REPORT_SCHEMA = "sitl_stub.report/1"


def write_json_atomic(path: Path, data: dict[str, Any]) -> None:
    """Write JSON to ``path`` via a temporary file and rename, so readers never see half a file."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    os.replace(tmp, path)


def _finite(value: float) -> float | None:
    return value if math.isfinite(value) else None


class Recorder:
    """Accumulates the track, distance, goal distance and clearances."""

    def __init__(self, world: World, frame: LocalFrame, *, acceptance_radius_m: float) -> None:
        self._world = world
        self._frame = frame
        self._acceptance_m = acceptance_radius_m
        self._rows: list[tuple[float, float, float, float, float, str, int, int]] = []
        self._clearance = ClearanceMonitor(world)
        self._separation = SeparationMonitor(world.traffic, ground_alt_m=world.origin.alt_m)
        self._traffic_rows: list[tuple[tuple[float, float, float], ...]] = []
        self.distance_m = 0.0
        self.airborne_s = 0.0
        self.max_alt_m = -math.inf
        self.min_goal_distance_m = math.inf
        self.goal_reached_t_s: float | None = None
        self._last: tuple[float, float] | None = None
        self._last_t_s = 0.0

    def record(self, t_s: float, ap: Autopilot, *, traffic_t_s: float = 0.0) -> None:
        """Record the state at the end of one step (``traffic_t_s``: the traffic's clock)."""
        v = ap.vehicle
        heading = (90.0 - math.degrees(v.heading_rad)) % 360.0
        self._rows.append(
            (
                t_s,
                v.x_m,
                v.y_m,
                v.alt_m,
                heading,
                ap.mode.value,
                int(ap.armed),
                ap.navigator.current_seq,
            )
        )
        if self._last is not None:
            self.distance_m += math.hypot(v.x_m - self._last[0], v.y_m - self._last[1])
        if not v.on_ground:
            self.airborne_s += t_s - self._last_t_s
        self._last = (v.x_m, v.y_m)
        self._last_t_s = t_s
        self.max_alt_m = max(self.max_alt_m, v.alt_m)
        gx, gy = self._world.goal_m
        d_goal = math.hypot(v.x_m - gx, v.y_m - gy)
        if d_goal < self.min_goal_distance_m:
            self.min_goal_distance_m = d_goal
        if self.goal_reached_t_s is None and d_goal <= self._acceptance_m:
            self.goal_reached_t_s = t_s
        self._clearance.add(t_s, v.x_m, v.y_m)
        if self._world.traffic:
            self._traffic_rows.append(
                self._separation.add(
                    t_s, traffic_t_s, (v.x_m, v.y_m, v.alt_m), active=ap.armed and not v.on_ground
                )
            )

    # -- track ---------------------------------------------------------------------------------
    def write_track(self, path: Path) -> None:
        """Write the track CSV (atomically)."""
        unit = self._world.units
        scale = 1.0 / self._world.unit_m
        xy = np.asarray([(r[1], r[2]) for r in self._rows], dtype=float).reshape(-1, 2)
        lat, lon = self._frame.to_geodetic_many(xy)
        tmp = path.with_name(path.name + ".tmp")
        with tmp.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(
                [
                    "t_s",
                    f"x_{unit}",
                    f"y_{unit}",
                    "lat_deg",
                    "lon_deg",
                    "alt_m",
                    "heading_deg",
                    "mode",
                    "armed",
                    "current_seq",
                    *(
                        f"traffic_{s.icao:06X}_{col}"
                        for s in self._world.traffic
                        for col in (f"x_{unit}", f"y_{unit}", "alt_m")
                    ),
                ]
            )
            for i, (t, x, y, alt, hdg, mode, armed, cur) in enumerate(self._rows):
                extra = [
                    value
                    for tx, ty, talt in (self._traffic_rows[i] if self._world.traffic else ())
                    for value in (_length(tx, unit, scale), _length(ty, unit, scale),
                                  f"{talt:.2f}")
                ]
                w.writerow(
                    [
                        f"{t:.3f}",
                        f"{x * scale:.6g}" if unit != "m" else f"{x:.3f}",
                        f"{y * scale:.6g}" if unit != "m" else f"{y:.3f}",
                        f"{lat[i]:.8f}",
                        f"{lon[i]:.8f}",
                        f"{alt:.2f}",
                        f"{hdg:.2f}",
                        mode,
                        armed,
                        cur,
                        *extra,
                    ]
                )
        os.replace(tmp, path)

    # -- report --------------------------------------------------------------------------------
    def report(
        self,
        ap: Autopilot,
        *,
        final: bool,
        wall_s: float,
        speedup: float,
        internal_errors: int = 0,
        snapshot: int = 0,
    ) -> dict[str, Any]:
        """The report as a JSON-ready dict.

        Keys: ``schema``, ``final`` (False for periodic snapshots), ``snapshot`` (counts
        every write: 1, 2, ...; SIGUSR1 forces one), ``internal_errors``
        (messages whose handling raised; must be 0), ``flavour``,
        ``vehicle_type``, ``world`` {name, units, unit_m, r_safe_m, start_m, goal_m},
        ``sim_time_s``, ``wall_time_s``, ``speedup`` {requested, achieved},
        ``distance_flown_m`` (horizontal), ``airborne_time_s``, ``max_alt_m``,
        ``final_state`` {x_m, y_m, lat_deg, lon_deg, alt_m, rel_alt_m, heading_deg, mode, armed,
        on_ground, current_seq}, ``mission`` {count, total, first_seq, last_seq, state,
        generation, last_item_reached (MISSION_ITEM_REACHED for the last seq; never for a
        final NAV_LOITER_UNLIM), last_position_reached (within acceptance of the last
        positional item's location, + the orbit radius for a loitering fixed wing)},
        ``items_reached`` [{seq, t_s, command,
        mission_generation}], ``goal`` {x_m, y_m, acceptance_radius_m, min_distance_m, reached,
        reached_t_s}, ``clearance`` {obstacles: [...], unknown_obstacles: [...],
        min_clearance_m, min_inflated_clearance_m, entered_obstacle, entered_inflated,
        known: {...}, unknown: {...}} where each obstacle entry is {label, kind,
        min_clearance_m, min_clearance_at {t_s, x_m, y_m}, min_inflated_clearance_m,
        min_inflated_at, entered, entered_inflated}. Clearances are signed (negative = inside);
        null means "no obstacle" / "no track yet". ``traffic`` [{icao, callsign,
        min_separation_m, at_t_s, at_traffic_t_s, vertical_m}] per aircraft of the world: the
        closest horizontal approach to the vehicle over the steps where it was armed and
        airborne (exact between steps for linear motion), when (simulated and traffic time)
        and the aircraft's altitude minus the vehicle's then (null: never armed and
        airborne); ``min_traffic_separation_m`` the smallest of them (null: no traffic).
        """
        v = ap.vehicle
        lat, lon = self._frame.to_geodetic(v.x_m, v.y_m)
        home_alt = ap.home.alt_m if ap.home is not None else ap.ground_alt_m
        nav = ap.navigator
        results = self._clearance.results()
        known = [r for r in results if r.known]
        unknown = [r for r in results if not r.known]
        gx, gy = self._world.goal_m
        separations = self._separation.results()

        return {
            "schema": REPORT_SCHEMA,
            "final": final,
            "snapshot": snapshot,
            "internal_errors": internal_errors,
            "flavour": ap.traits.flavour.value,
            "vehicle_type": ap.profile.type.value,
            "world": {
                "name": self._world.name,
                "units": self._world.units,
                "unit_m": self._world.unit_m,
                "r_safe_m": self._world.r_safe_m,
                "start_m": list(self._world.start_m),
                "goal_m": [gx, gy],
            },
            "sim_time_s": round(ap.now_s, 6),
            "wall_time_s": round(wall_s, 3),
            "speedup": {
                "requested": speedup,
                "achieved": round(ap.now_s / wall_s, 2) if wall_s > 0 else None,
            },
            "distance_flown_m": self.distance_m,
            "airborne_time_s": self.airborne_s,
            "max_alt_m": _finite(self.max_alt_m),
            "final_state": {
                "x_m": v.x_m,
                "y_m": v.y_m,
                "lat_deg": lat,
                "lon_deg": lon,
                "alt_m": v.alt_m,
                "rel_alt_m": v.alt_m - home_alt,
                "heading_deg": (90.0 - math.degrees(v.heading_rad)) % 360.0,
                "mode": ap.mode.value,
                "armed": ap.armed,
                "on_ground": v.on_ground,
                "current_seq": nav.current_seq,
            },
            "mission": {
                "count": len(nav.items),
                "total": nav.total if nav.has_mission else 0,
                "first_seq": 1 if ap.traits.home_at_seq0 else 0,
                "last_seq": nav.last_seq,
                "state": nav.state.name,
                "generation": ap.store.generation[MissionType.MISSION],
                "last_item_reached": ap.last_item_reached,
                "last_position_reached": ap.last_position_reached,
            },
            "items_reached": [
                {
                    "seq": r.seq,
                    "t_s": round(r.t_s, 3),
                    "command": r.command,
                    "mission_generation": r.mission_generation,
                }
                for r in ap.reached
            ],
            "goal": {
                "x_m": gx,
                "y_m": gy,
                "acceptance_radius_m": self._acceptance_m,
                "min_distance_m": _finite(self.min_goal_distance_m),
                "reached": self.goal_reached_t_s is not None,
                "reached_t_s": self.goal_reached_t_s,
            },
            "clearance": {
                "obstacles": [_obstacle_json(r) for r in known],
                "unknown_obstacles": [_obstacle_json(r) for r in unknown],
                **_summary(results),
                "known": _summary(known),
                "unknown": _summary(unknown),
            },
            "traffic": [_separation_json(r) for r in separations],
            "min_traffic_separation_m": _rounded(
                _finite(min((r.min_separation_m for r in separations), default=math.inf))
            ),
        }

    def traffic_separations(self) -> list[Separation]:
        """Every aircraft's closest approach so far (see :meth:`report`)."""
        return self._separation.results()


def _length(value_m: float, unit: str, scale: float) -> str:
    return f"{value_m * scale:.6g}" if unit != "m" else f"{value_m:.3f}"


def _rounded(value: float | None) -> float | None:
    return None if value is None else round(value, 3)


def _separation_json(r: Separation) -> dict[str, Any]:
    return {
        "icao": r.icao,
        "callsign": r.callsign,
        "min_separation_m": _rounded(_finite(r.min_separation_m)),
        "at_t_s": _rounded(r.at_t_s),
        "at_traffic_t_s": _rounded(r.at_traffic_t_s),
        "vertical_m": _rounded(r.vertical_m),
    }


def _obstacle_json(r: ObstacleClearance) -> dict[str, Any]:
    def at(p: tuple[float, float, float]) -> dict[str, float | None]:
        return {"t_s": _finite(p[0]), "x_m": _finite(p[1]), "y_m": _finite(p[2])}

    return {
        "label": r.label,
        "kind": r.kind,
        "min_clearance_m": _finite(r.min_clearance_m),
        "min_clearance_at": at(r.min_clearance_at),
        "min_inflated_clearance_m": _finite(r.min_inflated_clearance_m),
        "min_inflated_at": at(r.min_inflated_at),
        "entered": r.entered,
        "entered_inflated": r.entered_inflated,
    }


def _summary(results: list[ObstacleClearance]) -> dict[str, Any]:
    return {
        "min_clearance_m": _finite(min((r.min_clearance_m for r in results), default=math.inf)),
        "min_inflated_clearance_m": _finite(
            min((r.min_inflated_clearance_m for r in results), default=math.inf)
        ),
        "entered_obstacle": any(r.entered for r in results),
        "entered_inflated": any(r.entered_inflated for r in results),
    }
