"""companion.stay_watch: a vehicle staying round one place for a whole window."""

from __future__ import annotations

import math

import pytest

from companion.stay_watch import StayWatch


def _orbit(watch: StayWatch, seconds: float, *, radius_m: float = 250.0, t0: float = 0.0,
           key: object = 1) -> list[tuple[float, float] | None]:
    return [watch.add(t0 + 0.5 * k, (radius_m * math.cos(0.04 * k), radius_m * math.sin(0.04 * k)),
                      key=key) for k in range(int(seconds / 0.5))]


def test_an_orbit_is_a_stay_round_its_centre_after_the_window() -> None:
    w = StayWatch(radius_m=362.5, window_s=76.5)
    got = _orbit(w, 90.0)
    first = next(k for k, c in enumerate(got) if c is not None)
    assert 0.5 * first == pytest.approx(76.5, abs=0.5)
    centre = got[first]
    assert centre is not None and math.hypot(*centre) < 60.0  # near the orbit's centre
    # judged once a second of vehicle time
    assert sum(c is not None for c in got) == pytest.approx(90.0 - 76.5, abs=1.5)


def test_a_wider_path_or_a_new_key_or_an_older_clock_is_no_stay() -> None:
    w = StayWatch(radius_m=200.0, window_s=76.5)
    assert not any(_orbit(w, 120.0))  # a 250 m orbit leaves a 200 m disc
    w = StayWatch(radius_m=362.5, window_s=76.5)
    _orbit(w, 70.0)
    assert not any(_orbit(w, 20.0, t0=70.0, key=2))  # another item: watched from 70 s
    w = StayWatch(radius_m=362.5, window_s=76.5)
    _orbit(w, 70.0, t0=1000.0)
    assert not any(_orbit(w, 20.0, t0=0.0))  # the vehicle's clock restarted


def test_the_window_and_radius_must_be_positive() -> None:
    with pytest.raises(ValueError, match=r"must be > 0, got 0\.0 and 5\.0"):
        StayWatch(radius_m=0.0, window_s=5.0)
