"""Obstacle sensing for in-flight replanning: the interface and the simulated sensor.

A :class:`Sensor` is asked, for every position the vehicle *reports* over MAVLink
(GLOBAL_POSITION_INT converted to the world's local frame — never the planner's idea of
where the vehicle should be), which obstacles it newly senses. Each obstacle is reported
once. A sensor that reads the vehicle's messages instead
(:class:`companion.range_sensor.RangeSensor`, OBSTACLE_DISTANCE) names their types in
``messages`` and is fed them by :meth:`Sensor.hear`.

:class:`SimulatedSensor` reveals a world file's ``unknown_obstacles`` by the sensing rule of
:mod:`mission.sensing`: an obstacle is sensed when its real (not inflated) outline is within
the range ``R`` (the vehicle profile's ``sensor_range_m``) of the reported position. It
knows nothing about time, so it works the same whatever the SITL stub's ``--speedup``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Protocol

from companion import messages as m
from mission.geometry import EllipseArray, Point
from mission.sensing import SensedObstacle, sensed_mask
from mission.world import Obstacle, World

__all__ = ["SensedObstacle", "Sensor", "SimulatedSensor"]


class Sensor(Protocol):
    """What the in-flight loop needs from a sensor."""

    @property
    def range_m(self) -> float:
        """The sensing range ``R``."""
        ...

    #: the vehicle's message types the sensor reads (empty: none, :meth:`sense` only)
    messages: tuple[type[m.Message], ...]

    def sense(self, position_m: Point) -> tuple[SensedObstacle, ...]:
        """Obstacles sensed from ``position_m`` (local metres) that were not reported before."""
        ...

    def hear(self, msg: m.Message) -> tuple[SensedObstacle, ...]:
        """Obstacles a message of one of the ``messages`` types made new (or grew)."""
        ...


class SimulatedSensor:
    """Reveals a world's unknown obstacles within ``range_m`` of each reported position.

    >>> from mission.world import world_from_mapping
    >>> w = world_from_mapping({"bounds": [0, 0, 100, 100], "start": [0, 0], "goal": [99, 0],
    ...     "r_safe": 1, "unknown_obstacles": [{"center": [50, 0], "a": 5, "b": 5}]})
    >>> s = SimulatedSensor(w, range_m=30.0)
    >>> s.sense((0.0, 0.0)), [o.label for o in s.sense((20.0, 0.0))], s.sense((21.0, 0.0))
    ((), ['unknown_obstacles[0]'], ())
    """

    messages: tuple[type[m.Message], ...] = ()

    def __init__(self, world: World, range_m: float, *,
                 obstacles: Sequence[Obstacle] | None = None) -> None:
        if not range_m >= 0.0:
            raise ValueError(f"range_m must be >= 0, got {range_m!r}")
        self._range_m = float(range_m)
        self._obstacles = tuple(world.unknown_obstacles if obstacles is None else obstacles)
        self._real = EllipseArray([o.ellipse for o in self._obstacles])
        self._r_safe_m = world.r_safe_m
        self._reported = [False] * len(self._obstacles)

    @property
    def range_m(self) -> float:
        """The sensing range ``R``."""
        return self._range_m

    @property
    def sensed_labels(self) -> tuple[str, ...]:
        """Labels of the obstacles reported so far, in the order of the world file."""
        return tuple(o.label for o, r in zip(self._obstacles, self._reported, strict=True) if r)

    @property
    def unsensed_labels(self) -> tuple[str, ...]:
        """Labels of the obstacles never sensed so far."""
        return tuple(o.label for o, r in zip(self._obstacles, self._reported, strict=True)
                     if not r)

    def hear(self, msg: m.Message) -> tuple[SensedObstacle, ...]:
        """Nothing: this sensor reads no message."""
        return ()

    def sense(self, position_m: Point) -> tuple[SensedObstacle, ...]:
        """Obstacles newly within range of ``position_m``."""
        if not self._obstacles:
            return ()
        mask = sensed_mask(self._real, position_m, self._range_m)
        out = []
        for k, hit in enumerate(mask.tolist()):
            if hit and not self._reported[k]:
                self._reported[k] = True
                o = self._obstacles[k]
                out.append(SensedObstacle(o.label, o.ellipse, o.ellipse.inflated(self._r_safe_m)))
        return tuple(out)
