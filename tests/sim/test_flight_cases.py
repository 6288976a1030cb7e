"""Simulated flights that once went wrong, flown again in simulated time (deterministic)."""

from __future__ import annotations

from bench.sim_flights import SENSE_PERIOD_S, scenario
from tests.sim.controller import companion_controller
from tests.sim.flight import fly_scenario


def test_resume_from_a_hold_onto_a_route_that_starts_with_a_turn_arc() -> None:
    """Flight 1204 (unknown world, fixed wing, ArduPilot): the route planned from the
    companion's hold began with turn-arc points round the orbit, and the first item beyond
    the orbit lay mid-arc, where a vehicle coming straight from the orbit cannot make the
    turn onto the next arc point. The resume waited for a clear way onto that item alone,
    never found one, and the vehicle held to the end of the flight. The resume now tries the
    next few items as well."""
    out = fly_scenario(scenario(1204), companion_controller, sense_period_s=SENSE_PERIOD_S)
    assert out.holds >= 1
    assert not out.entered, out.clearance
    assert out.reached_goal, (out.finish_message, out.states)
