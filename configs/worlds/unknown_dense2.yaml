# C31 look-alike: a completely unknown dense world (55 obstacles, overlapping),
# only start and goal known.
# Section V.C vehicle: l = 3 km, R = 10 km, turning radius 0.2 km, range 300 km.
name: unknown_dense2
units: km
bounds: [0, 0, 100, 100]
r_safe: 0.3
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488}
start: [5, 50]
goal: [95, 50]
obstacles: []
unknown_obstacles:
  - {center: [64.51, 47.69], a: 5.16, b: 2.76, theta_deg: 122}
  - {center: [22.83, 90.21], a: 2.14, b: 1.12, theta_deg: 54}
  - {center: [67.23, 25.64], a: 4.07, b: 4.03, theta_deg: 76}
  - {center: [33.39, 9.62], a: 2.36, b: 1.52, theta_deg: 152}
  - {center: [61.37, 58.01], a: 5.14, b: 3.90, theta_deg: 119}
  - {center: [19.92, 66.20], a: 5.48, b: 4.32, theta_deg: 124}
  - {center: [35.17, 11.43], a: 4.99, b: 4.19, theta_deg: 81}
  - {center: [64.38, 58.23], a: 4.20, b: 3.64, theta_deg: 109}
  - {center: [43.09, 11.50], a: 2.82, b: 1.96, theta_deg: 171}
  - {center: [74.58, 26.67], a: 2.29, b: 2.26, theta_deg: 65}
  - {center: [10.62, 43.69], a: 2.87, b: 2.32, theta_deg: 136}
  - {center: [43.96, 60.74], a: 3.59, b: 2.92, theta_deg: 156}
  - {center: [78.65, 50.17], a: 4.36, b: 4.14, theta_deg: 75}
  - {center: [34.65, 60.43], a: 4.45, b: 3.74, theta_deg: 70}
  - {center: [43.26, 79.48], a: 5.43, b: 3.35, theta_deg: 85}
  - {center: [68.96, 63.96], a: 2.92, b: 1.79, theta_deg: 57}
  - {center: [80.96, 63.40], a: 3.09, b: 2.35, theta_deg: 10}
  - {center: [42.98, 81.18], a: 4.19, b: 4.07, theta_deg: 162}
  - {center: [26.61, 49.32], a: 2.78, b: 1.88, theta_deg: 123}
  - {center: [85.99, 13.78], a: 4.70, b: 2.50, theta_deg: 166}
  - {center: [9.05, 19.18], a: 3.67, b: 1.96, theta_deg: 3}
  - {center: [28.14, 15.16], a: 5.31, b: 4.21, theta_deg: 100}
  - {center: [32.35, 71.54], a: 3.36, b: 1.96, theta_deg: 6}
  - {center: [81.38, 18.17], a: 4.83, b: 4.62, theta_deg: 144}
  - {center: [20.18, 40.58], a: 4.44, b: 2.35, theta_deg: 78}
  - {center: [58.64, 28.02], a: 4.34, b: 3.52, theta_deg: 176}
  - {center: [83.82, 75.25], a: 5.13, b: 3.25, theta_deg: 58}
  - {center: [57.76, 37.13], a: 4.94, b: 4.08, theta_deg: 4}
  - {center: [54.13, 61.24], a: 5.19, b: 4.94, theta_deg: 142}
  - {center: [14.24, 89.67], a: 2.02, b: 1.23, theta_deg: 84}
  - {center: [49.08, 53.32], a: 3.34, b: 2.99, theta_deg: 173}
  - {center: [42.33, 60.73], a: 4.16, b: 2.90, theta_deg: 74}
  - {center: [42.35, 68.60], a: 3.81, b: 3.16, theta_deg: 178}
  - {center: [70.86, 41.23], a: 5.31, b: 2.89, theta_deg: 98}
  - {center: [79.00, 85.85], a: 2.22, b: 2.18, theta_deg: 22}
  - {center: [47.30, 78.50], a: 3.27, b: 2.41, theta_deg: 112}
  - {center: [28.58, 20.52], a: 5.07, b: 2.60, theta_deg: 161}
  - {center: [24.25, 69.85], a: 5.00, b: 4.17, theta_deg: 111}
  - {center: [64.94, 89.25], a: 4.57, b: 3.29, theta_deg: 176}
  - {center: [68.81, 21.95], a: 5.18, b: 2.71, theta_deg: 49}
  - {center: [82.32, 39.95], a: 3.87, b: 3.56, theta_deg: 161}
  - {center: [76.03, 47.90], a: 3.68, b: 1.84, theta_deg: 48}
  - {center: [65.02, 90.88], a: 2.49, b: 1.92, theta_deg: 155}
  - {center: [20.71, 68.96], a: 4.45, b: 3.56, theta_deg: 45}
  - {center: [64.13, 30.17], a: 3.69, b: 3.55, theta_deg: 128}
  - {center: [38.26, 64.18], a: 3.26, b: 2.95, theta_deg: 72}
  - {center: [27.60, 84.79], a: 2.24, b: 1.14, theta_deg: 90}
  - {center: [73.38, 82.41], a: 4.78, b: 3.52, theta_deg: 177}
  - {center: [43.95, 30.04], a: 4.33, b: 3.03, theta_deg: 169}
  - {center: [29.66, 11.12], a: 4.94, b: 4.36, theta_deg: 99}
  - {center: [13.53, 40.41], a: 2.73, b: 2.28, theta_deg: 127}
  - {center: [34.17, 45.14], a: 3.48, b: 2.82, theta_deg: 163}
  - {center: [39.24, 69.57], a: 5.11, b: 4.55, theta_deg: 101}
  - {center: [30.76, 51.90], a: 2.61, b: 2.56, theta_deg: 170}
  - {center: [85.97, 45.57], a: 4.36, b: 4.23, theta_deg: 81}
