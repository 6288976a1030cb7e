# Real PX4 SIH airplane (tests/real_autopilot/test_px4_fly.py) with
# configs/vehicles/fixed_wing_short_sensor.yaml (R = 1.5 km, l = 500 m, 200 m turns): origin
# at PX4's default SITL home but 20 m AMSL (the test's PX4_HOME_ALT: this PX4 airplane's
# altitude reference starts at 0 m and climbs 3 m/s), one known obstacle on the straight
# line and a pop-up across the planned route, sensed in flight.
name: real_px4_plane_popup
units: m
bounds: [-1500, -1500, 4500, 1500]
r_safe: 50
origin: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 20}
start: [0, 0]
goal: [3500, 0]
obstacles:
  - {center: [1200, 150], a: 300, b: 200, theta_deg: 0}
unknown_obstacles:
  - {center: [2500, -120], a: 250, b: 150, theta_deg: 80}
