# SITL world: a narrow channel between two pop-up obstacles across the route (300 m between
# the real outlines, 200 m between the inflated ones). DETG-TG takes the channel, as in the
# paper's Fig. 9(c)-(d). For configs/vehicles/fixed_wing_short_sensor.yaml (R = 1.5 km).
name: sitl_channel
units: m
bounds: [0, 0, 9000, 5500]
r_safe: 50
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488}
start: [500, 2500]
goal: [8500, 2500]
obstacles:
  - {center: [2000, 4200], a: 600, b: 400, theta_deg: 20}
  - {center: [6500, 700], a: 700, b: 350, theta_deg: -15}
  - {center: [7000, 4300], a: 500, b: 400, theta_deg: 70}
unknown_obstacles:
  - {center: [4300, 2300], a: 700, b: 500, theta_deg: 0}
  - {center: [4300, 3550], a: 1100, b: 450, theta_deg: 0}
