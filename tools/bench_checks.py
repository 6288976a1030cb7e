"""Time of smoothing, repair and every check (``mission.pipeline.check_route``) per world.

Usage::

    python tools/bench_checks.py [--repeats 3] [--out out/checks_time.json]
                                 [--compare OLD.json] [--against OLD_TREE]

For every world under ``configs/bench`` and ``configs/worlds`` and both planners (SETG-TG
and optimal, default profile, default spacing) the route is planned once and
``check_route`` timed ``--repeats`` times; the world's figure is the median. The JSON file
keeps every check's value too, so ``--compare`` (a file written by another tree, e.g. with
``PYTHONPATH`` pointing at it) prints the time ratio and says whether any reported figure
changed (relative 1e-9; the emitted sample count and the sum of the emitted
coordinates are compared too). ``--against OLD_TREE`` measures both in one run, for ratios that
a busy machine does not skew: a worker process with ``OLD_TREE`` first on ``PYTHONPATH``
times the same route, world by world and repeat by repeat, alternating with this one; the
JSON then has both trees' times.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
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


def _files() -> list[Path]:
    files = sorted((ROOT / "configs" / "bench").glob("*.yaml"))
    return files + sorted((ROOT / "configs" / "worlds").glob("*.yaml"))


class _Timer:
    """Plans a world once per planner and times ``check_route`` on it."""

    def __init__(self) -> None:
        self.plans: dict[str, Any] = {}

    def time_once(self, f: Path, kind: PlannerKind) -> dict[str, Any]:
        key = f"{f.stem}:{kind.value}"
        if key not in self.plans:
            world = world_from_mapping(yaml.safe_load(f.read_text(encoding="utf-8")))
            self.plans[key] = (world, plan_world(world, planner=kind))
        world, plan = self.plans[key]
        t0 = time.perf_counter()
        report = check_route(world, DEFAULT_VEHICLE, plan)
        ms = (time.perf_counter() - t0) * 1e3
        path = report.flyable.path if report.flyable is not None else None
        return {"n": len(world.obstacles), "ms": ms, "status": report.status.value,
                "checks": [[c.name, c.value, c.ok] for c in report.checks],
                "samples": len(path.points_m) if path is not None else 0,
                "points_sum_m": float(path.points_m.sum()) if path is not None else 0.0}


def _worker() -> int:
    """Answer ``FILE PLANNER`` lines on stdin with one JSON line each (``--worker``)."""
    timer = _Timer()
    for line in sys.stdin:
        f, kind = line.split()
        sys.stdout.write(json.dumps(timer.time_once(Path(f), PlannerKind(kind))) + "\n")
        sys.stdout.flush()
    return 0


def run(repeats: int, against: Path | None = None) -> dict[str, Any]:
    """Median check time (ms) and figures of every world and planner (and of the tree
    ``against``, timed alternately in a worker process)."""
    worker = None
    if against is not None:
        env = dict(os.environ, PYTHONPATH=str(against))
        worker = subprocess.Popen([sys.executable, __file__, "--worker"], env=env,
                                  stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    timer = _Timer()
    rows: dict[str, Any] = {}
    try:
        for f in _files():
            for kind in (PlannerKind.SETG_TG, PlannerKind.OPTIMAL):
                mine: list[dict[str, Any]] = []
                theirs: list[dict[str, Any]] = []
                for _ in range(repeats):
                    mine.append(timer.time_once(f, kind))
                    if worker is not None:
                        assert worker.stdin is not None and worker.stdout is not None
                        worker.stdin.write(f"{f} {kind.value}\n")
                        worker.stdin.flush()
                        theirs.append(json.loads(worker.stdout.readline()))
                row = dict(mine[-1], ms=statistics.median(r["ms"] for r in mine))
                if theirs:
                    row["old"] = dict(theirs[-1],
                                      ms=statistics.median(r["ms"] for r in theirs))
                rows[f"{f.stem}:{kind.value}"] = row
    finally:
        if worker is not None:
            assert worker.stdin is not None
            worker.stdin.close()
            worker.wait(timeout=60)
    return rows


def main(argv: list[str] | None = None) -> int:
    """Run, print a summary, write the JSON file, optionally compare with an older one."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "checks_time.json")
    parser.add_argument("--compare", type=Path, default=None, metavar="OLD.json")
    parser.add_argument("--against", type=Path, default=None, metavar="OLD_TREE")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        return _worker()
    rows = run(args.repeats, args.against)
    ms = [r["ms"] for r in rows.values()]
    big = [r["ms"] for r in rows.values() if r["n"] >= 100]
    sys.stdout.write(f"{len(rows)} routes: check time median {statistics.median(ms):.1f} ms, "
                     f"max {max(ms):.1f} ms; with >= 100 obstacles median "
                     f"{statistics.median(big):.1f} ms\n")
    if args.compare is not None or args.against is not None:
        if args.compare is not None:
            old = json.loads(args.compare.read_text(encoding="utf-8"))["rows"]
        else:
            old = {k: r["old"] for k, r in rows.items()}
            old_ms = [r["ms"] for r in old.values()]
            old_big = [r["ms"] for r in old.values() if r["n"] >= 100]
            sys.stdout.write(f"old tree: check time median {statistics.median(old_ms):.1f} ms, "
                             f"max {max(old_ms):.1f} ms; with >= 100 obstacles median "
                             f"{statistics.median(old_big):.1f} ms\n")
        ratios, changed = [], []
        for key, r in rows.items():
            o = old.get(key)
            if o is None:
                continue
            ratios.append(o["ms"] / r["ms"])
            same = (o["status"] == r["status"]
                    and o.get("samples") == r.get("samples")
                    and _same(o.get("points_sum_m"), r.get("points_sum_m"))) and all(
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
