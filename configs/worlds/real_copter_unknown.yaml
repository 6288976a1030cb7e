# Real ArduCopter SITL world (tests/real_autopilot): completely unknown, four obstacles
# between the SITL home (origin) and a goal 800 m east, for configs/vehicles/multirotor.yaml
# (R = 300 m, l = 200 m).
name: real_copter_unknown
units: m
bounds: [-300, -400, 1100, 400]
r_safe: 10
origin: {lat_deg: -35.363262, lon_deg: 149.165237, alt_m: 584}
start: [0, 0]
goal: [800, 0]
obstacles: []
unknown_obstacles:
  - {center: [200, 15], a: 40, b: 30, theta_deg: 0}
  - {center: [400, -30], a: 50, b: 30, theta_deg: 30}
  - {center: [600, 35], a: 40, b: 40, theta_deg: 0}
  - {center: [450, 130], a: 40, b: 30, theta_deg: 0}
