"""Command-line options shared by every command that opens a MAVLink link."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from companion.link import DEFAULT_URL, LinkConfig, parse_signing_key

__all__ = ["add_link_arguments", "default_tlog_path", "link_config"]

#: Where a run's .tlog goes unless ``--tlog`` says otherwise.
DEFAULT_TLOG_DIR = Path("out")


def add_link_arguments(parser: argparse.ArgumentParser) -> None:
    """``--connect``, ``--sysid``, ``--signing-key``, ``--accept-unsigned``, ``--tlog``,
    ``--heartbeat-timeout``."""
    g = parser.add_argument_group("MAVLink link")
    g.add_argument("--connect", metavar="URL", default=DEFAULT_URL,
                   help=f"pymavlink-style URL: udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT "
                        f"or tcpin:HOST:PORT (default {DEFAULT_URL}, where PX4 SITL sends)")
    g.add_argument("--sysid", type=int, default=1, metavar="N",
                   help="the vehicle's MAVLink system id, also ours (default 1; never 255)")
    g.add_argument("--signing-key", metavar="KEY",
                   help="MAVLink 2 signing key: 64 hex digits or a file with 32 bytes / 64 hex "
                        "digits; outgoing frames are signed, unsigned inbound ones rejected")
    g.add_argument("--accept-unsigned", action="store_true",
                   help="with --signing-key, still accept unsigned inbound frames")
    g.add_argument("--tlog", type=Path, metavar="FILE",
                   help=f"telemetry log of every frame (default {DEFAULT_TLOG_DIR}/"
                        f"<command>-<time>.tlog)")
    g.add_argument("--heartbeat-timeout", type=float, default=10.0, metavar="S",
                   help="seconds to wait for the autopilot's heartbeat (default 10)")


def default_tlog_path(command: str) -> Path:
    """``out/<command>-YYYYmmdd-HHMMSS.tlog``."""
    return DEFAULT_TLOG_DIR / f"{command}-{time.strftime('%Y%m%d-%H%M%S')}.tlog"


def link_config(args: argparse.Namespace, command: str) -> LinkConfig:
    """The :class:`LinkConfig` the options describe (errors are ConfigError)."""
    key = parse_signing_key(args.signing_key) if args.signing_key else None
    return LinkConfig(url=args.connect, system_id=args.sysid, signing_key=key,
                      accept_unsigned=args.accept_unsigned,
                      tlog_path=args.tlog or default_tlog_path(command))
