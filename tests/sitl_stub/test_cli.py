"""``python -m sitl_stub``: errors, signals, outputs, TCP link."""

from __future__ import annotations

import csv
import json
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from tests.sitl_stub.conftest import REPO, WORLD, StubFactory, write_world

pytestmark = [pytest.mark.sitl, pytest.mark.timeout(60)]


def run_stub(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "sitl_stub", *args],
        cwd=str(REPO),
        capture_output=True,
        text=True,
        timeout=30,
    )


@pytest.mark.parametrize(
    ("world", "args", "message"),
    [
        ({**WORLD, "r_safe": -5}, [], "r_safe: expected a number >= 0, got -5.0"),
        (
            {**WORLD, "obstacles": [{"centre": [1, 2], "a": 1, "b": 1}]},
            [],
            "obstacles[0].centre: unknown key",
        ),
        (WORLD, ["--connect", "serial:/dev/ttyS0"], "--connect 'serial:/dev/ttyS0': expected"),
        (WORLD, ["--speedup", "0"], "--speedup: expected a number > 0, got 0.0"),
        (WORLD, ["--sysid", "255"], "--sysid: expected 1..254"),
    ],
)
def test_bad_configuration_exits_2_with_one_clear_line(
    tmp_path: Path, world: dict[str, object], args: list[str], message: str
) -> None:
    path = write_world(tmp_path / "w.yaml", world)  # type: ignore[arg-type]
    out = run_stub("--world", str(path), *args)
    assert out.returncode == 2
    assert message in out.stderr
    assert "Traceback" not in out.stderr
    assert out.stderr.startswith("sitl_stub: error: ") and out.stderr.count("\n") == 1


def test_bad_vehicle_file(tmp_path: Path) -> None:
    path = write_world(tmp_path / "w.yaml")
    vehicle = tmp_path / "v.yaml"
    vehicle.write_text("type: fixed_wing\ncruise_speed: 20\n")
    out = run_stub("--world", str(path), "--vehicle", str(vehicle))
    assert out.returncode == 2 and "v.yaml: cruise_speed: unknown key" in out.stderr


def test_sigterm_writes_track_and_final_report_in_world_units(stub_factory: StubFactory) -> None:
    world = {
        **WORLD,
        "units": "km",
        "bounds": [-3, -3, 7, 7],
        "r_safe": 0.05,
        "start": [1, 3],
        "goal": [4, 3],
        "obstacles": [{"center": [3, 3], "a": 0.3, "b": 0.1}],
        "unknown_obstacles": [],
    }
    s = stub_factory("px4", world=world, speedup=20.0)
    time.sleep(0.3)
    s.proc.send_signal(signal.SIGTERM)
    assert s.proc.wait(10) == 0
    report = json.loads(s.report_path.read_text())
    assert report["schema"] == "sitl_stub.report/1" and report["final"]
    assert report["world"]["units"] == "km" and report["world"]["unit_m"] == 1000.0
    assert report["goal"]["x_m"] == 4000.0
    assert report["clearance"]["obstacles"][0]["min_clearance_m"] == pytest.approx(
        2000 - 300, abs=0.01
    )  # from the start (1, 2) km to the ellipse's end at x = 2.7 km
    assert report["clearance"]["unknown_obstacles"] == []
    with s.track_path.open() as fh:
        rows = list(csv.DictReader(fh))
    assert list(rows[0]) == [
        "t_s",
        "x_km",
        "y_km",
        "lat_deg",
        "lon_deg",
        "alt_m",
        "heading_deg",
        "mode",
        "armed",
        "current_seq",
    ]
    assert (float(rows[0]["x_km"]), float(rows[0]["y_km"])) == (1.0, 3.0)
    assert rows[-1]["mode"] == "HOLD" and rows[-1]["armed"] == "0"
    assert float(rows[-1]["t_s"]) == pytest.approx(report["sim_time_s"], abs=0.06)


def test_tcpin_link_serves_a_client(tmp_path: Path) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    world = write_world(tmp_path / "w.yaml")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sitl_stub",
            "--world",
            str(world),
            "--connect",
            f"tcpin:127.0.0.1:{port}",
            "--flavour",
            "ardupilot",
            "--speedup",
            "20",
            "--log-level",
            "WARNING",
        ],
        cwd=str(REPO),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 30.0  # start-up on a busy machine
        while True:
            try:
                sock = socket.create_connection(("127.0.0.1", port), timeout=1.0)
                break
            except OSError:
                assert time.monotonic() < deadline, "the stub never listened"
                time.sleep(0.05)
        with sock:
            codec = mavlink.MAVLink(None, 245, 190)
            codec.robust_parsing = True
            sock.sendall(
                mavlink.MAVLink_command_long_message(1, 1, 512, 0, 148, 0, 0, 0, 0, 0, 0).pack(
                    codec
                )
            )
            got: set[str] = set()
            deadline = time.monotonic() + 5.0
            while not {"HEARTBEAT", "COMMAND_ACK", "AUTOPILOT_VERSION"} <= got:
                assert time.monotonic() < deadline, got
                for m in codec.parse_buffer(sock.recv(4096)) or []:
                    got.add(m.get_type())
    finally:
        proc.send_signal(signal.SIGINT)
        assert proc.wait(10) == 0


def test_udpin_link_learns_its_peers_and_serves_two(tmp_path: Path) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    world = write_world(tmp_path / "w.yaml")
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sitl_stub",
            "--world",
            str(world),
            "--connect",
            f"udpin:127.0.0.1:{port}",
            "--speedup",
            "20",
            "--log-level",
            "WARNING",
        ],
        cwd=str(REPO),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2)]
    try:
        for i, sock in enumerate(socks):
            sock.settimeout(0.2)
            codec = mavlink.MAVLink(None, 245 + i, 190)
            codec.robust_parsing = True
            deadline = time.monotonic() + 30.0  # start-up on a busy machine
            got: set[str] = set()
            while "HEARTBEAT" not in got:  # the stub only talks once it has heard from us
                assert time.monotonic() < deadline, "no reply on the udpin link"
                sock.sendto(
                    mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(codec),
                    ("127.0.0.1", port),
                )
                try:
                    data = sock.recv(65536)
                except TimeoutError:
                    continue
                got |= {m.get_type() for m in codec.parse_buffer(data) or []}
    finally:
        for sock in socks:
            sock.close()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(10) == 0


def test_the_stub_imports_neither_mission_nor_companion() -> None:
    code = (
        "import json, sys, sitl_stub.cli, sitl_stub.sim;"
        "print(json.dumps(sorted(m for m in sys.modules "
        "if m.split('.')[0] in ('mission', 'companion'))))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        cwd=str(REPO),
        capture_output=True,
        text=True,
        check=True,
        timeout=60,
    )
    assert json.loads(out.stdout) == []
