"""A real range sensor as the in-flight loop's sensor: OBSTACLE_DISTANCE in, obstacles out.

``companion fly --sensor range`` uses this instead of :class:`~companion.sensor.SimulatedSensor`:
the world file's ``unknown_obstacles`` are then not read at all, and obstacles are whatever
the sensor's returns show (:mod:`mission.range_map` clusters them and fits the ellipses).

Each OBSTACLE_DISTANCE is placed where the vehicle was when the sweep was taken: its
``time_usec`` (time since boot, as PX4 and the SITL stub send it) is matched against the
``time_boot_ms`` of the positions reported (GLOBAL_POSITION_INT), position and heading
interpolated between the two around it. A sweep that arrives before the position after it
waits for that position (the SITL stub sends a step's sweep before its position; placed at
the last position instead, a yawing multirotor's returns swung 15-20 m at 300 m). At a SITL
speed-up of 20 a wall-clock match would be off by the link's latency times twenty (tens of
metres); a sweep that no reported position is within :data:`POSE_MATCH_S` of (vehicle
time) is dropped and counted, never placed at a guess.

Sectors are ``angle_offset + i * increment`` degrees clockwise from north (``frame`` 0,
MAV_FRAME_GLOBAL, or 1, LOCAL_NED) or from the nose (12, BODY_FRD: rotated by the reported
heading, and dropped while the heading is unknown or turned by more than
:data:`MAX_TURN_DEG` between the two positions around the sweep). A distance of
``max_distance + 1`` or more is "nothing there", UINT16_MAX "unknown"; both give no return.
Other frames are refused with an error naming the field.
"""

from __future__ import annotations

import bisect
import logging
import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from companion import messages as m
from companion.errors import ConfigError
from companion.frames import LocalFrame
from mission.geometry import Ellipse, Point
from mission.range_map import RangeMapConfig, RangeObstacleMap, RangeScan
from mission.sensing import SensedObstacle

__all__ = ["MAX_TURN_DEG", "POSE_MATCH_S", "Pose", "RangeSensor", "RangeSensorError",
           "check_sensor_range", "scan_from_message"]

log = logging.getLogger(__name__)

#: How far (vehicle seconds) a sweep's time may lie from the nearest reported position.
POSE_MATCH_S = 0.5
#: A body-frame sweep between two positions whose headings differ by more than this is
#: dropped: the heading at the sweep is not known well enough to rotate it by.
MAX_TURN_DEG = 10.0
#: A position report this much (vehicle seconds) behind the newest is a reboot, not a late
#: report: the positions kept so far are forgotten.
REBOOT_BACK_S = 5.0
_UNKNOWN = 65535
_NORTH_FRAMES = frozenset({0, 1})
_BODY_FRD = 12
_POSES = 64


class RangeSensorError(ConfigError):
    """An OBSTACLE_DISTANCE the companion cannot use (the field and value named)."""


@dataclass(frozen=True, slots=True)
class Pose:
    """A reported position: vehicle time since boot, local metres, heading (None: unknown)."""

    boot_s: float
    position_m: Point
    heading_deg: float | None


def scan_from_message(msg: m.ObstacleDistance, pose: Pose) -> RangeScan | None:
    """The sweep of ``msg`` taken at ``pose``; None when it cannot be placed (a body-frame
    sweep while the heading is unknown).

    >>> msg = m.ObstacleDistance(time_usec=0, sensor_type=0, distances=(5000, 30001) + (65535,)
    ...                          * 70, increment=5, min_distance=20, max_distance=30000)
    >>> s = scan_from_message(msg, Pose(0.0, (10.0, 0.0), None))
    >>> [round(float(x), 6) for x in s.ranges_m[:3]], s.points_m()[0][0].round(6).tolist()
    ([50.0, nan, nan], [10.0, 50.0])
    """
    inc = float(msg.increment_f) if msg.increment_f > 0.0 else float(msg.increment)
    if not (math.isfinite(inc) and inc > 0.0):
        raise RangeSensorError(f"OBSTACLE_DISTANCE increment {msg.increment!r} / increment_f "
                               f"{msg.increment_f!r}: expected a sector width > 0 degrees")
    if not math.isfinite(msg.angle_offset):
        raise RangeSensorError(f"OBSTACLE_DISTANCE angle_offset {msg.angle_offset!r}: "
                               f"expected a finite number of degrees")
    if msg.frame in _NORTH_FRAMES:
        north_deg = 0.0
    elif msg.frame == _BODY_FRD:
        if pose.heading_deg is None:
            return None
        north_deg = pose.heading_deg
    else:
        raise RangeSensorError(f"OBSTACLE_DISTANCE frame {msg.frame}: expected 0 (GLOBAL), "
                               f"1 (LOCAL_NED) or 12 (BODY_FRD)")
    cm = np.asarray(msg.distances, dtype=float)
    hit = (cm != _UNKNOWN) & (cm <= msg.max_distance)
    ranges = np.where(hit, np.maximum(cm, msg.min_distance) / 100.0, np.nan)
    clockwise_deg = north_deg + msg.angle_offset + inc * np.arange(len(cm))
    bearings = np.radians(90.0 - clockwise_deg)  # clockwise from north -> CCW from east
    return RangeScan(pose.position_m, bearings, ranges, math.radians(inc))


def check_sensor_range(msg: m.ObstacleDistance, sensor_range_m: float) -> None:
    """Refuse a sensor that cannot see as far as the planner assumes (DETG-TG plans with
    the profile's ``sensor_range_m``: every obstacle within it is taken as known)."""
    max_m = msg.max_distance / 100.0
    if max_m < sensor_range_m:
        raise RangeSensorError(
            f"OBSTACLE_DISTANCE max_distance {msg.max_distance} cm ({max_m:g} m) is under the "
            f"vehicle profile's sensor_range_m {sensor_range_m:g} m: the planner would take "
            f"obstacles it cannot see as absent; use a profile with sensor_range_m <= "
            f"{max_m:g} m")


class RangeSensor:
    """The :class:`~companion.sensor.Sensor` of OBSTACLE_DISTANCE sweeps (module notes).

    Fed by :meth:`hear` with every GLOBAL_POSITION_INT and OBSTACLE_DISTANCE of the vehicle;
    :meth:`hear` returns the obstacles a sweep made new or grew. ``companion fly`` checks the
    first sweep before the flight (:func:`scan_from_message`, :func:`check_sensor_range`); a
    later sweep that cannot be read is ignored and counted, never the end of a flight.
    :meth:`sense` has nothing to add: the returns, not the position, reveal obstacles.
    ``known``: the real outlines of the world's known obstacles, whose returns are dropped.
    """

    messages: tuple[type[m.Message], ...] = (m.GlobalPositionInt, m.ObstacleDistance)

    def __init__(self, frame: LocalFrame, *, range_m: float, config: RangeMapConfig,
                 known: Sequence[Ellipse] = ()) -> None:
        import scipy.spatial  # noqa: F401  (the fits' hull: imported now, not mid-flight)

        self.frame = frame
        self._range_m = float(range_m)
        self.map = RangeObstacleMap(config, known=known)
        #: the last reported positions, in time order, and their times (for bisect)
        self._poses: list[Pose] = []
        self._times: list[float] = []
        #: sweeps newer than the newest position, waiting for the position after them
        self._waiting: deque[m.ObstacleDistance] = deque(maxlen=_POSES)
        #: sweeps used, and dropped for want of a position (or heading) to place them at
        self.used = 0
        self.dropped = 0
        #: sweeps refused (a frame or increment this module cannot read; logged once)
        self.refused = 0

    @property
    def range_m(self) -> float:
        """The sensing range ``R`` the planner assumes."""
        return self._range_m

    def sense(self, position_m: Point) -> tuple[SensedObstacle, ...]:
        """Nothing: see :meth:`hear`."""
        return ()

    def hear(self, msg: m.Message) -> tuple[SensedObstacle, ...]:
        """Take one message; the obstacles new or grown by the sweeps it lets be placed."""
        if isinstance(msg, m.GlobalPositionInt):
            if msg.lat == 0 and msg.lon == 0:
                return ()  # no fix yet (ArduPilot's 0/0 during its warm-up): not a place
            lat, lon = msg.lat / 1e7, msg.lon / 1e7
            heading = None if msg.hdg == _UNKNOWN else msg.hdg / 100.0
            pose = Pose(msg.time_boot_ms / 1000.0, self.frame.to_local(lat, lon), heading)
            self._add_pose(pose)
            out: tuple[SensedObstacle, ...] = ()
            while self._waiting and self._waiting[0].time_usec / 1e6 <= pose.boot_s:
                out += self._place(self._waiting.popleft())
            return out
        if not isinstance(msg, m.ObstacleDistance):
            return ()
        if self._times and msg.time_usec / 1e6 > self._times[-1]:
            if len(self._waiting) == self._waiting.maxlen:
                self.dropped += 1  # the oldest goes: positions stopped coming
            self._waiting.append(msg)
            return ()
        return self._place(msg)

    def _place(self, msg: m.ObstacleDistance) -> tuple[SensedObstacle, ...]:
        pose = self.pose_at(msg.time_usec / 1e6)
        try:
            scan = None if pose is None else scan_from_message(msg, pose)
        except RangeSensorError as exc:  # checked before the flight: a sensor that changed
            if self.refused == 0:
                log.warning("range sensor: %s (such sweeps are ignored)", exc)
            self.refused += 1
            return ()
        if scan is None:
            self.dropped += 1
            return ()
        self.used += 1
        return self.map.add(scan)

    def _add_pose(self, pose: Pose) -> None:
        """Keep the reported positions in time order (a reordered report goes in its
        place); a clock far behind the newest is a reboot, and starts them again."""
        times = self._times
        if times and pose.boot_s < times[-1] - REBOOT_BACK_S:
            self._poses.clear()
            times.clear()
        k = bisect.bisect_right(times, pose.boot_s)
        times.insert(k, pose.boot_s)
        self._poses.insert(k, pose)
        if len(times) > _POSES:
            del times[0], self._poses[0]

    def pose_at(self, boot_s: float) -> Pose | None:
        """Where the vehicle was at ``boot_s``: interpolated between the reported positions
        around it, or the nearest within :data:`POSE_MATCH_S`; None otherwise."""
        poses = self._poses
        if not poses:
            return None
        k = bisect.bisect_right(self._times, boot_s)
        lo = poses[k - 1] if k > 0 else None
        hi = poses[k] if k < len(poses) else None
        if lo is not None and hi is not None and hi.boot_s - lo.boot_s <= 2.0 * POSE_MATCH_S:
            f = (boot_s - lo.boot_s) / (hi.boot_s - lo.boot_s)
            x = lo.position_m[0] + f * (hi.position_m[0] - lo.position_m[0])
            y = lo.position_m[1] + f * (hi.position_m[1] - lo.position_m[1])
            heading = None
            if lo.heading_deg is not None and hi.heading_deg is not None:
                turn = (hi.heading_deg - lo.heading_deg + 180.0) % 360.0 - 180.0
                if abs(turn) <= MAX_TURN_DEG:
                    heading = (lo.heading_deg + f * turn) % 360.0
            return Pose(boot_s, (x, y), heading)
        near = min((p for p in (lo, hi) if p is not None), key=lambda p: abs(p.boot_s - boot_s))
        return near if abs(near.boot_s - boot_s) <= POSE_MATCH_S else None
