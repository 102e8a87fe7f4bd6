# The 12 paper cases x 100 draws, with the plant-realism values drawn over their documented
# physical ranges (docs/plant_realism.md section 1; the sensor noises over the part of their
# range the paper's own RMSE allows, section 2).   uwv-sweep params/sweeps/paper_mc.yaml --out sweeps/paper_mc
scenarios: [nominal, parametric, load_drop]
controllers: [bs, abs, nlpd, anlpd]
seeds: [1]
duration: 60.0
draws: 100
# case_timeout: 600   # [s] each case in a child process killed at this limit: worth setting with a
#                     # plugin law or observer that could hang (a case here takes under 1 s)
vary:
  realism.net_buoyancy_offset: {uniform: [-2.0, 2.0]}          # [N]
  realism.thrust_gain[0]: {uniform: [0.8, 1.1]}
  realism.thrust_gain[1]: {uniform: [0.8, 1.1]}
  realism.thrust_gain[2]: {uniform: [0.8, 1.1]}
  realism.thrust_gain[3]: {uniform: [0.8, 1.1]}
  realism.thrust_gain[4]: {uniform: [0.8, 1.1]}
  realism.thrust_gain[5]: {uniform: [0.8, 1.1]}
  realism.dead_time: {values: [0.0, 0.01, 0.02, 0.03]}         # [s]
  thrusters.time_constant: {uniform: [0.04, 0.15]}             # [s]
  realism.added_mass_scale[2]: {uniform: [0.7, 1.5]}
  realism.added_mass_scale[5]: {uniform: [0.7, 1.5]}
  realism.damping_linear_scale[2]: {uniform: [0.0, 3.0]}
  realism.damping_linear_scale[5]: {uniform: [0.0, 3.0]}
  realism.damping_quadratic_scale[2]: {uniform: [0.5, 2.0]}
  realism.damping_quadratic_scale[5]: {uniform: [0.5, 2.0]}
  sensors.depth.noise_std: {uniform: [0.00016, 0.002]}         # [m]
  sensors.imu.yaw_noise_std: {uniform: [5.0e-6, 1.7e-4]}       # [rad]
