# Real PX4 SIH quadrotor (tests/real_autopilot/test_px4_fly.py) with
# configs/vehicles/multirotor.yaml (R = 300 m, l = 200 m): a completely unknown world of
# 1.2 km x 0.9 km at PX4's default SITL home; only start and goal are known.
name: real_px4_quad_unknown
units: m
bounds: [-200, -450, 1200, 450]
r_safe: 15
origin: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488}
start: [0, 0]
goal: [1000, 0]
obstacles: []
unknown_obstacles:
  - {center: [220, 10], a: 55, b: 35, theta_deg: 80}
  - {center: [260, -180], a: 60, b: 45, theta_deg: 20}
  - {center: [430, 120], a: 70, b: 40, theta_deg: 150}
  - {center: [520, -60], a: 50, b: 40, theta_deg: 0}
  - {center: [700, 40], a: 65, b: 45, theta_deg: 100}
  - {center: [760, -230], a: 55, b: 50, theta_deg: 40}
  - {center: [880, 180], a: 50, b: 30, theta_deg: 60}
