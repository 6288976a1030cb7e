# The default demo world (configs/worlds/default.yaml: a 6 km x 4 km patch west of Zurich
# airport) with one pop-up obstacle across the planned route, unknown until sensed.
# `make demo` flies it with configs/vehicles/fixed_wing_short_sensor.yaml (R = 1.5 km).
name: default_popup
units: m
bounds: [0, 0, 6000, 4000]
r_safe: 50
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488}
start: [400, 600]
goal: [5600, 3400]
obstacles:
  - {center: [1500, 1300], a: 600, b: 350, theta_deg: 30}
  - {center: [2600, 2300], a: 500, b: 300, theta_deg: -20}
  - {center: [1400, 3000], a: 450, b: 300, theta_deg: 10}
  - {center: [3300, 900], a: 700, b: 300, theta_deg: 15}
  - {center: [3900, 2600], a: 550, b: 400, theta_deg: 60}
  - {center: [4700, 1500], a: 400, b: 300, theta_deg: -35}
  - {center: [4900, 3300], a: 300, b: 250, theta_deg: 0}
  - {center: [2400, 3600], a: 500, b: 200, theta_deg: 0}
unknown_obstacles:
  - {center: [2950, 1560], a: 320, b: 200, theta_deg: 120}
