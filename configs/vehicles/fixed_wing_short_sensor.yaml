# The section V.C fixed wing (configs/vehicles/fixed_wing.yaml) with a short-range sensor,
# for the small demo and SITL worlds: R = 1.5 km, l = 500 m (R >= 2 l, see mission.detg_tg).
type: fixed_wing
cruise_speed_mps: 20
min_turn_radius_m: 200
max_range_m: 300000
min_leg_m: 0
altitude_m: 100
acceptance_radius_m: 50
sensor_range_m: 1500
leg_limit_m: 500
