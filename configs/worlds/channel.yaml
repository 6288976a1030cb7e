# C29 look-alike: two pop-up obstacles with a narrow channel (1.6 km between the real
# outlines, 1.0 km between the inflated ones) across the route; DETG-TG takes the channel.
# Section V.C vehicle: l = 3 km, R = 10 km, turning radius 0.2 km, range 300 km.
name: channel
units: km
bounds: [0, 0, 100, 100]
r_safe: 0.3
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488}
start: [10, 10]
goal: [90, 90]
obstacles:
  - {center: [51.62, 30.28], a: 3.15, b: 2.37, theta_deg: 23}
  - {center: [39.94, 9.97], a: 3.06, b: 2.13, theta_deg: 43}
  - {center: [90.55, 80.33], a: 5.36, b: 4.34, theta_deg: 114}
  - {center: [69.53, 11.96], a: 4.14, b: 3.25, theta_deg: 101}
  - {center: [27.86, 87.39], a: 3.48, b: 2.89, theta_deg: 157}
  - {center: [78.10, 23.24], a: 4.63, b: 3.81, theta_deg: 33}
  - {center: [81.26, 46.11], a: 5.89, b: 5.87, theta_deg: 55}
  - {center: [14.25, 34.43], a: 4.47, b: 2.49, theta_deg: 93}
unknown_obstacles:
  - {center: [51.06, 48.94], a: 7.00, b: 4.00, theta_deg: 45}
  - {center: [44.27, 55.73], a: 10.00, b: 4.00, theta_deg: 45}
