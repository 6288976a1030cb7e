"""MAVLink commands: COMMAND_LONG with COMMAND_ACK, retries and a clear error.

The command protocol (devguide "Command Protocol"): send COMMAND_LONG, wait for the
COMMAND_ACK of that command; on silence resend with ``confirmation`` incremented; an
IN_PROGRESS ack extends the wait. The result is returned, not judged: callers decide which
MAV_RESULT they can live with (:func:`require_accepted` raises for the rest).
"""

from __future__ import annotations

import logging

from companion import messages as m
from companion.errors import CompanionError, LinkTimeoutError
from companion.link import Link

__all__ = ["CommandRefused", "command_int", "command_long", "require_accepted"]

log = logging.getLogger(__name__)


class CommandRefused(CompanionError):
    """The vehicle answered a command with a MAV_RESULT other than ACCEPTED."""

    def __init__(self, message: str, *, command: int, result: int) -> None:
        super().__init__(message)
        self.command = command
        self.result = result


async def command_long(link: Link, command: int, *params: float, timeout_s: float = 1.5,
                       retries: int = 3, what: str | None = None) -> m.CommandAck:
    """Send a COMMAND_LONG to the vehicle and return its COMMAND_ACK.

    ``params`` are param1..param7 (missing ones are 0). Raises
    :class:`~companion.errors.LinkTimeoutError` naming the command after ``retries + 1``
    silent attempts.
    """
    if len(params) > 7:
        raise ValueError(f"COMMAND_LONG has 7 params, got {len(params)}")
    p = [float(x) for x in params] + [0.0] * (7 - len(params))
    target = link.vehicle_source()
    name = what or f"command {command}"
    with link.subscribe(m.CommandAck, source=target) as sub:
        for attempt in range(retries + 1):
            link.send(m.CommandLong(target[0], target[1], command, attempt, *p))
            deadline = link.now_s() + timeout_s
            while True:
                try:
                    packet = await sub.get(deadline - link.now_s())
                except TimeoutError:
                    log.debug("no COMMAND_ACK for %s (attempt %d)", name, attempt + 1)
                    break
                ack = packet.message
                if not isinstance(ack, m.CommandAck) or ack.command != command:
                    continue
                if ack.result == m.MavResult.IN_PROGRESS:
                    deadline = link.now_s() + timeout_s
                    continue
                return ack
    raise LinkTimeoutError(
        f"no COMMAND_ACK for {name} on {link.url} after {retries + 1} attempts of "
        f"{timeout_s:.1f} s{link.silence_note()}")


async def command_int(link: Link, command: int, *, frame: int, x: int, y: int, z: float,
                      params: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
                      timeout_s: float = 1.5, retries: int = 3,
                      what: str | None = None) -> m.CommandAck:
    """Send a COMMAND_INT (position ``x``/``y`` degE7, ``z`` in ``frame``) and return its
    COMMAND_ACK; resent on silence (COMMAND_INT has no confirmation field, so a resend
    is the same message). Raises :class:`~companion.errors.LinkTimeoutError` after
    ``retries + 1`` silent attempts."""
    target = link.vehicle_source()
    name = what or f"command {command}"
    with link.subscribe(m.CommandAck, source=target) as sub:
        for attempt in range(retries + 1):
            p1, p2, p3, p4 = (float(p) for p in params)
            link.send(m.CommandInt(target[0], target[1], frame, command, 0, 0, p1, p2, p3, p4,
                                   int(x), int(y), float(z)))
            deadline = link.now_s() + timeout_s
            while True:
                try:
                    packet = await sub.get(deadline - link.now_s())
                except TimeoutError:
                    log.debug("no COMMAND_ACK for %s (attempt %d)", name, attempt + 1)
                    break
                ack = packet.message
                if not isinstance(ack, m.CommandAck) or ack.command != command:
                    continue
                if ack.result == m.MavResult.IN_PROGRESS:
                    deadline = link.now_s() + timeout_s
                    continue
                return ack
    raise LinkTimeoutError(
        f"no COMMAND_ACK for {name} on {link.url} after {retries + 1} attempts of "
        f"{timeout_s:.1f} s{link.silence_note()}")


def require_accepted(ack: m.CommandAck, what: str) -> None:
    """Raise :class:`CommandRefused` unless the ack is MAV_RESULT_ACCEPTED."""
    if ack.result != m.MavResult.ACCEPTED:
        raise CommandRefused(f"vehicle refused {what}: {m.MavResult.describe_code(ack.result)}",
                             command=ack.command, result=ack.result)
