# Real ArduCopter SITL world (tests/real_autopilot): origin at ArduPilot's SITL home (CMAC),
# 600 m east with one known obstacle and one pop-up obstacle across the straight line,
# for configs/vehicles/multirotor.yaml (R = 300 m, l = 200 m).
name: real_copter_popup
units: m
bounds: [-300, -300, 900, 400]
r_safe: 10
origin: {lat_deg: -35.363262, lon_deg: 149.165237, alt_m: 584}
start: [0, 0]
goal: [600, 0]
obstacles:
  - {center: [200, 60], a: 60, b: 40, theta_deg: 0}
unknown_obstacles:
  - {center: [420, -5], a: 40, b: 30, theta_deg: 20}
