"""Test-wide settings: a `thorough` Hypothesis profile (HYPOTHESIS_PROFILE=thorough) for
long bug hunts; the default profile keeps `make test` quick."""

from __future__ import annotations

import os

from hypothesis import settings

settings.register_profile("thorough", max_examples=3000, deadline=None)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))
