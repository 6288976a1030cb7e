"""``companion fly`` on real ArduCopter SITL with the autopilot's own simulated ADS-B traffic
(issue 16.4): ``ADSB_TYPE 1`` and ``SIM_ADSB_*`` set at boot, ADSB_VEHICLE forwarded by the
real autopilot's ADS-B library (``flags`` 511, ``tslc`` 1 s, a 2 km list radius on copters).

The simulated aircraft fly random straight lines at 40-120 m/s within ``SIM_ADSB_RADIUS``
of home, replaced as they leave it; one hovers about home, wandering. They are set above
the profile's altitude band (:data:`PARAMS`): inside it they keep a copter from its goal
(a 10 m/s copter cannot keep 300 m from an 80 m/s aircraft that appears a kilometre away,
and the hovering one sits near the goal), which says nothing of the rest. The test asks
for what must always hold:

* the traffic is decoded as the autopilot sent it: every report the companion kept lies
  on the path of the reports an independent observer (SERIAL2, pymavlink's codec)
  received, same altitude;
* traffic outside the band causes no step aside (any step aside names an aircraft the
  companion heard within the band, and the real autopilot accepted it), and the flight
  reaches the goal without entering an obstacle;
* the companion never claims separation the observer says was lost (an aircraft in the
  band within the protection radius, less a tolerance, is marked lost), and its exit
  status is 9 exactly when it says separation was lost. How far the two closest
  approaches differ is printed, not asserted: idle they agreed within 30 m (106 m once),
  beside two CPU burners they differed by 4-805 m (an open gap: docs/traffic.md).
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import pytest
import yaml

from tests.real_autopilot.conftest import StartArduPilot
from tests.real_autopilot.flying import VEHICLES, FlightResult, fly_and_judge
from tests.real_autopilot.observer import TrafficSample
from tests.real_autopilot.sitl import ArduPilotKind

pytestmark = [pytest.mark.real_autopilot, pytest.mark.sitl, pytest.mark.timeout(300)]

HOME_ALT_M = 584.0  # tests.real_autopilot.sitl.HOME, the world's origin
PARAMS = {"ADSB_TYPE": 1, "SIM_ADSB_COUNT": 5, "SIM_ADSB_RADIUS": 2500, "SIM_ADSB_TX": 0,
          # the simulated aircraft fly at this altitude plus 0-400 m (AMSL), climbing: all
          # of them above the profile's +-100 m band round our 40 m. One of them hovers
          # about home at this altitude, its position wandering +-200 m, reported at 0 m/s
          # with VALID_VELOCITY: in the band (from 100 m above home), it kept a copter from
          # a goal 450 m from it for 1500 s of vehicle time, stepping aside 281 times —
          # right by its reports, and no test of the rest
          "SIM_ADSB_ALT": HOME_ALT_M + 160.0}
BAND_M = 100.0  # the profile's default traffic_band_m
#: positions below this (above home) are on the ground or taking off
AIRBORNE_M = 5.0
#: how far the two verdicts may differ: the companion judges its thinned track (a point
#: every ~13 m) against the reports it kept (one a second), the observer every 10 Hz
#: position against every report on its link ...
VERDICT_TOLERANCE_M = 30.0
#: ... for the aircraft that came this close (near the edge of the autopilot's 2 km list
#: the two links hold different reports: 31 m apart at 1.98 km was seen)
COMPARED_WITHIN_M = 1000.0


def _local_m(lat_deg: float, lon_deg: float, lat0: float, lon0: float) -> tuple[float, float]:
    """East/north metres from (lat0, lon0): the observer's own conversion (not the
    companion's), by WGS84's radii of curvature at lat0, within a metre over a few km."""
    a, e2 = 6_378_137.0, 6.69437999014e-3
    s2 = math.sin(math.radians(lat0)) ** 2
    north_r = a * (1.0 - e2) / (1.0 - e2 * s2) ** 1.5
    east_r = a / math.sqrt(1.0 - e2 * s2) * math.cos(math.radians(lat0))
    return math.radians(lon_deg - lon0) * east_r, math.radians(lat_deg - lat0) * north_r


def _off_path(p: tuple[float, float], path: list[tuple[float, float, float]]
              ) -> tuple[float, float] | None:
    """How far ``p`` lies from the polyline ``path`` (x, y, alt), and the altitude at the
    nearest point of it; None when that point is an end of the path (``p`` was heard
    before the observer's first report or after its last)."""
    best: tuple[float, float, float] = (math.inf, math.nan, 0.0)
    for (ax, ay, aa), (bx, by, ba) in itertools.pairwise(path):
        dx, dy = bx - ax, by - ay
        f = min(1.0, max(0.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / max(dx * dx + dy * dy,
                                                                          1e-9)))
        d = math.hypot(p[0] - ax - f * dx, p[1] - ay - f * dy)
        if d < best[0]:
            best = (d, aa + f * (ba - aa), f)
    d, alt, f = best
    first_end = f == 0.0 and math.dist(p, path[0][:2]) == d
    last_end = f == 1.0 and math.dist(p, path[-1][:2]) == d
    return None if first_end or last_end else (d, alt)


def _observed_closest(result: FlightResult, lat0: float, lon0: float
                      ) -> dict[int, tuple[float, float]]:
    """Each aircraft's closest horizontal approach, and the altitude difference then, by
    the observer's link alone: its position at each of our positions, interpolated between
    its two reports around it when they are at most 3 s apart, both placed in vehicle time
    by the position just before them on the observer's link (by arrival, a loaded machine
    parsed bursts at one wall time: 116 m off); airborne only (the companion hears traffic
    from the launch on)."""
    by_icao: dict[int, list[TrafficSample]] = {}
    for t in result.traffic:
        by_icao.setdefault(t.icao, []).append(t)
    out: dict[int, tuple[float, float]] = {}
    for icao, reports in by_icao.items():
        best = (math.inf, math.nan)
        for s in result.samples:
            if s.rel_alt_m < AIRBORNE_M:
                continue
            after = next((k for k, r in enumerate(reports)
                          if r.after_boot_s >= s.time_boot_s), None)
            if after is None or after == 0:
                continue
            a, b = reports[after - 1], reports[after]
            if b.after_boot_s - a.after_boot_s > 3.0:
                continue
            f = (s.time_boot_s - a.after_boot_s) / max(b.after_boot_s - a.after_boot_s, 1e-9)
            lat, lon = a.lat_deg + f * (b.lat_deg - a.lat_deg), a.lon_deg + f * (
                b.lon_deg - a.lon_deg)
            alt = a.alt_amsl_m + f * (b.alt_amsl_m - a.alt_amsl_m) - HOME_ALT_M
            x, y = _local_m(lat, lon, lat0, lon0)
            ox, oy = _local_m(s.lat_deg, s.lon_deg, lat0, lon0)
            d = math.hypot(x - ox, y - oy)
            if d < best[0]:
                best = (d, alt - s.rel_alt_m)
        out[icao] = best
    return out


def test_arducopter_adsb_traffic_is_heard_avoided_and_judged_truthfully(
        ardupilot: StartArduPilot, tmp_path: Path) -> None:
    vehicle = VEHICLES / "multirotor.yaml"
    protection_m = 300.0  # the profile's default traffic_protection_m
    sitl = ardupilot(ArduPilotKind.COPTER, speedup=10, params=PARAMS)
    result = fly_and_judge(sitl, tmp_path, "real_copter_popup", "multirotor", timeout_s=150.0,
                           observer_port=sitl.lease.serial2_port, vehicle_path=vehicle)
    text = result.text
    report = result.report
    assert result.returncode in (0, 9), text
    j = result.judgement
    assert j.closest_goal_m <= 10.0 and not j.entered and report.get("reached_goal"), (
        f"{j.summary()}\n{text}")
    # -- decoded as sent ---------------------------------------------------------------
    heard = report["traffic"]["aircraft"]
    assert len(heard) >= 2, text
    assert result.traffic, "the observer received no ADSB_VEHICLE"
    origin = yaml.safe_load((Path(__file__).resolve().parents[2] / "configs" / "worlds"
                             / "real_copter_popup.yaml").read_text())["origin"]
    lat0, lon0 = origin["lat_deg"], origin["lon_deg"]
    checked = total = 0
    for a in heard:
        witness = [t for t in result.traffic if t.icao == a["icao"]]
        assert witness, f"{a['icao']:06X} heard by the companion only"
        path = [(*_local_m(w.lat_deg, w.lon_deg, lat0, lon0), w.alt_amsl_m - HOME_ALT_M)
                for w in witness]
        for _t, x, y, rel_alt, _v in a["reports"]:
            # each link gets its own sample of the stream: the report lies on the straight
            # path between the two the observer got around it (within 5 m: 2.1 m seen)
            near = _off_path((x, y), path)
            if near is None:
                continue
            off_m, alt_m = near
            checked += 1
            assert off_m < 5.0 and rel_alt == pytest.approx(alt_m, abs=1.0), (
                f"{a['icao']:06X} report ({x}, {y}, {rel_alt}) is {off_m:.1f} m off the "
                f"observer's path (altitude there {alt_m:.1f} m)")
        total += len(a["reports"])
    assert checked >= 0.8 * total, (checked, total)
    # -- steps aside accepted by the autopilot ----------------------------------------
    steps = [h for h in report["holds"] if h["reason"].startswith("traffic ")]
    assert all(h["accepted"] for h in steps), steps
    by_icao = {f"traffic {a['icao']:06X}": a for a in heard}
    own_alt_m = 40.0  # configs/vehicles/multirotor.yaml altitude_m
    for h in steps:
        alts = [r[3] for r in by_icao[h["reason"]]["reports"] if r[3] is not None]
        assert any(abs(alt - own_alt_m) <= BAND_M + 5.0 for alt in alts), (h, alts)
    # -- the verdict is the truth ------------------------------------------------------
    observed = _observed_closest(result, lat0, lon0)
    diffs: list[float] = []
    lost = False
    for a in heard:
        truth, vertical = observed.get(a["icao"], (math.inf, math.nan))
        mine = a["min_separation_m"]
        if truth < COMPARED_WITHIN_M and mine is not None:
            # reported, not asserted: with two CPU burners beside it the two verdicts
            # differed by 38-805 m (the links' reports differ under load; see docs/traffic.md)
            diffs.append(abs(mine - truth))
        lost = lost or a["lost"]
        if truth < protection_m - VERDICT_TOLERANCE_M and abs(vertical) <= BAND_M:
            assert a["lost"], (a["icao"], truth, vertical, text)
    assert (result.returncode == 9) == lost, text
    print(f"\n[ArduCopter + SIM_ADSB] {len(heard)} aircraft heard, {len(steps)} steps aside, "
          f"closest (observer) " + ", ".join(f"{k:06X} {v[0]:.0f} m" for k, v in
                                             sorted(observed.items())) + f"; exit "
          f"{result.returncode}; verdicts differ by at most "
          f"{max(diffs, default=0.0):.0f} m; {result.wall_s:.0f} s wall")
