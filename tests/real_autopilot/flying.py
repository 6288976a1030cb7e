"""Run ``companion fly`` against a real SITL and judge it from the autopilot's own reports.

:func:`fly_and_judge` starts ``python -m companion fly`` (its own process) on the SITL's
SERIAL0 (or a URL given, e.g. through the fault relay), records the autopilot's
GLOBAL_POSITION_INT on SERIAL1 with :class:`~tests.real_autopilot.sitl.Observer` the
whole time, and returns the companion's output and report with the observer's
:class:`~tests.real_autopilot.sitl.TrackJudgement`. Every process is stopped on the way out.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from companion.config import load_world
from tests.real_autopilot.observer import TrafficSample
from tests.real_autopilot.sitl import (
    ArduPilotSitl,
    TrackJudgement,
    TrackSample,
    judge_track,
    observing,
)

REPO = Path(__file__).resolve().parents[2]
WORLDS = REPO / "configs" / "worlds"
VEHICLES = REPO / "configs" / "vehicles"


@dataclass(frozen=True, slots=True)
class FlightResult:
    """One ``companion fly`` run on a real autopilot."""

    returncode: int
    text: str
    report: dict[str, Any]
    judgement: TrackJudgement
    wall_s: float
    texts: list[str]
    modes: list[int]
    #: the autopilot's last reported position (None when it reported none)
    last: TrackSample | None
    #: the positions the observer recorded, and the ADS-B traffic the autopilot forwarded
    samples: tuple[TrackSample, ...] = ()
    traffic: tuple[TrafficSample, ...] = ()

    def conflicts(self) -> list[dict[str, Any]]:
        """The companion's successful pop-up / conflict replans."""
        return [r for r in self.report.get("replans", [])
                if r["ok"] and r["reason"] == "conflict"]

    def summary(self, name: str) -> str:
        """One line for ``pytest -s`` and docs/real_autopilots.md."""
        reps = [r for r in self.report.get("replans", []) if r["ok"]]

        def fmt(key: str, rows: list[dict[str, Any]]) -> str:
            vals = [r[key] for r in rows if r.get(key) is not None]
            return "/".join(f"{v:.0f}" for v in vals) if vals else "-"

        conflicts = self.conflicts()
        return (f"[{name}] {self.judgement.summary()}; {len(conflicts)} conflict replans "
                f"(plan ms {fmt('plan_ms', conflicts)}, ACK ms {fmt('ack_ms', conflicts)}, "
                f"current ms {fmt('current_ms', conflicts)}), {len(reps) - len(conflicts)} "
                f"other replans; sensed {len(self.report.get('sensed', []))}; "
                f"{self.wall_s:.0f} s wall")


def fly_and_judge(sitl: ArduPilotSitl, tmp: Path, world: str, vehicle: str, *,
                  timeout_s: float, url: str | None = None,
                  extra: tuple[str, ...] = (), observer_port: int | None = None,
                  vehicle_path: Path | None = None) -> FlightResult:
    """``companion fly`` WORLD with VEHICLE (or the profile at ``vehicle_path``) on the
    SITL; judged from its SERIAL1 (or ``observer_port``)."""
    world_path = WORLDS / f"{world}.yaml"
    profile = vehicle_path or VEHICLES / f"{vehicle}.yaml"
    track = tmp / f"fly-{world}.json"
    argv = [sys.executable, "-m", "companion", "fly", str(world_path), "--connect",
            url or sitl.url, "--vehicle", str(profile), "--track",
            str(track), "--tlog", str(tmp / f"fly-{world}.tlog"), "--timeout", str(timeout_s),
            "--ready-timeout", "60", "--quiet", *extra]
    t0 = time.monotonic()
    # the companion first: the SITL opens SERIAL1 only once SERIAL0 has its client
    proc = subprocess.Popen(argv, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            env={**os.environ})
    try:
        with observing(sitl, port=observer_port, connect_timeout_s=30.0) as obs:
            out, _ = proc.communicate(timeout=timeout_s + 90.0)
            samples = obs.track()
            texts, modes = obs.text_log(), obs.mode_log()
            traffic = obs.traffic_log()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    text = out.decode(errors="replace")
    report: dict[str, Any] = json.loads(track.read_text()) if track.exists() else {}
    judgement = judge_track(samples, load_world(world_path), min_alt_m=5.0)
    return FlightResult(proc.returncode, text, report, judgement, time.monotonic() - t0,
                        texts, modes, samples[-1] if samples else None, tuple(samples),
                        tuple(traffic))


def assert_landed(result: FlightResult) -> None:
    """The autopilot's own reports: on the ground (relative altitude under 1 m) and it
    disarmed itself (its STATUSTEXT)."""
    assert result.last is not None and result.last.rel_alt_m < 1.0, result.last
    assert any("disarm" in t.lower() for t in result.texts), result.texts[-10:]


def assert_clean_flight(result: FlightResult, *, goal_radius_m: float) -> None:
    """Exit 0, the goal reached by the autopilot's own track, no real obstacle entered."""
    where = f"\n--- companion ---\n{result.text}\n--- autopilot texts ---\n" + "\n".join(
        result.texts[-30:])
    assert result.returncode == 0, f"companion fly exited {result.returncode}{where}"
    j = result.judgement
    assert j.samples > 20, f"the observer recorded {j.samples} positions{where}"
    assert not j.entered, f"the autopilot's track entered {j.entered}: {j.summary()}{where}"
    assert j.closest_goal_m <= goal_radius_m, (
        f"the autopilot's track came no closer than {j.closest_goal_m:.0f} m to the goal"
        f"{where}")
    assert result.report.get("reached_goal"), where
    assert not [r for r in result.report.get("replans", []) if not r["ok"]], where
