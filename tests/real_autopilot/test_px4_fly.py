"""``companion fly`` against real PX4 SITL (SIH): the quadrotor and the airplane, a pop-up
world and a completely unknown world each.

Each flight starts PX4 in a scratch directory on a free instance at speed factor
:data:`SPEED_FACTOR`, opens the independent :class:`~tests.real_autopilot.px4.Px4Observer`
on PX4's ground-station link first, then runs ``python -m companion fly`` on the offboard
link (``udpin:127.0.0.1:14540+N --sysid N+1``, what a user types). A flight passes only
when PX4's *own* position reports, recorded by the observer, never enter a real obstacle
(known or unknown, the straight lines between reports included), come to the goal, and
end as the profile says: the quadrotor landed and disarmed at the goal, the airplane
orbiting there in its mission. The companion's exit status and its track file (replans,
sensed obstacles, leg lengths) are checked too. One line of figures per flight is printed
(``pytest -s``) and, with ``REAL_AUTOPILOT_FIGURES=FILE``, appended to FILE as JSON.

Parameters set at start (``PX4_PARAM_*``), as a user would configure the vehicle:
``MPC_XY_CRUISE 10`` (the multirotor profile's 10 m/s, PX4's default is 5), and for the
airplane ``MIS_TKO_LAND_REQ 0`` (PX4's fixed-wing default 2 rejects every mission without
a landing, and the fixed wing's mission ends in an orbit at the goal). The airplane's home
is 20 m AMSL: at this PX4 revision its altitude reference starts at 0 m and climbs at
about 3 m/s, and a take-off before it reaches the home altitude dives (``../shared/px4``'s
README).
"""

from __future__ import annotations

import itertools
import json
import math
import os
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from companion.config import load_world
from companion.exit_codes import ExitCode
from tests.real_autopilot.conftest import StartPx4
from tests.real_autopilot.judge import TrackJudgement, judge_track
from tests.real_autopilot.px4 import (
    PX4_HOME,
    Px4Home,
    Px4Model,
    Px4Observer,
    Px4Sitl,
    observing,
    time_scale,
)
from tests.report_precision import REPORT_LEG_TOLERANCE_M

pytestmark = [pytest.mark.real_autopilot, pytest.mark.sitl, pytest.mark.timeout(300)]

REPO = Path(__file__).resolve().parents[2]
WORLDS = REPO / "configs" / "worlds"
VEHICLES = REPO / "configs" / "vehicles"
#: PX4_SIM_SPEED_FACTOR of every flight: what the 2-core CI machine holds under load
#: (PX4 ~40 % of a core; lockstep, so a slower machine only slows vehicle time).
SPEED_FACTOR = 5.0
#: Wall seconds a flight may take before ``companion fly --timeout`` stops it.
FLY_TIMEOUT_S = 150.0
QUAD_PARAMS: dict[str, float | int] = {"MPC_XY_CRUISE": 10.0}
PLANE_PARAMS: dict[str, float | int] = {"MIS_TKO_LAND_REQ": 0}
PLANE_HOME = Px4Home(PX4_HOME.lat_deg, PX4_HOME.lon_deg, 20.0)
_LANDED_ON_GROUND, _LANDED_IN_AIR = 1, 2
_PX4_AUTO_MISSION = (4 << 16) | (4 << 24)  # custom_mode: main mode AUTO, sub mode MISSION
_ARMED = 0x80


@dataclass(frozen=True, slots=True)
class Flown:
    """What one flight left: the companion's output and track file, PX4's reports."""

    rc: int
    text: str
    report: dict[str, Any]
    judgement: TrackJudgement
    observer: Px4Observer
    sitl: Px4Sitl
    wall_s: float
    vehicle_scale: float


def _fly(px4: StartPx4, tmp_path: Path, model: Px4Model, world: str, vehicle: str, *,
         params: dict[str, float | int], home: Px4Home = PX4_HOME) -> Flown:
    world_path = WORLDS / f"{world}.yaml"
    sitl = px4(model, speed_factor=SPEED_FACTOR, home=home, params=params)
    track = tmp_path / "fly.json"
    with observing(sitl) as obs:
        obs.wait_heartbeat()
        argv = [sys.executable, "-m", "companion", "fly", str(world_path), "--connect",
                sitl.url, "--sysid", str(sitl.sysid), "--vehicle", str(VEHICLES / vehicle),
                "--track", str(track), "--tlog", str(tmp_path / "fly.tlog"), "--timeout",
                f"{FLY_TIMEOUT_S:g}", "--quiet", "-v"]
        t0 = time.monotonic()
        proc = subprocess.run(argv, cwd=REPO, capture_output=True, text=True,
                              timeout=FLY_TIMEOUT_S + 90.0,
                              env={**os.environ, "PYTHONPATH": str(REPO)})
        wall = time.monotonic() - t0
        text = proc.stdout + proc.stderr
        (tmp_path / "fly.out").write_text(text)  # what the companion said, for a post-mortem
        assert proc.returncode == 0, f"companion fly exited {proc.returncode}:\n{text}"
        if model is Px4Model.QUADX:
            # the landing is confirmed by the companion; PX4 disarms a little later
            obs.wait_for(lambda o: not (o.latest_heartbeat() or (0, _ARMED))[1] & _ARMED,
                         15.0)
        else:
            time.sleep(2.0)  # a few more reports of the orbit
        observed = obs.track()
    report: dict[str, Any] = json.loads(track.read_text())
    judgement = judge_track(observed, load_world(world_path))
    return Flown(proc.returncode, text, report, judgement, obs, sitl, wall,
                 time_scale(observed))


def _check(flown: Flown, world: str) -> None:
    """PX4's own reports: no real obstacle entered; the companion: goal, no failed replan."""
    j, rep = flown.judgement, flown.report
    assert j.samples > 100, f"only {j.samples} positions observed\n{flown.text}"
    assert not j.entered, f"PX4's track entered {j.entered}: {j.clearance_m}\n{flown.text}"
    assert rep["reached_goal"], flown.text
    failed = [r for r in rep["replans"] if not r["ok"]]
    assert not failed, f"failed replans {failed}\n{flown.text}"
    _figures(flown, world)


def _figures(flown: Flown, world: str) -> None:
    rep, j = flown.report, flown.judgement
    ok = [r for r in rep["replans"] if r["ok"]]
    conflicts = [r for r in ok if r["reason"] == "conflict"]

    def med(key: str, rows: list[dict[str, Any]]) -> float:
        vals = sorted(r[key] for r in rows if r[key] is not None and not math.isnan(r[key]))
        return vals[len(vals) // 2] if vals else math.nan

    fig = {"world": world, "model": flown.sitl.model.value, "speed_factor": SPEED_FACTOR,
           "vehicle_time_scale": round(flown.vehicle_scale, 2), "wall_s": round(flown.wall_s, 1),
           "vehicle_s": round(j.duration_sim_s, 1), "flown_m": round(j.distance_m),
           "closest_goal_m": round(j.closest_goal_m, 1),
           "min_clearance_m": round(j.min_clearance_m, 1),
           "min_inflated_clearance_m": round(j.min_inflated_clearance_m, 1),
           "conflict_replans": len(conflicts), "extensions": len(ok) - len(conflicts),
           "plan_ms_median": round(med("plan_ms", ok), 1),
           "ack_ms_median": round(med("ack_ms", ok)), "ack_ms_max": round(
               max((r["ack_ms"] for r in ok), default=math.nan)),
           "current_ms_median": round(med("current_ms", ok)),
           "sensed": len(rep["sensed"]), "never_sensed": len(rep["never_sensed"])}
    print(f"\n[PX4 {fig['model']} {world}] " + ", ".join(f"{k} {v}" for k, v in fig.items()
                                                        if k not in ("world", "model")))
    out = os.environ.get("REAL_AUTOPILOT_FIGURES")
    if out:
        with open(out, "a", encoding="utf-8") as fh:
            fh.write(json.dumps(fig) + "\n")


def _check_landed_at_goal(flown: Flown, radius_m: float) -> None:
    obs = flown.observer
    states = [s for _w, s in obs.landed_states]
    assert _LANDED_IN_AIR in states and states[-1] == _LANDED_ON_GROUND, (
        f"landed states {states}\n{flown.text}")
    last = obs.track()[-1]
    assert flown.judgement.closest_goal_m <= radius_m, flown.judgement.summary()
    assert last.rel_alt_m < 1.0, f"last report {last}"
    hb = obs.latest_heartbeat()
    assert hb is not None and not hb[1] & _ARMED, f"still armed: {hb}\n{obs.text_log()}"


def _check_orbiting_at_goal(flown: Flown, world: str, acceptance_m: float,
                            orbit_reach_m: float) -> None:
    """Reached the goal (a report within the acceptance radius) and, at the end, still
    flying its mission near the goal, at height."""
    j = flown.judgement
    assert j.closest_goal_m <= acceptance_m, j.summary()
    w = load_world(WORLDS / f"{world}.yaml")
    tail = judge_track(flown.observer.track()[-20:], w)
    assert tail.closest_goal_m <= orbit_reach_m, tail.summary()
    last = flown.observer.track()[-1]
    assert last.rel_alt_m > 50.0, f"last report {last}"
    hb = flown.observer.latest_heartbeat()
    assert hb is not None and hb[1] & _ARMED and hb[2] == _PX4_AUTO_MISSION, (
        f"heartbeat {hb}\n{flown.observer.text_log()}")


# -- the quadrotor -------------------------------------------------------------------------
def test_quadrotor_popup_world(px4: StartPx4, tmp_path: Path) -> None:
    world = "real_px4_quad_popup"
    flown = _fly(px4, tmp_path, Px4Model.QUADX, world, "multirotor.yaml", params=QUAD_PARAMS)
    _check(flown, world)
    conflicts = [r for r in flown.report["replans"] if r["reason"] == "conflict"]
    assert conflicts and "unknown_obstacles[0]" in conflicts[0]["trigger"], flown.text
    assert flown.report["sensed"] == ["unknown_obstacles[0]"]
    _check_landed_at_goal(flown, radius_m=5.0)


def test_quadrotor_completely_unknown_world(px4: StartPx4, tmp_path: Path) -> None:
    world = "real_px4_quad_unknown"
    flown = _fly(px4, tmp_path, Px4Model.QUADX, world, "multirotor.yaml", params=QUAD_PARAMS)
    _check(flown, world)
    assert flown.report["strategy"] == "unknown" and len(flown.report["sensed"]) >= 5
    for route in flown.report["routes_m"]:  # Algorithm 2: legs of at most l = 200 m
        legs = [math.dist(p, q) for p, q in itertools.pairwise(route[1:])]
        assert max(legs, default=0.0) <= 200.0 + REPORT_LEG_TOLERANCE_M
    _check_landed_at_goal(flown, radius_m=5.0)


# -- the airplane --------------------------------------------------------------------------
def test_airplane_popup_world(px4: StartPx4, tmp_path: Path) -> None:
    world = "real_px4_plane_popup"
    flown = _fly(px4, tmp_path, Px4Model.AIRPLANE, world, "fixed_wing_short_sensor.yaml",
                 params=PLANE_PARAMS, home=PLANE_HOME)
    _check(flown, world)
    conflicts = [r for r in flown.report["replans"] if r["reason"] == "conflict"]
    assert conflicts and "unknown_obstacles[0]" in conflicts[0]["trigger"], flown.text
    _check_orbiting_at_goal(flown, world, acceptance_m=50.0, orbit_reach_m=2 * 200.0 + 50.0)


def test_airplane_completely_unknown_world(px4: StartPx4, tmp_path: Path) -> None:
    world = "real_px4_plane_unknown"
    flown = _fly(px4, tmp_path, Px4Model.AIRPLANE, world, "fixed_wing_short_sensor.yaml",
                 params=PLANE_PARAMS, home=PLANE_HOME)
    _check(flown, world)
    assert flown.report["strategy"] == "unknown" and len(flown.report["sensed"]) >= 4
    for route in flown.report["routes_m"]:  # Algorithm 2: legs of at most l = 500 m
        legs = [math.dist(p, q) for p, q in itertools.pairwise(route[1:])]
        assert max(legs, default=0.0) <= 500.0 + REPORT_LEG_TOLERANCE_M
    _check_orbiting_at_goal(flown, world, acceptance_m=50.0, orbit_reach_m=2 * 200.0 + 50.0)


def test_airplane_mission_refused_without_a_landing_is_a_clear_error(
        px4: StartPx4, tmp_path: Path) -> None:
    """PX4's fixed-wing default MIS_TKO_LAND_REQ = 2 rejects the companion's mission (it ends
    in an orbit): MISSION_START is DENIED; the companion says why and disarms the plane."""
    world_path = WORLDS / "real_px4_plane_popup.yaml"
    sitl = px4(Px4Model.AIRPLANE, speed_factor=SPEED_FACTOR, home=PLANE_HOME)
    with observing(sitl) as obs:
        obs.wait_heartbeat()
        proc = subprocess.run(
            [sys.executable, "-m", "companion", "fly", str(world_path), "--connect", sitl.url,
             "--sysid", str(sitl.sysid), "--vehicle",
             str(VEHICLES / "fixed_wing_short_sensor.yaml"),
             "--tlog", str(tmp_path / "fly.tlog"), "--quiet"],
            cwd=REPO, capture_output=True, text=True, timeout=90.0,
            env={**os.environ, "PYTHONPATH": str(REPO)})
        text = proc.stdout + proc.stderr
        assert proc.returncode == ExitCode.REFUSED, text  # the vehicle refused (exit 6)
        assert "vehicle refused MISSION_START: MAV_RESULT_DENIED (2)" in text, text
        # (PX4 sends no STATUSTEXT on its onboard link, only on the ground-station link)
        assert "Mission start denied! No valid mission" in [t.strip() for t in obs.text_log()]
        assert "set MIS_TKO_LAND_REQ to 0" in text and "disarmed again" in text, text
        assert text.count("MISSION_START") == 1, text  # one error, not a warning and an error
        # PX4's own word: armed by the companion, then disarmed, never airborne
        assert obs.wait_for(lambda o: any(hb[1] & _ARMED for hb in o.heartbeats), 1.0)
        # the companion reports "disarmed again" once its own link shows it; this observer's
        # link may be a heartbeat behind (beside two CPU hogs it was: armed at the check)
        assert obs.wait_for(lambda o: (hb := o.latest_heartbeat()) is not None
                            and not hb[1] & _ARMED, 3.0), obs.latest_heartbeat()
        assert max(s.rel_alt_m for s in obs.track()) < 1.0
