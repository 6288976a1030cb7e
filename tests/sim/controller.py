"""The companion's own in-flight controller, built for a simulated flight."""

from __future__ import annotations

from companion.flight_controller import ControllerOptions, ControllerSetup, FlightController
from tests.sim.flight import FlightInputs

__all__ = ["companion_controller"]


def companion_controller(inputs: FlightInputs) -> FlightController:
    """``companion.flight_controller.FlightController`` with ``fly``'s default options."""
    setup = ControllerSetup(world=inputs.world, vehicle=inputs.vehicle, flavour=inputs.flavour,
                            frame=inputs.frame, home=inputs.home, start_m=inputs.start_m,
                            sensor_range_m=inputs.vehicle.sensor_range_m,
                            options=ControllerOptions())
    return FlightController(setup)
