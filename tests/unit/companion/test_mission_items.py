"""Mission and fence items: building, validation, the home slot, comparison."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.frames import LocalFrame, e7_to_deg
from companion.messages import Flavour, MavCmd, MissionItem
from companion.mission_items import (
    FenceShape,
    Finish,
    HomeLocation,
    MissionOptions,
    build_fence,
    build_mission,
    check_clear,
    circumscribed_polygon,
    fence_keepout,
    fence_polygons_local,
    for_vehicle,
    from_vehicle,
    item_mismatches,
    resample_curve,
    validate_items,
    with_current,
)
from mission.errors import ConstraintViolation
from mission.geometry import Ellipse, EllipseArray
from mission.vehicle import DEFAULT_VEHICLE, VehicleProfile, VehicleType

FRAME = LocalFrame(47.3977, 8.5456, 488.0)
ROUTE = np.array([[0.0, 0.0], [1000.0, 500.0], [2000.0, 0.0]])
COPTER = VehicleProfile(type=VehicleType.MULTIROTOR, cruise_speed_mps=10.0,
                        min_turn_radius_m=0.0, altitude_m=40.0, acceptance_radius_m=5.0)
HOME = HomeLocation(47.3977, 8.5456, 488.0)


def test_fixed_wing_mission_takes_off_flies_waypoints_and_loiters_at_the_goal() -> None:
    items = build_mission(ROUTE, FRAME, DEFAULT_VEHICLE)
    assert [i.command for i in items] == [22, 16, 16, 17]
    assert [i.seq for i in items] == [0, 1, 2, 3]
    assert all(i.frame == 3 and i.z == 100.0 and i.current == 0 for i in items)
    assert items[1].param2 == DEFAULT_VEHICLE.acceptance_radius_m
    assert math.isnan(items[1].param4)
    assert items[3].param3 == DEFAULT_VEHICLE.min_turn_radius_m
    lat, lon = FRAME.to_latlon(1000.0, 500.0)
    assert (items[1].x, items[1].y) == (round(lat * 1e7), round(lon * 1e7))
    assert (items[0].x, items[0].y) == (round(47.3977 * 1e7), round(8.5456 * 1e7))
    assert (items[3].x, items[3].y) == (items[2].x, items[2].y)


def test_multirotor_mission_lands_at_the_goal() -> None:
    items = build_mission(ROUTE, FRAME, COPTER)
    assert [i.command for i in items] == [22, 16, 16, 21]
    assert items[-1].z == 0.0 and items[1].z == 40.0 and items[1].param2 == 5.0


@pytest.mark.parametrize(("finish", "last"), [(Finish.RTL, 20), (Finish.NONE, 16),
                                              (Finish.LAND, 21), (Finish.LOITER, 17)])
def test_finish_options(finish: Finish, last: int) -> None:
    items = build_mission(ROUTE, FRAME, DEFAULT_VEHICLE,
                          MissionOptions(takeoff=False, finish=finish))
    assert items[0].command == 16 and items[-1].command == last
    validate_items(items, mission_type=0)


def test_ardupilot_gets_a_home_placeholder_that_round_trips() -> None:
    items = build_mission(ROUTE, FRAME, DEFAULT_VEHICLE)
    ap = for_vehicle(items, Flavour.ARDUPILOT, HOME)
    assert len(ap) == len(items) + 1
    assert (ap[0].seq, ap[0].frame, ap[0].command, ap[0].z) == (0, 0, 16, 488.0)
    assert [i.seq for i in ap] == list(range(len(ap)))
    assert from_vehicle(ap, Flavour.ARDUPILOT) == items
    assert for_vehicle(items, Flavour.PX4, HOME) == items
    assert from_vehicle(items, Flavour.GENERIC) == items


def test_with_current_flags_one_item() -> None:
    items = with_current(build_mission(ROUTE, FRAME, DEFAULT_VEHICLE), 2)
    assert [i.current for i in items] == [0, 0, 1, 0]
    with pytest.raises(ValueError, match=r"seq 9 is outside the mission \(0..3\)"):
        with_current(items, 9)


@pytest.mark.parametrize(("change", "message"), [
    ({"seq": 5}, "item 1 (command 16): seq must be 1, got 5"),
    ({"current": 2}, "item 1 (command 16): current must be 0 or 1, got 2"),
    ({"frame": 11}, "item 1 (command 16): terrain frame 11 is refused by PX4"),
    ({"z": math.nan}, "item 1 (command 16): z must be finite"),
    ({"x": 0, "y": 0}, "item 1 (command 16): position 0/0"),
    ({"x": 950_000_000}, "item 1 (command 16): latitude/longitude out of range"),
    ({"mission_type": 1}, "item 1 (command 16): mission_type must be 0, got 1"),
    ({"param1": math.inf}, "item 1 (command 16): param1 is infinite"),
])
def test_validation_rejects_bad_items_with_a_precise_message(change: dict[str, object],
                                                             message: str) -> None:
    items = list(build_mission(ROUTE, FRAME, DEFAULT_VEHICLE))
    items[1] = replace(items[1], **change)  # type: ignore[arg-type]
    with pytest.raises(ValueError) as info:
        validate_items(items, mission_type=0)
    assert str(info.value).startswith(message)


def test_validation_checks_fence_polygon_grouping() -> None:
    fence = list(build_fence([Ellipse(0, 0, 100, 50)], FRAME, n_vertices=6))
    validate_items(fence, mission_type=1)
    with pytest.raises(ValueError, match="polygon of 6 vertices is not followed by 5 more"):
        validate_items(fence[:5], mission_type=1)


# -- fence --------------------------------------------------------------------------------
@settings(max_examples=80, deadline=None)
@given(st.floats(10.0, 5000.0), st.floats(0.05, 1.0), st.floats(0.0, math.pi),
       st.integers(3, 40))
def test_circumscribed_polygon_contains_the_ellipse_and_touches_it(
        a: float, ratio: float, theta: float, n: int) -> None:
    e = Ellipse(100.0, -50.0, a, a * ratio, theta)
    poly = circumscribed_polygon(e, n)
    arr = EllipseArray([e])
    closed = np.vstack((poly, poly[:1]))
    mins = [float(arr.segment_min_values(tuple(closed[j]), tuple(closed[j + 1]))[0])
            for j in range(n)]
    assert min(mins) == pytest.approx(1.0, abs=1e-9)  # every edge is tangent
    assert all(v >= 1.0 - 1e-9 for v in mins)
    # clockwise (negative signed area), as QGC stores polygons
    x, y = poly[:, 0], poly[:, 1]
    assert 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y)) < 0
    # the vertices lie inside the keep-out ellipse used for planning
    keep = fence_keepout([e], n_vertices=n, margin_m=0.0)[0]
    assert EllipseArray([keep]).values(poly).max() <= 1.0


@pytest.mark.parametrize("shape", list(FenceShape))
def test_fence_items_contain_the_inflated_ellipses_after_rounding(shape: FenceShape) -> None:
    obstacles = [Ellipse(500.0, 300.0, 300.0, 120.0, 0.5), Ellipse(-800.0, 900.0, 60.0, 40.0)]
    items = build_fence(obstacles, FRAME, shape=shape)
    assert all(i.mission_type == 1 and i.frame == 0 for i in items)
    if shape is FenceShape.POLYGON:
        assert len(items) == 48
        assert {i.command for i in items} == {int(MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION)}
        assert {i.param1 for i in items} == {24.0}
    else:
        assert [i.command for i in items] == [5004, 5004]
        assert items[0].param1 == pytest.approx(300.5)
    zones = fence_polygons_local(items, FRAME)
    assert len(zones) == 2
    validate_items(items, mission_type=1)


def test_route_outside_the_keepouts_never_enters_a_fence_polygon() -> None:
    e = Ellipse(0.0, 0.0, 300.0, 100.0, 0.3)
    keep = fence_keepout([e], n_vertices=8)[0]
    poly = fence_polygons_local(build_fence([e], FRAME, n_vertices=8), FRAME)[0][1]
    assert isinstance(poly, np.ndarray)
    assert EllipseArray([keep]).values(poly).max() < 1.0


# -- resampling and checks ------------------------------------------------------------------
def test_resample_curve_keeps_legs_long_and_clear() -> None:
    t = np.linspace(0.0, math.pi, 400)
    curve = np.column_stack((1000.0 * np.cos(t), 1000.0 * np.sin(t)))  # half circle, r = 1 km
    obstacle = [Ellipse(0.0, 0.0, 900.0, 900.0)]
    pts = resample_curve(curve, obstacle, min_leg_m=100.0, spacing_m=700.0)
    legs = np.hypot(*np.diff(pts, axis=0).T)
    assert legs.min() >= 100.0
    assert EllipseArray(obstacle).polyline_min_value(pts) >= 1.0
    assert tuple(pts[0]) == tuple(curve[0]) and tuple(pts[-1]) == tuple(curve[-1])
    assert len(pts) > 4  # 700 m chords would cut into the obstacle; made denser


def test_resample_curve_fails_clearly_when_legs_would_be_too_short() -> None:
    t = np.linspace(0.0, math.pi, 400)
    curve = np.column_stack((1000.0 * np.cos(t), 1000.0 * np.sin(t)))
    with pytest.raises(ConstraintViolation, match="cannot be resampled into legs of at least"):
        resample_curve(curve, [Ellipse(0.0, 0.0, 999.0, 999.0)], min_leg_m=500.0,
                       spacing_m=500.0)


def test_check_clear() -> None:
    obstacles = [Ellipse(500.0, 0.0, 100.0, 100.0)]
    assert check_clear(np.array([[0.0, 200.0], [1000.0, 200.0]]), obstacles, what="r") > 1
    with pytest.raises(ConstraintViolation, match="r enters an inflated obstacle"):
        check_clear(np.array([[0.0, 0.0], [1000.0, 0.0]]), obstacles, what="r")


# -- comparison ----------------------------------------------------------------------------
def test_readback_differences_that_do_not_matter() -> None:
    items = build_mission(ROUTE, FRAME, DEFAULT_VEHICLE)
    back = [replace(i, frame=6 if i.frame == 3 else i.frame, current=1, x=i.x + 1,
                    param2=0.0 if i.command == 16 else i.param2,
                    param4=0.0 if math.isnan(i.param4) else i.param4) for i in items]
    assert item_mismatches(items, back) == []


def test_readback_real_mismatches_are_reported() -> None:
    items = build_mission(ROUTE, FRAME, DEFAULT_VEHICLE)
    back = list(items)
    back[1] = replace(back[1], x=back[1].x + 2)
    back[2] = replace(back[2], z=80.0, frame=0)
    problems = item_mismatches(items, [*back[:-1], replace(back[-1], command=16)])
    assert problems == [
        f"item 1: position ({items[1].x}, {items[1].y}) degE7 uploaded, "
        f"({items[1].x + 2}, {items[1].y}) on the vehicle",
        "item 2: frame 3 uploaded, 0 on the vehicle",
        "item 2: z 100 m uploaded, 80 m on the vehicle",
        "item 3: command 17 uploaded, 16 on the vehicle",
    ]
    assert item_mismatches(items, items[:2]) == [
        "count: uploaded 4 items, vehicle holds 2"]


def test_mission_item_degE7_matches_frames() -> None:
    items = build_mission(ROUTE, FRAME, DEFAULT_VEHICLE)
    lat, lon = e7_to_deg(items[2].x), e7_to_deg(items[2].y)
    x, y = FRAME.to_local(lat, lon)
    assert (x, y) == pytest.approx((2000.0, 0.0), abs=0.02)
    assert isinstance(items[0], MissionItem)
