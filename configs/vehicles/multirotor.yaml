# A small multirotor (SI units): stops at waypoints, so no turning-radius limit.
type: multirotor
cruise_speed_mps: 10
min_turn_radius_m: 0
max_range_m: 20000
min_leg_m: 0
altitude_m: 40
acceptance_radius_m: 5
sensor_range_m: 300
leg_limit_m: 200
