"""What each issue-13 decision of :mod:`mission.setg_tg` contributes, on the tuning family.

``python -m bench.ablation [--seeds 5] [--out out/ablation]`` generates the tuning
family's worlds (the planner benchmark's :func:`bench.tables.planner_specs` with seeds
``0..seeds-1``, Table II's C1-C20 and Table III's mazes with seeds 0-2; never the held-out
family; ``--obstacles N``: only the planner-benchmark worlds of N obstacles), computes the
arc-exact optimum of each, and runs SETG-TG alone (no fallback) with every decision on,
with each one switched off in turn, and with all of them off (the method before issue
13), the configurations interleaved world by world. It prints, per configuration, how
often SETG-TG finds a route itself, its length ratio to the optimum (median, p90,
maximum, count over 1.5) and its time (median ms, and the median per-world ratio to the
all-off time measured under the same load), and writes the table to ``ablation.md`` and
the figures to ``ablation.json`` in ``--out``.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from bench.tables import planner_specs
from bench.worlds import MAZE_INSTANCES, STATIC_INSTANCES, generate
from mission import setg_tg
from mission.geometry import Ellipse
from mission.optimal import shortest_path

__all__ = ["DECISIONS", "main"]

#: The switchable decisions and their "off" values.
DECISIONS: dict[str, object] = {
    "REFRESH_CANDIDATES": False, "GROW_TOUCHING": False, "APEX_CLIP": 0.0,
    "RULE1_SKIPS_OWNER": False, "RULE2_SKIPS_OWNER": False, "RULE3_SKIPS_OWNER": False,
    "REWIND_LOOPS": False, "SEARCH_BUDGET": 0.0,
}

World = tuple[str, tuple[float, float], tuple[float, float], tuple[Ellipse, ...],
              tuple[float, float, float, float], float]


def _worlds(seeds: int, obstacles: int = 0) -> list[World]:
    out: list[World] = []
    specs = [(s, seeds) for s in planner_specs() if obstacles in (0, s.n_obstacles)]
    if not obstacles:
        specs += [(s, 3) for s in (*STATIC_INSTANCES, *MAZE_INSTANCES)]
    for spec, n in specs:
        for seed in range(n):
            world = generate(spec, seed).world()
            inflated = world.inflated()
            found = shortest_path(world.start_m, world.goal_m, inflated,
                                  bounds_m=world.bounds_m)
            if found is not None:
                out.append((f"{spec.name} s{seed}", world.start_m, world.goal_m, inflated,
                            world.bounds_m, found.arc_length_m))
    return out


def _plan_once(world: World, changes: dict[str, object], repeats: int
               ) -> tuple[float | None, float]:
    """(length ratio or None, median ms over ``repeats`` calls) with ``changes`` applied."""
    saved = {k: getattr(setg_tg, k) for k in changes}
    _name, start, goal, obstacles, bounds, optimum = world
    try:
        for k, v in changes.items():
            setattr(setg_tg, k, v)
        times = []
        for _ in range(max(1, repeats)):
            t0 = time.perf_counter()
            r = setg_tg.plan(start, goal, obstacles, bounds_m=bounds)
            times.append((time.perf_counter() - t0) * 1000.0)
    finally:
        for k, v in saved.items():
            setattr(setg_tg, k, v)
    return (r.length_m / optimum if r.ok else None), statistics.median(times)


def _summary(ratios: list[float], n: int, ms: list[float], rel: list[float]
             ) -> dict[str, Any]:
    return {"worlds": n, "found": len(ratios),
            "median": statistics.median(ratios) if ratios else math.nan,
            "p90": float(np.percentile(ratios, 90)) if ratios else math.nan,
            "max": max(ratios) if ratios else math.nan,
            "over_1_5": sum(1 for q in ratios if q > 1.5),
            "median_ms": statistics.median(ms) if ms else math.nan,
            "ms_over_all_off": statistics.median(rel) if rel else math.nan}


def _run(worlds: Sequence[World], changes: dict[str, object]) -> dict[str, Any]:
    ratios = [q for q, _ in (_plan_once(w, changes, 1) for w in worlds) if q is not None]
    return _summary(ratios, len(worlds), [], [])


def _run_all(worlds: Sequence[World], configs: Sequence[tuple[str, dict[str, object]]],
             repeats: int) -> list[tuple[str, dict[str, Any]]]:
    """Every configuration on every world, interleaved per world, so the times of the
    configurations are measured under the same load (ratios to "all off" per world)."""
    ratios: dict[str, list[float]] = {label: [] for label, _ in configs}
    ms: dict[str, list[float]] = {label: [] for label, _ in configs}
    for w in worlds:
        for label, changes in configs:
            q, t = _plan_once(w, changes, repeats)
            if q is not None:
                ratios[label].append(q)
            ms[label].append(t)
    base = ms[configs[-1][0]]
    return [(label, _summary(ratios[label], len(worlds), ms[label],
                             [a / b for a, b in zip(ms[label], base, strict=True) if b > 0]))
            for label, _ in configs]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ablation, print the table, write ``ablation.md`` and ``ablation.json``."""
    parser = argparse.ArgumentParser(prog="python -m bench.ablation",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=5, help="planner-benchmark seeds (5)")
    parser.add_argument("--out", type=Path, default=Path("out/ablation"))
    parser.add_argument("--obstacles", type=int, default=0,
                        help="only the planner-benchmark worlds of this many obstacles")
    parser.add_argument("--repeats", type=int, default=1,
                        help="timed calls per world and configuration, median kept (1)")
    parser.add_argument("--only", default="",
                        help="comma-separated decisions to switch off one at a time "
                             "(default: every one of DECISIONS)")
    args = parser.parse_args(argv)
    only = [k for k in args.only.split(",") if k] or list(DECISIONS)
    unknown = [k for k in only if k not in DECISIONS]
    if unknown:
        parser.error(f"--only: {', '.join(unknown)} is not one of {', '.join(DECISIONS)}")
    worlds = _worlds(args.seeds, args.obstacles)
    configs: list[tuple[str, dict[str, object]]] = [("all decisions on", {})]
    configs += [(f"without {k}", {k: DECISIONS[k]}) for k in only]
    configs.append(("all off (before issue 13)", dict(DECISIONS)))
    results = _run_all(worlds, configs, args.repeats)
    which = (f"planner benchmark, {args.obstacles} obstacles, seeds 0-{args.seeds - 1}"
             if args.obstacles else
             f"planner benchmark seeds 0-{args.seeds - 1}, C1-C26 seeds 0-2")
    lines = [f"SETG-TG alone on the tuning family ({len(worlds)} worlds: {which}; times: "
             f"median of {args.repeats} call(s), configurations interleaved per world)", "",
             "| configuration | found a route | median ratio | p90 | max | over 1.5 | "
             "median ms | ms / all-off ms |",
             "|---|---|---|---|---|---|---|---|"]
    for label, s in results:
        lines.append(f"| {label} | {s['found']}/{s['worlds']} "
                     f"({100 * s['found'] / max(s['worlds'], 1):.1f}%) | {s['median']:.4f} | "
                     f"{s['p90']:.3f} | {s['max']:.3f} | {s['over_1_5']} | "
                     f"{s['median_ms']:.2f} | {s['ms_over_all_off']:.2f} |")
    text = "\n".join(lines) + "\n"
    sys.stdout.write(text)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "ablation.md").write_text(text)
    (args.out / "ablation.json").write_text(json.dumps(
        {label: s for label, s in results}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
