"""``companion fly`` on real ArduPlane through the project's fault relay, 10 % loss each way.

The SITL's SERIAL0 is a UDP client sending to the relay (``--serial0 udpclient:...``); the
relay drops 10 % of the datagrams each way (seeded) and forwards to the companion. The
judgement is the autopilot's own positions on SERIAL1 (TCP, not through the relay).

Speed-up 5: one lost message costs the companion 0.25-1.5 s of wall time (its retry timers),
which at 5x is 1.25-7.5 s of vehicle time — the same order as the 8 s the autopilot
gives an upload, and 30-170 m of flight at 22 m/s, against a 1.5 km sensor range.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.faults.relay import Faults, Relay
from tests.integration.conftest import free_udp_port
from tests.real_autopilot.conftest import StartArduPilot
from tests.real_autopilot.flying import assert_clean_flight, fly_and_judge
from tests.real_autopilot.sitl import ArduPilotKind

pytestmark = [pytest.mark.real_autopilot, pytest.mark.sitl, pytest.mark.timeout(300)]

LOSS = 0.10
SPEEDUP = 5


def test_arduplane_popup_through_the_fault_relay(ardupilot: StartArduPilot,
                                                 tmp_path: Path) -> None:
    companion_port = free_udp_port()
    with Relay(forward=("127.0.0.1", companion_port), a2b=Faults(drop=LOSS),
               b2a=Faults(drop=LOSS), seed=17) as relay:
        sitl = ardupilot(ArduPilotKind.PLANE, speedup=SPEEDUP,
                         serial0=f"udpclient:127.0.0.1:{relay.listen_address[1]}")
        result = fly_and_judge(sitl, tmp_path, "real_plane_popup", "fixed_wing_short_sensor",
                               timeout_s=200.0, url=f"udpin:127.0.0.1:{companion_port}")
        stats = relay.stats()
    assert_clean_flight(result, goal_radius_m=75.0)
    assert result.conflicts(), result.text
    # the relay really dropped about 10 % each way (the companion sends only ~100
    # datagrams: there the binomial spread is wide)
    a2b, b2a = stats.a2b, stats.b2a
    assert a2b.received > 1000 and 0.07 < a2b.dropped / a2b.received < 0.13, stats.as_dict()
    assert b2a.received > 50 and 0 < b2a.dropped / b2a.received < 0.25, stats.as_dict()
    print("\n" + result.summary(f"ArduPlane real_plane_popup, {LOSS:.0%} loss each way")
          + f"; relay {stats.as_dict()}")
