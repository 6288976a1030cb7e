"""Mission-protocol replies on real ArduCopter and on the stub's ArduPilot flavour alike.

Two links (SERIAL0 and SERIAL2 on the real SITL; two ``tcpin`` links on the stub), the same
exchange on both: an item with no upload in progress, an upload started on link A and left
hanging, a second uploader and a download on link B meanwhile, the hanging upload's
re-requests and its timeout (vehicle time: 1 s and 8 s, at speed-up 5 here).
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from tests.integration.conftest import free_tcp_port
from tests.real_autopilot.conftest import StartArduPilot
from tests.real_autopilot.flying import REPO, VEHICLES, WORLDS
from tests.real_autopilot.sitl import ArduPilotKind

pytestmark = [pytest.mark.real_autopilot, pytest.mark.sitl, pytest.mark.timeout(90)]

SPEEDUP = 5.0
DENIED, ERROR, CANCELLED = 14, 1, 15


class _Link:
    """A bare pymavlink link over TCP (system 1, our component)."""

    def __init__(self, port: int, component: int) -> None:
        os.environ.setdefault("MAVLINK20", "1")
        from pymavlink.dialects.v20 import ardupilotmega as mav

        self.mav = mav
        deadline = time.monotonic() + 20.0
        while True:
            try:
                self.sock = socket.create_connection(("127.0.0.1", port), timeout=1.0)
                break
            except OSError:
                assert time.monotonic() < deadline, f"nothing listens on {port}"
                time.sleep(0.1)
        self.sock.settimeout(0.05)
        self.codec = mav.MAVLink(None, srcSystem=1, srcComponent=component)
        self.codec.robust_parsing = True

    def send(self, msg: Any) -> None:
        self.sock.sendall(msg.pack(self.codec))

    def collect(self, duration_s: float) -> list[tuple[float, str, int]]:
        """(wall s, MISSION_ACK | MISSION_REQUEST, type or seq) seen for ``duration_s``."""
        out: list[tuple[float, str, int]] = []
        t0 = time.monotonic()
        while time.monotonic() - t0 < duration_s:
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                continue
            for msg in self.codec.parse_buffer(data) or []:
                kind = msg.get_type()
                if kind == "MISSION_ACK":
                    out.append((time.monotonic() - t0, kind, msg.type))
                elif kind in ("MISSION_REQUEST", "MISSION_REQUEST_INT"):
                    out.append((time.monotonic() - t0, kind, msg.seq))
        return out

    def close(self) -> None:
        self.sock.close()


def _exchange(port_a: int, port_b: int) -> dict[str, Any]:
    a, b = _Link(port_a, 191), _Link(port_b, 190)
    mav = a.mav
    try:
        a.collect(1.0)
        item = mav.MAVLink_mission_item_int_message(1, 1, 1, 3, 16, 0, 1, 0, 0, 0, 0,
                                                    -353632620, 1491652370, 40.0, 0)
        a.send(item)
        stray = [v for _t, k, v in a.collect(1.0) if k == "MISSION_ACK"]
        a.send(mav.MAVLink_mission_count_message(1, 1, 3, 0))
        first = a.collect(0.3)
        b.send(mav.MAVLink_mission_count_message(1, 1, 2, 0))
        second = [v for _t, k, v in b.collect(0.3) if k == "MISSION_ACK"]
        b.send(mav.MAVLink_mission_request_list_message(1, 1, 0))
        listing = [v for _t, k, v in b.collect(0.3) if k == "MISSION_ACK"]
        hanging = a.collect(12.0 / SPEEDUP)
        return {"stray": stray, "first": first, "second": second, "listing": listing,
                "hanging": hanging}
    finally:
        a.close()
        b.close()


def _check(r: dict[str, Any]) -> None:
    assert r["stray"] == [ERROR], r
    assert [(k, v) for _t, k, v in r["first"]][:1] == [("MISSION_REQUEST", 0)], r
    assert r["second"] == [DENIED] and r["listing"] == [DENIED], r
    requests = [t for t, k, _v in r["hanging"] if k == "MISSION_REQUEST"]
    acks = [(t, v) for t, k, v in r["hanging"] if k == "MISSION_ACK"]
    assert acks and acks[0][1] == CANCELLED, r
    # re-requested about every 1 s of vehicle time until the 8 s timeout
    assert len(requests) >= 4, r
    assert acks[0][0] * SPEEDUP < 10.0, r


def test_real_arducopter(ardupilot: StartArduPilot) -> None:
    sitl = ardupilot(ArduPilotKind.COPTER, speedup=SPEEDUP)
    _check(_exchange(sitl.lease.serial0_port, sitl.lease.serial2_port))


def test_the_stub_does_the_same(tmp_path: Path) -> None:
    port_a, port_b = free_tcp_port(), free_tcp_port()
    stub = subprocess.Popen(
        [sys.executable, "-m", "sitl_stub", "--world", str(WORLDS / "real_copter_popup.yaml"),
         "--vehicle", str(VEHICLES / "multirotor.yaml"), "--flavour", "ardupilot",
         "--connect", f"tcpin:127.0.0.1:{port_a}", "--connect", f"tcpin:127.0.0.1:{port_b}",
         "--speedup", str(SPEEDUP), "--log-level", "WARNING"],
        cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _check(_exchange(port_a, port_b))
    finally:
        stub.terminate()
        stub.wait(10.0)
