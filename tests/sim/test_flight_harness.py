"""The harness itself, flown with a blind controller: deterministic, fast, and its ground
truth catches a flight into a pop-up obstacle."""

from __future__ import annotations

import numpy as np
import pytest

from sitl_stub.flavour import Flavour
from tests.sim.channel import LinkFaults
from tests.sim.flight import Airframe, Scenario, fly_scenario
from tests.sim.naive import BlindController
from tests.sim.worlds import WorldKind, draw_world

FAULTS = LinkFaults(loss=0.1, base_latency_s=0.5, jitter_s=1.5, ack_loss=0.1)


def test_same_scenario_same_flight() -> None:
    sc = Scenario(3, WorldKind.POPUP, Airframe.FIXED_WING, Flavour.ARDUPILOT, FAULTS)
    a, b = fly_scenario(sc, BlindController), fly_scenario(sc, BlindController)
    assert np.array_equal(a.track_m, b.track_m)
    assert (a.clearance, a.states, a.uploads) == (b.clearance, b.states, b.uploads)


@pytest.mark.parametrize("airframe", list(Airframe))
@pytest.mark.parametrize("flavour", list(Flavour))
def test_blind_flight_enters_the_popup_and_the_harness_says_so(airframe: Airframe,
                                                               flavour: Flavour) -> None:
    sc = Scenario(0, WorldKind.POPUP, airframe, flavour, FAULTS)
    out = fly_scenario(sc, BlindController)
    assert out.reached_goal
    assert out.entered and out.clearance.label.startswith("unknown_obstacles")
    assert out.cpu_s < 2.0  # well under a second on an idle core; headroom for a busy one


def test_worlds_are_seeded_and_popups_lie_out_of_range_of_the_start() -> None:
    w1 = draw_world(5, WorldKind.POPUP, Airframe.FIXED_WING.profile)
    w2 = draw_world(5, WorldKind.POPUP, Airframe.FIXED_WING.profile)
    assert w1 == w2 and w1.unknown_obstacles
    r = Airframe.FIXED_WING.profile.sensor_range_m
    for o in w1.unknown_obstacles:
        e = o.ellipse
        assert np.hypot(e.cx_m - w1.start_m[0], e.cy_m - w1.start_m[1]) - e.a_m > r
