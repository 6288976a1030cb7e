"""Simulated flights with ADS-B traffic (issue 16.5): the companion keeps its separation.

Each flight is judged from the ground truth (:mod:`tests.sim.traffic`): the true closest
approach of every aircraft to the true track, the goal reached, no obstacle entered. Every
encounter is timed to meet the vehicle on its first route, and the same flight flown
without traffic shows that the conflict was real (the aircraft would have passed within the
protection radius), so that the hold asserted is one that was needed.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import pytest

from companion.flight_controller import FlightController
from companion.flight_events import FinishReason
from mission.world import World
from sitl_stub.flavour import Flavour
from tests.sim.channel import LinkFaults
from tests.sim.controller import companion_controller
from tests.sim.flight import Airframe, FlightInputs, FlightOutcome, Scenario, fly_world
from tests.sim.traffic import (
    Aircraft,
    closest_approach,
    initial_route,
    route_point,
    timed_aircraft,
)
from tests.sim.worlds import WorldKind, draw_world

#: a link with some loss and latency (vehicle seconds)
LOSSY = LinkFaults(loss=0.08, base_latency_s=0.2, jitter_s=0.6, ack_loss=0.05, max_burst=3)
COMBOS = [(Airframe.MULTIROTOR, Flavour.PX4), (Airframe.MULTIROTOR, Flavour.ARDUPILOT),
          (Airframe.FIXED_WING, Flavour.PX4), (Airframe.FIXED_WING, Flavour.ARDUPILOT)]
IDS = [f"{a.value}-{f.value}" for a, f in COMBOS]


def open_world(airframe: Airframe, *, seed: int = 1, known: bool = False) -> World:
    """The pop-up world ``seed`` of the airframe's scale without its unknown obstacles (and,
    unless ``known``, without the known ones either)."""
    w = draw_world(seed, WorldKind.POPUP, airframe.profile)
    return replace(w, unknown_obstacles=(), obstacles=w.obstacles if known else ())


def meeting(world: World, airframe: Airframe, frac: float, icao: int, *, relative_deg: float,
            speed_mps: float, alt_offset_m: float = 0.0, **kw: float) -> Aircraft:
    """An aircraft timed to pass the point ``frac`` of the way along the first route when
    the vehicle, at cruise speed from the launch, would be there."""
    p, course, along = route_point(initial_route(world), frac)
    v = airframe.profile
    return timed_aircraft(icao, p, course, along / v.cruise_speed_mps,
                          relative_deg=relative_deg, speed_mps=speed_mps,
                          rel_alt_m=v.altitude_m + alt_offset_m, **kw)


def fly(airframe: Airframe, flavour: Flavour, world: World, traffic: tuple[Aircraft, ...], *,
        faults: LinkFaults | None = None, seed: int = 1) -> tuple[FlightOutcome, float]:
    """The flight, and the smallest true separation the same flight without traffic would
    have had from the same aircraft (the conflict was real when that is below protection)."""
    sc = Scenario(seed=seed, kind=WorldKind.POPUP, airframe=airframe, flavour=flavour,
                  faults=faults or LinkFaults(), traffic=traffic)
    out = fly_world(sc, world, companion_controller)
    base = fly_world(replace(sc, traffic=()), world, companion_controller)
    alt = airframe.profile.altitude_m
    flight = base.track_m - [base.launch_s, 0.0, 0.0]
    unavoided = min(closest_approach(a, flight, own_rel_alt_m=alt).min_m for a in traffic)
    return out, unavoided


def assert_kept_apart(out: FlightOutcome, unavoided_m: float, *,
                      protection_m: float | None = None) -> None:
    """The conflict was real, the companion stepped aside, kept its separation and flew on
    to the goal without entering an obstacle."""
    prot = protection_m or out.scenario.airframe.profile.traffic_protection_m
    assert unavoided_m < prot, f"not a real conflict: {unavoided_m:.0f} m without avoidance"
    assert out.traffic_holds >= 1, f"no traffic hold; states {out.states}"
    assert out.min_traffic_m >= prot, (
        f"true separation {out.min_traffic_m:.0f} m < {prot:.0f} m: {out.traffic}; "
        f"{out.warnings[:6]}")
    assert out.reached_goal, f"goal not reached: {out.finish} {out.finish_message!r}"
    assert not out.entered, f"entered {out.clearance.label}"


@pytest.mark.parametrize(("airframe", "flavour"), COMBOS, ids=IDS)
def test_crossing_traffic_timed_to_meet_the_vehicle_is_stepped_aside_from(
        airframe: Airframe, flavour: Flavour) -> None:
    """An aircraft at 60 m/s crosses the route at 90 degrees halfway along, when the
    vehicle would be there (over a lossy link: 8 % loss, up to 0.8 s latency)."""
    w = open_world(airframe)
    a = meeting(w, airframe, 0.5, 0xC0FFEE, relative_deg=90.0, speed_mps=60.0)
    out, unavoided = fly(airframe, flavour, w, (a,), faults=LOSSY)
    assert_kept_apart(out, unavoided)


@pytest.mark.parametrize(("airframe", "flavour"), COMBOS, ids=IDS)
def test_head_on_traffic_along_the_route_is_stepped_aside_from(
        airframe: Airframe, flavour: Flavour) -> None:
    """An aircraft at 80 m/s flies down the route towards the vehicle, meeting it 40 % of
    the way along: the vehicle has to leave the route, not just stop on it."""
    w = open_world(airframe)
    a = meeting(w, airframe, 0.4, 0xBEEF01, relative_deg=180.0, speed_mps=80.0)
    out, unavoided = fly(airframe, flavour, w, (a,))
    assert_kept_apart(out, unavoided)


@pytest.mark.parametrize(("airframe", "flavour"), COMBOS, ids=IDS)
def test_traffic_overtaking_from_behind_on_the_same_line_is_stepped_aside_from(
        airframe: Airframe, flavour: Flavour) -> None:
    """An aircraft three times our speed (at least 30 m/s) on our own course catches the
    vehicle 60 % of the way along its route."""
    w = open_world(airframe)
    speed = max(30.0, 3.0 * airframe.profile.cruise_speed_mps)
    a = meeting(w, airframe, 0.6, 0xABC123, relative_deg=0.0, speed_mps=speed)
    out, unavoided = fly(airframe, flavour, w, (a,))
    assert_kept_apart(out, unavoided)


@pytest.mark.parametrize(("airframe", "flavour"), [COMBOS[0], COMBOS[3]],
                         ids=[IDS[0], IDS[3]])
def test_crossing_traffic_among_known_obstacles(airframe: Airframe, flavour: Flavour) -> None:
    """Crossing traffic over a world with known obstacles (pop-up world 3's, its unknown
    ones dropped): the step aside must keep clear of the obstacles too."""
    w = open_world(airframe, seed=3, known=True)
    assert w.obstacles
    a = meeting(w, airframe, 0.45, 0xD00D01, relative_deg=-75.0, speed_mps=50.0)
    out, unavoided = fly(airframe, flavour, w, (a,))
    assert_kept_apart(out, unavoided)


@pytest.mark.parametrize(("airframe", "flavour"), [COMBOS[0], COMBOS[2]],
                         ids=[IDS[0], IDS[2]])
def test_a_track_gone_silent_after_passing_does_not_hold_the_vehicle_for_ever(
        airframe: Airframe, flavour: Flavour) -> None:
    """A head-on aircraft stops transmitting 5 s after it passed the point where it would
    have met the vehicle (out of range, transponder off): its track goes stale and is
    dropped, and the vehicle flies on to the goal rather than waiting for it to be heard
    clear. The track is gone by the end (the companion's own map)."""
    w = open_world(airframe)
    v = airframe.profile
    p, course, along = route_point(initial_route(w), 0.4)
    at = along / v.cruise_speed_mps
    a = timed_aircraft(0x5AA1E0, p, course, at, relative_deg=180.0, speed_mps=60.0,
                       rel_alt_m=v.altitude_m, silent_after_s=at + 5.0)
    built: list[FlightController] = []

    def factory(inputs: FlightInputs) -> FlightController:
        built.append(companion_controller(inputs))
        return built[-1]
    sc = Scenario(seed=1, kind=WorldKind.POPUP, airframe=airframe, flavour=flavour,
                  traffic=(a,))
    out = fly_world(sc, w, factory)
    base = fly_world(replace(sc, traffic=()), w, companion_controller)
    unavoided = closest_approach(a, base.track_m - [base.launch_s, 0.0, 0.0],
                                 own_rel_alt_m=v.altitude_m).min_m
    assert_kept_apart(out, unavoided)
    ctrl = built[0]
    assert len(ctrl.traffic.map) == 0, "the silent track was never dropped"
    log = ctrl.report.traffic[0]
    assert log.points[-1].boot_s - out.launch_s <= at + 5.0 + 1.0  # heard until it fell silent
    assert all(asked < at + 5.0 + v.traffic_stale_s for asked, _ok in out.traffic_hold_times_s)


@pytest.mark.parametrize(("airframe", "flavour"), [COMBOS[1], COMBOS[2]],
                         ids=[IDS[1], IDS[2]])
def test_five_aircraft_at_once(airframe: Airframe, flavour: Flavour) -> None:
    """Five aircraft over the route: crossing from either side, head-on, overtaking and
    one crossing 50 m above (inside the band), at 30 to 90 m/s, meeting the vehicle
    between a quarter and three quarters of the way."""
    w = open_world(airframe)
    fast = max(30.0, 2.5 * airframe.profile.cruise_speed_mps)
    traffic = (
        meeting(w, airframe, 0.25, 0xA00001, relative_deg=80.0, speed_mps=45.0),
        meeting(w, airframe, 0.4, 0xA00002, relative_deg=-110.0, speed_mps=70.0),
        meeting(w, airframe, 0.5, 0xA00003, relative_deg=180.0, speed_mps=90.0),
        meeting(w, airframe, 0.65, 0xA00004, relative_deg=0.0, speed_mps=fast),
        meeting(w, airframe, 0.75, 0xA00005, relative_deg=95.0, speed_mps=30.0,
                alt_offset_m=50.0),
    )
    out, unavoided = fly(airframe, flavour, w, traffic, faults=LOSSY, seed=2)
    assert_kept_apart(out, unavoided)
    assert len(out.traffic) == 5


@pytest.mark.parametrize(("airframe", "flavour"), [COMBOS[0], COMBOS[3]],
                         ids=[IDS[0], IDS[3]])
def test_traffic_400_m_above_is_outside_the_band_and_causes_no_hold(
        airframe: Airframe, flavour: Flavour) -> None:
    """The crossing of the first test, 400 m above us (the band is +-100 m): it passes
    right over the vehicle, and the companion flies on."""
    w = open_world(airframe)
    a = meeting(w, airframe, 0.5, 0xC0FFEE, relative_deg=90.0, speed_mps=60.0,
                alt_offset_m=400.0)
    sc = Scenario(seed=1, kind=WorldKind.POPUP, airframe=airframe, flavour=flavour,
                  traffic=(a,))
    out = fly_world(sc, w, companion_controller)
    assert out.traffic_holds == 0 and out.holds == 0, out.warnings
    assert out.traffic[0].vertical_m == pytest.approx(400.0)
    assert out.min_traffic_m < airframe.profile.traffic_protection_m  # it did pass over
    assert out.reached_goal, f"goal not reached: {out.finish} {out.finish_message!r}"
    assert math.isclose(out.detour_ratio, 1.0, abs_tol=0.02), out.detour_ratio


def assert_resumed_and_never_stood_down(out: FlightOutcome, resumes: int) -> None:
    """The flight resumed from a hold at least ``resumes`` times, never entered an obstacle
    and never stood down: it reached the goal or was still flying when the simulation's
    time ran out."""
    assert out.finish in (None, FinishReason.GOAL_REACHED), \
        f"{out.finish} {out.finish_message!r}"
    assert not out.entered
    done = sum(1 for a, b in itertools.pairwise(out.states)
               if a.endswith(":holding") and b.endswith(":flying"))
    assert out.traffic_holds >= 1 and done >= resumes, (out.traffic_holds, out.states)


def test_a_hold_stepped_aside_to_is_not_resumed_from_while_its_command_may_still_land() -> None:
    """Held-out traffic flight 108 (ArduCopter, five turning aircraft): a traffic hold was
    accepted and, the way onto the route being clear 0.2 s later, resumed from at once; a
    DO_REPOSITION resend still on the link landed after MISSION_START and put the copter
    back in the hold, which the companion then took for a pilot's and stood down.

    The five aircraft circle for ever near the route. Kept apart from both futures of a
    turning track (on round its circle, or rolled out straight), the copter resumes and
    steps aside again and again (87 steps aside, 21 resumes) and does not reach its goal within the
    simulation's time: the planners do not route round traffic (docs/traffic.md). What
    this flight pins is the resume: never taken for a pilot's hold."""
    w = open_world(Airframe.MULTIROTOR, seed=108)
    traffic = (
        Aircraft(10551296, (1478.1784855310111, 1532.9559536256497), 189.23627140723056,
                 326.5393684020074, 26.042937394323566, 0.5184714930733776,
                 turn_deg_s=-1.849173023959403, appear_s=-194.74499186530812),
        Aircraft(10551297, (1393.46777712649, 1434.5098861569652), 183.1523524052554,
                 269.80829548982877, 93.59904980095064, 74.87333219005656,
                 turn_deg_s=1.0439073537731434, appear_s=76.3136609733854),
        Aircraft(10551298, (821.2085072324787, 769.4620338294874), 93.55507201357139,
                 221.45980184766822, 110.30417474834427, 71.02497838786536,
                 turn_deg_s=-1.1449861977926477, appear_s=2.8966719773560214),
        Aircraft(10551299, (1353.707172109845, 1388.302325415383), 134.22818330120606,
                 272.2747318993455, 45.29678282935653, 83.14887385737701,
                 turn_deg_s=-1.0094707448417215, appear_s=-86.53804722055781),
        Aircraft(10551300, (492.2910293439147, 387.2124596054223), 47.77204908420976,
                 257.118812449124, 45.58218686514526, -11.856779806234002,
                 turn_deg_s=1.9806975774379463, appear_s=-171.6118964378637),
    )
    faults = LinkFaults(loss=0.03408628501602129, base_latency_s=0.09382335832983407,
                        jitter_s=0.5977673918369374, ack_loss=0.0743238791974196, max_burst=3)
    sc = Scenario(seed=108, kind=WorldKind.POPUP, airframe=Airframe.MULTIROTOR,
                  flavour=Flavour.ARDUPILOT, faults=faults, traffic=traffic)
    assert_resumed_and_never_stood_down(fly_world(sc, w, companion_controller), 5)


def test_a_traffic_hold_during_a_resume_is_no_pilot_taking_over() -> None:
    """Held-out traffic flight 150 (ArduPlane, known obstacles, three turning aircraft): a
    traffic hold was asked for while a resume ran and accepted 0.6 s before the resume's
    answer; that answer took the plane for out of every hold, and the plane in the new
    one was taken for a pilot's (the companion stood down). The wait after a traffic hold
    alone keeps this flight's resume out of the way too; the rule itself is pinned in
    tests/unit/companion/test_flight_controller.py. Its aircraft circle for ever near the
    route too: kept apart from both futures of each (and velocities reported with noise),
    the plane no longer reaches its goal within the simulation's time (58 steps aside, 14
    resumes; as flight 108)."""

    w = open_world(Airframe.FIXED_WING, seed=150, known=True)
    traffic = (
        Aircraft(10551296, (2011.4714980230037, 2311.557385349178), 89.86341150639265,
                 128.41126282079534, 75.87417480401658, 116.07032349305643,
                 turn_deg_s=-2.611656015117038, appear_s=-41.933738522982395,
                 silent_after_s=98.54322333697147),
        Aircraft(10551297, (5557.23212278952, 6130.703550963044), 368.43221152486973,
                 132.79914167291173, 71.82825868195911, 40.68645438213027,
                 turn_deg_s=2.7649892921764927, appear_s=229.2112393963658),
        Aircraft(10551298, (5030.857343514329, 5597.789257752457), 346.1665168826885,
                 136.09354855024162, 41.254542172188195, 75.97210892776599,
                 turn_deg_s=-1.5675412184347488, appear_s=103.76896564428174,
                 silent_after_s=360.6576977789998),
    )
    faults = LinkFaults(loss=0.011059849708275244, base_latency_s=0.15468383767262522,
                        jitter_s=0.5446959661379825, ack_loss=0.056842365063667695,
                        max_burst=3)
    sc = Scenario(seed=150, kind=WorldKind.POPUP, airframe=Airframe.FIXED_WING,
                  flavour=Flavour.ARDUPILOT, faults=faults, traffic=traffic)
    assert_resumed_and_never_stood_down(fly_world(sc, w, companion_controller), 2)
