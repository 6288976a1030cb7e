# C27 look-alike: a known world plus two pop-up obstacles across the SETG-TG route.
# Section V.C vehicle: l = 3 km, R = 10 km, turning radius 0.2 km, range 300 km.
name: popup
units: km
bounds: [0, 0, 100, 100]
r_safe: 0.3
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488}
start: [5, 10]
goal: [95, 90]
obstacles:
  - {center: [18.18, 35.18], a: 5.79, b: 3.80, theta_deg: 168}
  - {center: [80.27, 84.19], a: 4.61, b: 2.73, theta_deg: 54}
  - {center: [30.54, 74.31], a: 4.42, b: 3.88, theta_deg: 81}
  - {center: [83.60, 11.49], a: 4.74, b: 3.20, theta_deg: 154}
  - {center: [47.02, 32.71], a: 3.89, b: 2.12, theta_deg: 101}
  - {center: [41.86, 62.37], a: 3.02, b: 3.01, theta_deg: 56}
  - {center: [87.83, 60.29], a: 6.17, b: 5.68, theta_deg: 32}
  - {center: [62.27, 85.25], a: 3.56, b: 1.88, theta_deg: 4}
  - {center: [65.44, 32.52], a: 6.96, b: 4.85, theta_deg: 82}
  - {center: [54.72, 58.88], a: 5.49, b: 4.83, theta_deg: 130}
unknown_obstacles:
  - {center: [38.23, 36.47], a: 4.00, b: 2.40, theta_deg: 40}
  - {center: [69.89, 64.29], a: 5.00, b: 3.00, theta_deg: 40}
