"""The world a route is planned in: bounds, obstacles, start, goal, safety margin.

:func:`world_from_mapping` validates a plain mapping (what a YAML world file parses to) and
builds a :class:`World` with every length converted to metres. It reads no files: the
caller (``companion.config``) parses YAML and hands the mapping in. Every error names the
field, the value and what was expected.

File format (``units`` applies to every length in the file)::

    name: demo
    units: m                 # m (default) or km
    bounds: [xmin, ymin, xmax, ymax]
    r_safe: 50
    start: [x, y]
    goal: [x, y]
    origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488}   # optional
    obstacles:
      - {center: [x, y], a: 300, b: 120, theta_deg: 30}
      - {polygon: [[x, y], [x, y], [x, y]]}
    unknown_obstacles: []    # optional, same forms; known only once sensed
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from mission.enclosing import enclosing_ellipse
from mission.errors import InvalidGeometryError, InvalidWorldError
from mission.geometry import Ellipse, Point

__all__ = ["UNITS_M", "GeoOrigin", "Obstacle", "World", "world_from_mapping"]

#: Metres per world-file unit.
UNITS_M: dict[str, float] = {"m": 1.0, "km": 1000.0}

_TOP_KEYS = {"name", "units", "bounds", "r_safe", "start", "goal", "origin", "obstacles",
             "unknown_obstacles", "traffic"}
_REQUIRED = ("bounds", "start", "goal")
_ELLIPSE_KEYS = {"center", "a", "b", "theta_deg"}
_ORIGIN_KEYS = {"lat_deg", "lon_deg", "alt_m"}


@dataclass(frozen=True, slots=True)
class GeoOrigin:
    """The geodetic point of local (0, 0); x, y are east and north in its ENU plane."""

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0


@dataclass(frozen=True, slots=True)
class Obstacle:
    """One obstacle: its enclosing ellipse (not inflated) and, if given, its footprint."""

    ellipse: Ellipse
    label: str
    polygon: tuple[Point, ...] | None = None


@dataclass(frozen=True, slots=True)
class World:
    """A validated world, every length in metres (``unit_m`` converts back to file units)."""

    name: str
    units: str
    bounds_m: tuple[float, float, float, float]
    r_safe_m: float
    start_m: Point
    goal_m: Point
    obstacles: tuple[Obstacle, ...]
    unknown_obstacles: tuple[Obstacle, ...] = ()
    origin: GeoOrigin | None = None

    @property
    def unit_m(self) -> float:
        """Metres per unit of the world file."""
        return UNITS_M[self.units]

    def inflated(self, *, include_unknown: bool = False) -> tuple[Ellipse, ...]:
        """The obstacles' ellipses inflated by ``r_safe_m`` (eq. 1)."""
        obs = self.obstacles + (self.unknown_obstacles if include_unknown else ())
        return tuple(o.ellipse.inflated(self.r_safe_m) for o in obs)

    def in_bounds(self, x_m: float, y_m: float) -> bool:
        """True when the point is inside the bounds (edges included)."""
        x0, y0, x1, y1 = self.bounds_m
        return x0 <= x_m <= x1 and y0 <= y_m <= y1


# -- validation helpers ------------------------------------------------------------------
def _number(field: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidWorldError(field, f"expected a number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise InvalidWorldError(field, f"expected a finite number, got {value!r}")
    return out


def _point(field: str, value: Any) -> Point:
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 2:
        raise InvalidWorldError(field, f"expected [x, y], got {value!r}")
    return (_number(f"{field}[0]", value[0]), _number(f"{field}[1]", value[1]))


def _check_keys(field: str, data: Mapping[str, Any], allowed: set[str],
                required: Sequence[str]) -> None:
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise InvalidWorldError(
            field or "world", f"unknown key {unknown[0]!r} (allowed: {', '.join(sorted(allowed))})"
        )
    for key in required:
        if key not in data:
            where = f"{field}." if field else ""
            raise InvalidWorldError(f"{where}{key}", "missing (required)")


def _obstacle(field: str, raw: Any, scale: float) -> Obstacle:
    if not isinstance(raw, Mapping):
        raise InvalidWorldError(field, f"expected a mapping, got {raw!r}")
    if "polygon" in raw:
        _check_keys(field, raw, {"polygon"}, ())
        verts = raw["polygon"]
        if not isinstance(verts, Sequence) or isinstance(verts, str):
            raise InvalidWorldError(f"{field}.polygon", f"expected a list of [x, y], got {verts!r}")
        pts = tuple(
            (p[0] * scale, p[1] * scale)
            for p in (_point(f"{field}.polygon[{i}]", v) for i, v in enumerate(verts))
        )
        try:
            ellipse = enclosing_ellipse(np.array(pts))
        except InvalidGeometryError as exc:
            raise InvalidWorldError(f"{field}.polygon", str(exc)) from exc
        return Obstacle(ellipse, field, pts)
    _check_keys(field, raw, _ELLIPSE_KEYS, ("center", "a", "b"))
    cx, cy = _point(f"{field}.center", raw["center"])
    a = _number(f"{field}.a", raw["a"])
    b = _number(f"{field}.b", raw["b"])
    for key, val in (("a", a), ("b", b)):
        if val <= 0.0:
            raise InvalidWorldError(f"{field}.{key}", f"expected a semi-axis > 0, got {val!r}")
    theta = _number(f"{field}.theta_deg", raw.get("theta_deg", 0.0))
    return Obstacle(Ellipse(cx * scale, cy * scale, a * scale, b * scale, math.radians(theta)),
                    field)


def _obstacles(field: str, raw: Any, scale: float) -> tuple[Obstacle, ...]:
    if raw is None:
        return ()
    if not isinstance(raw, Sequence) or isinstance(raw, str):
        raise InvalidWorldError(field, f"expected a list of obstacles, got {raw!r}")
    return tuple(_obstacle(f"{field}[{i}]", o, scale) for i, o in enumerate(raw))


def _origin(raw: Any) -> GeoOrigin | None:
    if raw is None:
        return None
    if not isinstance(raw, Mapping):
        raise InvalidWorldError("origin", f"expected a mapping with lat_deg, lon_deg, got {raw!r}")
    _check_keys("origin", raw, _ORIGIN_KEYS, ("lat_deg", "lon_deg"))
    lat = _number("origin.lat_deg", raw["lat_deg"])
    lon = _number("origin.lon_deg", raw["lon_deg"])
    alt = _number("origin.alt_m", raw.get("alt_m", 0.0))
    if not -90.0 <= lat <= 90.0:
        raise InvalidWorldError("origin.lat_deg", f"expected a latitude in [-90, 90], got {lat!r}")
    if not -180.0 <= lon <= 180.0:
        raise InvalidWorldError("origin.lon_deg",
                                f"expected a longitude in [-180, 180], got {lon!r}")
    return GeoOrigin(lat, lon, alt)


def _unknown_keys(data: Mapping[str, Any]) -> list[tuple[str, str, set[str]]]:
    """Every unknown key of the file: (where, key, allowed keys there)."""
    found = [("world", str(k), _TOP_KEYS) for k in sorted(set(data) - _TOP_KEYS, key=str)]
    origin = data.get("origin")
    if isinstance(origin, Mapping):
        found += [("origin", str(k), _ORIGIN_KEYS)
                  for k in sorted(set(origin) - _ORIGIN_KEYS, key=str)]
    for group in ("obstacles", "unknown_obstacles"):
        raw = data.get(group)
        if not isinstance(raw, Sequence) or isinstance(raw, str):
            continue
        for i, obs in enumerate(raw):
            if not isinstance(obs, Mapping):
                continue
            allowed = {"polygon"} if "polygon" in obs else _ELLIPSE_KEYS
            found += [(f"{group}[{i}]", str(k), allowed)
                      for k in sorted(set(obs) - allowed, key=str)]
    return found


def _check_unknown(data: Mapping[str, Any]) -> None:
    """Report every unknown key of the file at once (one at a time costs a run per typo)."""
    found = _unknown_keys(data)
    if not found:
        return
    if len(found) == 1:
        where, key, allowed = found[0]
        raise InvalidWorldError(where, f"unknown key {key!r} (allowed: "
                                       f"{', '.join(sorted(allowed))})")
    parts = []
    for where, key, allowed in found:
        place = key if where == "world" else f"{where}.{key}"
        parts.append(f"{place!r} (allowed: {', '.join(sorted(allowed))})")
    raise InvalidWorldError("world", f"{len(found)} unknown keys: {'; '.join(parts)}")


def world_from_mapping(data: Any) -> World:
    """Validate a parsed world file and return the :class:`World`, lengths in metres.

    >>> w = world_from_mapping({"units": "km", "bounds": [0, 0, 10, 10], "r_safe": 0.1,
    ...     "start": [1, 1], "goal": [9, 9],
    ...     "obstacles": [{"center": [5, 5], "a": 2, "b": 1, "theta_deg": 45}]})
    >>> w.goal_m, w.obstacles[0].ellipse.a_m, w.r_safe_m
    ((9000.0, 9000.0), 2000.0, 100.0)
    """
    if not isinstance(data, Mapping):
        raise InvalidWorldError("world", f"expected a mapping at the top level, got {data!r}")
    _check_unknown(data)
    _check_keys("", data, _TOP_KEYS, _REQUIRED)
    name = data.get("name", "world")
    if not isinstance(name, str):
        raise InvalidWorldError("name", f"expected a string, got {name!r}")
    units = data.get("units", "m")
    if not isinstance(units, str) or units not in UNITS_M:
        raise InvalidWorldError("units", f"expected one of m, km, got {units!r}")
    scale = UNITS_M[units]

    raw_bounds = data["bounds"]
    if not isinstance(raw_bounds, Sequence) or isinstance(raw_bounds, str) or len(raw_bounds) != 4:
        raise InvalidWorldError("bounds", f"expected [xmin, ymin, xmax, ymax], got {raw_bounds!r}")
    x0, y0, x1, y1 = (_number(f"bounds[{i}]", v) * scale for i, v in enumerate(raw_bounds))
    if not (x0 < x1 and y0 < y1):
        raise InvalidWorldError("bounds",
                                f"expected xmin < xmax and ymin < ymax, got {raw_bounds!r}")

    r_safe = _number("r_safe", data.get("r_safe", 0.0)) * scale
    if r_safe < 0.0:
        raise InvalidWorldError("r_safe", f"expected a margin >= 0, got {data.get('r_safe')!r}")

    sx, sy = _point("start", data["start"])
    gx, gy = _point("goal", data["goal"])
    start, goal = (sx * scale, sy * scale), (gx * scale, gy * scale)

    world = World(
        name=name,
        units=units,
        bounds_m=(x0, y0, x1, y1),
        r_safe_m=r_safe,
        start_m=start,
        goal_m=goal,
        obstacles=_obstacles("obstacles", data.get("obstacles"), scale),
        unknown_obstacles=_obstacles("unknown_obstacles", data.get("unknown_obstacles"), scale),
        origin=_origin(data.get("origin")),
    )
    if math.dist(start, goal) <= 1e-9 * max(x1 - x0, y1 - y0):
        raise InvalidWorldError("goal", f"{data['goal']!r} is the start; a route needs a goal "
                                        f"apart from the start")
    for field, (px, py) in (("start", start), ("goal", goal)):
        if not world.in_bounds(px, py):
            raise InvalidWorldError(
                field, f"{data[field]!r} is outside the bounds {list(raw_bounds)!r}"
            )
        for obs in world.obstacles + world.unknown_obstacles:
            if obs.ellipse.inflated(r_safe).contains(px, py):
                raise InvalidWorldError(
                    field,
                    f"{data[field]!r} is inside the inflated obstacle {obs.label} "
                    f"(r_safe = {r_safe / scale:g} {units})",
                )
    return world
