"""``companion status``: what the vehicle reports, in one screen.

Heartbeat (age, mode, armed, system status), position, home, battery, the mission (item
count and current item), the fence and the rally points, read over the same link options
as every other command. Nothing is sent but requests (streams, list downloads).
"""

from __future__ import annotations

import argparse
import asyncio
import math
import sys

from companion import messages as m
from companion import telemetry
from companion.errors import ConfigError
from companion.frames import e7_to_deg
from companion.link import Link
from companion.link_args import add_link_arguments, link_config, wait_for_vehicle
from companion.mode_names import mode_name
from companion.upload import MissionClient

__all__ = ["HELP", "NAME", "add_arguments", "run", "status"]

NAME = "status"
HELP = ("show the vehicle's heartbeat, mode, armed state, position, home, battery, mission "
        "(count and current item), fence and rally points")

_MAV_STATE = {0: "UNINIT", 1: "BOOT", 2: "CALIBRATING", 3: "STANDBY", 4: "ACTIVE",
              5: "CRITICAL", 6: "EMERGENCY", 7: "POWEROFF", 8: "FLIGHT_TERMINATION"}
_SAFETY_ARMED = 128


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options."""
    add_link_arguments(parser)
    parser.add_argument("--wait", type=float, default=3.0, metavar="S",
                        help="seconds to collect telemetry after the heartbeat (default 3)")


def _emit(text: str) -> None:
    sys.stdout.write(text + "\n")


def _latest(link: Link, kind: type[m.Message]) -> m.Message | None:
    packet = link.latest(kind)
    return None if packet is None else packet.message


async def _collect(link: Link, wait_s: float) -> None:
    """Until a heartbeat (the one :meth:`Link.wait_vehicle` took is not kept), position,
    home, SYS_STATUS and MISSION_CURRENT are in, or ``wait_s``."""
    deadline = link.now_s() + wait_s
    wanted = (m.Heartbeat, m.GlobalPositionInt, m.HomePosition, m.SysStatus, m.MissionCurrent)
    while link.now_s() < deadline:
        if all(link.latest(k) is not None for k in wanted):
            return
        await asyncio.sleep(0.05)


async def status(args: argparse.Namespace) -> int:
    """Run the command; returns the exit code."""
    if not args.wait > 0:
        raise ConfigError(f"--wait: expected seconds > 0, got {args.wait}")
    config = link_config(args, NAME)
    async with await Link.open(config) as link:
        info = await wait_for_vehicle(link, args)
        await telemetry.request_streams(link)
        await _collect(link, args.wait)
        client = MissionClient(link)
        counts = {}
        for mt in (m.MissionType.MISSION, m.MissionType.FENCE, m.MissionType.RALLY):
            counts[mt] = len((await client.download(mission_type=mt)).items)
        beat = _latest(link, m.Heartbeat)
        age = link.heartbeat_age_s()
        flavour = info.flavour
        _emit(f"vehicle {info.system_id}/{info.component_id}: {flavour.value} (autopilot "
              f"{info.autopilot}, MAV_TYPE {info.mav_type}) on {link.url}")
        if isinstance(beat, m.Heartbeat):
            armed = "ARMED" if beat.base_mode & _SAFETY_ARMED else "disarmed"
            _emit(f"heartbeat: {age or 0.0:.1f} s ago; mode "
                  f"{mode_name(flavour, beat.type, beat.custom_mode)} (custom_mode "
                  f"{beat.custom_mode}); {armed}; system status "
                  f"{_MAV_STATE.get(beat.system_status, str(beat.system_status))}")
        pos = _latest(link, m.GlobalPositionInt)
        if isinstance(pos, m.GlobalPositionInt) and (pos.lat or pos.lon):
            speed = math.hypot(pos.vx, pos.vy) / 100.0
            heading = "unknown" if pos.hdg == 65535 else f"{pos.hdg / 100.0:.0f} deg"
            _emit(f"position: {e7_to_deg(pos.lat):.7f}, {e7_to_deg(pos.lon):.7f}, "
                  f"{pos.alt / 1000.0:.1f} m AMSL, {pos.relative_alt / 1000.0:.1f} m above home; "
                  f"ground speed {speed:.1f} m/s, heading {heading}")
        else:
            _emit(f"position: none reported within {args.wait:g} s (no GPS fix yet?)")
        home = _latest(link, m.HomePosition)
        if isinstance(home, m.HomePosition) and (home.latitude or home.longitude):
            _emit(f"home: {e7_to_deg(home.latitude):.7f}, {e7_to_deg(home.longitude):.7f}, "
                  f"{home.altitude / 1000.0:.1f} m AMSL")
        else:
            _emit("home: not set (none reported)")
        sys_status = _latest(link, m.SysStatus)
        if isinstance(sys_status, m.SysStatus):
            volts = ("unknown" if sys_status.voltage_battery in (0, 65535)
                     else f"{sys_status.voltage_battery / 1000.0:.2f} V")
            amps = ("" if sys_status.current_battery < 0
                    else f", {sys_status.current_battery / 100.0:.1f} A")
            left = ("" if sys_status.battery_remaining < 0
                    else f", {sys_status.battery_remaining} % remaining")
            _emit(f"battery: {volts}{amps}{left}")
        else:
            _emit("battery: no SYS_STATUS received")
        n_mission = counts[m.MissionType.MISSION]
        home_slot = 1 if flavour.has_home_at_seq0 and n_mission else 0
        current = _latest(link, m.MissionCurrent)
        if isinstance(current, m.MissionCurrent):
            cur_text = f"; current item {current.seq}" + (
                " (ArduPilot numbering: home is item 0)" if home_slot else "")
        else:
            cur_text = "; current item unknown"
        _emit(f"mission: {n_mission - home_slot} items{cur_text}")
        _emit(f"fence: {counts[m.MissionType.FENCE]} items")
        _emit(f"rally: {counts[m.MissionType.RALLY]} points")
    return 0


def run(args: argparse.Namespace) -> int:
    """Entry point for the CLI registry."""
    return asyncio.run(status(args))
