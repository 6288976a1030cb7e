"""The link's pure parts: URLs, keys, configuration, typed <-> wire conversion."""

from __future__ import annotations

from dataclasses import fields
from pathlib import Path

import pytest

from companion import messages as m
from companion.errors import ConfigError
from companion.link import Endpoint, LinkConfig, Scheme, _decode, _encode, parse_signing_key


@pytest.mark.parametrize(("url", "scheme", "host", "port"), [
    ("udpin:0.0.0.0:14540", Scheme.UDPIN, "0.0.0.0", 14540),
    ("udp:127.0.0.1:14550", Scheme.UDPIN, "127.0.0.1", 14550),
    ("udpout:10.0.0.2:14555", Scheme.UDPOUT, "10.0.0.2", 14555),
    ("tcp:127.0.0.1:5762", Scheme.TCP, "127.0.0.1", 5762),
    ("tcpin:0.0.0.0:5760", Scheme.TCPIN, "0.0.0.0", 5760),
])
def test_urls(url: str, scheme: Scheme, host: str, port: int) -> None:
    ep = Endpoint.parse(url)
    assert (ep.scheme, ep.host, ep.port) == (scheme, host, port)


@pytest.mark.parametrize(("url", "message"), [
    ("udpin://0.0.0.0:14540", "expected udpin:HOST:PORT"),
    ("serial:", "expected a serial device such as /dev/ttyUSB0"),  # serial links: issue 15
    ("seriel:/dev/ttyS0:57600", "unknown scheme 'seriel'"),
    ("udpin:0.0.0.0:port", "port 'port' is not a number"),
    ("udpin:0.0.0.0:70000", "expected udpin:HOST:PORT"),
])
def test_bad_urls_say_what_is_expected(url: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        Endpoint.parse(url)


def test_config_refuses_the_gcs_system_id_and_bad_keys() -> None:
    with pytest.raises(ConfigError, match=r"system id must be in 1..254 \(255 is the ground "
                                          r"station's\), got 255"):
        LinkConfig(system_id=255)
    with pytest.raises(ConfigError, match="signing key must be 32 bytes, got 31"):
        LinkConfig(signing_key=b"x" * 31)
    assert LinkConfig().component_id == 191


def test_signing_keys_from_hex_and_files(tmp_path: Path) -> None:
    key = bytes(range(32))
    assert parse_signing_key(key.hex()) == key
    raw = tmp_path / "raw.key"
    raw.write_bytes(key)
    assert parse_signing_key(str(raw)) == key
    text = tmp_path / "hex.key"
    text.write_text(key.hex() + "\n")
    assert parse_signing_key(str(text)) == key
    with pytest.raises(ConfigError, match="expected 64 hex digits"):
        parse_signing_key("abcd")
    bad = tmp_path / "bad.key"
    bad.write_bytes(b"short")
    with pytest.raises(ConfigError, match="expected 32 raw bytes or 64 hex digits, got 5 bytes"):
        parse_signing_key(str(bad))


SAMPLES: list[m.Message] = [
    m.Heartbeat(18, 8, 0, 0, 4),
    m.MissionCount(1, 1, 5, 1),
    m.MissionRequest(1, 191, 3),
    m.MissionRequestInt(1, 191, 3, 2),
    m.MissionItemInt(1, 1, 2, 3, 16, 0, 1, 1.0, 5.0, 0.0, 0.5, 473977000, 85456000, 100.0, 0),
    m.MissionAck(1, 191, 13, 0),
    m.MissionRequestList(1, 1, 1),
    m.MissionSetCurrent(1, 1, 4),
    m.MissionCurrent(3, 7, 2, 1),
    m.MissionItemReached(2),
    m.CommandLong(1, 1, 511, 0, 33.0, 100000.0),
    m.CommandAck(511, 0, 1, 191),
    m.GlobalPositionInt(1000, 473977000, 85456000, 488000, 0, 1, 2, 3, 9000),
    m.StatusText(6, "ArduPilot Ready"),
]


@pytest.mark.parametrize("msg", SAMPLES, ids=lambda msg: type(msg).__name__)
def test_typed_messages_round_trip_through_the_pymavlink_codec(msg: m.Message) -> None:
    from pymavlink.dialects.v20 import ardupilotmega as wire

    codec = wire.MAVLink(None, 1, 191)
    frame = _encode(msg).pack(codec)
    assert frame[0] == 0xFD  # MAVLink 2
    parser = wire.MAVLink(None)
    decoded = parser.parse_buffer(frame)
    assert decoded is not None and len(decoded) == 1
    back = _decode(decoded[0])
    assert back == msg
    assert decoded[0].get_srcSystem() == 1 and decoded[0].get_srcComponent() == 191


def test_every_message_class_is_mapped() -> None:
    from companion.link import _FIELDS

    for cls in m.Message.__args__:  # type: ignore[attr-defined]
        assert cls in _FIELDS
        names = {f.name for f in fields(cls)}
        missing = names - set(_FIELDS[cls])
        # only extension fields newer than pymavlink 2.4.50's XML may be missing
        assert missing <= {"opaque_id", "mission_id", "fence_id", "rally_points_id"}, cls
