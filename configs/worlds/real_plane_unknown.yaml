# Real ArduPlane SITL world (tests/real_autopilot): completely unknown, five obstacles between
# the SITL home (origin; take-off towards +x) and a goal 4.8 km east, for
# configs/vehicles/fixed_wing_short_sensor.yaml (R = 1.5 km, l = 500 m).
name: real_plane_unknown
units: m
bounds: [-1500, -2000, 6000, 2000]
r_safe: 50
origin: {lat_deg: -35.363262, lon_deg: 149.165237, alt_m: 584}
start: [0, 0]
goal: [4800, 0]
obstacles: []
unknown_obstacles:
  - {center: [1600, -80], a: 250, b: 200, theta_deg: 10}
  - {center: [2500, 550], a: 300, b: 200, theta_deg: -30}
  - {center: [3100, -450], a: 260, b: 240, theta_deg: 0}
  - {center: [3900, 150], a: 200, b: 150, theta_deg: 60}
  - {center: [2100, -1300], a: 300, b: 150, theta_deg: 0}
