"""``companion download``: read the vehicle's mission and fence, print or save them."""

from __future__ import annotations

import argparse
import asyncio
import sys
from pathlib import Path

from companion.frames import e7_to_deg
from companion.link import Link
from companion.link_args import add_link_arguments, link_config
from companion.messages import GLOBAL_FRAMES, MissionItem, MissionType
from companion.mission_files import MissionFile, write_mission_file
from companion.mission_items import from_vehicle, home_of
from companion.upload import MissionClient

__all__ = ["HELP", "NAME", "add_arguments", "download", "run"]

NAME = "download"
HELP = "download the vehicle's mission and fence (print them, or save .plan/.waypoints/.json)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options."""
    add_link_arguments(parser)
    parser.add_argument("--out", type=Path, metavar="FILE",
                        help="write to FILE: .plan (QGroundControl), .waypoints (QGC WPL 110; "
                             "a fence goes to <stem>.fence.waypoints) or .json")
    parser.add_argument("--no-fence", action="store_true", help="download the mission only")


def _emit(text: str) -> None:
    sys.stdout.write(text + "\n")


def _describe(item: MissionItem) -> str:
    if item.frame in GLOBAL_FRAMES:
        where = f"{e7_to_deg(item.x):.7f}, {e7_to_deg(item.y):.7f}, {item.z:g} m"
    else:
        where = f"x={item.x} y={item.y} z={item.z:g}"
    return (f"  {item.seq:3d}  cmd {item.command:5d}  frame {item.frame:2d}  {where}  "
            f"p1..4 {item.param1:g} {item.param2:g} {item.param3:g} {item.param4:g}")


async def download(args: argparse.Namespace) -> int:
    """Run the command; returns the exit code."""
    config = link_config(args, NAME)
    async with await Link.open(config) as link:
        vehicle = await link.wait_vehicle(args.heartbeat_timeout)
        client = MissionClient(link)
        mission = await client.download(mission_type=MissionType.MISSION)
        fence_items: tuple[MissionItem, ...] = ()
        if not args.no_fence:
            fence_items = (await client.download(mission_type=MissionType.FENCE)).items
    flavour = vehicle.flavour
    items = from_vehicle(mission.items, flavour)
    home = home_of(mission.items, flavour)
    _emit(f"vehicle {vehicle.system_id}/{vehicle.component_id} {flavour.value} "
          f"(autopilot {vehicle.autopilot}, type {vehicle.mav_type}) on {link.url}")
    home_text = "" if home is None else f"; home {home.lat_deg:.7f}, {home.lon_deg:.7f}"
    _emit(f"mission: {len(items)} items in {mission.duration_s:.3f} s{home_text}")
    for it in items:
        _emit(_describe(it))
    if not args.no_fence:
        _emit(f"fence: {len(fence_items)} items")
        for it in fence_items:
            _emit(_describe(it))
    if args.out is not None:
        paths = write_mission_file(args.out, MissionFile(items, fence_items, (), home),
                                   firmware_type=vehicle.autopilot, vehicle_type=vehicle.mav_type)
        _emit("written: " + ", ".join(str(p) for p in paths))
    if config.tlog_path is not None:
        _emit(f"tlog: {config.tlog_path}")
    return 0


def run(args: argparse.Namespace) -> int:
    """Entry point for the CLI registry."""
    return asyncio.run(download(args))
