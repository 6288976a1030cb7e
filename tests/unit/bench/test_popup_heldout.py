"""The held-out pop-up family and the pop-up comparison's summary."""

from __future__ import annotations

import math

import pytest

from bench.popup_compare import _summary
from bench.worldgen_heldout import HELDOUT_SEED_BASE
from bench.worldgen_heldout_popup import SENSOR_RANGES_KM, generate, popup_specs
from mission.optimal import shortest_path
from mission.sensing import sensed_mask


def test_tuning_seeds_are_refused() -> None:
    with pytest.raises(ValueError, match="held-out seeds start at 1000"):
        generate(popup_specs()[0], 0)


@pytest.mark.parametrize("index", [0, 7])
def test_worlds_are_deterministic_connected_and_pop_ups_start_unseen(index: int) -> None:
    spec = popup_specs()[index]
    a, b = generate(spec, HELDOUT_SEED_BASE), generate(spec, HELDOUT_SEED_BASE)
    assert a == b
    world = a.world()
    assert 1 <= len(world.unknown_obstacles) <= 5 and world.obstacles
    assert a.sensor_range_m / 1000.0 in SENSOR_RANGES_KM
    every = world.inflated(include_unknown=True)
    assert shortest_path(world.start_m, world.goal_m, every, bounds_m=world.bounds_m)
    # every pop-up is clear of start and goal by more than r_safe
    for o in world.unknown_obstacles:
        assert o.ellipse.inflated(world.r_safe_m).value(*world.start_m) > 1.0
        assert o.ellipse.inflated(world.r_safe_m).value(*world.goal_m) > 1.0
    assert sensed_mask([o.ellipse for o in world.unknown_obstacles], world.start_m, 0.0).sum() == 0


def test_summary_counts_failures_and_takes_quantiles_of_the_rest() -> None:
    s = _summary([1.0, 1.2, math.nan, 1.1], [5.0, 15.0])
    assert s["worlds"] == 4 and s["failures"] == 1
    assert s["median_ratio"] == pytest.approx(1.1) and s["max_ratio"] == pytest.approx(1.2)
    assert s["replan_ms_median"] == pytest.approx(10.0) and s["replan_ms_max"] == 15.0
    assert math.isnan(_summary([math.nan], [])["median_ratio"])
