"""Local ENU metres ↔ WGS84 latitude/longitude, and the MAVLink degE7 integers.

The planning core works in a local plane: ``x_m`` east and ``y_m`` north of the world's
origin. World files define that plane as the **WGS84 ENU tangent plane at the origin**
(origin lat/lon/alt on the ellipsoid). :class:`LocalFrame` converts with
``pymap3d.enu2geodetic`` / ``pymap3d.geodetic2enu``, which implement exactly that
definition (geodetic → ECEF → rotation into the origin's ENU axes, and back).

Why pymap3d rather than pyproj or geographiclib: it is pure Python (numpy-vectorised), has
no PROJ database or data files to install on a companion computer, and it computes the
exact ENU tangent-plane transform the world file defines — pyproj would need a custom
topocentric pipeline string and geographiclib offers only its own local-cartesian class.
Round trips are exact to ~1e-9 m at the ranges we fly; the only loss is the 1e-7 degree
(~1.1 cm) quantisation of MISSION_ITEM_INT, done by :func:`deg_to_e7`.

Points at the origin's altitude (``up_m = 0``) lie on the tangent plane, so they are
slightly above the ellipsoid far from the origin (~7.8 m at 10 km); mission items use
the *relative* altitude frame, so only latitude/longitude are taken from the conversion.

>>> f = LocalFrame(47.3977, 8.5456, 488.0)
>>> lat, lon = f.to_latlon(1000.0, 500.0)
>>> x, y = f.to_local(lat, lon)
>>> round(x, 6), round(y, 6)
(1000.0, 500.0)
>>> deg_to_e7(47.3977), e7_to_deg(473977000)
(473977000, 47.3977)
"""

from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass

import numpy as np
import pymap3d

from mission.geometry import FloatArray
from mission.world import GeoOrigin, World

__all__ = ["DEFAULT_ORIGIN", "LocalFrame", "deg_to_e7", "e7_to_deg", "frame_for_world"]

log = logging.getLogger(__name__)

_DEG_E7 = 1e7
#: The origin of a world file that has none: the SITL stub's and PX4 SITL's default location.
DEFAULT_ORIGIN = GeoOrigin(47.3977, 8.5456, 488.0)
_INVERSE_ITERATIONS = 4


def deg_to_e7(deg: float) -> int:
    """Degrees → the int32 ``round(deg · 1e7)`` of MISSION_ITEM_INT and GLOBAL_POSITION_INT."""
    if not math.isfinite(deg):
        raise ValueError(f"expected a finite angle in degrees, got {deg!r}")
    return round(deg * _DEG_E7)


def e7_to_deg(value: int) -> float:
    """The inverse of :func:`deg_to_e7`."""
    return value / _DEG_E7


@dataclass(frozen=True, slots=True)
class LocalFrame:
    """The WGS84 ENU tangent plane at (``lat0_deg``, ``lon0_deg``, ``alt0_m``)."""

    lat0_deg: float
    lon0_deg: float
    alt0_m: float = 0.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lat0_deg) and -90.0 <= self.lat0_deg <= 90.0):
            raise ValueError(f"lat0_deg must be in [-90, 90], got {self.lat0_deg!r}")
        if not (math.isfinite(self.lon0_deg) and -180.0 <= self.lon0_deg <= 180.0):
            raise ValueError(f"lon0_deg must be in [-180, 180], got {self.lon0_deg!r}")
        if not math.isfinite(self.alt0_m):
            raise ValueError(f"alt0_m must be finite, got {self.alt0_m!r}")

    @classmethod
    def from_origin(cls, origin: GeoOrigin) -> LocalFrame:
        """The frame of a world file's ``origin``."""
        return cls(origin.lat_deg, origin.lon_deg, origin.alt_m)

    def to_latlon(self, x_m: float, y_m: float, up_m: float = 0.0) -> tuple[float, float]:
        """(latitude, longitude) in degrees of the local point (east ``x_m``, north ``y_m``)."""
        lat, lon, _alt = pymap3d.enu2geodetic(x_m, y_m, up_m, self.lat0_deg, self.lon0_deg,
                                              self.alt0_m)
        return float(lat), float(lon)

    def to_local(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """(east, north) in metres of a latitude/longitude: the exact inverse of
        :meth:`to_latlon` (the point of the tangent plane with that latitude/longitude).
        Remembered for the latest few thousand points: the flight controller reads the
        same mission items' places at every position report."""
        return _to_local(self, lat_deg, lon_deg)

    def to_latlon_array(self, points_m: FloatArray) -> FloatArray:
        """Rows (east, north) of shape (n, 2) → rows (lat_deg, lon_deg), shape (n, 2)."""
        pts = np.asarray(points_m, dtype=float).reshape(-1, 2)
        lat, lon, _alt = pymap3d.enu2geodetic(pts[:, 0], pts[:, 1], np.zeros(len(pts)),
                                              self.lat0_deg, self.lon0_deg, self.alt0_m)
        return np.column_stack((np.asarray(lat, dtype=float), np.asarray(lon, dtype=float)))

    def to_local_array(self, latlon_deg: FloatArray) -> FloatArray:
        """Rows (lat_deg, lon_deg) of shape (n, 2) → rows (east_m, north_m), shape (n, 2).

        Finds the tangent-plane point (``up = 0``) with each latitude/longitude: the
        geodetic height is corrected by the residual ``up`` until it vanishes (the
        ellipsoid normal and the origin's up differ by the small angle range/R, so a
        few iterations reach machine precision).
        """
        ll = np.asarray(latlon_deg, dtype=float).reshape(-1, 2)
        h = np.full(len(ll), self.alt0_m)
        e = n = np.zeros(len(ll))
        for _ in range(_INVERSE_ITERATIONS):
            e, n, u = pymap3d.geodetic2enu(ll[:, 0], ll[:, 1], h, self.lat0_deg, self.lon0_deg,
                                           self.alt0_m)
            h = h - np.asarray(u, dtype=float)
        return np.column_stack((np.asarray(e, dtype=float), np.asarray(n, dtype=float)))


@functools.lru_cache(maxsize=4096)
def _to_local(frame: LocalFrame, lat_deg: float, lon_deg: float) -> tuple[float, float]:
    out = frame.to_local_array(np.array([[lat_deg, lon_deg]]))
    return float(out[0, 0]), float(out[0, 1])


def frame_for_world(world: World) -> LocalFrame:
    """The world's tangent plane (:data:`DEFAULT_ORIGIN` when the file gives no origin)."""
    if world.origin is None:
        # the commands say so on a line of their own (stderr), before any other output
        log.info("world %r has no origin; using %.4f, %.4f", world.name,
                    DEFAULT_ORIGIN.lat_deg, DEFAULT_ORIGIN.lon_deg)
        return LocalFrame.from_origin(DEFAULT_ORIGIN)
    return LocalFrame.from_origin(world.origin)
