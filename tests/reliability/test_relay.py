"""The fault relay itself, with plain UDP sockets on 127.0.0.1: every fault does what it says."""

from __future__ import annotations

import socket
import time
from collections.abc import Iterator

import pytest

from tests.faults.relay import Faults, Phase, Relay, frame_msgid

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(30)]


class Pair:
    """Peer A (sends to the relay) and peer B (the relay forwards to it)."""

    def __init__(self) -> None:
        self.b = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.b.bind(("127.0.0.1", 0))
        self.b.settimeout(0.5)
        self.a = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.a.bind(("127.0.0.1", 0))
        self.a.settimeout(0.5)

    @property
    def b_address(self) -> tuple[str, int]:
        host, port = self.b.getsockname()[:2]
        return (str(host), int(port))

    def close(self) -> None:
        self.a.close()
        self.b.close()


def drain(sock: socket.socket, quiet_s: float = 0.2) -> list[bytes]:
    """Everything that arrives until ``quiet_s`` passes without a datagram."""
    out: list[bytes] = []
    sock.settimeout(quiet_s)
    while True:
        try:
            data, _ = sock.recvfrom(65536)
        except TimeoutError:
            return out
        out.append(data)


@pytest.fixture
def pair() -> Iterator[Pair]:
    p = Pair()
    yield p
    p.close()


def datagrams(n: int) -> list[bytes]:
    return [f"m{i:05d}".encode() for i in range(n)]


def send_all(sock: socket.socket, addr: tuple[str, int], items: list[bytes],
             gap_s: float = 0.0005) -> None:
    for d in items:
        sock.sendto(d, addr)
        time.sleep(gap_s)


def relay_through(a: socket.socket, b: socket.socket, addr: tuple[str, int],
                  items: list[bytes], gap_s: float = 0.0005) -> list[bytes]:
    """Send in chunks and drain B after each (a socket buffer holds ~256 datagrams)."""
    got: list[bytes] = []
    for k in range(0, len(items), 100):
        send_all(a, addr, items[k:k + 100], gap_s)
        got += drain(b, 0.1)
    return got + drain(b)


def test_clean_relay_forwards_both_ways(pair: Pair) -> None:
    with Relay(forward=pair.b_address) as relay:
        send_all(pair.a, relay.listen_address, datagrams(50))
        got = drain(pair.b)
        assert got == datagrams(50)
        # B answers to where the datagrams came from: the relay sends them back to A
        for d in datagrams(5):
            pair.b.sendto(d, relay.own_address)
        assert drain(pair.a) == datagrams(5)
        st = relay.stats()
        assert (st.a2b.received, st.a2b.forwarded, st.b2a.forwarded) == (50, 50, 5)


def test_drop_rate_is_seeded_and_close_to_the_setting(pair: Pair) -> None:
    kept = []
    for _ in range(2):
        with Relay(forward=pair.b_address, a2b=Faults(drop=0.3), seed=11) as relay:
            got = relay_through(pair.a, pair.b, relay.listen_address, datagrams(600), 0.0002)
            st = relay.stats().a2b
        assert st.dropped + st.forwarded == st.received == 600
        assert len(got) == st.forwarded
        kept.append(got)
    assert kept[0] == kept[1], "same seed, same datagrams lost"
    assert 0.24 < 1 - len(kept[0]) / 600 < 0.36


def test_duplicate_reorder_delay_and_counts(pair: Pair) -> None:
    with Relay(forward=pair.b_address, a2b=Faults(duplicate=0.2, reorder=0.2), seed=3) as r:
        got = relay_through(pair.a, pair.b, r.listen_address, datagrams(300), 0.001)
        st = r.stats().a2b
    assert st.duplicated > 20 and st.reordered > 20
    assert len(got) == 300 + st.duplicated
    assert sorted(set(got)) == datagrams(300)
    assert got != sorted(got), "some datagrams arrive out of order"
    with Relay(forward=pair.b_address, a2b=Faults(delay_s=0.15)) as r:
        t0 = time.monotonic()
        pair.a.sendto(b"x", r.listen_address)
        pair.b.settimeout(2.0)
        data, _ = pair.b.recvfrom(16)
        assert data == b"x" and time.monotonic() - t0 >= 0.14
        assert r.stats().a2b.delayed == 1


def test_cut_by_schedule_and_by_hand(pair: Pair) -> None:
    with Relay(forward=pair.b_address, a2b_schedule=[Phase(0.0, 0.3, Faults(cut=True))]) as r:
        pair.a.sendto(b"during", r.listen_address)
        assert drain(pair.b, 0.1) == []
        time.sleep(max(0.0, 0.35 - r.elapsed_s))
        pair.a.sendto(b"after", r.listen_address)
        assert drain(pair.b) == [b"after"]
        r.cut(True)
        pair.a.sendto(b"cut", r.listen_address)
        assert drain(pair.b, 0.1) == []
        r.cut(False)
        pair.a.sendto(b"back", r.listen_address)
        assert drain(pair.b) == [b"back"]
        assert r.stats().a2b.cut == 2


def test_message_ids_and_bad_settings() -> None:
    assert frame_msgid(bytes([0xFD, 0, 0, 0, 0, 1, 1, 0x2C, 0x01, 0x00])) == 300
    with pytest.raises(ValueError, match=r"Faults.drop must be a probability in \[0, 1\], got 2"):
        Faults(drop=2)
    with pytest.raises(ValueError, match="Phase needs 0 <= start_s < end_s"):
        Phase(5.0, 1.0, Faults())
