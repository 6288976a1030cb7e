"""How exact the `fly` report's JSON is, for the tests that read it back.

`companion fly --track` writes route coordinates to 1 mm (`companion/fly_cmd.py` rounds
them to 3 decimals): each end of a leg moves by up to sqrt(2)/2 mm, so a leg's length read
back differs from the planned one by up to sqrt(2) mm. (A real PX4 flight's first leg, of
exactly l = 500 m, read back as 500.0010 m and failed a 1 mm tolerance.)
"""

from __future__ import annotations

#: the most a leg's length read back from the report differs from the planned one (m)
REPORT_LEG_TOLERANCE_M = 1.5e-3
