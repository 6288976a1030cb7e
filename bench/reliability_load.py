"""Load benchmarks of the companion (issue 7): many vehicles at once, and one long flight.

``python -m bench.reliability_load multi --vehicles 1,2,4,8 [--speedup 10]``
    One companion process (one asyncio loop) flies N stub vehicles at once: N
    ``python -m sitl_stub`` processes with system ids 1..N on their own UDP ports, and N
    :class:`companion.replan.Flight` loops (the same code as ``companion fly``), each on
    its own :class:`companion.link.Link`. Every replan's planning time and the time until
    the vehicle's MISSION_ACK are collected; the table gives, per N, the goal/collision
    outcome (from the stubs' own reports) and the replan latency percentiles. "Holds N" =
    every vehicle reached the goal without entering an obstacle and the p95 replan latency
    — the companion's planning time from the triggering position to the new route, all N
    loops sharing one event loop and one core — stayed under 100 ms. The time on until
    the vehicle's MISSION_ACK (plan + upload) is reported next to it; it is dominated by
    the mission protocol's round trips to the stub, which load stretches too.

``python -m bench.reliability_load long [--world configs/bench/C31-E4-s0.yaml] [--speedup 200]``
    One long flight (hours of simulated time) with in-flight replanning; every few seconds
    the companion process's resident memory (``/proc/self/statm``), its Python heap
    (``tracemalloc``, with ``--tracemalloc``), the messages received and the mean time
    spent handling one received datagram (``Link._on_bytes``, decode + dispatch) are
    sampled. The table shows whether memory stays flat and handling time does not grow.

Both print a table and write JSON (``--out``, default ``out/reliability_<kind>.json``).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import math
import os
import signal
import subprocess
import sys
import time
import tracemalloc
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from companion.config import load_vehicle, load_world
from companion.frames import LocalFrame
from companion.link import Link, LinkConfig
from companion.replan import Flight, FlyOptions, Strategy
from companion.sensor import SimulatedSensor
from companion.upload_cmd import DEFAULT_ORIGIN

REPO = Path(__file__).resolve().parents[1]
DEFAULT_MULTI_WORLD = REPO / "configs" / "worlds" / "sitl_unknown_dense.yaml"
DEFAULT_LONG_WORLD = REPO / "configs" / "bench" / "C31-E4-s0.yaml"
SHORT_SENSOR = REPO / "configs" / "vehicles" / "fixed_wing_short_sensor.yaml"
FIXED_WING = REPO / "configs" / "vehicles" / "fixed_wing.yaml"


def free_udp_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Vehicle:
    sysid: int
    port: int
    report: Path
    proc: subprocess.Popen[bytes]
    result: dict[str, Any] = field(default_factory=dict)


def start_stub(tmp: Path, world: Path, vehicle: Path, sysid: int, speedup: float,
               flavour: str) -> Vehicle:
    port = free_udp_port()
    report = tmp / f"stub-{sysid}.json"
    proc = subprocess.Popen(
        [sys.executable, "-m", "sitl_stub", "--world", str(world), "--vehicle", str(vehicle),
         "--connect", f"udpout:127.0.0.1:{port}", "--sysid", str(sysid), "--flavour", flavour,
         "--speedup", str(speedup), "--report", str(report), "--report-period-s", "1",
         "--log-level", "ERROR"], cwd=str(REPO), stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL)
    return Vehicle(sysid, port, report, proc)


def stop_stub(v: Vehicle) -> dict[str, Any]:
    if v.proc.poll() is None:
        v.proc.send_signal(signal.SIGTERM)
        try:
            v.proc.wait(10)
        except subprocess.TimeoutExpired:
            v.proc.kill()
            v.proc.wait(5)
    try:
        data: dict[str, Any] = json.loads(v.report.read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        data = {}
    return data


async def fly_one(v: Vehicle, world_path: Path, vehicle_path: Path, timeout_s: float,
                  hook: Any = None) -> dict[str, Any]:
    world = load_world(world_path)
    profile = load_vehicle(vehicle_path)
    frame = LocalFrame.from_origin(world.origin or DEFAULT_ORIGIN)
    sensor = SimulatedSensor(world, profile.sensor_range_m)
    options = FlyOptions(strategy=Strategy.AUTO, ready_timeout_s=60.0, link_loss_s=3.0,
                         give_up_s=30.0, timeout_s=timeout_s, verify_replans=False)
    config = LinkConfig(url=f"udpin:127.0.0.1:{v.port}", system_id=v.sysid, tlog_path=None)
    t0 = time.perf_counter()
    async with await Link.open(config) as link:
        if hook is not None:
            hook(link)
        await link.wait_vehicle(20.0)
        flight = Flight(link, world, profile, sensor, frame, options, None)
        error = ""
        try:
            await flight.run()
        except Exception as exc:  # noqa: BLE001 - a benchmark records every failure
            error = f"{type(exc).__name__}: {exc}"
        report = flight.report
    return {"sysid": v.sysid, "reached_goal": report.reached_goal, "error": error,
            "track_points": len(report.track),
            "wall_s": time.perf_counter() - t0,
            "replans": [{"plan_ms": r.plan_ms, "ack_ms": r.ack_ms, "ok": r.ok}
                        for r in report.replans]}


def pct(values: list[float], q: float) -> float:
    if not values:
        return math.nan
    s = sorted(values)
    return s[min(len(s) - 1, round(q / 100.0 * (len(s) - 1)))]


# -- multi ---------------------------------------------------------------------------------
async def run_multi(n: int, args: argparse.Namespace, tmp: Path) -> dict[str, Any]:
    vehicles = [start_stub(tmp, args.world, args.vehicle, i + 1, args.speedup, args.flavour)
                for i in range(n)]
    try:
        flights = await asyncio.gather(*(fly_one(v, args.world, args.vehicle, args.timeout)
                                         for v in vehicles))
    finally:
        stubs = [stop_stub(v) for v in vehicles]
    reps = [r for f in flights for r in f["replans"] if r["ok"]]
    plan = [r["plan_ms"] for r in reps]
    total = [r["plan_ms"] + r["ack_ms"] for r in reps if math.isfinite(r["ack_ms"])]
    goals = sum(1 for s in stubs if s.get("goal", {}).get("reached"))
    entered = sum(1 for s in stubs if s.get("clearance", {}).get("entered_obstacle"))
    ok = goals == n and entered == 0 and pct(plan, 95) < 100.0
    return {"vehicles": n, "goals_reached": goals, "entered_obstacle": entered,
            "errors": [f["error"] for f in flights if f["error"]], "replans": len(reps),
            "failed_replans": sum(1 for f in flights for r in f["replans"] if not r["ok"]),
            "plan_ms_p50": pct(plan, 50), "plan_ms_p95": pct(plan, 95),
            "plan_ms_max": max(plan, default=math.nan),
            "replan_ms_p50": pct(total, 50), "replan_ms_p95": pct(total, 95),
            "replan_ms_max": max(total, default=math.nan),
            "achieved_speedup_min": min((s.get("speedup", {}).get("achieved") or math.nan
                                         for s in stubs), default=math.nan),
            "holds": ok}


def multi(args: argparse.Namespace) -> list[dict[str, Any]]:
    tmp = Path(args.out).with_suffix("")
    tmp.mkdir(parents=True, exist_ok=True)
    rows = []
    print(f"{'N':>3} {'goal':>5} {'hit':>4} {'replans':>7} {'fail':>4} {'plan p50/p95/max ms':>22} "
          f"{'plan+ACK p50/p95/max ms':>26} {'speedup':>7} holds")
    for n in args.vehicles:
        row = asyncio.run(run_multi(n, args, tmp))
        rows.append(row)
        print(f"{n:>3} {row['goals_reached']:>5} {row['entered_obstacle']:>4} "
              f"{row['replans']:>7} {row['failed_replans']:>4} "
              f"{row['plan_ms_p50']:>6.1f}/{row['plan_ms_p95']:>6.1f}/{row['plan_ms_max']:>7.1f} "
              f"{row['replan_ms_p50']:>7.1f}/{row['replan_ms_p95']:>7.1f}/"
              f"{row['replan_ms_max']:>8.1f} {row['achieved_speedup_min']:>7.1f} {row['holds']}",
              flush=True)
        for e in row["errors"]:
            print(f"    error: {e}")
    return rows


# -- long ----------------------------------------------------------------------------------
def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 2**20


async def run_long(args: argparse.Namespace, tmp: Path) -> dict[str, Any]:
    v = start_stub(tmp, args.world, args.vehicle, 1, args.speedup, args.flavour)
    samples: list[dict[str, float]] = []
    handling = {"n": 0, "s": 0.0}
    links: list[Link] = []

    def hook(link: Link) -> None:
        links.append(link)
        inner = link._on_bytes

        def timed(data: bytes) -> None:
            t = time.perf_counter()
            inner(data)
            handling["s"] += time.perf_counter() - t
            handling["n"] += 1

        link._on_bytes = timed  # type: ignore[method-assign]

    async def sampler() -> None:
        t0 = time.perf_counter()
        last_n, last_s = 0.0, 0.0
        while True:
            await asyncio.sleep(args.sample_s)
            cur = tracemalloc.get_traced_memory()[0] if args.tracemalloc else math.nan
            n, s = handling["n"], handling["s"]
            sim = math.nan
            with contextlib.suppress(FileNotFoundError, json.JSONDecodeError):
                sim = json.loads(v.report.read_text()).get("sim_time_s", math.nan)
            row = {"wall_s": time.perf_counter() - t0, "sim_h": sim / 3600.0,
                   "rss_mb": rss_mb(), "heap_mb": cur / 2**20, "datagrams": n,
                   "us_per_datagram": 1e6 * (s - last_s) / max(n - last_n, 1)}
            last_n, last_s = n, s
            samples.append(row)
            print(f"{row['wall_s']:7.0f} s wall  {row['sim_h']:5.2f} h sim  RSS "
                  f"{row['rss_mb']:6.1f} MB  heap {row['heap_mb']:6.2f} MB  {n:>8} datagrams  "
                  f"{row['us_per_datagram']:6.1f} us/datagram", flush=True)

    if args.tracemalloc:
        tracemalloc.start()
    task = asyncio.create_task(sampler())
    top: list[str] = []
    try:
        flight = await fly_one(v, args.world, args.vehicle, args.timeout, hook)
    finally:
        task.cancel()
        stub = stop_stub(v)
        if args.tracemalloc:
            snap = tracemalloc.take_snapshot()
            top = [str(st) for st in snap.statistics("lineno")[:8]]
            tracemalloc.stop()
    return {"flight": {k: flight[k] for k in ("reached_goal", "error", "wall_s",
                                              "track_points")}, "heap_top": top,
            "replans": len(flight["replans"]), "stub_sim_h": stub.get("sim_time_s", 0) / 3600,
            "stub_goal": stub.get("goal", {}).get("reached"),
            "stub_entered_obstacle": stub.get("clearance", {}).get("entered_obstacle"),
            "achieved_speedup": stub.get("speedup", {}).get("achieved"), "samples": samples}


def long(args: argparse.Namespace) -> dict[str, Any]:
    tmp = Path(args.out).with_suffix("")
    tmp.mkdir(parents=True, exist_ok=True)
    res = asyncio.run(run_long(args, tmp))
    s = res["samples"]
    if len(s) >= 4:
        q = len(s) // 4
        first, last = s[q:2 * q], s[-q:]

        def mean(rows: list[dict[str, float]], k: str) -> float:
            return sum(r[k] for r in rows) / len(rows)

        res["summary"] = {k: {"second_quarter": mean(first, k), "last_quarter": mean(last, k)}
                          for k in ("rss_mb", "heap_mb", "us_per_datagram")}
        for k, v in res["summary"].items():
            print(f"{k}: second quarter {v['second_quarter']:.2f}, last quarter "
                  f"{v['last_quarter']:.2f}")
    print(f"flight: goal {res['flight']['reached_goal']} (stub: {res['stub_goal']}, entered "
          f"obstacle {res['stub_entered_obstacle']}), {res['stub_sim_h']:.2f} h simulated in "
          f"{res['flight']['wall_s']:.0f} s wall (x{res['achieved_speedup']}), "
          f"{res['replans']} replans, {res['flight']['track_points']} track points kept "
          f"{res['flight']['error']}")
    for line in res["heap_top"]:
        print(f"  heap: {line}")
    return res


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.reliability_load", description=__doc__)
    sub = p.add_subparsers(dest="kind", required=True)
    pm = sub.add_parser("multi", help="N vehicles flown from one process")
    pm.add_argument("--vehicles", type=lambda t: [int(x) for x in t.split(",")],
                    default=[1, 2, 4, 8])
    pm.add_argument("--world", type=Path, default=DEFAULT_MULTI_WORLD)
    pm.add_argument("--vehicle", type=Path, default=SHORT_SENSOR)
    pm.add_argument("--speedup", type=float, default=10.0)
    pm.add_argument("--timeout", type=float, default=180.0)
    pl = sub.add_parser("long", help="one flight of hours of simulated time")
    pl.add_argument("--world", type=Path, default=DEFAULT_LONG_WORLD)
    pl.add_argument("--vehicle", type=Path, default=FIXED_WING)
    pl.add_argument("--speedup", type=float, default=200.0)
    pl.add_argument("--timeout", type=float, default=900.0)
    pl.add_argument("--sample-s", type=float, default=5.0)
    pl.add_argument("--tracemalloc", action="store_true",
                    help="also sample the Python heap (slows the companion down ~2x)")
    for q in (pm, pl):
        q.add_argument("--flavour", choices=["px4", "ardupilot"], default="px4")
        q.add_argument("--out", type=Path, default=None)
    args = p.parse_args(argv)
    if args.out is None:
        args.out = REPO / "out" / f"reliability_{args.kind}.json"
    result: Any = multi(args) if args.kind == "multi" else long(args)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"command": " ".join(sys.argv), "args": {
        k: str(v) for k, v in vars(args).items()}, "result": result}, indent=1, default=str))
    print(f"written: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
