"""``route.json``: the result of ``companion plan`` as a JSON document.

Coordinates and lengths are in the world file's unit (``"units"``); every check's value and
limit are in the SI unit its name ends with. Non-finite numbers (an unbounded turn radius,
no obstacle to clear) are written as ``null``, so the file is strict JSON. With a geodetic
origin the waypoints and the smoothed curve are also given as ``[lat_deg, lon_deg]``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from companion.errors import OutputError
from companion.frames import LocalFrame
from mission.geometry import FloatArray
from mission.pipeline import RouteReport
from mission.world import World

__all__ = ["FORMAT_VERSION", "route_document", "write_route_json"]

#: Bumped when a field changes meaning or disappears.
FORMAT_VERSION = 1


def _num(value: float, digits: int = 12) -> float | None:
    v = float(value)
    return round(v, digits) if math.isfinite(v) else None


def _points(points_m: FloatArray, unit_m: float) -> list[list[float]]:
    # Sub-micrometre precision in every unit.
    digits = 6 + round(math.log10(unit_m))
    pts = np.round(np.asarray(points_m, dtype=float) / unit_m, digits)
    out: list[list[float]] = pts.tolist()
    return out


def route_document(report: RouteReport, world: World, *, planner_time_ms: float,
                   check_time_ms: float) -> dict[str, Any]:
    """The JSON-ready mapping of a pipeline report (see the module docstring).

    ``plan_time_ms`` is the planner plus smoothing and checks; ``planner_time_ms`` and
    ``check_time_ms`` are its two parts.
    """
    unit = world.unit_m
    plan = report.plan
    smoothed = report.smoothed
    clearance = report.clearance
    fly = report.flyable
    doc: dict[str, Any] = {
        "format": FORMAT_VERSION,
        "status": report.status.value,
        "message": report.message,
        "world": world.name,
        "planner": plan.planner,
        "units": world.units,
        "waypoints": _points(plan.waypoints_m, unit),
        "length": _num(plan.length_m / unit) if plan.ok else None,
        "raw_length": _num(plan.raw_length_m / unit) if plan.ok else None,
        "smoothed": _points(smoothed.points_m, unit) if smoothed is not None else None,
        "smoothed_length": _num(smoothed.length_m / unit) if smoothed is not None else None,
        "spacing_m": smoothed.spacing_m if smoothed is not None else None,
        "min_clearance": _num(clearance.clearance_m / unit) if clearance is not None else None,
        "min_clearance_obstacle": (
            world.obstacles[clearance.obstacle].label
            if clearance is not None and 0 <= clearance.obstacle < len(world.obstacles)
            else None
        ),
        "short_legs": [leg.describe(tuple(o.label for o in world.obstacles))
                       for leg in plan.short_legs],
        "checks": [
            {"name": c.name, "value": _num(c.value), "limit": _num(c.limit), "ok": c.ok,
             "detail": c.detail}
            for c in report.checks
        ],
        "plan_time_ms": _num(planner_time_ms + check_time_ms, 3),
        "planner_time_ms": _num(planner_time_ms, 3),
        "check_time_ms": _num(check_time_ms, 3),
        "smoothing": None if fly is None else {
            "method": fly.method,
            "corners": [
                {"point": [_num(c.point_m[0] / unit), _num(c.point_m[1] / unit)],
                 "turn_deg": _num(math.degrees(c.turn_rad), 6),
                 "fillet_radius_m": _num(c.fillet_radius_m, 6),
                 "required_radius_m": _num(c.required_radius_m, 6),
                 "max_radius_m": _num(c.max_radius_m, 6),
                 "pushed_m": _num(c.pushed_m, 6),
                 "merged": c.merged}
                for c in fly.corners
            ],
        },
    }
    if world.origin is not None:
        frame = LocalFrame.from_origin(world.origin)
        doc["geodetic"] = {
            "origin": {"lat_deg": world.origin.lat_deg, "lon_deg": world.origin.lon_deg,
                       "alt_m": world.origin.alt_m},
            "waypoints": np.round(frame.to_latlon_array(plan.waypoints_m), 9).tolist(),
            "smoothed": (np.round(frame.to_latlon_array(smoothed.points_m), 9).tolist()
                         if smoothed is not None else None),
        }
    return doc


def write_route_json(path: Path | str, document: dict[str, Any]) -> None:
    """Write ``document`` as strict JSON (no NaN/Infinity); an unwritable path is a
    :class:`~companion.errors.OutputError`."""
    p = Path(path)
    # One top-level key per line; values (point lists included) compact.
    body = ",\n".join(f" {json.dumps(k)}: {json.dumps(v, allow_nan=False)}"
                       for k, v in document.items())
    text = "{\n" + body + "\n}"
    try:
        p.write_text(text + "\n", encoding="utf-8")
    except OSError as exc:
        raise OutputError(f"{p}: cannot write ({exc.strerror})") from exc
