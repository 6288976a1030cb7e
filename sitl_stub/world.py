"""The world file: bounds, start, goal, origin and obstacles, read and validated here.

The stub reads the same YAML format as the planner, but with its own code (it must not
import ``mission``), so that a parsing bug cannot cancel out between planner and judge::

    name: demo
    units: m                 # m (default) or km: every length in this file is in this unit
    bounds: [xmin, ymin, xmax, ymax]
    r_safe: 50               # optional (default 0): margin added to both semi-axes
    start: [x, y]
    goal: [x, y]
    origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488}   # optional
    obstacles:
      - {center: [x, y], a: 300, b: 120, theta_deg: 30}
      - {polygon: [[x, y], [x, y], [x, y]]}
    unknown_obstacles: [...]  # optional, same forms
    traffic:                  # optional: ADS-B traffic the stub simulates (sitl_stub.traffic)
      - icao: 0xA1B2C3        # 24-bit ICAO address, unique in the list
        callsign: "N123AB"    # optional, at most 8 ASCII characters
        start: [x, y]         # position at traffic time 0 (file units)
        heading_deg: 90       # course over ground at t = 0, clockwise from north
        speed_mps: 50         # ground speed, (0, 350]
        turn_rate_dps: 0      # optional, + = clockwise, |.| <= 10
        alt_m: 40             # above home (the flat ground at the origin's altitude)
        climb_mps: 0          # optional, + up
        appear_s: 0           # optional: transmits from this traffic time on
        silent_after_s: null  # optional, > appear_s: stops transmitting after it
        valid: [coords, altitude, heading, velocity, callsign, vertical_velocity]

Every length is converted to metres on reading. Unknown keys are rejected (a typo such as
``obstacle:`` would otherwise silently remove the obstacles the report judges against).
"""

from __future__ import annotations

import enum
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from sitl_stub.errors import ConfigError

__all__ = [
    "DEFAULT_ORIGIN",
    "MAX_TRAFFIC_CLIMB_MPS",
    "MAX_TRAFFIC_SPEED_MPS",
    "MAX_TRAFFIC_TURN_RATE_DPS",
    "UNITS_M",
    "AdsbValid",
    "EllipseObstacle",
    "Obstacle",
    "Origin",
    "PolygonObstacle",
    "TrafficSpec",
    "World",
    "load_world",
    "world_from_mapping",
]

log = logging.getLogger(__name__)

#: Metres per world-file unit.
UNITS_M: dict[str, float] = {"m": 1.0, "km": 1000.0}

_TOP_KEYS = frozenset(
    {
        "name",
        "units",
        "bounds",
        "r_safe",
        "start",
        "goal",
        "origin",
        "obstacles",
        "unknown_obstacles",
        "traffic",
    }
)
_REQUIRED = ("bounds", "start", "goal")
_ELLIPSE_KEYS = frozenset({"center", "a", "b", "theta_deg"})
_ORIGIN_KEYS = frozenset({"lat_deg", "lon_deg", "alt_m"})
_TRAFFIC_KEYS = frozenset(
    {
        "icao",
        "callsign",
        "start",
        "heading_deg",
        "speed_mps",
        "turn_rate_dps",
        "alt_m",
        "climb_mps",
        "appear_s",
        "silent_after_s",
        "valid",
    }
)
_TRAFFIC_REQUIRED = ("icao", "start", "heading_deg", "speed_mps", "alt_m")
#: Fastest traffic ground speed accepted (m/s).
MAX_TRAFFIC_SPEED_MPS = 350.0
#: Fastest traffic turn accepted (deg/s, either way).
MAX_TRAFFIC_TURN_RATE_DPS = 10.0
#: Fastest traffic climb or descent accepted (m/s): ADSB_VEHICLE.ver_velocity is int16 cm/s.
MAX_TRAFFIC_CLIMB_MPS = 327.0
_ICAO_LIMIT = 2**24
_CALLSIGN_MAX = 8


@dataclass(frozen=True, slots=True)
class Origin:
    """Geodetic point of local (0, 0); local x, y are east/north in its WGS84 ENU plane."""

    lat_deg: float
    lon_deg: float
    alt_m: float


#: The origin used when the world file gives none.
DEFAULT_ORIGIN = Origin(lat_deg=47.3977, lon_deg=8.5456, alt_m=488.0)


@dataclass(frozen=True, slots=True)
class EllipseObstacle:
    """An elliptic obstacle (not inflated), in metres.

    ``theta_rad`` is the inclination of the ``a_m`` axis from the x (east) axis,
    counter-clockwise.
    """

    label: str
    center_x_m: float
    center_y_m: float
    a_m: float
    b_m: float
    theta_rad: float


@dataclass(frozen=True, slots=True)
class PolygonObstacle:
    """A footprint polygon (not inflated), vertices in metres, in file order."""

    label: str
    vertices_m: tuple[tuple[float, float], ...]


Obstacle = EllipseObstacle | PolygonObstacle


class AdsbValid(enum.IntFlag):
    """The ADSB_FLAGS a traffic entry's ``valid`` list may set (their MAVLink values).

    The world file names them in lower case: ``coords``, ``altitude``, ``heading``,
    ``velocity``, ``callsign``, ``vertical_velocity``.
    """

    COORDS = 1  # ADSB_FLAGS_VALID_COORDS
    ALTITUDE = 2  # ADSB_FLAGS_VALID_ALTITUDE
    HEADING = 4  # ADSB_FLAGS_VALID_HEADING
    VELOCITY = 8  # ADSB_FLAGS_VALID_VELOCITY
    CALLSIGN = 16  # ADSB_FLAGS_VALID_CALLSIGN
    VERTICAL_VELOCITY = 128  # ADSB_FLAGS_VERTICAL_VELOCITY_VALID


_VALID_NAMES: dict[str, AdsbValid] = {f.name.lower(): f for f in AdsbValid if f.name}
_ALL_VALID = AdsbValid(sum(_VALID_NAMES.values()))


@dataclass(frozen=True, slots=True)
class TrafficSpec:
    """One simulated aircraft of the world file, in metres, seconds and degrees.

    Its motion starts when the vehicle first arms (traffic time 0): from ``start_x_m``,
    ``start_y_m`` (local east/north) on course ``heading_deg`` (clockwise from north) at
    ``speed_mps``, turning at ``turn_rate_dps`` (+ clockwise; 0 = straight), at ``alt_m``
    above home changing by ``climb_mps`` (+ up). ADSB_VEHICLE is sent for traffic times in
    [``appear_s``, ``silent_after_s``] (None: no end), with the flags of ``valid``.
    """

    label: str
    icao: int
    callsign: str
    start_x_m: float
    start_y_m: float
    heading_deg: float
    speed_mps: float
    turn_rate_dps: float
    alt_m: float
    climb_mps: float
    appear_s: float
    silent_after_s: float | None
    valid: AdsbValid


@dataclass(frozen=True, slots=True)
class World:
    """A validated world; every length in metres (``unit_m`` converts back to file units)."""

    name: str
    units: str
    bounds_m: tuple[float, float, float, float]
    r_safe_m: float
    start_m: tuple[float, float]
    goal_m: tuple[float, float]
    origin: Origin
    obstacles: tuple[Obstacle, ...]
    unknown_obstacles: tuple[Obstacle, ...]
    traffic: tuple[TrafficSpec, ...] = ()

    @property
    def unit_m(self) -> float:
        """Metres per unit of the world file."""
        return UNITS_M[self.units]


def load_world(path: str | Path) -> World:
    """Read and validate a world YAML file.

    Raises
    ------
    ConfigError
        If the file cannot be read or parsed, or a field is invalid; the message starts with
        the file name and names the field.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read world file: {exc.strerror or exc}") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{p}: not valid YAML: {exc}") from exc
    try:
        return world_from_mapping(data, default_name=p.stem)
    except ConfigError as exc:
        raise ConfigError(f"{p}: {exc}") from exc


def world_from_mapping(data: Any, *, default_name: str = "world") -> World:
    """Validate a parsed world mapping and convert it to metres.

    >>> w = world_from_mapping({"units": "km", "bounds": [0, 0, 10, 10], "r_safe": 0.05,
    ...                         "start": [1, 1], "goal": [9, 9],
    ...                         "obstacles": [{"center": [5, 5], "a": 1, "b": 0.5}]})
    >>> w.r_safe_m, w.obstacles[0].a_m, w.origin.alt_m
    (50.0, 1000.0, 488.0)
    """
    if not isinstance(data, Mapping):
        raise ConfigError(f"expected a mapping at the top level, got {_show(data)}")
    _check_keys("", data, _TOP_KEYS, _REQUIRED)
    name = data.get("name", default_name)
    if not isinstance(name, str):
        raise ConfigError(f"name: expected a string, got {_show(name)}")
    units = data.get("units", "m")
    if units not in UNITS_M:
        raise ConfigError(f"units: expected one of {sorted(UNITS_M)}, got {_show(units)}")
    scale = UNITS_M[units]
    bounds = _numbers("bounds", data["bounds"], 4)
    x0, y0, x1, y1 = (v * scale for v in bounds)
    if not (x0 < x1 and y0 < y1):
        raise ConfigError(
            f"bounds: expected [xmin, ymin, xmax, ymax] with xmin < xmax and ymin < ymax, "
            f"got {list(bounds)}"
        )
    r_safe = _number("r_safe", data.get("r_safe", 0.0))
    if r_safe < 0.0:
        raise ConfigError(f"r_safe: expected a number >= 0, got {r_safe!r}")
    start = _point("start", data["start"], scale)
    goal = _point("goal", data["goal"], scale)
    for label, (px, py) in (("start", start), ("goal", goal)):
        if not (x0 <= px <= x1 and y0 <= py <= y1):
            log.warning("%s (%.1f m, %.1f m) is outside the bounds", label, px, py)
    origin = _origin(data.get("origin"))
    obstacles = _obstacles("obstacles", data.get("obstacles", []), scale)
    unknown = _obstacles("unknown_obstacles", data.get("unknown_obstacles", []), scale)
    traffic = _traffic("traffic", data.get("traffic", []), scale)
    return World(
        name=name,
        units=units,
        bounds_m=(x0, y0, x1, y1),
        r_safe_m=r_safe * scale,
        start_m=start,
        goal_m=goal,
        origin=origin,
        obstacles=obstacles,
        unknown_obstacles=unknown,
        traffic=traffic,
    )


# -- validation helpers -----------------------------------------------------------------
def _show(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _check_keys(
    field: str, data: Mapping[Any, Any], allowed: frozenset[str], required: Sequence[str]
) -> None:
    where = f"{field}." if field else ""
    for key in data:
        if key not in allowed:
            raise ConfigError(
                f"{where}{key}: unknown key (expected one of {', '.join(sorted(allowed))})"
            )
    for key in required:
        if key not in data:
            raise ConfigError(f"{where}{key}: missing (required)")


def _number(field: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"{field}: expected a number, got {_show(value)}")
    out = float(value)
    if not math.isfinite(out):
        raise ConfigError(f"{field}: expected a finite number, got {_show(value)}")
    return out


def _numbers(field: str, value: Any, n: int) -> tuple[float, ...]:
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != n:
        raise ConfigError(f"{field}: expected a list of {n} numbers, got {_show(value)}")
    return tuple(_number(f"{field}[{i}]", v) for i, v in enumerate(value))


def _point(field: str, value: Any, scale: float) -> tuple[float, float]:
    if not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 2:
        raise ConfigError(f"{field}: expected [x, y], got {_show(value)}")
    return (_number(f"{field}[0]", value[0]) * scale, _number(f"{field}[1]", value[1]) * scale)


def _origin(raw: Any) -> Origin:
    if raw is None:
        return DEFAULT_ORIGIN
    if not isinstance(raw, Mapping):
        raise ConfigError(
            f"origin: expected a mapping {{lat_deg, lon_deg, alt_m}}, got {_show(raw)}"
        )
    _check_keys("origin", raw, _ORIGIN_KEYS, ("lat_deg", "lon_deg"))
    lat = _number("origin.lat_deg", raw["lat_deg"])
    lon = _number("origin.lon_deg", raw["lon_deg"])
    alt = _number("origin.alt_m", raw.get("alt_m", DEFAULT_ORIGIN.alt_m))
    if not -90.0 < lat < 90.0:
        raise ConfigError(f"origin.lat_deg: expected a latitude in (-90, 90), got {lat!r}")
    if not -180.0 <= lon <= 180.0:
        raise ConfigError(f"origin.lon_deg: expected a longitude in [-180, 180], got {lon!r}")
    return Origin(lat_deg=lat, lon_deg=lon, alt_m=alt)


def _obstacles(field: str, raw: Any, scale: float) -> tuple[Obstacle, ...]:
    if raw is None:
        return ()
    if not isinstance(raw, Sequence) or isinstance(raw, str):
        raise ConfigError(f"{field}: expected a list of obstacles, got {_show(raw)}")
    return tuple(_obstacle(f"{field}[{i}]", item, scale) for i, item in enumerate(raw))


def _obstacle(field: str, raw: Any, scale: float) -> Obstacle:
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{field}: expected a mapping (ellipse or polygon), got {_show(raw)}")
    if "polygon" in raw:
        _check_keys(field, raw, frozenset({"polygon"}), ("polygon",))
        verts = raw["polygon"]
        if not isinstance(verts, Sequence) or isinstance(verts, str) or len(verts) < 3:
            raise ConfigError(
                f"{field}.polygon: expected a list of >= 3 [x, y] vertices, got {_show(verts)}"
            )
        pts = tuple(_point(f"{field}.polygon[{i}]", v, scale) for i, v in enumerate(verts))
        if _polygon_area(pts) <= 0.0:
            raise ConfigError(
                f"{field}.polygon: expected a polygon with non-zero area, got {_show(verts)}"
            )
        return PolygonObstacle(label=field, vertices_m=pts)
    _check_keys(field, raw, _ELLIPSE_KEYS, ("center", "a", "b"))
    cx, cy = _point(f"{field}.center", raw["center"], scale)
    a = _number(f"{field}.a", raw["a"])
    b = _number(f"{field}.b", raw["b"])
    for key, val in (("a", a), ("b", b)):
        if val <= 0.0:
            raise ConfigError(f"{field}.{key}: expected a semi-axis > 0, got {val!r}")
    theta = _number(f"{field}.theta_deg", raw.get("theta_deg", 0.0))
    return EllipseObstacle(
        label=field,
        center_x_m=cx,
        center_y_m=cy,
        a_m=a * scale,
        b_m=b * scale,
        theta_rad=math.radians(theta),
    )


def _polygon_area(pts: Sequence[tuple[float, float]]) -> float:
    s = 0.0
    for (x0, y0), (x1, y1) in zip(pts, (*pts[1:], pts[0]), strict=True):
        s += x0 * y1 - x1 * y0
    return abs(s) / 2.0


def _traffic(field: str, raw: Any, scale: float) -> tuple[TrafficSpec, ...]:
    if raw is None:
        return ()
    if not isinstance(raw, Sequence) or isinstance(raw, str):
        raise ConfigError(f"{field}: expected a list of aircraft, got {_show(raw)}")
    out = tuple(_aircraft(f"{field}[{i}]", item, scale) for i, item in enumerate(raw))
    seen: dict[int, str] = {}
    for spec in out:
        if spec.icao in seen:
            raise ConfigError(
                f"{spec.label}.icao: expected an address unique in the list, got "
                f"0x{spec.icao:06X} (also {seen[spec.icao]}.icao)"
            )
        seen[spec.icao] = spec.label
    return out


def _aircraft(field: str, raw: Any, scale: float) -> TrafficSpec:
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{field}: expected a mapping (one aircraft), got {_show(raw)}")
    _check_keys(field, raw, _TRAFFIC_KEYS, _TRAFFIC_REQUIRED)
    icao = raw["icao"]
    if isinstance(icao, bool) or not isinstance(icao, int) or not 0 < icao < _ICAO_LIMIT:
        raise ConfigError(
            f"{field}.icao: expected a 24-bit ICAO address, an integer in (0, 0xFFFFFF] "
            f"(e.g. 0xA1B2C3), got {_show(icao)}"
        )
    callsign = raw.get("callsign", "")
    if (
        not isinstance(callsign, str)
        or len(callsign) > _CALLSIGN_MAX
        or not (callsign.isascii() and callsign.isprintable())
    ):
        raise ConfigError(
            f"{field}.callsign: expected a string of at most {_CALLSIGN_MAX} printable ASCII "
            f"characters, got {_show(callsign)}"
        )
    sx, sy = _point(f"{field}.start", raw["start"], scale)
    heading = _number(f"{field}.heading_deg", raw["heading_deg"])
    if not -360.0 <= heading <= 360.0:
        raise ConfigError(
            f"{field}.heading_deg: expected a course in [-360, 360] degrees, got {heading!r}"
        )
    speed = _number(f"{field}.speed_mps", raw["speed_mps"])
    if not 0.0 < speed <= MAX_TRAFFIC_SPEED_MPS:
        raise ConfigError(
            f"{field}.speed_mps: expected a ground speed in (0, {MAX_TRAFFIC_SPEED_MPS:g}] m/s, "
            f"got {speed!r}"
        )
    turn = _number(f"{field}.turn_rate_dps", raw.get("turn_rate_dps", 0.0))
    if abs(turn) > MAX_TRAFFIC_TURN_RATE_DPS:
        raise ConfigError(
            f"{field}.turn_rate_dps: expected a turn rate in [-{MAX_TRAFFIC_TURN_RATE_DPS:g}, "
            f"{MAX_TRAFFIC_TURN_RATE_DPS:g}] deg/s, got {turn!r}"
        )
    alt = _number(f"{field}.alt_m", raw["alt_m"])
    climb = _number(f"{field}.climb_mps", raw.get("climb_mps", 0.0))
    if abs(climb) > MAX_TRAFFIC_CLIMB_MPS:
        raise ConfigError(
            f"{field}.climb_mps: expected a vertical speed in [-{MAX_TRAFFIC_CLIMB_MPS:g}, "
            f"{MAX_TRAFFIC_CLIMB_MPS:g}] m/s (ADSB_VEHICLE carries int16 cm/s), got {climb!r}"
        )
    appear = _number(f"{field}.appear_s", raw.get("appear_s", 0.0))
    if appear < 0.0:
        raise ConfigError(f"{field}.appear_s: expected a traffic time >= 0 s, got {appear!r}")
    silent_raw = raw.get("silent_after_s")
    silent = None if silent_raw is None else _number(f"{field}.silent_after_s", silent_raw)
    if silent is not None and not silent > appear:
        raise ConfigError(
            f"{field}.silent_after_s: expected a traffic time > appear_s ({appear:g} s) or "
            f"null, got {silent!r}"
        )
    return TrafficSpec(
        label=field,
        icao=icao,
        callsign=callsign,
        start_x_m=sx,
        start_y_m=sy,
        heading_deg=heading % 360.0,
        speed_mps=speed,
        turn_rate_dps=turn,
        alt_m=alt,
        climb_mps=climb,
        appear_s=appear,
        silent_after_s=silent,
        valid=_valid(f"{field}.valid", raw.get("valid")),
    )


def _valid(field: str, raw: Any) -> AdsbValid:
    if raw is None:
        return _ALL_VALID
    names = ", ".join(_VALID_NAMES)
    if not isinstance(raw, Sequence) or isinstance(raw, str):
        raise ConfigError(f"{field}: expected a list of flag names ({names}), got {_show(raw)}")
    flags = AdsbValid(0)
    for i, name in enumerate(raw):
        if not isinstance(name, str) or name not in _VALID_NAMES:
            raise ConfigError(f"{field}[{i}]: expected one of {names}, got {_show(name)}")
        flags |= _VALID_NAMES[name]
    return flags
