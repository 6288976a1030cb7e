"""The companion's clear hold on real ArduPlane SITL, judged from the autopilot itself.

``companion fly`` flies the pop-up world; a SIGINT mid-flight makes it command its clear hold
(MAV_CMD_DO_REPOSITION as COMMAND_INT with MAV_DO_REPOSITION_FLAGS_CHANGE_MODE, the loiter
radius and direction; docs/flight_controller.md) and exit 130. The autopilot's own SERIAL1
reports must then show GUIDED (15) and an orbit round the centre the companion named, clear of
every obstacle. Skipped, with the variable named, when ``ARDUPLANE_SITL`` /
``ARDUPLANE_DEFAULTS`` are not set (``.ci/run`` sets them from ``../shared`` when present).
"""

from __future__ import annotations

import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from companion.config import load_world
from companion.frames import frame_for_world
from tests.real_autopilot.conftest import StartArduPilot
from tests.real_autopilot.sitl import ArduPilotKind, judge_track, observing

pytestmark = [pytest.mark.real_autopilot, pytest.mark.timeout(240)]

REPO = Path(__file__).resolve().parents[2]
WORLD = REPO / "configs" / "worlds" / "real_plane_popup.yaml"
VEHICLE = REPO / "configs" / "vehicles" / "fixed_wing_short_sensor.yaml"
SPEEDUP = 10
_PLANE_GUIDED = 15


def test_interrupt_holds_real_arduplane_in_a_clear_orbit(ardupilot: StartArduPilot,
                                                          tmp_path: Path) -> None:
    sitl = ardupilot(ArduPilotKind.PLANE, speedup=SPEEDUP)
    argv = [sys.executable, "-m", "companion", "fly", str(WORLD), "--connect", sitl.url,
            "--vehicle", str(VEHICLE), "--tlog", str(tmp_path / "fly.tlog"), "--timeout",
            "180", "--ready-timeout", "90"]
    proc = subprocess.Popen(argv, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    lines: list[str] = []
    try:
        with observing(sitl, connect_timeout_s=60.0) as obs:
            assert proc.stdout is not None
            deadline = time.monotonic() + 150.0
            while time.monotonic() < deadline:
                line = proc.stdout.readline().decode(errors="replace")
                if not line:
                    break
                lines.append(line)
                if "armed, mission started" in line:
                    break
            assert any("armed, mission started" in x for x in lines), "".join(lines)
            # fly a while (airborne, on the route), then Ctrl-C
            assert obs.wait_for(lambda o: len(o.track()) > 0 and o.track()[-1].rel_alt_m > 40.0,
                                60.0), "".join(lines)
            time.sleep(3.0)
            proc.send_signal(signal.SIGINT)
            out, _ = proc.communicate(timeout=60.0)
            lines.append(out.decode(errors="replace"))
            text = "".join(lines)
            assert proc.returncode == 130, text
            held = re.search(r"interrupted: the vehicle holds at \((-?\d+), (-?\d+)\) m", text)
            assert held is not None, text
            centre = (float(held.group(1)), float(held.group(2)))
            radius = float(re.findall(r"radius (\d+) m", text)[-1])
            # one orbit of the plane in vehicle time, at the SITL's speed-up
            orbit_wall_s = 2 * math.pi * radius / 20.0 / SPEEDUP
            n0 = len(obs.track())
            time.sleep(1.5 * orbit_wall_s)
            samples = obs.track()[n0:]
            modes = obs.mode_log()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert modes and modes[-1] == _PLANE_GUIDED, modes
    frame = frame_for_world(load_world(WORLD))
    pts = [frame.to_local(s.lat_deg, s.lon_deg) for s in samples]
    assert len(pts) > 10
    settled = pts[len(pts) // 3:]
    dists = [math.dist(p, centre) for p in settled]
    # ArduPlane loiters at the commanded radius, or WP_LOITER_RAD where it ignores param3
    assert max(dists) < 2.5 * radius, (centre, radius, dists)
    judgement = judge_track(samples, load_world(WORLD), min_alt_m=5.0)
    assert not judgement.entered, judgement.summary()
