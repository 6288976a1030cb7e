"""Fixtures for the networked tests: 127.0.0.1 only, free ports, everything stopped."""

from __future__ import annotations

import asyncio
import os
import socket
import sys
from collections.abc import AsyncIterator, Callable, Coroutine
from pathlib import Path
from typing import Any

import pytest

from tests.integration.fake_vehicle import FakeVehicle

REPO = Path(__file__).resolve().parents[2]


def free_udp_port() -> int:
    """A UDP port nobody holds right now on 127.0.0.1."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def free_tcp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
async def fake() -> AsyncIterator[Callable[..., Coroutine[Any, Any, FakeVehicle]]]:
    """``await fake(flavour=..., ...)`` starts a fake vehicle; all are stopped afterwards."""
    started: list[FakeVehicle] = []

    async def make(**kw: Any) -> FakeVehicle:
        fv = FakeVehicle(**kw)
        await fv.start()
        started.append(fv)
        return fv

    yield make
    for fv in started:
        await fv.stop()


async def run_companion(*args: str, timeout_s: float = 30.0,
                        env: dict[str, str] | None = None) -> tuple[int, str, str]:
    """Run ``python -m companion ARGS`` as a separate process; returns (rc, stdout, stderr)."""
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "companion", *args, cwd=str(REPO),
        stdout=asyncio.subprocess.PIPE, stderr=asyncio.subprocess.PIPE,
        env={**os.environ, **(env or {})})
    try:
        out, err = await asyncio.wait_for(proc.communicate(), timeout_s)
    finally:
        if proc.returncode is None:
            proc.kill()
            await proc.wait()
    assert proc.returncode is not None
    return proc.returncode, out.decode(), err.decode()
