"""mission.pipeline: the optimal planner takes over where a SETG-TG route fails a check."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from mission import setg_tg
from mission.geometry import EllipseArray
from mission.pipeline import RouteStatus, check_or_fallback, check_route, plan_and_check
from mission.planner import plan_world
from mission.result import PlannerKind
from mission.smoothing import DEFAULT_SPACING_M
from mission.vehicle import VehicleProfile
from mission.world import World, world_from_mapping

BENCH = Path(__file__).resolve().parents[3] / "configs" / "bench"

ONE_OBSTACLE = {"bounds": [0, 0, 3000, 2000], "r_safe": 50, "start": [200, 1000],
                "goal": [2800, 1000],
                "obstacles": [{"center": [1500, 1000], "a": 400, "b": 250, "theta_deg": 20}]}


def _bench_world(name: str) -> World:
    return world_from_mapping(yaml.safe_load((BENCH / name).read_text(encoding="utf-8")))


#: C14: SETG-TG's first pass is about 269.5 km, the optimum about 251.2 km; a range between
#: the two fails the first and passes the second. (C20 served here until SETG-TG's issue-13
#: decisions made it cycle there; its decision search now finds a route. With its
#: decision search SETG-TG itself finds a route under 260 km, so the test takes one pass.)
C14_BETWEEN = VehicleProfile(max_range_m=260_000.0)


@pytest.fixture(scope="module")
def c14() -> World:
    """C14 (E4, 120 obstacles, 200 km map)."""
    return _bench_world("C14-E4-s0.yaml")


def test_setg_route_over_range_falls_back_to_the_optimal_route(
        c14: World, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(setg_tg, "SEARCH_BUDGET", 0.0)
    setg = plan_world(c14)
    assert setg.planner == "setg-tg"
    alone = check_route(c14, C14_BETWEEN, setg)
    assert alone.status is RouteStatus.FAILED
    assert {c.name for c in alone.failed} >= {"route_length_m"}

    report = check_or_fallback(c14, C14_BETWEEN, setg)
    assert report.status is RouteStatus.OK, report.message
    assert report.plan.planner.startswith("optimal (fallback: SETG-TG route failed route_length_m")
    assert report.plan.length_m < C14_BETWEEN.max_range_m < setg.length_m
    assert report.smoothed is not None and all(c.ok for c in report.checks)
    # plan_and_check is the same pipeline.
    again = plan_and_check(c14, C14_BETWEEN)
    assert again.ok and again.plan.planner == report.plan.planner


def test_no_route_within_range_names_the_shortest_route(c14: World) -> None:
    vehicle = VehicleProfile(max_range_m=200_000.0)
    report = plan_and_check(c14, vehicle)
    assert report.status is RouteStatus.FAILED
    bound = report.plan.lower_bound_m
    # The bound is the arc-exact optimum: over the range, and no longer than the polyline
    # flown round the arcs.
    assert 200_000.0 < bound <= report.plan.length_m
    km = bound / 1000.0
    assert (f"no route can pass: the shortest collision-free route is {km:.6g} km, over the "
            f"200 km range") in report.message
    assert report.message.startswith("SETG-TG's route failed (route_length_m")


def test_optimal_request_over_range_says_so_without_replanning() -> None:
    world = world_from_mapping(ONE_OBSTACLE)
    vehicle = VehicleProfile(max_range_m=2000.0)
    report = plan_and_check(world, vehicle, planner=PlannerKind.OPTIMAL)
    assert report.status is RouteStatus.FAILED
    assert report.plan.planner == "optimal"
    assert report.message.startswith("no route can pass: the shortest collision-free route is ")
    assert "over the 2000 m range" in report.message


def test_failure_that_is_not_the_range_is_not_called_a_proof() -> None:
    # A turn radius no fillet can meet: both routes fail, and nothing claims no route passes.
    world = world_from_mapping(ONE_OBSTACLE)
    vehicle = VehicleProfile(min_turn_radius_m=50_000.0)
    report = plan_and_check(world, vehicle)
    assert report.status is RouteStatus.FAILED
    assert "min_turn_radius_m" in {c.name for c in report.failed}
    assert "no route can pass" not in report.message
    assert "the shortest route fails too" in report.message


def test_a_passing_setg_route_is_kept() -> None:
    world = world_from_mapping(ONE_OBSTACLE)
    report = plan_and_check(world)
    assert report.ok and report.plan.planner == "setg-tg"


#: a channel 33 m wide between two discs
GRAZING = {"name": "grazing", "bounds": [-3000, -2500, 3200, 2500], "r_safe": 5,
           "start": [-2500, 300], "goal": [2600, -300],
           "obstacles": [{"center": [0, -1005], "a": 1000, "b": 1000},
                         {"center": [120, 1035], "a": 1000, "b": 1000}]}


def test_a_clear_curve_whose_sample_chord_cuts_a_grazing_corner_is_sampled_finer() -> None:
    # SETG-TG's corner on the first disc turns by 0.05 degrees, 1.1 mm off its inflated
    # outline: the fillet is clear, but the 10 m chord across it cut the outline by 0.5 mm
    # (eq. 2 = 0.999999), and `plan` exited 4
    world = world_from_mapping(GRAZING)
    report = plan_and_check(world)
    assert report.ok, report.message
    assert report.plan.planner == "setg-tg"
    assert report.smoothed is not None and report.smoothed.spacing_m < DEFAULT_SPACING_M
    obstacles = EllipseArray(world.inflated())
    assert obstacles.polyline_min_value(report.smoothed.points_m) >= 1.0


def test_where_the_shortest_route_has_no_room_to_turn_a_wider_one_is_flown() -> None:
    # maze C24 for a vehicle turning no tighter than 1.5 km: SETG-TG's and the shortest
    # route's corners hug the walls (964.8 m turns at best); round the walls grown by a
    # quarter of the turn radius every corner has room
    c24 = _bench_world("C24-M4-s0.yaml")
    wide_turns = VehicleProfile(min_turn_radius_m=1500.0, max_range_m=1e7)
    report = plan_and_check(c24, wide_turns)
    assert report.ok, report.message
    assert report.plan.planner.startswith("optimal (") and "0.375 km more clearance" in \
        report.plan.planner
    assert 1.0 < report.plan.length_m / report.plan.lower_bound_m < 1.05
    assert report.smoothed is not None and report.smoothed.min_turn_radius_m >= 1500.0


def test_when_no_wider_route_fits_the_message_says_so() -> None:
    # a hairpin round the tip of a thin wall between start and goal 200 m apart; growing
    # the wall's semi-axes leaves its tip as sharp (radius (b + d)^2 / (a + d)) and, at
    # 0.5 turn radii, takes in the start. (A plane could fly it: out, a wide U-turn beyond
    # the tip, back: a known limit of the tangent routes' margin, not a proof that no
    # route exists.)
    world = world_from_mapping({
        "name": "hairpin", "bounds": [-2000, -1000, 2000, 4000], "r_safe": 10,
        "start": [-100, 1000], "goal": [100, 1000],
        "obstacles": [{"center": [0, 1000], "a": 1000, "b": 5, "theta_deg": 90}]})
    report = plan_and_check(world)
    assert report.status is RouteStatus.FAILED
    assert "min_turn_radius_m = 0.75" in report.message
    assert report.message.endswith("; nor does a route with 0.25-2 turn radii more clearance "
                                   "(or that margin closes the way)")
