"""The pure parts of in-flight replanning: the simulated sensor, RouteKeeper decisions
(mission.flight_route), the route-to-mission-item mapping and the vehicle clock
(companion.flight_controller), the flight record's JSON."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from companion.flight_controller import HeldMission, VehicleClock
from companion.flight_record import FlightReport, TrackPoint
from companion.fly_cmd import report_json
from companion.sensor import SimulatedSensor
from mission.flight_route import Decision, ReplanFailure, RouteKeeper, RouteReason, Strategy
from mission.geometry import EllipseArray
from mission.orbit_capture import Orbit
from mission.turns import flyable_turns
from mission.vehicle import DEFAULT_VEHICLE, VehicleProfile, VehicleType
from mission.world import World, world_from_mapping

SHORT = VehicleProfile(sensor_range_m=1500.0, leg_limit_m=500.0)


def _world(known: list[dict[str, object]], unknown: list[dict[str, object]]) -> World:
    return world_from_mapping({"bounds": [0, 0, 10000, 6000], "r_safe": 50, "start": [500, 3000],
                               "goal": [9500, 3000], "obstacles": known,
                               "unknown_obstacles": unknown})


POPUP = {"center": [5000, 3000], "a": 400, "b": 300}


# -- sensor --------------------------------------------------------------------------------
def test_sensor_reports_each_obstacle_once_by_the_real_outline() -> None:
    w = _world([], [POPUP, {"center": [9000, 500], "a": 100, "b": 100}])
    s = SimulatedSensor(w, 1000.0)
    assert s.sense((3500.0, 3000.0)) == ()  # 1100 m from the real outline
    got = s.sense((3650.0, 3000.0))  # 950 m
    assert [o.label for o in got] == ["unknown_obstacles[0]"]
    assert got[0].inflated.a_m == pytest.approx(450.0) and got[0].real.a_m == 400.0
    assert s.sense((3700.0, 3000.0)) == ()
    assert s.sensed_labels == ("unknown_obstacles[0]",)
    assert s.unsensed_labels == ("unknown_obstacles[1]",)
    assert s.range_m == 1000.0


def test_sensor_rejects_a_negative_range() -> None:
    with pytest.raises(ValueError, match=r"range_m must be >= 0, got -1\.0"):
        SimulatedSensor(_world([], []), -1.0)


# -- route keeper: pop-up ----------------------------------------------------------------------
def _keeper(world: World, vehicle: VehicleProfile = SHORT,
            strategy: Strategy = Strategy.AUTO) -> RouteKeeper:
    k = RouteKeeper(world, vehicle, strategy=strategy, start_m=world.start_m)
    first = k.initial_route()
    assert isinstance(first, Decision)
    k.accept(first)
    return k


def test_strategy_auto_follows_the_world() -> None:
    assert Strategy.AUTO.resolve(_world([POPUP], [])) is Strategy.POPUP
    assert Strategy.AUTO.resolve(_world([], [POPUP])) is Strategy.UNKNOWN
    assert Strategy.POPUP.resolve(_world([], [POPUP])) is Strategy.POPUP


def test_popup_conflict_replans_from_the_vehicle_with_a_lead_point() -> None:
    w = _world([{"center": [2500, 5000], "a": 300, "b": 300}], [POPUP])
    k = _keeper(w)
    assert k.route == [(500.0, 3000.0), (9500.0, 3000.0)]
    assert k.decide((3000.0, 3000.0), 0.0, 1) is None  # nothing new
    sensor = SimulatedSensor(w, SHORT.sensor_range_m)
    assert k.learn(sensor.sense((3200.0, 3000.0))) == ["unknown_obstacles[0]"]
    d = k.decide((3200.0, 3000.0), 0.0, 1, lead_m=400.0)
    assert isinstance(d, Decision)
    assert d.reason is RouteReason.CONFLICT and d.trigger == ("unknown_obstacles[0]",)
    assert d.lead and d.route_m[:2] == ((3200.0, 3000.0), (3600.0, 3000.0))
    assert d.route_m[-1] == w.goal_m
    assert EllipseArray(list(k.known)).polyline_min_value(np.array(d.route_m)) >= 1.0
    k.accept(d)
    assert k.decide((3300.0, 3000.0), 0.0, 1) is None


def test_vehicle_deviation_alone_never_triggers_a_replan() -> None:
    # The vehicle drifted into a known obstacle's margin: that is the autopilot's to fix.
    w = _world([{"center": [5000, 3300], "a": 300, "b": 250}], [])
    k = _keeper(w)
    assert k.decide((4900.0, 3020.0), 0.0, 2) is None


def test_a_popup_off_the_route_triggers_nothing() -> None:
    w = _world([], [{"center": [5000, 5000], "a": 300, "b": 300}])
    k = _keeper(w, strategy=Strategy.POPUP)
    k.learn(SimulatedSensor(w, 5000.0).sense((3000.0, 3000.0)))
    assert k.decide((3000.0, 3000.0), 0.0, 1) is None


def test_replan_origin_is_the_nearest_clear_point_when_inside_a_margin() -> None:
    w = _world([{"center": [3000, 3400], "a": 300, "b": 300}], [POPUP])
    k = _keeper(w, strategy=Strategy.POPUP)
    assert k.route == [(500.0, 3000.0), (9500.0, 3000.0)]
    k.learn(SimulatedSensor(w, 5000.0).sense((1000.0, 3000.0)))
    known = EllipseArray(list(k.known))
    # The vehicle drifted 60 m off its leg, 10 m into the known obstacle's 50 m margin.
    pos = (3000.0, 3060.0)
    assert known.containing(*pos).any()
    d = k.decide(pos, 0.0, 1)
    assert isinstance(d, Decision)
    # straight out of the margin (10 m), not its projection on the leg (60 m)
    assert not known.containing(*d.route_m[0]).any()
    assert d.route_m[0][0] == pytest.approx(3000.0) and 3049.0 <= d.route_m[0][1] <= 3051.0


def test_unreachable_goal_is_a_failure_not_a_route() -> None:
    ring = [{"center": [9500, 3000], "a": 300, "b": 300}]
    w = world_from_mapping({"bounds": [0, 0, 10000, 6000], "r_safe": 50, "start": [500, 3000],
                            "goal": [9500, 3500], "unknown_obstacles": ring})
    k = _keeper(w, strategy=Strategy.POPUP)
    k.learn([o for o in SimulatedSensor(w, 1e5).sense((500.0, 3000.0))])
    # Grow the obstacle over the goal: pretend the sensor saw a bigger one.
    from companion.sensor import SensedObstacle
    from mission.geometry import Ellipse
    big = Ellipse(9500.0, 3500.0, 800.0, 800.0)
    k.learn([SensedObstacle("big", big, big)])
    f = k.decide((3000.0, 3100.0), 0.0, 1)
    assert isinstance(f, ReplanFailure)
    assert "goal" in f.message


# -- route keeper: unknown world ---------------------------------------------------------------
def test_unknown_world_keeps_two_legs_ahead_and_extends() -> None:
    w = _world([], [POPUP])
    k = _keeper(w)
    assert k.strategy is Strategy.UNKNOWN
    assert [round(p[0]) for p in k.route] == [500, 1000, 1500]
    assert k.decide((600.0, 3000.0), 0.0, 1) is None  # two legs ahead: nothing to do
    d = k.decide((1050.0, 3000.0), 0.0, 2)  # on the last planned leg: one more
    assert isinstance(d, Decision) and d.reason is RouteReason.EXTEND
    assert [round(p[0]) for p in d.route_m] == [1050, 1500, 2000]
    k.accept(d)
    assert k.decide((1100.0, 3000.0), 0.0, 1) is None
    assert not k.at_goal_route


def test_unknown_world_carries_on_from_the_end_of_a_partial_mission() -> None:
    k = _keeper(_world([], [POPUP]))
    d = k.decide((1500.0, 3100.0), 0.0, 3)  # loitering at the last planned point
    assert isinstance(d, Decision) and d.reason is RouteReason.EXTEND
    assert d.route_m[0] == (1500.0, 3100.0) and round(d.route_m[1][0]) == 2000


def test_a_route_shortened_short_of_the_goal_is_planned_on_from_its_end() -> None:
    """The planner has reached the goal, but only the first leg of its route was uploaded
    (a shortened upload for a lossy link): at the end of that leg the vehicle is given the
    rest, not left loitering there (simulated flight 507: 54 m short of the goal, to the end
    of the flight)."""
    w = world_from_mapping({"bounds": [0, 0, 4000, 6000], "r_safe": 50, "start": [500, 3000],
                            "goal": [1800, 3000], "obstacles": [],
                            "unknown_obstacles": [{"center": [3000, 500], "a": 100, "b": 100}]})
    k = _keeper(w, strategy=Strategy.UNKNOWN)
    d = k.decide((1050.0, 3000.0), 0.0, 2)  # on the last planned leg: on to the goal
    assert isinstance(d, Decision) and d.route_m[-1] == w.goal_m
    k.accept(replace(d, route_m=d.route_m[:2], is_pa=d.is_pa[:2]))  # the first leg only
    assert not k.at_goal_route
    on = k.decide((1500.0, 3000.0), 0.0, 2)  # at the end of the held route
    assert isinstance(on, Decision) and on.reason is RouteReason.EXTEND
    assert on.route_m[0] == (1500.0, 3000.0) and on.route_m[-1] == w.goal_m


@pytest.mark.parametrize("seq", [2, 3])  # on the last leg; at the end loiter
def test_a_popup_route_shortened_short_of_the_goal_is_planned_on_to_the_goal(seq: int) -> None:
    """A pop-up replan whose upload kept only its first legs (a lossy link): on the last of
    them, or at their end loiter, the vehicle is given the way on to the goal, clear of every
    known obstacle (simulated flight 864, a PX4 plane: it orbited such a route's end for
    850 s with nothing further planned)."""
    w = _world([{"center": [7000, 3000], "a": 400, "b": 300}], [POPUP])
    k = _keeper(w, strategy=Strategy.POPUP)
    k.accept(Decision(reason=RouteReason.CONFLICT, route_m=(
        (2000.0, 3000.0), (3000.0, 3800.0), (4500.0, 3800.0)), trigger=(), plan_ms=0.0,
        planner="setg-tg", is_pa=(True, True, True)))
    assert not k.at_goal_route
    assert k.decide((2500.0, 3400.0), 0.0, 1) is None  # not yet on the last leg
    pos = (4000.0, 3800.0) if seq == 2 else (4600.0, 3900.0)
    d = k.decide(pos, 0.0, seq)
    assert isinstance(d, Decision) and d.reason is RouteReason.EXTEND
    assert d.route_m[0] == pos and d.route_m[-1] == w.goal_m
    assert EllipseArray(list(k.known)).polyline_min_value(np.array(d.route_m)) >= 1.0
    k.accept(d)
    assert k.at_goal_route and k.decide(pos, 0.0, 1) is None


def test_unknown_world_conflict_reanchors_at_the_vehicle() -> None:
    w = _world([], [{"center": [1300, 3000], "a": 200, "b": 200}])
    k = _keeper(w)
    k.learn(SimulatedSensor(w, 2000.0).sense((600.0, 3000.0)))
    d = k.decide((700.0, 3000.0), 0.0, 1, lead_m=100.0)
    assert isinstance(d, Decision) and d.reason is RouteReason.CONFLICT
    assert d.route_m[:2] == ((700.0, 3000.0), (800.0, 3000.0))
    legs = np.hypot(*np.diff(np.array(d.route_m[1:]), axis=0).T)
    assert legs.max() <= SHORT.leg_limit_m + 1e-6
    assert EllipseArray(list(k.known)).polyline_min_value(np.array(d.route_m)) >= 1.0


def test_a_hold_in_a_margin_far_off_its_leg_is_planned_from_the_vehicle() -> None:
    """A vehicle holding in an obstacle's margin, its route's end far ahead and passed by
    its target index: the new route starts at the nearest clear point to the vehicle and
    stays inside what the sensor has seen from it. (The projection on the route's last leg
    was clamped to its end, 830 m ahead here; routes planned from such points reached
    1.9 km from the vehicle, and flown blind through a link cut their end loiter entered
    an obstacle sensed only later.)"""
    import math

    w = _world([], [{"center": [700, 3500], "a": 200, "b": 200}])
    k = _keeper(w, FIXED_WING)
    k.learn(SimulatedSensor(w, 1500.0).sense((500.0, 3000.0)))
    d = k.decide((1050.0, 3000.0), 0.0, 2)  # on the last planned leg: one more
    assert isinstance(d, Decision) and d.reason is RouteReason.EXTEND
    k.accept(d)
    assert math.dist(k.route[-1], (2000.0, 3000.0)) < 1e-6
    pos = (700.0, 3260.0)  # 10 m into the margin, orbiting a hold
    known = EllipseArray(list(k.known))
    assert known.containing(*pos).any()
    h = k.rebase(pos, None, len(k.route), reason=RouteReason.HOLD)
    assert isinstance(h, Decision)
    assert math.dist(h.route_m[0], pos) <= 4 * w.r_safe_m
    assert not known.containing(*h.route_m[0]).any()
    assert h.sensed_from_m == pos
    assert max(math.dist(p, pos) for p in h.route_m) <= k.sensed_radius_m
    assert k.loiter_for(h.route_m, sensed_from_m=pos) is not None
    assert known.polyline_min_value(np.array(h.route_m)) >= 1.0


def test_an_unknown_world_route_ends_inside_what_was_sensed() -> None:
    """A late route's lead point 1 km ahead and two legs of 500 m from it: a fixed wing's
    route is cut where it leaves the disc sensed from the vehicle (the sensor range less
    r_safe), its finish orbit lies inside it too, and the planner goes on from the cut. A
    multirotor's is not cut (yet: RouteKeeper._holdable)."""
    import math

    pos = (600.0, 3000.0)
    for vehicle in (SHORT, FIXED_WING):
        k = _keeper(_world([], [POPUP]), vehicle)
        d = k.rebase(pos, 0.0, 1, lead_m=1000.0)
        assert isinstance(d, Decision) and d.lead
        assert max(math.dist(p, pos) for p in d.route_m) <= k.sensed_radius_m
        assert "at the edge of what the sensor has seen" in d.note
        assert d.is_pa[-1] is False
        lo = k.loiter_for(d.route_m, sensed_from_m=pos)
        assert lo is not None
        assert math.dist(lo.center_m, pos) + lo.radius_m <= k.sensed_radius_m + 1e-6
        k.accept(d)
        on = k.decide(d.route_m[-1], 0.0, len(d.route_m) - 1)
        assert isinstance(on, Decision) and on.reason is RouteReason.EXTEND
        assert math.dist(on.route_m[-1], pos) > math.dist(d.route_m[-1], pos)
    copter = VehicleProfile(type=VehicleType.MULTIROTOR, min_turn_radius_m=0.0,
                            sensor_range_m=1500.0, leg_limit_m=500.0)
    k = _keeper(_world([], [POPUP]), copter)
    d = k.rebase(pos, 0.0, 1, lead_m=1000.0)
    assert isinstance(d, Decision) and "edge of what the sensor" not in d.note
    assert max(math.dist(p, pos) for p in d.route_m) > k.sensed_radius_m


# -- mission mapping, clock, report --------------------------------------------------------------
@pytest.mark.parametrize(("takeoff", "home", "seq", "index"), [
    (True, 0, 0, 1), (True, 0, 1, 1), (True, 0, 2, 2), (True, 0, 4, 4),
    (True, 1, 1, 1), (True, 1, 3, 2), (False, 0, 0, 1), (False, 1, 1, 1), (False, 1, 3, 3),
    (False, 0, 3, 4)])
def test_target_index_maps_vehicle_seq_to_route(takeoff: bool, home: int, seq: int,
                                                index: int) -> None:
    route = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (3.0, 0.0)]
    mission = HeldMission(tuple(route), takeoff, home, ())
    assert mission.target_index(seq) == index
    if 1 <= index < len(route):
        assert mission.target_index(mission.vehicle_seq(index)) == index


def test_clock_measures_the_speedup() -> None:
    c = VehicleClock()
    for i in range(30):
        c.add(boot_s=40.0 * 0.1 * i, now_s=0.1 * i)
    assert c.scale == pytest.approx(40.0)


def test_report_json_has_the_track_and_replans() -> None:
    w = _world([], [])
    rep = FlightReport("px4", "popup", reached_goal=True, track=[
        TrackPoint(t_s=0.0, boot_s=10.0, x_m=500.0, y_m=3000.0, rel_alt_m=0.0, seq=0),
        TrackPoint(t_s=1.0, boot_s=30.0, x_m=900.0, y_m=3000.0, rel_alt_m=50, seq=1)])
    data = report_json(w, rep)
    assert data["reached_goal"] and data["flown_m"] == 400.0
    assert data["track"][1] == [1.0, 30.0, 900.0, 3000.0, 50.0, 1]
    assert data["track_columns"][2:4] == ["x_m", "y_m"]


def test_default_vehicle_meets_the_lookahead_condition() -> None:
    # R >= 2 l makes the two-leg lookahead safe (mission.detg_tg notes).
    assert DEFAULT_VEHICLE.sensor_range_m >= 2 * DEFAULT_VEHICLE.leg_limit_m
    assert SHORT.sensor_range_m >= 2 * SHORT.leg_limit_m


def test_every_unknown_world_route_ends_where_a_fixed_wing_can_orbit() -> None:
    """Flown point by point through the SITL unknown world (every 100 m: sense, decide,
    accept), every route the keeper hands out ends at the goal or where the fixed wing's
    finish orbit is clear of everything known and inside what was sensed — cut back along
    its legs when the planner's last point has no room (the vehicle orbits there when the
    next legs are late)."""
    import math
    from pathlib import Path

    from companion.config import load_vehicle, load_world
    from mission.geometry import Point

    repo = Path(__file__).resolve().parents[3]
    w = load_world(repo / "configs" / "worlds" / "sitl_unknown_dense.yaml")
    v = load_vehicle(repo / "configs" / "vehicles" / "fixed_wing_short_sensor.yaml")
    sensor = SimulatedSensor(w, v.sensor_range_m)
    k = RouteKeeper(w, v, strategy=Strategy.UNKNOWN, start_m=w.start_m)
    k.learn(sensor.sense(w.start_m))
    first = k.initial_route()
    assert isinstance(first, Decision)
    k.accept(first)
    pos: Point = w.start_m
    routes, notes = [first.route_m], [first.note]
    r = 1
    for _ in range(2000):
        if k.at_goal_route and r >= len(k.route):
            break
        tgt = k.route[r]
        heading = math.atan2(tgt[1] - pos[1], tgt[0] - pos[0])
        s = min(100.0, math.dist(pos, tgt))
        pos = (pos[0] + s * math.cos(heading), pos[1] + s * math.sin(heading))
        if math.dist(pos, tgt) < 1e-6:
            r += 1
        k.learn(sensor.sense(pos))
        d = k.decide(pos, heading, r)
        assert not isinstance(d, ReplanFailure), d
        if d is not None:
            k.accept(d)
            routes.append(d.route_m)
            notes.append(d.note)
            r = 1
    assert math.dist(pos, w.goal_m) < 1e-6, "the goal was not reached"
    assert len(routes) > 10
    for route in routes:
        assert math.dist(route[-1], w.goal_m) < 1e-6 or k.loiter_for(list(route)) is not None
        assert EllipseArray(list(k.known)).polyline_min_value(np.array(route)) >= 1.0
        # and no turn is left to the autopilot that it cannot fly clear (mission.turns)
        t = flyable_turns(route, list(k.known), turn_radius_m=v.min_turn_radius_m,
                          bounds_m=w.bounds_m)
        assert not t.changed and t.blocked == 0, route
    assert any("cut back" in n for n in notes)


# -- fixed-wing turns: the holding orbit, and a route that takes effect late -----------------------
FIXED_WING = VehicleProfile(type=VehicleType.FIXED_WING, min_turn_radius_m=200.0,
                            sensor_range_m=1500.0, leg_limit_m=500.0)


def test_a_fixed_wing_leaves_its_holding_orbit_where_it_faces_the_next_leg() -> None:
    import math

    k = _keeper(_world([], [POPUP]), FIXED_WING)
    hold = k.loiter_for(k.route)
    assert hold is not None
    k.accept(Decision("initial", tuple(k.route), (), 0.0, "detg-tg"), hold=hold)
    # Half-way round the orbit, flying its direction, when the next legs come.
    cx, cy = hold.center_m
    ang = math.atan2(hold.entry_m[1] - cy, hold.entry_m[0] - cx) + math.pi
    pos = (cx + hold.radius_m * math.cos(ang), cy + hold.radius_m * math.sin(ang))
    heading = ang + (-math.pi / 2 if hold.clockwise else math.pi / 2)
    d = k.decide(pos, heading, len(k.route))
    assert isinstance(d, Decision) and d.reason is RouteReason.EXTEND
    assert "round the holding orbit" in d.note
    route = np.array(d.route_m)
    arc = route[1:-2]
    assert len(arc) >= 1
    assert np.allclose(np.hypot(arc[:, 0] - cx, arc[:, 1] - cy), hold.radius_m)
    assert d.is_pa[1:1 + len(arc)] == (False,) * len(arc)
    t = flyable_turns(d.route_m, list(k.known), turn_radius_m=200.0, heading_rad=heading)
    assert not t.changed and t.blocked == 0


def test_a_late_route_is_checked_from_where_the_vehicle_is() -> None:
    import math

    w = _world([{"center": [3000, 2600], "a": 300, "b": 250}], [])
    k = _keeper(w, FIXED_WING)
    assert k.route == [(500.0, 3000.0), (9500.0, 3000.0)]
    assert k.transition_ok((2000.0, 3000.0), 0.0, 1)  # on its leg
    # Just above the obstacle, heading south-west: the way to the goal needs a left turn
    # of 135 deg, whose short side runs into the obstacle below.
    assert not k.transition_ok((2900.0, 3000.0), -3 * math.pi / 4, 1)
    assert k.transition_ok((2900.0, 3000.0), 3 * math.pi / 4, 1)  # north-west: clear
    # South of the obstacle: the straight to the goal is clear, but not from further west.
    assert k.transition_ok((2500.0, 2000.0), 0.0, 1)
    assert not k.transition_ok((2500.0, 2500.0), 0.0, 1)  # the straight crosses it
    d = k.rebase((2900.0, 3000.0), -3 * math.pi / 4, 1, lead_m=100.0)
    assert isinstance(d, Decision) and d.reason is RouteReason.TRANSITION
    assert d.route_m[0] == (2900.0, 3000.0) and d.route_m[-1] == (9500.0, 3000.0)
    assert EllipseArray(list(k.known)).polyline_min_value(np.array(d.route_m)) >= 1.0
    t = flyable_turns(d.route_m, list(k.known), turn_radius_m=200.0,
                      heading_rad=-3 * math.pi / 4)
    assert not t.changed and t.blocked == 0


def test_fillers_shift_the_mapping() -> None:
    route = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0)]
    mission = HeldMission(tuple(route), False, 1, (), 3)  # home, 3 fillers, route[1] at seq 4
    assert mission.vehicle_seq(1) == 4 and mission.vehicle_seq(2) == 5
    assert [mission.target_index(s) for s in (1, 2, 3, 4, 5, 6)] == [1, 1, 1, 1, 2, 3]


# -- the turns a fixed wing flies ---------------------------------------------------------------
def _turn_world() -> World:
    # r_safe 50: the keeper's obstacle is the 100 m disc at (5000, 3400); the turn check uses
    # it shrunk by half the margin (75 m)
    return _world([{"center": [5000, 3400], "a": 50, "b": 50}], [])


def test_the_turn_onto_an_item_behind_the_vehicle_is_checked_as_flown() -> None:
    """The legs from the vehicle's projection are clear, but a fixed wing heading east at
    (5000, 3000) turns left (R_min 200 m) round a circle up to y = 3400 to face an item
    west of it: into the obstacle."""
    k = RouteKeeper(_turn_world(), SHORT, strategy=Strategy.POPUP, start_m=(500.0, 3000.0))
    path = [(5000.0, 3000.0), (3000.0, 3000.0)]
    assert not k.known_array.segments_hit_any(np.array(path[:1]), np.array(path[1:])).any()
    d = k.turn_conflict_m((5000.0, 3000.0), 0.0, path)
    assert 0.0 < d < 700.0  # a half turn is ~630 m of arc
    # heading west (already facing the item) the way is clear
    assert k.turn_conflict_m((5000.0, 3000.0), np.pi, path) == np.inf


def test_a_plane_flying_straight_at_its_item_makes_no_turn() -> None:
    """Heading east at (x, 3000) for an item due east: no turn. The turn arc's sweep came
    out a rounding error short of a whole circle at some positions (4470, 4480, ... of
    these), and the check predicted an orbit up to y = 3400, into the obstacle beside the
    leg, at every other position report (a corridor scene's held mission "entered a real
    outline" and the controller took a least-bad orbit)."""
    k = RouteKeeper(_turn_world(), SHORT, strategy=Strategy.POPUP, start_m=(500.0, 3000.0))
    for x in np.arange(4400.0, 4560.0, 10.0):
        assert k.turn_conflict_m((x, 3000.0), 0.0, [(x, 3000.0), (9500.0, 3000.0)]) == np.inf


def test_a_plane_on_its_leg_turns_onto_the_line_not_round_a_circle() -> None:
    """The path starts just ahead of the vehicle (its projection, or the waypoint it has
    just reached) and its leg runs 70 degrees left of the vehicle's course. The track
    controller turns 70 degrees onto the line and flies along it — clear of the obstacle
    north of the vehicle. (Aimed at a point a turn radius down the line, the check found
    that point inside the turning circle and predicted a whole orbit up to y = 3400: on
    real PX4 every route was "in conflict" as soon as it was held, 20 replans in 1.5 s.)
    Reversing onto a line behind it, it still swings round into the obstacle."""
    k = RouteKeeper(_turn_world(), SHORT, strategy=Strategy.POPUP, start_m=(500.0, 3000.0))
    ahead = (5010.0, 3000.0)
    bearing = np.radians(70.0)
    leg = [ahead, (ahead[0] + 1000.0 * np.cos(bearing), ahead[1] + 1000.0 * np.sin(bearing))]
    assert not k.half_margin_array.segments_hit_any(np.array(leg[:1]),
                                                    np.array(leg[1:])).any()
    assert k.turn_conflict_m((5000.0, 3000.0), 0.0, leg) == np.inf
    back = [ahead, (3000.0, 3010.0)]  # a touch north: it turns left
    assert np.isfinite(k.turn_conflict_m((5000.0, 3000.0), 0.0, back))
    # a leg of 1.5 turn radii: its end lies inside the turning circle, and the plane
    # orbits past it before it can face it — up to y = 3400, into the obstacle
    short = [ahead, (ahead[0] + 300.0 * np.cos(bearing), ahead[1] + 300.0 * np.sin(bearing))]
    assert np.isfinite(k.turn_conflict_m((5000.0, 3000.0), 0.0, short))


def test_a_sharp_turn_at_a_waypoint_is_checked_as_flown() -> None:
    """A reversal at (5000, 3000) from the leg flown east: the autopilot's turn overshoots
    to the left round the obstacle's side; the straight legs never come near it."""
    k = RouteKeeper(_turn_world(), SHORT, strategy=Strategy.POPUP, start_m=(500.0, 3000.0))
    path = [(4000.0, 3000.0), (5000.0, 3000.0), (3000.0, 3010.0)]  # a touch north: left
    assert np.isfinite(k.turn_conflict_m((4000.0, 3000.0), 0.0, path))
    # the same reversal with the obstacle on the other side (the turn goes right)
    right = [(4000.0, 3000.0), (5000.0, 3000.0), (3000.0, 2990.0)]
    assert k.turn_conflict_m((4000.0, 3000.0), 0.0, right) == np.inf


def test_the_way_onto_the_end_loiter_is_checked_as_flown() -> None:
    """At the end of the path (reached at (5000, 3000)) the plane captures the orbit it
    ends on. Met on its tangent (heading east, clockwise, centre south) it is on it at
    once; met against its direction (counter-clockwise, heading a little north of east)
    it reverses to the left at R_min 200 m, up to y ~ 3390: into the obstacle."""
    k = RouteKeeper(_turn_world(), SHORT, strategy=Strategy.POPUP, start_m=(500.0, 3000.0))
    path = [(4000.0, 3000.0), (5000.0, 3000.0)]
    assert k.turn_conflict_m((4000.0, 3000.0), 0.0, path) == np.inf
    with_it = Orbit((5000.0, 2750.0), 250.0, clockwise=True)
    assert k.turn_conflict_m((4000.0, 3000.0), 0.0, path, orbit=with_it) == np.inf
    against = Orbit((5000.0, 2750.0), 250.0, clockwise=False)
    north_of_east = [(4000.0, 2650.0), (5000.0, 3000.0)]  # 19 degrees
    d = k.turn_conflict_m((4000.0, 2650.0), 0.34, north_of_east, orbit=against)
    assert 1060.0 < d < 1060.0 + np.pi * 200.0  # the leg, then short of a half turn


def test_a_vehicle_past_its_route_is_checked_on_its_way_onto_the_loiter_item() -> None:
    """A path of one point: the vehicle flies the loiter item itself (ArduPilot after its
    cached item), from its own pose. Heading west at the circle's north point it is on
    the counter-clockwise orbit; heading a little north of east it reverses into the
    obstacle."""
    k = RouteKeeper(_turn_world(), SHORT, strategy=Strategy.POPUP, start_m=(500.0, 3000.0))
    orbit = Orbit((5000.0, 2750.0), 250.0, clockwise=False)
    here = [(5000.0, 3000.0)]
    assert k.turn_conflict_m((5000.0, 3000.0), np.pi, here, orbit=orbit) == np.inf
    assert k.turn_conflict_m((5000.0, 3000.0), 0.34, here, orbit=orbit) < np.pi * 200.0
    assert k.turn_conflict_m((5000.0, 3000.0), 0.34, here) == np.inf  # no loiter: nothing


def test_a_multirotor_has_no_turns_to_check() -> None:
    mr = VehicleProfile(type=VehicleType.MULTIROTOR, sensor_range_m=300.0)
    k = RouteKeeper(_turn_world(), mr, strategy=Strategy.POPUP, start_m=(500.0, 3000.0))
    assert k.turn_conflict_m((5000.0, 3000.0), 0.0, [(5000.0, 3000.0), (3000.0, 3000.0)]) \
        == np.inf


def _range_world() -> World:
    return world_from_mapping({"bounds": [0, 0, 3000, 3000], "r_safe": 50,
                               "start": [200, 1000], "goal": [2800, 1000],
                               "obstacles": [{"center": [1500, 1000], "a": 400, "b": 250}],
                               "unknown_obstacles": [{"center": [2500, 2800], "a": 50,
                                                      "b": 50}]})


def test_the_first_route_over_the_range_falls_back_to_the_optimal_one(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """13.1 for ``fly``: a SETG-TG route longer than the vehicle's range is replaced by the
    optimal planner's route when that one is within it, and the planner says so."""
    from mission import flight_route
    from mission.result import PlanResult, PlanStatus

    w = _range_world()

    def detour(start, goal, obstacles, *, bounds_m=None, search=True):  # type: ignore[no-untyped-def]
        pts = np.array([start, [200.0, 2500.0], [2800.0, 2500.0], goal])
        return PlanResult(PlanStatus.OK, "setg-tg", pts, 0.0)

    monkeypatch.setattr(flight_route, "plan_route", detour)

    def first_route(range_m: float) -> Decision | ReplanFailure:
        return RouteKeeper(w, replace(SHORT, max_range_m=range_m), strategy=Strategy.POPUP,
                           start_m=w.start_m).initial_route()

    first = first_route(3000.0)
    assert isinstance(first, Decision)
    assert first.planner.startswith("optimal (fallback: SETG-TG's route, 5.6 km, is over the "
                                    "3.0 km range")
    length = float(np.hypot(*np.diff(np.array(first.route_m), axis=0).T).sum())
    assert 2600.0 < length <= 3000.0
    # with a range shorter than the shortest route, no route: said so, with both lengths
    fail = first_route(2000.0)
    assert isinstance(fail, ReplanFailure)
    assert fail.message.startswith("no route within the range: the shortest route is 2.7 km, "
                                   "over the vehicle's 2.0 km (max_range_m)")


def test_the_first_route_in_flight_is_setg_tgs_first_pass() -> None:
    # FLIGHT_DECISION_SEARCH is off: on the C23 maze (cups nested round the start) the
    # decision search shortens the route by 17 %, but ``fly`` flies the first pass until the
    # simulated flights say otherwise (mission.detg_tg.FLIGHT_DECISION_SEARCH).
    from bench.worlds import MAZE_INSTANCES, generate
    from mission.detg_tg import FLIGHT_DECISION_SEARCH
    from mission.planner import plan_route

    world = generate(MAZE_INSTANCES[2], 0).world()
    first = RouteKeeper(world, DEFAULT_VEHICLE, strategy=Strategy.POPUP,
                        start_m=world.start_m).initial_route()
    assert isinstance(first, Decision) and not FLIGHT_DECISION_SEARCH
    args = (world.start_m, world.goal_m, world.inflated())
    one = plan_route(*args, bounds_m=world.bounds_m, search=False)
    searched = plan_route(*args, bounds_m=world.bounds_m)
    assert searched.length_m < 0.85 * one.length_m
    np.testing.assert_array_equal(np.array(first.route_m), one.waypoints_m)
