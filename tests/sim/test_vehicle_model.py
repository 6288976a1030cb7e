"""The simulated vehicle is the stub's autopilot: both flavours' in-flight upload behaviour."""

from __future__ import annotations

import math

import pytest

from mission.vehicle import VehicleProfile, VehicleType
from mission.world import world_from_mapping
from sitl_stub.flavour import Flavour
from sitl_stub.modes import FlightMode
from tests.sim.missions import route_items
from tests.sim.vehicle_model import SimVehicle

WORLD = world_from_mapping({
    "bounds": [-1000, -3000, 6000, 3000], "start": [0, 0], "goal": [4000, 0], "r_safe": 50,
    "origin": {"lat_deg": 47.3977, "lon_deg": 8.5456, "alt_m": 488},
})
FW = VehicleProfile(sensor_range_m=1500, leg_limit_m=500)
MC = VehicleProfile(type=VehicleType.MULTIROTOR, cruise_speed_mps=10, min_turn_radius_m=0,
                    acceptance_radius_m=5, altitude_m=40, sensor_range_m=300, leg_limit_m=200)
OLD = [(0.0, 0.0), (2000.0, 0.0), (4000.0, 0.0)]
NEW = [(0.0, 0.0), (1000.0, 1500.0), (4000.0, 1500.0)]


def _fly(v: SimVehicle, seconds: float) -> None:
    for _ in range(round(seconds / v.dt_s)):
        v.step()


@pytest.mark.parametrize("flavour", list(Flavour))
def test_flies_a_mission_to_its_end(flavour: Flavour) -> None:
    v = SimVehicle(WORLD, FW, flavour)
    v.start_airborne(route_items(WORLD, FW, flavour, OLD))
    _fly(v, 250.0)
    x, y = v.position_m
    # the fixed wing orbits the last point (loiter radius 250 m)
    assert math.hypot(x - 4000.0, y) < 400.0
    assert v.sample().mode is FlightMode.MISSION


def test_ardupilot_keeps_the_cached_item_until_set_current() -> None:
    f = Flavour.ARDUPILOT
    v = SimVehicle(WORLD, FW, f)
    v.start_airborne(route_items(WORLD, FW, f, OLD))
    _fly(v, 20.0)
    v.apply_upload(route_items(WORLD, FW, f, NEW))
    _fly(v, 30.0)
    assert abs(v.position_m[1]) < 5.0  # still on the old leg to (2000, 0)
    assert v.command(224, 1.0) == 0  # DO_SET_MISSION_CURRENT 1
    _fly(v, 30.0)
    assert v.position_m[1] > 200.0  # on its way to (1000, 1500)


def test_px4_takes_up_the_flagged_item_at_once() -> None:
    f = Flavour.PX4
    v = SimVehicle(WORLD, FW, f)
    v.start_airborne(route_items(WORLD, FW, f, OLD))
    _fly(v, 20.0)
    v.apply_upload(route_items(WORLD, FW, f, NEW, current=0))
    _fly(v, 30.0)
    assert v.position_m[1] > 200.0


@pytest.mark.parametrize("flavour", list(Flavour))
def test_multirotor_reposition_holds_where_told(flavour: Flavour) -> None:
    v = SimVehicle(WORLD, MC, flavour)
    v.start_airborne(route_items(WORLD, MC, flavour, OLD))
    _fly(v, 20.0)
    x0, _ = v.position_m
    lat, lon = v.frame.to_geodetic(x0, 0.0)
    # DO_REPOSITION here, with MAV_DO_REPOSITION_FLAGS_CHANGE_MODE (ArduPilot needs it)
    assert v.command(192, -1.0, 1.0, lat_deg=lat, lon_deg=lon) == 0
    _fly(v, 40.0)
    x1, y1 = v.position_m
    assert math.hypot(x1 - x0, y1) < 30.0  # braked and held (10 m/s, 3 m/s^2)
    assert v.sample().mode is not FlightMode.MISSION


def test_track_and_samples_are_deterministic() -> None:
    runs = []
    for _ in range(2):
        v = SimVehicle(WORLD, FW, Flavour.PX4)
        v.start_airborne(route_items(WORLD, FW, Flavour.PX4, NEW))
        _fly(v, 60.0)
        runs.append((v.track_m().tobytes(), v.sample()))
    assert runs[0] == runs[1]
