# SITL world: a completely unknown dense world (22 obstacles, only start and goal known),
# 9 km x 6 km, for configs/vehicles/fixed_wing_short_sensor.yaml (R = 1.5 km, l = 500 m).
# tests/integration/test_fly_sitl.py flies it through the SITL stub in both flavours.
name: sitl_unknown_dense
units: m
bounds: [0, 0, 9000, 6000]
r_safe: 50
origin: {lat_deg: 47.3977, lon_deg: 8.5456, alt_m: 488}
start: [400, 3000]
goal: [8600, 3000]
obstacles: []
unknown_obstacles:
  - {center: [6320, 1681], a: 469, b: 445, theta_deg: 54}
  - {center: [6620, 4426], a: 556, b: 279, theta_deg: 84}
  - {center: [2882, 2736], a: 356, b: 228, theta_deg: 91}
  - {center: [4598, 2838], a: 265, b: 137, theta_deg: 165}
  - {center: [4479, 1788], a: 470, b: 356, theta_deg: 2}
  - {center: [2219, 1884], a: 251, b: 230, theta_deg: 158}
  - {center: [5422, 4161], a: 428, b: 396, theta_deg: 16}
  - {center: [3704, 5298], a: 303, b: 275, theta_deg: 106}
  - {center: [2069, 4656], a: 556, b: 462, theta_deg: 170}
  - {center: [6983, 2845], a: 334, b: 173, theta_deg: 99}
  - {center: [1366, 2386], a: 363, b: 318, theta_deg: 5}
  - {center: [5541, 2655], a: 293, b: 288, theta_deg: 94}
  - {center: [5356, 5263], a: 487, b: 418, theta_deg: 60}
  - {center: [3916, 4267], a: 314, b: 167, theta_deg: 147}
  - {center: [7243, 824], a: 557, b: 424, theta_deg: 5}
  - {center: [2841, 1500], a: 257, b: 161, theta_deg: 102}
  - {center: [2266, 728], a: 554, b: 524, theta_deg: 117}
  - {center: [5538, 1085], a: 338, b: 246, theta_deg: 69}
  - {center: [7665, 5120], a: 298, b: 166, theta_deg: 42}
  - {center: [1370, 1482], a: 349, b: 342, theta_deg: 30}
  - {center: [2415, 3562], a: 344, b: 309, theta_deg: 73}
  - {center: [4585, 690], a: 463, b: 309, theta_deg: 130}
