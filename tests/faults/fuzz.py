"""Hostile MAVLink input: random bytes and mutated valid frames, seeded and counted.

:class:`FrameFuzzer` yields datagrams of these kinds (``KINDS``), each a plausible thing a
radio, a buggy peer or an attacker could put on the link:

``random``
    random bytes (0..300 of them), half of them starting with a MAVLink magic byte;
``bitflip``
    a valid frame with 1..8 bits flipped (the CRC no longer matches);
``length``
    a valid frame truncated, extended with junk, or with its length byte changed;
``bad_crc``
    a valid frame whose checksum bytes are wrong;
``unknown_id``
    a well-formed MAVLink 2 frame (checksum over an arbitrary CRC_EXTRA) with a message id
    the dialect does not know;
``out_of_range``
    a frame with a *valid* checksum whose fields are out of the protocol's range (NaN/inf
    floats, seq 65535, mission_type 200, frame 255, command 65535, ...), addressed to a
    system and component nobody here has, or a read-only request addressed to the target;
``wrong_target``
    a valid, state-changing message (MISSION_CLEAR_ALL, MISSION_COUNT, MISSION_ITEM_INT,
    arm, set mode, MISSION_SET_CURRENT, MISSION_ACK, MISSION_REQUEST) addressed to another
    system or component;
``concat``
    several of the above back to back in one datagram, cut at a random point.

None of the frames with a valid checksum is addressed to the target *and* able to change
its state, so after a run the target's mission, arming and mode must be what they were.
"""

from __future__ import annotations

import math
import random
import struct
from collections import Counter
from collections.abc import Callable, Iterator
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav

__all__ = ["KINDS", "FrameFuzzer"]

KINDS = ("random", "bitflip", "length", "bad_crc", "unknown_id", "out_of_range",
         "wrong_target", "concat")

_NAN = math.nan
_INF = math.inf


def _crc(data: bytes, extra: int) -> int:
    crc = mav.x25crc(data)
    crc.accumulate(bytes([extra]))
    return int(crc.crc)


class FrameFuzzer:
    """Seeded hostile datagrams for a target ``(system, component)``.

    ``sender`` is the (system, component) the frames claim to come from. ``foreign`` is a
    system id that neither side uses (wrong-target frames go there or to a wrong component).

    >>> fz = FrameFuzzer(target=(1, 1), sender=(1, 191), seed=1)
    >>> frames = [fz.next() for _ in range(200)]
    >>> sum(fz.counts.values()), len(fz.counts) == len(KINDS)
    (200, True)
    """

    def __init__(self, *, target: tuple[int, int], sender: tuple[int, int], seed: int = 0,
                 foreign: int = 77) -> None:
        self.target = target
        self.sender = sender
        self.foreign = foreign
        self.rng = random.Random(seed)
        self.counts: Counter[str] = Counter()
        self._codecs = {
            sender: self._codec(*sender),
            (foreign, 1): self._codec(foreign, 1),
        }
        self._makers: dict[str, Callable[[], bytes]] = {
            "random": self._random, "bitflip": self._bitflip, "length": self._length,
            "bad_crc": self._bad_crc, "unknown_id": self._unknown_id,
            "out_of_range": self._out_of_range, "wrong_target": self._wrong_target,
            "concat": self._concat,
        }

    @staticmethod
    def _codec(system: int, component: int) -> Any:
        codec = mav.MAVLink(None, srcSystem=system, srcComponent=component)
        codec.robust_parsing = True
        return codec

    def __iter__(self) -> Iterator[bytes]:
        while True:
            yield self.next()

    def next(self) -> bytes:
        """One datagram (the kind is drawn uniformly)."""
        kind = self.rng.choice(KINDS)
        self.counts[kind] += 1
        return self._makers[kind]()

    # -- valid frames, the raw material ----------------------------------------------------
    def _pack(self, msg: Any, codec: Any | None = None) -> bytes:
        codec = codec or self._codecs[self.sender]
        codec.seq = self.rng.randrange(256)
        return bytes(msg.pack(codec))

    def valid_frame(self) -> bytes:
        """A valid frame of a message both sides handle, never addressed to the target.

        Mutations can leave a frame intact (junk appended after it, a truncation the next
        datagram completes), so the raw material must be harmless as it is: addressed to
        another system or component, or (untargeted messages) sent by a foreign system.
        """
        r = self.rng
        ts = self.target[0]
        ws, wc = r.choice([(self.foreign, 1), (self.foreign, 0), (ts, 2), (ts, 154)])
        foreign = self._codecs[(self.foreign, 1)]
        targeted = [
            mav.MAVLink_mission_count_message(ws, wc, r.randrange(65536), 0),
            mav.MAVLink_mission_request_int_message(ws, wc, r.randrange(65536), 0),
            mav.MAVLink_mission_ack_message(ws, wc, r.randrange(16), 0),
            mav.MAVLink_mission_item_int_message(ws, wc, r.randrange(20), 3, 16, 0, 1, 0, 0, 0,
                                                 0, 473977000, 85456000, 100.0, 0),
            mav.MAVLink_command_long_message(ws, wc, r.choice([400, 176, 300, 224, 511]), 0,
                                             1, 0, 0, 0, 0, 0, 0),
        ]
        untargeted = [
            mav.MAVLink_heartbeat_message(r.randrange(40), r.randrange(20), r.randrange(256),
                                          r.randrange(2**32), r.randrange(9), 3),
            mav.MAVLink_global_position_int_message(r.randrange(2**32), 473977000, 85456000,
                                                    500000, 100000, 0, 0, 0, 0),
            mav.MAVLink_statustext_message(6, b"fuzz", 0, 0),
        ]
        if r.random() < 0.7:
            return self._pack(r.choice(targeted))
        return self._pack(r.choice(untargeted), foreign)

    # -- kinds ------------------------------------------------------------------------------
    def _random(self) -> bytes:
        r = self.rng
        data = r.randbytes(r.randrange(301))
        if data and r.random() < 0.5:
            data = bytes([r.choice([0xFD, 0xFE])]) + data[1:]
        return data

    def _bitflip(self) -> bytes:
        r = self.rng
        frame = bytearray(self.valid_frame())
        for _ in range(r.randint(1, 8)):
            i = r.randrange(len(frame))
            frame[i] ^= 1 << r.randrange(8)
        return bytes(frame)

    def _length(self) -> bytes:
        r = self.rng
        frame = bytearray(self.valid_frame())
        choice = r.randrange(3)
        if choice == 0:
            return bytes(frame[:r.randrange(1, len(frame))])
        if choice == 1:
            return bytes(frame) + r.randbytes(r.randint(1, 40))
        frame[1] = (frame[1] + r.randint(1, 255)) % 256
        return bytes(frame)

    def _bad_crc(self) -> bytes:
        frame = bytearray(self.valid_frame())
        n = frame[1]
        end = 10 + n
        frame[end] ^= self.rng.randint(1, 255)
        return bytes(frame)

    def _unknown_id(self) -> bytes:
        r = self.rng
        while True:
            msgid = r.randrange(2**24)
            if msgid not in mav.mavlink_map:
                break
        payload = r.randbytes(r.randint(0, 255))
        sysid, compid = self.sender
        header = struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, 0, r.randrange(256), sysid,
                             compid, msgid & 0xFFFF, msgid >> 16)
        crc = _crc(header[1:] + payload, r.randrange(256))
        return header + payload + struct.pack("<H", crc)

    def _out_of_range(self) -> bytes:
        r = self.rng
        ft, fc = self.foreign, r.choice([1, 0])
        ts, tc = self.target
        weird_f = r.choice([_NAN, _INF, -_INF, 1e38, -1e38])
        msgs = [
            # addressed elsewhere: must not be acted on whatever the values
            mav.MAVLink_mission_count_message(ft, fc, 65535, r.choice([0, 1, 2, 200, 255])),
            mav.MAVLink_mission_item_int_message(ft, fc, 65535, 255, 65535, 255, 255, weird_f,
                                                 weird_f, weird_f, weird_f, 2**31 - 1,
                                                 -(2**31), weird_f, 200),
            mav.MAVLink_command_long_message(ft, fc, 400, 255, weird_f, 21196, weird_f,
                                             weird_f, weird_f, weird_f, weird_f),
            mav.MAVLink_mission_clear_all_message(ft, fc, 255),
            mav.MAVLink_set_mode_message(ft, 255, 2**32 - 1),
            # addressed to the target, but read-only or refused by the protocol
            mav.MAVLink_mission_request_int_message(ts, tc, 65535, r.choice([0, 200, 255])),
            mav.MAVLink_mission_request_message(ts, tc, 65535, 0),
            mav.MAVLink_mission_request_list_message(ts, tc, r.choice([3, 100, 254])),
            mav.MAVLink_command_long_message(ts, tc, r.choice([0, 1, 65535, 31000]), 255,
                                             weird_f, weird_f, weird_f, weird_f, weird_f,
                                             weird_f, weird_f),
            mav.MAVLink_mission_ack_message(ts, tc, 255, 200),
            mav.MAVLink_statustext_message(255, bytes(r.randbytes(50)), 65535, 255),
            mav.MAVLink_heartbeat_message(255, 255, 255, 2**32 - 1, 255, 255),
        ]
        return self._pack(r.choice(msgs), self._codecs[(self.foreign, 1)]
                          if r.random() < 0.5 else None)

    def _wrong_target(self) -> bytes:
        r = self.rng
        ts, tc = self.target
        wrong = r.choice([(self.foreign, tc), (ts, 2), (ts, 154), (self.foreign, 0),
                          (ts + 1 if ts < 255 else ts - 1, tc)])
        if wrong == (ts, 0):  # component 0 is a broadcast to every component
            wrong = (self.foreign, 0)
        ws, wc = wrong
        msgs = [
            mav.MAVLink_mission_clear_all_message(ws, wc, 255),
            mav.MAVLink_mission_count_message(ws, wc, 3, 0),
            mav.MAVLink_mission_item_int_message(ws, wc, 0, 3, 16, 0, 1, 0, 0, 0, 0, 473977000,
                                                 85456000, 50.0, 0),
            mav.MAVLink_mission_set_current_message(ws, wc, 1),
            mav.MAVLink_command_long_message(ws, wc, 400, 0, 1, 21196, 0, 0, 0, 0, 0),
            mav.MAVLink_command_long_message(ws, wc, 176, 0, 1, 4, 4, 0, 0, 0, 0),
            mav.MAVLink_command_long_message(ws, wc, 224, 0, 1, 0, 0, 0, 0, 0, 0),
            mav.MAVLink_set_mode_message(self.foreign, 1, 3),  # SET_MODE has no component
            mav.MAVLink_mission_ack_message(ws, wc, r.randrange(16), 0),
            mav.MAVLink_mission_request_int_message(ws, wc, r.randrange(8), 0),
            mav.MAVLink_mission_request_message(ws, wc, r.randrange(8), 0),
        ]
        return self._pack(r.choice(msgs))

    def _concat(self) -> bytes:
        r = self.rng
        parts = [self._makers[r.choice(KINDS[:-1])]() for _ in range(r.randint(2, 4))]
        blob = b"".join(parts)
        return blob[:r.randint(1, max(1, len(blob)))]
