"""`companion` command line: one sub-command per module, registered below.

Every command ends with an :class:`~companion.exit_codes.ExitCode`; errors become one line
on stderr, ``companion COMMAND: error: ...``, and the code of their type
(:func:`~companion.exit_codes.exit_code_for`), decided here and nowhere else.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Callable, Sequence
from importlib import metadata
from types import ModuleType

from companion.errors import CompanionError
from companion.exit_codes import EPILOG, ExitCode, exit_code_for
from mission.errors import MissionError

__all__ = ["build_parser", "main", "version"]

Runner = Callable[[argparse.Namespace], int]

_LEVELS = ["DEBUG", "INFO", "WARNING", "ERROR"]


def version() -> str:
    """The installed package's version (``0+unknown`` when run from an uninstalled tree)."""
    try:
        return metadata.version("appatt-companion")
    except metadata.PackageNotFoundError:
        return "0+unknown"


#: The sub-commands in help order; each is the module ``companion.<name>_cmd``, which has
#: ``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``.
COMMANDS = ("plan", "upload", "download", "fly", "status", "abort", "bench")


def _command_module(name: str) -> ModuleType:
    module = importlib.import_module(f"companion.{name}_cmd")
    assert name == module.NAME, (module.__name__, module.NAME)
    return module


def _named_command(argv: Sequence[str]) -> str | None:
    """The sub-command ``argv`` names (its first token that is one), or None."""
    return next((token for token in argv if token in COMMANDS), None)


def _add_logging(parser: argparse.ArgumentParser, *, top: bool) -> None:
    """``--log-level`` and ``-v``, accepted before and after the sub-command.

    On a sub-command the defaults are SUPPRESS, so a value given before the sub-command is
    not overwritten by the sub-parser's default.
    """
    g = parser.add_argument_group("logging")
    g.add_argument("--log-level", type=str.upper, choices=_LEVELS,
                   default="WARNING" if top else argparse.SUPPRESS,
                   help="logging level (default WARNING)")
    g.add_argument("-v", "--verbose", action="count", default=0 if top else argparse.SUPPRESS,
                   help="more log output: -v INFO, -vv DEBUG (overrides --log-level)")


def build_parser(commands: Sequence[str] = COMMANDS) -> argparse.ArgumentParser:
    """The argument parser with the sub-commands ``commands`` (default: every one).

    :func:`main` builds it with only the sub-command the command line names, so that
    ``companion plan`` does not import the link, pymavlink and MAVSDK of ``fly``.
    """
    parser = argparse.ArgumentParser(
        prog="companion",
        description="APPATT route planning and MAVLink mission upload for UAVs.",
        epilog=EPILOG,
    )
    parser.add_argument("--version", action="version", version=f"companion {version()}")
    _add_logging(parser, top=True)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for mod in map(_command_module, commands):
        p = sub.add_parser(mod.NAME, help=mod.HELP, description=mod.HELP, epilog=EPILOG)
        mod.add_arguments(p)
        _add_logging(p, top=False)
        p.set_defaults(_run=mod.run)
    return parser


def _log_level(args: argparse.Namespace) -> str:
    verbose = int(args.verbose)
    if verbose >= 2:
        return "DEBUG"
    if verbose == 1:
        return "INFO"
    return str(args.log_level)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse, run the sub-command, turn known errors into one-line messages."""
    argv = sys.argv[1:] if argv is None else list(argv)
    named = _named_command(argv)
    parser = build_parser(COMMANDS if named is None else (named,))
    args = parser.parse_args(argv)
    logging.basicConfig(level=_log_level(args), format="%(levelname)s %(name)s: %(message)s")
    run: Runner = args._run
    try:
        return int(run(args))
    except (CompanionError, MissionError) as exc:
        print(f"companion {args.command}: error: {exc}", file=sys.stderr)
        return int(exit_code_for(exc))
    except KeyboardInterrupt:
        print(f"companion {args.command}: interrupted", file=sys.stderr)
        return int(ExitCode.INTERRUPTED)
    except BrokenPipeError:
        # The reader of our output went away (e.g. `| head`): stop quietly.
        sys.stderr.close()
        return 141


if __name__ == "__main__":
    sys.exit(main())
