"""Plan and check the route to upload: the bridge from the planning core to mission items.

:func:`plan_checked_route` plans from ``start_m`` to the world's goal around the given
obstacles (the inflated ellipses, or the larger fence keep-outs with ``--fence``), then runs
the pure pipeline :func:`mission.pipeline.check_route` — smoothing, corner repair and the
section III checks — and returns the waypoints to upload, or raises, so that a route failing
a constraint is never uploaded:

- ``raw``: the tangent route's waypoints. Gating: route length ≤ range, shortest leg ≥
  ``min_leg_m``, the flyable curve's turn radius ≥ the vehicle's minimum, and the raw
  polyline itself clear of every obstacle (eq. (2) ≥ 1, exact per segment) and inside the
  bounds. The smoothed curve's clearance is reported but does not gate: the raw polyline is
  what is uploaded and it is checked exactly.
- ``smoothed``: the verified smoothed curve resampled
  (:func:`~companion.mission_items.resample_curve`) to legs ≥ ``min_leg_m``. Every pipeline
  check gates, and the resampled polyline itself must be clear and long-legged.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from enum import Enum
from pathlib import Path

import numpy as np

from companion.frames import frame_for_world
from companion.messages import MissionItem, MissionType
from companion.mission_files import write_qgc_plan, write_wpl
from companion.mission_items import (
    FenceShape,
    HomeLocation,
    build_fence,
    build_mission,
    check_clear,
    resample_curve,
    validate_items,
)
from mission.constraints import Check, check_min_leg
from mission.errors import ConstraintViolation, NoPathError
from mission.geometry import Ellipse, FloatArray, Point, path_length_m
from mission.pipeline import (
    COLLISION_CHECKS,
    RouteReport,
    arc_leg_m,
    check_or_fallback,
    check_route,
)
from mission.planner import plan_route
from mission.vehicle import VehicleProfile
from mission.world import World

__all__ = ["CheckedRoute", "RouteOptions", "WaypointMode", "export_mission_files",
           "plan_checked_route"]

#: Sample spacing of the smoothed curve used for checks and resampling.
CURVE_SPACING_M = 10.0
#: Default leg length of smoothed waypoints, as a multiple of the acceptance radius.
_SMOOTH_LEG_PER_ACCEPTANCE = 2.0
_MAX_SMOOTHED_POINTS = 300
#: Checks of the smoothed curve that do not gate a raw upload (the raw polyline's own
#: clearance and bounds are checked exactly instead).
_NOT_GATING_RAW = COLLISION_CHECKS | {"bounds_excursion_m", "smoothed_length_m"}


class WaypointMode(Enum):
    """Which polyline becomes the mission (``--waypoints``)."""

    RAW = "raw"
    SMOOTHED = "smoothed"


@dataclass(frozen=True, slots=True)
class RouteOptions:
    """``obstacles`` None means the world's inflated obstacles."""

    mode: WaypointMode = WaypointMode.RAW
    obstacles: tuple[Ellipse, ...] | None = None


@dataclass(frozen=True, eq=False)
class CheckedRoute:
    """A route that passed every gating check; ``waypoints_m`` shape (n, 2), read-only."""

    waypoints_m: FloatArray
    planner: str
    plan_s: float
    checks_s: float
    checks: tuple[Check, ...] = field(default=())
    eq2_min_value: float = math.inf

    @property
    def length_m(self) -> float:
        """Length of the uploaded polyline."""
        return path_length_m(self.waypoints_m)

    def checks_line(self) -> str:
        """One line: every check with its value."""
        parts = [f"{c.name} {c.value:.1f}" + ("" if c.ok else " (not gating, failed)")
                 for c in self.checks]
        return f"all gating checks passed; {', '.join(parts)}; uploaded polyline eq. (2) " \
               f"min {self.eq2_min_value:.3f}"


def _world_avoiding(world: World, start_m: Point, obstacles: tuple[Ellipse, ...]) -> World:
    """The world with this start and obstacles whose inflation is exactly ``obstacles``."""
    r = world.r_safe_m
    if len(obstacles) != len(world.obstacles):
        raise ValueError(f"{len(obstacles)} obstacles for a world with {len(world.obstacles)}")
    moved = tuple(
        replace(o, ellipse=Ellipse(e.cx_m, e.cy_m, e.a_m - r, e.b_m - r, e.theta_rad))
        if e != o.ellipse.inflated(r) else o
        for o, e in zip(world.obstacles, obstacles, strict=True))
    return replace(world, start_m=start_m, obstacles=moved)


def plan_checked_route(world: World, vehicle: VehicleProfile, start_m: Point,
                       options: RouteOptions = RouteOptions()) -> CheckedRoute:
    """Plan, smooth, repair and check; raises NoPathError or ConstraintViolation."""
    obstacles = options.obstacles if options.obstacles is not None else world.inflated()
    checked_world = _world_avoiding(world, start_m, obstacles)
    t0 = time.perf_counter()
    result = plan_route(start_m, world.goal_m, obstacles, bounds_m=world.bounds_m,
                        arc_leg_m=arc_leg_m(vehicle))
    plan_s = time.perf_counter() - t0
    if not result.ok:
        raise NoPathError(f"no route from ({start_m[0]:.0f}, {start_m[1]:.0f}) m to the goal: "
                          f"{result.message or result.status.value}")
    t1 = time.perf_counter()
    report = check_route(checked_world, vehicle, result, spacing_m=CURVE_SPACING_M)
    if _fails(report, options.mode):
        # the complete planner's route where SETG-TG's fails and that one passes, as
        # `companion plan` does (mission.pipeline.check_or_fallback)
        report = check_or_fallback(checked_world, vehicle, result, spacing_m=CURVE_SPACING_M)
        result = report.plan
    checks = report.checks
    raw = np.asarray(result.waypoints_m, dtype=float)
    extra: tuple[Check, ...] = ()
    if options.mode is WaypointMode.RAW:
        failed = [c for c in checks if not c.ok and c.name not in _NOT_GATING_RAW]
        if failed:
            _raise(failed, options.mode)
        waypoints = raw
    else:
        failed = [c for c in checks if not c.ok]
        if failed or report.smoothed is None:
            _raise(failed, options.mode, report.message)
        assert report.smoothed is not None
        curve = report.smoothed
        spacing = max(vehicle.min_leg_m, _SMOOTH_LEG_PER_ACCEPTANCE * vehicle.acceptance_radius_m,
                      curve.length_m / (_MAX_SMOOTHED_POINTS - 1))
        waypoints = resample_curve(curve.points_m, obstacles, min_leg_m=vehicle.min_leg_m,
                                   spacing_m=spacing, max_points=_MAX_SMOOTHED_POINTS)
        extra = (replace(check_min_leg(waypoints, vehicle.min_leg_m), name="uploaded_min_leg_m"),)
        if not extra[0].ok:
            _raise(list(extra), options.mode)
    value = check_clear(waypoints, obstacles, what=f"the {options.mode.value} route")
    x0, y0, x1, y1 = world.bounds_m
    if np.any(waypoints[:, 0] < x0) or np.any(waypoints[:, 0] > x1) or \
            np.any(waypoints[:, 1] < y0) or np.any(waypoints[:, 1] > y1):
        raise ConstraintViolation(f"the {options.mode.value} route leaves the world bounds; "
                                  f"not uploaded")
    checks_s = time.perf_counter() - t1
    waypoints = np.array(waypoints, dtype=float)
    waypoints.setflags(write=False)
    return CheckedRoute(waypoints, result.planner, plan_s, checks_s, tuple(checks) + extra,
                        value)


def _fails(report: RouteReport, mode: WaypointMode) -> bool:
    """Whether ``report`` stops an upload of ``mode`` waypoints (raw: a gating check)."""
    if mode is WaypointMode.RAW:
        return any(not c.ok and c.name not in _NOT_GATING_RAW for c in report.checks)
    return report.smoothed is None or any(not c.ok for c in report.checks)


def _raise(failed: list[Check], mode: WaypointMode, message: str = "") -> None:
    what = "; ".join(_check_text(c) for c in failed) or message
    hint = " (try --waypoints raw)" if mode is WaypointMode.SMOOTHED and any(
        c.name in COLLISION_CHECKS for c in failed) else ""
    raise ConstraintViolation(f"the {mode.value} route fails {what}; not uploaded{hint}")


def _check_text(c: Check) -> str:
    detail = f": {c.detail}" if c.detail else ""
    return f"{c.name} = {c.value:.3f} (limit {c.limit:g}){detail}"


def export_mission_files(waypoints_m: FloatArray, world: World, vehicle: VehicleProfile, *,
                         qgc: Path | None = None, wpl: Path | None = None,
                         firmware_type: int = 12,
                         fence_shape: FenceShape | None = None) -> list[Path]:
    """Write the route as the mission ``companion upload`` would send (takeoff, waypoints,
    the profile's finish): a QGroundControl ``.plan`` and/or a ``QGC WPL 110`` file. With
    ``fence_shape`` the ``.plan`` also carries the obstacles as its geofence (validated like
    an uploaded one). Home is the route's start at the origin's altitude. Returns the paths
    written."""
    frame = frame_for_world(world)
    items = build_mission(waypoints_m, frame, vehicle)
    fence: tuple[MissionItem, ...] = ()
    if fence_shape is not None:
        fence = build_fence(world.inflated(), frame, shape=fence_shape)
        try:
            validate_items(fence, mission_type=MissionType.FENCE)
        except ValueError as exc:
            raise ConstraintViolation(f"fence not written: {exc}") from exc
    lat, lon = frame.to_latlon(float(waypoints_m[0][0]), float(waypoints_m[0][1]))
    home = HomeLocation(lat, lon, frame.alt0_m)
    mav_type = 2 if vehicle.type.value == "multirotor" else 1
    written: list[Path] = []
    if qgc is not None:
        write_qgc_plan(qgc, items, fence=fence, home=home, firmware_type=firmware_type,
                       vehicle_type=mav_type,
                       cruise_speed_mps=vehicle.cruise_speed_mps,
                       hover_speed_mps=min(vehicle.cruise_speed_mps, 5.0))
        written.append(qgc)
    if wpl is not None:
        write_wpl(wpl, items, home=home)
        written.append(wpl)
    return written
