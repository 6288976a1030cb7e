"""Benchmarks: the paper's Tables II-IV against the baselines, and the planner benchmark.

``python -m bench.tables`` (``make bench``) runs the planner benchmark of issue 2 by
default; ``companion bench`` runs the paper's suites. Suites:

* ``static`` (Table II, C1-C20) and ``maze`` (Table III, C21-C26): A*, PRM, RRT, VFH,
  SETG-TG alone (Algorithm 1 without the fallback: a stop counts as a failure), SETG-TG
  (with its fallback, what ``companion plan`` gives), SETG-TG + shortening and the optimal
  planner, plus OMPL's RRT* and BIT* with ``--ompl-budget-s`` when ``ompl`` imports.
* ``dynamic`` (C27-C32): DETG-TG, the SETG-TG sense-plan-fly loop, VFH, and RRTRW on the
  unknown worlds (:mod:`bench.dynamic`).
* ``planner`` (issue 2): seeded worlds of 10-150 obstacles (E1-E5 generators on 100 km and
  200 km maps): SETG-TG alone, SETG-TG alone + shortening, SETG-TG with fallback, SETG-TG +
  shortening and optimal; median and p95 time. ``--family`` (issue 13) picks the worlds:
  ``tuning`` (default) is that family (:mod:`bench.worlds`, seeds from 0), the one
  SETG-TG is tuned on; ``heldout`` is :mod:`bench.worldgen_heldout` (clusters, very
  elongated obstacles, corridors and traps at several scales, building footprints, metre-
  scale cities) with seeds from 1000, run only to report a finished change; ``both`` runs
  the two and reports them separately, each with issue 13's table of SETG-TG itself.

Worlds come from :mod:`bench.worlds` (seed ``s`` of each instance for ``s`` in
``range(--seeds)``); randomised planners use the same seed. Each planner call is timed in
the worker with :func:`time.perf_counter`, repeated up to ``--repeats`` times (while the
repeats stay under a second) and the median kept; for DETG-TG, the SETG-TG replan loop and
RRTRW the time is the planning time they report (sensing and flying excluded, see
:mod:`bench.dynamic`). Every route is verified against eq. (2) by the planner that returns
it; a failure or an unverified route counts as a failure. Lengths are reported as a
ratio to the reference optimum (:func:`mission.optimal.shortest_path`, arc-exact length);
where a verified route is shorter than that optimum by more than 0.1 % the reference is
that route instead and the instance is listed as an optimum anomaly.

Results go to ``--out``: ``rows.csv`` (one row per instance, seed and planner),
``summary.json``, ``tables.md`` (what is printed), and plots (``paths/<instance>.png``
for seed 0, ``ratio_bars_<suite>.png``, ``time_bars_<suite>.png``).
"""

from __future__ import annotations

import argparse
import csv
import importlib
import json
import logging
import math
import multiprocessing
import os
import signal
import statistics
import sys
import time
from collections import defaultdict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bench.paper_figures import comparison
from bench.table_text import fmt as _fmt
from bench.table_text import md_table as _md_table
from bench.table_text import median as _median
from bench.worlds import BenchInstance, InstanceSpec, generate, instances, to_yaml
from mission.result import PlannerKind, PlanResult
from mission.world import World

log = logging.getLogger(__name__)

__all__ = [
    "DYNAMIC_PLANNERS",
    "FAMILIES",
    "METHOD_TARGETS",
    "PLANNER_SUITE_PLANNERS",
    "STATIC_PLANNERS",
    "Task",
    "add_arguments",
    "main",
    "method_tables",
    "planner_specs",
    "run",
    "run_task",
    "write_worlds",
]

STATIC_PLANNERS = ("a*", "prm", "rrt", "vfh", "setg-tg alone", "setg-tg", "setg-tg+short",
                   "optimal")
OMPL_PLANNERS = ("rrt* (ompl)", "bit* (ompl)")
DYNAMIC_PLANNERS = ("rrtrw", "vfh", "setg-tg replan", "detg-tg")
PLANNER_SUITE_PLANNERS = ("setg-tg alone", "setg-tg alone+short", "setg-tg", "setg-tg+short",
                          "optimal")
#: World families of the planner suite (issue 13): tuned on the first, reported on both.
FAMILIES = ("tuning", "heldout", "both")
SUITES = ("static", "maze", "dynamic", "all", "planner")
_ANOMALY = 1e-3

Planner = Callable[[World, int], PlanResult]


# -- planners --------------------------------------------------------------------------------
def _planner(name: str, ompl_budget_s: float) -> Planner:
    """The callable behind a planner column (imports lazily, so workers stay light)."""
    from bench import dynamic as bd
    from bench.baselines import astar, ompl_ref, prm, rrt, vfh
    from mission import setg_tg
    from mission.planner import plan_route

    def args(w: World) -> tuple[tuple[float, float], tuple[float, float], Any]:
        return w.start_m, w.goal_m, w.inflated()

    table: dict[str, Planner] = {
        "a*": lambda w, s: astar.plan(*args(w), bounds_m=w.bounds_m),
        "prm": lambda w, s: prm.plan(*args(w), bounds_m=w.bounds_m,
                                     params=prm.PRMParams(seed=s)),
        "rrt": lambda w, s: rrt.plan(*args(w), bounds_m=w.bounds_m,
                                     params=rrt.RRTParams(seed=s)),
        "vfh": lambda w, s: vfh.plan(w.start_m, w.goal_m, w.inflated(include_unknown=True),
                                     bounds_m=w.bounds_m),
        "setg-tg alone": lambda w, s: setg_tg.plan(*args(w), bounds_m=w.bounds_m),
        "setg-tg alone+short": lambda w, s: _alone_short(w),
        "setg-tg": lambda w, s: plan_route(*args(w), bounds_m=w.bounds_m),
        "setg-tg+short": lambda w, s: plan_route(*args(w), bounds_m=w.bounds_m, shorten=True),
        "optimal": lambda w, s: plan_route(*args(w), bounds_m=w.bounds_m,
                                           planner=PlannerKind.OPTIMAL),
        "rrt* (ompl)": lambda w, s: ompl_ref.plan(*args(w), bounds_m=w.bounds_m,
                                                  params=ompl_ref.OMPLParams(
                                                      "rrtstar", ompl_budget_s, seed=s)),
        "bit* (ompl)": lambda w, s: ompl_ref.plan(*args(w), bounds_m=w.bounds_m,
                                                  params=ompl_ref.OMPLParams(
                                                      "bitstar", ompl_budget_s, seed=s)),
        "rrtrw": lambda w, s: bd.run_rrtrw(w, seed=s),
        "setg-tg replan": lambda w, s: bd.run_setg_replan(w),
        "detg-tg": lambda w, s: bd.run_detg_tg(w),
    }
    return table[name]


def _alone_short(world: World) -> PlanResult:
    """SETG-TG alone (no fallback), then the shortening pass."""
    from mission import setg_tg, shortening

    obstacles = world.inflated()
    res = setg_tg.plan(world.start_m, world.goal_m, obstacles, bounds_m=world.bounds_m)
    return shortening.shorten(res, obstacles, bounds_m=world.bounds_m) if res.ok else res


def planners_for(spec: InstanceSpec, ompl_budget_s: float) -> tuple[str, ...]:
    """The planner columns run on an instance."""
    if spec.suite in ("planner", "heldout"):
        return PLANNER_SUITE_PLANNERS
    if spec.suite in ("popup", "unknown"):
        return DYNAMIC_PLANNERS if spec.suite == "unknown" else DYNAMIC_PLANNERS[1:]
    extra = OMPL_PLANNERS if ompl_budget_s > 0 else ()
    return STATIC_PLANNERS + extra


def planner_specs() -> tuple[InstanceSpec, ...]:
    """Issue 2's planner-benchmark worlds: 10-150 obstacles, E1-E5, 100 km and 200 km.

    Dense generators (E3, E4, E5) at every count; the sparse ones (E1, E2) where they stay
    sparse (at most 20 obstacles per 100 km x 100 km).
    """
    out: list[InstanceSpec] = []
    for side in (100.0, 200.0):
        for n in (10, 20, 40, 80, 120, 150):
            envs = ["E1", "E2"] if n <= 20 * (side / 100.0) ** 2 else []
            for env in [*envs, "E3", "E4", "E5"]:
                out.append(InstanceSpec(f"P{len(out) + 1}", "planner", env, n, side))
    return tuple(out)


_HELDOUT_BASE = 1000  # bench.worldgen_heldout.HELDOUT_SEED_BASE (kept import-free)


def _heldout_specs() -> tuple[InstanceSpec, ...]:
    from bench.worldgen_heldout import heldout_specs

    return heldout_specs()


# -- one task: one world, every planner ------------------------------------------------------
@dataclass(frozen=True, slots=True)
class Task:
    """One instance and seed to run (picklable, for the worker processes)."""

    spec: InstanceSpec
    seed: int
    repeats: int = 3
    ompl_budget_s: float = 0.0
    keep_paths: bool = False


def _timed(fn: Callable[[], PlanResult], repeats: int) -> tuple[PlanResult, float]:
    t0 = time.perf_counter()
    res = fn()
    times = [time.perf_counter() - t0]
    while len(times) < repeats and sum(times) < 1.0:
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return res, statistics.median(times) * 1000.0


def _bind(fn: Planner, world: World, seed: int) -> Callable[[], PlanResult]:
    def call() -> PlanResult:
        return fn(world, seed)

    return call


def _reference(world: World) -> tuple[float, int, int]:
    """The arc-exact optimum over every obstacle (m) and its tangent graph's size."""
    from mission.optimal import shortest_path

    found = shortest_path(world.start_m, world.goal_m, world.inflated(include_unknown=True),
                          bounds_m=world.bounds_m)
    if found is None:
        return math.nan, 0, 0
    return found.arc_length_m, found.nodes, found.edges


def _generate(spec: InstanceSpec, seed: int) -> BenchInstance:
    """The world of ``spec``: the held-out family's generator for ``heldout`` specs."""
    if spec.suite == "heldout":
        from bench import worldgen_heldout

        return worldgen_heldout.generate(spec, seed)
    return generate(spec, seed)


def run_task(task: Task) -> tuple[list[dict[str, Any]], dict[str, Any] | None]:
    """Generate the world, run every planner, return the rows (and paths for plotting)."""
    inst = _generate(task.spec, task.seed)
    world = inst.world()
    optimum_m, graph_nodes, graph_edges = _reference(world)
    names = planners_for(task.spec, task.ompl_budget_s)
    results: dict[str, tuple[PlanResult, float]] = {}
    for name in names:
        fn = _planner(name, task.ompl_budget_s)
        reps = 1 if name in ("detg-tg", *OMPL_PLANNERS) else task.repeats
        res, ms = _timed(_bind(fn, world, task.seed), reps)
        if res.message.startswith("plan_ms_total="):
            ms = float(res.message.split("=", 1)[1].split(";", 1)[0])
        results[name] = (res, ms)
    lengths = [r.length_m for r, _ in results.values() if r.ok]
    reference = optimum_m
    anomaly = False
    if lengths and (not math.isfinite(optimum_m) or min(lengths) < optimum_m * (1 - _ANOMALY)):
        reference, anomaly = min(lengths), True
    rows = []
    for name, (res, ms) in results.items():
        fallback = res.ok and name.startswith("setg-tg") and res.planner.startswith("optimal")
        rows.append({
            "suite": task.spec.suite, "family": _family(task.spec),
            "instance": task.spec.name, "env": task.spec.env,
            "n_obstacles": len(world.obstacles) + len(world.unknown_obstacles),
            "n_requested": task.spec.n_obstacles,
            "side_km": task.spec.side_km, "seed": task.seed, "planner": name, "ok": res.ok,
            "length_km": res.length_m / 1000.0 if res.ok else math.nan,
            "ratio": res.length_m / reference if res.ok else math.nan,
            "time_ms": ms, "fallback": fallback, "iterations": res.iterations,
            "optimum_km": optimum_m / 1000.0, "optimum_graph_nodes": graph_nodes,
            "optimum_graph_edges": graph_edges, "reference_km": reference / 1000.0,
            "optimum_anomaly": anomaly, "produced_by": res.planner[:120],
            "message": res.message[:120],
        })
    paths = None
    if task.keep_paths:
        paths = {"instance": task.spec.name, "env": task.spec.env, "mapping": inst.mapping,
                 "paths": {n: (np.asarray(r.waypoints_m) / 1000.0).round(4).tolist()
                           for n, (r, _ms) in results.items() if r.ok}}
    return rows, paths


def _family(spec: InstanceSpec) -> str:
    return "heldout" if spec.suite == "heldout" else "tuning"


# -- running ---------------------------------------------------------------------------------
def _progress(total: int, enabled: bool) -> Any:
    if not enabled:
        return None
    try:
        tqdm = importlib.import_module("tqdm").tqdm
    except ImportError:
        return None
    return tqdm(total=total, unit="world", file=sys.stderr, dynamic_ncols=True)


def _ignore_sigint() -> None:
    """Pool worker initializer: Ctrl-C is the parent's to handle (it terminates us)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def run_tasks(tasks: Sequence[Task], *, jobs: int, progress: bool = True
              ) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Run tasks (in ``jobs`` processes when > 1); rows sorted, and the kept paths."""
    rows: list[dict[str, Any]] = []
    paths: list[dict[str, Any]] = []
    bar = _progress(len(tasks), progress)

    def take(out: tuple[list[dict[str, Any]], dict[str, Any] | None]) -> None:
        rows.extend(out[0])
        if out[1] is not None:
            paths.append(out[1])
        if bar is not None:
            bar.update(1)

    if jobs <= 1:
        for t in tasks:
            take(run_task(t))
    else:
        # multiprocessing.Pool, not ProcessPoolExecutor: on Ctrl-C the workers (which ignore
        # SIGINT, so only this process decides) are terminated at once; an executor's
        # shutdown would wait for every queued world to finish.
        pool = multiprocessing.Pool(jobs, initializer=_ignore_sigint)
        try:
            for out in pool.imap_unordered(run_task, tasks):
                take(out)
        except KeyboardInterrupt:
            pool.terminate()
            pool.join()
            if bar is not None:
                bar.close()
            log.warning("interrupted after %d of %d worlds; workers stopped, nothing written",
                        len({r["instance"] for r in rows}), len(tasks))
            raise
        pool.close()
        pool.join()
    if bar is not None:
        bar.close()
    order = {t.spec.name: i for i, t in enumerate(tasks)}
    rows.sort(key=lambda r: (order[r["instance"]], r["seed"]))
    paths.sort(key=lambda p: order[p["instance"]])
    return rows, paths


# -- summaries -------------------------------------------------------------------------------
def _p95(values: Iterable[float]) -> float:
    vals = [v for v in values if math.isfinite(v)]
    return float(np.percentile(vals, 95)) if vals else math.nan


def summarise(rows: Sequence[dict[str, Any]], keys: Sequence[str]) -> list[dict[str, Any]]:
    """Medians over seeds, grouped by ``keys`` + planner."""
    groups: dict[tuple[Any, ...], list[dict[str, Any]]] = defaultdict(list)
    for r in rows:
        groups[(*(r[k] for k in keys), r["planner"])].append(r)
    out = []
    for key, rs in groups.items():
        ok = [r for r in rs if r["ok"]]
        out.append({
            **dict(zip([*keys, "planner"], key, strict=True)), "runs": len(rs),
            "success": len(ok) / len(rs), "length_km": _median(r["length_km"] for r in ok),
            "ratio": _median(r["ratio"] for r in ok),
            "time_ms": _median(r["time_ms"] for r in rs),
            "time_p95_ms": _p95(r["time_ms"] for r in rs),
            "fallbacks": sum(1 for r in rs if r["fallback"]),
            "optimum_km": _median(r["optimum_km"] for r in rs),
        })
    return out


def paper_tables(rows: Sequence[dict[str, Any]], title: str) -> str:
    """Tables shaped like the paper's II-IV: per instance, medians over seeds."""
    summ = summarise(rows, ["instance"])
    planners = list(dict.fromkeys(r["planner"] for r in rows))
    by: dict[str, dict[str, dict[str, Any]]] = defaultdict(dict)
    for s in summ:
        by[s["instance"]][s["planner"]] = s
    meta: dict[str, dict[str, Any]] = {}
    for r in rows:
        m = meta.setdefault(r["instance"], {"env": r["env"], "n": set()})
        m["n"].add(r["n_obstacles"])
    insts = list(dict.fromkeys(r["instance"] for r in rows))
    seeds = len({r["seed"] for r in rows})
    parts = [f"### {title}: median over {seeds} seed(s)"]

    def table(label: str, field: str, digits: int, extra: bool = False) -> str:
        header = ["Instance", "Env", "Num_B", "optimum km", *planners]
        if extra:
            header.append("SETG-TG fallbacks")
        body = []
        for i in insts:
            m = meta[i]
            ns = sorted(m["n"])
            n_text = str(ns[0]) if len(ns) == 1 else f"{ns[0]}-{ns[-1]}"
            any_planner = next(iter(by[i].values()))
            cells = [i, m["env"], n_text, _fmt(any_planner["optimum_km"])]
            for p in planners:
                s = by[i].get(p)
                cells.append("-" if s is None else (f"{100 * s[field]:.0f}%"
                                                    if field == "success" else
                                                    _fmt(s[field], digits)))
            if extra:
                fb = by[i].get("setg-tg")
                cells.append("-" if fb is None else f"{fb['fallbacks']}/{fb['runs']}")
            body.append(cells)
        return f"\n**{label}**\n\n" + _md_table(header, body)

    parts.append(table("Path length (km)", "length_km", 2))
    parts.append(table("Length / reference optimum", "ratio", 3))
    parts.append(table("CPU time (ms, median of repeats)", "time_ms", 2))
    parts.append(table("Success rate (verified route)", "success", 0, extra=True))
    envs = list(dict.fromkeys(r["env"] for r in rows))
    if len(envs) > 1:
        env_look = {(s["env"], s["planner"]): s for s in summarise(rows, ["env"])}
        env_body = [[e, *(_fmt(env_look[(e, p)]["ratio"], 3) if (e, p) in env_look else "-"
                          for p in planners)] for e in envs]
        parts.append("\n**Median length ratio by environment (over instances and seeds)**\n\n"
                     + _md_table(["Env", *planners], env_body))
    overall = summarise(rows, ["suite"])
    body = [[s["planner"], f"{100 * s['success']:.0f}%", _fmt(s["ratio"], 3),
             _fmt(s["time_ms"], 2), _fmt(s["time_p95_ms"], 2), str(s["fallbacks"])]
            for s in overall]
    parts.append("\n**All instances**\n\n" + _md_table(
        ["planner", "success", "median ratio", "median ms", "p95 ms", "fallbacks"], body))
    beside = comparison(str(rows[0]["suite"]), rows) if rows else ""
    if beside:
        parts.append(beside)
    parts.extend(_fallback_notes(rows))
    parts.extend(_anomaly_notes(rows))
    return "\n".join(parts) + "\n"


def _anomaly_notes(rows: Sequence[dict[str, Any]]) -> list[str]:
    notes = []
    beaten = sorted({f"{r['instance']} s{r['seed']}" for r in rows if r["optimum_anomaly"]})
    if beaten:
        notes.append("\nOptimum anomalies (a verified route shorter than mission.optimal's "
                     f"arc-exact optimum by > 0.1 %, used as reference): {', '.join(beaten)}")
    long_poly = sorted({f"{r['instance']} s{r['seed']} ({r['ratio']:.3f})" for r in rows
                        if r["planner"] == "optimal" and r["ok"] and r["ratio"] > 1.01})
    if long_poly:
        notes.append("\nOptimal-planner polylines > 1 % longer than its own arc-exact "
                     f"optimum: {', '.join(long_poly)}")
    return notes


#: Issue 2's targets: (planner, obstacles, statistic, limit).
TIME_TARGETS = (("setg-tg", 80, 2.0), ("setg-tg", 150, 5.0), ("optimal", 150, 50.0))


def planner_tables(rows: Sequence[dict[str, Any]],
                   title: str = "Planner benchmark (issue 2)") -> str:
    """Issue 2's planner benchmark table, grouped by obstacle count, and the targets.

    ``obstacles`` is the count asked of the generator; ``placed`` the median count it
    placed (walls clipped at the map edge, or a full map, place fewer). ``ms w/o fallback``
    and ``ratio w/o fallback`` are medians over the runs where SETG-TG itself found the route.
    """
    summ = summarise(rows, ["n_bucket"])
    body = []
    for s in sorted(summ, key=lambda s: (s["n_bucket"], PLANNER_SUITE_PLANNERS.index(
            s["planner"]))):
        mine = [r for r in rows if r["n_bucket"] == s["n_bucket"]
                and r["planner"] == s["planner"]]
        placed = _median(float(r["n_obstacles"]) for r in mine)
        own = [r for r in mine if r["ok"] and not r["fallback"]]
        body.append([str(s["n_bucket"]), f"{placed:.0f}", s["planner"], str(s["runs"]),
                     f"{100 * s['success']:.0f}%", _fmt(s["time_ms"], 2),
                     _fmt(s["time_p95_ms"], 2), _fmt(_median(r["time_ms"] for r in own), 2),
                     _fmt(s["length_km"], 1), _fmt(s["ratio"], 4),
                     _fmt(_median(r["ratio"] for r in own), 4), str(s["fallbacks"])])
    by_env = []
    for s in sorted(summarise(rows, ["env"]), key=lambda s: (s["env"], s["planner"])):
        by_env.append([s["env"], s["planner"], str(s["runs"]), _fmt(s["time_ms"], 2),
                       _fmt(s["time_p95_ms"], 2), _fmt(s["ratio"], 4),
                       f"{s['fallbacks']}/{s['runs']}"])
    seeds = len({r["seed"] for r in rows})
    out = [f"### {title}: {seeds} seed(s) per world, medians",
           "", _md_table(["obstacles", "placed", "planner", "worlds", "success", "median ms",
                          "p95 ms", "ms w/o fallback", "median km", "median ratio",
                          "ratio w/o fallback", "fallbacks"], body), "",
           "**By environment**", "",
           _md_table(["env", "planner", "worlds", "median ms", "p95 ms", "median ratio",
                      "fallbacks"], by_env), "",
           "**Targets**", ""]
    lookup = {(s["n_bucket"], s["planner"]): s for s in summ}
    for planner, n, limit in TIME_TARGETS:
        cell = lookup.get((n, planner))
        if cell is not None:
            verdict = "met" if cell["time_ms"] <= limit else "MISSED"
            out.append(f"- median {planner} time at {n} obstacles: "
                       f"{cell['time_ms']:.2f} ms (target <= {limit:g} ms): {verdict}")
    allsum = {s["planner"]: s for s in summarise(rows, ["suite"])}
    for planner, limit in (("setg-tg", 1.05), ("setg-tg+short", 1.02)):
        cell = allsum.get(planner)
        if cell is not None:
            verdict = "met" if cell["ratio"] <= limit else "MISSED"
            out.append(f"- median ratio {planner}: {cell['ratio']:.4f} (target <= {limit:g}): "
                       f"{verdict}")
    cell = allsum.get("setg-tg")
    if cell is not None:
        raw_ok = sum(1 for r in rows if r["planner"] == "setg-tg" and r["ok"]
                     and not r["fallback"])
        out.append(f"- success with the fallback: {100 * cell['success']:.1f}% "
                   f"(target 100%); SETG-TG alone: {raw_ok}/{cell['runs']}, "
                   f"fallback {cell['fallbacks']}/{cell['runs']}")
    out.extend(_fallback_notes(rows))
    out.extend(_anomaly_notes(rows))
    return "\n".join(out) + "\n"


#: Issue 13's targets for SETG-TG itself (no fallback).
METHOD_TARGETS = {"success": 0.95, "raw_median": 1.05, "raw_max": 1.5, "short_median": 1.02}


def _ratio_stats(rows: Sequence[dict[str, Any]], planner: str) -> dict[str, float]:
    mine = [r for r in rows if r["planner"] == planner]
    ok = [r["ratio"] for r in mine if r["ok"] and math.isfinite(r["ratio"])]
    return {"runs": float(len(mine)), "ok": float(len(ok)),
            "median": _median(ok), "p90": float(np.percentile(ok, 90)) if ok else math.nan,
            "max": max(ok) if ok else math.nan,
            "ms": _median(r["time_ms"] for r in mine),
            "p95_ms": _p95(r["time_ms"] for r in mine)}


def method_tables(rows: Sequence[dict[str, Any]], title: str) -> str:
    """Issue 13's view of one world family: SETG-TG alone (Algorithm 1, no fallback), raw
    and shortened, next to SETG-TG with its fallback; by kind of world; the targets.

    Ratios of ``setg-tg alone`` are over the worlds where it found a route itself (its
    success column says how many); the fallback columns are over every world.
    """
    planners = [p for p in PLANNER_SUITE_PLANNERS if p != "optimal"]
    body = []
    for p in planners:
        s = _ratio_stats(rows, p)
        body.append([p, f"{s['ok']:.0f}/{s['runs']:.0f} ({100 * s['ok'] / max(s['runs'], 1):.1f}%)",
                     _fmt(s["median"], 4), _fmt(s["p90"], 3), _fmt(s["max"], 3),
                     _fmt(s["ms"], 2), _fmt(s["p95_ms"], 2)])
    kinds = []
    for env in sorted({r["env"] for r in rows}):
        part = [r for r in rows if r["env"] == env]
        a, sh = _ratio_stats(part, "setg-tg alone"), _ratio_stats(part, "setg-tg alone+short")
        kinds.append([env, f"{a['ok']:.0f}/{a['runs']:.0f}", _fmt(a["median"], 4),
                      _fmt(a["max"], 3), _fmt(sh["median"], 4), _fmt(sh["max"], 3),
                      _fmt(a["ms"], 2)])
    alone, short = _ratio_stats(rows, "setg-tg alone"), _ratio_stats(rows, "setg-tg alone+short")
    success = alone["ok"] / max(alone["runs"], 1.0)
    checks = [("SETG-TG alone succeeds", success, METHOD_TARGETS["success"], ">=", "%"),
              ("raw length / optimum, median", alone["median"], METHOD_TARGETS["raw_median"],
               "<=", ""),
              ("raw length / optimum, maximum", alone["max"], METHOD_TARGETS["raw_max"], "<=",
               ""),
              ("shortened length / optimum, median", short["median"],
               METHOD_TARGETS["short_median"], "<=", "")]
    lines = []
    for name, value, limit, op, unit in checks:
        met = value >= limit if op == ">=" else value <= limit
        shown = f"{100 * value:.1f}%" if unit else f"{value:.4f}"
        lim = f"{100 * limit:.0f}%" if unit else f"{limit:g}"
        lines.append(f"- {name}: {shown} (target {op} {lim}): {'met' if met else 'MISSED'}")
    stops: dict[str, int] = defaultdict(int)
    for r in rows:
        if r["planner"] == "setg-tg alone" and not r["ok"]:
            key = "".join("N" if c.isdigit() else c for c in str(r["message"]))
            while "NN" in key:
                key = key.replace("NN", "N")
            stops[key] += 1
    worst = sorted((r for r in rows if r["planner"] == "setg-tg alone" and r["ok"]),
                   key=lambda r: -r["ratio"])[:5]
    out = [f"### {title}: SETG-TG itself (issue 13)", "",
           _md_table(["planner", "found a route", "median ratio", "p90", "max", "median ms",
                      "p95 ms"], body), "", "**By kind of world (SETG-TG alone)**", "",
           _md_table(["env", "found", "raw median", "raw max", "shortened median",
                      "shortened max", "median ms"], kinds), "", "**Targets (issue 13)**", "",
           *lines]
    if stops:
        out.append("\nSETG-TG alone stops: " + ", ".join(
            f"{k!r}: {v}" for k, v in sorted(stops.items(), key=lambda kv: -kv[1])))
    if worst:
        out.append("\nLongest SETG-TG-alone routes: " + ", ".join(
            f"{r['instance']}-{r['env']} s{r['seed']} ({r['ratio']:.3f})" for r in worst))
    return "\n".join(out) + "\n"


def _fallback_notes(rows: Sequence[dict[str, Any]]) -> list[str]:
    """Why SETG-TG stopped, counted over the ``setg-tg`` runs that fell back."""
    reasons: dict[str, int] = defaultdict(int)
    for r in rows:
        if r["planner"] == "setg-tg" and r["fallback"]:
            text = str(r.get("produced_by", ""))
            text = text.split("fallback: ", 1)[-1].rstrip(")")
            key = "".join("N" if c.isdigit() else c for c in text)
            while "NN" in key:
                key = key.replace("NN", "N")
            reasons[key] += 1
    if not reasons:
        return []
    items = ", ".join(f"{k!r}: {v}" for k, v in sorted(reasons.items(), key=lambda kv: -kv[1]))
    return [f"\nSETG-TG fallback reasons: {items}"]


# -- files and plots -------------------------------------------------------------------------
def _write_rows(out: Path, rows: Sequence[dict[str, Any]]) -> None:
    if not rows:
        return
    with (out / "rows.csv").open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)


def _jsonable(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_jsonable(x) for x in v]
    return v


def plot_paths(out: Path, paths: Sequence[dict[str, Any]]) -> list[Path]:
    """One figure per instance: obstacles (known orange, unknown grey) and every path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse as EllipsePatch

    folder = out / "paths"
    folder.mkdir(parents=True, exist_ok=True)
    files = []
    for item in paths:
        m = item["mapping"]
        fig, ax = plt.subplots(figsize=(6.5, 6.5))
        for key, colour in (("obstacles", "#f2a900"), ("unknown_obstacles", "#9a9a9a")):
            for o in m.get(key, []):
                ax.add_patch(EllipsePatch(tuple(o["center"]), 2 * o["a"], 2 * o["b"],
                                          angle=o.get("theta_deg", 0.0), color=colour,
                                          alpha=0.55, lw=0))
        for name, pts in item["paths"].items():
            arr = np.asarray(pts)
            ax.plot(arr[:, 0], arr[:, 1], lw=1.3, label=name)
        ax.plot(*m["start"], "k*", ms=11)
        ax.plot(*m["goal"], "r*", ms=11)
        b = m["bounds"]
        ax.set_xlim(b[0], b[2])
        ax.set_ylim(b[1], b[3])
        ax.set_aspect("equal")
        ax.set_xlabel("x (km)")
        ax.set_ylabel("y (km)")
        ax.set_title(f"{item['instance']} ({item['env']}), seed 0")
        ax.legend(fontsize=7, loc="best")
        path = folder / f"{item['instance']}.png"
        fig.savefig(path, dpi=90, bbox_inches="tight")
        plt.close(fig)
        files.append(path)
    return files


def plot_bars(out: Path, rows: Sequence[dict[str, Any]]) -> list[Path]:
    """Grouped bars per suite, instance and planner: median length ratio, median time (log)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    for suite in dict.fromkeys(r["suite"] for r in rows):
        files.extend(_bars(out, [r for r in rows if r["suite"] == suite], suite, plt))
    return files


def _bars(out: Path, rows: Sequence[dict[str, Any]], suite: str, plt: Any) -> list[Path]:
    summ = summarise(rows, ["instance"])
    insts = list(dict.fromkeys(r["instance"] for r in rows))
    planners = list(dict.fromkeys(r["planner"] for r in rows))
    look = {(s["instance"], s["planner"]): s for s in summ}
    files = []
    for field, name, log in ((("ratio", f"ratio_bars_{suite}.png", False),
                              ("time_ms", f"time_bars_{suite}.png", True))):
        fig, ax = plt.subplots(figsize=(max(8.0, 0.6 * len(insts) * 1.5), 4.5))
        width = 0.8 / max(1, len(planners))
        x = np.arange(len(insts))
        failed_label = True
        for k, p in enumerate(planners):
            vals = [look[(i, p)][field] if (i, p) in look else math.nan for i in insts]
            xs = x + k * width - 0.4 + width / 2
            ax.bar(xs, vals, width, label=p)
            # a run that failed is marked, not left as a missing bar: a red cross at the
            # foot for "no route on any seed", the success rate over a bar that failed on
            # some seeds
            for j, i in enumerate(insts):
                summary = look.get((i, p))
                if summary is None:
                    continue
                if summary["success"] == 0.0:
                    ax.plot([xs[j]], [0.03], "x", color="red", ms=7, mew=2,
                            transform=ax.get_xaxis_transform(),
                            label="failed: no route on any seed" if failed_label else None)
                    failed_label = False
                elif summary["success"] < 1.0 and math.isfinite(vals[j]):
                    ax.annotate(f"{summary['success']:.0%}", (xs[j], vals[j]), ha="center",
                                va="bottom", fontsize=6, color="red")
        ax.set_xticks(x)
        ax.set_xticklabels(insts, rotation=90 if len(insts) > 20 else 0, fontsize=8)
        ax.set_ylabel("length / optimum (median)" if field == "ratio" else "CPU ms (median)")
        if log:
            ax.set_yscale("log")
        else:
            ax.set_ylim(0.95, None)
        ax.legend(fontsize=7, ncol=4)
        ax.set_title(f"{suite}: median over seeds")
        path = out / name
        fig.savefig(path, dpi=90, bbox_inches="tight")
        plt.close(fig)
        files.append(path)
    return files


def write_worlds(folder: Path, suite: str, seeds: int) -> list[Path]:
    """Write every generated world of ``suite`` (seeds ``0..seeds-1``) as a world file."""
    folder.mkdir(parents=True, exist_ok=True)
    specs = planner_specs() if suite == "planner" else instances(suite)
    files = []
    for spec in specs:
        for seed in range(seeds):
            inst: BenchInstance = generate(spec, seed)
            note = (f"{spec.name} ({spec.suite}, {spec.env}, {spec.side_km:g} km map), seed "
                    f"{seed}: generated by bench.worlds (python -m bench.tables "
                    f"--write-worlds); start/goal free and connected")
            path = folder / f"{inst.name}.yaml"
            path.write_text(to_yaml(inst.mapping, comment=note))
            files.append(path)
    return files


# -- command line ----------------------------------------------------------------------------
def add_arguments(parser: argparse.ArgumentParser, *, default_suite: str = "all") -> None:
    """The benchmark options (shared by ``companion bench`` and ``python -m bench.tables``)."""
    parser.add_argument("--suite", choices=SUITES, default=default_suite,
                        help=f"which benchmark (default {default_suite})")
    parser.add_argument("--seeds", type=int, default=None,
                        help="seeds per instance (default 3; planner suite 5)")
    parser.add_argument("--jobs", type=int, default=os.cpu_count() or 1,
                        help="worker processes (default: all cores)")
    parser.add_argument("--out", type=Path, default=Path("out/bench"),
                        help="output directory (default out/bench, git-ignored)")
    parser.add_argument("--repeats", type=int, default=3,
                        help="timed repeats per planner call, median kept (default 3)")
    parser.add_argument("--ompl-budget-s", type=float, default=0.0,
                        help="run OMPL RRT*/BIT* with this time budget (0: off)")
    parser.add_argument("--instances", default="",
                        help="comma-separated instance names to run (default: all)")
    parser.add_argument("--no-plots", action="store_true", help="skip the plots")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--family", choices=FAMILIES, default="tuning",
                        help="planner suite only: the tuning worlds (bench.worlds, "
                             "seeds from 0), the held-out ones (bench.worldgen_heldout, "
                             "seeds from 1000; for reporting only) or both (default tuning)")
    parser.add_argument("--write-worlds", type=Path, default=None, metavar="DIR",
                        help="only write the suite's world files to DIR (e.g. configs/bench)")


def run(args: argparse.Namespace) -> int:
    """Run the benchmark the parsed ``args`` describe; print the tables; write the files."""
    seeds = args.seeds if args.seeds is not None else (5 if args.suite == "planner" else 3)
    if args.write_worlds is not None:
        suites = [args.suite]
        files = [f for s in suites for f in write_worlds(args.write_worlds, s, seeds)]
        print(f"wrote {len(files)} world files to {args.write_worlds}")
        return 0
    family = getattr(args, "family", "tuning")
    if args.suite == "planner":
        specs = ((planner_specs() if family in ("tuning", "both") else ())
                 + (_heldout_specs() if family in ("heldout", "both") else ()))
    else:
        specs = instances(args.suite)
    wanted = {s.strip() for s in args.instances.split(",") if s.strip()}
    if wanted:
        specs = tuple(s for s in specs if s.name in wanted)
    if args.ompl_budget_s > 0:
        from bench.baselines import ompl_ref

        if not ompl_ref.available():
            print("ompl is not installed: running without RRT*/BIT* (pip install ompl)",
                  file=sys.stderr)
            args.ompl_budget_s = 0.0
    tasks = [Task(spec, seed + (_HELDOUT_BASE if spec.suite == "heldout" else 0), args.repeats,
                  args.ompl_budget_s, keep_paths=seed == 0 and args.suite != "planner")
             for spec in specs for seed in range(seeds)]
    started = time.perf_counter()
    rows, paths = run_tasks(tasks, jobs=args.jobs, progress=not args.no_progress)
    elapsed = time.perf_counter() - started
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    text: list[str] = []
    if args.suite == "planner":
        for r in rows:
            r["n_bucket"] = r["n_requested"]
        for fam, title in (("tuning", "Tuning family (bench.worlds, seeds from 0)"),
                           ("heldout", "Held-out family (bench.worldgen_heldout, seeds "
                                       f"from {_HELDOUT_BASE})")):
            part = [r for r in rows if r["family"] == fam]
            if part:
                text.append(planner_tables(part, f"Planner benchmark (issue 2), {title}"))
                text.append(method_tables(part, title))
    else:
        titles = {"static": "Table II: general environments (C1-C20)",
                  "maze": "Table III: simple maze-like environments (C21-C26)",
                  "popup": "Section V.C I: pop-up obstacles (C27-C29)",
                  "unknown": "Table IV: completely unknown environments (C30-C32)"}
        for suite, title in titles.items():
            part = [r for r in rows if r["suite"] == suite]
            if part:
                text.append(paper_tables(part, title))
    text.append(f"{len(tasks)} worlds x planners in {elapsed:.1f} s with --jobs {args.jobs} "
                f"(times are per-call medians measured in the workers; parallel jobs share "
                f"the machine's cores)\n")
    report = "\n".join(text)
    print(report)
    (out / "tables.md").write_text(report)
    _write_rows(out, rows)
    summary = {
        "suite": args.suite, "seeds": seeds, "jobs": args.jobs, "repeats": args.repeats,
        "ompl_budget_s": args.ompl_budget_s, "elapsed_s": elapsed,
        "instances": [asdict(s) for s in specs],
        "family": family if args.suite == "planner" else None,
        "summary": summarise(rows, ["suite", "instance"]) if args.suite != "planner"
        else summarise(rows, ["family", "n_bucket"]),
    }
    (out / "summary.json").write_text(json.dumps(_jsonable(summary), indent=1))
    if not args.no_plots:
        plot_paths(out, paths)
        plot_bars(out, rows)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m bench.tables``: the planner benchmark unless ``--suite`` says otherwise."""
    parser = argparse.ArgumentParser(prog="python -m bench.tables",
                                     description="APPATT planning benchmarks")
    add_arguments(parser, default_suite="planner")
    return run(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(main())
