"""`companion plan` imports only what planning needs (issue 13.3: the process time).

Each case runs in a fresh interpreter, so the modules loaded are those of the command alone.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
_HEAVY = ("pymavlink", "mavsdk", "matplotlib", "scipy.spatial", "scipy.sparse",
          "companion.link", "companion.replan")


def _loaded_after(argv: list[str]) -> dict[str, object]:
    code = (
        "import json, sys, contextlib, io\n"
        "from companion.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        f"    rc = main({argv!r})\n"
        f"print(json.dumps({{'rc': rc, 'heavy': [m for m in {_HEAVY!r} if m in sys.modules]}}))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=120, check=True)
    result: dict[str, object] = json.loads(done.stdout.splitlines()[-1])
    return result


def test_plan_on_an_ellipse_world_imports_no_link_plot_or_scipy_spatial() -> None:
    result = _loaded_after(["plan", "configs/worlds/default.yaml"])
    assert result == {"rc": 0, "heavy": []}


def test_plan_on_polygon_footprints_imports_scipy_for_the_hull() -> None:
    result = _loaded_after(["plan", "configs/worlds/polygons.yaml"])
    assert result == {"rc": 0, "heavy": ["scipy.spatial", "scipy.sparse"]}  # the hull


@pytest.mark.parametrize("argv", [["--help"], ["fly", "--help"]])
def test_help_still_lists_every_command(argv: list[str]) -> None:
    done = subprocess.run([sys.executable, "-m", "companion", *argv], cwd=ROOT,
                          capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    if argv == ["--help"]:
        for name in ("plan", "upload", "download", "fly", "status", "abort", "bench"):
            assert f"    {name} " in done.stdout
    else:
        assert "usage: companion fly" in done.stdout
