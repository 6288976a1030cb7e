"""Fixtures for the real-autopilot tests: every SITL started here is stopped afterwards.

``ardupilot(kind, speedup=..., serial0=...)`` starts real ArduPlane or ArduCopter SITL in
a scratch directory under the test's ``tmp_path`` on a free instance (skipping the test,
with the variable named, when its ``ARDU*_SITL``/``ARDU*_DEFAULTS`` are not set); on a
failure the SITL console is printed. See :mod:`tests.real_autopilot.sitl`.

``px4(model, speed_factor=..., params=...)`` does the same for real PX4 SITL with its SIH
simulator (``PX4_SIH``), see :mod:`tests.real_autopilot.px4`.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from tests.real_autopilot.px4 import Px4Model, Px4Sitl, start_px4
from tests.real_autopilot.sitl import ArduPilotKind, ArduPilotSitl, start_ardupilot

StartArduPilot = Callable[..., ArduPilotSitl]
StartPx4 = Callable[..., Px4Sitl]


@pytest.fixture
def ardupilot(tmp_path: Path, request: pytest.FixtureRequest) -> Iterator[StartArduPilot]:
    """``ardupilot(ArduPilotKind.PLANE, speedup=10)`` -> a running SITL; all stopped after."""
    started: list[ArduPilotSitl] = []

    def start(kind: ArduPilotKind, **kw: Any) -> ArduPilotSitl:
        sitl = start_ardupilot(kind, tmp_path / f"{kind.model}-{len(started)}", **kw)
        started.append(sitl)
        return sitl

    yield start
    for sitl in started:
        sitl.stop()
    rep = getattr(request.node, "rep_call", None)
    if rep is not None and rep.failed:
        for sitl in started:
            print(f"\n--- {sitl.kind.name} SITL -I{sitl.instance} console (last 40 lines) ---")
            print("\n".join(sitl.output().splitlines()[-40:]))


@pytest.fixture
def px4(tmp_path: Path, request: pytest.FixtureRequest) -> Iterator[StartPx4]:
    """``px4(Px4Model.QUADX, speed_factor=4)`` -> a running PX4 SIH; all stopped after."""
    started: list[Px4Sitl] = []

    def start(model: Px4Model, **kw: Any) -> Px4Sitl:
        sitl = start_px4(model, tmp_path / f"px4-{model.value}-{len(started)}", **kw)
        started.append(sitl)
        return sitl

    yield start
    for sitl in started:
        sitl.stop()
    rep = getattr(request.node, "rep_call", None)
    if rep is not None and rep.failed:
        for sitl in started:
            print(f"\n--- PX4 {sitl.model.value} -i {sitl.instance} console (last 40 lines) ---")
            print("\n".join(sitl.output().splitlines()[-40:]))


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Any:
    """Keep the call phase's report on the item, for the fixture's failure output."""
    rep = yield
    if rep.when == "call":
        item.rep_call = rep  # type: ignore[attr-defined]
    return rep
