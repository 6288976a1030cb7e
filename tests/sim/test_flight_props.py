"""Property: simulated flights never enter an obstacle when the sensor range leaves room.

Hypothesis draws a world (pop-up, completely unknown, or a goal ringed by unknown
obstacles), the airframe, the autopilot flavour, the SITL speed-up and the link's faults
(loss up to 20 %, one-way latency up to 3 s of vehicle time, lost ACKs, rejected uploads,
at most ``B`` command attempts or position reports lost in a row). Each flight is the
companion's own controller (:mod:`companion.flight_controller`) against the simulated
vehicle (:mod:`tests.sim.flight`). Asserted, from the ground truth:

* whenever the room condition of :mod:`tests.sim.room` holds
  (``R >= r_safe + V (T_sense + B T_cmd + L) + D_stop``), the track never enters the real
  outline of any obstacle, known or unknown;
* in a world where the goal is enclosed (no path exists) the vehicle holds clear: it never
  enters an obstacle and the controller does not claim the goal;
* the controller never claims the goal when the vehicle did not get there.

Example counts: 6 per run (CI and default profiles; the ``ci`` profile derandomizes),
300 with ``HYPOTHESIS_PROFILE=thorough`` (300 passed in 292 s on 18 Dec 2026; on 1c8031e it
found the seed-2 flight pinned below, after 7 min; on c44b5e3 seed 8380, pinned below; 300
passed in 637 s on 23 Dec 2026, 7f20be9). A
flight costs 0.2-3 s of CPU (most of it in the controller), hence the modest count and the
long timeout.
"""

from __future__ import annotations

import os
from dataclasses import replace

import pytest
from hypothesis import HealthCheck, event, example, given, note, settings
from hypothesis import strategies as st

from companion.flight_events import FinishReason
from sitl_stub.flavour import Flavour
from tests.sim.channel import LinkFaults
from tests.sim.controller import companion_controller
from tests.sim.flight import Airframe, Scenario, fly_scenario
from tests.sim.room import room
from tests.sim.worlds import WorldKind, scale_for

EXAMPLES = 300 if os.environ.get("HYPOTHESIS_PROFILE") == "thorough" else 6
SENSE_PERIOD_S = 0.2


@st.composite
def scenarios(draw: st.DrawFn) -> Scenario:
    base = draw(st.floats(0.0, 1.5))
    faults = LinkFaults(
        loss=draw(st.floats(0.0, 0.2)),
        base_latency_s=base,
        jitter_s=draw(st.floats(0.0, 3.0 - base)),
        ack_loss=draw(st.floats(0.0, 0.2)),
        reject=draw(st.sampled_from([0.0, 0.0, 0.1])),
        max_burst=draw(st.integers(0, 3)),
    )
    return Scenario(
        seed=draw(st.integers(0, 10_000)),
        kind=draw(st.sampled_from([WorldKind.POPUP, WorldKind.POPUP, WorldKind.UNKNOWN,
                                   WorldKind.UNKNOWN, WorldKind.ENCLOSED])),
        airframe=draw(st.sampled_from(list(Airframe))),
        flavour=draw(st.sampled_from(list(Flavour))),
        faults=faults,
        speedup=draw(st.sampled_from([1.0, 1.0, 1.0, 5.0])),
    )


@pytest.mark.timeout(1800)
@settings(max_examples=EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(sc=scenarios())
# found by the thorough profile: the mission's way back to its hold place (a chord from the
# end of the route, never checked) crossed unknown_obstacles[8]; 0.1 m into its real outline
@example(sc=Scenario(seed=10000, kind=WorldKind.ENCLOSED, airframe=Airframe.MULTIROTOR,
                     flavour=Flavour.ARDUPILOT, speedup=5.0,
                     faults=LinkFaults(base_latency_s=1.078125, jitter_s=0.203125,
                                       max_burst=0)))
# found by the thorough profile on 1c8031e: a plane resumed from a hold onto a partial route's
# last item tracked the leg from where it took the item (not the route's leg), overshot that
# short leg's line, passed 48 m off the item and turned onto the end loiter from there: 31 m
# into unknown_obstacles[2]. The controller now measures that leg (and the loiter's turn)
@example(sc=Scenario(seed=2, kind=WorldKind.UNKNOWN, airframe=Airframe.FIXED_WING,
                     flavour=Flavour.ARDUPILOT, speedup=5.0,
                     faults=LinkFaults(loss=0.10066284479330607,
                                       base_latency_s=1.4380364580581029, jitter_s=0.296875,
                                       ack_loss=0.125, max_burst=1)))
# found by the thorough profile on c44b5e3 (failing on 1c8031e too): an enclosed goal, x1.
# A transition route uploaded (21 s) while the plane circled its old mission's loiter was
# made current at once; by the time it took effect the plane had turned 60 degrees further
# round, and the way onto the item from there crossed an obstacle 118 m ahead (the hold's
# orbit, too late, went 46 m into it). A set-current from an orbit now waits for the moment
# its way is clear from every pose until the command lands (companion.vehicle_motion)
@example(sc=Scenario(seed=8380, kind=WorldKind.ENCLOSED, airframe=Airframe.FIXED_WING,
                     flavour=Flavour.ARDUPILOT, speedup=1.0,
                     faults=LinkFaults(base_latency_s=1.2528894832392137, jitter_s=0.75,
                                       max_burst=0)))
# flight 103 of bench.sim_flights (found while fixing the above): a transition planned before
# a 40 s upload was made current 800 m on, 16 m short of a margin, 32 m into the obstacle
# after the hold. Every accepted route is now judged from where the vehicle will be
@example(sc=Scenario(seed=103, kind=WorldKind.ENCLOSED, airframe=Airframe.FIXED_WING,
                     flavour=Flavour.ARDUPILOT, speedup=1.0,
                     faults=LinkFaults(loss=0.042980333699412676,
                                       base_latency_s=1.1023293638780092,
                                       jitter_s=0.14809036249236576,
                                       ack_loss=0.1205486472534279, reject=0.1, max_burst=3)))
# flight 10 of bench.sim_flights: a hold commanded just after a resume was taken as done from
# a late report of the old hold; the plane flew its mission 15 m into an obstacle while the
# controller counted it held (fixed in both shells: only reports sent after the command
# count; and the controller judges the mission again when reports show it flies it)
@example(sc=Scenario(seed=10, kind=WorldKind.UNKNOWN, airframe=Airframe.FIXED_WING,
                     flavour=Flavour.ARDUPILOT, speedup=1.0,
                     faults=LinkFaults(loss=0.16266425027146403,
                                       base_latency_s=0.3091473482092526,
                                       jitter_s=2.2161563016419734,
                                       ack_loss=0.13069450678023517, reject=0.1,
                                       max_burst=3)))
# found by a random draw in an idle clean-clone CI run on 24 Dec (on ab6450e too): an item
# not made current on ArduPilot; the plane flew its cached item, then the new mission's
# next seq, the end loiter, whose tangent point it never flew: it met the circle from
# inside against its direction and swung 580 m from its centre, 104 m into
# unknown_obstacles[19], while the controller checked nothing past the route's end. The
# way onto a loiter is now flown by mission.orbit_capture, and the cached item is kept
@example(sc=Scenario(seed=642, kind=WorldKind.ENCLOSED, airframe=Airframe.FIXED_WING,
                     flavour=Flavour.ARDUPILOT, speedup=5.0,
                     faults=LinkFaults(loss=0.0627, base_latency_s=1.3245, ack_loss=0.0238,
                                       max_burst=3)))
# found by the thorough profile on 33555c1 (the same on c6da862): an enclosed goal, x1,
# 1.2 s latency. In a pocket no orbit tangent to the plane's course was clear; the least-bad
# one took it 63 m into unknown_obstacles[10], while orbits clear of the inflated outlines
# were centred 50 m from it. mission.hold_place now tries orbits off the course's tangent
# whose capture (mission.orbit_capture) is checked from the plane's poses
@example(sc=Scenario(seed=0, kind=WorldKind.ENCLOSED, airframe=Airframe.FIXED_WING,
                     flavour=Flavour.ARDUPILOT, speedup=1.0,
                     faults=LinkFaults(base_latency_s=1.1796875, reject=0.1, max_burst=0)))
def test_no_obstacle_entered_when_the_sensor_leaves_room(sc: Scenario) -> None:
    event(sc.kind.value)
    fly_and_judge(sc)


def fly_and_judge(sc: Scenario) -> None:
    """Fly ``sc`` and assert the properties of the module notes from the ground truth."""
    vehicle = sc.vehicle()
    r = room(vehicle, sc.faults, r_safe_m=scale_for(vehicle).r_safe_m, speedup=sc.speedup,
             sense_period_s=SENSE_PERIOD_S)
    event(f"room {'ok' if r.ok else 'short'}")
    out = fly_scenario(sc, companion_controller, sense_period_s=SENSE_PERIOD_S)
    note(f"{sc}\nroom needed {r.needed_m:.0f} m of R = {r.sensor_range_m:.0f} m; "
         f"finish {out.finish} {out.finish_message!r}; clearance {out.clearance}; "
         f"states {out.states[:20]}; warnings {out.warnings[:8]}")
    if out.finish is FinishReason.GOAL_REACHED:
        assert out.reached_goal, "the controller claimed the goal; the vehicle never got there"
    if r.ok:
        assert not out.entered, (
            f"entered {out.clearance.label} by {out.clearance.intrusion_m:.1f} m")
    if sc.kind is WorldKind.ENCLOSED:
        assert not out.reached_goal
        assert out.finish is not FinishReason.GOAL_REACHED


RANGE_EXAMPLES = 100 if os.environ.get("HYPOTHESIS_PROFILE") == "thorough" else 3


@pytest.mark.timeout(1200)
@settings(max_examples=RANGE_EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(sc=scenarios())
def test_range_sensed_flights_never_enter_an_obstacle_they_had_room_for(sc: Scenario) -> None:
    """The same property with obstacles fitted to a range sensor's sweeps (issue 16.3): the
    multirotor (the profile OBSTACLE_DISTANCE's 655 m suits), the controller never told the
    unknown obstacles. Judged against the ground truth, as above."""
    fly_and_judge(replace(sc, airframe=Airframe.MULTIROTOR, range_sensing=True))
