"""``companion plan``: plan a world file, smooth and check the route, report it.

Exit status: 0 when the route and its smoothed curve pass every check, 2 for bad input
(reported by :mod:`companion.cli` as one line), 3 when no path exists, 4 when a check fails.
The planning time is measured here, at the edge, with :func:`time.perf_counter`.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from companion.config import load_vehicle, load_world
from companion.errors import ConfigError
from companion.exit_codes import ExitCode
from companion.mission_items import FenceShape
from companion.outputs import check_output, check_suffix
from companion.route_file import route_document, write_route_json
from mission.constraints import Check
from mission.pipeline import RouteReport, RouteStatus, arc_leg_m, check_or_fallback
from mission.planner import plan_world
from mission.result import PlannerKind
from mission.smoothing import DEFAULT_SPACING_M
from mission.vehicle import VehicleProfile
from mission.world import World

__all__ = ["EXIT_FAILED", "EXIT_NO_PATH", "HELP", "NAME", "add_arguments", "format_report", "run"]

NAME = "plan"
HELP = "plan a route through a world file, smooth it and check the flight constraints"
EXIT_NO_PATH = ExitCode.NO_PATH
EXIT_FAILED = ExitCode.CHECK_FAILED

# Checks whose value must stay at or below the limit (all others: at or above).
_AT_MOST = frozenset({"route_length_m", "smoothed_length_m", "bounds_excursion_m"})


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Register the options of ``companion plan``."""
    parser.add_argument("world", type=Path, help="world file (YAML, see the README)")
    parser.add_argument("--vehicle", type=Path, default=None, metavar="V.yaml",
                        help="vehicle profile (default: the fixed-wing profile, 200 m turns)")
    parser.add_argument("--planner", choices=[k.value for k in PlannerKind],
                        default=PlannerKind.SETG_TG.value,
                        help="setg-tg (default; complete fallback) or optimal")
    parser.add_argument("--shorten", action="store_true",
                        help="run the shortening pass on the planned route")
    parser.add_argument("--spacing", type=float, default=DEFAULT_SPACING_M, metavar="M",
                        help=f"sample spacing of the smoothed curve in metres "
                             f"(default {DEFAULT_SPACING_M:g})")
    parser.add_argument("--out", type=Path, default=None, metavar="route.json",
                        help="write the route, the smoothed curve and the checks as JSON")
    parser.add_argument("--plot", type=Path, default=None, metavar="route.png",
                        help="draw the obstacles, the route and the smoothed curve")
    parser.add_argument("--qgc", type=Path, default=None, metavar="F.plan",
                        help="write the route as a QGroundControl .plan mission (when it passes)")
    parser.add_argument("--wpl", type=Path, default=None, metavar="F.waypoints",
                        help="write the route as a QGC WPL 110 .waypoints mission (when it passes)")
    parser.add_argument("--fence", action="store_true",
                        help="with --qgc: put the obstacles in the .plan as its geofence "
                             "(exclusion zones containing each inflated ellipse)")
    parser.add_argument("--fence-shape", choices=[s.value for s in FenceShape],
                        default=FenceShape.POLYGON.value,
                        help="with --fence: polygon (default) or circle per obstacle")


def _fmt(value: float) -> str:
    return f"{value:.6g}" if math.isfinite(value) else ("inf" if value > 0 else "-inf")


def _check_line(c: Check) -> str:
    op = "<=" if c.name in _AT_MOST else ">="
    mark = "ok  " if c.ok else "FAIL"
    tail = f"  ({c.detail})" if c.detail else ""
    return f"  {mark} {c.name:<20} {_fmt(c.value):>12} {op} {_fmt(c.limit)}{tail}"


def format_report(report: RouteReport, world: World, vehicle: VehicleProfile, *,
                  planner_time_ms: float, check_time_ms: float) -> str:
    """The human-readable report printed by ``companion plan``."""
    u, unit = world.units, world.unit_m
    lines = [
        f"world {world.name}: {len(world.obstacles)} obstacles, r_safe {world.r_safe_m / unit:g} "
        f"{u}; vehicle {vehicle.type.value}, min turn radius "
        f"{vehicle.min_turn_radius_m / unit:g} {u}",
        f"planner: {report.plan.planner}",
    ]
    if report.plan.ok:
        lines.append(f"waypoints ({u}):")
        lines.extend(f"  {i:3d} {x / unit:12.6g} {y / unit:12.6g}"
                     for i, (x, y) in enumerate(report.plan.waypoints_m))
        lines.append(f"length: {report.plan.length_m / unit:.6g} {u} "
                     f"(raw {report.plan.raw_length_m / unit:.6g} {u})")
        labels = tuple(o.label for o in world.obstacles)
        if report.plan.short_legs:
            lines.append(f"legs under {arc_leg_m(vehicle):g} m (max(min_leg_m, 2 x "
                         f"acceptance_radius_m)) that the geometry leaves:")
            lines.extend(f"  {leg.describe(labels)}" for leg in report.plan.short_legs)
    fly = report.flyable
    if fly is not None:
        what = ("plain B-spline" if not fly.repaired else
                f"repaired: {len(fly.corners)} fillet corners, "
                f"{sum(c.merged > 1 for c in fly.corners)} merged, "
                f"{sum(c.pushed_m > 0.0 for c in fly.corners)} pushed")
        verified = "verified collision-free" if report.smoothed is not None else "REJECTED"
        lines.append(f"smoothed: {fly.path.length_m / unit:.6g} {u}, {len(fly.path.points_m)} "
                     f"samples at <= {fly.path.spacing_m / unit:g} {u} ({what}; {verified})")
    if report.clearance is not None:
        k = report.clearance.obstacle
        label = world.obstacles[k].label if 0 <= k < len(world.obstacles) else "none"
        lines.append(f"min clearance to the inflated outlines (obstacle + r_safe): "
                     f"{_fmt(report.clearance.clearance_m / unit)} {u} ({label})")
    if report.checks:
        lines.append("checks (SI units, as the names say):")
        lines.extend(_check_line(c) for c in report.checks)
    lines.append(f"plan time: {planner_time_ms + check_time_ms:.1f} ms (planner "
                 f"{planner_time_ms:.1f} ms, smoothing and checks {check_time_ms:.1f} ms)")
    lines.append(f"status: {report.status.value}")
    return "\n".join(lines)


def _check_outputs(args: argparse.Namespace) -> None:
    """Every output is checked before planning: a typo costs nothing."""
    if args.qgc is not None:
        check_suffix(args.qgc, "--qgc", [".plan"])
    if args.wpl is not None:
        check_suffix(args.wpl, "--wpl", [".waypoints", ".txt", ".wp"])
    if args.out is not None:
        check_suffix(args.out, "--out", [".json"])
    if args.fence and args.qgc is None:
        raise ConfigError("--fence: only a --qgc .plan file carries a geofence; give --qgc")
    for option, path in (("--out", args.out), ("--plot", args.plot), ("--qgc", args.qgc),
                         ("--wpl", args.wpl)):
        if path is not None:
            check_output(path, option)


def run(args: argparse.Namespace) -> int:
    """Run ``companion plan``; returns the exit status."""
    _check_outputs(args)
    world = load_world(args.world)
    vehicle = load_vehicle(args.vehicle)
    spacing = float(args.spacing)
    if not (math.isfinite(spacing) and spacing > 0.0):
        raise ConfigError(f"--spacing: expected a distance > 0 m, got {args.spacing!r}")
    planner = PlannerKind(args.planner)
    if (args.qgc or args.wpl) and world.origin is None:
        sys.stderr.write(f"companion plan: warning: world {world.name!r} has no origin: the "
                         f"mission files place it at the default origin (the simulators' "
                         f"location); add origin: to the world file\n")

    t0 = time.perf_counter()
    plan = plan_world(world, planner=planner, shorten=args.shorten, arc_leg_m=arc_leg_m(vehicle))
    t1 = time.perf_counter()
    # A SETG-TG route that fails a check is replaced by the optimal planner's when that one
    # passes (its planning time is then part of the second figure).
    report = check_or_fallback(world, vehicle, plan, spacing_m=spacing)
    t2 = time.perf_counter()
    planner_ms, check_ms = (t1 - t0) * 1e3, (t2 - t1) * 1e3

    sys.stdout.write(format_report(report, world, vehicle, planner_time_ms=planner_ms,
                                   check_time_ms=check_ms) + "\n")
    if args.out is not None:
        write_route_json(args.out, route_document(report, world, planner_time_ms=planner_ms,
                                                  check_time_ms=check_ms))
    if args.plot is not None:
        from companion.plot import plot_report

        plot_report(report, world, args.plot)
        sys.stdout.write(f"plot: {args.plot}\n")
    if (args.qgc or args.wpl) and report.ok:
        from companion.route import export_mission_files

        shape = FenceShape(args.fence_shape) if args.fence else None
        for path in export_mission_files(report.waypoints_m, world, vehicle, qgc=args.qgc,
                                         wpl=args.wpl, fence_shape=shape):
            sys.stdout.write(f"mission file: {path}\n")
    elif args.qgc or args.wpl:
        names = " and ".join(str(p) for p in (args.qgc, args.wpl) if p is not None)
        sys.stdout.write(f"mission file: {names} NOT written (the route did not pass)\n")
    if report.status is RouteStatus.NO_PATH:
        sys.stderr.write(f"companion plan: no path: {report.message}\n")
        return EXIT_NO_PATH
    if report.status is RouteStatus.FAILED:
        sys.stderr.write(f"companion plan: check failed: {report.message}\n")
        return EXIT_FAILED
    return 0
