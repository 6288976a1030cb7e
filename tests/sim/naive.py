"""A deliberately blind controller: it flies the initial route and ignores every sensed
obstacle. The harness's own tests use it to show that the ground truth catches a flight
into a pop-up obstacle (a check that can fail), and to time the harness without planning.
"""

from __future__ import annotations

import math

import numpy as np

from companion import flight_events as fe
from companion.mission_items import MissionOptions, build_mission, for_vehicle
from mission.flight_route import RouteReason
from mission.planner import plan_route
from mission.result import PlannerKind
from mission.vehicle import VehicleType
from tests.sim.flight import FlightInputs

__all__ = ["BlindController"]


class BlindController:
    """Upload the optimal route over the known obstacles, launch, finish at the goal."""

    def __init__(self, inputs: FlightInputs) -> None:
        self._in = inputs
        self._state = fe.FlightState.STARTING
        self._op = 0

    @property
    def state(self) -> fe.FlightState:
        """The controller's state."""
        return self._state

    def start(self, *, time_s: float) -> list[fe.Command]:
        """Plan and upload the initial route."""
        w = self._in.world
        res = plan_route(w.start_m, w.goal_m, w.inflated(), bounds_m=w.bounds_m,
                         planner=PlannerKind.OPTIMAL)
        if not res.ok:
            self._state = fe.FlightState.DONE
            return [fe.Finish(reason=fe.FinishReason.NO_ROUTE, message=res.message)]
        route = np.asarray(res.waypoints_m, dtype=float)
        items = for_vehicle(build_mission(route, self._in.frame, self._in.vehicle,
                                          MissionOptions(takeoff=False)),
                            self._in.flavour, self._in.home)
        self._op += 1
        return [fe.UploadMission(op_id=self._op, reason=RouteReason.INITIAL, items=items,
                                 previous=(), route_m=tuple(map(tuple, route)),
                                 first_seq=1 if self._in.flavour.has_home_at_seq0 else 0)]

    def handle(self, event: fe.Event) -> list[fe.Command]:
        """React to one event."""
        if self._state is fe.FlightState.DONE:
            return []
        if isinstance(event, fe.UploadDone):
            if event.outcome is not fe.UploadOutcome.ACCEPTED:
                self._state = fe.FlightState.DONE
                return [fe.Finish(reason=fe.FinishReason.UPLOAD_FAILED, message=event.message)]
            self._op += 1
            return [fe.Launch(op_id=self._op)]
        if isinstance(event, fe.LaunchDone):
            self._state = fe.FlightState.FLYING
        if isinstance(event, fe.VehicleState):
            v = self._in.vehicle
            reach = v.acceptance_radius_m + (
                v.loiter_radius_m if v.type is VehicleType.FIXED_WING else 0.0)
            if math.dist(event.position_m, self._in.world.goal_m) <= reach:
                self._state = fe.FlightState.DONE
                return [fe.Finish(reason=fe.FinishReason.GOAL_REACHED, message="at the goal")]
        return []
