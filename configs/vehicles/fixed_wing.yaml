# The paper's section V.C fixed-wing UAV (SI units).
type: fixed_wing
cruise_speed_mps: 20
min_turn_radius_m: 200
max_range_m: 300000
min_leg_m: 0
altitude_m: 100
acceptance_radius_m: 50
sensor_range_m: 10000
leg_limit_m: 3000
