"""Dependencies point one way: the planning core imports no I/O, MAVLink or companion code."""

from __future__ import annotations

import json
import subprocess
import sys

FORBIDDEN = ("pymavlink", "yaml", "companion", "mavsdk", "pydantic", "matplotlib")


def test_importing_mission_pulls_in_no_edge_packages() -> None:
    code = (
        "import json, sys, mission, mission.pipeline, mission.worldgen, mission.repair;"
        f"print(json.dumps(sorted(m for m in sys.modules if m.split('.')[0] in {FORBIDDEN!r})))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, timeout=120)
    assert json.loads(out.stdout) == []
