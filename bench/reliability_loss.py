"""Upload success rate through the fault relay (issue 7).

``python -m bench.reliability_loss --loss 0.2,0.4,0.6 --seeds 10``

For every flavour, loss rate (each way) and seed: a stub at speedup 1 (real protocol
timers) behind :class:`tests.faults.relay.Relay`, and ``python -m companion upload
configs/worlds/default.yaml`` through it. The row counts uploads that completed and
verified (exit 0), clean failures (exit 5 link or 6 refused, see companion.exit_codes,
with a one-line reason), and anything else
(a crash or a hang: must be 0), with the median time and the reasons seen. The stub's
mission after a failure is not checked here (the tests do that).
"""

from __future__ import annotations

import argparse
import asyncio
import json
import statistics
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

from tests.faults.relay import Faults, Relay
from tests.integration.conftest import free_udp_port, run_companion

#: The exit codes of a failure with a reason (companion.exit_codes: link, refused).
_CLEAN_FAIL = frozenset({5, 6})

REPO = Path(__file__).resolve().parents[1]
WORLD = REPO / "configs" / "worlds" / "default.yaml"


async def one(flavour: str, loss: float, seed: int, tmp: Path) -> dict[str, Any]:
    comp = free_udp_port()
    relay = Relay(forward=("127.0.0.1", comp), a2b=Faults(drop=loss), b2a=Faults(drop=loss),
                  seed=seed).start()
    proc = subprocess.Popen(
        [sys.executable, "-m", "sitl_stub", "--world", str(WORLD), "--connect",
         f"udpout:127.0.0.1:{relay.listen_address[1]}", "--flavour", flavour, "--speedup", "1",
         "--log-level", "ERROR"], cwd=str(REPO), stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL)
    t0 = time.perf_counter()
    try:
        rc, _out, err = await run_companion("upload", str(WORLD), "--connect",
                                           f"udpin:127.0.0.1:{comp}", "--tlog",
                                           str(tmp / f"{flavour}-{loss}-{seed}.tlog"),
                                           timeout_s=90)
    except TimeoutError:
        rc, _out, err = -1, "", "hang: no exit within 90 s"
    finally:
        proc.terminate()
        proc.wait(10)
        relay.stop()
    lines = [ln for ln in err.strip().splitlines() if ln.startswith("companion upload: error")]
    reason = lines[-1].split(": error: ", 1)[1] if lines else ""
    lost_ack = "final MISSION_ACK lost" in err
    return {"flavour": flavour, "loss": loss, "seed": seed, "rc": rc,
            "wall_s": time.perf_counter() - t0, "reason": reason, "lost_ack_recovered": lost_ack,
            "traceback": "Traceback" in err}


def short(reason: str) -> str:
    """The reason's first clause, without seq numbers and timings."""
    unknown = " [outcome unknown, read-back failed]" if "reading the" in reason else ""
    head = reason.split(" — ")[0].split("; ")[0]
    for key in ("no MISSION_COUNT after MISSION_REQUEST_LIST", "no MISSION_ACK after the last",
                "no MISSION_REQUEST(_INT) for seq 0", "no MISSION_REQUEST(_INT) for seq",
                "no MISSION_ITEM_INT", "vehicle rejected", "no autopilot HEARTBEAT"):
        if key in head:
            return key + unknown
    return head[:60] + unknown


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m bench.reliability_loss", description=__doc__)
    p.add_argument("--loss", type=lambda t: [float(x) for x in t.split(",")],
                   default=[0.2, 0.4, 0.6])
    p.add_argument("--seeds", type=int, default=10)
    p.add_argument("--flavours", default="px4,ardupilot")
    p.add_argument("--out", type=Path, default=REPO / "out" / "reliability_loss.json")
    args = p.parse_args(argv)
    tmp = args.out.with_suffix("")
    tmp.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    print(f"{'flavour':<10} {'loss':>5} {'ok':>4} {'clean fail':>10} {'other':>5} "
          f"{'median s':>8}  lost-ACK recovered  reasons")
    for flavour in args.flavours.split(","):
        for loss in args.loss:
            runs = [asyncio.run(one(flavour, loss, seed, tmp)) for seed in range(args.seeds)]
            rows += runs
            ok = sum(1 for r in runs if r["rc"] == 0)
            clean = sum(1 for r in runs if r["rc"] in _CLEAN_FAIL and r["reason"]
                        and not r["traceback"])
            reasons = Counter(short(r["reason"]) for r in runs if r["rc"] in _CLEAN_FAIL)
            print(f"{flavour:<10} {loss:>5.2f} {ok:>4} {clean:>10} {len(runs) - ok - clean:>5} "
                  f"{statistics.median(r['wall_s'] for r in runs):>8.1f}  "
                  f"{sum(r['lost_ack_recovered'] for r in runs):>18}  {dict(reasons)}",
                  flush=True)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"command": " ".join(sys.argv), "runs": rows}, indent=1))
    print(f"written: {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
