"""Fixtures for the sitl_stub tests: worlds on disk, stub processes on free ports.

Every stub is a real ``python -m sitl_stub`` process talking UDP on 127.0.0.1 to clients
bound to ephemeral ports; all processes and sockets are stopped in the finalizer.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest
import yaml

from sitl_stub.geo import LocalFrame
from sitl_stub.world import DEFAULT_ORIGIN
from tests.sitl_stub.mavclient import Item, MavClient

REPO = Path(__file__).resolve().parents[2]

WORLD: dict[str, Any] = {
    "name": "stubtest",
    "units": "m",
    "bounds": [-3000, -3000, 7000, 7000],
    "r_safe": 50,
    "start": [0, 0],
    "goal": [4000, 3000],
    "obstacles": [
        {"center": [3200, 800], "a": 300, "b": 120, "theta_deg": 30},
        {"polygon": [[500, 2500], [900, 2500], [900, 2900], [500, 2900]]},
    ],
    "unknown_obstacles": [{"center": [-1000, 1000], "a": 100, "b": 60}],
}

FRAME = LocalFrame(DEFAULT_ORIGIN)


def waypoint(
    seq: int,
    x_m: float,
    y_m: float,
    alt_m: float = 100.0,
    *,
    frame: int = 3,
    command: int = 16,
    current: int = 0,
    mission_type: int = 0,
    params: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0),
) -> Item:
    """A MISSION_ITEM_INT at local (x, y) of the default origin."""
    lat, lon = FRAME.to_geodetic(x_m, y_m)
    return Item(
        seq,
        frame,
        command,
        current,
        1,
        *params,
        round(lat * 1e7),
        round(lon * 1e7),
        alt_m,
        mission_type,
    )


def takeoff(seq: int, alt_m: float = 100.0) -> Item:
    return Item(seq, 3, 22, 0, 1, 0.0, 0.0, 0.0, float("nan"), 0, 0, alt_m)


def home_placeholder() -> Item:
    return Item(0, 0, 16, 0, 1, 0.0, 0.0, 0.0, 0.0, 0, 0, 0.0)


@dataclass
class Stub:
    proc: subprocess.Popen[bytes]
    clients: list[MavClient]
    report_path: Path
    track_path: Path
    log_path: Path
    flavour: str
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def gcs(self) -> MavClient:
        return self.clients[0]

    def _read_report(self) -> dict[str, Any] | None:
        try:
            data: dict[str, Any] = json.loads(self.report_path.read_text())
        except FileNotFoundError:
            return None
        return data

    def report(self) -> dict[str, Any]:
        """The report: the final one once stopped, else a fresh snapshot (forced by SIGUSR1)."""
        if self.proc.poll() is None:
            old = self._read_report()
            before = old["snapshot"] if old is not None else 0
            self.proc.send_signal(signal.SIGUSR1)
            wait_until(
                lambda: (r := self._read_report()) is not None and r["snapshot"] > before,
                5.0,
                "a fresh report snapshot",
            )
        data = self._read_report()
        assert data is not None, f"no report; stub log:\n{self.log()}"
        return data

    def stop(self, timeout_s: float = 15.0) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        try:
            return self.proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait(5)
            raise

    def log(self) -> str:
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""


StubFactory = Callable[..., Stub]


def write_world(path: Path, world: dict[str, Any] | None = None) -> Path:
    path.write_text(yaml.safe_dump(world or WORLD), encoding="utf-8")
    return path


class Launcher:
    """Starts stub processes in ``directory`` and stops them all in :meth:`close`."""

    def __init__(self, directory: Path) -> None:
        self.dir = directory
        self.started: list[Stub] = []

    def start(
        self,
        flavour: str = "px4",
        *,
        speedup: float = 10.0,
        warmup_s: float = 0.0,
        boot_s: float | None = None,
        vehicle: Path | None = None,
        world: dict[str, Any] | None = None,
        n_clients: int = 1,
        extra_args: Sequence[str] = (),
        wait: bool = True,
    ) -> Stub:
        n = len(self.started)
        world_path = write_world(self.dir / f"world{n}.yaml", world)
        clients = [MavClient(sysid=245 + i, compid=190) for i in range(n_clients)]
        report, track = self.dir / f"report{n}.json", self.dir / f"track{n}.csv"
        argv = [
            sys.executable,
            "-m",
            "sitl_stub",
            "--world",
            str(world_path),
            "--flavour",
            flavour,
            "--speedup",
            str(speedup),
            "--warmup-s",
            str(warmup_s),
            "--report",
            str(report),
            "--track",
            str(track),
            "--report-period-s",
            "0.5",
            "--log-level",
            "INFO",
        ]
        if boot_s is not None:
            argv += ["--boot-s", str(boot_s)]
        if vehicle is not None:
            argv += ["--vehicle", str(vehicle)]
        for c in clients:
            argv += ["--connect", c.stub_url]
        argv += list(extra_args)
        log_path = self.dir / f"stub{n}.log"
        with log_path.open("wb") as log:
            proc = subprocess.Popen(argv, cwd=str(REPO), stdout=subprocess.DEVNULL, stderr=log)
        stub = Stub(proc, clients, report, track, log_path, flavour)
        self.started.append(stub)
        if wait:
            for c in clients:
                c.wait_heartbeat(30.0)  # a Python process starting on a busy machine
        return stub

    def close(self) -> None:
        for stub in self.started:
            try:
                stub.stop(10.0)
            finally:
                for c in stub.clients:
                    c.close()


@pytest.fixture
def stub_factory(tmp_path: Path) -> Iterator[StubFactory]:
    """``start(flavour, speedup=, warmup_s=, ...)`` runs a fresh stub with 1..n GCS clients."""
    launcher = Launcher(tmp_path)
    yield launcher.start
    launcher.close()


@pytest.fixture(scope="module")
def _shared_launcher(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Launcher]:
    launcher = Launcher(tmp_path_factory.mktemp("shared-stubs"))
    yield launcher
    launcher.close()


@pytest.fixture(params=["px4", "ardupilot"])
def shared_stub(request: pytest.FixtureRequest, _shared_launcher: Launcher) -> Stub:
    """One stub per flavour (two GCS clients) for the tests that only talk protocol.

    Reset before each test: every plan cleared, inboxes flushed; the vehicle stays disarmed
    on the ground and the test must not arm it.
    """
    flavour: str = request.param
    stub = next((s for s in _shared_launcher.started if s.flavour == flavour), None)
    if stub is None:
        stub = _shared_launcher.start(flavour, speedup=10.0, n_clients=2)
    assert stub.proc.poll() is None, stub.log()
    for c in stub.clients:
        c.target = (1, 1)
    assert stub.gcs.clear(255) == 0
    for c in stub.clients:
        c.flush()
    return stub


def wait_until(pred: Callable[[], bool], timeout_s: float, what: str, poll_s: float = 0.02) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if pred():
            return
        time.sleep(poll_s)
    raise AssertionError(f"timed out after {timeout_s} s waiting for {what}")
