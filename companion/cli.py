"""`companion` command line: one sub-command per module, registered below."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable, Sequence
from types import ModuleType

from companion.errors import CompanionError
from mission.errors import MissionError

__all__ = ["main"]

Runner = Callable[[argparse.Namespace], int]


def _commands() -> list[ModuleType]:
    # Each module has ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``.
    from companion import bench_cmd, download_cmd, fly_cmd, plan_cmd, upload_cmd

    mods: list[ModuleType] = [plan_cmd, upload_cmd, download_cmd, bench_cmd, fly_cmd]
    return mods


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command."""
    parser = argparse.ArgumentParser(
        prog="companion",
        description="APPATT route planning and MAVLink mission upload for UAVs.",
    )
    parser.add_argument("--log-level", default="WARNING",
                        choices=["DEBUG", "INFO", "WARNING", "ERROR"],
                        help="logging level (default WARNING)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for mod in _commands():
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse, run the sub-command, turn known errors into one-line messages."""
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(level=args.log_level, format="%(levelname)s %(name)s: %(message)s")
    run: Runner = args._run
    try:
        return run(args)
    except (CompanionError, MissionError) as exc:
        print(f"companion {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"companion {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader of our output went away (e.g. `| head`): stop quietly.
        sys.stderr.close()
        return 141


if __name__ == "__main__":
    sys.exit(main())
