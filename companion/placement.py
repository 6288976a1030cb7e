"""Where the world is on Earth, and whether the vehicle is there too.

A world file's ``origin`` puts its local plane on the globe. Before ``upload`` sends a
mission it compares that placement with where the vehicle says it is (HOME_POSITION, else
GLOBAL_POSITION_INT): a vehicle more than ``max_offset_m`` (default
:data:`DEFAULT_MAX_OFFSET_M`) outside the world's bounds gets nothing — a world placed in
Canberra is never flown from Zurich. A world without an origin is placed at
:data:`~companion.frames.DEFAULT_ORIGIN` (the simulators' default location), so the same
check refuses it on a real vehicle elsewhere; ``--origin-from-vehicle`` instead puts the
world's start at the vehicle's position.
"""

from __future__ import annotations

import asyncio
import logging
import math
from dataclasses import dataclass

from companion import messages as m
from companion import telemetry
from companion.frames import DEFAULT_ORIGIN, LocalFrame, e7_to_deg
from companion.link import Link
from mission.errors import ConstraintViolation
from mission.world import GeoOrigin, World

__all__ = [
    "DEFAULT_MAX_OFFSET_M",
    "VehicleFix",
    "check_vehicle_in_world",
    "frame_with_start_at",
    "great_circle_m",
    "offset_outside_bounds_m",
    "vehicle_fix",
]

log = logging.getLogger(__name__)

#: How far outside the world's bounds the vehicle may be for ``upload`` (5 km).
DEFAULT_MAX_OFFSET_M = 5_000.0
_EARTH_RADIUS_M = 6_371_008.8
#: Beyond this distance from a frame's origin its tangent plane is not used for distances.
_PLANE_LIMIT_M = 200_000.0
#: How long to prefer HOME_POSITION over a plain position.
_HOME_WAIT_S = 1.0
#: How long to listen before asking for streams (another client may have asked already).
_PASSIVE_WAIT_S = 0.3


@dataclass(frozen=True, slots=True)
class VehicleFix:
    """Where the vehicle is, and which message said so."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    source: str  # "home" or "position"


def _fix_of(link: Link) -> VehicleFix | None:
    home = link.latest(m.HomePosition)
    if home is not None and isinstance(home.message, m.HomePosition) and \
            (home.message.latitude or home.message.longitude):
        h = home.message
        return VehicleFix(e7_to_deg(h.latitude), e7_to_deg(h.longitude), h.altitude / 1000.0,
                          "home")
    pos = link.latest(m.GlobalPositionInt)
    if pos is not None and isinstance(pos.message, m.GlobalPositionInt) and \
            (pos.message.lat or pos.message.lon):
        p = pos.message
        return VehicleFix(e7_to_deg(p.lat), e7_to_deg(p.lon), p.alt / 1000.0, "position")
    return None


async def vehicle_fix(link: Link, timeout_s: float = 5.0) -> VehicleFix | None:
    """Wait up to ``timeout_s`` for a home or a non-zero position (asking for the two
    streams when nothing arrives by itself); None when the vehicle reports neither (no GPS
    fix yet)."""
    start = link.now_s()
    requested = False
    while True:
        if not requested and link.now_s() - start >= _PASSIVE_WAIT_S and \
                _fix_of(link) is None:
            # nothing streams yet (the vehicle sends only what was asked for): ask for the
            # two messages needed, not the whole set (each request costs a round trip)
            requested = True
            await telemetry.request_streams(link, {
                telemetry.MSG_GLOBAL_POSITION_INT:
                    telemetry.DEFAULT_RATES_HZ[telemetry.MSG_GLOBAL_POSITION_INT],
                telemetry.MSG_HOME_POSITION:
                    telemetry.DEFAULT_RATES_HZ[telemetry.MSG_HOME_POSITION]})
        fix = _fix_of(link)
        waited = link.now_s() - start
        # prefer home (where the mission is flown from); take a position after a second
        if fix is not None and (fix.source == "home" or waited >= _HOME_WAIT_S):
            return fix
        if waited >= timeout_s:
            return fix
        await asyncio.sleep(0.05)


def offset_outside_bounds_m(world: World, x_m: float, y_m: float) -> float:
    """Distance in metres from a local point to the world's bounds rectangle (0 inside).

    >>> from mission.world import world_from_mapping
    >>> w = world_from_mapping({"bounds": [0, 0, 100, 100], "start": [1, 1], "goal": [9, 9],
    ...                         "obstacles": []})
    >>> offset_outside_bounds_m(w, 103.0, 104.0)
    5.0
    """
    x0, y0, x1, y1 = world.bounds_m
    dx = max(x0 - x_m, 0.0, x_m - x1)
    dy = max(y0 - y_m, 0.0, y_m - y1)
    return math.hypot(dx, dy)


def great_circle_m(lat1_deg: float, lon1_deg: float, lat2_deg: float, lon2_deg: float) -> float:
    """Haversine distance on a sphere of the mean Earth radius (to ~0.5 %).

    >>> round(great_circle_m(47.3977, 8.5456, -35.3633, 149.1652) / 1000)
    16513
    """
    p1, p2 = math.radians(lat1_deg), math.radians(lat2_deg)
    dp, dl = p2 - p1, math.radians(lon2_deg - lon1_deg)
    h = math.sin(dp / 2) ** 2 + math.cos(p1) * math.cos(p2) * math.sin(dl / 2) ** 2
    return 2 * _EARTH_RADIUS_M * math.asin(min(1.0, math.sqrt(h)))


def check_vehicle_in_world(world: World, frame: LocalFrame, fix: VehicleFix, *,
                           max_offset_m: float) -> float:
    """Raise :class:`~mission.errors.ConstraintViolation` when the vehicle is more than
    ``max_offset_m`` outside the world's bounds; returns the offset in metres.

    Near the world the offset is measured in its tangent plane; beyond
    :data:`_PLANE_LIMIT_M` from the frame's origin (where a tangent plane means nothing) it
    is the great-circle distance to the origin less the world's extent.
    """
    x0, y0, x1, y1 = world.bounds_m
    extent_m = max(math.hypot(x, y) for x in (x0, x1) for y in (y0, y1))
    far_m = great_circle_m(frame.lat0_deg, frame.lon0_deg, fix.lat_deg, fix.lon_deg)
    if far_m > _PLANE_LIMIT_M + extent_m:
        offset = far_m - extent_m
    else:
        x, y = frame.to_local(fix.lat_deg, fix.lon_deg)
        offset = offset_outside_bounds_m(world, x, y)
    if offset > max_offset_m:
        placed = ("its origin" if world.origin is not None else
                  f"the default origin {DEFAULT_ORIGIN.lat_deg}, {DEFAULT_ORIGIN.lon_deg} "
                  f"(the world file has none)")
        raise ConstraintViolation(
            f"the vehicle ({fix.source} {fix.lat_deg:.6f}, {fix.lon_deg:.6f}) is "
            f"{offset / 1000:.1f} km outside the bounds of world {world.name!r}, placed by "
            f"{placed}; limit {max_offset_m / 1000:g} km (--max-vehicle-offset). Nothing "
            f"was uploaded. Check the world's origin, or pass --origin-from-vehicle to put "
            f"the world's start at the vehicle")
    return offset


def frame_with_start_at(world: World, fix: VehicleFix) -> LocalFrame:
    """The local frame in which the world's start lies at the vehicle's position.

    The origin is the geodetic point ``-start`` metres from the vehicle in the vehicle's
    own tangent plane; the start then lands on the vehicle to within the planes'
    difference (centimetres at a few km).
    """
    at_vehicle = LocalFrame(fix.lat_deg, fix.lon_deg, fix.alt_m)
    sx, sy = world.start_m
    lat0, lon0 = at_vehicle.to_latlon(-sx, -sy)
    return LocalFrame.from_origin(GeoOrigin(lat0, lon0, fix.alt_m))
