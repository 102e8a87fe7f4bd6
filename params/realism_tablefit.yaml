# NOT the default plant: an analysis variant (docs/plant_realism.md section 6). The plant that
# `uwv-sensitivity --search cells` finds: the in-range values, moved together from
# params/realism.yaml, that put the most cells of Tables 5-8 within x2 of the paper (40 of 48
# on seed 1 and as the median of seeds 1-10) while keeping the orderings. It gets there by
# slowing ABS's depth loop everywhere (a 40 ms depth-sensor delay), which moves ABS's
# parametric and load-drop RMSE_z into the band and its nominal one from 5x to 24x the
# paper's 0.1 mm; its least-squares misfit to the 48 cells is worse than the defaults'
# (27.0 against 24.3), and six of the eight moved values sit at an end of their range.
#   uwv-batch --paper --seeds 1-10 --params params/realism_tablefit.yaml
/**:
  ros__parameters:
    realism:
      net_buoyancy_offset: 0.8                              # [N] default 0.4, range -2..+2
      added_mass_scale: [1.2, 1.2, 0.7, 1.2, 1.2, 1.5]        # heave 0.7, yaw 1.5: both range ends (0.7-1.5)
      damping_linear_scale: [1.5, 1.5, 2.25, 1.5, 1.5, 1.5]   # heave 2.25, range 0-3
      damping_quadratic_scale: [1.2, 1.2, 0.5, 1.2, 1.2, 1.2] # heave 0.5: range end (0.5-2)
    thrusters:
      time_constant: 0.04                                   # [s] default 0.05: range end (0.04-0.15)
    sensors:
      depth:
        delay: 0.04                                         # [s] default 0.02: range end (0.01-0.04)
      imu:
        yaw_noise_std: 0.00017                              # [rad] default 5e-5: the paper's bound (section 2)
