"""Test-wide settings.

Hypothesis profiles: ``thorough`` (HYPOTHESIS_PROFILE=thorough) runs 3000 examples per
property for long bug hunts; ``ci`` (chosen automatically when CI is set) draws the same
examples on every run, so a red CI is always reproducible; the default profile draws new
examples each run on a developer's machine.
"""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("thorough", max_examples=3000, deadline=None)
settings.register_profile("ci", derandomize=True, deadline=None)
_default = "ci" if os.environ.get("CI") else "default"
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", _default))
