"""``make demo``: fly the default world with a pop-up obstacle through the SITL stub.

Starts ``python -m sitl_stub`` (PX4 flavour, 20x speed-up) on a free UDP port of 127.0.0.1,
runs ``python -m companion fly`` against it with the live progress line, stops the stub,
and prints both verdicts: the companion's own (its reported track against every obstacle it
knows, known and sensed, real and inflated outline; ``fly`` exits 8 when the track entered
one) and what the stub itself measured (goal reached, closest approach to every real and
inflated obstacle, including ones the companion never sensed). The picture of the flight —
known, sensed and never-sensed obstacles, the initial and replanned routes, the reported
track and the replans — is saved to ``out/demo.png``; the companion's track to
``out/demo_track.json`` and the stub's report to ``out/demo_stub_report.json``. Bounded in
time: the flight is given 90 s, the whole demo
stops within about two minutes whatever happens, and the stub is always stopped.

Options: ``--flavour px4|ardupilot``, ``--speedup N``, ``--world W``, ``--vehicle V``,
``--out DIR``.
"""

from __future__ import annotations

import argparse
import json
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ["main"]

REPO = Path(__file__).resolve().parents[1]
DEFAULT_WORLD = REPO / "configs" / "worlds" / "default_popup.yaml"
DEFAULT_VEHICLE = REPO / "configs" / "vehicles" / "fixed_wing_short_sensor.yaml"
FLY_TIMEOUT_S = 90.0


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _say(text: str) -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def _stop(proc: subprocess.Popen[bytes]) -> None:
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(10.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait(5.0)


def _verdict(report: dict[str, Any]) -> list[str]:
    clr = report["clearance"]
    goal = report["goal"]
    lines = [
        f"stub ({report['flavour']}): goal {'reached' if goal['reached'] else 'NOT reached'} "
        f"(closest {goal['min_distance_m']:.1f} m), {report['distance_flown_m'] / 1000:.2f} km "
        f"flown in {report['sim_time_s']:.0f} s simulated / {report['wall_time_s']:.1f} s wall",
        f"stub: closest approach to a real obstacle {clr['min_clearance_m']:.1f} m "
        f"(entered: {'YES' if clr['entered_obstacle'] else 'no'}), to an inflated one "
        f"{clr['min_inflated_clearance_m']:.1f} m",
    ]
    for o in clr["obstacles"] + clr["unknown_obstacles"]:
        if o["label"].startswith("unknown"):
            lines.append(f"  {o['label']}: {o['min_clearance_m']:.1f} m from the real outline, "
                         f"{o['min_inflated_clearance_m']:.1f} m from the inflated one")
    for a in report.get("traffic", []):
        name = f"{a['icao']:06X}" + (f" {a['callsign']}" if a["callsign"] else "")
        if a["min_separation_m"] is None:
            lines.append(f"stub: traffic {name}: never met (the vehicle was not airborne)")
        else:
            lines.append(f"stub: traffic {name}: closest {a['min_separation_m']:.1f} m "
                         f"horizontally at t={a['at_t_s']:.1f} s, {a['vertical_m']:+.1f} m "
                         f"vertically")
    return lines


def _companion_verdict(track: dict[str, Any], fly_rc: int | None) -> list[str]:
    """The companion's own verdict, from its ``--track`` file."""
    rows = track.get("clearance", [])
    lines = [f"companion: goal {'reached' if track.get('reached_goal') else 'NOT reached'} "
             f"(fly exit {fly_rc}, {track.get('finish_reason')}), "
             f"{sum(1 for r in track.get('replans', []) if r['ok'])} replans, "
             f"{sum(1 for r in track.get('replans', []) if not r['ok'])} failed attempts "
             f"(retried), {len(track.get('holds', []))} holds"]
    if rows:
        closest = min(rows, key=lambda r: r["real_m"] if r["real_m"] is not None else 1e18)
        entered = track.get("entered", [])
        lines.append(f"companion: minimum clearance {closest['real_m']:.1f} m to the real "
                     f"outline of {closest['label']} (entered: "
                     f"{', '.join(entered) if entered else 'none'})")
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    """Run the demo; returns 0 when the stub reports the goal reached without collision."""
    parser = argparse.ArgumentParser(prog="python -m companion.demo", description=__doc__)
    parser.add_argument("--flavour", choices=["px4", "ardupilot"], default="px4")
    parser.add_argument("--speedup", type=float, default=20.0)
    parser.add_argument("--world", type=Path, default=DEFAULT_WORLD)
    parser.add_argument("--vehicle", type=Path, default=DEFAULT_VEHICLE)
    parser.add_argument("--out", type=Path, default=REPO / "out")
    args = parser.parse_args(argv)
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    port = _free_udp_port()
    stub_report = out / "demo_stub_report.json"
    stub_report.unlink(missing_ok=True)
    (out / "demo_track.json").unlink(missing_ok=True)
    started = time.monotonic()
    _say(f"demo: {args.world.name} with {args.vehicle.name}, SITL stub ({args.flavour}, "
         f"x{args.speedup:g}) on udp 127.0.0.1:{port}")
    stub = subprocess.Popen(
        [sys.executable, "-m", "sitl_stub", "--world", str(args.world), "--vehicle",
         str(args.vehicle), "--connect", f"udpout:127.0.0.1:{port}", "--flavour", args.flavour,
         "--speedup", f"{args.speedup:g}", "--report", str(stub_report), "--report-period-s",
         "0", "--track", str(out / "demo_stub_track.csv"), "--log-level", "WARNING"],
        cwd=str(REPO), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    fly_rc = None
    try:
        fly = subprocess.run(
            [sys.executable, "-m", "companion", "fly", str(args.world), "--connect",
             f"udpin:127.0.0.1:{port}", "--vehicle", str(args.vehicle), "--track",
             str(out / "demo_track.json"), "--plot", str(out / "demo.png"), "--tlog",
             str(out / "demo.tlog"), "--timeout", f"{FLY_TIMEOUT_S:g}"],
            cwd=str(REPO), timeout=FLY_TIMEOUT_S + 20.0, check=False)
        fly_rc = fly.returncode
    except subprocess.TimeoutExpired:
        _say("demo: companion fly did not finish in time; stopped")
    finally:
        _stop(stub)
    stub_err = ""
    if stub.stderr is not None:
        stub_err = stub.stderr.read().decode()
        stub.stderr.close()
    if not stub_report.exists():
        _say(f"demo: the stub wrote no report (exit {stub.returncode}): {stub_err.strip()}")
        return 1
    report = json.loads(stub_report.read_text())
    track_file = out / "demo_track.json"
    track: dict[str, Any] = json.loads(track_file.read_text()) if track_file.exists() else {}
    for line in _companion_verdict(track, fly_rc):
        _say(line)
    for line in _verdict(report):
        _say(line)
    ok = (fly_rc == 0 and report["goal"]["reached"]
          and not report["clearance"]["entered_obstacle"] and not track.get("entered"))
    _say(f"demo: {'OK' if ok else 'FAILED'} in {time.monotonic() - started:.1f} s; picture "
         f"{out / 'demo.png'}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
