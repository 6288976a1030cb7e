"""Position.is_zero: the positions an autopilot reports before its EKF has an origin."""

from __future__ import annotations

import pytest

from companion.telemetry import Position


def _pos(lat_deg: float, lon_deg: float) -> Position:
    return Position(lat_deg, lon_deg, 0.0, 0.0, 0.0, 0.0, 0.0, None, 1.0, 1.0)


@pytest.mark.parametrize(("lat", "lon", "zero"), [
    (0.0, 0.0, True),                 # ArduCopter, PX4
    (7.69e-05, 2.671e-04, True),      # real ArduPlane SITL before its EKF origin
    (-35.363262, 149.165237, False),  # the SITL home
    (0.5, 0.0, False),
    (0.0, -0.02, False),
])
def test_is_zero(lat: float, lon: float, zero: bool) -> None:
    assert _pos(lat, lon).is_zero is zero
