"""A simulated MAVLink autopilot (PX4 or ArduPilot flavour) for testing ground software.

Run it with ``python -m sitl_stub --world WORLD.yaml``; see :mod:`sitl_stub.cli` for the
flags and ``README`` of the module docstrings for the behaviour on the wire. The package
depends on neither ``mission`` nor ``companion``: it reads the world file itself.
"""

from __future__ import annotations

__all__: list[str] = []
