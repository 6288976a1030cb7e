"""A simulated scanning range sensor: OBSTACLE_DISTANCE from the world's ground truth.

72 rays spread evenly over the field of view, centred on the nose, cast from the vehicle's
position against the *real* outline of every obstacle of the world file (known and unknown
alike: a sensor does not know which ones the companion was told about). Each ray reports the
nearest intersection plus Gaussian noise (seeded), in cm; ``max_distance + 1`` where nothing
lies within the range. Stamped with the time since boot. Sent north-aligned
(MAV_FRAME_GLOBAL: sector 0 at ``angle_offset`` degrees clockwise from north, the driver
having rotated the sweep by the attitude it was taken at) by default, or in
MAV_FRAME_BODY_FRD (from the nose; ``body_frame``). The stub's multirotor turns its nose at
once at a waypoint, so a receiver that rotates a body-frame sweep by a heading interpolated
between two positions is off during that step; north-aligned sweeps do not depend on it.

OBSTACLE_DISTANCE carries uint16 centimetres, so a range sensor reaches at most 655.34 m.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sitl_stub.dialect import MavMessage, mavlink
from sitl_stub.world import EllipseObstacle, Obstacle, PolygonObstacle

__all__ = ["MAX_RANGE_M", "SECTORS", "RangeSensorConfig", "RangeSensorSim"]

SECTORS = 72
#: OBSTACLE_DISTANCE's largest max_distance (uint16 cm, max_distance + 1 must fit)
MAX_RANGE_M = 655.34
_MIN_DISTANCE_CM = 20
_BODY_FRD = 12
_GLOBAL = 0
_SENSOR_LASER = 0  # MAV_DISTANCE_SENSOR_LASER


@dataclass(frozen=True, slots=True)
class RangeSensorConfig:
    """The sensor's range (m), sweep rate (simulated Hz), field of view (deg), range noise
    (standard deviation, m) and noise seed."""

    range_m: float
    rate_hz: float = 5.0
    fov_deg: float = 360.0
    noise_m: float = 1.0
    seed: int = 0
    body_frame: bool = False


class RangeSensorSim:
    """Casts the rays and builds the messages."""

    def __init__(self, config: RangeSensorConfig, obstacles: tuple[Obstacle, ...]) -> None:
        self.config = config
        self._rng = np.random.default_rng(config.seed)
        self._ellipses = np.array(
            [(o.center_x_m, o.center_y_m, o.a_m, o.b_m, o.theta_rad)
             for o in obstacles if isinstance(o, EllipseObstacle)], dtype=float).reshape(-1, 5)
        segs = []
        for o in obstacles:
            if isinstance(o, PolygonObstacle):
                v = o.vertices_m
                segs += [(*v[i], *v[(i + 1) % len(v)]) for i in range(len(v))]
        self._segments = np.array(segs, dtype=float).reshape(-1, 4)
        self._increment_deg = config.fov_deg / SECTORS
        #: sector 0 clockwise from the nose (the field of view is centred on it)
        self._offset_deg = -config.fov_deg / 2.0 if config.fov_deg < 360.0 else 0.0
        self._next_s = 0.0

    def due(self, now_s: float) -> bool:
        """True when a sweep is due at ``now_s`` (simulated seconds)."""
        if now_s + 1e-9 < self._next_s:
            return False
        self._next_s = max(self._next_s + 1.0 / self.config.rate_hz, now_s)
        return True

    def angle_offset_deg(self, heading_rad: float) -> float:
        """The message's ``angle_offset``: from the nose, or (north-aligned) from north."""
        if self.config.body_frame or self.config.fov_deg >= 360.0:
            return self._offset_deg
        compass = (90.0 - math.degrees(heading_rad)) % 360.0
        return (compass + self._offset_deg) % 360.0

    def ranges_m(self, x_m: float, y_m: float, heading_rad: float) -> np.ndarray:
        """True range per sector (inf: nothing within reach); ``heading_rad`` CCW from east."""
        clockwise = np.radians(self.angle_offset_deg(heading_rad)
                               + self._increment_deg * np.arange(SECTORS))
        zero = heading_rad if self.config.body_frame else math.pi / 2.0
        bearing = zero - clockwise
        dx, dy = np.cos(bearing), np.sin(bearing)
        best = np.full(SECTORS, np.inf)
        for cx, cy, a, b, th in self._ellipses:
            c, s = math.cos(th), math.sin(th)
            ox, oy = x_m - cx, y_m - cy
            u0, v0 = (ox * c + oy * s) / a, (oy * c - ox * s) / b
            du, dv = (dx * c + dy * s) / a, (dy * c - dx * s) / b
            qa = du * du + dv * dv
            qb = 2.0 * (u0 * du + v0 * dv)
            qc = u0 * u0 + v0 * v0 - 1.0
            if qc <= 0.0:  # inside: the sensor is touching it
                return np.zeros(SECTORS)
            disc = qb * qb - 4.0 * qa * qc
            t = np.where(disc >= 0.0, (-qb - np.sqrt(np.maximum(disc, 0.0))) / (2.0 * qa), np.inf)
            best = np.minimum(best, np.where(t >= 0.0, t, np.inf))
        for x1, y1, x2, y2 in self._segments:
            ex, ey = x2 - x1, y2 - y1
            den = dx * ey - dy * ex
            with np.errstate(divide="ignore", invalid="ignore"):
                t = ((x1 - x_m) * ey - (y1 - y_m) * ex) / den
                u = ((x1 - x_m) * dy - (y1 - y_m) * dx) / den
            ok = (np.abs(den) > 1e-12) & (t >= 0.0) & (u >= 0.0) & (u <= 1.0)
            best = np.minimum(best, np.where(ok, t, np.inf))
        return best

    def message(self, time_boot_s: float, x_m: float, y_m: float,
                heading_rad: float) -> MavMessage:
        """One OBSTACLE_DISTANCE from the vehicle's pose."""
        cfg = self.config
        true = self.ranges_m(x_m, y_m, heading_rad)
        noisy = true + self._rng.normal(0.0, cfg.noise_m, SECTORS) if cfg.noise_m > 0 else true
        max_cm = round(cfg.range_m * 100.0)
        cm = np.where(true <= cfg.range_m, np.clip(np.round(noisy * 100.0), 0, max_cm), max_cm + 1)
        inc = self._increment_deg
        whole = round(inc) if abs(inc - round(inc)) < 1e-9 and inc < 256 else 0
        return mavlink.MAVLink_obstacle_distance_message(
            int(time_boot_s * 1e6), _SENSOR_LASER, [int(v) for v in cm], whole, _MIN_DISTANCE_CM,
            max_cm, self._increment_deg, self.angle_offset_deg(heading_rad),
            _BODY_FRD if cfg.body_frame else _GLOBAL)
