"""A simulated MAVLink 2 autopilot, PX4 or ArduPilot flavour, flying in a world file.

Run ``python -m sitl_stub --world WORLD.yaml [--vehicle V.yaml] [--connect URL ...]
[--speedup N] [--flavour px4|ardupilot] [--track T.csv] [--report R.json]`` (``--help`` lists
every flag). It is the in-repo stand-in for someone else's autopilot: good enough on the wire
for MAVSDK or a companion computer to upload a mission and fly it, and the judge of the
flight (track CSV and report JSON, see :mod:`sitl_stub.recorder`).

Modules, one concept each: :mod:`~sitl_stub.world` and :mod:`~sitl_stub.profile` (input
files), :mod:`~sitl_stub.geo` (local ENU <-> WGS84), :mod:`~sitl_stub.vehicle` (pure
kinematics), :mod:`~sitl_stub.navigator` (mission execution), :mod:`~sitl_stub.autopilot`
(modes, arming, commands, start-up), :mod:`~sitl_stub.mission_store` and
:mod:`~sitl_stub.mission_protocol` (plans and their transfer), :mod:`~sitl_stub.telemetry`
(streams), :mod:`~sitl_stub.flavour` and :mod:`~sitl_stub.modes` (what differs between
PX4 and ArduPilot), :mod:`~sitl_stub.endpoint` (sockets), :mod:`~sitl_stub.dialect` (the
pymavlink codec), :mod:`~sitl_stub.range_sensor` and :mod:`~sitl_stub.traffic` (simulated
OBSTACLE_DISTANCE and ADS-B traffic), :mod:`~sitl_stub.clearance` and
:mod:`~sitl_stub.recorder` (ground truth), :mod:`~sitl_stub.sim` (the loop) and
:mod:`~sitl_stub.cli`.

The package depends on neither ``mission`` nor ``companion``: it reads the world file itself.
"""

from __future__ import annotations

__all__: list[str] = []
