"""Time of smoothing, repair and every check (``mission.pipeline.check_route``) per world.

Usage::

    python tools/bench_checks.py [--repeats 3] [--out out/checks_time.json]
                                 [--compare OLD.json]

For every world under ``configs/bench`` and ``configs/worlds`` and both planners (SETG-TG
and optimal, default profile, default spacing) the route is planned once and
``check_route`` timed ``--repeats`` times; the world's figure is the median. The JSON file
keeps every check's value too, so ``--compare`` (a file written by another tree, e.g. with
``PYTHONPATH`` pointing at it) prints the time ratio and says whether any reported figure
changed (relative 1e-9).
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import yaml

from mission.pipeline import check_route
from mission.planner import plan_world
from mission.result import PlannerKind
from mission.vehicle import DEFAULT_VEHICLE
from mission.world import world_from_mapping

ROOT = Path(__file__).resolve().parents[1]


def _same(x: Any, y: Any) -> bool:
    if isinstance(x, float) and isinstance(y, float):
        if not (math.isfinite(x) and math.isfinite(y)):
            return x == y
        return abs(x - y) <= 1e-9 * (1.0 + abs(x))
    return bool(x == y)


def run(repeats: int) -> dict[str, Any]:
    """Median check time (ms) and figures of every world and planner."""
    rows: dict[str, Any] = {}
    files = sorted((ROOT / "configs" / "bench").glob("*.yaml"))
    files += sorted((ROOT / "configs" / "worlds").glob("*.yaml"))
    for f in files:
        world = world_from_mapping(yaml.safe_load(f.read_text(encoding="utf-8")))
        for kind in (PlannerKind.SETG_TG, PlannerKind.OPTIMAL):
            plan = plan_world(world, planner=kind)
            times = []
            for _ in range(repeats):
                t0 = time.perf_counter()
                report = check_route(world, DEFAULT_VEHICLE, plan)
                times.append((time.perf_counter() - t0) * 1e3)
            rows[f"{f.stem}:{kind.value}"] = {
                "n": len(world.obstacles), "ms": statistics.median(times),
                "status": report.status.value,
                "checks": [[c.name, c.value, c.ok] for c in report.checks]}
    return rows


def main(argv: list[str] | None = None) -> int:
    """Run, print a summary, write the JSON file, optionally compare with an older one."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "checks_time.json")
    parser.add_argument("--compare", type=Path, default=None, metavar="OLD.json")
    args = parser.parse_args(argv)
    rows = run(args.repeats)
    ms = [r["ms"] for r in rows.values()]
    big = [r["ms"] for r in rows.values() if r["n"] >= 100]
    sys.stdout.write(f"{len(rows)} routes: check time median {statistics.median(ms):.1f} ms, "
                     f"max {max(ms):.1f} ms; with >= 100 obstacles median "
                     f"{statistics.median(big):.1f} ms\n")
    if args.compare is not None:
        old = json.loads(args.compare.read_text(encoding="utf-8"))["rows"]
        ratios, changed = [], []
        for key, r in rows.items():
            o = old.get(key)
            if o is None:
                continue
            ratios.append(o["ms"] / r["ms"])
            same = o["status"] == r["status"] and all(
                a[0] == b[0] and a[2] == b[2] and _same(a[1], b[1])
                for a, b in zip(o["checks"], r["checks"], strict=True))
            if not same:
                changed.append(key)
        sys.stdout.write(f"speed-up old/new: median {statistics.median(ratios):.2f}x, "
                         f"min {min(ratios):.2f}x, max {max(ratios):.2f}x over {len(ratios)}; "
                         f"figures changed: {changed or 'none'}\n")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"repeats": args.repeats, "rows": rows}, indent=1),
                        encoding="utf-8")
    sys.stdout.write(f"written: {args.out}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
