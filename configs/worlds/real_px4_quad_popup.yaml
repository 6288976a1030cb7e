# Real PX4 SIH quadrotor (tests/real_autopilot/test_px4_fly.py) with
# configs/vehicles/multirotor.yaml (R = 300 m, l = 200 m): origin at PX4's default SITL home,
# one known obstacle and a pop-up across the planned route, sensed in flight.
name: real_px4_quad_popup
units: m
bounds: [-200, -300, 1100, 700]
r_safe: 15
origin: {lat_deg: 47.397742, lon_deg: 8.545594, alt_m: 488}
start: [0, 0]
goal: [900, 300]
obstacles:
  - {center: [300, 60], a: 70, b: 40, theta_deg: 20}
unknown_obstacles:
  - {center: [640, 215], a: 60, b: 35, theta_deg: 110}
