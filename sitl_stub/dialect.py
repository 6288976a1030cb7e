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
    "set_signing_key",
    "signing_counts",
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


#: MAVLink 2 signing (``--signing-key``): the key every new codec signs with and checks.
_SIGNING_KEY: bytes | None = None
_SIGNING_EPOCH_S = 1_420_070_400  # 2015-01-01, the signing timestamp's epoch
_MSG_ID_RADIO_STATUS = 109  # SiK radios inject it unsigned; ArduPilot lets it through too
_CODECS: list[Any] = []


def set_signing_key(key: bytes | None) -> None:
    """Sign every frame of the codecs created from now on and drop unsigned or wrongly
    signed input (RADIO_STATUS excepted), as ArduPilot does with a key set."""
    global _SIGNING_KEY
    if key is not None and len(key) != 32:
        raise ValueError(f"signing key must be 32 bytes, got {len(key)}")
    _SIGNING_KEY = key


def signing_counts() -> tuple[int, int]:
    """(unsigned frames rejected, frames with a bad signature) over every codec."""
    return (
        sum(int(c.signing.reject_count) for c in _CODECS),
        sum(int(c.signing.badsig_count) for c in _CODECS),
    )


def new_codec(sysid: int, compid: int = AUTOPILOT_COMPID) -> Any:
    """A MAVLink 2 encoder/parser; malformed input is returned as BAD_DATA, never raised."""
    codec = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    codec.robust_parsing = True
    if _SIGNING_KEY is not None:
        import time

        codec.signing.secret_key = _SIGNING_KEY
        codec.signing.sign_outgoing = True
        codec.signing.link_id = len(_CODECS) % 256
        codec.signing.timestamp = int((time.time() - _SIGNING_EPOCH_S) * 100_000)
        codec.signing.allow_unsigned_callback = lambda _mav, msg_id: msg_id == _MSG_ID_RADIO_STATUS
        _CODECS.append(codec)
    return codec


def drop_partial_frame(codec: Any) -> bool:
    """Forget a frame the parser has only begun (a UDP datagram holds whole frames, so what
    a truncated one leaves must not swallow the start of the next). True if there was one."""
    if codec.buf_len() <= 0:
        return False
    codec.buf = bytearray()
    codec.buf_index = 0
    codec.expected_length = mavlink.HEADER_LEN_V1 + 2
    return True


def statustext(severity: int, text: str) -> MavMessage:
    """A STATUSTEXT message (text cut to the field's 50 characters)."""
    return mavlink.MAVLink_statustext_message(severity, text.encode("ascii", "replace")[:50], 0, 0)
