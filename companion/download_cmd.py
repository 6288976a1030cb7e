"""``companion download``: read the vehicle's mission, fence and rally points, print or save.

A saved ``.plan`` carries what QGroundControl shows with it: the vehicle's home (from
HOME_POSITION, with its altitude; ArduPilot's mission seq 0 otherwise) and the cruise speed
(the mission's first MAV_CMD_DO_CHANGE_SPEED, else ``--vehicle``'s ``cruise_speed_mps``).
"""

from __future__ import annotations

import argparse
import asyncio
import sys
from collections.abc import Sequence
from pathlib import Path

from companion.config import load_vehicle
from companion.frames import e7_to_deg
from companion.link import Link
from companion.link_args import add_link_arguments, link_config, wait_for_vehicle
from companion.messages import GLOBAL_FRAMES, MissionItem, MissionType
from companion.mission_files import MISSION_FILE_SUFFIXES, MissionFile, write_mission_file
from companion.mission_items import HomeLocation, from_vehicle, home_of
from companion.outputs import check_output, check_suffix
from companion.placement import vehicle_fix
from companion.upload import MissionClient

__all__ = ["HELP", "NAME", "add_arguments", "download", "run"]

NAME = "download"
HELP = ("download the vehicle's mission, fence and rally points (print them, or save "
        ".plan/.waypoints/.json)")

#: QGroundControl's own default when nothing says otherwise.
_QGC_DEFAULT_CRUISE_MPS = 15.0
_DO_CHANGE_SPEED = 178


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options."""
    add_link_arguments(parser)
    parser.add_argument("--out", type=Path, metavar="FILE",
                        help="write to FILE: .plan (QGroundControl), .waypoints (QGC WPL 110; "
                             "a fence goes to <stem>.fence.waypoints) or .json; only counts "
                             "are printed then")
    parser.add_argument("--vehicle", type=Path, metavar="V",
                        help="vehicle profile: its cruise_speed_mps goes into a .plan when the "
                             "mission sets no speed")
    parser.add_argument("--no-fence", action="store_true",
                        help="download the mission only (no fence, no rally points)")


def _emit(text: str) -> None:
    sys.stdout.write(text + "\n")


def _describe(item: MissionItem) -> str:
    if item.frame in GLOBAL_FRAMES:
        where = f"{e7_to_deg(item.x):.7f}, {e7_to_deg(item.y):.7f}, {item.z:g} m"
    else:
        where = f"x={item.x} y={item.y} z={item.z:g}"
    return (f"  {item.seq:3d}  cmd {item.command:5d}  frame {item.frame:2d}  {where}  "
            f"p1..4 {item.param1:g} {item.param2:g} {item.param3:g} {item.param4:g}")


def _cruise_speed(items: Sequence[MissionItem], args: argparse.Namespace) -> tuple[float, str]:
    for it in items:
        if it.command == _DO_CHANGE_SPEED and it.param2 > 0:
            return float(it.param2), "the mission's DO_CHANGE_SPEED"
    if args.vehicle is not None:
        return load_vehicle(args.vehicle).cruise_speed_mps, f"{args.vehicle}"
    return _QGC_DEFAULT_CRUISE_MPS, "QGroundControl's default (give --vehicle)"


async def download(args: argparse.Namespace) -> int:
    """Run the command; returns the exit code."""
    if args.out is not None:
        check_suffix(args.out, "--out", MISSION_FILE_SUFFIXES)
        check_output(args.out, "--out")
    if args.vehicle is not None:
        load_vehicle(args.vehicle)  # a bad profile is reported before the link opens
    config = link_config(args, NAME)
    async with await Link.open(config) as link:
        vehicle = await wait_for_vehicle(link, args)
        client = MissionClient(link)
        mission = await client.download(mission_type=MissionType.MISSION)
        fence_items: tuple[MissionItem, ...] = ()
        rally_items: tuple[MissionItem, ...] = ()
        if not args.no_fence:
            fence_items = (await client.download(mission_type=MissionType.FENCE)).items
            rally_items = (await client.download(mission_type=MissionType.RALLY)).items
        fix = await vehicle_fix(link, timeout_s=2.0) if args.out is not None else None
    flavour = vehicle.flavour
    items = from_vehicle(mission.items, flavour)
    home = home_of(mission.items, flavour)
    if fix is not None and fix.source == "home":
        home = HomeLocation(fix.lat_deg, fix.lon_deg, fix.alt_m)
    _emit(f"vehicle {vehicle.system_id}/{vehicle.component_id} {flavour.value} "
          f"(autopilot {vehicle.autopilot}, type {vehicle.mav_type}) on {link.url}")
    home_text = "" if home is None else \
        f"; home {home.lat_deg:.7f}, {home.lon_deg:.7f}, {home.alt_amsl_m:.1f} m AMSL"
    _emit(f"mission: {len(items)} items in {mission.duration_s:.3f} s{home_text}")
    if args.out is None:
        for it in items:
            _emit(_describe(it))
    if not args.no_fence:
        _emit(f"fence: {len(fence_items)} items")
        if args.out is None:
            for it in fence_items:
                _emit(_describe(it))
        _emit(f"rally: {len(rally_items)} points")
        if args.out is None:
            for it in rally_items:
                _emit(_describe(it))
    if args.out is not None:
        if home is None:
            _emit("home: the vehicle reported none; the file's home is the first waypoint")
        speed, source = _cruise_speed(items, args)
        paths = write_mission_file(args.out, MissionFile(items, fence_items, rally_items, home),
                                   firmware_type=vehicle.autopilot, vehicle_type=vehicle.mav_type,
                                   cruise_speed_mps=speed)
        _emit(f"cruise speed: {speed:g} m/s (from {source})")
        _emit("written: " + ", ".join(str(p) for p in paths))
    if config.tlog_path is not None:
        _emit(f"tlog: {config.tlog_path}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Entry point for the CLI registry."""
    return asyncio.run(download(args))
