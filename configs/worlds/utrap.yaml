# A U-trap in front of the start: overlapping circles form a U whose bottom lies between
# the start and the goal and whose mouth opens west, away from the goal. The start sits
# inside the U; the route has to leave through the mouth and go round one arm.
name: utrap
units: km
bounds: [0, 0, 30, 20]
r_safe: 0.1
start: [10, 10]
goal: [26, 10]
obstacles:
  # the bottom of the U (east, between start and goal)
  - {center: [14, 7], a: 0.8, b: 0.8}
  - {center: [14, 8.2], a: 0.8, b: 0.8}
  - {center: [14, 9.4], a: 0.8, b: 0.8}
  - {center: [14, 10.6], a: 0.8, b: 0.8}
  - {center: [14, 11.8], a: 0.8, b: 0.8}
  - {center: [14, 13], a: 0.8, b: 0.8}
  # the northern arm, running west
  - {center: [12.8, 13], a: 0.8, b: 0.8}
  - {center: [11.6, 13], a: 0.8, b: 0.8}
  - {center: [10.4, 13], a: 0.8, b: 0.8}
  - {center: [9.2, 13], a: 0.8, b: 0.8}
  - {center: [8, 13], a: 0.8, b: 0.8}
  # the southern arm, running west
  - {center: [12.8, 7], a: 0.8, b: 0.8}
  - {center: [11.6, 7], a: 0.8, b: 0.8}
  - {center: [10.4, 7], a: 0.8, b: 0.8}
  - {center: [9.2, 7], a: 0.8, b: 0.8}
  - {center: [8, 7], a: 0.8, b: 0.8}
  # beyond the trap
  - {center: [20, 5], a: 2, b: 1.2, theta_deg: 30}
  - {center: [21, 15], a: 1.8, b: 1, theta_deg: -20}
