"""MISSION_ACK latency on loopback (issue 12.4): in-flight uploads against the stub.

``python -m bench.ack_latency [--speedups 1,10,50] [--loads idle,hogs] [--runs 3]``

For every (load, speed-up) cell and run: a ``python -m sitl_stub`` process (default world,
PX4 flavour unless ``--flavour``) sends to a companion :class:`companion.link.Link`
(``udpin`` on a free 127.0.0.1 port) in this process; the companion asks for its usual
telemetry streams (``companion.telemetry.request_streams``, as ``companion fly`` does),
waits for the vehicle to be ready, uploads a mission, arms, starts it, and — while the
vehicle flies it and streams telemetry, with a task consuming every GLOBAL_POSITION_INT as
the fly loop does — uploads an in-flight-sized mission (``--waypoints`` legs: takeoff,
waypoints, loiter) ``--uploads`` times, ``--pause-s`` apart, through
:class:`companion.upload.MissionClient` (the product's code and timeouts). Per upload:

* **ACK latency** — from the first MISSION_ITEM_INT of the last item sent to the
  MISSION_ACK(ACCEPTED) received (what a lost or late ACK stretches);
* **upload time** — from MISSION_COUNT sent to that ACK (what a replan waits for);
* resends, and for the run: the companion's event-loop lag (a 5 ms sleep's overshoot),
  datagrams the kernel dropped at the companion's socket (``/proc/net/udp``), the stub's
  achieved speed-up and dropped wall time (its report).

``hogs`` runs two CPU-burning processes (``python3 -c 'while True: pass'``) beside the
stub and the companion, started before and killed after each run (always, also on error).

Each run is a worker process (this file with ``--worker``) whose ``PYTHONPATH`` and working
directory are one checkout: with ``--trees A,B`` the runs of the two checkouts alternate
within every cell (A, B, A, B, ... beside the same hogs), so a comparison is measured in
one run of the benchmark on the same machine load. Prints a table per checkout and the
ratios, and writes ``OUT.json`` and ``OUT.md`` (``--out``, default ``out/ack_latency``)::

    git worktree add /tmp/ack_before 63e32ee
    python -m bench.ack_latency --trees /tmp/ack_before,.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import math
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

import companion
from companion import messages as m
from companion import telemetry
from companion.commands import command_long
from companion.config import load_world
from companion.frames import frame_for_world
from companion.link import Link, LinkConfig, Subscription
from companion.mission_items import HomeLocation, build_mission, for_vehicle
from companion.upload import MissionClient
from mission.vehicle import DEFAULT_VEHICLE

#: The checkout whose stub and companion are measured (the one ``companion`` came from).
REPO = Path(companion.__file__).resolve().parents[1]
WORLD = REPO / "configs" / "worlds" / "default.yaml"
CMD_MISSION_START = 300
CMD_COMPONENT_ARM_DISARM = 400
HOG = "while True: pass"


def free_udp_port() -> int:
    """A UDP port nobody holds right now on 127.0.0.1."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def udp_drops(port: int) -> int:
    """Datagrams the kernel dropped at the socket bound to ``port`` (``/proc/net/udp``)."""
    with open("/proc/net/udp") as f:
        next(f)
        for line in f:
            cols = line.split()
            if int(cols[1].split(":")[1], 16) == port:
                return int(cols[12])
    return 0


def pct(values: list[float], q: float) -> float:
    """The ``q``-th percentile (nearest rank; NaN for no values)."""
    if not values:
        return math.nan
    s = sorted(values)
    return s[min(len(s) - 1, max(0, math.ceil(q / 100.0 * len(s)) - 1))]


@contextlib.contextmanager
def cpu_hogs(n: int) -> Iterator[list[subprocess.Popen[bytes]]]:
    """``n`` CPU-burning processes, killed on exit whatever happened."""
    procs: list[subprocess.Popen[bytes]] = []
    try:
        for _ in range(n):
            procs.append(subprocess.Popen(["python3", "-c", HOG]))
        yield procs
    finally:
        for p in procs:
            p.kill()
        for p in procs:
            p.wait(5)


@dataclass
class Run:
    """One stub process and its uploads."""

    load: str
    speedup: float
    run: int
    ack_ms: list[float] = field(default_factory=list)
    upload_ms: list[float] = field(default_factory=list)
    resends: int = 0
    failed: list[str] = field(default_factory=list)
    items: int = 0
    loop_lag_ms_p95: float = math.nan
    loop_lag_ms_max: float = math.nan
    socket_drops: int = 0
    queue_overflows: int = 0
    packets_received: int = 0
    achieved_speedup: float | None = None
    stub_dropped_wall_s: float | None = None
    load_average: float = math.nan


def mission_items(flavour: m.Flavour, waypoints: int) -> list[m.MissionItem]:
    """Takeoff, ``waypoints`` legs round a 3 km square east of the start, and a loiter."""
    world = load_world(WORLD)
    frame = frame_for_world(world)
    corners = [(6000.0, 3000.0), (9000.0, 3000.0), (9000.0, 6000.0), (6000.0, 6000.0)]
    route = [(400.0, 600.0)] + [corners[i % 4] for i in range(waypoints)]
    plan = build_mission(np.array(route), frame, DEFAULT_VEHICLE)
    lat, lon = frame.to_latlon(400.0, 600.0)
    return list(for_vehicle(plan, flavour, HomeLocation(lat, lon, 488.0)))


async def measure(args: argparse.Namespace, load: str, speedup: float, run: int) -> Run:
    """One run: stub up, in flight, ``args.uploads`` timed uploads, stub down."""
    result = Run(load, speedup, run)
    port = free_udp_port()
    with tempfile.TemporaryDirectory() as tmp:
        report = Path(tmp) / "stub.json"
        stub = subprocess.Popen(
            [sys.executable, "-m", "sitl_stub", "--world", str(WORLD), "--connect",
             f"udpout:127.0.0.1:{port}", "--flavour", args.flavour, "--speedup", str(speedup),
             "--report", str(report), "--report-period-s", "0.5", "--log-level", "ERROR"],
            cwd=str(REPO), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            env={**os.environ, "PYTHONPATH": str(REPO)})
        try:
            await asyncio.wait_for(_uploads(args, port, result), args.run_timeout_s)
        except TimeoutError:
            result.failed.append(f"run not finished within {args.run_timeout_s:.0f} s")
        finally:
            stub.send_signal(signal.SIGTERM)
            try:
                stub.wait(10)
            except subprocess.TimeoutExpired:
                stub.kill()
                stub.wait(5)
        with contextlib.suppress(FileNotFoundError, json.JSONDecodeError):
            data = json.loads(report.read_text())
            result.achieved_speedup = data.get("speedup", {}).get("achieved")
            pacing = data.get("pacing")
            result.stub_dropped_wall_s = pacing.get("dropped_wall_s") if pacing else None
    return result


async def _uploads(args: argparse.Namespace, port: int, result: Run) -> None:
    config = LinkConfig(url=f"udpin:127.0.0.1:{port}", tlog_path=None)
    async with await Link.open(config) as link:
        sent_last: dict[str, float] = {}
        plain_send = link.send

        def send(msg: m.Message) -> None:
            # the first send of the last item of the upload in progress
            if isinstance(msg, m.MissionItemInt) and msg.seq == result.items - 1:
                sent_last.setdefault("t", link.now_s())
            plain_send(msg)

        link.send = send  # type: ignore[method-assign]
        vehicle = await link.wait_vehicle(20.0)
        lags: list[float] = []

        async def lag_probe() -> None:
            while True:
                t = link.now_s()
                await asyncio.sleep(0.005)
                lags.append(max(0.0, link.now_s() - t - 0.005))

        async def consume_positions() -> None:
            async for _pos in telemetry.positions(link):
                pass

        tasks = [asyncio.create_task(lag_probe()), asyncio.create_task(consume_positions())]
        try:
            await telemetry.request_streams(link)
            await telemetry.wait_ready(link, timeout_s=60.0)
            client = MissionClient(link)
            items = mission_items(vehicle.flavour, args.waypoints)
            result.items = len(items)
            await client.upload(items)
            for cmd, params, what in ((CMD_COMPONENT_ARM_DISARM, (1.0,), "arm"),
                                      (CMD_MISSION_START, (0.0, 0.0), "MISSION_START")):
                ack = await command_long(link, cmd, *params, what=what)
                if ack.result != m.MavResult.ACCEPTED:
                    raise RuntimeError(f"{what} refused: {ack.result}")
            await asyncio.sleep(args.pause_s)
            drops0 = udp_drops(port)
            lags.clear()
            with link.subscribe(m.MissionAck, source=link.vehicle_source()) as acks:
                for _ in range(args.uploads):
                    await asyncio.sleep(args.pause_s)
                    await _drain(acks)  # late duplicates of the previous upload's ACK
                    sent_last.clear()
                    t0 = link.now_s()
                    try:
                        up = await client.upload(items)
                    except Exception as exc:  # noqa: BLE001 - every failure is a figure
                        result.failed.append(f"{type(exc).__name__}: {exc}")
                        continue
                    # the ACCEPTED that ended it is already queued: the first one after
                    # the last item went out
                    ack_t = next(p.time_s for p in await _drain(acks)
                                 if isinstance(p.message, m.MissionAck)
                                 and p.message.type == m.MissionResult.ACCEPTED
                                 and p.time_s >= sent_last.get("t", t0))
                    result.upload_ms.append(1000.0 * (ack_t - t0))
                    result.ack_ms.append(1000.0 * (ack_t - sent_last.get("t", ack_t)))
                    result.resends += up.resends
            result.socket_drops = udp_drops(port) - drops0
        finally:
            for task in tasks:
                task.cancel()
            for task in tasks:
                with contextlib.suppress(asyncio.CancelledError):
                    await task
        stats = link.stats()
        result.queue_overflows = stats.queue_overflows
        result.packets_received = stats.packets_received
        result.loop_lag_ms_p95 = 1000.0 * pct(lags, 95)
        result.loop_lag_ms_max = 1000.0 * max(lags, default=math.nan)


async def _drain(sub: Subscription) -> list[m.Packet]:
    """Every packet queued on ``sub`` now, without waiting."""
    out = []
    while True:
        try:
            out.append(await sub.get(0.0))
        except TimeoutError:
            return out


def summarise(runs: list[Run]) -> dict[str, Any]:
    """Pooled percentiles of one cell, and the median over its runs of each run's p50."""
    ack = [x for r in runs for x in r.ack_ms]
    upload = [x for r in runs for x in r.upload_ms]
    per_run = [pct(r.ack_ms, 50) for r in runs if r.ack_ms]
    speed = [r.achieved_speedup for r in runs if r.achieved_speedup is not None]
    return {
        "load": runs[0].load, "speedup": runs[0].speedup, "runs": len(runs),
        "uploads": len(ack), "failed": sum(len(r.failed) for r in runs),
        "items": runs[0].items,
        "ack_ms_p50": pct(ack, 50), "ack_ms_p95": pct(ack, 95),
        "ack_ms_max": max(ack, default=math.nan),
        "ack_ms_p50_run_median": statistics.median(per_run) if per_run else math.nan,
        "upload_ms_p50": pct(upload, 50), "upload_ms_p95": pct(upload, 95),
        "upload_ms_max": max(upload, default=math.nan),
        "resends": sum(r.resends for r in runs),
        "socket_drops": sum(r.socket_drops for r in runs),
        "loop_lag_ms_p95": statistics.median(r.loop_lag_ms_p95 for r in runs),
        "achieved_speedup": statistics.median(speed) if speed else math.nan,
        "load_average": statistics.median(r.load_average for r in runs),
        "errors": sorted({e for r in runs for e in r.failed}),
    }


def markdown(label: str, rows: list[dict[str, Any]]) -> str:
    """The table of ``rows`` as markdown."""
    head = (f"#### {label}\n\n"
            "| load | speed-up | uploads (failed) | MISSION_ACK p50 / p95 / max ms | "
            "upload p50 / p95 / max ms | resends | socket drops | loop lag p95 ms | "
            "achieved speed-up | load avg |\n|---|---|---|---|---|---|---|---|---|---|\n")
    lines = [
        f"| {r['load']} | {r['speedup']:g} | {r['uploads']} ({r['failed']}) | "
        f"{r['ack_ms_p50']:.1f} / {r['ack_ms_p95']:.1f} / {r['ack_ms_max']:.1f} | "
        f"{r['upload_ms_p50']:.1f} / {r['upload_ms_p95']:.1f} / {r['upload_ms_max']:.1f} | "
        f"{r['resends']} | {r['socket_drops']} | {r['loop_lag_ms_p95']:.1f} | "
        f"{r['achieved_speedup']:.1f} | {r['load_average']:.1f} |"
        for r in rows]
    return head + "\n".join(lines) + "\n"


def ratios(base: list[dict[str, Any]], new: list[dict[str, Any]], names: tuple[str, str]) -> str:
    """How many times shorter ``new``'s figures are than ``base``'s, per cell."""
    out = (f"#### ratio {names[0]} / {names[1]} (higher: {names[1]} faster)\n\n"
           "| load | speed-up | MISSION_ACK p50 | MISSION_ACK p95 | upload p50 | upload p95 |\n"
           "|---|---|---|---|---|---|\n")
    for a, b in zip(base, new, strict=True):
        cells = [a[k] / b[k] if b[k] > 0 else math.nan for k in
                 ("ack_ms_p50", "ack_ms_p95", "upload_ms_p50", "upload_ms_p95")]
        out += f"| {a['load']} | {a['speedup']:g} | " + " | ".join(f"{c:.1f}" for c in cells) \
            + " |\n"
    return out


def tree_name(tree: Path) -> str:
    """``dirname@commit`` of a checkout."""
    try:
        commit = subprocess.run(["git", "-C", str(tree), "rev-parse", "--short", "HEAD"],
                                capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = "?"
    return f"{tree.name}@{commit}"


def worker_run(args: argparse.Namespace, tree: Path, load: str, speedup: float,
               run: int) -> Run:
    """One run in a worker process using ``tree``'s stub and companion."""
    argv = [sys.executable, str(Path(__file__).resolve()), "--worker", "--speedups",
            f"{speedup:g}", "--loads", load, "--uploads", str(args.uploads), "--waypoints",
            str(args.waypoints), "--pause-s", str(args.pause_s), "--flavour", args.flavour,
            "--run-timeout-s", str(args.run_timeout_s), "--run-index", str(run)]
    proc = subprocess.Popen(argv, cwd=str(tree), env={**os.environ, "PYTHONPATH": str(tree)},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out, err = proc.communicate(timeout=args.run_timeout_s + 60)
    finally:
        if proc.poll() is None:  # interrupted: SIGTERM lets the worker stop its stub
            proc.terminate()
            try:
                proc.wait(15)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    lines = out.strip().splitlines()
    if proc.returncode != 0 or not lines:
        r = Run(load, speedup, run)
        r.failed.append(f"worker exited {proc.returncode}: {err.strip()[-300:]}")
        return r
    return Run(**json.loads(lines[-1]))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.ack_latency", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--speedups", type=lambda t: [float(x) for x in t.split(",")],
                   default=[1.0, 10.0, 50.0])
    p.add_argument("--loads", type=lambda t: t.split(","), default=["idle", "hogs"])
    p.add_argument("--runs", type=int, default=3, help="stub processes per cell (default 3)")
    p.add_argument("--uploads", type=int, default=10, help="timed uploads per run (default 10)")
    p.add_argument("--waypoints", type=int, default=6,
                   help="waypoints of the uploaded mission (default 6: 8 items on PX4)")
    p.add_argument("--pause-s", type=float, default=0.3, help="wall time between uploads")
    p.add_argument("--flavour", choices=["px4", "ardupilot"], default="px4")
    p.add_argument("--run-timeout-s", type=float, default=120.0)
    p.add_argument("--trees", type=lambda t: [Path(x).resolve() for x in t.split(",")],
                   default=[Path(__file__).resolve().parents[1]],
                   help="checkouts to measure, alternating (default: this one)")
    p.add_argument("--out", type=Path, default=Path("out") / "ack_latency")
    p.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    p.add_argument("--run-index", type=int, default=0, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if any(load not in ("idle", "hogs") for load in args.loads):
        p.error(f"--loads: expected idle and/or hogs, got {','.join(args.loads)}")
    # SIGTERM ends a run like Ctrl-C: stubs and hogs are stopped on the way out
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))
    if args.worker:
        r = asyncio.run(measure(args, args.loads[0], args.speedups[0], args.run_index))
        print(json.dumps(asdict(r)))
        return 0
    command = "python -m bench.ack_latency " + " ".join(argv if argv is not None else sys.argv[1:])
    names = [tree_name(t) for t in args.trees]
    print(f"measuring {', '.join(names)} ({args.flavour}); "
          f"{len(args.loads) * len(args.speedups)} cells x {args.runs} runs x "
          f"{args.uploads} uploads", flush=True)
    runs: dict[str, list[Run]] = {n: [] for n in names}
    rows: dict[str, list[dict[str, Any]]] = {n: [] for n in names}
    for load in args.loads:
        for speedup in args.speedups:
            cell: dict[str, list[Run]] = {n: [] for n in names}
            for i in range(args.runs):
                with cpu_hogs(2 if load == "hogs" else 0):
                    for tree, name in zip(args.trees, names, strict=True):
                        r = worker_run(args, tree, load, speedup, i)
                        r.load_average = os.getloadavg()[0]
                        cell[name].append(r)
                        print(f"  {name:24s} {load:4s} x{speedup:<4g} run {i}: ACK p50 "
                              f"{pct(r.ack_ms, 50):7.1f} ms p95 {pct(r.ack_ms, 95):7.1f} ms, "
                              f"upload p50 {pct(r.upload_ms, 50):7.1f} ms, {len(r.failed)} "
                              f"failed, {r.resends} resends, {r.socket_drops} socket drops, "
                              f"lag p95 {r.loop_lag_ms_p95:.1f} ms, achieved "
                              f"x{r.achieved_speedup}, load {r.load_average:.1f}", flush=True)
                        for e in r.failed[:3]:
                            print(f"      {e}")
            for name in names:
                runs[name].extend(cell[name])
                rows[name].append(summarise(cell[name]))
    text = f"`{command}` ({args.flavour}, {args.runs} runs x {args.uploads} uploads per cell)\n\n"
    text += "\n".join(markdown(name, rows[name]) for name in names)
    if len(names) == 2:
        text += "\n" + ratios(rows[names[0]], rows[names[1]], (names[0], names[1]))
    print()
    print(text)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.with_suffix(".json").write_text(json.dumps(
        {"command": command, "args": vars(args), "trees": names,
         "cells": rows, "runs": {n: [asdict(r) for r in runs[n]] for n in names}},
        indent=1, default=str))
    args.out.with_suffix(".md").write_text(text)
    print(f"written: {args.out.with_suffix('.json')}, {args.out.with_suffix('.md')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
