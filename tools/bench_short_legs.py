"""Legs under the vehicle's shortest leg, before and after ``mission.short_legs`` (issue 13.5).

Usage::

    python tools/bench_short_legs.py [--leg-m 100] [--out out/short_legs.json]

For every world under ``configs/worlds`` and ``configs/bench`` and both planners, the route
is planned as the planner gives it (the optimal planner with its arc steps at ``--leg-m``)
and through ``plan_route(..., arc_leg_m=--leg-m)``; printed and written: the legs under
``--leg-m`` before and after, whether the route is verified (eq. 2 per segment, bounds),
the length ratio after/before and the legs left, with where they are.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mission import optimal
from mission.geometry import EllipseArray
from mission.planner import plan_route
from mission.result import PlannerKind, PlanResult
from mission.setg_tg import verify_route
from mission.world import World, world_from_mapping

ROOT = Path(__file__).resolve().parents[1]


def _before(world: World, kind: PlannerKind, leg_m: float) -> PlanResult:
    if kind is PlannerKind.OPTIMAL:
        return optimal.plan(world.start_m, world.goal_m, world.inflated(),
                            bounds_m=world.bounds_m, arc_leg_m=leg_m)
    return plan_route(world.start_m, world.goal_m, world.inflated(), bounds_m=world.bounds_m)


def _short(route: np.ndarray, leg_m: float) -> int:
    return int((np.hypot(*np.diff(route, axis=0).T) < leg_m).sum())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--leg-m", type=float, default=100.0)
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "short_legs.json")
    args = parser.parse_args(argv)
    files = sorted((ROOT / "configs" / "worlds").glob("*.yaml")) + sorted(
        (ROOT / "configs" / "bench").glob("*.yaml"))
    rows: list[dict[str, Any]] = []
    for f in files:
        world = world_from_mapping(yaml.safe_load(f.read_text(encoding="utf-8")))
        labels = tuple(o.label for o in world.obstacles)
        for kind in PlannerKind:
            before = _before(world, kind, args.leg_m)
            after = plan_route(world.start_m, world.goal_m, world.inflated(),
                               bounds_m=world.bounds_m, planner=kind, arc_leg_m=args.leg_m)
            if not (before.ok and after.ok):
                continue
            route = np.asarray(after.waypoints_m)
            rows.append({"world": f.stem, "planner": kind.value,
                         "short_before": _short(np.asarray(before.waypoints_m), args.leg_m),
                         "short_after": _short(route, args.leg_m),
                         "verified": verify_route(EllipseArray(world.inflated()), route,
                                                  world.bounds_m),
                         "length_ratio": after.length_m / before.length_m,
                         "left": [leg.describe(labels) for leg in after.short_legs]})
    for kind in PlannerKind:
        mine = [r for r in rows if r["planner"] == kind.value]
        print(f"{kind.value}: {len(mine)} routes; legs under {args.leg_m:g} m "
              f"{sum(r['short_before'] for r in mine)} before, "
              f"{sum(r['short_after'] for r in mine)} after; unverified "
              f"{sum(not r['verified'] for r in mine)}; length after/before max "
              f"{max(r['length_ratio'] for r in mine):.7f}, min "
              f"{min(r['length_ratio'] for r in mine):.7f}")
        for r in mine:
            for text in r["left"]:
                print(f"  {r['world']}: {text}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"leg_m": args.leg_m, "rows": rows}, indent=1),
                        encoding="utf-8")
    print(f"written {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
