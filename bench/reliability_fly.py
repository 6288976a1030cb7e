"""``companion fly`` through the fault relay, many seeds (issue 7).

``python -m bench.reliability_fly --flavours ardupilot,px4 --seeds 1-8 --speedups 10,20``

Every run: a stub (``--flavour``, ``--speedup``) behind :class:`tests.faults.relay.Relay`
dropping ``--loss`` of the datagrams each way (seeded), and ``python -m companion fly`` on
the completely unknown ``sitl_unknown_dense`` world with ``fixed_wing_short_sensor.yaml``
(R = 1.5 km, l = 500 m, turn radius 200 m) through it. A run is *clean* when the stub's own
report says the goal was reached and the track never entered a real obstacle. Prints one
line per run and a summary per (flavour, speedup); writes every run to ``--out`` (JSON).

Why the speed-up matters: the companion's protocol timeouts are wall-clock (a lost message
costs 0.5-1.5 s), while the simulated aircraft flies ``speedup`` times faster; at 20x one
lost message is 200-600 m of flight against a 1.5 km sensor range.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import tempfile
from pathlib import Path
from typing import Any

from tests.faults.relay import Faults
from tests.reliability.harness import REPO, run_fly, start_rig

WORLD = REPO / "configs" / "worlds" / "sitl_unknown_dense.yaml"
VEHICLE = REPO / "configs" / "vehicles" / "fixed_wing_short_sensor.yaml"


async def one(flavour: str, seed: int, speedup: float, loss: float, tmp: Path) -> dict[str, Any]:
    tmp.mkdir(parents=True, exist_ok=True)
    rig = start_rig(tmp, flavour, a2b=Faults(drop=loss), b2a=Faults(drop=loss), seed=seed,
                    speedup=speedup, world=WORLD, vehicle=VEHICLE)
    try:
        rc, out, track = await run_fly(rig, tmp, WORLD, timeout_s=150)
        report = rig.final_report()
    finally:
        rig.stop()
    clr = report["clearance"]
    entered = [(o["label"], round(o["min_clearance_m"]))
               for o in clr["obstacles"] + clr["unknown_obstacles"] if o["entered"]]
    replans = track.get("replans", [])
    return {"flavour": flavour, "seed": seed, "speedup": speedup, "loss": loss, "rc": rc,
            "goal": bool(report["goal"]["reached"]), "entered": entered,
            "min_clearance_m": clr["min_clearance_m"], "replans": len(replans),
            "failed_replans": sum(1 for r in replans if not r["ok"]),
            "mode_recoveries": track.get("mode_recoveries", 0),
            "internal_errors": report["internal_errors"],
            "clean": bool(report["goal"]["reached"]) and not entered and rc == 0,
            # the companion's last words, for a run that is not clean
            "last_lines": out.strip().splitlines()[-3:]}


def _seeds(text: str) -> list[int]:
    if "-" in text:
        lo, hi = text.split("-", 1)
        return list(range(int(lo), int(hi) + 1))
    return [int(s) for s in text.split(",")]


async def run(args: argparse.Namespace) -> list[dict[str, Any]]:
    rows = []
    with tempfile.TemporaryDirectory() as d:
        for flavour in args.flavours.split(","):
            for speedup in args.speedups:
                for seed in _seeds(args.seeds):
                    row = await one(flavour, seed, speedup, args.loss,
                                    Path(d) / f"{flavour}-{speedup:g}-{seed}")
                    rows.append(row)
                    print(f"{flavour:9s} x{speedup:<3g} seed {seed}: "
                          f"{'clean' if row['clean'] else 'NOT clean'}; goal {row['goal']}, "
                          f"min clearance {row['min_clearance_m']:.0f} m, entered "
                          f"{row['entered'] or 'none'}, {row['replans']} replans, "
                          f"{row['mode_recoveries']} mode recoveries, rc {row['rc']}",
                          flush=True)
    return rows


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.reliability_fly", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--flavours", default="ardupilot,px4")
    p.add_argument("--seeds", default="1-4", help="relay seeds: 1-8 or 1,3,5")
    p.add_argument("--speedups", type=lambda t: [float(x) for x in t.split(",")],
                   default=[10.0, 20.0])
    p.add_argument("--loss", type=float, default=0.1, help="drop rate each way")
    p.add_argument("--out", type=Path, default=REPO / "out" / "reliability_fly.json")
    args = p.parse_args(argv)
    rows = asyncio.run(run(args))
    print("\n| flavour | speedup | clean | goal reached | entered an obstacle | "
          "min clearance (median) m | mode recoveries |")
    print("|---|---|---|---|---|---|---|")
    for flavour in args.flavours.split(","):
        for speedup in args.speedups:
            sel = [r for r in rows if r["flavour"] == flavour and r["speedup"] == speedup]
            if not sel:
                continue
            clr = sorted(r["min_clearance_m"] for r in sel)
            print(f"| {flavour} | {speedup:g} | {sum(r['clean'] for r in sel)}/{len(sel)} | "
                  f"{sum(r['goal'] for r in sel)} | {sum(bool(r['entered']) for r in sel)} | "
                  f"{clr[len(clr) // 2]:.0f} | {sum(r['mode_recoveries'] for r in sel)} |")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(rows, indent=1))
    print(f"\nwritten: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
