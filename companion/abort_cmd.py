"""``companion abort hold|rtl|land``: take the vehicle out of its mission, per autopilot.

The command for each action and autopilot is in :mod:`companion.mode_names` (PX4 AUTO
sub modes; ArduPlane LOITER/RTL and DO_LAND_START; ArduCopter LOITER/RTL/LAND; ArduRover
HOLD/RTL). The COMMAND_LONG is acknowledged, then the mode is confirmed from HEARTBEAT: an
autopilot may accept a mode change and revert it (PX4 and ArduPilot do during boot), so
only the heartbeat counts. The exit code says which: 0 confirmed, 6 refused (or
acknowledged but not taken), 5 no answer.
"""

from __future__ import annotations

import argparse
import asyncio
import sys

from companion import messages as m
from companion.commands import command_long
from companion.errors import ConfigError, LinkTimeoutError, VehicleRefused
from companion.link import Link
from companion.link_args import add_link_arguments, link_config, wait_for_vehicle
from companion.mode_names import AbortAction, abort_request, mode_name

__all__ = ["HELP", "NAME", "add_arguments", "run"]

NAME = "abort"
HELP = ("take the vehicle out of its mission: hold (loiter where it is), rtl (return to "
        "launch) or land, with the autopilot's own mode, confirmed from its heartbeat")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The command's options."""
    parser.add_argument("action", choices=[a.value for a in AbortAction],
                        help="hold: PX4 AUTO.LOITER, ArduPilot LOITER (rover HOLD); rtl: "
                             "RTL; land: PX4 AUTO.LAND, ArduCopter LAND, ArduPlane "
                             "DO_LAND_START (its mission's landing sequence)")
    add_link_arguments(parser)
    parser.add_argument("--confirm-timeout", type=float, default=3.0, metavar="S",
                        help="seconds to wait for the heartbeat to show the new mode "
                             "(default 3)")


def _emit(text: str) -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def _mode_of(link: Link, since_s: float = -1.0) -> m.Heartbeat | None:
    """The vehicle's latest HEARTBEAT, if it arrived at or after ``since_s``."""
    packet = link.latest(m.Heartbeat)
    if packet is None or packet.time_s < since_s or not isinstance(packet.message, m.Heartbeat):
        return None
    return packet.message


async def abort(args: argparse.Namespace) -> int:
    """Run the command; returns the exit code."""
    if not args.confirm_timeout > 0:
        raise ConfigError(f"--confirm-timeout: expected seconds > 0, got {args.confirm_timeout}")
    action = AbortAction(args.action)
    config = link_config(args, NAME)
    async with await Link.open(config) as link:
        info = await wait_for_vehicle(link, args)
        flavour = info.flavour
        try:
            request = abort_request(action, flavour, info.mav_type)
        except ValueError as exc:
            raise ConfigError(str(exc)) from exc
        try:
            packet = await link.recv(m.Heartbeat, what="HEARTBEAT", timeout_s=2.5,
                                     source=link.vehicle_source())
            before = packet.message if isinstance(packet.message, m.Heartbeat) else None
        except LinkTimeoutError:
            before = None
        was = mode_name(flavour, info.mav_type, before.custom_mode) if before else "unknown"
        _emit(f"vehicle {info.system_id}/{info.component_id}: {flavour.value} (MAV_TYPE "
              f"{info.mav_type}) in {was}; asking for {request.name}")
        ack = await command_long(link, request.command, *request.params,
                                 what=f"{action.value} ({request.name})")
        if ack.result != m.MavResult.ACCEPTED:
            raise VehicleRefused(f"vehicle refused {action.value} ({request.name}): "
                                 f"{m.MavResult.describe_code(ack.result)}; it stays in {was}")
        if request.expect_custom_mode is None:
            _emit(f"{action.value}: {request.name} accepted")
            return 0
        acked_s = link.now_s()
        deadline = acked_s + args.confirm_timeout
        while True:
            beat = _mode_of(link, acked_s)  # only a heartbeat sent after the ack counts
            if beat is not None and beat.custom_mode == request.expect_custom_mode:
                _emit(f"{action.value}: confirmed, the heartbeat reports "
                      f"{mode_name(flavour, beat.type, beat.custom_mode)}")
                return 0
            if link.now_s() >= deadline:
                now = mode_name(flavour, info.mav_type, beat.custom_mode) if beat else "unknown"
                raise VehicleRefused(
                    f"{action.value}: the vehicle acknowledged {request.name} but its "
                    f"heartbeat still reports {now} after {args.confirm_timeout:g} s")
            await asyncio.sleep(0.05)


def run(args: argparse.Namespace) -> int:
    """Entry point for the CLI registry."""
    return asyncio.run(abort(args))
