# ADS-B traffic crossing the route (issue 16.4): the default world's patch west of Zurich
# airport (configs/worlds/default.yaml: same origin, bounds, start and goal) without its
# obstacles, so that the straight start-goal line is the route flown, and one light aircraft
# crossing that line at its middle, perpendicular, at the multirotor's altitude, just when
# the multirotor gets there: a collision course the companion must see over ADS-B (the
# stub sends ADSB_VEHICLE; the companion never reads this list).
#
# Timing, for configs/vehicles/multirotor.yaml (cruise_speed_mps 10, altitude_m 40): the
# line is 5400.9 m long, its middle (3000, 2050) is 2700.5 m from the start, 270.0 s at
# 10 m/s. Assumed: about 20 s from arming to reaching the altitude and setting off (a
# rough figure: the climb, the stops at waypoints and accelerations are not counted), so
# the multirotor is at the middle at traffic time ~290 s (traffic time starts at arming).
# The aircraft flies 40 m/s on course 358.939 deg (perpendicular to the line's 88.94 deg),
# so it starts 40 * 290 = 11601.9 m before the middle: at (3214.8, -9549.9).
name: traffic_crossing
units: m
bounds: [0, 0, 6000, 4000]
r_safe: 50
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488}
start: [300, 2000]
goal: [5700, 2100]
obstacles: []
traffic:
  - icao: 0xA1B2C3
    callsign: "N123AB"
    start: [3214.8, -9549.9]
    heading_deg: 358.939
    speed_mps: 40
    alt_m: 40
