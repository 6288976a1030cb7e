"""The room condition: when does the sensor range leave physical room to avoid an obstacle?

An obstacle is sensed when its real outline comes within ``R`` of the vehicle (module
:mod:`mission.sensing`). From then on, the fastest resolution that needs nothing from the
link but one command is the companion's own hold (``HoldAt``: DO_REPOSITION to a clear
centre). In vehicle time, with

* ``T_sense`` — the sensor's period (the obstacle is reported at most that late),
* ``L`` — the worst one-way latency of a message that gets through (``base + jitter``),
* ``B`` — the most command attempts in a row lost on their way to the vehicle (the
  channel's burst bound); the shell resends DO_REPOSITION every ``T_cmd`` until it is
  acknowledged (``companion.replan.Flight._hold``: 0.5 s of the companion's wall clock =
  ``0.5 * speedup`` s of vehicle time),
* ``V`` — the cruise (ground) speed, and
* ``D_stop`` — the distance the vehicle needs to come to a hold once it is commanded:
  a fixed wing enters an orbit of radius ``r_l = 1.25 R_min`` tangent to its course, which
  lies within ``2 r_l`` of the point the command lands (the orbit's diameter, either side);
  a multirotor brakes at ``0.8 a`` (the stub's braking profile) from ``V``:
  ``V^2 / (1.6 a)`` plus its acceptance radius,

a hold commanded at the instant of sensing is in effect within ``T_sense + B T_cmd + L``,
so the vehicle stops within ``V (T_sense + B T_cmd + L) + D_stop`` of where the obstacle
was sensed. The sensor range **leaves room** when

    R >= r_safe + V (T_sense + B T_cmd + L) + D_stop,

i.e. a vehicle that holds at once stays outside the obstacle *inflated* by ``r_safe``.
Sideways room is the world's business: the generator keeps two loiter radii between any two
inflated obstacles (:mod:`tests.sim.worlds`), so the orbit's disc on the clear side of the
obstacle is free. The condition says nothing about *how* the controller uses the room (it
may try a replan first, and hold when its own budget runs out); the property test asserts
that it does use it: no real outline is entered whenever the condition holds.
"""

from __future__ import annotations

from dataclasses import dataclass

from mission.vehicle import VehicleProfile, VehicleType
from tests.sim.channel import LinkFaults
from tests.sim.flight import HOLD_RETRY_S

__all__ = ["Room", "room"]
_MC_ACCEL_M_S2 = 3.0  # sitl_stub.vehicle.VehicleParams.accel_m_s2
_MC_BRAKE_FRACTION = 0.8  # sitl_stub.vehicle._approach_speed


@dataclass(frozen=True, slots=True)
class Room:
    """The terms of the room condition (metres, vehicle seconds)."""

    needed_m: float
    sensor_range_m: float
    reaction_s: float
    stop_m: float

    @property
    def ok(self) -> bool:
        """The sensor range leaves room (module notes)."""
        return self.sensor_range_m >= self.needed_m


def room(vehicle: VehicleProfile, faults: LinkFaults, *, r_safe_m: float, speedup: float,
         sense_period_s: float) -> Room:
    """The room condition for a flight (module notes); ``faults.max_burst`` must be set.

    >>> from tests.sim.worlds import FIXED_WING
    >>> r = room(FIXED_WING, LinkFaults(base_latency_s=1.0, jitter_s=2.0, max_burst=2),
    ...          r_safe_m=50.0, speedup=1.0, sense_period_s=0.2)
    >>> round(r.reaction_s, 2), r.stop_m, round(r.needed_m, 1), r.ok
    (4.2, 500.0, 634.0, True)
    """
    if faults.max_burst is None:
        raise ValueError("max_burst must be set: with unbounded bursts there is never room")
    v = vehicle.cruise_speed_mps
    reaction = sense_period_s + faults.max_burst * HOLD_RETRY_S * speedup \
        + faults.max_latency_s
    if vehicle.type is VehicleType.FIXED_WING:
        stop = 2.0 * vehicle.loiter_radius_m
    else:
        stop = v * v / (2.0 * _MC_BRAKE_FRACTION * _MC_ACCEL_M_S2) + vehicle.acceptance_radius_m
    return Room(needed_m=r_safe_m + v * reaction + stop, sensor_range_m=vehicle.sensor_range_m,
                reaction_s=reaction, stop_m=stop)
