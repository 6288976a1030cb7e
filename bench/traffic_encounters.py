"""Seeded ADS-B traffic encounters in simulated time (issue 16.5): does the companion keep
its separation from the traffic, and what does stepping aside cost?

``python -m bench.traffic_encounters --first 0 --flights 200 --jobs 2 --out out/traffic``
(``--family manoeuvre`` for turning encounters, ``--family heldout`` for the held-out
generator)

Flight ``i`` draws its scenario from ``random.Random(i)`` (encounter family),
``random.Random(2_000_003 (i + 1) + 7)`` (manoeuvre) or ``random.Random(1_000_003 (i + 1))``
(held-out): same ``i`` and family, same flight. It is flown by :mod:`tests.sim.flight` with
the traffic of :mod:`tests.sim.traffic`:

* airframe fixed wing or multirotor, flavour PX4 or ArduPilot, half each; world: pop-up
  world ``i`` of the airframe's scale (:mod:`tests.sim.worlds`) with its unknown obstacles
  dropped, and in half the flights its 2-6 known obstacles dropped too (open);
* a mild link: loss 0-8 %, one-way latency ``base + U(0, jitter)`` with ``base`` 0-0.5 s
  and ``base + jitter`` <= 1 s, lost ACKs 0-8 %, no rejected uploads, at most 3 losses in a
  row, no speed-up;
* **encounter family** (default): 1-5 aircraft, each crossing (60-120 deg either side),
  head-on (170-190 deg) or overtaking (our course, 1.5-4 x our speed but at least 30 m/s),
  a third each; each passes through the point a fraction 0.25-0.75 of the way along the
  first route (:func:`tests.sim.traffic.initial_route`) at the moment the vehicle, at
  cruise speed from the launch, would be there; crossing and head-on at 30-90 m/s; within
  +-30 m of our altitude; heard from ``HEARD_M`` (10 km) of flight before that point (an
  ADS-B receiver's range; timed "60-120 s before" instead, an aircraft could first be heard
  a few hundred metres from a vehicle its holds had delayed); 20 % of them fall silent
  early, between 20 s before and 20 s after that moment (stale);
* **manoeuvre family** (``--family manoeuvre``; a tuning family like the encounter one):
  the encounter family's aircraft (1-5; the same geometries, speeds, meeting points and
  times, altitudes, range and stale share), the geometry being the one at the meeting
  point, but 75 % of them fly a turn there: a standard-rate-like 1.5-3.5 deg/s, either
  way, of 30-180 deg in all, begun 5-50 s before the meeting moment (so the aircraft meets
  the route mid-turn or just out of it, straight before and after the turn); the other
  25 % never turn;
* **held-out family** (``--family heldout``; not tuned on): 1-8 aircraft turning at 1-3
  deg/s (either way) through a point 0.1-0.9 of the way along, on a course at a uniformly
  random bearing to ours there, at 20-120 m/s, passing that point up to 30 s before or
  after the vehicle, within +-60 m of our altitude, heard from 10 km of flight before; 20 %
  fall silent between 30 s before and 30 s after.

Every flight is flown twice, with and without its traffic (the traffic has link and noise
streams of its own, so the two are the same flight otherwise): the flight without traffic
says whether an encounter was a real conflict (it would have come within the protection
radius) and is the denominator of the detour ratio.

Printed and written (``--out``: ``traffic_<family>.json`` with every flight,
``traffic_<family>.md`` with the summary): the share of encounters (aircraft of a flight)
whose true closest approach kept the protection radius (and half of it), all of them and
the real conflicts only, the stale ones apart; the distribution of the closest approach
(median, 5th percentile, minimum); goal reached; obstacle entries; traffic holds per
flight; the detour ratio (flown / flown without traffic); the step-aside latency (vehicle
s from the position report the conflict was predicted from, and from the companion's
asking, to the hold accepted, first traffic hold of each flight); CPU per flight; the wall
time of the run.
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
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from bench.flight_pool import fly_all, write_summary
from mission.world import World
from sitl_stub.flavour import Flavour
from tests.sim.channel import LinkFaults
from tests.sim.flight import Airframe, FlightInputs, FlightOutcome, Scenario, fly_world
from tests.sim.traffic import Aircraft, closest_approach, initial_route, route_point
from tests.sim.worlds import WorldKind, draw_world

FAMILIES = ("encounter", "manoeuvre", "heldout")
MAX_BURST = 3
#: an aircraft is heard from this much flight before the point it meets the route at
HEARD_M = 10_000.0
#: ICAO addresses of a flight's aircraft: this one and on
_ICAO0 = 0xA10000


def _faults(rng: random.Random) -> LinkFaults:
    base = rng.uniform(0.0, 0.5)
    return LinkFaults(loss=rng.uniform(0.0, 0.08), base_latency_s=base,
                      jitter_s=rng.uniform(0.0, 1.0 - base), ack_loss=rng.uniform(0.0, 0.08),
                      max_burst=MAX_BURST)


def _geometry(rng: random.Random, cruise_mps: float) -> tuple[str, float, float, float]:
    """An encounter's kind (crossing, head-on or overtaking, a third each), the fraction of
    the route it meets the vehicle at, its course relative to the route's there (deg) and
    its speed (m/s), as the encounter and manoeuvre families draw them (module notes)."""
    kind = rng.choice(("crossing", "head-on", "overtaking"))
    frac = rng.uniform(0.25, 0.75)
    if kind == "crossing":
        rel = rng.uniform(60.0, 120.0) * rng.choice((-1.0, 1.0))
        speed = rng.uniform(30.0, 90.0)
    elif kind == "head-on":
        rel = rng.uniform(170.0, 190.0)
        speed = rng.uniform(30.0, 90.0)
    else:
        rel = 0.0
        speed = max(30.0, rng.uniform(1.5, 4.0) * cruise_mps)
    return kind, frac, rel, speed


def _aircraft(rng: random.Random, k: int, world: World, airframe: Airframe, family: str
              ) -> tuple[Aircraft, dict[str, Any]]:
    """Aircraft ``k`` of a flight, and what it was drawn as."""
    v = airframe.profile
    route = initial_route(world)
    if family == "encounter":
        kind, frac, rel, speed = _geometry(rng, v.cruise_speed_mps)
        turn, offset = 0.0, 0.0
        dalt = rng.uniform(-30.0, 30.0)
        stale = rng.random() < 0.2
        silent = rng.uniform(-20.0, 20.0)
    elif family == "manoeuvre":
        return _manoeuvre(rng, k, route, v.cruise_speed_mps, v.altitude_m)
    else:
        kind = "turning"
        frac = rng.uniform(0.1, 0.9)
        rel = rng.uniform(0.0, 360.0)
        speed = rng.uniform(20.0, 120.0)
        turn = rng.uniform(1.0, 3.0) * rng.choice((-1.0, 1.0))
        offset = rng.uniform(-30.0, 30.0)
        dalt = rng.uniform(-60.0, 60.0)
        stale = rng.random() < 0.2
        silent = rng.uniform(-30.0, 30.0)
    heard = HEARD_M / speed
    p, course, along = route_point(route, frac)
    at = along / v.cruise_speed_mps + offset
    a = Aircraft(_ICAO0 + k, p, at, (course + rel) % 360.0, speed, v.altitude_m + dalt,
                 turn_deg_s=turn, appear_s=at - heard,
                 silent_after_s=at + silent if stale else math.inf)
    meta = {"kind": kind, "frac": round(frac, 3), "relative_deg": round(rel, 1),
            "speed_mps": round(speed, 1), "turn_deg_s": round(turn, 2),
            "at_s": round(at, 1), "dalt_m": round(dalt, 1), "stale": stale,
            "silent_after_s": round(at + silent, 1) if stale else None}
    return a, meta


def _manoeuvre(rng: random.Random, k: int, route: np.ndarray, cruise_mps: float, altitude_m: float
               ) -> tuple[Aircraft, dict[str, Any]]:
    """Aircraft ``k`` of a manoeuvre flight over ``route`` (module notes); every draw is made
    whether it turns or not."""
    kind, frac, rel, speed = _geometry(rng, cruise_mps)
    dalt = rng.uniform(-30.0, 30.0)
    turns = rng.random() >= 0.25
    angle = rng.uniform(30.0, 180.0)
    rate = rng.uniform(1.5, 3.5) * rng.choice((-1.0, 1.0))
    lead = rng.uniform(5.0, 50.0)
    stale = rng.random() < 0.2
    silent = rng.uniform(-20.0, 20.0)
    p, course, along = route_point(route, frac)
    at = along / cruise_mps
    turn, t_from, t_until = 0.0, -math.inf, math.inf
    if turns:
        turn, t_from = rate, at - lead
        t_until = t_from + angle / abs(rate)
    a = Aircraft(_ICAO0 + k, p, at, (course + rel) % 360.0, speed, altitude_m + dalt,
                 turn_deg_s=turn, appear_s=at - HEARD_M / speed,
                 silent_after_s=at + silent if stale else math.inf,
                 turn_from_s=t_from, turn_until_s=t_until)
    meta = {"kind": kind, "frac": round(frac, 3), "relative_deg": round(rel, 1),
            "speed_mps": round(speed, 1), "turn_deg_s": round(turn, 2),
            "turn_from_s": round(t_from, 1) if turns else None,
            "turn_until_s": round(t_until, 1) if turns else None,
            "turn_angle_deg": round(angle, 1) if turns else 0.0,
            "at_s": round(at, 1), "dalt_m": round(dalt, 1), "stale": stale,
            "silent_after_s": round(at + silent, 1) if stale else None}
    return a, meta


def _seed(i: int, family: str) -> int:
    """The seed of flight ``i`` of ``family`` (module notes)."""
    if family == "encounter":
        return i
    if family == "manoeuvre":
        return 2_000_003 * (i + 1) + 7
    return 1_000_003 * (i + 1)


def scenario(i: int, family: str = "encounter"
             ) -> tuple[Scenario, World, list[dict[str, Any]]]:
    """Flight ``i`` of ``family`` (module notes): its scenario, world and what each
    aircraft was drawn as."""
    if family not in FAMILIES:
        raise ValueError(f"family must be one of {', '.join(FAMILIES)}, got {family!r}")
    rng = random.Random(_seed(i, family))
    airframe = Airframe.FIXED_WING if rng.random() < 0.5 else Airframe.MULTIROTOR
    flavour = Flavour.PX4 if rng.random() < 0.5 else Flavour.ARDUPILOT
    open_world = rng.random() < 0.5
    faults = _faults(rng)
    w = draw_world(i, WorldKind.POPUP, airframe.profile)
    world = replace(w, unknown_obstacles=(), obstacles=() if open_world else w.obstacles)
    n = rng.randint(1, 8) if family == "heldout" else rng.randint(1, 5)
    drawn = [_aircraft(rng, k, world, airframe, family) for k in range(n)]
    sc = Scenario(seed=i, kind=WorldKind.POPUP, airframe=airframe, flavour=flavour,
                  faults=faults, traffic=tuple(a for a, _m in drawn))
    metas = [m for _a, m in drawn]
    for m in metas:
        m["world"] = "open" if open_world else "known obstacles"
    return sc, world, metas


def fly_one(i: int, *, family: str = "encounter") -> dict[str, Any]:
    """Fly flight ``i`` with and without its traffic; a compact row (an exception is a row
    too, never dropped)."""
    from companion.flight_controller import FlightController
    from tests.sim.controller import companion_controller

    sc, world, metas = scenario(i, family)
    v = sc.vehicle()
    prot = v.traffic_protection_m
    row: dict[str, Any] = {
        "i": i, "family": family, "airframe": sc.airframe.value, "flavour": sc.flavour.value,
        "world": "open" if not world.obstacles else "known",
        "obstacles": len(world.obstacles), "loss": round(sc.faults.loss, 4),
        "latency_max_s": round(sc.faults.max_latency_s, 3), "aircraft": len(sc.traffic),
        "protection_m": prot,
    }
    built: list[FlightController] = []

    def factory(inputs: FlightInputs) -> FlightController:
        built.append(companion_controller(inputs))
        return built[-1]

    t0 = time.process_time()
    try:
        out: FlightOutcome = fly_world(sc, world, factory)
        cpu = time.process_time() - t0
        base = fly_world(replace(sc, traffic=()), world, companion_controller)
    except Exception:  # noqa: BLE001 - a crash is a result of the benchmark, with its trace
        row.update(error=traceback.format_exc(limit=8), cpu_s=time.process_time() - t0)
        return row
    flight = base.track_m - [base.launch_s, 0.0, 0.0]
    encounters = []
    for a, m, got in zip(sc.traffic, metas, out.traffic, strict=True):
        unavoided = closest_approach(a, flight, own_rel_alt_m=v.altitude_m).min_m
        encounters.append({**m, "icao": f"{a.icao:06X}", "min_m": round(got.min_m, 1),
                           "closest_s": round(got.t_s, 1),
                           "vertical_m": round(got.vertical_m, 1),
                           "unavoided_m": round(unavoided, 1), "real": unavoided < prot})
    report = built[0].report
    conflicts = sorted(c.boot_s for log in report.traffic for c in log.conflicts)
    accepted = [ok for _asked, ok in out.traffic_hold_times_s if math.isfinite(ok)]
    latency_asked = latency_sample = None
    if out.traffic_hold_times_s and accepted:
        first_asked, first_ok = next((a, b) for a, b in out.traffic_hold_times_s
                                     if math.isfinite(b))
        latency_asked = round(first_ok - first_asked, 2)
        if conflicts:
            # the report's boot_s is the vehicle's clock of the harness; ok is on the flight
            # clock (since the launch)
            latency_sample = round(first_ok + out.launch_s - conflicts[0], 2)
    detour = (out.flown_m / base.flown_m if out.reached_goal and base.reached_goal
              and base.flown_m > 0 else None)
    row.update(
        reached=out.reached_goal, finish=None if out.finish is None else out.finish.value,
        finish_message=out.finish_message[:160], entered=out.entered,
        intrusion_m=round(out.clearance.intrusion_m, 2),
        base_reached=base.reached_goal,
        min_m=round(out.min_traffic_m, 1), encounters=encounters,
        traffic_holds=out.traffic_holds, holds=out.holds,
        hold_s=[round(x, 1) for x in out.hold_s],
        latency_asked_s=latency_asked, latency_sample_s=latency_sample,
        detour=None if detour is None else round(detour, 4),
        flown_m=round(out.flown_m, 1), base_flown_m=round(base.flown_m, 1),
        vehicle_time_s=round(out.vehicle_time_s, 1), base_vehicle_time_s=round(
            base.vehicle_time_s, 1), cpu_s=round(cpu, 3),
        states=list(out.states[:30]), warnings=list(out.warnings[:8]))
    return row


def _q(xs: list[float], q: float) -> float | None:
    if not xs:
        return None
    s = sorted(xs)
    return s[min(len(s) - 1, max(0, math.ceil(q * len(s)) - 1))]


def _r(x: float | None, nd: int = 1) -> float | None:
    return None if x is None else round(x, nd)


def _share(encs: list[dict[str, Any]], frac: float) -> str:
    """How many of ``encs`` kept ``frac`` x their protection radius, and the share."""
    if not encs:
        return "-"
    k = sum(e["min_m"] >= frac * e["protection_m"] for e in encs)
    return f"{k} of {len(encs)} ({100.0 * k / len(encs):.1f} %)"


def summarise(rows: list[dict[str, Any]], wall_s: float, jobs: int) -> dict[str, Any]:
    """The figures of a run."""
    ok = [r for r in rows if "error" not in r]
    encs = [{**e, "flight": r["i"], "airframe": r["airframe"],
             "protection_m": r["protection_m"]} for r in ok for e in r["encounters"]]
    real = [e for e in encs if e["real"]]
    fresh = [e for e in real if not e["stale"]]
    stale = [e for e in real if e["stale"]]
    seps = [e["min_m"] for e in encs]
    real_seps = [e["min_m"] for e in real]
    flights_min = [r["min_m"] for r in ok]
    detours = [r["detour"] for r in ok if r["detour"] is not None]
    lat_a = [r["latency_asked_s"] for r in ok if r["latency_asked_s"] is not None]
    lat_s = [r["latency_sample_s"] for r in ok if r["latency_sample_s"] is not None]
    holds = [r["traffic_holds"] for r in ok]
    below = sorted((e["min_m"], e["flight"], e["icao"], e["kind"], e["stale"], e["airframe"])
                   for e in encs if e["min_m"] < e["protection_m"])
    by_kind = {}
    for kind in sorted({e["kind"] for e in encs}):
        g = [e for e in real if e["kind"] == kind]
        by_kind[kind] = {"real": len(g), "kept": _share(g, 1.0),
                         "kept_half": _share(g, 0.5),
                         "min_m": min((e["min_m"] for e in g), default=None)}
    by_airframe = {}
    for af in sorted({r["airframe"] for r in ok}):
        g = [e for e in real if e["airframe"] == af]
        fr = [r for r in ok if r["airframe"] == af]
        by_airframe[af] = {"flights": len(fr), "real": len(g), "kept": _share(g, 1.0),
                           "reached": sum(r["reached"] for r in fr),
                           "holds_per_flight": round(statistics.mean(
                               [r["traffic_holds"] for r in fr]), 2) if fr else None}
    return {
        "flights": len(rows), "errors": len(rows) - len(ok),
        "error_flights": [r["i"] for r in rows if "error" in r][:50],
        "wall_s": round(wall_s, 1), "jobs": jobs,
        "cpu_s_median": _r(statistics.median([r["cpu_s"] for r in rows]), 3) if rows else None,
        "cpu_s_p95": _r(_q([r["cpu_s"] for r in rows], 0.95), 3),
        "encounters": len(encs), "real": len(real), "real_fresh": len(fresh),
        "real_stale": len(stale),
        "kept_all": _share(encs, 1.0), "kept_half_all": _share(encs, 0.5),
        "kept_real": _share(real, 1.0), "kept_half_real": _share(real, 0.5),
        "kept_fresh": _share(fresh, 1.0),
        "kept_half_fresh": _share(fresh, 0.5),
        "kept_stale": _share(stale, 1.0),
        "kept_half_stale": _share(stale, 0.5),
        "sep_median_m": _r(statistics.median(seps)) if seps else None,
        "sep_p5_m": _r(_q(seps, 0.05)), "sep_min_m": _r(min(seps, default=None)),
        "real_sep_median_m": _r(statistics.median(real_seps)) if real_seps else None,
        "real_sep_p5_m": _r(_q(real_seps, 0.05)),
        "real_sep_min_m": _r(min(real_seps, default=None)),
        "flight_min_p5_m": _r(_q(flights_min, 0.05)),
        "below_protection": [list(b) for b in below[:60]],
        "reached": sum(r["reached"] for r in ok),
        "base_reached": sum(r["base_reached"] for r in ok),
        "not_reached_flights": [r["i"] for r in ok if not r["reached"]][:50],
        "entered": sum(r["entered"] for r in ok),
        "entered_flights": [r["i"] for r in ok if r["entered"]][:50],
        "holds_per_flight_mean": _r(statistics.mean(holds), 2) if holds else None,
        "holds_per_flight_max": max(holds, default=None),
        "flights_with_traffic_hold": sum(h > 0 for h in holds),
        "holds_hist": dict(sorted(Counter(holds).items())),
        "detour_median": _r(statistics.median(detours), 4) if detours else None,
        "detour_p95": _r(_q(detours, 0.95), 4), "detour_max": _r(max(detours, default=None), 4),
        "latency_asked_median_s": _r(statistics.median(lat_a), 2) if lat_a else None,
        "latency_asked_p95_s": _r(_q(lat_a, 0.95), 2),
        "latency_asked_max_s": _r(max(lat_a, default=None), 2),
        "latency_sample_median_s": _r(statistics.median(lat_s), 2) if lat_s else None,
        "latency_sample_p95_s": _r(_q(lat_s, 0.95), 2),
        "latency_sample_max_s": _r(max(lat_s, default=None), 2),
        "finish": dict(Counter(str(r["finish"]) for r in ok)),
        "by_kind": by_kind, "by_airframe": by_airframe,
    }


def markdown(s: dict[str, Any], command: str, family: str) -> str:
    """The summary as markdown."""
    lines = [
        f"Command: `{command}`", "",
        f"Family **{family}**: {s['flights']} flights ({s['encounters']} encounters, "
        f"{s['real']} of them real conflicts: without traffic avoidance the aircraft would "
        f"have come within the protection radius) in {s['wall_s']} s wall with {s['jobs']} "
        f"jobs (CPU per flight with traffic, median {s['cpu_s_median']} s, p95 "
        f"{s['cpu_s_p95']} s; each is flown again without traffic); {s['errors']} raised an "
        "exception.", "",
        "| figure | value |", "|---|---|",
        f"| min separation >= protection, real conflicts | {s['kept_real']} |",
        f"| ... >= 0.5 x protection, real conflicts | {s['kept_half_real']} |",
        f"| ... heard to the end (not stale) | {s['kept_fresh']}; >= 0.5 x: "
        f"{s['kept_half_fresh']} |",
        f"| ... fell silent early (stale) | {s['kept_stale']}; >= 0.5 x: "
        f"{s['kept_half_stale']} |",
        f"| min separation >= protection, every encounter | {s['kept_all']}; >= 0.5 x: "
        f"{s['kept_half_all']} |",
        f"| true min separation, every encounter (m) | median {s['sep_median_m']}, p5 "
        f"{s['sep_p5_m']}, min {s['sep_min_m']} |",
        f"| true min separation, real conflicts (m) | median {s['real_sep_median_m']}, p5 "
        f"{s['real_sep_p5_m']}, min {s['real_sep_min_m']} |",
        f"| goal reached | {s['reached']} of {s['flights'] - s['errors']} (without traffic: "
        f"{s['base_reached']}) |",
        f"| obstacle entered | {s['entered']} |",
        f"| traffic holds per flight | mean {s['holds_per_flight_mean']}, max "
        f"{s['holds_per_flight_max']}; {s['flights_with_traffic_hold']} flights with one; "
        f"histogram {s['holds_hist']} |",
        f"| detour ratio (flown / flown without traffic) | median {s['detour_median']}, p95 "
        f"{s['detour_p95']}, max {s['detour_max']} |",
        f"| step-aside latency, asked -> accepted (vehicle s) | median "
        f"{s['latency_asked_median_s']}, p95 {s['latency_asked_p95_s']}, max "
        f"{s['latency_asked_max_s']} |",
        f"| step-aside latency, predicting report sampled -> accepted (vehicle s) | median "
        f"{s['latency_sample_median_s']}, p95 {s['latency_sample_p95_s']}, max "
        f"{s['latency_sample_max_s']} |",
        f"| finish reasons | {', '.join(f'{k}: {v}' for k, v in sorted(s['finish'].items()))} |",
        "", "| kind | real conflicts | kept >= protection | >= 0.5 x | min (m) |",
        "|---|---|---|---|---|",
    ]
    for kind, g in s["by_kind"].items():
        lines.append(f"| {kind} | {g['real']} | {g['kept']} | {g['kept_half']} | "
                     f"{g['min_m']} |")
    lines += ["", "| airframe | flights | real conflicts | kept >= protection | goal reached "
              "| traffic holds per flight |", "|---|---|---|---|---|---|"]
    for af, g in s["by_airframe"].items():
        lines.append(f"| {af} | {g['flights']} | {g['real']} | {g['kept']} | {g['reached']} "
                     f"| {g['holds_per_flight']} |")
    if s["below_protection"]:
        lines += ["", "Encounters below the protection radius (min m, flight, ICAO, kind, "
                  "stale, airframe):", ""]
        lines += [f"- {b[0]} m: flight {b[1]}, {b[2]}, {b[3]}{', stale' if b[4] else ''}, "
                  f"{b[5]}" for b in s["below_protection"]]
    return "\n".join(lines) + "\n"


def _write(out: Path, family: str, rows: list[dict[str, Any]], wall_s: float, jobs: int,
           requested: int, command: str) -> str:
    rows = sorted(rows, key=lambda r: r["i"])
    s = summarise(rows, wall_s, jobs)
    s["requested"] = requested
    return write_summary(out, f"traffic_{family}", s, rows, markdown(s, command, family),
                         requested)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--flights", type=int, default=200)
    ap.add_argument("--first", type=int, default=0, help="index of the first flight")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--family", choices=FAMILIES, default="encounter",
                    help="encounter (default): timed crossing, head-on and overtaking "
                         "traffic; manoeuvre (tuning too): the same, 75 %% of it turning "
                         "30-180 deg through the meeting; heldout: turning traffic at "
                         "random bearings and timings")
    ap.add_argument("--out", type=Path, default=Path("out/traffic"))
    ap.add_argument("--write-every", type=int, default=50,
                    help="write the figures so far every this many flights")
    args = ap.parse_args(argv)
    if args.flights < 1 or args.jobs < 1 or args.write_every < 1:
        ap.error("--flights, --jobs and --write-every must be >= 1")
    idx = range(args.first, args.first + args.flights)
    command = (f"python -m bench.traffic_encounters --first {args.first} --flights "
               f"{args.flights} --jobs {args.jobs} --family {args.family} --out {args.out}")
    run = functools.partial(fly_one, family=args.family)
    rows, wall_s = fly_all(run, idx, jobs=args.jobs, write_every=args.write_every,
                           snapshot=lambda rows, wall_s: _write(
                               args.out, args.family, rows, wall_s, args.jobs, args.flights,
                               command))
    md = _write(args.out, args.family, rows, wall_s, args.jobs, args.flights, command)
    print(md)
    print(f"wrote {args.out / f'traffic_{args.family}.json'} and "
          f"{args.out / f'traffic_{args.family}.md'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
