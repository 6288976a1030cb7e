"""Exceptions raised by :mod:`sitl_stub`.

One root, :class:`StubError`; every subclass also derives from the builtin a caller would
expect (``ValueError`` for bad configuration, ``OSError`` for links that cannot be opened).
"""

from __future__ import annotations

__all__ = ["ConfigError", "LinkError", "StubError"]


class StubError(Exception):
    """Root of every error raised on purpose by the SITL stub."""


class ConfigError(StubError, ValueError):
    """A world file, vehicle profile or command-line value is invalid.

    The message names the file, the field, the value given and what was expected.
    """


class LinkError(StubError, OSError):
    """A ``--connect`` URL is malformed or its socket cannot be opened."""
