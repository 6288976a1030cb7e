# C32 look-alike: a completely unknown dense world (60 obstacles),
# only start and goal known.
# Section V.C vehicle: l = 3 km, R = 10 km, turning radius 0.2 km, range 300 km.
name: unknown_dense3
units: km
bounds: [0, 0, 100, 100]
r_safe: 0.3
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488}
start: [10, 90]
goal: [90, 10]
obstacles: []
unknown_obstacles:
  - {center: [39.68, 35.13], a: 2.56, b: 2.01, theta_deg: 124}
  - {center: [64.39, 77.73], a: 5.40, b: 5.31, theta_deg: 83}
  - {center: [20.80, 11.41], a: 3.93, b: 2.77, theta_deg: 42}
  - {center: [8.73, 46.57], a: 4.13, b: 3.93, theta_deg: 146}
  - {center: [13.60, 20.54], a: 5.37, b: 3.12, theta_deg: 59}
  - {center: [80.68, 18.01], a: 4.83, b: 4.15, theta_deg: 168}
  - {center: [29.50, 51.59], a: 2.95, b: 2.39, theta_deg: 169}
  - {center: [49.80, 86.15], a: 3.19, b: 3.17, theta_deg: 89}
  - {center: [32.00, 76.04], a: 3.34, b: 3.04, theta_deg: 51}
  - {center: [40.05, 71.03], a: 3.30, b: 2.90, theta_deg: 30}
  - {center: [79.68, 76.50], a: 2.66, b: 1.48, theta_deg: 144}
  - {center: [10.01, 82.56], a: 2.14, b: 1.21, theta_deg: 42}
  - {center: [37.37, 49.99], a: 3.89, b: 3.20, theta_deg: 117}
  - {center: [81.37, 55.89], a: 3.97, b: 3.70, theta_deg: 98}
  - {center: [22.03, 75.21], a: 5.32, b: 4.88, theta_deg: 57}
  - {center: [73.31, 90.62], a: 3.11, b: 2.77, theta_deg: 124}
  - {center: [13.39, 37.07], a: 4.90, b: 3.84, theta_deg: 87}
  - {center: [25.08, 29.20], a: 3.43, b: 1.75, theta_deg: 60}
  - {center: [58.20, 91.01], a: 2.52, b: 2.20, theta_deg: 166}
  - {center: [61.23, 29.57], a: 2.23, b: 1.20, theta_deg: 61}
  - {center: [45.42, 19.46], a: 3.47, b: 2.83, theta_deg: 134}
  - {center: [56.63, 23.99], a: 3.19, b: 3.18, theta_deg: 174}
  - {center: [73.14, 47.08], a: 2.33, b: 2.11, theta_deg: 88}
  - {center: [56.71, 47.20], a: 2.33, b: 2.17, theta_deg: 30}
  - {center: [9.76, 65.67], a: 3.73, b: 3.51, theta_deg: 117}
  - {center: [63.83, 11.87], a: 4.46, b: 2.50, theta_deg: 166}
  - {center: [69.10, 30.08], a: 2.78, b: 2.44, theta_deg: 129}
  - {center: [29.52, 38.67], a: 2.32, b: 1.31, theta_deg: 52}
  - {center: [41.52, 9.28], a: 4.66, b: 4.55, theta_deg: 13}
  - {center: [32.47, 22.50], a: 4.96, b: 2.73, theta_deg: 71}
  - {center: [23.07, 87.19], a: 2.81, b: 2.04, theta_deg: 36}
  - {center: [28.52, 63.43], a: 2.52, b: 1.74, theta_deg: 50}
  - {center: [91.68, 57.73], a: 2.52, b: 1.34, theta_deg: 114}
  - {center: [75.74, 38.17], a: 2.55, b: 1.98, theta_deg: 108}
  - {center: [49.18, 67.63], a: 2.72, b: 2.45, theta_deg: 71}
  - {center: [62.98, 58.69], a: 3.25, b: 2.26, theta_deg: 135}
  - {center: [85.57, 91.84], a: 3.59, b: 3.39, theta_deg: 88}
  - {center: [50.41, 57.22], a: 3.02, b: 2.62, theta_deg: 153}
  - {center: [41.86, 91.56], a: 3.90, b: 3.54, theta_deg: 148}
  - {center: [83.52, 44.35], a: 2.81, b: 2.52, theta_deg: 52}
  - {center: [52.36, 74.56], a: 2.66, b: 1.77, theta_deg: 161}
  - {center: [80.78, 27.62], a: 3.38, b: 2.03, theta_deg: 141}
  - {center: [91.72, 77.70], a: 5.12, b: 3.36, theta_deg: 159}
  - {center: [29.31, 13.86], a: 3.17, b: 2.03, theta_deg: 59}
  - {center: [60.78, 67.14], a: 4.23, b: 2.77, theta_deg: 81}
  - {center: [41.58, 57.61], a: 2.03, b: 1.37, theta_deg: 1}
  - {center: [89.80, 26.02], a: 3.89, b: 1.98, theta_deg: 137}
  - {center: [12.22, 72.61], a: 2.53, b: 1.70, theta_deg: 132}
  - {center: [52.60, 80.38], a: 2.00, b: 1.96, theta_deg: 90}
  - {center: [91.30, 40.54], a: 3.19, b: 1.99, theta_deg: 3}
  - {center: [30.86, 85.40], a: 3.04, b: 2.95, theta_deg: 68}
  - {center: [53.82, 9.44], a: 2.44, b: 2.11, theta_deg: 69}
  - {center: [86.68, 68.70], a: 2.06, b: 1.37, theta_deg: 155}
  - {center: [62.56, 38.86], a: 2.38, b: 1.54, theta_deg: 30}
  - {center: [51.58, 36.84], a: 3.37, b: 2.01, theta_deg: 84}
  - {center: [68.58, 51.84], a: 3.18, b: 2.30, theta_deg: 22}
  - {center: [41.25, 63.68], a: 2.40, b: 2.14, theta_deg: 129}
  - {center: [71.38, 64.09], a: 4.51, b: 4.19, theta_deg: 150}
  - {center: [13.24, 56.53], a: 2.41, b: 2.23, theta_deg: 154}
  - {center: [66.15, 43.76], a: 2.05, b: 1.51, theta_deg: 73}
