"""mission.optimal: arc waypoints no closer than the vehicle's leg where the geometry allows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from mission.geometry import Ellipse, EllipseArray
from mission.optimal import plan
from mission.pipeline import arc_leg_m, plan_and_check
from mission.planner import plan_world
from mission.result import PlannerKind
from mission.setg_tg import verify_route
from mission.vehicle import DEFAULT_VEHICLE
from mission.world import World, world_from_mapping

WORLDS = Path(__file__).resolve().parents[3] / "configs" / "worlds"


def _legs(points: np.ndarray) -> np.ndarray:
    return np.asarray(np.hypot(*np.diff(points, axis=0).T))


def _world(name: str) -> World:
    return world_from_mapping(yaml.safe_load((WORLDS / name).read_text(encoding="utf-8")))


def test_corridor_arcs_get_legs_of_at_least_100_m() -> None:
    world = _world("corridor.yaml")
    fine = plan_world(world, planner=PlannerKind.OPTIMAL)
    coarse = plan_world(world, planner=PlannerKind.OPTIMAL, arc_leg_m=100.0)
    assert fine.ok and coarse.ok
    # The old polygon had legs of about 10 m along the arcs; the new one none under 100 m.
    assert _legs(fine.waypoints_m).min() < 50.0
    assert _legs(coarse.waypoints_m).min() >= 100.0
    assert len(coarse.waypoints_m) < len(fine.waypoints_m) / 2
    # Same optimum; the circumscribed polygon is still verified and barely longer.
    assert coarse.lower_bound_m == pytest.approx(fine.lower_bound_m, rel=1e-9)
    assert coarse.lower_bound_m <= coarse.length_m <= 1.002 * coarse.lower_bound_m
    assert verify_route(EllipseArray(world.inflated()), coarse.waypoints_m, world.bounds_m)


def test_long_legs_around_one_circle_stay_outside_it() -> None:
    circle = Ellipse(500.0, 0.0, 300.0, 300.0)
    r = plan((0.0, 0.0), (1000.0, 0.0), [circle], arc_leg_m=120.0)
    assert r.ok
    inner = _legs(r.waypoints_m)[1:-1]  # the arc's own polygon edges
    assert len(inner) and inner.min() >= 120.0
    assert np.hypot(r.waypoints_m[:, 0] - 500.0, r.waypoints_m[:, 1]).min() >= 300.0
    assert verify_route(EllipseArray([circle]), r.waypoints_m, None)


def test_a_leg_longer_than_the_arc_leaves_one_corner() -> None:
    circle = Ellipse(500.0, 0.0, 300.0, 300.0)
    r = plan((0.0, 0.0), (1000.0, 0.0), [circle], arc_leg_m=10_000.0)
    # The arc turns by less than MAX_ARC_STEP_RAD: one vertex where its end tangents meet.
    assert r.ok and len(r.waypoints_m) == 3


def test_pipeline_uses_the_vehicle_leg() -> None:
    report = plan_and_check(_world("corridor.yaml"), planner=PlannerKind.OPTIMAL)
    assert report.ok
    assert _legs(report.waypoints_m).min() >= arc_leg_m(DEFAULT_VEHICLE) == 100.0
