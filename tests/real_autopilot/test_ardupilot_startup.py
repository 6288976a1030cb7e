"""Real ArduPilot start-up, seen from an independent link (what the stub copies).

The SITL waits for a client on SERIAL0; positions are 0/0 until the EKF has an origin
(never recorded by the observer) and then real, at the ``--home`` given.
"""

from __future__ import annotations

import math
import socket

import pytest

from tests.real_autopilot.conftest import StartArduPilot
from tests.real_autopilot.sitl import HOME, ArduPilotKind, observing

pytestmark = [pytest.mark.real_autopilot, pytest.mark.sitl, pytest.mark.timeout(90)]


@pytest.mark.parametrize("kind", [ArduPilotKind.PLANE, ArduPilotKind.COPTER])
def test_position_reported_at_home_once_the_ekf_has_an_origin(
        ardupilot: StartArduPilot, kind: ArduPilotKind) -> None:
    sitl = ardupilot(kind, speedup=10)
    # the simulation starts only once SERIAL0 has a client
    with socket.create_connection(("127.0.0.1", sitl.lease.serial0_port), timeout=5.0), \
            observing(sitl) as obs:
        assert obs.wait_for(lambda o: len(o.track()) >= 5, timeout_s=60.0), (
            f"no non-zero GLOBAL_POSITION_INT on SERIAL1 within 60 s; texts {obs.text_log()}")
        first = obs.track()[0]
        # at home: within 5 m (1 deg latitude ~ 111 km)
        d_m = math.hypot((first.lat_deg - HOME.lat_deg) * 111_320.0,
                         (first.lon_deg - HOME.lon_deg) * 111_320.0
                         * math.cos(math.radians(HOME.lat_deg)))
        assert d_m < 5.0, (first, d_m)
        assert obs.mav_type == (1 if kind is ArduPilotKind.PLANE else 2)
