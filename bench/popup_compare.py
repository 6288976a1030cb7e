"""Pop-up replanning compared (issue 14.1): DETG-TG variants and VFH, flown length / optimum.

``python -m bench.popup_compare --family tuning --seeds 20`` flies the tuning family's pop-up
worlds (C27-C29 of :mod:`bench.worlds`, seeds from 0, the default vehicle);
``--family heldout`` flies :mod:`bench.worldgen_heldout_popup` (seeds from 1000, its own
sensor range per world), which is run only to report a finished change. Planners:

* ``paper``: DETG-TG as the paper has it (sub-path from the point before the conflict to
  the first free waypoint after it, SETG-TG with the complete planner only when it stops);
* ``ours``: :func:`mission.detg_tg.replan`'s defaults, the rejoin choice and
  :data:`mission.detg_tg.DEFAULT_DETOUR_LIMIT` (``companion fly`` does not use them yet:
  :data:`mission.detg_tg.FLIGHT_REJOIN_CHOICE`);
* ``vfh``: the VFH baseline with the same sensor range.

Every flown track is verified against every obstacle (known and pop-up) by the simulation
(:mod:`bench.detg_sim`) or the baseline; a failure counts as such. Per planner it prints
the median, 90th percentile and maximum of flown length over the full-knowledge optimum,
the failures, the replan time (median, p95, max, ms), and per world the ratios; the same
goes to ``--out`` (JSON).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

from bench.detg_sim import simulate_popup
from bench.dynamic import DynamicParams, run_vfh
from bench.worlds import DYNAMIC_INSTANCES, generate
from mission import optimal
from mission.vehicle import DEFAULT_VEHICLE, VehicleProfile
from mission.world import World

PLANNERS = ("paper", "ours", "vfh")


def _worlds(family: str, seeds: int) -> list[tuple[World, VehicleProfile]]:
    if family == "tuning":
        return [(generate(spec, s).world(), DEFAULT_VEHICLE)
                for spec in DYNAMIC_INSTANCES if spec.suite == "popup" for s in range(seeds)]
    from bench.worldgen_heldout import HELDOUT_SEED_BASE
    from bench.worldgen_heldout_popup import generate as generate_popup
    from bench.worldgen_heldout_popup import popup_specs

    out = []
    for spec in popup_specs():
        for s in range(HELDOUT_SEED_BASE, HELDOUT_SEED_BASE + seeds):
            h = generate_popup(spec, s)
            out.append((h.world(), replace(DEFAULT_VEHICLE, sensor_range_m=h.sensor_range_m)))
    return out


def _fly(world: World, vehicle: VehicleProfile, planner: str) -> tuple[float, list[float]]:
    """(flown length / optimum or nan on failure, replan times in ms)."""
    if planner == "vfh":
        res = run_vfh(world, DynamicParams(sensor_range_m=vehicle.sensor_range_m))
        best = optimal.plan(world.start_m, world.goal_m, world.inflated(include_unknown=True),
                            bounds_m=world.bounds_m)  # the reference simulate_popup uses
        return (res.length_m / best.length_m if res.ok and best.ok else math.nan), []
    kw = {"rejoin_choice": False, "detour_limit": None} if planner == "paper" else {}
    sim = simulate_popup(world, vehicle, **kw)  # type: ignore[arg-type]
    return (sim.ratio if sim.ok else math.nan), [e.plan_ms for e in sim.replans]


def _summary(ratios: Sequence[float], ms: Sequence[float]) -> dict[str, float]:
    ok = [r for r in ratios if math.isfinite(r)]

    def pct(q: float) -> float:
        return float(np.percentile(ms, q)) if ms else math.nan

    return {"worlds": len(ratios), "failures": len(ratios) - len(ok),
            "median_ratio": statistics.median(ok) if ok else math.nan,
            "p90_ratio": float(np.percentile(ok, 90)) if ok else math.nan,
            "max_ratio": max(ok, default=math.nan),
            "replan_ms_median": statistics.median(ms) if ms else math.nan,
            "replan_ms_p95": pct(95), "replan_ms_max": max(ms, default=math.nan)}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.popup_compare", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--family", choices=("tuning", "heldout"), default="tuning")
    parser.add_argument("--seeds", type=int, default=6, help="seeds per instance (default 6)")
    parser.add_argument("--out", type=Path, default=None, help="JSON file for the figures")
    parser.add_argument("--planners", nargs="+", choices=PLANNERS, default=list(PLANNERS))
    args = parser.parse_args(argv)
    worlds = _worlds(args.family, args.seeds)
    per_world: dict[str, dict[str, float]] = {w.name: {} for w, _ in worlds}
    summary: dict[str, dict[str, float]] = {}
    for planner in args.planners:
        ratios: list[float] = []
        times: list[float] = []
        for world, vehicle in worlds:
            ratio, ms = _fly(world, vehicle, planner)
            ratios.append(ratio)
            times.extend(ms)
            per_world[world.name][planner] = ratio
        summary[planner] = _summary(ratios, times)
        s = summary[planner]
        print(f"{planner:6s} worlds {s['worlds']:.0f} failures {s['failures']:.0f} ratio median "
              f"{s['median_ratio']:.3f} p90 {s['p90_ratio']:.3f} max {s['max_ratio']:.3f}; "
              f"replan ms median {s['replan_ms_median']:.1f} p95 {s['replan_ms_p95']:.1f} "
              f"max {s['replan_ms_max']:.1f}", flush=True)
    if {"ours", "vfh"} <= set(args.planners):
        worse = [n for n, r in per_world.items()
                 if math.isfinite(r["vfh"]) and not r["ours"] <= r["vfh"]]
        print(f"ours longer than VFH (or failed where VFH did not) on {len(worse)} of "
              f"{len(per_world)} worlds: {', '.join(worse) or '-'}")
    if args.out is not None:
        args.out.write_text(json.dumps({"family": args.family, "seeds": args.seeds,
                                        "summary": summary, "worlds": per_world}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
