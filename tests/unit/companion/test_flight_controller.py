"""The pure in-flight controller (companion.flight_controller): events in, commands out,
in simulated time (no sockets, no clock: every event carries its time)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import replace
from typing import TypeVar

import numpy as np
import pytest

from companion.flight_controller import ControllerOptions, ControllerSetup, FlightController
from companion.flight_events import (
    Command,
    Finish,
    FinishReason,
    FlightState,
    HoldAt,
    HoldDone,
    Interrupted,
    Launch,
    LaunchDone,
    MissionEndReported,
    Notify,
    ObstaclesSensed,
    Resume,
    ResumeDone,
    SetCurrent,
    SetCurrentDone,
    Tick,
    TrafficHeard,
    UploadDone,
    UploadMission,
    UploadOutcome,
    VehicleState,
    VerifyDone,
    VerifyMission,
)
from companion.frames import LocalFrame
from companion.messages import Flavour, MavCmd
from companion.mission_items import HomeLocation
from companion.modes import FlightMode
from companion.sensor import SimulatedSensor
from mission.flight_route import Decision, ReplanFailure, RouteReason
from mission.geometry import Ellipse, EllipseArray
from mission.loiter import circle_enters
from mission.sensing import SensedObstacle
from mission.vehicle import VehicleProfile, VehicleType
from mission.world import World, world_from_mapping

SHORT = VehicleProfile(sensor_range_m=1500.0, leg_limit_m=500.0)
COPTER = VehicleProfile(type=VehicleType.MULTIROTOR, cruise_speed_mps=10.0,
                        min_turn_radius_m=0.0, acceptance_radius_m=5.0,
                        sensor_range_m=1500.0, leg_limit_m=500.0)
POPUP = {"center": [5000, 3000], "a": 400, "b": 300}
MISSION = FlightMode(mission=True, rtl=False, custom_mode=10)
RTL = FlightMode(mission=False, rtl=True, custom_mode=11)
GUIDED = FlightMode(mission=False, rtl=False, custom_mode=15, hold=True)
MANUAL = FlightMode(mission=False, rtl=False, custom_mode=0)

C = TypeVar("C", bound=Command)


def _world(unknown: Sequence[dict[str, object]] = (POPUP,)) -> World:
    return world_from_mapping({"bounds": [0, 0, 10000, 6000], "r_safe": 50,
                               "start": [500, 3000], "goal": [9500, 3000],
                               "obstacles": [{"center": [2500, 5000], "a": 300, "b": 300}],
                               "unknown_obstacles": list(unknown)})


def only(commands: Sequence[Command], kind: type[C]) -> C:
    found = [c for c in commands if isinstance(c, kind)]
    assert len(found) == 1, f"expected one {kind.__name__} in {commands}"
    return found[0]


def kinds(commands: Sequence[Command]) -> list[str]:
    return [type(c).__name__ for c in commands if not isinstance(c, Notify)]


class Sim:
    """A controller and a simple clock: ``scale`` vehicle seconds per wall second."""

    def __init__(self, world: World, *, flavour: Flavour = Flavour.PX4, scale: float = 1.0,
                 vehicle: VehicleProfile = SHORT, **options: object) -> None:
        self.world = world
        self.scale = scale
        self.t = 0.0
        self.sensor = SimulatedSensor(world, SHORT.sensor_range_m)
        self.ctrl = FlightController(ControllerSetup(
            world=world, vehicle=vehicle, flavour=flavour, frame=LocalFrame(47.0, 8.0),
            home=HomeLocation(47.0, 8.0, 0.0), start_m=world.start_m,
            sensor_range_m=SHORT.sensor_range_m,
            options=ControllerOptions(**options)))  # type: ignore[arg-type]

    def launch(self) -> list[Command]:
        up = only(self.ctrl.start(time_s=self.t), UploadMission)
        assert up.reason is RouteReason.INITIAL and up.attempt == 1
        self.t += 0.3
        launch = only(self.ctrl.handle(UploadDone(time_s=self.t, op_id=up.op_id,
                                                  outcome=UploadOutcome.ACCEPTED,
                                                  elapsed_s=0.3)), Launch)
        self.t += 0.2
        out = self.ctrl.handle(LaunchDone(time_s=self.t, op_id=launch.op_id, ok=True))
        assert self.ctrl.state is FlightState.FLYING
        return out

    def state(self, pos: tuple[float, float], *, v: tuple[float, float] = (20.0, 0.0),
              seq: int | None = 1, mode: FlightMode | None = MISSION, dt: float = 0.1,
              sense: bool = True) -> list[Command]:
        self.t += dt
        out = self.ctrl.handle(VehicleState(
            time_s=self.t, boot_s=self.t * self.scale, position_m=pos, rel_alt_m=100.0,
            velocity_mps=v, heading_deg=None, seq=seq, mode=mode))
        if sense:
            sensed = self.sensor.sense(pos)
            if sensed:
                out += self.ctrl.handle(ObstaclesSensed(time_s=self.t, obstacles=sensed))
        return out

    def warm_clock(self, pos: tuple[float, float], n: int = 8) -> None:
        """Positions for a second of wall time, so the controller knows the time scale."""
        for _ in range(n):
            assert kinds(self.state(pos, sense=False)) == []


def test_start_uploads_then_launches_then_flies() -> None:
    sim = Sim(_world())
    out = sim.launch()
    assert any(isinstance(c, Notify) and "armed, mission started" in c.text for c in out)
    assert sim.ctrl.report.initial_route_m[0] == sim.world.start_m


def test_no_initial_route_finishes_with_its_reason() -> None:
    w = world_from_mapping({"bounds": [0, 0, 1000, 1000], "r_safe": 1, "start": [100, 500],
                            "goal": [900, 500],
                            "obstacles": [{"center": [500, 500], "a": 100, "b": 2000}]})
    fin = only(Sim(w).ctrl.start(time_s=0.0), Finish)
    assert fin.reason is FinishReason.NO_ROUTE and "no initial route" in fin.message


def test_no_initial_route_within_the_range_finishes_over_range() -> None:
    """13.1: the first route is checked against the vehicle's range before anything is
    uploaded; no route within it ends the flight with its own reason (exit 4 in ``fly``)."""
    short_range = replace(SHORT, max_range_m=5000.0)  # the route is 9 km
    fin = only(Sim(_world([]), vehicle=short_range).ctrl.start(time_s=0.0), Finish)
    assert fin.reason is FinishReason.OVER_RANGE
    assert "the shortest route is 9.0 km, over the vehicle's 5.0 km (max_range_m)" in fin.message


def test_the_initial_upload_is_retried_on_the_ground() -> None:
    sim = Sim(_world())
    up = only(sim.ctrl.start(time_s=0.0), UploadMission)
    out = sim.ctrl.handle(UploadDone(time_s=1.0, op_id=up.op_id,
                                     outcome=UploadOutcome.OLD_KEPT, elapsed_s=1.0,
                                     message="timed out"))
    assert kinds(out) == [] and sim.ctrl.state is FlightState.STARTING
    assert kinds(sim.ctrl.handle(Tick(time_s=1.2))) == []
    again = only(sim.ctrl.handle(Tick(time_s=1.6)), UploadMission)
    assert again.reason is RouteReason.INITIAL and again.attempt == 2
    assert again.items == up.items


def test_a_sensed_conflict_is_replanned_and_made_current() -> None:
    sim = Sim(_world())
    sim.launch()
    sim.warm_clock((3000.0, 3000.0))
    out = sim.state((3200.0, 3000.0))
    up = only(out, UploadMission)
    assert up.reason is RouteReason.CONFLICT
    assert sim.ctrl.state is FlightState.RESOLVING
    assert math.isfinite(sim.ctrl.conflict_m) and sim.ctrl.conflict_m > 1000.0
    # the new route is clear of what is known
    arr = EllipseArray(list(sim.ctrl.keeper.known))
    import numpy as np

    assert arr.polyline_min_value(np.array(up.route_m[1:])) >= 1.0
    out = sim.ctrl.handle(UploadDone(time_s=sim.t + 0.4, op_id=up.op_id,
                                     outcome=UploadOutcome.ACCEPTED, elapsed_s=0.4))
    assert kinds(out) == []  # PX4: the current flag of the upload; wait for MISSION_CURRENT
    out = sim.state((3210.0, 3000.0), seq=up.first_seq)
    assert sim.ctrl.state is FlightState.FLYING, out
    rec = sim.ctrl.report.replans[-1]
    assert rec.ok and rec.reason is RouteReason.CONFLICT and math.isfinite(rec.current_ms)
    assert "unknown_obstacles[0]" in rec.trigger


def test_a_failed_upload_is_retried_at_once_and_shortened() -> None:
    """12.1: a conflict is never dropped — every failure is followed by another attempt
    from where the vehicle is, the third one shorter."""
    sim = Sim(_world())
    sim.launch()
    sim.warm_clock((3000.0, 3000.0))
    up = only(sim.state((3200.0, 3000.0)), UploadMission)
    sizes = [len(up.route_m)]
    for attempt in range(2, 7):
        outcome = UploadOutcome.UNKNOWN if attempt == 4 else UploadOutcome.OLD_KEPT
        out = sim.ctrl.handle(UploadDone(time_s=sim.t + 0.05, op_id=up.op_id, outcome=outcome,
                                         elapsed_s=0.05, message="MAV_MISSION_ERROR"))
        assert kinds(out) == []  # the failed transfer's stray answers drain first
        assert sim.ctrl.state is FlightState.RESOLVING
        sim.t += 0.5
        up = only(sim.state((3200.0 + 2.0 * attempt, 3000.0)), UploadMission)
        assert up.attempt == attempt and up.reason is RouteReason.CONFLICT
        sizes.append(len(up.route_m))
    assert max(sizes[2:]) <= 4 < sizes[0] or sizes[0] <= 4
    failed = [r for r in sim.ctrl.report.replans if not r.ok]
    assert len(failed) == 5 and {r.attempt for r in failed} == {1, 2, 3, 4, 5}


def test_set_current_is_retried_while_in_conflict() -> None:
    sim = Sim(_world(), flavour=Flavour.ARDUPILOT)
    sim.launch()
    sim.warm_clock((3000.0, 3000.0), n=8)
    up = only(sim.state((3200.0, 3000.0), seq=2), UploadMission)
    out = sim.ctrl.handle(UploadDone(time_s=sim.t + 0.2, op_id=up.op_id,
                                     outcome=UploadOutcome.ACCEPTED, elapsed_s=0.2))
    sc = only(out, SetCurrent)
    for _ in range(20):
        out = sim.ctrl.handle(SetCurrentDone(time_s=sim.t + 0.5, op_id=sc.op_id, seq=sc.seq,
                                             confirmed=False, elapsed_s=0.5))
        sc = only(out, SetCurrent)
    assert sim.ctrl.report.set_current_retries == 20
    out = sim.ctrl.handle(SetCurrentDone(time_s=sim.t + 0.6, op_id=sc.op_id, seq=sc.seq,
                                         confirmed=True, elapsed_s=0.1))
    assert sim.ctrl.report.replans[-1].ok


def test_an_ardupilot_upload_is_safe_from_the_moment_it_lands() -> None:
    """ArduPilot takes a mission with its last item — before the MISSION_ACK reaches us —
    and flies its cached item, then the new mission's next seq. Cached here is item 2 (the
    goal, beyond the pop-up obstacle): copies of the new route's first item fill the seqs
    up to 3, so the vehicle goes on to the new route either way; the item is still made
    current at once."""
    sim = Sim(_world(), flavour=Flavour.ARDUPILOT)
    sim.launch()
    sim.warm_clock((3000.0, 3000.0), n=8)
    up = only(sim.state((3200.0, 3000.0), seq=2), UploadMission)
    assert up.first_seq == 3
    first = up.items[3]
    assert [(it.x, it.y) for it in up.items[1:4]] == [(first.x, first.y)] * 3
    out = sim.ctrl.handle(UploadDone(time_s=sim.t + 0.2, op_id=up.op_id,
                                     outcome=UploadOutcome.ACCEPTED, elapsed_s=0.2))
    assert only(out, SetCurrent).seq == 3


def _extension(route: Sequence[tuple[float, float]]) -> Decision:
    return Decision(reason=RouteReason.EXTEND, route_m=tuple(route), trigger=(), plan_ms=0.0,
                    planner="test")


def _held_uploaded(vehicle: VehicleProfile, obstacle_m: tuple[float, float],
                   latency_s: float) -> tuple[Sim, UploadMission, list[Command]]:
    """ArduPilot, one known obstacle of 100 m; a mission on to (5000, 3000), north to
    (5000, 3600), east and south to the goal uploaded and accepted. Returns the sim, the
    upload and what the controller answered to its acceptance."""
    world = world_from_mapping({"bounds": [0, 0, 10000, 6000], "r_safe": 50,
                                "start": [500, 3000], "goal": [9500, 3000],
                                "obstacles": [{"center": list(obstacle_m), "a": 100,
                                               "b": 100}],
                                "unknown_obstacles": []})
    sim = Sim(world, flavour=Flavour.ARDUPILOT, vehicle=vehicle, initial_latency_s=latency_s)
    sim.launch()
    sim.warm_clock((4000.0, 3000.0))
    old = only(sim.ctrl._upload(_extension([(4000.0, 3000.0), (5000.0, 3000.0),
                                            (5000.0, 3600.0), (9500.0, 3600.0),
                                            (9500.0, 3000.0)]),
                                (4000.0, 3000.0), sim.t, sim.t, takeoff=False), UploadMission)
    return sim, old, sim.ctrl.handle(UploadDone(time_s=sim.t, op_id=old.op_id,
                                                outcome=UploadOutcome.ACCEPTED,
                                                elapsed_s=latency_s))


def _held_around_scene(vehicle: VehicleProfile, obstacle_m: tuple[float, float],
                       latency_s: float) -> tuple[Sim, int]:
    """The mission of :func:`_held_uploaded` held (item k at (5000, 3000)); the vehicle at
    (4900, 3000) flying item k. Returns the sim and k."""
    sim, old, out = _held_uploaded(vehicle, obstacle_m, latency_s)
    _answer(sim, out)
    frame = sim.ctrl.setup.frame
    k = next(it.seq for it in old.items[old.first_seq:]
             if math.dist(frame.to_local(it.x / 1e7, it.y / 1e7), (5000.0, 3000.0)) < 1.0)
    assert kinds(sim.state((4900.0, 3000.0), v=(10.0, 0.0), seq=k, sense=False)) == []
    return sim, k


@pytest.mark.parametrize(("vehicle", "first_after_k"), [(SHORT, 2), (COPTER, 1)])
def test_an_ardupilot_upload_is_safe_from_each_item_the_vehicle_may_reach_before_it_lands(
        vehicle: VehicleProfile, first_after_k: int) -> None:
    """Simulated flight 9748: an upload took 20.8 s, and the multirotor went on from the
    item it flew when the extension was planned (item k) to the old mission's next one
    (k + 1), then to the new mission's item k + 2 — the goal, through an obstacle. Every
    item of the held mission the vehicle can reach while the upload is on its way is a
    cached item whose next seq must be safe (the aligned numbering, first item at k, was
    safe only from item k). ArduPlane flies item k + 1 on, then item k + 2: fillers put
    the new route's first item there. ArduCopter restarts item k + 1 at once when it
    changed (simulated flight 4770 flew from the leg straight to the goal): the first item
    at k + 1 is enough."""
    sim, k = _held_around_scene(vehicle, (7000.0, 3330.0), 5.0)
    # the extension goes straight on from item k: from item k + 1 its item k + 2 (the
    # aligned numbering's finish at the goal) is a way through the obstacle
    up = only(sim.ctrl._upload(_extension([(4900.0, 3000.0), (5000.0, 3000.0),
                                           (9500.0, 3000.0)]),
                               (4900.0, 3000.0), sim.t, sim.t, takeoff=False), UploadMission)
    assert up.first_seq == k + first_after_k
    first = (up.items[up.first_seq].x, up.items[up.first_seq].y)
    assert [(it.x, it.y) for it in up.items[k:up.first_seq + 1]] == [first] * (
        first_after_k + 1)


def test_the_item_made_current_is_the_one_an_upload_lands_on_though_no_position_said_so(
        ) -> None:
    """Simulated flight 7324: the set-current of a new mission was confirmed (MISSION_CURRENT
    showed it) while the latest position report still carried the item before — the
    previous mission's end, after which nothing is reachable. The next extension, planned
    at once, judged its landing from there; the multirotor flew the confirmed item and the
    one after, and the upload landed on that one (ArduCopter restarted it through an
    obstacle). The landing is judged from the confirmed item: from k + 1 the unpadded
    numbering's next item is the finish, across the obstacle, so the route's first item
    is put at k + 1 (as when the report had said k)."""
    sim, old, out = _held_uploaded(COPTER, (7000.0, 3330.0), 5.0)
    sc = only(out, SetCurrent)
    k = sc.seq
    stale = len(old.items) - 1  # the item the vehicle flew before the upload
    assert kinds(sim.state((4900.0, 3000.0), v=(10.0, 0.0), seq=stale, sense=False)) == []
    sim.ctrl.handle(SetCurrentDone(time_s=sim.t + 0.1, op_id=sc.op_id, seq=k, confirmed=True,
                                   elapsed_s=0.1))
    up = only(sim.ctrl._upload(_extension([(4900.0, 3000.0), (5000.0, 3000.0),
                                           (9500.0, 3000.0)]),
                               (4900.0, 3000.0), sim.t, sim.t, takeoff=False), UploadMission)
    assert up.first_seq == k + 1
    first = (up.items[k].x, up.items[k].y)
    assert [(it.x, it.y) for it in up.items[k:k + 2]] == [first] * 2


def test_arducopter_restarting_its_item_from_where_it_is_is_an_upload_landing_too() -> None:
    """Simulated flight 4770: ArduCopter flying item k restarts it at once when the new
    mission's item k is another one, straight from where it is — here the route's second
    waypoint, through an obstacle (the controller judged the cached item, then item k + 1,
    which is clear). Fillers put the new route's first item at k."""
    sim, k = _held_around_scene(COPTER, (7000.0, 3250.0), 0.25)
    up = only(sim.ctrl._upload(_extension([(4900.0, 3000.0), (4900.0, 3500.0),
                                           (9500.0, 3500.0), (9500.0, 3000.0)]),
                               (4900.0, 3000.0), sim.t, sim.t, takeoff=False), UploadMission)
    assert up.first_seq == k
    frame = sim.ctrl.setup.frame
    assert math.dist(frame.to_local(up.items[k].x / 1e7, up.items[k].y / 1e7),
                     (4900.0, 3500.0)) < 1.0


def test_the_mission_being_uploaded_counts_in_the_time_to_conflict() -> None:
    """PX4 flies the item flagged current from the moment the upload lands. A route whose
    first item lies across a known obstacle from where the vehicle has got to is a
    conflict while it is being uploaded, though the mission the vehicle holds is clear."""
    w = world_from_mapping({"bounds": [0, 0, 10000, 6000], "r_safe": 50,
                            "start": [500, 3000], "goal": [9500, 3000],
                            "obstacles": [{"center": [2500, 5000], "a": 300, "b": 300}],
                            "unknown_obstacles": [POPUP]})
    sim = Sim(w)
    sim.launch()
    sim.warm_clock((3000.0, 3000.0), n=8)
    up = only(sim.state((3200.0, 3000.0), seq=1), UploadMission)
    assert math.isfinite(sim.ctrl.conflict_m)  # the held route crosses the pop-up
    start = up.route_m[1]
    # the vehicle flew on (the upload is slow) to a place from which the way to the new
    # route's first item crosses the pop-up obstacle
    behind = (2 * 5000.0 - start[0], 2 * 3000.0 - start[1])
    sim.state(behind, seq=1, sense=False)
    assert sim.ctrl.conflict_m < math.dist(behind, start)


def _hold_scene(scale: float = 20.0) -> tuple[Sim, HoldAt, list[Command]]:
    """At 20x the conflict is sensed with less room than an attempt and a hold cost."""
    sim = Sim(_world(), scale=scale)
    sim.launch()
    sim.warm_clock((3850.0, 3000.0), n=10)
    out = sim.state((3900.0, 3000.0))
    return sim, only(out, HoldAt), out


def test_too_little_time_to_conflict_commands_a_clear_hold() -> None:
    """12.2: time to conflict in vehicle time; the hold is itself clear."""
    sim, hold, out = _hold_scene()
    assert sim.ctrl.state is FlightState.RESOLVING and sim.ctrl.holding
    assert sim.ctrl.conflict_m < 800.0
    known = EllipseArray(list(sim.ctrl.keeper.known))
    assert not circle_enters(known, hold.center_m, hold.radius_m)
    # the orbit passes (about) through where the vehicle will be, tangent to its course
    assert abs(math.dist(hold.center_m, (3900.0, 3000.0)) - hold.radius_m) < 600.0
    assert hold.radius_m >= SHORT.min_turn_radius_m
    assert not hold.final  # a conflict's hold: the flight goes on from it
    # nothing else until the hold is answered: the route is planned from the hold
    assert kinds(out) == ["HoldAt"]


def _corridor_scene(popup_y_m: float) -> tuple[Sim, list[Command]]:
    """A 500 m corridor (real outlines 250 m either side of the route: no 250 m orbit is
    clear of them, the best enters them 250 m) and a 50 m pop-up at (5000, ``popup_y_m``),
    sensed at 20x with less room than an attempt and a hold cost."""
    walls = [{"center": [5000, s * 550], "a": 3000, "b": 300} for s in (1, -1)]
    w = world_from_mapping({"bounds": [0, -3000, 10000, 3000], "r_safe": 50,
                            "start": [500, 0], "goal": [9500, 0], "obstacles": walls,
                            "unknown_obstacles": [{"center": [5000, popup_y_m], "a": 50,
                                                   "b": 50}]})
    sim = Sim(w, scale=20.0)
    sim.launch()
    sim.warm_clock((4350.0, 0.0), n=10)
    return sim, sim.state((4400.0, 0.0))


def test_no_orbit_into_an_obstacle_when_the_held_mission_only_enters_a_margin() -> None:
    """The pop-up's margin crosses the route 20 m deep, its real outline is 30 m off."""
    sim, out = _corridor_scene(80.0)
    assert sim.ctrl.state is FlightState.RESOLVING and math.isfinite(sim.ctrl.conflict_m)
    assert "HoldAt" not in kinds(out)
    assert any(isinstance(c, Notify) and c.text.startswith("not holding") for c in out)
    assert not sim.ctrl.holding


def test_an_upload_that_would_land_into_an_obstacle_is_no_reason_for_an_orbit_into_one(
        ) -> None:
    """Simulated flights 3120 and 9623 (PX4 planes, enclosed pockets): with no orbit clear
    of the real outlines and the held mission clear of them, the controller flew on — until
    a transition's upload was on its way whose way, had it landed at that moment, turned
    into an obstacle; then it took the least-bad orbit and entered the obstacle (8.7 and
    1.3 m). The landing is a chance judged again at every report; the orbit a certainty.
    Here the upload on its way goes straight at the north wall."""
    sim, out = _corridor_scene(80.0)
    assert any(isinstance(c, Notify) and c.text.startswith("not holding") for c in out)
    only(sim.ctrl._upload(_extension([(4400.0, 0.0), (4700.0, 600.0), (9500.0, 600.0)]),
                          (4400.0, 0.0), sim.t, sim.t, takeoff=False), UploadMission)
    p, st, real = sim.ctrl._pending, sim.ctrl._last, sim.ctrl.keeper.real_array
    assert p is not None and st is not None
    assert math.isfinite(sim.ctrl._landing_conflict_m(st, p.decision.route_m, p.items,
                                                      p.fillers, real, real))
    for x in (4420.0, 4440.0, 4460.0):
        out = sim.state((x, 0.0))
        assert "HoldAt" not in kinds(out), out
    assert not sim.ctrl.holding


def test_the_least_bad_orbit_when_the_held_mission_enters_the_obstacle() -> None:
    sim, out = _corridor_scene(0.0)  # the route crosses the pop-up itself
    assert sim.ctrl.holding
    hold = only(out, HoldAt)
    assert hold.radius_m == SHORT.loiter_radius_m  # the tightest orbit a plane holds
    assert any(isinstance(c, Notify) and "NO clear orbit" in c.text for c in out)


def test_a_hold_without_room_to_settle_waits_while_the_conflict_is_far() -> None:
    """Walls 520 m either side of the route (inflated outlines): a 250 m orbit tangent at
    the vehicle is clear of them, but not with room to settle (its capture overshoots;
    simulated flights 673 and 1399 entered obstacles so, from holds commanded 1.6 km
    before the conflict). At 40x the pop-up is sensed 1105 m ahead, over twice the hold's
    530 m: the controller flies on and uploads; 50 m later it holds."""
    walls = [{"center": [5000, s * 850], "a": 3000, "b": 300} for s in (1, -1)]
    w = world_from_mapping({"bounds": [0, -3000, 10000, 3000], "r_safe": 50,
                            "start": [500, 0], "goal": [9500, 0], "obstacles": walls,
                            "unknown_obstacles": [{"center": [5000, 0], "a": 50, "b": 50}]})
    sim = Sim(w, scale=40.0)
    sim.launch()
    sim.warm_clock((3750.0, 0.0), n=10)
    out = sim.state((3800.0, 0.0))
    assert kinds(out) == ["UploadMission"] and not sim.ctrl.holding
    assert any(isinstance(c, Notify) and c.text.startswith("not holding yet") and
               "no room to settle (clear orbit)" in c.text for c in out)
    assert kinds(sim.state((3820.0, 0.0))) == []  # said once; the upload is on its way
    out = sim.state((3850.0, 0.0))
    hold = only(out, HoldAt)
    assert sim.ctrl.holding and sim.ctrl.conflict_m <= 2 * 530.0
    assert not circle_enters(EllipseArray(list(sim.ctrl.keeper.known)), hold.center_m,
                             hold.radius_m)


@pytest.mark.parametrize(("dip_m", "conflict"), [(3.0, False), (8.0, True)])
def test_a_graze_of_a_margin_is_not_a_conflict(dip_m: float, conflict: bool) -> None:
    """The pop-up's margin (50 m) crosses the route ``dip_m`` deep: under a tenth of r_safe
    it is a graze (a chord onto a tangent waypoint dips that much), not a conflict."""
    sim = Sim(_world([{"center": [5000, 3000 + 300 + 50 - dip_m], "a": 400, "b": 300}]))
    sim.launch()
    sim.warm_clock((3850.0, 3000.0), n=10)
    sim.state((3900.0, 3000.0))
    assert math.isfinite(sim.ctrl.conflict_m) is conflict
    assert (sim.ctrl.state is FlightState.RESOLVING) is conflict


def test_at_low_speed_up_the_same_conflict_needs_no_hold() -> None:
    sim, = [Sim(_world(), scale=1.0)]
    sim.launch()
    sim.warm_clock((3850.0, 3000.0), n=10)
    out = sim.state((3900.0, 3000.0))
    assert "HoldAt" not in kinds(out) and "UploadMission" in kinds(out)


def _to_resume() -> tuple[Sim, Resume]:
    """The hold scene through a failed and an accepted upload from the hold to the Resume."""
    sim, _up, out = _to_current()
    # ... then MISSION_START alone, where the way onto the route is clear
    resume = only(out, Resume)
    assert not resume.set_current
    return sim, resume


def _to_current(late_m: float | None = None, scale: float = 20.0
                ) -> tuple[Sim, UploadMission, list[Command]]:
    """The hold scene through a failed and an accepted upload from the hold, up to what
    follows its first item made current. ``late_m``: an obstacle is sensed on the new route
    that far along it from the vehicle, after the route was planned."""
    sim, hold, out = _hold_scene(scale)
    out = sim.ctrl.handle(HoldDone(time_s=sim.t + 0.1, op_id=hold.op_id, accepted=True,
                                   elapsed_s=0.1))
    assert sim.ctrl.state is FlightState.HOLDING
    up = only(out, UploadMission)
    assert up.reason is RouteReason.HOLD
    # the companion's own hold mode is not the pilot's
    for k in range(30):
        out = sim.state((3950.0 + k, 3000.0 - 10.0 * k), mode=GUIDED)
        assert not any(isinstance(c, Finish) for c in out), out
    out = sim.ctrl.handle(UploadDone(time_s=sim.t + 0.1, op_id=up.op_id,
                                     outcome=UploadOutcome.OLD_KEPT, elapsed_s=0.5,
                                     message="lost"))
    assert kinds(out) == []  # the failed transfer drains first
    sim.t += 0.6
    up = only(sim.state((3990.0, 2700.0), mode=GUIDED), UploadMission)
    assert up.reason is RouteReason.HOLD and up.attempt >= 1
    out = sim.ctrl.handle(UploadDone(time_s=sim.t + 0.1, op_id=up.op_id,
                                     outcome=UploadOutcome.ACCEPTED, elapsed_s=0.3))
    # the first item made current while holding (not yet the mission mode) ...
    sc = only(out, SetCurrent)
    assert sc.seq == up.first_seq and sim.ctrl.state is FlightState.HOLDING
    if late_m is not None:
        route = [(3990.0, 2700.0), *up.route_m[1:]]
        x, y = _along(route, late_m)
        real = Ellipse(x, y, 40.0, 40.0)
        late = SensedObstacle("late", real, Ellipse(x, y, 90.0, 90.0))
        sim.ctrl.handle(ObstaclesSensed(time_s=sim.t + 0.1, obstacles=[late]))
    out = sim.ctrl.handle(SetCurrentDone(time_s=sim.t + 0.2, op_id=sc.op_id, seq=sc.seq,
                                         confirmed=True, elapsed_s=0.2))
    return sim, up, out


def _along(path: Sequence[tuple[float, float]], dist_m: float) -> tuple[float, float]:
    for a, b in itertools.pairwise(path):
        leg = math.dist(a, b)
        if dist_m <= leg:
            t = dist_m / leg
            return (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]))
        dist_m -= leg
    raise AssertionError("past the end of the path")


@pytest.mark.parametrize(("late_m", "resumed"), [(1150.0, False), (2500.0, True)])
def test_the_resume_waits_for_a_route_clear_beyond_the_budget(late_m: float,
                                                              resumed: bool) -> None:
    """12.2: from the hold, the mission is resumed only when its first conflict lies beyond
    what one more attempt and a hold cost (simulated flight 66 resumed into a conflict 121
    m ahead, held again, and the orbit's capture overshot into the obstacle). An obstacle
    sensed after the route from the hold was planned, past its first item (the way onto
    that item is clear): 1,150 m along it (its margin 1,060 m), no Resume; 2,500 m, Resume."""
    sim, up, out = _to_current(late_m, scale=30.0)
    first_item_m = math.dist((3990.0, 2700.0), up.route_m[1])
    attempt_m, hold_m = sim.ctrl._budget_m(sim.ctrl._last)  # type: ignore[arg-type]
    # 1,110 m here (20 m/s at 30x)
    assert first_item_m < late_m - 90.0
    assert (late_m - 90.0 < attempt_m + hold_m) is not resumed
    assert ("Resume" in kinds(out)) is resumed


def test_from_the_hold_a_clear_route_is_uploaded_and_the_mission_resumed() -> None:
    sim, resume = _to_resume()
    out = sim.ctrl.handle(ResumeDone(time_s=sim.t + 0.3, op_id=resume.op_id, seq=resume.seq,
                                     accepted=True, confirmed=True, elapsed_s=0.3))
    assert sim.ctrl.state is FlightState.FLYING and not sim.ctrl.holding
    assert any(isinstance(c, Notify) and "back in AUTO" in c.text for c in out)
    assert sim.ctrl.report.holds[0].accepted


def test_a_resume_answered_before_the_report_in_the_mission_mode_is_no_stand_down() -> None:
    """Simulated flight 5046 (ArduPilot multirotor, x5): the resume's answer (the mission
    mode seen in a HEARTBEAT) came before the position report showing it, and the old
    mission's end had been reported 2.7 s before. The controller judged the older report's
    hold mode as a departure at once — the mission-end report waived the 1.5 s grace,
    although the mode was no RTL — and stood down ("the pilot or a failsafe has it")."""
    sim, resume = _to_resume()
    sim.ctrl.handle(MissionEndReported(time_s=sim.t, seq=None))
    out = sim.ctrl.handle(ResumeDone(time_s=sim.t + 0.3, op_id=resume.op_id, seq=resume.seq,
                                     accepted=True, confirmed=True, elapsed_s=0.3))
    assert not any(isinstance(c, Finish) for c in out), out
    assert sim.ctrl.state is FlightState.FLYING
    out = sim.state((4000.0, 2690.0), seq=resume.seq)
    assert not any(isinstance(c, Finish) for c in out), out
    assert sim.ctrl.state is FlightState.FLYING


def test_a_hold_mode_after_a_mission_end_is_the_pilots_after_the_grace() -> None:
    """Only an RTL is excused by a mission-end report (ArduPlane's own RTL, resumed); any
    other mode change after it is the pilot's once it lasts 1.5 s, as without the report."""
    sim = Sim(_world([]), flavour=Flavour.ARDUPILOT)
    sim.launch()
    sim.state((1000.0, 3000.0), seq=2)
    sim.ctrl.handle(MissionEndReported(time_s=sim.t, seq=None))
    fin: list[Command] = []
    for k in range(14):  # 1.4 s of GUIDED (not the companion's)
        fin += sim.state((1010.0 + 2.0 * k, 3000.0), seq=2, mode=GUIDED)
    assert not any(isinstance(c, Finish) for c in fin), fin
    fin = sim.state((1040.0, 3000.0), seq=2, mode=GUIDED, dt=0.2)
    assert only(fin, Finish).reason is FinishReason.PILOT_TOOK_OVER


def test_a_resume_ends_a_hold_whose_answer_is_late() -> None:
    """Real ArduCopter beside four CPU hogs: a hold commanded while a replan's upload was
    on its way showed GUIDED at once (taken as in effect), the upload landed and was
    resumed, and the hold's own answer came 4.5 s later — 45 s of flight in which the
    controller, waiting for it, acted on no conflict, and the copter flew into an obstacle
    it had sensed. The resume ends the hold: the next conflict is acted on at once, and
    the late answer changes nothing."""
    sim = Sim(_world(), flavour=Flavour.ARDUPILOT, vehicle=COPTER, scale=10.0)
    sim.launch()
    sim.warm_clock((3000.0, 3000.0))
    up = only(sim.state((3200.0, 3000.0), v=(10.0, 0.0)), UploadMission)
    for x in range(3300, 4600, 20):  # the upload unanswered, the pop-up closer
        out = sim.state((float(x), 3000.0), v=(10.0, 0.0))
        if "HoldAt" in kinds(out):
            break
    hold = only(out, HoldAt)
    sim.state((float(x) + 5.0, 3000.0), v=(1.0, 0.0), mode=GUIDED)  # no answer yet
    assert sim.ctrl.state is FlightState.HOLDING
    sc = only(sim.ctrl.handle(UploadDone(time_s=sim.t + 0.1, op_id=up.op_id,
                                         outcome=UploadOutcome.ACCEPTED, elapsed_s=0.3)),
              SetCurrent)
    resume = only(sim.ctrl.handle(SetCurrentDone(time_s=sim.t + 0.2, op_id=sc.op_id,
                                                 seq=sc.seq, confirmed=True, elapsed_s=0.2)),
                  Resume)
    # the shell stopped the hold when the resume started: its answer never comes, whether
    # or not this resume is accepted
    resume = only(sim.ctrl.handle(ResumeDone(time_s=sim.t + 0.25, op_id=resume.op_id,
                                             seq=resume.seq, accepted=False,
                                             confirmed=False, elapsed_s=0.1,
                                             message="no mission mode")), Resume)
    assert sim.ctrl._hold_op is None and not resume.set_current
    sim.ctrl.handle(ResumeDone(time_s=sim.t + 0.3, op_id=resume.op_id, seq=resume.seq,
                               accepted=True, confirmed=True, elapsed_s=0.1))
    assert sim.ctrl.state is FlightState.FLYING and not sim.ctrl.holding
    assert [h.accepted for h in sim.ctrl.report.holds] == [True]  # it took effect
    mission = sim.ctrl.mission
    assert mission is not None
    here = (float(x) + 10.0, 3000.0)
    ahead = _along([here, *mission.route[mission.target_index(resume.seq):]], 150.0)
    late = SensedObstacle("late", Ellipse(*ahead, 20.0, 20.0), Ellipse(*ahead, 70.0, 70.0))
    sim.ctrl.handle(ObstaclesSensed(time_s=sim.t + 0.35, obstacles=[late]))
    sim.t += 0.3
    out = sim.state(here, v=(10.0, 0.0), seq=resume.seq, sense=False)
    assert {"UploadMission", "HoldAt"} & set(kinds(out)), out
    out = sim.ctrl.handle(HoldDone(time_s=sim.t + 4.5, op_id=hold.op_id, accepted=False,
                                   elapsed_s=4.5))
    assert out == [] and len(sim.ctrl.report.holds) == 1


def test_a_resumed_item_is_flown_on_the_leg_from_where_the_vehicle_took_it() -> None:
    """The thorough property run's seed 2: after a resume the autopilot tracks the line from
    where the vehicle took the item, not the route's leg to it (a plane overshot a short last
    leg's line that way, 31 m into an obstacle). An obstacle on that line and far from the
    route's leg is a conflict once resumed."""
    sim, resume = _to_resume()
    took = (4300.0, 1900.0)
    sim.state(took, mode=GUIDED, sense=False)
    sim.ctrl.handle(ResumeDone(time_s=sim.t + 0.1, op_id=resume.op_id, seq=resume.seq,
                               accepted=True, confirmed=True, elapsed_s=0.1))
    mission = sim.ctrl.mission
    assert mission is not None
    r = mission.target_index(resume.seq)
    a, target = mission.route[r - 1], mission.route[r]
    mid = ((took[0] + target[0]) / 2.0, (took[1] + target[1]) / 2.0)
    on_leg = EllipseArray([Ellipse(mid[0], mid[1], 90.0, 90.0)])
    assert not on_leg.segments_hit_any(np.array([a]), np.array([target])).any()
    assert math.dist(took, target) > 600.0
    late = SensedObstacle("late", Ellipse(mid[0], mid[1], 40.0, 40.0),
                          Ellipse(mid[0], mid[1], 90.0, 90.0))
    sim.ctrl.handle(ObstaclesSensed(time_s=sim.t + 0.2, obstacles=[late]))
    quarter = ((3 * took[0] + target[0]) / 4.0, (3 * took[1] + target[1]) / 4.0)
    v = ((target[0] - took[0]) / 40.0, (target[1] - took[1]) / 40.0)
    sim.state(quarter, v=v, seq=resume.seq, sense=False)
    st = sim.ctrl._last
    assert st is not None
    d = sim.ctrl._measure_conflict(st)
    assert math.isfinite(d) and d < math.dist(quarter, mid)
    sim.ctrl._resumed_leg = None  # the route's own leg: the obstacle is not on it
    assert sim.ctrl._measure_conflict(st) == math.inf


def test_an_unconfirmed_resume_is_made_current_again_until_the_vehicle_shows_it() -> None:
    sim, resume = _to_resume()
    sim.t += 0.3
    sim.ctrl.handle(ResumeDone(time_s=sim.t, op_id=resume.op_id, seq=resume.seq,
                               accepted=True, confirmed=False, elapsed_s=0.3))
    assert sim.ctrl.state is FlightState.FLYING
    earlier = resume.seq - 1  # the vehicle still flies the item before (its set-current lost)
    sent: list[SetCurrent] = []
    for k in range(15):
        out = sim.state((4000.0 + 20.0 * k, 2700.0), seq=earlier, sense=False)
        sent += [c for c in out if isinstance(c, SetCurrent)]
        if sent:
            break
    assert len(sent) == 1 and sent[0].seq == resume.seq
    assert 1.0 <= k * 0.1 <= 1.5  # after a command's latency (at least 1 s), not at once
    out = sim.ctrl.handle(SetCurrentDone(time_s=sim.t + 0.1, op_id=sent[0].op_id,
                                         seq=resume.seq, confirmed=True, elapsed_s=0.1))
    for _ in range(20):  # shown now: nothing more
        out = sim.state((4400.0, 2700.0), seq=resume.seq, sense=False)
        assert not any(isinstance(c, SetCurrent) for c in out)


@pytest.mark.parametrize(("shows", "conflict"), [(0, True), (1, False)])
def test_after_an_unconfirmed_resume_the_item_the_vehicle_shows_is_judged_too(
        shows: int, conflict: bool) -> None:
    """Simulated flight 953 (PX4 plane, 2.75 s latency): the resume's set-current was lost,
    its MISSION_START was not, and the plane turned back for the item made current in the
    hold, 62 m into an obstacle, while the controller judged the item it resumed at (the
    one behind it counted as passed). Until the vehicle shows the item resumed at, the way
    to the item it shows counts as well."""
    sim, resume = _to_resume()
    sim.t += 0.3
    sim.ctrl.handle(ResumeDone(time_s=sim.t, op_id=resume.op_id, seq=1, accepted=True,
                               confirmed=False, elapsed_s=0.3))
    mission = sim.ctrl.mission
    assert mission is not None
    shown = mission.route[mission.target_index(0)]  # item 0, behind the vehicle
    # heading east, past item 0 and within the reach where it counts as passed
    pos = (shown[0] + 300.0, shown[1] + 150.0)
    on_the_way_back = (shown[0] + 150.0, shown[1] + 75.0)
    late = SensedObstacle("late", Ellipse(*on_the_way_back, 40.0, 40.0),
                          Ellipse(*on_the_way_back, 90.0, 90.0))
    sim.ctrl.handle(ObstaclesSensed(time_s=sim.t, obstacles=[late]))
    out = sim.state(pos, seq=shows, sense=False)
    assert (sim.ctrl.state is FlightState.RESOLVING) is conflict
    assert ("HoldAt" in kinds(out) or "UploadMission" in kinds(out)) is conflict


def test_an_unconfirmed_resume_is_not_followed_up_in_a_newer_mission() -> None:
    """Simulated flight 406: after the resume a new mission was uploaded, and its item 2
    (its finish item) was made current 'again': the controller then claimed the goal 2 km
    short of it."""
    sim, resume = _to_resume()
    sim.t += 0.3
    resumed_at = resume.seq + 2  # as in flight 406: resumed at item 2
    sim.ctrl.handle(ResumeDone(time_s=sim.t, op_id=resume.op_id, seq=resumed_at,
                               accepted=True, confirmed=False, elapsed_s=0.3))
    newer = sim.ctrl.keeper.rebase((4000.0, 2700.0), 0.0, 1)
    assert not isinstance(newer, ReplanFailure)
    up = only(sim.ctrl._upload(newer, (4000.0, 2700.0), sim.t, sim.t, takeoff=False),
              UploadMission)
    out = sim.ctrl.handle(UploadDone(time_s=sim.t + 0.1, op_id=up.op_id,
                                     outcome=UploadOutcome.ACCEPTED, elapsed_s=0.1))
    assert up.first_seq < resumed_at
    sent: list[int] = []
    for k in range(30):  # the vehicle flies the newer mission's first item
        for c in out:  # every operation answered at once
            if isinstance(c, SetCurrent):
                sent.append(c.seq)
                sim.ctrl.handle(SetCurrentDone(time_s=sim.t, op_id=c.op_id, seq=c.seq,
                                               confirmed=True, elapsed_s=0.1))
            elif isinstance(c, VerifyMission):
                sim.ctrl.handle(VerifyDone(time_s=sim.t, op_id=c.op_id, mismatches=()))
        out = sim.state((4000.0 + 20.0 * k, 2700.0), seq=up.first_seq, sense=False)
    assert resumed_at not in sent and sim.ctrl.state is FlightState.FLYING


def test_the_goal_is_not_claimed_on_an_old_seq_while_a_new_mission_is_made_current() -> None:
    """Simulated flight 1085: a new, shorter mission accepted, its first item not current
    yet, and the vehicle's seq (the old mission's) past its end read as the finish item
    (one finish orbit's time later: 78 s at 20 m/s round 250 m; 6 s at 20x here)."""
    sim = Sim(_world([]), scale=20.0)
    sim.launch()
    sim.warm_clock((5000.0, 3000.0))
    newer = sim.ctrl.keeper.rebase((5000.0, 3000.0), 0.0, 1)
    assert not isinstance(newer, ReplanFailure)
    up = only(sim.ctrl._upload(newer, (5000.0, 3000.0), sim.t, sim.t, takeoff=False),
              UploadMission)
    sim.ctrl.handle(UploadDone(time_s=sim.t + 0.1, op_id=up.op_id,
                               outcome=UploadOutcome.ACCEPTED, elapsed_s=0.1))
    past_end = len(up.items) + 3
    for k in range(60):  # 120 vehicle s at the old mission's seq, past the new one's end
        out = sim.state((5000.0 + 20.0 * k, 3000.0), seq=past_end, sense=False)
        assert not any(isinstance(c, Finish) for c in out), out


def test_a_mode_change_that_is_not_ours_ends_the_flight() -> None:
    sim = Sim(_world())
    sim.launch()
    sim.state((1000.0, 3000.0))
    out = sim.state((1010.0, 3000.0), mode=GUIDED)  # a hold mode, but not commanded
    assert not any(isinstance(c, Finish) for c in out)
    for _ in range(20):
        out = sim.state((1020.0, 3000.0), mode=GUIDED)
        if any(isinstance(c, Finish) for c in out):
            break
    fin = only(out, Finish)
    assert fin.reason is FinishReason.PILOT_TOOK_OVER
    assert sim.ctrl.state is FlightState.DONE
    assert sim.ctrl.handle(Tick(time_s=sim.t + 1.0)) == []


def _older_state(sim: Sim, boot_s: float, mode: FlightMode) -> list[Command]:
    """A state 500 m from the goal at vehicle time ``boot_s``, 0.1 s after the last."""
    sim.t += 0.1
    return sim.ctrl.handle(VehicleState(
        time_s=sim.t, boot_s=boot_s, position_m=(9000.0, 3000.0), rel_alt_m=100.0,
        velocity_mps=(20.0, 0.0), heading_deg=None, seq=1, mode=mode))


def test_a_late_older_state_is_dropped_not_read_as_a_mode_change() -> None:
    sim = Sim(_world(), scale=20.0)
    sim.launch()
    sim.warm_clock((1000.0, 3000.0))
    newest = sim.ctrl.report.track[-1].boot_s
    for k in range(15):  # 1.5 s of states from 60 s of vehicle time ago, in GUIDED
        assert _older_state(sim, newest - 60.0 + k, GUIDED) == []
    assert sim.ctrl.report.closest_goal_m == pytest.approx(8500.0)  # none taken
    assert sim.ctrl.state is FlightState.FLYING
    assert kinds(sim.state((1010.0, 3000.0))) == []  # in order again
    assert sim.ctrl.report.closest_goal_m == pytest.approx(8490.0)


def test_a_restarted_vehicle_clock_is_taken_after_two_seconds() -> None:
    sim = Sim(_world(), scale=20.0)
    sim.launch()
    sim.warm_clock((1000.0, 3000.0))
    for k in range(19):  # 1.9 s of nothing but older vehicle times: still dropped
        _older_state(sim, 0.1 * k, MISSION)
    assert sim.ctrl.report.closest_goal_m == pytest.approx(8500.0)
    _older_state(sim, 2.0, MISSION)
    _older_state(sim, 2.1, MISSION)  # 2 s on: the vehicle's clock restarted
    assert sim.ctrl.report.closest_goal_m == pytest.approx(500.0)


def test_arduplane_mission_end_rtl_is_resumed() -> None:
    sim = Sim(_world([]), flavour=Flavour.ARDUPILOT)
    sim.launch()
    sim.state((1000.0, 3000.0), seq=2)
    sim.ctrl.handle(MissionEndReported(time_s=sim.t, seq=None))
    resume = only(sim.state((1010.0, 3000.0), seq=2, mode=RTL), Resume)
    out = sim.ctrl.handle(ResumeDone(time_s=sim.t + 0.5, op_id=resume.op_id, seq=resume.seq,
                                     accepted=True, confirmed=True, elapsed_s=0.5))
    assert any(isinstance(c, Notify) and "back in AUTO" in c.text for c in out)
    assert sim.ctrl.report.mode_recoveries == 1


@pytest.mark.parametrize("report_first", [False, True])
def test_a_mission_end_rtl_with_an_upload_on_its_way_is_resumed_after_it(
        report_first: bool) -> None:
    """ArduPlane's mission ran out with a replan on its way ("Mission complete" during the
    transfer, or just before it started, the RTL's HEARTBEAT still to come), then the RTL,
    then the upload's ACK. The new mission does not change the mode: the RTL is still the
    mission's. The controller once forgot the report when the upload was accepted and
    took the RTL for the pilot's (exit 7; stub test ``..._out_of_its_mission_end_rtl``)."""
    sim = Sim(_world([]), flavour=Flavour.ARDUPILOT, scale=20.0)
    sim.launch()
    sim.warm_clock((5000.0, 3000.0))
    if report_first:
        sim.ctrl.handle(MissionEndReported(time_s=sim.t + 0.01, seq=None))
    newer = sim.ctrl.keeper.rebase((5000.0, 3000.0), 0.0, 1)
    assert not isinstance(newer, ReplanFailure)
    up = only(sim.ctrl._upload(newer, (5000.0, 3000.0), sim.t, sim.t + 0.02, takeoff=False),
              UploadMission)
    if not report_first:
        sim.ctrl.handle(MissionEndReported(time_s=sim.t + 0.05, seq=None))
    assert kinds(sim.state((5010.0, 3000.0), seq=2, mode=RTL)) == []  # after the upload
    out = sim.ctrl.handle(UploadDone(time_s=sim.t + 0.1, op_id=up.op_id,
                                     outcome=UploadOutcome.ACCEPTED, elapsed_s=0.1))
    resumes: list[Resume] = []
    for k in range(40):  # 8 vehicle s in RTL, every operation answered at once
        for c in list(out):
            if isinstance(c, SetCurrent):
                out += sim.ctrl.handle(SetCurrentDone(time_s=sim.t, op_id=c.op_id, seq=c.seq,
                                                      confirmed=True, elapsed_s=0.1))
        resumes += [c for c in out if isinstance(c, Resume)]
        assert not any(isinstance(c, Finish) for c in out), out
        out = sim.state((5020.0 + 20.0 * k, 3000.0), seq=2, mode=RTL)
    assert resumes and resumes[0].seq == up.first_seq


def test_an_old_mission_end_report_does_not_excuse_a_later_rtl() -> None:
    """A "Mission complete" long before the RTL (our clock) is not its cause: the pilot's."""
    sim = Sim(_world([]), flavour=Flavour.ARDUPILOT)
    sim.launch()
    sim.state((1000.0, 3000.0), seq=2)
    sim.ctrl.handle(MissionEndReported(time_s=sim.t, seq=None))
    for k in range(50):  # 5 s of our clock in the mission mode
        sim.state((1000.0 + 2.0 * k, 3000.0), seq=2)
    fin: list[Command] = []
    for k in range(30):
        fin += sim.state((1100.0 + 2.0 * k, 3000.0), seq=2, mode=RTL)
    assert not any(isinstance(c, Resume) for c in fin)
    assert only(fin, Finish).reason is FinishReason.PILOT_TOOK_OVER


def test_a_hold_commanded_while_a_resume_runs_outlives_the_resume_answer() -> None:
    """Seen on real ArduPlane: a hold commanded during the mission-end RTL's resume, the
    vehicle in GUIDED, then the resume's answer — the controller asserted and ``fly`` died."""
    sim = Sim(_world([]), flavour=Flavour.ARDUPILOT)
    sim.launch()
    sim.state((1000.0, 3000.0), seq=2)
    sim.ctrl.handle(MissionEndReported(time_s=sim.t, seq=None))
    resume = only(sim.state((1010.0, 3000.0), seq=2, mode=RTL), Resume)
    hold = only(sim.ctrl.handle(Interrupted(time_s=sim.t + 0.05)), HoldAt)
    sim.state((1020.0, 3000.0), seq=2, mode=GUIDED)  # the hold took effect
    sim.ctrl.handle(ResumeDone(time_s=sim.t + 0.05, op_id=resume.op_id, seq=resume.seq,
                               accepted=True, confirmed=True, elapsed_s=0.5))
    assert sim.ctrl.holding
    out = sim.state((1030.0, 3000.0), seq=2, mode=GUIDED)
    assert not any(isinstance(c, Finish) and c.reason is FinishReason.PILOT_TOOK_OVER
                   for c in out)
    out = sim.ctrl.handle(HoldDone(time_s=sim.t + 0.1, op_id=hold.op_id, accepted=True,
                                   elapsed_s=0.2))
    assert only(out, Finish).reason is FinishReason.INTERRUPTED


def test_link_loss_then_give_up() -> None:
    sim = Sim(_world([]), link_loss_s=1.0, give_up_s=3.0)
    sim.launch()
    sim.state((1000.0, 3000.0))
    out = sim.ctrl.handle(Tick(time_s=sim.t + 1.5))
    assert sim.ctrl.state is FlightState.LINK_LOST
    assert any(isinstance(c, Notify) and "link lost" in c.text for c in out)
    out = sim.ctrl.handle(Tick(time_s=sim.t + 2.5))
    assert sim.ctrl.state is FlightState.LINK_LOST and not kinds(out)
    out = sim.ctrl.handle(Tick(time_s=sim.t + 3.5))
    assert only(out, Finish).reason is FinishReason.LINK_GONE
    assert sim.ctrl.report.link_losses == 1


def test_link_back_restores_the_state() -> None:
    sim = Sim(_world([]), link_loss_s=1.0)
    sim.launch()
    sim.state((1000.0, 3000.0))
    sim.ctrl.handle(Tick(time_s=sim.t + 1.5))
    sim.t += 2.0
    out = sim.state((1040.0, 3000.0))
    assert sim.ctrl.state is FlightState.FLYING
    assert any(isinstance(c, Notify) and "link back" in c.text for c in out)


def test_interrupt_holds_clear_then_finishes() -> None:
    sim = Sim(_world([]))
    sim.launch()
    sim.state((1000.0, 3000.0))
    hold = only(sim.ctrl.handle(Interrupted(time_s=sim.t)), HoldAt)
    assert hold.final  # the shell stops any set-current or resume still on its way
    fin = only(sim.ctrl.handle(HoldDone(time_s=sim.t + 0.2, op_id=hold.op_id, accepted=True,
                                        elapsed_s=0.2)), Finish)
    assert fin.reason is FinishReason.INTERRUPTED and "holds at" in fin.message
    assert "armed" in fin.message


@pytest.mark.parametrize("hold_answer_first", [False, True])
def test_an_upload_accepted_after_the_interrupt_is_not_made_current(
        hold_answer_first: bool) -> None:
    """Seen on real ArduPlane under load: a replan's MISSION_ACK landed just after the
    interrupt's hold; its set-current and MISSION_START put the plane back in AUTO, and
    `fly` exited 130 saying the vehicle held. After the interrupt only the hold and the
    finish go out, whichever answer comes first."""
    sim = Sim(_world(), flavour=Flavour.ARDUPILOT)
    sim.launch()
    sim.warm_clock((3000.0, 3000.0))
    up = only(sim.state((3200.0, 3000.0)), UploadMission)
    hold = only(sim.ctrl.handle(Interrupted(time_s=sim.t)), HoldAt)
    accepted = UploadDone(time_s=sim.t + 0.1, op_id=up.op_id,
                          outcome=UploadOutcome.ACCEPTED, elapsed_s=0.4)
    held = HoldDone(time_s=sim.t + 0.1, op_id=hold.op_id, accepted=True, elapsed_s=0.2)
    first, second = (held, accepted) if hold_answer_first else (accepted, held)
    out = sim.ctrl.handle(first) + sim.ctrl.handle(second)
    out += sim.state((3210.0, 3000.0), seq=2, mode=GUIDED, sense=False)
    assert not [c for c in out if isinstance(c, (SetCurrent, Resume, UploadMission))], out
    fin = only([c for c in out if isinstance(c, Finish)], Finish)
    assert fin.reason is FinishReason.INTERRUPTED and "holds at" in fin.message


def test_the_goal_is_reached_on_the_finish_item() -> None:
    sim = Sim(_world([]))
    sim.launch()
    route = sim.ctrl.keeper.route
    assert route[-1] == sim.world.goal_m
    out = sim.state((9490.0, 3000.0), seq=2)  # the finish loiter after the goal waypoint
    fin = only(out, Finish)
    assert fin.reason is FinishReason.GOAL_REACHED
    assert "closest approach to the goal" in fin.message


def test_the_verdict_names_an_entered_obstacle() -> None:
    """12.3: the track judged against every obstacle the companion knows — a sensed one
    against the track flown before it was sensed too."""
    sim = Sim(_world())
    sim.launch()
    for x in range(3000, 6000, 100):  # straight through the pop-up, never sensed
        sim.state((float(x), 3000.0), sense=False)
    assert sim.ctrl.verdict().entered == ()
    sensed = SimulatedSensor(sim.world, 5000.0).sense((6000.0, 3000.0))
    sim.ctrl.handle(ObstaclesSensed(time_s=sim.t, obstacles=sensed))
    verdict = sim.ctrl.verdict()
    assert verdict.entered == ("unknown_obstacles[0]",)
    closest = verdict.closest
    assert closest is not None and closest.real_m == 0.0 and closest.label == sensed[0].label
    # through its centre (a 400 m x 300 m pop-up): 300 m deep
    assert closest.depth_m == pytest.approx(300.0, abs=0.01)
    known = next(o for o in verdict.obstacles if o.label == "obstacles[0]")
    assert known.depth_m == 0.0
    assert known.real_m == pytest.approx(math.dist((3000.0, 3000.0), (2500.0, 5000.0)) - 300.0,
                                         rel=0.05)


def test_a_hold_whose_answer_was_lost_is_still_ours() -> None:
    """The vehicle shows the hold mode after a HoldAt the shell reported as not accepted
    (the COMMAND_ACK lost): that is the companion's hold, not the pilot's."""
    sim, hold, _out = _hold_scene()
    out = sim.ctrl.handle(HoldDone(time_s=sim.t + 2.0, op_id=hold.op_id, accepted=False,
                                   elapsed_s=2.0, message="no COMMAND_ACK"))
    for k in range(30):
        out = sim.state((3950.0 + k, 2950.0), mode=GUIDED)
        assert not any(isinstance(c, Finish) for c in out), out
        if sim.ctrl.state is FlightState.HOLDING:
            break
    assert sim.ctrl.state is FlightState.HOLDING


def test_a_vehicle_that_flies_its_mission_while_held_is_judged_again() -> None:
    """The hold was taken as done, but later reports show the mission mode (a resume's
    late MISSION_START, a ground station; in a simulated flight a stale report): the
    companion no longer counts on the hold — it measures the mission the vehicle flies
    again, and holds anew when that is in conflict."""
    sim, hold, _out = _hold_scene()
    sim.ctrl.handle(HoldDone(time_s=sim.t + 0.5, op_id=hold.op_id, accepted=True,
                             elapsed_s=0.5))
    sim.t += 0.5
    for _ in range(3):  # in the hold
        out = sim.state((3950.0, 2950.0), mode=GUIDED, sense=False)
        _answer(sim, out)
    assert sim.ctrl.state is FlightState.HOLDING
    out = sim.state((3960.0, 3000.0), seq=1, mode=MISSION, sense=False)
    assert sim.ctrl.state is FlightState.RESOLVING and sim.ctrl.conflict_m < 800.0
    assert any(isinstance(c, Notify) and "not the companion's hold" in c.text for c in out)
    assert any(isinstance(c, HoldAt) for c in out), "the conflict ahead is held again"
    assert not any(isinstance(c, Finish) for c in out)


def test_inside_an_obstacle_the_route_never_knew_is_still_a_conflict() -> None:
    """A vehicle that flew into a pop-up (its hold too late) does not hold a clear mission
    just because the path starts inside the obstacle (margins are left, obstacles not)."""
    sim = Sim(_world())
    sim.launch()
    sim.warm_clock((3000.0, 3000.0))
    up = only(sim.state((3200.0, 3000.0)), UploadMission)
    out = sim.state((4800.0, 3000.0))  # inside unknown_obstacles[0], the upload unanswered
    assert sim.ctrl.state is FlightState.RESOLVING and sim.ctrl.conflict_m == 0.0
    out = sim.ctrl.handle(UploadDone(time_s=sim.t, op_id=up.op_id,
                                     outcome=UploadOutcome.OLD_KEPT, elapsed_s=1.0))
    assert sim.ctrl.state is FlightState.RESOLVING
    assert not any(isinstance(c, Notify) and "clear mission" in c.text for c in out)


def test_mission_current_confirms_a_set_current_whose_answer_is_late() -> None:
    sim = Sim(_world(), flavour=Flavour.ARDUPILOT)
    sim.launch()
    sim.warm_clock((3000.0, 3000.0))
    up = only(sim.state((3200.0, 3000.0), seq=2), UploadMission)
    sc = only(sim.ctrl.handle(UploadDone(time_s=sim.t + 0.2, op_id=up.op_id,
                                         outcome=UploadOutcome.ACCEPTED, elapsed_s=0.2)),
              SetCurrent)
    sim.state((3210.0, 3000.0), seq=sc.seq)  # MISSION_CURRENT shows it, no answer yet
    rec = sim.ctrl.report.replans[-1]
    assert rec.ok and math.isfinite(rec.current_ms)
    # the late answer changes nothing: no retry; the clear mission is seen as such
    out = sim.ctrl.handle(SetCurrentDone(time_s=sim.t + 1.0, op_id=sc.op_id, seq=sc.seq,
                                         confirmed=False, elapsed_s=1.0))
    assert "SetCurrent" not in kinds(out)
    sim.state((3220.0, 3000.0), seq=sc.seq)
    assert sim.ctrl.state is FlightState.FLYING
    assert sim.ctrl.report.set_current_retries == 0


def test_mission_current_repeating_the_seq_it_showed_at_the_acceptance_confirms_nothing(
        ) -> None:
    """ArduPilot keeps flying its cached item of the old mission after an upload, and
    MISSION_CURRENT shows the same seq either way: when the item to make current is the seq
    the vehicle already showed when the upload was accepted, only the set-current's own
    answer confirms it."""
    sim = Sim(_world(), flavour=Flavour.ARDUPILOT)
    sim.launch()
    sim.warm_clock((3000.0, 3000.0))
    up = only(sim.state((3200.0, 3000.0), seq=2), UploadMission)
    sim.state((3300.0, 3000.0), seq=3, sense=False)  # on to the old mission's item 3
    sc = only(sim.ctrl.handle(UploadDone(time_s=sim.t + 0.2, op_id=up.op_id,
                                         outcome=UploadOutcome.ACCEPTED, elapsed_s=0.2)),
              SetCurrent)
    assert sc.seq == 3
    records = len(sim.ctrl.report.replans)
    sim.state((3310.0, 3000.0), seq=3, sense=False)
    assert len(sim.ctrl.report.replans) == records  # not confirmed by MISSION_CURRENT
    sim.ctrl.handle(SetCurrentDone(time_s=sim.t + 0.3, op_id=sc.op_id, seq=3, confirmed=True,
                                   elapsed_s=0.3))
    rec = sim.ctrl.report.replans[-1]
    assert len(sim.ctrl.report.replans) == records + 1 and rec.ok
    assert math.isfinite(rec.current_ms)


def test_the_link_lost_right_after_the_launch_is_noticed() -> None:
    """No position ever after the launch (the vehicle gone at once): lost, then give up."""
    sim = Sim(_world([]), link_loss_s=1.0, give_up_s=2.0)
    sim.launch()
    out = sim.ctrl.handle(Tick(time_s=sim.t + 1.5))
    assert sim.ctrl.state is FlightState.LINK_LOST and any(
        isinstance(c, Notify) and "link lost" in c.text for c in out)
    assert only(sim.ctrl.handle(Tick(time_s=sim.t + 3.5)), Finish).reason is FinishReason.LINK_GONE


def test_the_way_past_the_routes_last_point_counts_in_the_time_to_conflict() -> None:
    """A partial route's mission goes on past the route's last point: back along the route
    to its hold place (mission.detg_tg.hold_return). A simulated flight flew such a leg
    into an obstacle while the controller saw nothing ahead: it checked the route only.
    Here a waypoint after the route's end takes the way back across the known obstacle."""
    sim = Sim(_world([]))
    sim.launch()
    sim.warm_clock((3000.0, 3000.0))
    assert sim.ctrl.conflict_m == math.inf
    held = sim.ctrl.mission
    assert held is not None and held.tail_items(1) == ()
    lat, lon = sim.ctrl.setup.frame.to_latlon(2500.0, 5000.0)  # the known obstacle's centre
    last = held.items[-1]
    back = replace(last, seq=last.seq + 1, command=MavCmd.NAV_WAYPOINT,
                   x=round(lat * 1e7), y=round(lon * 1e7))
    sim.ctrl.mission = replace(held, items=(*held.items, back))
    sim.state((3000.0, 3000.0), seq=1, sense=False)
    route_left_m = math.dist((3000.0, 3000.0), sim.world.goal_m)
    # the conflict lies on the way back from the goal, about 7 km after the route's end
    assert route_left_m < sim.ctrl.conflict_m < route_left_m + math.dist(
        sim.world.goal_m, (2500.0, 5000.0))


def test_a_read_back_compares_with_the_mission_last_accepted() -> None:
    """The read-back after a replan is of the mission the vehicle holds now, also when the
    replan's record closes on its resume (seen in a simulated flight: a resumed route was
    compared with the route before it, "9 items on the vehicle, 6 sent")."""
    sim, resume = _to_resume()
    sim.ctrl.handle(ResumeDone(time_s=sim.t + 0.3, op_id=resume.op_id, seq=resume.seq,
                               accepted=True, confirmed=True, elapsed_s=0.3))
    assert sim.ctrl.state is FlightState.FLYING and sim.ctrl.mission is not None
    sim.t += 0.3
    verify = only(sim.state((4000.0, 2700.0), seq=resume.seq, sense=False), VerifyMission)
    assert verify.items == sim.ctrl.mission.items


def _unknown_world() -> World:
    return world_from_mapping({"bounds": [0, 0, 10000, 6000], "r_safe": 50,
                               "start": [500, 3000], "goal": [9500, 3000], "obstacles": [],
                               "unknown_obstacles": [{"center": [5000, 500], "a": 100,
                                                      "b": 100}]})


def _cached_loiter_scene() -> tuple[Sim, tuple[float, float]]:
    """ArduPilot, an unknown world: the extension below is aligned (no set-current needed
    while the plane flies to item 3), but the plane may reach item 3 and go on to the old
    mission's loiter (item 4) before the upload lands. Returns the old loiter's centre."""
    sim = Sim(_unknown_world(), flavour=Flavour.ARDUPILOT)
    sim.launch()
    old = sim.ctrl.mission
    assert old is not None and old.items[4].command == MavCmd.NAV_LOITER_UNLIM
    centre = sim.ctrl.setup.frame.to_local(old.items[4].x / 1e7, old.items[4].y / 1e7)
    sim.warm_clock((600.0, 3000.0))
    up = only(sim.state((1100.0, 3000.0), seq=3), UploadMission)
    assert up.first_seq == 3
    verify = only(sim.ctrl.handle(UploadDone(time_s=sim.t + 0.2, op_id=up.op_id,
                                             outcome=UploadOutcome.ACCEPTED, elapsed_s=0.2)),
                  VerifyMission)
    sim.t += 0.5
    sim.ctrl.handle(VerifyDone(time_s=sim.t, op_id=verify.op_id, mismatches=()))
    return sim, centre


def test_a_failed_extension_leaves_the_planner_as_before_it() -> None:
    """An extension whose upload failed is rolled back: the unknown-world planner does not
    keep legs the vehicle never held (the checkpoint was once taken after the decision, so
    the rollback undid nothing)."""
    sim = Sim(_unknown_world(), flavour=Flavour.ARDUPILOT)
    sim.launch()
    planner = sim.ctrl.keeper._planner
    assert planner is not None
    before = planner.route_m.tolist()
    sim.warm_clock((600.0, 3000.0))
    up = only(sim.state((1100.0, 3000.0), seq=3), UploadMission)
    assert up.reason is RouteReason.EXTEND and len(planner.route_m) > len(before)
    sim.ctrl.handle(UploadDone(time_s=sim.t + 0.2, op_id=up.op_id,
                               outcome=UploadOutcome.OLD_KEPT, elapsed_s=0.2,
                               message="timed out"))
    assert planner.route_m.tolist() == before


def _orbit(sim: Sim, centre: tuple[float, float], seq: int, seconds: float,
           radius_m: float = 250.0) -> list[Command]:
    """Positions round ``centre`` every 0.5 s for ``seconds`` at 20 m/s, ``seq`` reported."""
    out: list[Command] = []
    for k in range(int(seconds / 0.5)):
        a = k * 0.5 * 20.0 / radius_m
        out += sim.state((centre[0] + radius_m * math.cos(a), centre[1] + radius_m * math.sin(a)),
                         v=(-20.0 * math.sin(a), 20.0 * math.cos(a)), seq=seq, dt=0.5,
                         sense=False)
    return out


def test_a_plane_orbiting_far_from_the_waypoint_it_reports_has_it_made_current() -> None:
    """Simulated flight 3341: ArduPlane orbited an older mission's cached end loiter while
    MISSION_CURRENT showed a waypoint of the new one 2 km away (and real ArduCopter hovered
    at a cached loiter after "failed to restart command"). After twice the cached loiter's
    stay (76 s for this plane) that waypoint is made current again, and only then."""
    sim = Sim(_world([]), flavour=Flavour.ARDUPILOT)
    sim.launch()
    assert sim.ctrl.mission is not None
    assert sim.ctrl.mission.items[2].command == MavCmd.NAV_WAYPOINT
    sim.state((3000.0, 2500.0), seq=2)
    early = _orbit(sim, (3000.0, 2750.0), 2, 70.0)
    assert not any(isinstance(c, SetCurrent) for c in early)
    late = _orbit(sim, (3000.0, 2750.0), 2, 20.0)
    assert only(late, SetCurrent).seq == 2
    assert any(isinstance(c, Notify) and "stayed round" in c.text for c in late)


def test_a_copter_hovering_short_of_the_waypoint_it_reports_has_it_made_current() -> None:
    """Real ArduCopter, loaded CI: "Auto mission changed but failed to restart command",
    hovering at the old mission's cached loiter, MISSION_CURRENT showing the new item 1."""
    sim = Sim(_world([]), flavour=Flavour.ARDUPILOT, vehicle=COPTER)
    sim.launch()
    assert sim.ctrl.mission is not None
    seq = next(k for k, it in enumerate(sim.ctrl.mission.items)
               if it.command == MavCmd.NAV_WAYPOINT and k > 1)
    out: list[Command] = []
    t0 = sim.t
    for _ in range(30):  # 15 s in one place, 1 m of drift
        out += sim.state((3000.0 + 0.5 * (len(out) % 2), 3000.0), v=(0.0, 0.0), seq=seq,
                         dt=0.5, sense=False)
        if any(isinstance(c, SetCurrent) for c in out):
            break
    assert only(out, SetCurrent).seq == seq
    # two stays of 2 s + 2 x 10 m / 10 m/s each, then the first judgement (once a second)
    assert 8.0 <= sim.t - t0 <= 10.0 and sim.ctrl.report.set_current_retries == 1


def test_a_plane_flying_its_leg_or_round_its_own_waypoint_is_left_alone() -> None:
    sim = Sim(_world([]), flavour=Flavour.ARDUPILOT)
    sim.launch()
    out: list[Command] = []
    for k in range(400):  # 200 s along the leg to item 2
        out += sim.state((1000.0 + 10.0 * k, 3000.0), seq=2, dt=0.5, sense=False)
    out += _orbit(sim, (9500.0, 3100.0), 2, 200.0)  # round item 2 itself
    assert not any(isinstance(c, SetCurrent) for c in out)


def test_arduplanes_cached_loiter_of_the_old_mission_is_replaced_by_the_new_item() -> None:
    """A cached loiter at the end of a partial route never ends, and MISSION_CURRENT shows
    the same seq: a plane that stays round the old loiter has item 4 of the new mission made
    current (once its circle's crossing time has shown it is not leaving)."""
    sim, (cx, cy) = _cached_loiter_scene()
    sent: list[SetCurrent] = []
    for k in range(100):  # round the old loiter, 50 s; the next extensions are accepted
        a = k * 0.5 * 20.0 / 250.0
        out = sim.state((cx + 250.0 * math.cos(a), cy + 250.0 * math.sin(a)), seq=4, dt=0.5,
                        sense=False)
        sent += [c for c in out if isinstance(c, SetCurrent)]
        _answer(sim, out)
    assert [c.seq for c in sent] == [4]
    sim.ctrl.handle(SetCurrentDone(time_s=sim.t + 0.1, op_id=sent[0].op_id, seq=4,
                                   confirmed=True, elapsed_s=0.1))
    for _ in range(30):  # reloaded: nothing more
        out = sim.state((1700.0, 3000.0), seq=4, sense=False)
        assert not any(isinstance(c, SetCurrent) for c in out)


def test_a_plane_that_went_on_to_the_new_item_is_not_made_to_restart_it() -> None:
    """The same seq, but the plane flew on from item 3 to the new mission's item 4: it
    leaves the old loiter's circle, and nothing is sent (restarting the item from where the
    plane is put it off its leg: 32 m into an obstacle on the stub)."""
    sim, _centre = _cached_loiter_scene()
    for k in range(100):
        out = sim.state((1500.0 + 10.0 * k, 3000.0), seq=4, dt=0.5, sense=False)
        assert not any(isinstance(c, SetCurrent) for c in out), out
        _answer(sim, out)


@pytest.mark.parametrize(("vehicle", "restarted"), [(COPTER, True), (SHORT, False)])
def test_an_upload_lands_through_the_item_arduplane_kept_or_arducopter_restarted(
        vehicle: VehicleProfile, restarted: bool) -> None:
    """ArduPilot keeps flying the item it loaded through an upload — but ArduCopter restarts
    a waypoint whose item the upload changed, from the new mission ("Auto mission changed,
    restarted command"); ArduPlane has no such check. Later uploads are judged from the
    item each really flies (a plane's from the mission it took it from: flight 10 of the
    simulated flights; a copter's from the upload that restarted it)."""
    sim = Sim(_world(), flavour=Flavour.ARDUPILOT, vehicle=vehicle)
    sim.launch()
    assert sim.ctrl.mission is not None
    first = sim.ctrl.mission.items
    assert first[2].command == MavCmd.NAV_WAYPOINT
    sim.warm_clock((2000.0, 3000.0))
    out: list[Command] = []
    x = 2000.0
    while not any(isinstance(c, UploadMission) for c in out):  # on to the pop-up
        x += 20.0
        out = sim.state((x, 3000.0), seq=2, v=(10.0, 0.0))
    up = only(out, UploadMission)
    assert (up.items[2].x, up.items[2].y) != (first[2].x, first[2].y)
    sim.ctrl.handle(UploadDone(time_s=sim.t, op_id=up.op_id, outcome=UploadOutcome.ACCEPTED,
                               elapsed_s=0.1))
    loaded = sim.ctrl._loaded_now()
    assert loaded is not None and loaded[1] == 2
    assert loaded[0] is (up.items if restarted else first)
    # the next upload's landing is judged through the waypoint the vehicle flies: the
    # plane's of the first mission (the held one's item 2 is the new route's start)
    st = sim.ctrl._last
    assert st is not None
    frame = sim.ctrl.setup.frame
    flies = frame.to_local(loaded[0][2].x / 1e7, loaded[0][2].y / 1e7)
    if not restarted:
        paths, _orbit = sim.ctrl._landing_paths(st, up.route_m, up.items, 0)
        assert [tuple(round(c, 3) for c in path[1]) for _d, _p, path in paths] == [
            tuple(round(c, 3) for c in flies)]


def _answer(sim: Sim, out: list[Command]) -> None:
    """Uploads accepted and read-backs equal at once (their set-currents are not)."""
    for c in out:
        if isinstance(c, UploadMission):
            _answer(sim, sim.ctrl.handle(UploadDone(time_s=sim.t, op_id=c.op_id,
                                                    outcome=UploadOutcome.ACCEPTED,
                                                    elapsed_s=0.1)))
        elif isinstance(c, VerifyMission):
            sim.ctrl.handle(VerifyDone(time_s=sim.t, op_id=c.op_id, mismatches=()))


def test_a_multirotor_claims_the_goal_only_there() -> None:
    """The finish item current is not the goal reached for a multirotor: it gets there
    (simulated flight 573 claimed it 274 m off, after an orbit's time on the finish item)."""
    copter = VehicleProfile(type=VehicleType.MULTIROTOR, cruise_speed_mps=10.0,
                            min_turn_radius_m=0.0, acceptance_radius_m=5.0,
                            sensor_range_m=1500.0, leg_limit_m=500.0)
    sim = Sim(_world([]), vehicle=copter)
    sim.launch()
    assert sim.ctrl.keeper.route[-1] == sim.world.goal_m
    finish_seq = sim.ctrl.mission.vehicle_seq(len(sim.ctrl.keeper.route) - 1) + 1
    for k in range(200):  # 20 s on the finish item, 274-80 m short of the goal
        out = sim.state((9226.0 + k, 3000.0), v=(10.0, 0.0), seq=finish_seq, sense=False)
        assert not any(isinstance(c, Finish) for c in out), out
    out = sim.state((9498.0, 3000.0), v=(1.0, 0.0), seq=finish_seq, sense=False)
    assert only(out, Finish).reason is FinishReason.GOAL_REACHED


def test_no_traffic_hold_is_asked_for_while_a_resume_runs_but_after_its_answer() -> None:
    """Held-out simulated traffic flight 150: a hold stepped aside to while a resume ran
    was accepted just before the resume's answer, which took the plane for out of every
    hold; the plane in the new one was taken for a pilot's. The traffic is acted on at the
    first report after the answer instead."""
    sim, resume = _to_resume()
    pos = (3990.0, 2700.0)
    sim.state(pos, mode=GUIDED)
    # an aircraft 1.5 km east flying head-on down the route at 60 m/s, at our altitude
    heard = TrafficHeard(time_s=sim.t, icao=0xABCDEF, position_m=(pos[0] + 1500.0, pos[1]),
                         velocity_mps=(-60.0, 0.0), rel_alt_m=100.0)
    sim.ctrl.handle(heard)
    out = sim.state(pos, mode=GUIDED)
    assert not any(isinstance(c, HoldAt) for c in out), out
    sim.ctrl.handle(ResumeDone(time_s=sim.t + 0.05, op_id=resume.op_id, seq=resume.seq,
                               accepted=True, confirmed=True, elapsed_s=0.5))
    sim.ctrl.handle(replace(heard, time_s=sim.t + 0.06, position_m=(pos[0] + 1400.0, pos[1])))
    hold = only(sim.state(pos, seq=resume.seq), HoldAt)
    assert hold.reason == "traffic ABCDEF"
