"""``companion upload``: plan, check, upload and verify a mission (and fence, rally points).

Order of work, so that nothing half-checked reaches the vehicle:

1. check the options and outputs (the .tlog's folder, the URL, the key); load the world
   and profile; unless the plan needs the vehicle's position (``--from-vehicle``,
   ``--origin-from-vehicle``), plan the route, run the constraint checks and build and
   validate every item — mission *and* fence — *before* opening the link;
2. connect, wait for the autopilot's heartbeat, pick its flavour (ArduPilot: home
   placeholder at seq 0 and restore-on-failure; PX4/other: atomic uploads);
3. compare the world's placement with where the vehicle is (:mod:`companion.placement`):
   refuse a vehicle more than ``--max-vehicle-offset`` outside the world's bounds;
4. with ``--from-vehicle``: wait until the vehicle is ready (3D fix, non-zero position,
   pre-arm/EKF good), plan from its position, check, build;
5. upload the mission (never clearing first), download it back and compare; then the
   fence and the rally points;
6. print what was done and the figures. Failures are one line and an exit code of
   :class:`~companion.exit_codes.ExitCode`. Ctrl-C during a transfer cancels it on the
   vehicle (MISSION_ACK OPERATION_CANCELLED) and says what the vehicle now holds; on a
   non-atomic autopilot (ArduPilot) the previous list is restored first.
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

from companion import telemetry
from companion.config import load_vehicle, load_world
from companion.errors import ConfigError, LinkError, LinkTimeoutError, MissionUploadError
from companion.frames import DEFAULT_ORIGIN, LocalFrame, e7_to_deg, frame_for_world
from companion.link import Link
from companion.link_args import add_link_arguments, link_config, wait_for_vehicle
from companion.messages import (
    GLOBAL_FRAMES,
    ExtendedSysState,
    Flavour,
    MavCmd,
    MissionItem,
    MissionResult,
    MissionType,
)
from companion.mission_files import read_mission_file
from companion.mission_items import (
    DEFAULT_FENCE_VERTICES,
    DEGE7_TOLERANCE_M,
    MAX_ITEMS,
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
from companion.placement import (
    DEFAULT_MAX_OFFSET_M,
    VehicleFix,
    check_vehicle_in_world,
    frame_with_start_at,
    vehicle_fix,
)
from companion.route import RouteOptions, WaypointMode, plan_checked_route
from companion.upload import CancelledTransfer, MissionClient, ReplaceReport, replace_mission
from mission.errors import ConstraintViolation
from mission.geometry import Ellipse, Point
from mission.vehicle import VehicleProfile
from mission.world import World

__all__ = ["DEFAULT_ORIGIN", "HELP", "NAME", "add_arguments", "run", "upload"]

log = logging.getLogger(__name__)

NAME = "upload"
HELP = "plan a route, check it, upload it as a mission (and fence) and verify the read-back"

_LANDED_IN_AIR = 2
#: How long a Ctrl-C'd upload may take to restore the previous list (non-atomic autopilots).
_RESTORE_TIMEOUT_S = 15.0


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
                        help="upload this .plan / .waypoints / .json instead of planning "
                             "(checked against WORLD's bounds and obstacles when given)")
    parser.add_argument("--rally", action="store_true",
                        help="also upload the --mission file's rally points")
    parser.add_argument("--origin-from-vehicle", action="store_true",
                        help="place the world with its start at the vehicle's home (for a "
                             "world without an origin, or to fly it elsewhere)")
    parser.add_argument("--max-vehicle-offset", type=float, default=DEFAULT_MAX_OFFSET_M,
                        metavar="M",
                        help=f"refuse when the vehicle is more than M metres outside the "
                             f"world's bounds (default {DEFAULT_MAX_OFFSET_M:g})")
    parser.add_argument("--no-origin-check", action="store_true",
                        help="upload even when the vehicle is far from the world (or reports "
                             "no position within 5 s)")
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


def _warn(text: str) -> None:
    """A warning on a line of its own (stderr), never in the middle of other output."""
    sys.stdout.flush()
    sys.stderr.write(f"companion upload: warning: {text}\n")
    sys.stderr.flush()


@dataclass(frozen=True, slots=True)
class _Prepared:
    """Everything decided before the link is needed."""

    items: tuple[MissionItem, ...]
    fence: tuple[MissionItem, ...]
    home: HomeLocation
    summary: list[str]
    rally: tuple[MissionItem, ...] = ()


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
        _check_fence(fence, args, world)
    lat, lon = frame.to_latlon(*start_m)
    home = HomeLocation(lat, lon, frame.alt0_m)
    summary = [
        f"planned: {route.planner}, {len(route.waypoints_m)} waypoints ({args.waypoints}), "
        f"{route.length_m / 1000:.2f} km, plan {route.plan_s * 1000:.1f} ms, "
        f"checks {route.checks_s * 1000:.1f} ms",
        f"checks: {route.checks_line()}",
    ]
    return _Prepared(items, fence, home, summary)


def _check_fence(fence: Sequence[MissionItem], args: argparse.Namespace,
                 world: World | None) -> None:
    """The fence is validated with the mission, before the link opens (never a mission
    planned around a fence the vehicle then refuses)."""
    try:
        validate_items(fence, mission_type=MissionType.FENCE)
    except ValueError as exc:
        hint = ""
        if len(fence) > MAX_ITEMS and world is not None and \
                FenceShape(args.fence_shape) is FenceShape.POLYGON:
            hint = (f"; --fence-shape circle needs {len(world.obstacles)} items, one per "
                    f"obstacle")
        raise ConstraintViolation(f"fence not uploadable: {exc}{hint}; nothing was "
                                  f"uploaded") from exc


def _check_in_bounds(route: Sequence[Point], world: World, what: str) -> None:
    tol = DEGE7_TOLERANCE_M
    x0, y0, x1, y1 = world.bounds_m
    for k, (x, y) in enumerate(route):
        if not (x0 - tol <= x <= x1 + tol and y0 - tol <= y <= y1 + tol):
            raise ConstraintViolation(
                f"{what}: point {k} at local ({x:.0f}, {y:.0f}) m is outside the bounds "
                f"{list(world.bounds_m)} of world {world.name!r}; nothing was uploaded")


def _from_file(args: argparse.Namespace) -> _Prepared:
    mf = read_mission_file(args.mission)
    try:
        validate_items(mf.items, mission_type=MissionType.MISSION)
        if args.fence and mf.fence:
            validate_items(mf.fence, mission_type=MissionType.FENCE)
        if args.rally and mf.rally:
            validate_items(mf.rally, mission_type=MissionType.RALLY)
    except ValueError as exc:
        raise ConfigError(f"{args.mission}: {exc}") from exc
    if args.rally and not mf.rally:
        raise ConfigError(f"--rally: {args.mission} has no rally points")
    summary = [f"mission file: {args.mission} ({len(mf.items)} items, "
               f"{len(mf.fence)} fence items, {len(mf.rally)} rally points)"]
    fence = mf.fence if args.fence else ()
    if mf.fence and not args.fence:
        summary.append(f"fence: the file's {len(mf.fence)} fence items are NOT uploaded "
                       f"(pass --fence to upload them)")
    if mf.rally and not args.rally:
        summary.append(f"rally: the file's {len(mf.rally)} rally points are NOT uploaded "
                       f"(pass --rally to upload them)")
    if args.world is not None:
        world = load_world(args.world)
        frame = frame_for_world(world)
        route = route_of_items(mf.items, frame)
        what = f"the route of {args.mission}"
        _check_in_bounds([(float(x), float(y)) for x, y in route], world, what)
        if len(route) >= 2:
            value = check_clear(route, world.inflated(), what=what, tol_m=DEGE7_TOLERANCE_M)
            summary.append(f"checks: route inside the bounds and clear of "
                           f"{len(world.obstacles)} inflated obstacles (min eq. (2) value "
                           f"{value:.3f})")
        if args.fence and not fence:
            fence = build_fence(world.inflated(), frame, shape=FenceShape(args.fence_shape))
            _check_fence(fence, args, world)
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
    rally = tuple(mf.rally) if args.rally else ()
    return _Prepared(tuple(mf.items), tuple(fence), home, summary, rally)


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
    if args.rally and args.mission is None:
        raise ConfigError("--rally uploads the rally points of a --mission file; give one")
    if args.mission is not None and (args.from_vehicle or args.origin_from_vehicle):
        raise ConfigError("--from-vehicle and --origin-from-vehicle plan a WORLD; they do "
                          "not apply to --mission")
    if not args.max_vehicle_offset >= 0:
        raise ConfigError(f"--max-vehicle-offset: expected metres >= 0, got "
                          f"{args.max_vehicle_offset}")
    config = link_config(args, NAME)
    vehicle_profile = load_vehicle(args.vehicle)
    prepared: _Prepared | None = None
    world: World | None = None
    if args.mission is not None:
        prepared = _from_file(args)
        if args.world is not None:
            world = load_world(args.world)
    else:
        world = load_world(args.world)
        if not (args.from_vehicle or args.origin_from_vehicle):
            prepared = _plan(world, vehicle_profile, world.start_m, frame_for_world(world), args,
                             airborne=False)
    if world is not None and world.origin is None and not args.origin_from_vehicle:
        _warn(f"world {world.name!r} has no origin: placed at the default "
              f"{DEFAULT_ORIGIN.lat_deg}, {DEFAULT_ORIGIN.lon_deg} (the simulators' default "
              f"location); add origin: to the world file, or use --origin-from-vehicle")
    async with await Link.open(config) as link:
        info = await wait_for_vehicle(link, args)
        flavour = info.flavour
        _emit(f"vehicle {info.system_id}/{info.component_id}: {flavour.value} (autopilot "
              f"{info.autopilot}, MAV_TYPE {info.mav_type}) on {link.url}")
        placed: tuple[LocalFrame, VehicleFix | None] | None = None
        if world is not None and not args.from_vehicle:
            placed = await _place(link, world, args)
        elif world is None and prepared is not None:
            await _check_file_near_vehicle(link, prepared, args)
        if prepared is None:
            assert world is not None
            if args.from_vehicle:
                prepared = await _plan_from_vehicle(link, world, vehicle_profile, args)
            else:  # --origin-from-vehicle: the world's start at the vehicle's home
                assert placed is not None and placed[1] is not None
                frame, fix = placed[0], placed[1]
                prepared = replace(_plan(world, vehicle_profile, world.start_m, frame, args,
                                         airborne=False),
                                   home=HomeLocation(fix.lat_deg, fix.lon_deg, fix.alt_m))
        for line in prepared.summary:
            _emit(line)
        session = _Session(MissionClient(link))
        try:
            await _transfer(session, prepared, flavour, args)
        except asyncio.CancelledError:
            await _after_interrupt(session, flavour)
            raise
        stats = link.stats()
    _emit(f"link: {stats.packets_sent} frames sent, {stats.packets_received} received"
          + (f", {stats.unsigned_rejected} unsigned rejected" if stats.unsigned_rejected else ""))
    if config.tlog_path is not None:
        _emit(f"tlog: {config.tlog_path}")
    return 0


@dataclass(slots=True)
class _Session:
    """The transfers of one run (mutable): the client, and the backup of a non-atomic
    upload, kept so that Ctrl-C can restore it."""

    client: MissionClient
    backup: tuple[MissionItem, ...] | None = None


async def _place(link: Link, world: World,
                 args: argparse.Namespace) -> tuple[LocalFrame, VehicleFix | None]:
    """The world's frame, checked against (or, with --origin-from-vehicle, placed at)
    where the vehicle is; and the vehicle's fix, if it reported one."""
    frame = frame_for_world(world)
    if args.no_origin_check and not args.origin_from_vehicle:
        _emit("origin: not checked (--no-origin-check)")
        return frame, None
    fix = await vehicle_fix(link)
    if fix is None:
        if args.origin_from_vehicle:
            raise LinkTimeoutError(f"--origin-from-vehicle: the vehicle on {link.url} "
                                   f"reported neither home nor a position within 5 s")
        # a vehicle without a fix yet (just booted, indoors) cannot fly the mission before
        # it has one; say so, on a line of its own, and go on
        _warn(f"the world's placement was not checked: the vehicle on {link.url} reported "
              f"neither home nor a position within 5 s (no GPS fix yet?); check that it is "
              f"at world {world.name!r} before flying")
        return frame, None
    if args.origin_from_vehicle:
        frame = frame_with_start_at(world, fix)
        _emit(f"origin: world start placed at the vehicle's {fix.source} {fix.lat_deg:.7f}, "
              f"{fix.lon_deg:.7f} (--origin-from-vehicle)")
        return frame, fix
    offset = check_vehicle_in_world(world, frame, fix, max_offset_m=args.max_vehicle_offset)
    where = "inside the world's bounds" if offset == 0.0 else \
        f"{offset:.0f} m outside the world's bounds"
    _emit(f"origin: vehicle {fix.source} {fix.lat_deg:.7f}, {fix.lon_deg:.7f} is {where} "
          f"(limit {args.max_vehicle_offset:g} m)")
    return frame, fix


async def _check_file_near_vehicle(link: Link, prepared: _Prepared,
                                   args: argparse.Namespace) -> None:
    """``--mission FILE`` without a WORLD: the file's nearest position must be within
    ``--max-vehicle-offset`` of the vehicle (a mission planned for elsewhere is refused)."""
    if args.no_origin_check:
        _emit("origin: not checked (--no-origin-check)")
        return
    fix = await vehicle_fix(link)
    if fix is None:
        _warn(f"the mission's placement was not checked: the vehicle on {link.url} reported "
              f"neither home nor a position within 5 s (no GPS fix yet?); check that it is "
              f"where {args.mission} is before flying")
        return
    at_vehicle = LocalFrame(fix.lat_deg, fix.lon_deg, fix.alt_m)
    route = route_of_items(prepared.items, at_vehicle)
    if len(route) == 0:
        return
    nearest = min(math.hypot(float(x), float(y)) for x, y in route)
    if nearest > args.max_vehicle_offset:
        raise ConstraintViolation(
            f"the vehicle ({fix.source} {fix.lat_deg:.6f}, {fix.lon_deg:.6f}) is "
            f"{nearest / 1000:.1f} km from the nearest position of {args.mission}; limit "
            f"{args.max_vehicle_offset / 1000:g} km (--max-vehicle-offset). Nothing was "
            f"uploaded")
    _emit(f"origin: the mission's nearest position is {nearest:.0f} m from the vehicle's "
          f"{fix.source} (limit {args.max_vehicle_offset:g} m)")


async def _transfer(session: _Session, prepared: _Prepared, flavour: Flavour,
                    args: argparse.Namespace) -> None:
    client = session.client
    vehicle_items = for_vehicle(prepared.items, flavour, prepared.home)
    note = " (+ home placeholder at seq 0)" if len(vehicle_items) > len(prepared.items) \
        else ""
    backup = None
    if not flavour.atomic_upload:
        # downloaded here (not inside replace_mission) so that Ctrl-C can restore it too
        backup = (await client.download(mission_type=MissionType.MISSION)).items
        _emit(f"  (previous mission of {len(backup)} items kept as a backup for the "
              f"non-atomic upload)")
    session.backup = backup
    rep = await replace_mission(client, vehicle_items, previous=backup,
                                verify=not args.no_verify)
    _emit(_report_line("mission", rep, len(prepared.items), note))
    for kind, items, mt in (("fence", prepared.fence, MissionType.FENCE),
                            ("rally", prepared.rally, MissionType.RALLY)):
        if not items:
            continue
        try:
            frep = await replace_mission(client, items, mission_type=mt,
                                         verify=not args.no_verify)
        except MissionUploadError as exc:
            hint = ""
            if kind == "fence" and exc.result == MissionResult.NO_SPACE and \
                    args.mission is None and FenceShape(args.fence_shape) is FenceShape.POLYGON:
                # ArduPilot's fence storage is far smaller than 700 items on many boards
                hint = (" (this vehicle has less fence storage: --fence-shape circle needs "
                        "one item per obstacle)")
            raise MissionUploadError(
                f"the mission was uploaded and verified, but the {kind} upload failed: "
                f"{exc}{hint}; the vehicle holds the new mission without that {kind}",
                result=exc.result, step=f"{kind} {exc.step}") from exc
        extra = _fence_note(items) if kind == "fence" else ""
        _emit(_report_line(kind, frep, len(items), extra))


async def _after_interrupt(session: _Session, flavour: Flavour) -> None:
    """Ctrl-C: the transfer was cancelled on the vehicle; say what it holds now."""
    client = session.client
    cut: CancelledTransfer | None = client.cancelled
    name = {MissionType.FENCE: "fence", MissionType.RALLY: "rally points"}.get(
        MissionType(cut.mission_type) if cut else MissionType.MISSION, "mission")
    if cut is None:
        _warn("interrupted between transfers: what was reported as uploaded above is on the "
              "vehicle; nothing else was changed")
        return
    if not cut.upload:
        _warn(f"interrupted while reading the {name} back: the vehicle holds the new {name} "
              f"(its upload was accepted) but it was not verified; the download was "
              f"cancelled (MISSION_ACK CANCELLED)")
        return
    if flavour.atomic_upload:
        _warn(f"interrupted during the {name} upload: cancelled on the vehicle (MISSION_ACK "
              f"CANCELLED); its uploads are atomic, so it keeps its previous {name}")
        return
    backup = session.backup if cut.mission_type == MissionType.MISSION else None
    if backup is None:
        _warn(f"interrupted during the {name} upload: cancelled on the vehicle; "
              f"{flavour.value} writes items as they arrive, so its {name} may now be a mix "
              f"of old and new items: upload a complete one before flying in AUTO")
        return
    _warn(f"interrupted during the {name} upload: cancelled on the vehicle; {flavour.value} "
          f"writes items as they arrive, so restoring the previous {len(backup)} items "
          f"(Ctrl-C again stops that, leaving a mission that may mix old and new items)")
    try:
        async with asyncio.timeout(_RESTORE_TIMEOUT_S):
            await client.upload(backup, mission_type=cut.mission_type)
    except (MissionUploadError, LinkError, TimeoutError) as exc:
        _warn(f"restoring the previous {name} failed ({exc or 'timed out'}): the vehicle's "
              f"{name} may be a mix of old and new items — do not fly it in AUTO before "
              f"uploading a complete one")
        return
    _warn(f"the previous {name} ({len(backup)} items) was restored on the vehicle")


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
    if args.origin_from_vehicle:
        pos = state.position
        frame = frame_with_start_at(world, VehicleFix(pos.lat_deg, pos.lon_deg,
                                                      pos.alt_amsl_m, "position"))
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

