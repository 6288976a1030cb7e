# C28 look-alike: a long pop-up wall across the middle of the route and a small one near the goal.
# Section V.C vehicle: l = 3 km, R = 10 km, turning radius 0.2 km, range 300 km.
name: popup2
units: km
bounds: [0, 0, 100, 100]
r_safe: 0.3
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488}
start: [5, 50]
goal: [95, 50]
obstacles:
  - {center: [72.32, 10.70], a: 5.48, b: 5.17, theta_deg: 9}
  - {center: [87.87, 52.74], a: 3.65, b: 3.43, theta_deg: 141}
  - {center: [51.66, 60.26], a: 3.70, b: 2.18, theta_deg: 3}
  - {center: [26.63, 58.66], a: 3.02, b: 2.03, theta_deg: 15}
  - {center: [32.68, 89.46], a: 5.07, b: 3.75, theta_deg: 177}
  - {center: [15.20, 36.43], a: 5.65, b: 5.54, theta_deg: 26}
  - {center: [52.17, 87.31], a: 4.16, b: 4.02, theta_deg: 121}
  - {center: [62.77, 55.01], a: 2.96, b: 2.91, theta_deg: 35}
  - {center: [43.17, 33.70], a: 5.53, b: 5.48, theta_deg: 35}
  - {center: [64.36, 76.94], a: 4.34, b: 4.27, theta_deg: 127}
  - {center: [20.89, 72.44], a: 5.63, b: 3.38, theta_deg: 68}
  - {center: [54.98, 41.47], a: 4.77, b: 4.02, theta_deg: 149}
unknown_obstacles:
  - {center: [50.04, 50.02], a: 8.00, b: 4.00, theta_deg: 80}
  - {center: [81.57, 49.61], a: 3.00, b: 1.50, theta_deg: 0}
