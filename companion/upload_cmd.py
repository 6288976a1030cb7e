"""``companion upload``: plan, check, upload and verify a mission (and fence).

Order of work, so that nothing half-checked reaches the vehicle:

1. load the world and profile; unless ``--from-vehicle``, plan the route, run the
   constraint checks and build and validate every item *before* opening the link;
2. connect, wait for the autopilot's heartbeat, pick its flavour (ArduPilot: home
   placeholder at seq 0 and restore-on-failure; PX4/other: atomic uploads);
3. with ``--from-vehicle``: request the telemetry streams, wait until the vehicle is ready
   (3D fix, non-zero position, pre-arm/EKF good), plan from its position, check, build;
4. upload the mission (never clearing first), download it back and compare; then the
   fence with ``--fence``;
5. print what was done and the figures; any failure is a one-line error and exit code 2.
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from companion import telemetry
from companion.config import load_vehicle, load_world
from companion.errors import ConfigError, MissionUploadError
from companion.frames import DEFAULT_ORIGIN, LocalFrame, e7_to_deg, frame_for_world
from companion.link import Link
from companion.link_args import add_link_arguments, link_config
from companion.messages import GLOBAL_FRAMES, ExtendedSysState, MavCmd, MissionItem, MissionType
from companion.mission_files import read_mission_file
from companion.mission_items import (
    DEFAULT_FENCE_VERTICES,
    DEGE7_TOLERANCE_M,
    FenceShape,
    Finish,
    HomeLocation,
    MissionOptions,
    build_fence,
    build_mission,
    check_clear,
    fence_keepout,
    for_vehicle,
    route_of_items,
    validate_items,
)
from companion.route import RouteOptions, WaypointMode, plan_checked_route
from companion.upload import MissionClient, ReplaceReport, replace_mission
from mission.errors import ConstraintViolation
from mission.geometry import Ellipse, Point
from mission.vehicle import VehicleProfile
from mission.world import World

__all__ = ["DEFAULT_ORIGIN", "HELP", "NAME", "add_arguments", "run", "upload"]

log = logging.getLogger(__name__)

NAME = "upload"
HELP = "plan a route, check it, upload it as a mission (and fence) and verify the read-back"

_LANDED_IN_AIR = 2


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options."""
    parser.add_argument("world", nargs="?", type=Path,
                        help="world YAML (required unless --mission; with --mission it is "
                             "used to check the file's route against the obstacles)")
    add_link_arguments(parser)
    parser.add_argument("--vehicle", type=Path, metavar="V", help="vehicle profile YAML "
                        "(default: the fixed-wing profile)")
    parser.add_argument("--waypoints", choices=[m.value for m in WaypointMode],
                        default=WaypointMode.RAW.value,
                        help="raw: the planner's tangent route; smoothed: the B-spline curve "
                             "resampled to legs >= the profile's min_leg_m (default raw)")
    parser.add_argument("--from-vehicle", action="store_true",
                        help="plan from the vehicle's current position instead of the "
                             "world's start (waits until the vehicle is ready)")
    parser.add_argument("--fence", action="store_true",
                        help="also upload the obstacles as fence exclusion zones (and plan "
                             "outside them, so the autopilot's fence never trips on the route)")
    parser.add_argument("--fence-shape", choices=[s.value for s in FenceShape],
                        default=FenceShape.POLYGON.value,
                        help=f"polygon: {DEFAULT_FENCE_VERTICES}-gon circumscribing each "
                             f"inflated ellipse; circle: radius = semi-major axis")
    parser.add_argument("--mission", type=Path, metavar="FILE",
                        help="upload this .plan / .waypoints / .json instead of planning")
    parser.add_argument("--finish", choices=[f.value for f in Finish],
                        help="last item: loiter (fixed-wing default), land (multirotor "
                             "default), rtl or none")
    parser.add_argument("--no-takeoff", action="store_true",
                        help="no NAV_TAKEOFF first (also implied when the vehicle reports "
                             "itself in the air)")
    parser.add_argument("--no-verify", action="store_true",
                        help="skip the download-and-compare after the upload")
    parser.add_argument("--ready-timeout", type=float, default=60.0, metavar="S",
                        help="seconds to wait for a ready vehicle with --from-vehicle "
                             "(default 60)")


def _emit(text: str) -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


@dataclass(frozen=True, slots=True)
class _Prepared:
    """Everything decided before the link is needed."""

    items: tuple[MissionItem, ...]
    fence: tuple[MissionItem, ...]
    home: HomeLocation
    summary: list[str]


def _keepouts(world: World, args: argparse.Namespace) -> tuple[Ellipse, ...]:
    inflated = world.inflated()
    if not args.fence:
        return inflated
    return fence_keepout(inflated, shape=FenceShape(args.fence_shape))


def _plan(world: World, vehicle: VehicleProfile, start_m: Point, frame: LocalFrame,
          args: argparse.Namespace, *, airborne: bool) -> _Prepared:
    keepouts = _keepouts(world, args)
    route = plan_checked_route(world, vehicle, start_m,
                               RouteOptions(mode=WaypointMode(args.waypoints),
                                            obstacles=keepouts))
    options = MissionOptions(takeoff=not (args.no_takeoff or airborne),
                             finish=Finish(args.finish) if args.finish else None)
    items = build_mission(route.waypoints_m, frame, vehicle, options)
    try:
        validate_items(items, mission_type=MissionType.MISSION)
    except ValueError as exc:
        raise ConstraintViolation(f"mission not uploaded: {exc}") from exc
    # the items as the vehicle will hold them (1e-7 degree integers), checked once more
    check_clear(route_of_items(items, frame), keepouts, what="the mission's route",
                tol_m=DEGE7_TOLERANCE_M)
    fence: tuple[MissionItem, ...] = ()
    if args.fence:
        fence = build_fence(world.inflated(), frame, shape=FenceShape(args.fence_shape))
    lat, lon = frame.to_latlon(*start_m)
    home = HomeLocation(lat, lon, frame.alt0_m)
    summary = [
        f"planned: {route.planner}, {len(route.waypoints_m)} waypoints ({args.waypoints}), "
        f"{route.length_m / 1000:.2f} km, plan {route.plan_s * 1000:.1f} ms, "
        f"checks {route.checks_s * 1000:.1f} ms",
        f"checks: {route.checks_line()}",
    ]
    return _Prepared(items, fence, home, summary)


def _from_file(args: argparse.Namespace) -> _Prepared:
    mf = read_mission_file(args.mission)
    try:
        validate_items(mf.items, mission_type=MissionType.MISSION)
        if args.fence and mf.fence:
            validate_items(mf.fence, mission_type=MissionType.FENCE)
    except ValueError as exc:
        raise ConfigError(f"{args.mission}: {exc}") from exc
    summary = [f"mission file: {args.mission} ({len(mf.items)} items, "
               f"{len(mf.fence)} fence items)"]
    fence = mf.fence if args.fence else ()
    if args.world is not None:
        world = load_world(args.world)
        frame = frame_for_world(world)
        route = route_of_items(mf.items, frame)
        if len(route) >= 2:
            value = check_clear(route, world.inflated(), what=f"the route of {args.mission}",
                                tol_m=DEGE7_TOLERANCE_M)
            summary.append(f"checks: route clear of {len(world.obstacles)} inflated obstacles "
                           f"(min eq. (2) value {value:.3f})")
        if args.fence and not fence:
            fence = build_fence(world.inflated(), frame, shape=FenceShape(args.fence_shape))
    elif args.fence and not fence:
        raise ConfigError("--fence with --mission needs a fence in the file or a WORLD")
    else:
        summary.append("checks: none (no WORLD given to check the file's route against)")
    home = mf.home
    if home is None:
        first = next((it for it in mf.items if it.frame in GLOBAL_FRAMES and (it.x or it.y)),
                     None)
        home = HomeLocation(e7_to_deg(first.x), e7_to_deg(first.y), 0.0) if first else \
            HomeLocation(DEFAULT_ORIGIN.lat_deg, DEFAULT_ORIGIN.lon_deg, DEFAULT_ORIGIN.alt_m)
    return _Prepared(tuple(mf.items), tuple(fence), home, summary)


def _report_line(kind: str, rep: ReplaceReport, n_real: int, flavour_note: str) -> str:
    verified = (f", verified by download in {rep.verify_duration_s:.3f} s" if rep.verified
                else ", not verified")
    retries = f", {rep.upload.resends} resends" if rep.upload.resends else ""
    denied = f", {rep.upload.denied} DENIED retried" if rep.upload.denied else ""
    return (f"{kind}: {n_real} items{flavour_note} uploaded in {rep.upload.duration_s:.3f} s"
            f"{retries}{denied}{verified}")


async def upload(args: argparse.Namespace) -> int:
    """Run the command; returns the exit code."""
    if args.mission is None and args.world is None:
        raise ConfigError("upload needs a WORLD file or --mission FILE")
    vehicle_profile = load_vehicle(args.vehicle)
    prepared: _Prepared | None = None
    world: World | None = None
    if args.mission is not None:
        prepared = _from_file(args)
    else:
        world = load_world(args.world)
        if not args.from_vehicle:
            prepared = _plan(world, vehicle_profile, world.start_m, frame_for_world(world), args,
                             airborne=False)
    config = link_config(args, NAME)
    async with await Link.open(config) as link:
        info = await link.wait_vehicle(args.heartbeat_timeout)
        flavour = info.flavour
        _emit(f"vehicle {info.system_id}/{info.component_id}: {flavour.value} (autopilot "
              f"{info.autopilot}, MAV_TYPE {info.mav_type}) on {link.url}")
        if prepared is None:
            assert world is not None
            prepared = await _plan_from_vehicle(link, world, vehicle_profile, args)
        for line in prepared.summary:
            _emit(line)
        client = MissionClient(link)
        vehicle_items = for_vehicle(prepared.items, flavour, prepared.home)
        note = " (+ home placeholder at seq 0)" if len(vehicle_items) > len(prepared.items) \
            else ""
        rep = await replace_mission(client, vehicle_items, verify=not args.no_verify)
        _emit(_report_line("mission", rep, len(prepared.items), note))
        if rep.backup_count is not None:
            _emit(f"  (previous mission of {rep.backup_count} items kept as a backup for the "
                  f"non-atomic upload)")
        if prepared.fence:
            try:
                frep = await replace_mission(client, prepared.fence,
                                             mission_type=MissionType.FENCE,
                                             verify=not args.no_verify)
            except MissionUploadError as exc:
                raise MissionUploadError(
                    f"the mission was uploaded and verified, but the fence upload failed: "
                    f"{exc}", result=exc.result, step=f"fence {exc.step}") from exc
            _emit(_report_line("fence", frep, len(prepared.fence), _fence_note(prepared.fence)))
        stats = link.stats()
    _emit(f"link: {stats.packets_sent} frames sent, {stats.packets_received} received"
          + (f", {stats.unsigned_rejected} unsigned rejected" if stats.unsigned_rejected else ""))
    if config.tlog_path is not None:
        _emit(f"tlog: {config.tlog_path}")
    return 0


def _fence_note(fence: Sequence[MissionItem]) -> str:
    polygons = 0
    circles = 0
    i = 0
    while i < len(fence):
        it = fence[i]
        if it.command in (MavCmd.NAV_FENCE_POLYGON_VERTEX_EXCLUSION,
                          MavCmd.NAV_FENCE_POLYGON_VERTEX_INCLUSION):
            polygons += 1
            i += max(int(it.param1), 1)
            continue
        circles += 1
        i += 1
    parts = [f"{polygons} polygons"] if polygons else []
    if circles:
        parts.append(f"{circles} circles")
    return f" ({', '.join(parts)})"


async def _plan_from_vehicle(link: Link, world: World, vehicle: VehicleProfile,
                             args: argparse.Namespace) -> _Prepared:
    started = time.perf_counter()
    await telemetry.request_streams(link)
    state = await telemetry.wait_ready(link, timeout_s=args.ready_timeout)
    assert state.position is not None
    frame = frame_for_world(world)
    start_m = frame.to_local(state.position.lat_deg, state.position.lon_deg)
    _emit(f"vehicle ready after {time.perf_counter() - started:.1f} s at "
          f"{state.position.lat_deg:.7f}, {state.position.lon_deg:.7f} = local "
          f"({start_m[0]:.1f}, {start_m[1]:.1f}) m")
    if not world.in_bounds(*start_m):
        raise ConstraintViolation(
            f"the vehicle at local ({start_m[0]:.0f}, {start_m[1]:.0f}) m is outside the "
            f"world bounds {world.bounds_m}")
    for k, e in enumerate(_keepouts(world, args)):
        if e.contains(*start_m):
            raise ConstraintViolation(
                f"the vehicle at local ({start_m[0]:.0f}, {start_m[1]:.0f}) m is inside the "
                f"inflated obstacle {world.obstacles[k].label}; no route from there")
    ext = link.latest(ExtendedSysState)
    airborne = ext is not None and isinstance(ext.message, ExtendedSysState) \
        and ext.message.landed_state == _LANDED_IN_AIR
    prepared = _plan(world, vehicle, start_m, frame, args, airborne=airborne)
    home = prepared.home
    if state.home is not None:
        home = HomeLocation(e7_to_deg(state.home.latitude), e7_to_deg(state.home.longitude),
                            state.home.altitude / 1000.0)
    return replace(prepared, home=home)


def run(args: argparse.Namespace) -> int:
    """Entry point for the CLI registry."""
    return asyncio.run(upload(args))

