# A corridor between obstacles: a north-south wall of overlapping ellipses across the map,
# broken only by a 1.5 km-long, ~600 m-wide corridor (about 400 m between the inflated
# walls) between two long ellipses. The direct line from start to goal hits the wall well
# south of the corridor, so the route must find and thread it.
name: corridor
units: m
bounds: [0, 0, 12000, 8000]
r_safe: 50
start: [1000, 1500]
goal: [11000, 2500]
obstacles:
  # southern wall
  - {center: [6000, 400], a: 700, b: 500, theta_deg: 90}
  - {center: [6000, 1300], a: 700, b: 500, theta_deg: 90}
  - {center: [6000, 2200], a: 700, b: 500, theta_deg: 90}
  - {center: [6000, 3100], a: 700, b: 500, theta_deg: 90}
  # the corridor's two sides: long ellipses, 600 m apart (about 400 m once inflated)
  - {center: [6000, 3800], a: 800, b: 200, theta_deg: 0}
  - {center: [6000, 4600], a: 800, b: 200, theta_deg: 0}
  # northern wall
  - {center: [6000, 5300], a: 700, b: 500, theta_deg: 90}
  - {center: [6000, 6200], a: 700, b: 500, theta_deg: 90}
  - {center: [6000, 7100], a: 700, b: 500, theta_deg: 90}
  - {center: [6000, 7900], a: 500, b: 500, theta_deg: 0}
  # a few scattered obstacles on either side
  - {center: [3000, 3000], a: 600, b: 400, theta_deg: 30}
  - {center: [9000, 4500], a: 700, b: 350, theta_deg: -20}
  - {center: [8800, 1600], a: 400, b: 300, theta_deg: 10}
