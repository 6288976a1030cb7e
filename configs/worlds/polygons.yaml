# Building footprints (polygons, metres) around a geodetic origin in Zurich. Each
# footprint is enclosed in its minimum-area ellipse (Algorithm 1, line 1), then grown by
# r_safe = 30 m. Sized for the fixed-wing profile (200 m turns): the blocks are far apart.
name: polygons
units: m
bounds: [0, 0, 4000, 3000]
r_safe: 30
origin: {lat_deg: 47.3769, lon_deg: 8.5417, alt_m: 408}
start: [200, 300]
goal: [3800, 2700]
obstacles:
  - {polygon: [[700, 500], [1100, 500], [1100, 800], [700, 800]]}
  - {polygon: [[1300, 1100], [1700, 1050], [1750, 1350], [1350, 1400]]}
  - {polygon: [[1900, 1500], [2300, 1500], [2300, 1600], [2050, 1600], [2050, 1900], [1900, 1900]]}
  - {polygon: [[2500, 1900], [2850, 1800], [2950, 2100], [2600, 2200]]}
  - {polygon: [[800, 1800], [1200, 1800], [1200, 2100], [800, 2100]]}
  - {polygon: [[2600, 700], [3000, 700], [3100, 1000], [2700, 1100]]}
  - {polygon: [[3100, 2300], [3400, 2300], [3400, 2500], [3100, 2500]]}
  - {polygon: [[1600, 2400], [2000, 2350], [2100, 2600], [1700, 2700]]}
  - {polygon: [[2100, 300], [2300, 250], [2400, 500], [2200, 550]]}
