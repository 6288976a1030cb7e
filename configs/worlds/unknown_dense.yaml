# C30 look-alike: a completely unknown dense world (45 obstacles),
# only start and goal known.
# Section V.C vehicle: l = 3 km, R = 10 km, turning radius 0.2 km, range 300 km.
name: unknown_dense
units: km
bounds: [0, 0, 100, 100]
r_safe: 0.3
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488}
start: [5, 5]
goal: [95, 95]
obstacles: []
unknown_obstacles:
  - {center: [15.75, 57.78], a: 2.83, b: 2.02, theta_deg: 141}
  - {center: [17.20, 41.50], a: 5.04, b: 3.34, theta_deg: 106}
  - {center: [83.79, 40.85], a: 2.88, b: 2.36, theta_deg: 86}
  - {center: [70.47, 50.58], a: 4.69, b: 3.77, theta_deg: 159}
  - {center: [15.92, 89.09], a: 2.54, b: 2.03, theta_deg: 78}
  - {center: [86.03, 27.73], a: 2.43, b: 2.31, theta_deg: 58}
  - {center: [48.06, 32.73], a: 2.64, b: 1.84, theta_deg: 59}
  - {center: [61.14, 64.77], a: 4.89, b: 4.66, theta_deg: 54}
  - {center: [29.93, 87.09], a: 2.57, b: 2.51, theta_deg: 144}
  - {center: [42.86, 45.21], a: 5.14, b: 3.57, theta_deg: 31}
  - {center: [61.69, 28.08], a: 3.52, b: 1.97, theta_deg: 82}
  - {center: [74.69, 91.90], a: 3.95, b: 2.63, theta_deg: 173}
  - {center: [35.81, 55.69], a: 3.59, b: 2.62, theta_deg: 66}
  - {center: [63.68, 91.27], a: 3.36, b: 2.65, theta_deg: 53}
  - {center: [26.62, 51.51], a: 2.53, b: 1.80, theta_deg: 44}
  - {center: [41.45, 88.00], a: 3.48, b: 3.32, theta_deg: 59}
  - {center: [49.07, 82.55], a: 2.15, b: 1.13, theta_deg: 42}
  - {center: [24.65, 9.34], a: 2.76, b: 2.70, theta_deg: 163}
  - {center: [43.45, 62.58], a: 5.16, b: 2.70, theta_deg: 4}
  - {center: [44.69, 12.23], a: 2.33, b: 2.07, theta_deg: 92}
  - {center: [64.23, 16.68], a: 2.52, b: 1.53, theta_deg: 89}
  - {center: [12.46, 82.89], a: 2.73, b: 2.11, theta_deg: 156}
  - {center: [30.13, 27.69], a: 4.34, b: 2.42, theta_deg: 55}
  - {center: [36.90, 9.63], a: 3.54, b: 2.71, theta_deg: 164}
  - {center: [89.29, 12.60], a: 4.28, b: 3.52, theta_deg: 24}
  - {center: [76.18, 61.97], a: 5.47, b: 3.73, theta_deg: 48}
  - {center: [50.31, 22.88], a: 2.80, b: 2.45, theta_deg: 68}
  - {center: [71.28, 17.05], a: 2.54, b: 1.56, theta_deg: 39}
  - {center: [9.18, 74.98], a: 4.48, b: 2.92, theta_deg: 4}
  - {center: [9.23, 51.83], a: 2.60, b: 1.45, theta_deg: 124}
  - {center: [88.78, 55.08], a: 2.90, b: 2.57, theta_deg: 158}
  - {center: [33.28, 38.21], a: 3.23, b: 2.04, theta_deg: 144}
  - {center: [9.07, 11.41], a: 3.76, b: 2.74, theta_deg: 101}
  - {center: [56.92, 77.23], a: 3.72, b: 3.16, theta_deg: 125}
  - {center: [87.90, 82.68], a: 2.42, b: 2.10, theta_deg: 114}
  - {center: [71.19, 72.80], a: 2.19, b: 1.51, theta_deg: 31}
  - {center: [35.17, 76.70], a: 2.49, b: 2.44, theta_deg: 156}
  - {center: [79.11, 74.98], a: 2.55, b: 1.65, theta_deg: 176}
  - {center: [22.21, 69.32], a: 3.46, b: 2.22, theta_deg: 117}
  - {center: [90.06, 67.40], a: 2.69, b: 1.85, theta_deg: 8}
  - {center: [55.54, 36.62], a: 3.94, b: 3.60, theta_deg: 170}
  - {center: [39.47, 24.83], a: 3.91, b: 2.80, theta_deg: 102}
  - {center: [8.32, 33.92], a: 2.80, b: 1.99, theta_deg: 83}
  - {center: [66.63, 38.11], a: 3.50, b: 2.47, theta_deg: 175}
  - {center: [59.35, 51.02], a: 3.27, b: 2.74, theta_deg: 128}
