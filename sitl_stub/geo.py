"""Local ENU metres <-> WGS84 geodetic, in the tangent plane at the world's origin.

Horizontal conversions are done at the origin's height (up = 0) both ways, so that a
position converted to lat/lon and back is the same to < 1 mm; altitudes are carried
separately as metres above mean sea level (the origin's ``alt_m`` is the flat ground).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pymap3d

from sitl_stub.world import Origin

__all__ = ["LocalFrame"]


@dataclass(frozen=True, slots=True)
class LocalFrame:
    """The east/north plane tangent to the WGS84 ellipsoid at ``origin``."""

    origin: Origin

    def to_geodetic(self, x_m: float, y_m: float) -> tuple[float, float]:
        """Return (lat_deg, lon_deg) of local (x_m east, y_m north).

        >>> from sitl_stub.world import DEFAULT_ORIGIN
        >>> f = LocalFrame(DEFAULT_ORIGIN)
        >>> [round(v, 7) for v in f.to_geodetic(0.0, 0.0)]
        [47.3977, 8.5456]
        """
        o = self.origin
        lat, lon, _ = pymap3d.enu2geodetic(x_m, y_m, 0.0, o.lat_deg, o.lon_deg, o.alt_m)
        return float(lat), float(lon)

    def to_local(self, lat_deg: float, lon_deg: float) -> tuple[float, float]:
        """Return local (x_m, y_m) of a geodetic point (at the origin's height)."""
        o = self.origin
        e, n, _ = pymap3d.geodetic2enu(lat_deg, lon_deg, o.alt_m, o.lat_deg, o.lon_deg, o.alt_m)
        return float(e), float(n)

    def to_geodetic_many(
        self, xy_m: npt.NDArray[np.float64]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Vectorised :meth:`to_geodetic` for points of shape (n, 2); returns (lat, lon)."""
        o = self.origin
        if xy_m.shape[0] == 0:
            empty = np.zeros(0, dtype=float)
            return empty, empty.copy()
        lat, lon, _ = pymap3d.enu2geodetic(
            xy_m[:, 0], xy_m[:, 1], np.zeros(xy_m.shape[0]), o.lat_deg, o.lon_deg, o.alt_m
        )
        return np.asarray(lat, dtype=float), np.asarray(lon, dtype=float)
