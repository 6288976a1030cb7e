"""Output files: checked before any work is done, written without tracebacks.

The rule (README "Output files"): the companion creates the file, never folders — the
folder of ``--out``, ``--qgc``, ``--wpl``, ``--plot``, ``--track`` and ``--tlog`` must exist.
The one exception is the default ``out/`` folder of the .tlog, created in the current
directory when no ``--tlog`` is given. :func:`check_output` runs before planning or
opening the link, so a typo in a path never costs a flight or leaves half a job done.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterable
from pathlib import Path

from companion.errors import OutputError

__all__ = ["check_output", "check_suffix"]


def check_suffix(path: Path, option: str, suffixes: Iterable[str]) -> None:
    """Refuse a file name whose extension does not match the option's format.

    >>> check_suffix(Path("x.plan"), "--qgc", [".plan"])
    """
    allowed = [s.lower() for s in suffixes]
    if path.suffix.lower() not in allowed:
        raise OutputError(f"{option} {path}: expected a file ending in "
                          f"{' or '.join(allowed)}, got {path.suffix or 'no extension'!r}")


def check_output(path: Path, option: str) -> None:
    """Make sure ``path`` can be written as a file, without creating any folder.

    An existing file is opened for appending (not truncated); a new one is created and
    removed again. Raises :class:`~companion.errors.OutputError` naming the option, the path
    and the reason.
    """
    parent = path.parent
    if path.is_dir():
        raise OutputError(f"{option} {path}: is a folder; expected a file name")
    if not parent.is_dir():
        what = "is not a folder" if parent.exists() else "does not exist"
        raise OutputError(f"{option} {path}: the folder {parent} {what} (the companion "
                          f"creates files, not folders: create it first)")
    existed = path.exists()
    try:
        with path.open("ab"):
            pass
    except OSError as exc:
        raise OutputError(f"{option} {path}: cannot write ({exc.strerror or exc})") from exc
    if not existed:
        with contextlib.suppress(OSError):
            path.unlink()
