"""Simulated flights that must reach their goal: progress, not only safety.

Each is a flight of ``bench.sim_flights`` that once ran out of time although the world had a
way to the goal, pinned with the fault draw it had (so it stays the same flight when the
benchmark's scenario draw changes).
"""

from __future__ import annotations

from sitl_stub.flavour import Flavour
from tests.sim.channel import LinkFaults
from tests.sim.controller import companion_controller
from tests.sim.flight import Airframe, Scenario, fly_scenario
from tests.sim.worlds import WorldKind

SENSE_PERIOD_S = 0.2


def test_a_plane_circling_the_loiter_it_loaded_is_judged_from_it_through_later_uploads() -> None:
    """Flight 10 (ArduPlane, completely unknown world, 16 % loss, up to 2.5 s latency:
    uploads of 10 items took 22-30 s). The plane circled the end loiter of a mission it had
    taken; the transitions uploaded meanwhile were each judged from the loiter of the last
    mission accepted, one the plane never flew. So none was "from the vehicle's orbit",
    none waited for the moment of the orbit when the way onto it is clear, each was
    dropped ("not made current ... replanning from there") and planned again, and the
    flight ran out of time 650 m from the goal after 1,038 s. ArduPilot flies the item it
    loaded, from whichever mission it took it from."""
    sc = Scenario(seed=10, kind=WorldKind.UNKNOWN, airframe=Airframe.FIXED_WING,
                  flavour=Flavour.ARDUPILOT, speedup=1.0,
                  faults=LinkFaults(loss=0.16266425027146403, base_latency_s=0.3091473482092526,
                                    jitter_s=2.2161563016419734,
                                    ack_loss=0.13069450678023517, reject=0.1, max_burst=3))
    out = fly_scenario(sc, companion_controller, sense_period_s=SENSE_PERIOD_S)
    assert not out.entered, f"entered {out.clearance.label}"
    assert out.reached_goal, f"goal not reached: {out.finish} {out.finish_message!r}"


def test_a_popup_route_shortened_for_a_lossy_link_is_flown_on_to_the_goal() -> None:
    """Flight 864 (PX4 plane, pop-up world, 15 % loss: uploads acknowledged after 4-9 s).
    After three attempts at a conflict replan the upload kept only its first two legs, which
    ended in a loiter short of the goal. Nothing planned on from there, and the plane
    orbited that loiter for 850 s to the end of the flight. (Real PX4 SITL did the same on a
    busy machine: 1 km from the goal for 90 s, until the test's time ran out.)"""
    sc = Scenario(seed=864, kind=WorldKind.POPUP, airframe=Airframe.FIXED_WING,
                  flavour=Flavour.PX4, speedup=1.0,
                  faults=LinkFaults(loss=0.1536804998435316, base_latency_s=0.29663692954735243,
                                    jitter_s=0.23868751486831505,
                                    ack_loss=0.026069474734779143, max_burst=3))
    out = fly_scenario(sc, companion_controller, sense_period_s=SENSE_PERIOD_S)
    assert not out.entered, f"entered {out.clearance.label}"
    assert out.reached_goal, f"goal not reached: {out.finish} {out.finish_message!r}"
