"""Command-line options shared by every command that opens a MAVLink link."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from companion.errors import ConfigError
from companion.link import (
    COMPANION_COMPONENT_ID,
    DEFAULT_BAUD,
    DEFAULT_URL,
    Endpoint,
    Link,
    LinkConfig,
    VehicleInfo,
    parse_signing_key,
)
from companion.outputs import check_output

__all__ = [
    "DEFAULT_TLOG_DIR",
    "add_link_arguments",
    "default_tlog_path",
    "link_config",
    "wait_for_vehicle",
]

#: Where a run's .tlog goes unless ``--tlog`` says otherwise (the one folder the companion
#: creates itself, in the current directory).
DEFAULT_TLOG_DIR = Path("out")


def add_link_arguments(parser: argparse.ArgumentParser) -> None:
    """``--connect``, ``--baud``, ``--sysid``, ``--source-system``, ``--source-component``,
    ``--signing-key``, ``--accept-unsigned``, ``--tlog``, ``--heartbeat-timeout``."""
    g = parser.add_argument_group("MAVLink link")
    g.add_argument("--connect", metavar="URL", default=DEFAULT_URL,
                   help=f"udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, tcpin:HOST:PORT "
                        f"(pymavlink style) or a serial device /dev/ttyUSB0[,BAUD] "
                        f"(default {DEFAULT_URL}, where PX4 sends to an onboard computer; "
                        f"ground stations listen on 14550, ArduPilot SITL serves tcp 5760 "
                        f"and 5762)")
    g.add_argument("--baud", type=int, metavar="N",
                   help=f"serial baud rate (default {DEFAULT_BAUD}; 921600 for most "
                        f"flight-controller TELEM ports set up for a companion)")
    g.add_argument("--sysid", type=int, default=1, metavar="N",
                   help="the vehicle's MAVLink system id (default 1)")
    g.add_argument("--source-system", type=int, metavar="N",
                   help="the companion's own system id (default: the vehicle's, as an "
                        "onboard computer; never 255, the ground station's)")
    g.add_argument("--source-component", type=int, default=COMPANION_COMPONENT_ID,
                   metavar="N",
                   help=f"the companion's own component id (default {COMPANION_COMPONENT_ID}, "
                        f"MAV_COMP_ID_ONBOARD_COMPUTER)")
    g.add_argument("--signing-key", metavar="KEY",
                   help="MAVLink 2 signing key: 64 hex digits or a file with 32 bytes / 64 hex "
                        "digits; outgoing frames are signed, unsigned inbound ones rejected")
    g.add_argument("--accept-unsigned", action="store_true",
                   help="with --signing-key, still accept unsigned inbound frames")
    g.add_argument("--tlog", type=Path, metavar="FILE",
                   help=f"telemetry log of every frame; its folder must exist (default "
                        f"{DEFAULT_TLOG_DIR}/<command>-<time>.tlog, creating "
                        f"{DEFAULT_TLOG_DIR}/ if needed)")
    g.add_argument("--heartbeat-timeout", type=float, default=10.0, metavar="S",
                   help="seconds to wait for the autopilot's heartbeat (default 10)")


def default_tlog_path(command: str) -> Path:
    """``out/<command>-YYYYmmdd-HHMMSS.tlog``."""
    return DEFAULT_TLOG_DIR / f"{command}-{time.strftime('%Y%m%d-%H%M%S')}.tlog"


def _tlog_path(args: argparse.Namespace, command: str) -> Path:
    if args.tlog is not None:
        path: Path = args.tlog
        check_output(path, "--tlog")
        return path
    path = default_tlog_path(command)
    if not path.parent.is_dir():
        try:
            path.parent.mkdir()
        except OSError as exc:
            raise ConfigError(f"cannot create the tlog folder {path.parent} "
                              f"({exc.strerror or exc}); give --tlog FILE") from exc
    check_output(path, "--tlog")
    return path


def link_config(args: argparse.Namespace, command: str) -> LinkConfig:
    """The :class:`LinkConfig` the options describe (errors are ConfigError).

    Checks everything it can without the link — the key, the ids, the URL, that the
    .tlog can be written — so call it before any work that should not be wasted.
    """
    key = parse_signing_key(args.signing_key) if args.signing_key else None
    if args.heartbeat_timeout <= 0:
        raise ConfigError(f"--heartbeat-timeout: expected seconds > 0, got "
                          f"{args.heartbeat_timeout}")
    Endpoint.parse(args.connect, baud=args.baud)  # a bad URL is reported before any work
    source = args.sysid if args.source_system is None else args.source_system
    config = LinkConfig(url=args.connect, system_id=source,
                        component_id=args.source_component, target_system=args.sysid,
                        baud=args.baud, signing_key=key,
                        accept_unsigned=args.accept_unsigned,
                        tlog_path=_tlog_path(args, command))
    return config


async def wait_for_vehicle(link: Link, args: argparse.Namespace) -> VehicleInfo:
    """Say on stderr what we wait for (a silent wait looks like a hang), then wait for the
    autopilot's HEARTBEAT (``--heartbeat-timeout``)."""
    sys.stderr.write(f"waiting for the autopilot (system {link.target_system}) on {link.url} "
                     f"for up to {args.heartbeat_timeout:g} s ...\n")
    sys.stderr.flush()
    return await link.wait_vehicle(args.heartbeat_timeout)
