"""Scaling of the optimal planner with the number of obstacles: time and peak memory.

Usage::

    python tools/bench_optimal_scaling.py [--sizes 100,300,1000,2000,3000] [--repeats 3]
                                          [--out out/optimal_scaling.json]

Worlds come from :func:`mission.worldgen.dense_mapping` (seed 1) on a 100 km map with the
same coverage as ``configs/worlds/dense.yaml`` (120 obstacles) at every size: the
semi-axes, ``r_safe`` and the start/goal clearance shrink as ``sqrt(120 / N)`` (the same
world, scaled, with more and smaller obstacles). Generating a world (its path certificate)
takes up to minutes at thousands of obstacles, so each is cached as
``out/scaling_worlds/N.yaml``.

For each N the planner runs ``--repeats`` times untraced (the median time is reported)
and once more under :mod:`tracemalloc` for the peak of the memory it allocates (numpy
reports its buffers to tracemalloc). The figures are printed as a table and written as JSON
with the optimum's length, so that two runs (before and after a change, e.g. with
``PYTHONPATH`` pointing at another tree) can be compared: ``--compare OLD.json`` prints
the ratio of the optima and of the times. ``--against OLD_TREE`` measures both trees in one
run, alternating repeat by repeat with a worker process that has ``OLD_TREE`` first on
``PYTHONPATH`` (ratios a busy machine does not skew). The growth exponent is the
least-squares slope of log(time) on log(N).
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
import tracemalloc
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mission import optimal
from mission.geometry import Ellipse, path_length_m
from mission.world import World, world_from_mapping
from mission.worldgen import dense_mapping

ROOT = Path(__file__).resolve().parents[1]


def _uncertified_mapping(n: int, f: float) -> dict[str, Any]:
    """The first attempt of :func:`dense_mapping` with these parameters, without its grid
    certificate (minutes at thousands of obstacles): the planner's verified route is the
    certificate (a world without one is reported as ``no path``)."""
    unit, size = 1000.0, 100_000.0
    start, goal = (size / 30.0, size / 30.0), (size - size / 30.0, size - size / 30.0)
    keep = (0.2 * f + f) * unit
    rng = np.random.default_rng([1, 0])
    obstacles: list[dict[str, Any]] = []
    while len(obstacles) < n:
        a = rng.uniform(2.0 * f, 7.0 * f) * unit
        b = a * rng.uniform(0.35, 1.0)
        cx, cy = rng.uniform(0.0, size, 2)
        e = Ellipse(float(cx), float(cy), float(a), float(b), float(rng.uniform(0.0, math.pi)))
        if any(e.inflated(keep).contains(*p) for p in (start, goal)):
            continue
        obstacles.append({"center": [e.cx_m / unit, e.cy_m / unit], "a": e.a_m / unit,
                          "b": e.b_m / unit, "theta_deg": math.degrees(e.theta_rad)})
    return {"name": f"scaling-{n}-uncertified", "units": "km", "bounds": [0, 0, 100, 100],
            "r_safe": 0.2 * f, "start": [start[0] / unit, start[1] / unit],
            "goal": [goal[0] / unit, goal[1] / unit], "obstacles": obstacles}


def scaling_world(n: int, cache: Path, *, certified: bool = True) -> World:
    """The benchmark world with ``n`` obstacles (generated once, then read from ``cache``)."""
    path = cache / (f"{n}.yaml" if certified else f"{n}-uncertified.yaml")
    if not path.exists():
        f = math.sqrt(120.0 / n)
        mapping = (dense_mapping(seed=1, n_obstacles=n, size_km=100.0, a_km=(2.0 * f, 7.0 * f),
                                 r_safe_km=0.2 * f, clear_km=f, name=f"scaling-{n}")
                   if certified else _uncertified_mapping(n, f))
        cache.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(mapping), encoding="utf-8")
    return world_from_mapping(yaml.safe_load(path.read_text(encoding="utf-8")))


def _plan(world: World) -> optimal.OptimalPath | None:
    return optimal.shortest_path(world.start_m, world.goal_m, world.inflated(),
                                 bounds_m=world.bounds_m)


def _time_ms(world: World) -> tuple[float, optimal.OptimalPath | None]:
    t0 = time.perf_counter()
    result = _plan(world)
    return (time.perf_counter() - t0) * 1e3, result


def _peak_mb(world: World) -> float:
    tracemalloc.start()
    _plan(world)
    _current, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 2**20


def _worker(cache: Path, *, certified: bool) -> int:
    """Answer ``time N`` / ``peak N`` lines on stdin with one JSON line each."""
    worlds: dict[int, World] = {}
    for line in sys.stdin:
        what, n_text = line.split()
        n = int(n_text)
        world = worlds.setdefault(n, scaling_world(n, cache, certified=certified))
        if what == "time":
            ms, result = _time_ms(world)
            out: dict[str, Any] = {"ms": ms, "optimum_m": None if result is None
                                   else result.arc_length_m}
        else:
            out = {"peak_mb": _peak_mb(world)}
        sys.stdout.write(json.dumps(out) + "\n")
        sys.stdout.flush()
    return 0


def measure_paired(world: World, repeats: int, worker: subprocess.Popen[str]
                   ) -> dict[str, Any]:
    """:func:`measure` for this tree and the worker's, alternating repeat by repeat."""
    assert worker.stdin is not None and worker.stdout is not None
    n = len(world.obstacles)

    def ask(what: str) -> dict[str, Any]:
        assert worker.stdin is not None and worker.stdout is not None
        worker.stdin.write(f"{what} {n}\n")
        worker.stdin.flush()
        answer: dict[str, Any] = json.loads(worker.stdout.readline())
        return answer

    mine, theirs = [], []
    result = None
    old_opt = None
    for _ in range(repeats):
        ms, result = _time_ms(world)
        mine.append(ms)
        answer = ask("time")
        theirs.append(answer["ms"])
        old_opt = answer["optimum_m"]
    row = {"n": n, "ms_median": statistics.median(mine), "ms_all": mine,
           "peak_mb": _peak_mb(world), "ok": result is not None,
           "optimum_m": result.arc_length_m if result is not None else None,
           "length_m": path_length_m(result.polyline_m) if result is not None else None}
    row["old"] = {"n": n, "ms_median": statistics.median(theirs), "ms_all": theirs,
                  "peak_mb": ask("peak")["peak_mb"], "ok": old_opt is not None,
                  "optimum_m": old_opt}
    return row


def measure(world: World, repeats: int) -> dict[str, Any]:
    """Median time (ms) over ``repeats`` runs, peak traced memory (MB) of one more run."""
    times: list[float] = []
    result = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = _plan(world)
        times.append((time.perf_counter() - t0) * 1e3)
    tracemalloc.start()
    _plan(world)
    _current, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {"n": len(world.obstacles), "ms_median": statistics.median(times), "ms_all": times,
            "peak_mb": peak / 2**20, "ok": result is not None,
            "optimum_m": result.arc_length_m if result is not None else None,
            "length_m": path_length_m(result.polyline_m) if result is not None else None}


def exponent(rows: list[dict[str, Any]]) -> float:
    """Least-squares slope of log(time) against log(N)."""
    if len(rows) < 2:
        return math.nan
    x = np.log([r["n"] for r in rows])
    y = np.log([r["ms_median"] for r in rows])
    return float(np.polyfit(x, y, 1)[0])


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark; print the table and write the JSON file."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", default="100,300,1000,2000,3000")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=ROOT / "out" / "optimal_scaling.json")
    parser.add_argument("--cache", type=Path, default=ROOT / "out" / "scaling_worlds")
    parser.add_argument("--compare", type=Path, default=None, metavar="OLD.json")
    parser.add_argument("--against", type=Path, default=None, metavar="OLD_TREE")
    parser.add_argument("--uncertified", action="store_true",
                        help="skip the worlds' grid certificate (for thousands of obstacles)")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        return _worker(args.cache, certified=not args.uncertified)
    sizes = [int(s) for s in args.sizes.split(",")]
    rows = []
    worker = None
    if args.against is not None:
        env = dict(os.environ, PYTHONPATH=str(args.against))
        # (the worker must plan on the same worlds: certified or not)
        flags = ["--uncertified"] if args.uncertified else []
        worker = subprocess.Popen([sys.executable, __file__, "--worker", "--cache",
                                   str(args.cache), *flags], env=env, stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, text=True)
    sys.stdout.write(f"{'N':>6} {'median ms':>11} {'peak MB':>9} {'optimum km':>12}\n")
    for n in sizes:
        world = scaling_world(n, args.cache, certified=not args.uncertified)
        row = (measure(world, args.repeats) if worker is None
               else measure_paired(world, args.repeats, worker))
        rows.append(row)
        opt = f"{row['optimum_m'] / 1e3:12.6f}" if row["ok"] else f"{'no path':>12}"
        sys.stdout.write(f"{n:6d} {row['ms_median']:11.1f} {row['peak_mb']:9.1f} {opt}\n")
        sys.stdout.flush()
        if "old" in row:
            o = row["old"]
            sys.stdout.write(f"{'(old)':>6} {o['ms_median']:11.1f} {o['peak_mb']:9.1f}\n")
            sys.stdout.flush()
    if worker is not None:
        assert worker.stdin is not None
        worker.stdin.close()
        worker.wait(timeout=60)
    slope = exponent(rows)
    sys.stdout.write(f"growth exponent (time ~ N^k): k = {slope:.2f}\n")
    doc: dict[str, Any] = {"sizes": sizes, "repeats": args.repeats, "rows": rows,
                           "exponent": slope}
    if worker is not None:
        doc["old_exponent"] = exponent([r["old"] for r in rows])
        sys.stdout.write(f"old tree: k = {doc['old_exponent']:.2f}\n")
    if args.compare is not None or worker is not None:
        old = ({r["n"]: r for r in json.loads(args.compare.read_text(encoding="utf-8"))["rows"]}
               if args.compare is not None else {r["n"]: r["old"] for r in rows})
        sys.stdout.write(f"{'N':>6} {'optimum new/old':>16} {'time old/new':>13} "
                         f"{'memory old/new':>15}\n")
        for r in rows:
            o = old.get(r["n"])
            if o is None or not (o["ok"] and r["ok"]):
                continue
            ratio = r["optimum_m"] / o["optimum_m"]
            speed = o["ms_median"] / r["ms_median"]
            mem = o["peak_mb"] / r["peak_mb"]
            r["optimum_ratio_to_old"] = ratio
            sys.stdout.write(f"{r['n']:6d} {ratio:16.7f} {speed:13.1f} {mem:15.1f}\n")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(doc, indent=1), encoding="utf-8")
    sys.stdout.write(f"written: {args.out}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
