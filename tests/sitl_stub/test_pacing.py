"""The stub's main loop: wall-clock pacing, no catch-up bursts, input answered between steps.

The simulation runs in this process (its loop in a thread) with real UDP sockets on
127.0.0.1; what is measured is the loop's own behaviour, so each test slows the
simulation step on purpose instead of relying on how busy the machine is.
"""

from __future__ import annotations

import socket
import statistics
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from sitl_stub.dialect import new_codec
from sitl_stub.endpoint import parse_url
from sitl_stub.flavour import Flavour
from sitl_stub.profile import DEFAULT_PROFILE
from sitl_stub.sim import SimConfig, Simulation
from sitl_stub.world import load_world
from tests.sitl_stub.conftest import WORLD

pytestmark = pytest.mark.timeout(60)


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def world_file(tmp_path: Path) -> Path:
    import yaml

    path = tmp_path / "world.yaml"
    path.write_text(yaml.safe_dump(WORLD))
    return path


def _sim(world_file: Path, speedup: float, url: str) -> Simulation:
    cfg = SimConfig(world=load_world(world_file), profile=DEFAULT_PROFILE, flavour=Flavour.PX4,
                    links=(parse_url(url),), speedup=speedup, report_period_s=0.0)
    return Simulation(cfg)


def _run_for(sim: Simulation, wall_s: float) -> None:
    t_end = time.monotonic() + wall_s
    sim.run(lambda: time.monotonic() >= t_end, lambda: False)


def test_speedup_1_keeps_wall_time(world_file: Path) -> None:
    sim = _sim(world_file, 1.0, f"udpout:127.0.0.1:{_free_port()}")
    t0 = time.monotonic()
    _run_for(sim, 1.0)
    wall = time.monotonic() - t0
    # every wall second is either simulated or, while the process was starved, dropped
    accounted = sim.t_s + sim._starved_wall_s
    assert wall - 0.15 <= accounted <= wall + 0.11, (sim.t_s, sim._starved_wall_s, wall)
    assert sim.t_s >= 0.4 * wall, (sim.t_s, wall)  # it steps (two steps of backlog at x1)


def test_a_stall_is_not_caught_up_in_a_burst(world_file: Path) -> None:
    """A 0.4 s stall at x20 is 8 s of simulated time owed; it is dropped, not run at once."""
    speedup = 20.0
    sim = _sim(world_file, speedup, f"udpout:127.0.0.1:{_free_port()}")
    samples: list[tuple[float, float]] = []
    plain_step = sim._step

    def step() -> None:
        plain_step()
        samples.append((time.monotonic(), sim.t_s))
        if len(samples) == 40:
            time.sleep(0.4)  # the process is not scheduled for a while

    sim._step = step  # type: ignore[method-assign]
    _run_for(sim, 1.2)
    assert len(samples) > 100
    allowance_s = sim.backlog_wall_s * speedup + 2 * sim.cfg.dt_s
    worst = max(
        (t_j - t_i) - speedup * (w_j - w_i)
        for i, (w_i, t_i) in enumerate(samples)
        for w_j, t_j in samples[i + 1 : i + 60]
    )
    assert worst <= allowance_s, f"simulated time ran {worst:.2f} s ahead of x{speedup:g}"
    assert sim._starved_wall_s >= 0.3
    # the stall cost simulated time (the vehicle's clock ran slower), about 7 s of it
    assert sim.t_s <= speedup * (1.2 - 0.3)


@pytest.fixture
def running(world_file: Path) -> Iterator[tuple[Simulation, int]]:
    """A x100 stub whose steps take 4 ms each (it can hold x12): always behind."""
    port = _free_port()
    sim = _sim(world_file, 100.0, f"udpin:127.0.0.1:{port}")
    plain_step = sim._step

    def slow_step() -> None:
        plain_step()
        time.sleep(0.004)

    sim._step = slow_step  # type: ignore[method-assign]
    stop = threading.Event()
    thread = threading.Thread(target=sim.run, args=(stop.is_set, lambda: False), daemon=True)
    thread.start()
    try:
        yield sim, port
    finally:
        stop.set()
        thread.join(10)


def test_a_request_is_answered_within_a_step_when_behind(
    running: tuple[Simulation, int],
) -> None:
    """The old loop ran up to 40 steps (here 160 ms) between two reads of its sockets."""
    _, port = running
    codec = new_codec(255, 190)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        sock.bind(("127.0.0.1", 0))
        sock.settimeout(1.0)
        delays = []
        for _ in range(12):
            frame = codec.mission_request_list_encode(1, 1, 0).pack(codec)
            # drain what the stub streams to us before timing the next request
            sock.setblocking(False)
            try:
                while True:
                    sock.recv(65536)
            except BlockingIOError:
                pass
            sock.settimeout(1.0)
            t0 = time.monotonic()
            sock.sendto(frame, ("127.0.0.1", port))
            parser = new_codec(255, 190)
            got = None
            while got is None and time.monotonic() - t0 < 1.0:
                data = sock.recv(65536)
                for msg in parser.parse_buffer(data) or []:
                    if msg.get_type() == "MISSION_COUNT":
                        got = time.monotonic() - t0
            assert got is not None, "no MISSION_COUNT within 1 s"
            delays.append(got)
            time.sleep(0.02)
    assert statistics.median(delays) < 0.03, [round(d * 1000, 1) for d in delays]
