"""``companion status`` / ``abort`` / ``upload``'s placement check against real ArduPilot.

The mode numbers, the DO_LAND_START refusal and the HOME_POSITION the CLI relies on, from
the real autopilot (skipped, naming the variable, without ``ARDU*_SITL``). SERIAL0 is a
UDP client to a free port, so each ``companion`` process connects afresh.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

from tests.integration.conftest import REPO, free_udp_port
from tests.real_autopilot.conftest import StartArduPilot
from tests.real_autopilot.sitl import HOME, ArduPilotKind

pytestmark = [pytest.mark.real_autopilot, pytest.mark.timeout(240)]

WORLD = str(REPO / "configs" / "worlds" / "default.yaml")


def _companion(*args: str, timeout_s: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "companion", *args], cwd=str(REPO),
                          capture_output=True, text=True, timeout=timeout_s, check=False)


@pytest.mark.parametrize(("kind", "hold", "land_rc"), [
    (ArduPilotKind.PLANE, "LOITER", 6),   # no landing sequence in the mission: FAILED
    (ArduPilotKind.COPTER, "LOITER", 0),  # ArduCopter LAND mode
])
def test_status_abort_and_placement_on_real_ardupilot(
        ardupilot: StartArduPilot, kind: ArduPilotKind, hold: str, land_rc: int,
        tmp_path: object) -> None:
    port = free_udp_port()
    ardupilot(kind, speedup=5, serial0=f"udpclient:127.0.0.1:{port}")
    url = f"udpin:127.0.0.1:{port}"
    tlog = f"{tmp_path}/x.tlog"
    st = _companion("status", "--connect", url, "--wait", "20", "--tlog", tlog)
    assert st.returncode == 0, st.stderr
    boot = "MANUAL" if kind is ArduPilotKind.PLANE else "STABILIZE"
    assert f"mode {boot} (custom_mode 0); disarmed" in st.stdout, st.stdout
    assert f"home: {HOME.lat_deg:.3f}" in st.stdout, st.stdout  # at --home
    for action, mode in (("hold", hold), ("rtl", "RTL")):
        ab = _companion("abort", action, "--connect", url, "--tlog", tlog)
        assert ab.returncode == 0, ab.stdout + ab.stderr
        assert ab.stdout.splitlines()[-1] == f"{action}: confirmed, the heartbeat reports {mode}"
    land = _companion("abort", "land", "--connect", url, "--tlog", tlog)
    assert land.returncode == land_rc, land.stdout + land.stderr
    if land_rc:
        assert "MAV_RESULT_FAILED (4)" in land.stderr
    # the default world is placed in Zurich; this vehicle is at Canberra
    up = _companion("upload", WORLD, "--connect", url, "--tlog", tlog)
    assert up.returncode == 4, up.stdout + up.stderr
    km = float(up.stderr.split(" km outside the bounds")[0].rsplit(" ", 1)[1])
    assert 16_400 < km < 16_600, up.stderr
