"""``python -m sitl_stub``."""

from __future__ import annotations

import sys

from sitl_stub.cli import main

if __name__ == "__main__":
    sys.exit(main())
