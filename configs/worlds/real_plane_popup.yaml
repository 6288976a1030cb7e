# Real ArduPlane SITL world (tests/real_autopilot): origin at ArduPilot's SITL home (CMAC,
# Canberra; the SITL is started with --home -35.363262,149.165237,584,90, so it takes off
# towards +x), 4 km east with one known obstacle north of the straight line and one pop-up
# obstacle across it, sensed about 1 km after the take-off with
# configs/vehicles/fixed_wing_short_sensor.yaml (R = 1.5 km).
name: real_plane_popup
units: m
bounds: [-1500, -1500, 5500, 1500]
r_safe: 50
origin: {lat_deg: -35.363262, lon_deg: 149.165237, alt_m: 584}
start: [0, 0]
goal: [4000, 0]
obstacles:
  - {center: [1500, 700], a: 300, b: 200, theta_deg: 0}
unknown_obstacles:
  - {center: [2600, 50], a: 250, b: 180, theta_deg: 20}
