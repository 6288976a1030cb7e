"""Test-wide settings.

Hypothesis profiles: ``thorough`` (HYPOTHESIS_PROFILE=thorough) runs 3000 examples per
property for long bug hunts; ``ci`` (chosen automatically when CI is set) draws the same
examples on every run, so a red CI is always reproducible; the default profile draws new
examples each run on a developer's machine.

SIGINT: a suite started in the background by a shell without job control (``(make test &)``,
``nohup``, some CI runners) inherits SIGINT *ignored*, and so would every process it starts:
the tests that Ctrl-C the companion then see it ignore the signal, as a background job
should (they failed so, 4 of them, in a clean clone run that way). The suite catches SIGINT
again (Python's own handler), so that the processes it starts get the default disposition,
as from a terminal.
"""

from __future__ import annotations

import os
import signal

from hypothesis import settings

if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)

settings.register_profile("thorough", max_examples=3000, deadline=None)
settings.register_profile("ci", derandomize=True, deadline=None)
_default = "ci" if os.environ.get("CI") else "default"
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", _default))
