# Real PX4 SIH airplane (tests/real_autopilot/test_px4_fly.py) with
# configs/vehicles/fixed_wing_short_sensor.yaml (R = 1.5 km, l = 500 m): a completely unknown
# world of 6 km x 3.6 km at PX4's default SITL home, 20 m AMSL (see real_px4_plane_popup.yaml);
# only start and goal are known.
name: real_px4_plane_unknown
units: m
bounds: [-1000, -1800, 5000, 1800]
r_safe: 50
origin: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 20}
start: [0, 0]
goal: [4200, 0]
obstacles: []
unknown_obstacles:
  - {center: [1200, 60], a: 260, b: 160, theta_deg: 80}
  - {center: [1500, -900], a: 300, b: 220, theta_deg: 20}
  - {center: [2100, 700], a: 280, b: 200, theta_deg: 140}
  - {center: [2500, -250], a: 240, b: 180, theta_deg: 10}
  - {center: [3300, 250], a: 260, b: 170, theta_deg: 100}
  - {center: [3500, -1100], a: 280, b: 240, theta_deg: 40}
  - {center: [600, 1100], a: 250, b: 200, theta_deg: 60}
