"""Local ENU <-> WGS84."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.frames import LocalFrame, deg_to_e7, e7_to_deg

ZURICH = LocalFrame(47.3977, 8.5456, 488.0)


def test_origin_maps_to_origin() -> None:
    assert ZURICH.to_latlon(0.0, 0.0) == pytest.approx((47.3977, 8.5456), abs=1e-12)
    assert ZURICH.to_local(47.3977, 8.5456) == pytest.approx((0.0, 0.0), abs=1e-6)


def test_axes_point_east_and_north_with_wgs84_scale() -> None:
    lat, lon = ZURICH.to_latlon(0.0, 1000.0)
    assert lon == pytest.approx(8.5456, abs=1e-9) and lat > 47.3977
    # WGS84 meridian radius of curvature at 47.4 deg: M = a(1-e^2)/(1-e^2 sin^2)^1.5
    a, e2 = 6378137.0, 6.69437999014e-3
    s = math.sin(math.radians(47.3977))
    m_radius = a * (1 - e2) / (1 - e2 * s * s) ** 1.5 + 488.0  # the plane is at h = 488 m
    assert math.radians(lat - 47.3977) * m_radius == pytest.approx(1000.0, rel=1e-5)
    lat, lon = ZURICH.to_latlon(1000.0, 0.0)
    assert lon > 8.5456 and lat == pytest.approx(47.3977, abs=1e-6)


@settings(max_examples=60, deadline=None)
@given(st.floats(-300e3, 300e3), st.floats(-300e3, 300e3),
       st.floats(-80.0, 80.0), st.floats(-179.0, 179.0))
def test_round_trip_is_exact(x: float, y: float, lat0: float, lon0: float) -> None:
    frame = LocalFrame(lat0, lon0, 100.0)
    lat, lon = frame.to_latlon(x, y)
    assert frame.to_local(lat, lon) == pytest.approx((x, y), abs=1e-5)


def test_arrays_match_scalars() -> None:
    pts = np.array([[0.0, 0.0], [1500.0, -700.0], [-20e3, 35e3]])
    ll = ZURICH.to_latlon_array(pts)
    for p, row in zip(pts, ll, strict=True):
        assert tuple(row) == pytest.approx(ZURICH.to_latlon(*p), abs=1e-12)
    assert ZURICH.to_local_array(ll) == pytest.approx(pts, abs=1e-6)


def test_degE7_rounding() -> None:
    assert deg_to_e7(47.39770004) == 473977000
    assert deg_to_e7(-122.00000006) == -1220000001
    assert e7_to_deg(deg_to_e7(8.5456123)) == pytest.approx(8.5456123, abs=1e-12)
    with pytest.raises(ValueError, match="finite"):
        deg_to_e7(math.nan)


def test_invalid_origin_is_rejected() -> None:
    with pytest.raises(ValueError, match=r"lat0_deg must be in \[-90, 90\], got 91"):
        LocalFrame(91.0, 0.0)
