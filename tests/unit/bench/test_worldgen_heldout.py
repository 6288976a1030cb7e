"""The held-out world family: deterministic, valid, connected, and kept apart from tuning."""

from __future__ import annotations

import pytest

from bench.worldgen_heldout import HELDOUT_SEED_BASE, KINDS, generate, heldout_specs
from bench.worlds import InstanceSpec
from mission.optimal import shortest_path

SPECS = {s.name: s for s in heldout_specs()}


def test_specs_cover_every_kind_size_and_the_metre_scale() -> None:
    specs = heldout_specs()
    assert {s.env for s in specs} == {*KINDS, "footprints-m"}
    assert {s.side_km for s in specs if s.env != "footprints-m"} == {100.0, 200.0}
    assert min(s.n_obstacles for s in specs) == 7 and max(s.n_obstacles for s in specs) == 150
    assert all(s.suite == "heldout" for s in specs)


def test_tuning_seeds_are_refused() -> None:
    with pytest.raises(ValueError, match="held-out seeds start at 1000"):
        generate(heldout_specs()[0], 3)


def test_unknown_kind_is_refused() -> None:
    with pytest.raises(ValueError, match="env must be one of"):
        generate(InstanceSpec("H1", "heldout", "nope", 7, 100.0), HELDOUT_SEED_BASE)


@pytest.mark.parametrize("name", ["H1", "H12", "H13", "H19", "H5", "H51"])
def test_worlds_are_deterministic_free_and_connected(name: str) -> None:
    spec = SPECS[name]
    a = generate(spec, HELDOUT_SEED_BASE)
    assert a.mapping == generate(spec, HELDOUT_SEED_BASE).mapping
    assert a.mapping != generate(spec, HELDOUT_SEED_BASE + 1).mapping
    world = a.world()
    assert world.r_safe_m == (10.0 if spec.env == "footprints-m" else 500.0)
    assert world.units == ("m" if spec.env == "footprints-m" else "km")
    obstacles = world.inflated()
    assert 0.8 * spec.n_obstacles <= len(obstacles) <= 1.3 * spec.n_obstacles + 2
    found = shortest_path(world.start_m, world.goal_m, obstacles, bounds_m=world.bounds_m)
    assert found is not None
    if spec.env.startswith("footprints"):
        assert all(o.polygon is not None for o in world.obstacles)
