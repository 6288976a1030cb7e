# The demo world (`make demo`): a 6 km x 4 km patch west of Zurich airport, sized for the
# fixed-wing profile (configs/vehicles/fixed_wing.yaml, 200 m minimum turn radius).
# Eight ellipses block the direct line; r_safe adds 50 m to both semi-axes (eq. 1).
name: default
units: m
bounds: [0, 0, 6000, 4000]
r_safe: 50
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488}
start: [300, 2000]
goal: [5700, 2100]
obstacles:
  - {center: [1500, 2000], a: 500, b: 350, theta_deg: 20}
  - {center: [2600, 1300], a: 450, b: 300, theta_deg: -30}
  - {center: [2700, 2800], a: 600, b: 300, theta_deg: 40}
  - {center: [3800, 2050], a: 420, b: 400, theta_deg: 0}
  - {center: [4700, 2900], a: 450, b: 250, theta_deg: -10}
  - {center: [4800, 1200], a: 500, b: 300, theta_deg: 60}
  - {center: [1200, 3300], a: 400, b: 200, theta_deg: 0}
  - {center: [1100, 800], a: 350, b: 250, theta_deg: -20}
