"""Held-out pop-up worlds for DETG-TG (issue 14.2): never used while tuning.

DETG-TG's pop-up replanning is tuned on the tuning family's C27-C29 (:mod:`bench.worlds`,
seeds from 0): E2-E4 scatter, three pop-ups of 3-5 % of the map side across the route at
30, 55 and 80 % of it, the default vehicle (sensor range R = 10 km, 100 km maps). This
family differs in every one of those statistics:

* **known obstacles** from the static held-out generator (:mod:`bench.worldgen_heldout`:
  clusters, very elongated ellipses, corridors with gaps, traps; 20-80 obstacles, 100 and
  200 km maps);
* **pop-ups**: 1-5 per world, 1-8 % of the side, aspect 0.3-1, any orientation, centred
  within 60 % of their size of the route at random fractions of its length (15-90 %),
  overlapping known obstacles allowed;
* **sensor range against obstacle size**: R drawn per world from 3, 6, 10 and 20 km, so
  some pop-ups are sensed late (R not much larger than the pop-up).

Start and goal stay free, and every world has a path over all its obstacles (the complete
planner finds one), else the attempt is redrawn. Seeds are >= :data:`HELDOUT_SEED_BASE`,
as for the static held-out family; results are reported separately
(``python -m bench.popup_compare --family heldout``) and only after a change is final.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from bench.worldgen_heldout import HELDOUT_SEED_BASE
from bench.worldgen_heldout import generate as generate_static
from bench.worlds import InstanceSpec
from mission.errors import InvalidWorldError
from mission.world import World, world_from_mapping

__all__ = ["SENSOR_RANGES_KM", "HeldoutPopup", "generate", "popup_specs"]

#: Sensor ranges drawn per world (km).
SENSOR_RANGES_KM = (3.0, 6.0, 10.0, 20.0)
_KINDS = ("clusters", "elongated", "corridors", "traps")
_MAX_ATTEMPTS = 20


@dataclass(frozen=True)
class HeldoutPopup:
    """A held-out pop-up world and the sensor range its flight uses."""

    name: str
    mapping: dict[str, Any]
    sensor_range_m: float

    def world(self) -> World:
        """The validated world (metres)."""
        return world_from_mapping(self.mapping)


def popup_specs() -> tuple[InstanceSpec, ...]:
    """The instances: four kinds of known obstacles, 20-80 of them, 100 and 200 km maps."""
    out: list[InstanceSpec] = []
    for side in (100.0, 200.0):
        for n in (20, 40, 80):
            for kind in _KINDS:
                out.append(InstanceSpec(f"P{len(out) + 1}", "heldout", kind, n, side))
    return tuple(out)


def _attempt(spec: InstanceSpec, seed: int, attempt: int) -> tuple[dict[str, Any], float] | None:
    from mission.planner import plan_route

    base = generate_static(spec, seed).mapping
    rng = np.random.default_rng([seed, int(spec.name[1:]), attempt, 14])
    world = world_from_mapping(base)
    route = plan_route(world.start_m, world.goal_m, world.inflated(), bounds_m=world.bounds_m)
    if not route.ok:
        return None
    pts = np.asarray(route.waypoints_m, dtype=float) / 1000.0  # km, as the mapping
    seg = np.hypot(*np.diff(pts, axis=0).T)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    side = spec.side_km
    r_safe = float(base["r_safe"])
    ends = [np.array(base["start"]), np.array(base["goal"])]
    popups: list[dict[str, Any]] = []
    for f in np.sort(rng.uniform(0.15, 0.9, int(rng.integers(1, 6)))):
        s = f * cum[-1]
        k = int(np.clip(np.searchsorted(cum, s) - 1, 0, len(seg) - 1))
        p = pts[k] + (s - cum[k]) / max(seg[k], 1e-9) * (pts[k + 1] - pts[k])
        a = rng.uniform(0.01, 0.08) * side
        b = a * rng.uniform(0.3, 1.0)
        ang = rng.uniform(0.0, math.pi)
        c = p + rng.uniform(-0.6, 0.6) * a * np.array([math.cos(ang + 1.0), math.sin(ang + 1.0)])
        if min(float(np.hypot(*(c - e))) for e in ends) <= a + 2.0 * r_safe + 0.01 * side:
            continue
        popups.append({"center": [round(float(c[0]), 4), round(float(c[1]), 4)],
                       "a": round(a, 4), "b": round(b, 4),
                       "theta_deg": round(math.degrees(ang), 2)})
    if not popups:
        return None
    mapping = {**base, "name": f"{spec.name}-{spec.env}-popup-s{seed}",
               "unknown_obstacles": popups}
    return mapping, 1000.0 * float(rng.choice(SENSOR_RANGES_KM))


def _has_path(mapping: dict[str, Any]) -> bool:
    from mission.optimal import shortest_path

    world = world_from_mapping(mapping)
    return shortest_path(world.start_m, world.goal_m, world.inflated(include_unknown=True),
                         bounds_m=world.bounds_m) is not None


def generate(spec: InstanceSpec, seed: int) -> HeldoutPopup:
    """The held-out pop-up world of ``spec`` for ``seed`` (>= :data:`HELDOUT_SEED_BASE`):
    deterministic, start and goal free, a path over every obstacle."""
    if seed < HELDOUT_SEED_BASE:
        raise ValueError(f"held-out seeds start at {HELDOUT_SEED_BASE}, got {seed}")
    for attempt in range(_MAX_ATTEMPTS):
        drawn = _attempt(spec, seed, attempt)
        if drawn is None:
            continue
        mapping, sensor_range_m = drawn
        try:
            world_from_mapping(mapping)
        except InvalidWorldError:
            continue
        if _has_path(mapping):
            return HeldoutPopup(mapping["name"], mapping, sensor_range_m)
    raise RuntimeError(f"no connected pop-up world for {spec.name} seed {seed} "
                       f"in {_MAX_ATTEMPTS} attempts")
