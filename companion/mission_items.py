"""Build, check and compare MISSION_ITEM_INT items: the route, the fence, the home slot.

Pure functions (no I/O, no pymavlink). A *plan* is the list of real items numbered from 0
(what a QGC ``.plan`` holds); :func:`for_vehicle` adds ArduPilot's home placeholder at
seq 0 and :func:`from_vehicle` strips it again (INTEROP §1.10).

Mission (INTEROP §1.5, §6 item 4): NAV_WAYPOINT in frame 3 (GLOBAL_RELATIVE_ALT, ints
lat/lon·1e7) at the profile altitude with param2 = acceptance radius; NAV_TAKEOFF first
(at the start, ArduCopter refuses AUTO on the ground without it) unless disabled; last a
loiter (fixed wing default), land (multirotor default) or RTL item, or nothing. The route's
first point is where the vehicle is or takes off, so the waypoints are ``route[1:]``.

Fence (INTEROP §1.9): each inflated ellipse as an exclusion polygon (5002, param1 = vertex
count, clockwise vertices) circumscribing it — vertices on the ellipse enlarged by
``margin`` and scaled by 1/cos(π/N) — or as an exclusion circle (5004) of radius
``a + margin``. The route must stay outside the fence zones too, or the autopilot's fence
would trip on the planned route: :func:`fence_keepout` gives the ellipses that contain each
zone, for planning and checking.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np

from companion.frames import LocalFrame, deg_to_e7, e7_to_deg
from companion.messages import (
    GLOBAL_FRAMES,
    Flavour,
    MavCmd,
    MavFrame,
    MissionItem,
    MissionType,
)
from companion.readback import STORED, Storage
from mission.errors import ConstraintViolation
from mission.geometry import Ellipse, EllipseArray, FloatArray, Point
from mission.vehicle import VehicleProfile, VehicleType

__all__ = [
    "DEFAULT_FENCE_VERTICES",
    "DEGE7_TOLERANCE_M",
    "FenceShape",
    "Finish",
    "HomeLocation",
    "MissionOptions",
    "build_fence",
    "build_mission",
    "check_clear",
    "circumscribed_polygon",
    "fence_keepout",
    "fence_polygons_local",
    "for_vehicle",
    "from_vehicle",
    "home_of",
    "item_mismatches",
    "resample_curve",
    "route_of_items",
    "tail_fillers",
    "validate_items",
    "verify_fence_contains",
    "with_current",
    "with_fillers",
]

#: Vertices per fence polygon (overshoot 1/cos(π/24) - 1 = 0.86 % of the axes).
DEFAULT_FENCE_VERTICES = 24
#: Extra metres around each inflated ellipse before the fence polygon is built, so the
#: 1e-7 degree rounding of the vertices (≤ 1.1 cm) can never cut into the ellipse.
DEFAULT_FENCE_MARGIN_M = 0.5
#: NAV_TAKEOFF param1 (minimum pitch, planes; ignored by multirotors), degrees.
TAKEOFF_PITCH_DEG = 15.0
#: Largest z that MISSION_ITEM_INT may carry for our purposes (sanity bound), metres.
_MAX_ALT_M = 10_000.0
#: Largest number of items ArduPilot / PX4 accept everywhere (both hold far more on SITL).
MAX_ITEMS = 700
_LAT_E7_MAX = 900_000_000
_LON_E7_MAX = 1_800_000_000


class Finish(Enum):
    """What the mission does at the goal."""

    LOITER = "loiter"
    LAND = "land"
    RTL = "rtl"
    NONE = "none"

    @classmethod
    def default_for(cls, vehicle: VehicleProfile) -> Finish:
        """Fixed wing: loiter at the goal; multirotor: land there."""
        return cls.LAND if vehicle.type is VehicleType.MULTIROTOR else cls.LOITER


class FenceShape(Enum):
    """How an ellipse becomes a fence exclusion zone."""

    POLYGON = "polygon"
    CIRCLE = "circle"


@dataclass(frozen=True, slots=True)
class HomeLocation:
    """Home (ArduPilot's seq 0; a QGC plan's ``plannedHomePosition``), altitude AMSL."""

    lat_deg: float
    lon_deg: float
    alt_amsl_m: float = 0.0


@dataclass(frozen=True, slots=True)
class MissionOptions:
    """How a route becomes a mission; ``finish`` None takes the profile's default."""

    takeoff: bool = True
    finish: Finish | None = None
    loiter_radius_m: float | None = None
    #: Centre of the finish loiter (local metres); None: the route's last point.
    loiter_center_m: tuple[float, float] | None = None
    loiter_clockwise: bool = True


# -- mission -------------------------------------------------------------------------------
def _position_item(seq: int, command: int, lat_deg: float, lon_deg: float, alt_m: float, *,
                   p1: float = 0.0, p2: float = 0.0, p3: float = 0.0,
                   p4: float = math.nan) -> MissionItem:
    return MissionItem(seq=seq, frame=int(MavFrame.GLOBAL_RELATIVE_ALT), command=int(command),
                       current=0, autocontinue=1, param1=p1, param2=p2, param3=p3, param4=p4,
                       x=deg_to_e7(lat_deg), y=deg_to_e7(lon_deg), z=float(alt_m),
                       mission_type=int(MissionType.MISSION))


def build_mission(route_m: FloatArray, frame: LocalFrame, vehicle: VehicleProfile,
                  options: MissionOptions = MissionOptions()) -> tuple[MissionItem, ...]:
    """The mission items (numbered from 0, no home slot) flying ``route_m``.

    Parameters
    ----------
    route_m : ndarray, shape (n, 2)
        Local east/north metres, the vehicle's start (or current position) first, the
        goal last; ``n >= 2``.
    frame : LocalFrame
        The world's tangent plane.
    vehicle : VehicleProfile
        Altitude, acceptance radius, type (for the default finish), turn radius.
    options : MissionOptions
        Takeoff and finish choices.

    Examples
    --------
    >>> from mission.vehicle import DEFAULT_VEHICLE
    >>> items = build_mission(np.array([[0.0, 0.0], [1000.0, 0.0]]),
    ...                       LocalFrame(47.0, 8.0), DEFAULT_VEHICLE)
    >>> [(i.seq, i.command, i.frame) for i in items]
    [(0, 22, 3), (1, 16, 3), (2, 17, 3)]
    """
    pts = np.asarray(route_m, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        raise ValueError(f"a route needs at least 2 points (start and goal), got {len(pts)}")
    if not np.all(np.isfinite(pts)):
        raise ValueError("route has non-finite coordinates")
    latlon = frame.to_latlon_array(pts)
    alt = vehicle.altitude_m
    items: list[MissionItem] = []
    if options.takeoff:
        items.append(_position_item(0, MavCmd.NAV_TAKEOFF, latlon[0, 0], latlon[0, 1], alt,
                                    p1=TAKEOFF_PITCH_DEG))
    for lat, lon in latlon[1:]:
        items.append(_position_item(len(items), MavCmd.NAV_WAYPOINT, lat, lon, alt,
                                    p2=vehicle.acceptance_radius_m))
    goal_lat, goal_lon = latlon[-1]
    finish = options.finish or Finish.default_for(vehicle)
    if finish is Finish.LOITER:
        radius = options.loiter_radius_m
        if radius is None:
            radius = vehicle.min_turn_radius_m or vehicle.acceptance_radius_m
        lat, lon = goal_lat, goal_lon
        if options.loiter_center_m is not None:
            lat, lon = frame.to_latlon(*options.loiter_center_m)
        # param3: radius, positive clockwise, negative counter-clockwise (both autopilots)
        p3 = float(radius) if options.loiter_clockwise else -float(radius)
        items.append(_position_item(len(items), MavCmd.NAV_LOITER_UNLIM, lat, lon, alt, p3=p3))
    elif finish is Finish.LAND:
        items.append(_position_item(len(items), MavCmd.NAV_LAND, goal_lat, goal_lon, 0.0))
    elif finish is Finish.RTL:
        items.append(MissionItem(seq=len(items), frame=int(MavFrame.MISSION),
                                 command=int(MavCmd.NAV_RETURN_TO_LAUNCH)))
    return tuple(items)


def with_fillers(items: Sequence[MissionItem], seq: int, count: int) -> tuple[MissionItem, ...]:
    """The items with ``count`` copies of item ``seq`` in front of it (renumbered), so that
    it moves to ``seq + count``.

    >>> from companion.messages import MissionItem
    >>> its = [MissionItem(seq=i, frame=3, command=16, x=i) for i in range(3)]
    >>> [(i.seq, i.x) for i in with_fillers(its, 1, 2)]
    [(0, 0), (1, 1), (2, 1), (3, 1), (4, 2)]
    """
    if not 0 <= seq < len(items) or count < 0:
        raise ValueError(f"cannot put {count} fillers before item {seq} of {len(items)}")
    out = [*items[:seq], *([items[seq]] * count), *items[seq:]]
    return tuple(replace(it, seq=k) for k, it in enumerate(out))


def tail_fillers(items: Sequence[MissionItem], current_seq: int, *, max_count: int) -> int:
    """How many copies of the final orbit (NAV_LOITER_UNLIM) an ArduPilot mission uploaded
    in flight needs so that it goes on past ``current_seq``, at most ``max_count``.

    ArduPilot flies its cached item after an upload and then the *new* mission's next seq
    (INTEROP §7). A new mission that ends sooner (a route cut back to a clear holding
    orbit) has no such item if the DO_SET_MISSION_CURRENT was lost: the mission is over and
    ArduPlane goes to RTL — a turn for home wherever it is. With the copies it orbits the
    new route's finish instead. 0 when the mission is long enough or does not end in an
    orbit.

    >>> from companion.messages import MissionItem
    >>> its = [MissionItem(seq=i, frame=3, command=16) for i in range(3)]
    >>> its.append(MissionItem(seq=3, frame=3, command=17))
    >>> tail_fillers(its, 7, max_count=16), tail_fillers(its, 2, max_count=16)
    (5, 0)
    >>> tail_fillers(its[:3], 7, max_count=16)
    0
    """
    if not items or items[-1].command != MavCmd.NAV_LOITER_UNLIM:
        return 0
    return max(0, min(current_seq + 2 - len(items), max_count))


def with_current(items: Sequence[MissionItem], seq: int) -> tuple[MissionItem, ...]:
    """The items with ``current = 1`` on ``seq`` only (PX4 makes it the current item)."""
    if not 0 <= seq < len(items):
        raise ValueError(f"seq {seq} is outside the mission (0..{len(items) - 1})")
    return tuple(replace(it, current=1 if it.seq == seq else 0) for it in items)


def for_vehicle(items: Sequence[MissionItem], flavour: Flavour,
                home: HomeLocation) -> tuple[MissionItem, ...]:
    """The items as uploaded to this autopilot: on ArduPilot a home placeholder at seq 0
    (frame 0, AMSL; ArduPilot overwrites it) and the real items from seq 1."""
    if not flavour.has_home_at_seq0 or (items and items[0].mission_type != MissionType.MISSION):
        return tuple(items)
    placeholder = MissionItem(seq=0, frame=int(MavFrame.GLOBAL), command=int(MavCmd.NAV_WAYPOINT),
                              x=deg_to_e7(home.lat_deg), y=deg_to_e7(home.lon_deg),
                              z=float(home.alt_amsl_m))
    return (placeholder, *(replace(it, seq=it.seq + 1) for it in items))


def from_vehicle(items: Sequence[MissionItem], flavour: Flavour) -> tuple[MissionItem, ...]:
    """The inverse of :func:`for_vehicle`: drop ArduPilot's seq-0 home and renumber."""
    if not flavour.has_home_at_seq0 or not items or items[0].mission_type != MissionType.MISSION:
        return tuple(items)
    return tuple(replace(it, seq=it.seq - 1) for it in items[1:])


def home_of(items: Sequence[MissionItem], flavour: Flavour) -> HomeLocation | None:
    """ArduPilot's home from a downloaded mission's seq 0 (None elsewhere or when 0/0)."""
    if not flavour.has_home_at_seq0 or not items or (items[0].x == 0 and items[0].y == 0):
        return None
    return HomeLocation(e7_to_deg(items[0].x), e7_to_deg(items[0].y), items[0].z)


# -- checks --------------------------------------------------------------------------------
def validate_items(items: Sequence[MissionItem], *, mission_type: int) -> None:
    """Raise ValueError unless the items can be uploaded as one list of ``mission_type``.

    Checks: seq 0..n-1 in order, one mission type, integer fields in range, finite
    params (NaN allowed in param1..4 as "unchanged", not in z), lat/lon in range for
    global frames, no terrain frames (PX4 refuses them), ``current`` only 0 or 1 (2 and 3
    mean guided / change-altitude to ArduPilot), count within :data:`MAX_ITEMS`, fence
    polygons consistent with their vertex count.
    """
    if len(items) > MAX_ITEMS:
        raise ValueError(f"{len(items)} items exceed the supported maximum {MAX_ITEMS}")
    for i, it in enumerate(items):
        where = f"item {i} (command {it.command})"
        if it.seq != i:
            raise ValueError(f"{where}: seq must be {i}, got {it.seq}")
        if it.mission_type != mission_type:
            raise ValueError(f"{where}: mission_type must be {mission_type}, "
                             f"got {it.mission_type}")
        if it.current not in (0, 1):
            raise ValueError(f"{where}: current must be 0 or 1, got {it.current}")
        if it.autocontinue not in (0, 1):
            raise ValueError(f"{where}: autocontinue must be 0 or 1, got {it.autocontinue}")
        if not 0 <= it.command <= 65535:
            raise ValueError(f"{where}: command out of uint16 range")
        if it.frame in (MavFrame.GLOBAL_TERRAIN_ALT, MavFrame.GLOBAL_TERRAIN_ALT_INT):
            raise ValueError(f"{where}: terrain frame {it.frame} is refused by PX4")
        if not math.isfinite(it.z) or abs(it.z) > _MAX_ALT_M:
            raise ValueError(f"{where}: z must be finite and within ±{_MAX_ALT_M:g} m, "
                             f"got {it.z!r}")
        for name in ("param1", "param2", "param3", "param4"):
            value = getattr(it, name)
            if math.isinf(value):
                raise ValueError(f"{where}: {name} is infinite")
        if it.frame in GLOBAL_FRAMES:
            if not -_LAT_E7_MAX <= it.x <= _LAT_E7_MAX or not -_LON_E7_MAX <= it.y <= _LON_E7_MAX:
                raise ValueError(f"{where}: latitude/longitude out of range "
                                 f"({it.x}, {it.y} degE7)")
            positional = it.command != MavCmd.NAV_TAKEOFF or it.x != 0 or it.y != 0
            if positional and it.x == 0 and it.y == 0:
                raise ValueError(f"{where}: position 0/0")
        elif not (-2**31 <= it.x < 2**31 and -2**31 <= it.y < 2**31):
            raise ValueError(f"{where}: x/y out of int32 range")
    _validate_fence_polygons(items)


def _validate_fence_polygons(items: Sequence[MissionItem]) -> None:
    i = 0
    polygon_cmds = (MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
                    MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION)
    while i < len(items):
        it = items[i]
        if it.command in polygon_cmds:
            n = int(it.param1)
            if n < 3 or it.param1 != n:
                raise ValueError(f"fence item {i}: polygon vertex count must be an integer "
                                 f">= 3, got {it.param1!r}")
            group = items[i:i + n]
            if len(group) != n or any(g.command != it.command or g.param1 != it.param1
                                      for g in group):
                raise ValueError(f"fence item {i}: polygon of {n} vertices is not followed by "
                                 f"{n - 1} more vertices of the same polygon")
            i += n
            continue
        i += 1


#: Horizontal error of a position stored as 1e-7 degree integers (≤ 1.1 cm), with margin.
DEGE7_TOLERANCE_M = 0.02


def check_clear(route_m: FloatArray, obstacles: Sequence[Ellipse], *, what: str,
                tol_m: float = 0.0) -> float:
    """Raise :class:`~mission.errors.ConstraintViolation` when the polyline enters an
    ellipse (shrunk by ``tol_m``, e.g. :data:`DEGE7_TOLERANCE_M` for a route read back from
    degE7 integers, whose tangent legs may touch 1 cm inside); returns the smallest eq. (2)
    value against the shrunk ellipses (>= 1 is clear)."""
    shrunk = [Ellipse(e.cx_m, e.cy_m, max(e.a_m - tol_m, 1e-9), max(e.b_m - tol_m, 1e-9),
                      e.theta_rad) for e in obstacles] if tol_m > 0.0 else list(obstacles)
    value = EllipseArray(shrunk).polyline_min_value(np.asarray(route_m, dtype=float))
    if value < 1.0:
        raise ConstraintViolation(
            f"{what} enters an inflated obstacle (min eq. (2) value {value:.6f} < 1); "
            f"not uploaded"
        )
    return value


def resample_curve(curve_m: FloatArray, obstacles: Sequence[Ellipse], *, min_leg_m: float,
                   spacing_m: float, max_points: int = 300) -> FloatArray:
    """Waypoints on a dense curve, legs no shorter than ``min_leg_m``, collision-free.

    Points are equally spaced in arc length along ``curve_m`` (shape (m, 2), a finely
    sampled smoothed route), about ``spacing_m`` apart (at least ``min_leg_m``; at most
    ``max_points`` points), always starting and ending at the curve's ends. The chords cut
    the curve's corners, so each candidate is checked against ``obstacles``; on a
    collision the sampling is made denser (never below ``min_leg_m``). Raises
    :class:`~mission.errors.ConstraintViolation` when no sampling is both clear and
    long-legged enough.
    """
    pts = np.asarray(curve_m, dtype=float).reshape(-1, 2)
    if len(pts) < 2:
        raise ValueError(f"a curve needs at least 2 points, got {len(pts)}")
    seg = np.hypot(*np.diff(pts, axis=0).T)
    arc = np.concatenate(([0.0], np.cumsum(seg)))
    length = float(arc[-1])
    if length <= 0.0:
        raise ValueError("the curve has zero length")
    arr = EllipseArray(list(obstacles))
    want = max(spacing_m, min_leg_m, 1e-6)
    n_legs = max(1, min(max_points - 1, math.floor(length / want)))
    n_max = max_points - 1 if min_leg_m <= 0 else max(1, math.floor(length / min_leg_m))
    n_max = min(n_max, max_points - 1)
    last_value, last_leg = -math.inf, 0.0
    while n_legs <= n_max:
        s = np.linspace(0.0, length, n_legs + 1)
        cand = np.column_stack((np.interp(s, arc, pts[:, 0]), np.interp(s, arc, pts[:, 1])))
        cand[0], cand[-1] = pts[0], pts[-1]
        legs = np.hypot(*np.diff(cand, axis=0).T)
        last_leg = float(legs.min())
        last_value = arr.polyline_min_value(cand)
        if last_value >= 1.0 and last_leg >= min_leg_m:
            return cand
        if last_leg < min_leg_m:
            break
        n_legs = max(n_legs + 1, math.ceil(n_legs * 1.25))
    raise ConstraintViolation(
        f"the smoothed curve (length {length:.0f} m) cannot be resampled into legs of at "
        f"least {min_leg_m:g} m that stay clear of the inflated obstacles (best: shortest "
        f"leg {last_leg:.1f} m, min eq. (2) value {last_value:.4f}); use --waypoints raw"
    )


# -- fence ---------------------------------------------------------------------------------
def circumscribed_polygon(ellipse: Ellipse, n_vertices: int) -> FloatArray:
    """The regular-in-parameter N-gon circumscribing ``ellipse``, clockwise, shape (N, 2).

    In the ellipse's unit-circle frame the N-gon with vertices at radius 1/cos(π/N) has
    edges tangent to the circle; the affine map back keeps tangency and containment.

    >>> p = circumscribed_polygon(Ellipse(0.0, 0.0, 2.0, 1.0), 4)
    >>> np.round(p, 6).tolist()
    [[2.0, 1.0], [2.0, -1.0], [-2.0, -1.0], [-2.0, 1.0]]
    """
    if n_vertices < 3:
        raise ValueError(f"a polygon needs at least 3 vertices, got {n_vertices}")
    scale = 1.0 / math.cos(math.pi / n_vertices)
    phi = np.pi / n_vertices - 2.0 * np.pi * np.arange(n_vertices) / n_vertices  # clockwise
    big = Ellipse(ellipse.cx_m, ellipse.cy_m, ellipse.a_m * scale, ellipse.b_m * scale,
                  ellipse.theta_rad)
    return big.points_at(phi)


def _zone_ellipse(inflated: Ellipse, shape: FenceShape, margin_m: float) -> Ellipse:
    """The ellipse the fence zone is tangent to (polygon) or equal to (circle)."""
    grown = inflated.inflated(margin_m)
    if shape is FenceShape.CIRCLE:
        r = grown.bounding_radius_m()
        return Ellipse(grown.cx_m, grown.cy_m, r, r, 0.0)
    return grown


def fence_keepout(inflated: Sequence[Ellipse], *, shape: FenceShape = FenceShape.POLYGON,
                  n_vertices: int = DEFAULT_FENCE_VERTICES,
                  margin_m: float = DEFAULT_FENCE_MARGIN_M) -> tuple[Ellipse, ...]:
    """Ellipses containing each fence zone: a route outside them never breaches the fence.

    A convex polygon with its vertices on an ellipse lies inside that ellipse, so for
    polygons this is the tangent ellipse scaled by 1/cos(π/N); for circles the circle.
    Plus 1 cm for the vertices' 1e-7 degree rounding.
    """
    out = []
    for e in inflated:
        zone = _zone_ellipse(e, shape, margin_m)
        scale = 1.0 / math.cos(math.pi / n_vertices) if shape is FenceShape.POLYGON else 1.0
        out.append(Ellipse(zone.cx_m, zone.cy_m, zone.a_m * scale + 0.01,
                           zone.b_m * scale + 0.01, zone.theta_rad))
    return tuple(out)


def build_fence(inflated: Sequence[Ellipse], frame: LocalFrame, *,
                shape: FenceShape = FenceShape.POLYGON,
                n_vertices: int = DEFAULT_FENCE_VERTICES,
                margin_m: float = DEFAULT_FENCE_MARGIN_M) -> tuple[MissionItem, ...]:
    """FENCE exclusion items (mission_type 1, frame 0) for the inflated obstacles.

    Each zone is verified, after the 1e-7 degree rounding, to contain its inflated
    ellipse; a failure raises :class:`~mission.errors.ConstraintViolation`.
    """
    items: list[MissionItem] = []
    for e in inflated:
        zone = _zone_ellipse(e, shape, margin_m)
        if shape is FenceShape.CIRCLE:
            lat, lon = frame.to_latlon(zone.cx_m, zone.cy_m)
            items.append(MissionItem(seq=len(items), frame=int(MavFrame.GLOBAL),
                                     command=int(MavCmd.NAV_FENCE_CIRCLE_EXCLUSION),
                                     param1=zone.a_m, x=deg_to_e7(lat), y=deg_to_e7(lon),
                                     mission_type=int(MissionType.FENCE)))
            continue
        latlon = frame.to_latlon_array(circumscribed_polygon(zone, n_vertices))
        for lat, lon in latlon:
            items.append(MissionItem(seq=len(items), frame=int(MavFrame.GLOBAL),
                                     command=int(MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION),
                                     param1=float(n_vertices), x=deg_to_e7(lat),
                                     y=deg_to_e7(lon), mission_type=int(MissionType.FENCE)))
    result = tuple(items)
    verify_fence_contains(result, inflated, frame)
    return result


def fence_polygons_local(items: Sequence[MissionItem],
                         frame: LocalFrame) -> list[tuple[int, FloatArray | tuple[Point, float]]]:
    """Fence items back in local metres: ``(command, vertices (N, 2))`` for polygons and
    ``(command, ((x, y), radius_m))`` for circles, in item order."""
    out: list[tuple[int, FloatArray | tuple[Point, float]]] = []
    i = 0
    while i < len(items):
        it = items[i]
        if it.command in (MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
                          MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION):
            n = max(int(it.param1), 1)
            group = items[i:i + n]
            ll = np.array([[e7_to_deg(g.x), e7_to_deg(g.y)] for g in group])
            out.append((it.command, frame.to_local_array(ll)))
            i += n
            continue
        if it.command in (MavCmd.NAV_FENCE_CIRCLE_EXCLUSION, MavCmd.NAV_FENCE_CIRCLE_INCLUSION):
            centre = frame.to_local(e7_to_deg(it.x), e7_to_deg(it.y))
            out.append((it.command, (centre, float(it.param1))))
        i += 1
    return out


def verify_fence_contains(items: Sequence[MissionItem], inflated: Sequence[Ellipse],
                          frame: LocalFrame) -> None:
    """Raise ConstraintViolation unless zone k (in item order) contains inflated ellipse k."""
    zones = fence_polygons_local(items, frame)
    if len(zones) != len(inflated):
        raise ConstraintViolation(f"fence has {len(zones)} zones for {len(inflated)} obstacles")
    for k, ((_cmd, zone), ell) in enumerate(zip(zones, inflated, strict=True)):
        arr = EllipseArray([ell])
        if isinstance(zone, tuple):
            (cx, cy), r = zone
            far = math.hypot(ell.cx_m - cx, ell.cy_m - cy) + ell.bounding_radius_m()
            if far > r:
                raise ConstraintViolation(f"fence circle {k} (radius {r:.2f} m) does not "
                                          f"contain inflated obstacle {k}")
            continue
        closed = np.vstack((zone, zone[:1]))
        edge_min = min(float(arr.segment_min_values(tuple(closed[j]), tuple(closed[j + 1]))[0])
                       for j in range(len(zone)))
        inside = _point_in_polygon((ell.cx_m, ell.cy_m), zone)
        if edge_min < 1.0 or not inside:
            raise ConstraintViolation(
                f"fence polygon {k} does not contain inflated obstacle {k} "
                f"(min eq. (2) value on its edges {edge_min:.6f})")


def _point_in_polygon(p: Point, poly: FloatArray) -> bool:
    x, y = p
    inside = False
    n = len(poly)
    for i in range(n):
        x1, y1 = poly[i]
        x2, y2 = poly[(i + 1) % n]
        if (y1 > y) != (y2 > y):
            xc = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
            if xc > x:
                inside = not inside
    return inside


# -- comparison ----------------------------------------------------------------------------
def _same_float(a: float, b: float, *, tol: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= tol * max(1.0, abs(a), abs(b))


def item_mismatches(expected: Sequence[MissionItem], actual: Sequence[MissionItem], *,
                    allow_dropped_param2: bool = True,
                    storage: Storage = Storage.GENERIC) -> list[str]:
    """Differences that matter between uploaded and downloaded items (empty = equal).

    Frames 3/6, 0/5 and 10/11 are the same frame; lat/lon may differ by 1 unit of 1e-7°;
    floats compare to float32 precision (the wire format); ``current`` is ignored (it is
    the vehicle's, not the plan's).

    With a ``storage`` that has a row for the command in
    :data:`companion.readback.STORED` (ArduPlane, ArduCopter) each field is compared with
    what that autopilot keeps of the uploaded value (dropped params come back 0,
    truncated integers, the altitude to its resolution; :mod:`companion.readback`), and
    any other difference is reported. Otherwise (an unknown autopilot, a command without a
    row) the old tolerances apply: a downloaded param2 of 0 on NAV_WAYPOINT is accepted
    (ArduCopter drops the acceptance radius) and a NaN param sent may come back as 0.
    """
    out: list[str] = []
    if len(expected) != len(actual):
        out.append(f"count: uploaded {len(expected)} items, vehicle holds {len(actual)}")
    for e, a in zip(expected, actual, strict=False):
        where = f"item {e.seq}"
        if e.seq != a.seq:
            out.append(f"{where}: seq {a.seq} on the vehicle")
        if e.command != a.command:
            out.append(f"{where}: command {e.command} uploaded, {a.command} on the vehicle")
            continue
        row = STORED.get((storage, e.command))
        want = row.expected(e) if row is not None else e
        if _canonical(want.frame) != _canonical(a.frame):
            out.append(f"{where}: frame {e.frame} uploaded, {a.frame} on the vehicle")
        if want.autocontinue != a.autocontinue:
            out.append(f"{where}: autocontinue {e.autocontinue} uploaded, {a.autocontinue}")
        if e.mission_type != a.mission_type:
            out.append(f"{where}: mission_type {e.mission_type} uploaded, {a.mission_type}")
        if abs(want.x - a.x) > 1 or abs(want.y - a.y) > 1:
            out.append(f"{where}: position ({e.x}, {e.y}) degE7 uploaded, ({a.x}, {a.y}) "
                       f"on the vehicle")
        z_step = row.z_step_m if row is not None else 0.0
        if not (_same_float(want.z, a.z, tol=1e-6) or abs(want.z - a.z) <= z_step * 1.001):
            out.append(f"{where}: z {e.z:g} m uploaded, {a.z:g} m on the vehicle")
        for name in ("param1", "param2", "param3", "param4"):
            sent = float(getattr(e, name))
            ev, av = float(getattr(want, name)), float(getattr(a, name))
            if _same_float(ev, av, tol=1e-6):
                continue
            if row is None:
                if math.isnan(ev) and av == 0.0:
                    continue
                if (name == "param2" and allow_dropped_param2 and av == 0.0
                        and e.command == MavCmd.NAV_WAYPOINT):
                    continue
                out.append(f"{where}: {name} {ev:g} uploaded, {av:g} on the vehicle")
                continue
            stored = "" if ev == sent or (math.isnan(ev) and math.isnan(sent)) else \
                f" (stored as {ev:g})"
            out.append(f"{where}: {name} {sent:g} uploaded{stored}, {av:g} on the vehicle")
    return out


def _canonical(frame: int) -> int:
    try:
        return int(MavFrame(frame).canonical())
    except ValueError:
        return frame


def route_of_items(items: Sequence[MissionItem], frame: LocalFrame) -> FloatArray:
    """The local polyline (shape (n, 2)) through the positional items (takeoff, waypoints,
    loiter, land) of a mission, in order; empty when there are none."""
    positional = (MavCmd.NAV_WAYPOINT, MavCmd.NAV_TAKEOFF, MavCmd.NAV_LOITER_UNLIM,
                  MavCmd.NAV_LAND)
    pts = [(e7_to_deg(it.x), e7_to_deg(it.y)) for it in items
           if it.frame in GLOBAL_FRAMES and (it.x or it.y) and it.command in positional]
    if not pts:
        return np.zeros((0, 2))
    return frame.to_local_array(np.array(pts))
