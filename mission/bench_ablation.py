"""What each issue-13 decision of :mod:`mission.setg_tg` contributes, on the tuning family.

``python -m mission.bench_ablation [--seeds 5] [--out out/ablation]`` generates the tuning
family's worlds (the planner benchmark's :func:`mission.bench.planner_specs` with seeds
``0..seeds-1``, Table II's C1-C20 and Table III's mazes with seeds 0-2; never the held-out
family), computes the arc-exact optimum of each, and runs SETG-TG alone (no fallback) with
every decision on, with each one switched off in turn, and with all of them off (the
method before issue 13). It prints, per configuration, how often SETG-TG finds a route
itself and its length ratio to the optimum (median, p90, maximum, count over 1.5), and
writes the table to ``ablation.md`` and the figures to ``ablation.json`` in ``--out``.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from mission import setg_tg
from mission.bench import planner_specs
from mission.bench_worlds import MAZE_INSTANCES, STATIC_INSTANCES, generate
from mission.geometry import Ellipse
from mission.optimal import shortest_path

__all__ = ["DECISIONS", "main"]

#: The switchable decisions and their "off" values.
DECISIONS: dict[str, object] = {
    "REFRESH_CANDIDATES": False, "GROW_TOUCHING": False, "APEX_CLIP": 0.0,
    "RULE1_SKIPS_OWNER": False, "RULE2_SKIPS_OWNER": False, "RULE3_SKIPS_OWNER": False,
    "REWIND_LOOPS": False,
}

World = tuple[str, tuple[float, float], tuple[float, float], tuple[Ellipse, ...],
              tuple[float, float, float, float], float]


def _worlds(seeds: int) -> list[World]:
    out: list[World] = []
    specs = [(s, seeds) for s in planner_specs()]
    specs += [(s, 3) for s in (*STATIC_INSTANCES, *MAZE_INSTANCES)]
    for spec, n in specs:
        for seed in range(n):
            world = generate(spec, seed).world()
            obstacles = world.inflated()
            found = shortest_path(world.start_m, world.goal_m, obstacles,
                                  bounds_m=world.bounds_m)
            if found is not None:
                out.append((f"{spec.name} s{seed}", world.start_m, world.goal_m, obstacles,
                            world.bounds_m, found.arc_length_m))
    return out


def _run(worlds: Sequence[World], changes: dict[str, object]) -> dict[str, Any]:
    saved = {k: getattr(setg_tg, k) for k in changes}
    try:
        for k, v in changes.items():
            setattr(setg_tg, k, v)
        ratios = []
        for _name, start, goal, obstacles, bounds, optimum in worlds:
            r = setg_tg.plan(start, goal, obstacles, bounds_m=bounds)
            if r.ok:
                ratios.append(r.length_m / optimum)
    finally:
        for k, v in saved.items():
            setattr(setg_tg, k, v)
    return {"worlds": len(worlds), "found": len(ratios),
            "median": statistics.median(ratios) if ratios else math.nan,
            "p90": float(np.percentile(ratios, 90)) if ratios else math.nan,
            "max": max(ratios) if ratios else math.nan,
            "over_1_5": sum(1 for q in ratios if q > 1.5)}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ablation, print the table, write ``ablation.md`` and ``ablation.json``."""
    parser = argparse.ArgumentParser(prog="python -m mission.bench_ablation",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="planner-benchmark seeds (5)")
    parser.add_argument("--out", type=Path, default=Path("out/ablation"))
    args = parser.parse_args(argv)
    worlds = _worlds(args.seeds)
    configs: list[tuple[str, dict[str, object]]] = [("all decisions on", {})]
    configs += [(f"without {k}", {k: v}) for k, v in DECISIONS.items()]
    configs.append(("all off (before issue 13)", dict(DECISIONS)))
    results = [(label, _run(worlds, ch)) for label, ch in configs]
    lines = [f"SETG-TG alone on the tuning family ({len(worlds)} worlds: planner benchmark "
             f"seeds 0-{args.seeds - 1}, C1-C26 seeds 0-2)", "",
             "| configuration | found a route | median ratio | p90 | max | over 1.5 |",
             "|---|---|---|---|---|---|"]
    for label, s in results:
        lines.append(f"| {label} | {s['found']}/{s['worlds']} "
                     f"({100 * s['found'] / max(s['worlds'], 1):.1f}%) | {s['median']:.4f} | "
                     f"{s['p90']:.3f} | {s['max']:.3f} | {s['over_1_5']} |")
    text = "\n".join(lines) + "\n"
    sys.stdout.write(text)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "ablation.md").write_text(text)
    (args.out / "ablation.json").write_text(json.dumps(
        {label: s for label, s in results}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
