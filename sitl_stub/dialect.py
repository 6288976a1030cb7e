"""The MAVLink 2 codec (pymavlink's generated ``ardupilotmega`` v2.0 dialect, a superset of
``common``) and the small value types every protocol module passes around.

Only the generated codec is used (``MAVLink.parse_buffer`` in, ``msg.pack`` out); the
sockets are ours (:mod:`sitl_stub.endpoint`). Importing the dialect module directly gives
MAVLink 2 framing without touching ``os.environ`` (pymavlink's ``mavutil`` reads
``MAVLINK20`` at import time).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = [
    "AUTOPILOT_COMPID",
    "MavMessage",
    "Outgoing",
    "Peer",
    "mavlink",
    "new_codec",
    "statustext",
]

#: Any generated pymavlink message object (pymavlink is untyped).
MavMessage = Any

#: The stub's component id (MAV_COMP_ID_AUTOPILOT1).
AUTOPILOT_COMPID = 1

# MAV_SEVERITY
SEVERITY_CRITICAL = 2
SEVERITY_ERROR = 3
SEVERITY_WARNING = 4
SEVERITY_NOTICE = 5
SEVERITY_INFO = 6


@dataclass(frozen=True, slots=True)
class Peer:
    """Where a message came from: the link and the sender's (sysid, compid)."""

    link_id: int
    sysid: int
    compid: int

    def same_partner(self, other: Peer) -> bool:
        """Same (sysid, compid), whichever link it arrived on."""
        return (self.sysid, self.compid) == (other.sysid, other.compid)


@dataclass(frozen=True, slots=True, eq=False)
class Outgoing:
    """A message to send: to one link (``link_id``) or to every link (None)."""

    msg: MavMessage
    link_id: int | None = None


def new_codec(sysid: int, compid: int = AUTOPILOT_COMPID) -> Any:
    """A MAVLink 2 encoder/parser; malformed input is returned as BAD_DATA, never raised."""
    codec = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    codec.robust_parsing = True
    return codec


def statustext(severity: int, text: str) -> MavMessage:
    """A STATUSTEXT message (text cut to the field's 50 characters)."""
    return mavlink.MAVLink_statustext_message(severity, text.encode("ascii", "replace")[:50], 0, 0)
