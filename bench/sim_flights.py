"""Simulated-time flights, many seeds (issue 12 point 6): the companion's controller against
the simulated vehicle and a seeded faulty channel, no sockets (:mod:`tests.sim.flight`).

``python -m bench.sim_flights --flights 10000 --jobs 2 --out out/sim_flights``

Flight ``i`` draws its scenario from ``random.Random(i)`` (the same ``i``, the same flight):

* world: pop-up 45 %, completely unknown 45 %, goal enclosed by unknown obstacles 10 %
  (:mod:`tests.sim.worlds`; world seed ``i``);
* airframe: fixed wing (``fixed_wing_short_sensor.yaml``: 20 m/s, 200 m turns, R 1.5 km)
  or multirotor (``multirotor.yaml``: 10 m/s, R 300 m), half each; flavour PX4 or
  ArduPilot, half each;
* link: loss uniform 0-20 % each message, one-way latency ``base + U(0, jitter)`` with
  ``base`` 0-1.5 s and ``base + jitter`` <= 3 s (vehicle time), lost ACKs 0-20 % on top,
  10 % of uploads rejected in a quarter of the flights, at most 3 command attempts or
  position reports lost in a row (so the room condition of :mod:`tests.sim.room` is exact);
* speed-up: x1 in 80 % of the flights, x5 in 20 % (the companion's own timeouts are wall
  clock, so x5 makes them 5 times longer in vehicle time).

``--sensor range`` replaces the oracle sensor by a 72-sector range sensor swept at the true
position, whose returns the companion's :mod:`mission.range_map` turns into obstacles (the
controller is not told the world's unknown obstacles); ``--airframe multirotor`` (or
``fixed_wing``) flies that airframe only, the rest of each flight's draw unchanged.

Printed and written (``--out``: ``sim_flights.json`` with every flight, ``sim_flights.md``
with the summary): real-outline intrusions (count, depth), r_safe-margin intrusions, holds,
goal reached, detour ratio (flown / full-knowledge optimum), time spent resolving a conflict
(vehicle seconds: from the held mission crossing a sensed obstacle to a clear one held, or
a hold), upload outcomes, CPU per flight, and the wall time of the whole run.
"""

from __future__ import annotations

import argparse
import functools
import math
import random
import statistics
import time
import traceback
from collections import Counter
from pathlib import Path
from typing import Any

from bench.flight_pool import fly_all, write_summary
from sitl_stub.flavour import Flavour
from tests.sim.channel import LinkFaults
from tests.sim.flight import Airframe, Scenario, fly_scenario
from tests.sim.room import room
from tests.sim.worlds import WorldKind, scale_for

SENSE_PERIOD_S = 0.2
MAX_BURST = 3


def scenario(i: int, *, range_sensing: bool = False,
             airframe_only: Airframe | None = None) -> Scenario:
    """The scenario of flight ``i`` (module notes); ``range_sensing``: obstacles from a
    range sensor's sweeps (``--sensor range``); ``airframe_only``: that airframe for every
    flight (the rest of the draw unchanged)."""
    rng = random.Random(i)
    u = rng.random()
    kind = WorldKind.POPUP if u < 0.45 else WorldKind.UNKNOWN if u < 0.9 else WorldKind.ENCLOSED
    airframe = Airframe.FIXED_WING if rng.random() < 0.5 else Airframe.MULTIROTOR
    flavour = Flavour.PX4 if rng.random() < 0.5 else Flavour.ARDUPILOT
    base = rng.uniform(0.0, 1.5)
    faults = LinkFaults(loss=rng.uniform(0.0, 0.2), base_latency_s=base,
                        jitter_s=rng.uniform(0.0, 3.0 - base), ack_loss=rng.uniform(0.0, 0.2),
                        reject=0.1 if rng.random() < 0.25 else 0.0, max_burst=MAX_BURST)
    speedup = 5.0 if rng.random() < 0.2 else 1.0
    return Scenario(seed=i, kind=kind, airframe=airframe_only or airframe, flavour=flavour,
                    faults=faults, speedup=speedup, range_sensing=range_sensing)


def fly_one(i: int, *, range_sensing: bool = False,
            airframe_only: Airframe | None = None) -> dict[str, Any]:
    """Fly flight ``i``; a compact row (an exception is a row too, never dropped)."""
    from tests.sim.controller import companion_controller

    sc = scenario(i, range_sensing=range_sensing, airframe_only=airframe_only)
    vehicle = sc.vehicle()
    r = room(vehicle, sc.faults, r_safe_m=scale_for(vehicle).r_safe_m, speedup=sc.speedup,
             sense_period_s=SENSE_PERIOD_S)
    row: dict[str, Any] = {
        "i": i, "kind": sc.kind.value, "airframe": sc.airframe.value,
        "flavour": sc.flavour.value, "speedup": sc.speedup, "loss": round(sc.faults.loss, 4),
        "latency_max_s": round(sc.faults.max_latency_s, 3), "room_ok": r.ok,
        "room_needed_m": round(r.needed_m, 1),
    }
    t0 = time.process_time()
    try:
        out = fly_scenario(sc, companion_controller, sense_period_s=SENSE_PERIOD_S)
    except Exception:  # noqa: BLE001 - a crash is a result of the benchmark, with its trace
        row.update(error=traceback.format_exc(limit=6), cpu_s=time.process_time() - t0)
        return row
    row.update(
        reached=out.reached_goal, finish=None if out.finish is None else out.finish.value,
        finish_message=out.finish_message[:160],
        entered=out.entered, intrusion_m=round(out.clearance.intrusion_m, 2),
        margin_intrusion_m=round(out.clearance.margin_intrusion_m, 2),
        nearest=out.clearance.label, clearance_m=round(out.clearance.real_m, 2),
        detour=None if math.isnan(out.detour_ratio) else round(out.detour_ratio, 4),
        holds=out.holds, uploads=out.uploads, upload_failures=out.upload_failures,
        upload_unknown=out.upload_unknown, set_current=out.set_current_attempts,
        resolve_s=[round(x, 2) for x in out.resolve_s], hold_s=[round(x, 1) for x in out.hold_s],
        vehicle_time_s=round(out.vehicle_time_s, 1), cpu_s=round(out.cpu_s, 3),
        states=list(out.states[:30]), warnings=list(out.warnings[:5]))
    return row


def _q(xs: list[float], q: float) -> float:
    if not xs:
        return math.nan
    s = sorted(xs)
    return s[min(len(s) - 1, max(0, math.ceil(q * len(s)) - 1))]


def summarise(rows: list[dict[str, Any]], wall_s: float, jobs: int) -> dict[str, Any]:
    """The figures of a run."""
    ok = [r for r in rows if "error" not in r]
    reachable = [r for r in ok if r["kind"] != WorldKind.ENCLOSED.value]
    enclosed = [r for r in ok if r["kind"] == WorldKind.ENCLOSED.value]
    entered = [r for r in ok if r["entered"]]
    room_ok_entered = [r for r in entered if r["room_ok"]]
    margin = [r for r in ok if r["margin_intrusion_m"] > 0]
    resolve = [x for r in ok for x in r["resolve_s"]]
    detours = [r["detour"] for r in reachable if r["detour"] is not None]
    groups: dict[str, dict[str, Any]] = {}
    for key in sorted({(r["kind"], r["airframe"], r["flavour"]) for r in ok}):
        g = [r for r in ok if (r["kind"], r["airframe"], r["flavour"]) == key]
        d = [r["detour"] for r in g if r["detour"] is not None]
        groups["/".join(key)] = {
            "flights": len(g), "entered": sum(r["entered"] for r in g),
            "reached": sum(r["reached"] for r in g),
            "with_hold": sum(r["holds"] > 0 for r in g),
            "detour_median": round(statistics.median(d), 4) if d else None,
        }
    return {
        "flights": len(rows), "errors": len(rows) - len(ok),
        "error_flights": [r["i"] for r in rows if "error" in r][:50],
        "wall_s": round(wall_s, 1), "jobs": jobs,
        "cpu_s_median": round(statistics.median([r["cpu_s"] for r in rows]), 3) if rows else None,
        "cpu_s_p95": round(_q([r["cpu_s"] for r in rows], 0.95), 3),
        "room_ok_flights": sum(r["room_ok"] for r in ok),
        "entered": len(entered), "entered_with_room": len(room_ok_entered),
        "entered_flights": [r["i"] for r in entered][:100],
        "intrusion_m_median": round(statistics.median([r["intrusion_m"] for r in entered]), 1)
        if entered else 0.0,
        "intrusion_m_max": max((r["intrusion_m"] for r in entered), default=0.0),
        "margin_intruded": len(margin),
        "margin_intrusion_m_median": round(statistics.median(
            [r["margin_intrusion_m"] for r in margin]), 1) if margin else 0.0,
        "flights_with_hold": sum(r["holds"] > 0 for r in ok),
        "holds": sum(r["holds"] for r in ok),
        "reached": sum(r["reached"] for r in reachable), "reachable": len(reachable),
        "enclosed": len(enclosed), "enclosed_clear": sum(not r["entered"] for r in enclosed),
        "enclosed_claimed_goal": sum(r["finish"] == "goal_reached" for r in enclosed),
        "false_goal_claims": sum(r["finish"] == "goal_reached" and not r["reached"] for r in ok),
        "finish": dict(Counter(str(r["finish"]) for r in ok)),
        "detour_median": round(statistics.median(detours), 4) if detours else None,
        "detour_p95": round(_q(detours, 0.95), 4),
        "resolve_s_median": round(statistics.median(resolve), 2) if resolve else None,
        "resolve_s_p95": round(_q(resolve, 0.95), 2),
        "resolve_s_max": round(max(resolve), 2) if resolve else None,
        "conflicts": len(resolve),
        "uploads": sum(r["uploads"] for r in ok),
        "upload_failures": sum(r["upload_failures"] for r in ok),
        "upload_unknown": sum(r["upload_unknown"] for r in ok),
        "set_current_attempts": sum(r["set_current"] for r in ok),
        "groups": groups,
    }


def markdown(s: dict[str, Any], command: str) -> str:
    """The summary as markdown."""
    lines = [
        f"Command: `{command}`", "",
        f"{s['flights']} flights in {s['wall_s']} s wall with {s['jobs']} jobs "
        f"(CPU per flight median {s['cpu_s_median']} s, p95 {s['cpu_s_p95']} s); "
        f"{s['errors']} raised an exception.", "",
        "| figure | value |", "|---|---|",
        f"| real obstacle entered | {s['entered']} flights ({s['entered_with_room']} of them "
        f"with room, of {s['room_ok_flights']} flights with room); depth median "
        f"{s['intrusion_m_median']} m, max {s['intrusion_m_max']} m |",
        f"| r_safe margin entered | {s['margin_intruded']} flights, depth median "
        f"{s['margin_intrusion_m_median']} m |",
        f"| goal reached (pop-up + unknown) | {s['reached']} of {s['reachable']} |",
        f"| enclosed goal: held clear | {s['enclosed_clear']} of {s['enclosed']} "
        f"(goal claimed: {s['enclosed_claimed_goal']}) |",
        f"| goal claimed but not reached | {s['false_goal_claims']} |",
        f"| flights with a hold | {s['flights_with_hold']} ({s['holds']} holds) |",
        f"| detour ratio (flown / optimum) | median {s['detour_median']}, "
        f"p95 {s['detour_p95']} |",
        f"| resolving a conflict (vehicle s) | median {s['resolve_s_median']}, "
        f"p95 {s['resolve_s_p95']}, max {s['resolve_s_max']} ({s['conflicts']} conflicts) |",
        f"| uploads | {s['uploads']} ({s['upload_failures']} failed, "
        f"{s['upload_unknown']} outcome unknown); {s['set_current_attempts']} set-current "
        "attempts |",
        f"| finish reasons | {', '.join(f'{k}: {v}' for k, v in sorted(s['finish'].items()))} |",
        "", "| world / airframe / flavour | flights | entered | reached | with hold | "
        "detour median |", "|---|---|---|---|---|---|",
    ]
    for key, g in s["groups"].items():
        lines.append(f"| {key} | {g['flights']} | {g['entered']} | {g['reached']} | "
                     f"{g['with_hold']} | {g['detour_median']} |")
    return "\n".join(lines) + "\n"


def _write(out: Path, rows: list[dict[str, Any]], wall_s: float, jobs: int, requested: int,
           command: str) -> str:
    rows = sorted(rows, key=lambda r: r["i"])
    s = summarise(rows, wall_s, jobs)
    s["requested"] = requested
    return write_summary(out, "sim_flights", s, rows, markdown(s, command), requested)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--flights", type=int, default=10_000)
    ap.add_argument("--first", type=int, default=0, help="index of the first flight")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("out/sim_flights"))
    ap.add_argument("--write-every", type=int, default=50,
                    help="write the figures so far every this many flights")
    ap.add_argument("--sensor", choices=["simulated", "range"], default="simulated",
                    help="simulated (default): the oracle sensor; range: obstacles fitted to "
                         "a 72-sector range sensor's sweeps (mission.range_map)")
    ap.add_argument("--airframe", choices=["any", *(a.value for a in Airframe)],
                    default="any", help="fly only this airframe (default: half each)")
    args = ap.parse_args(argv)
    if args.flights < 1 or args.jobs < 1 or args.write_every < 1:
        ap.error("--flights, --jobs and --write-every must be >= 1")
    idx = range(args.first, args.first + args.flights)
    command = (f"python -m bench.sim_flights --flights {args.flights} --first {args.first} "
               f"--jobs {args.jobs} --sensor {args.sensor} --airframe {args.airframe}")
    run = functools.partial(fly_one, range_sensing=args.sensor == "range",
                            airframe_only=None if args.airframe == "any"
                            else Airframe(args.airframe))
    rows, wall_s = fly_all(run, idx, jobs=args.jobs, write_every=args.write_every,
                           snapshot=lambda rows, wall_s: _write(
                               args.out, rows, wall_s, args.jobs, args.flights, command))
    md = _write(args.out, rows, wall_s, args.jobs, args.flights, command)
    print(md)
    print(f"wrote {args.out / 'sim_flights.json'} and {args.out / 'sim_flights.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
