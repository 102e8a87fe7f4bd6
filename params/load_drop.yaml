# Scenario 3, load release and recovery (paper Sec. 5.6): a 1 kg steel block (8.6 N submerged) hangs 0.20 m below the vehicle; the pool floor is at 0.50 m, so the block rests on it whenever the vehicle is deeper than 0.30 m. Depth 0 -> 0.40 m, hold, -> 0.20 m; yaw as nominal.
# Times in s, depth in m (positive down), angles in rad.
/**:
  ros__parameters:
    scenario:
      name: load_drop
      duration: 60.0                   # [s]
      control_period: 0.01             # [s] 100 Hz
      plant_step: 0.001                # [s] plant RK4 sub-step
      seed: 1
      initial_eta: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      initial_nu: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    noise:                             # Gaussian, standard deviation per DOF
      eta_std: [0.001, 0.001, 0.001, 0.0005, 0.0005, 0.0005]   # [m, rad]
      nu_std: [0.002, 0.002, 0.002, 0.001, 0.001, 0.001]       # [m/s, rad/s]
    plant:
      net_buoyancy_scale: 1.0
    load:
      enabled: true
      submerged_weight: 8.6            # [N] 1 kg steel: 9.81 N x (1 - 1000/7850)
      line_length: 0.20                # [m]
      floor_depth: 0.50                # [m]
      contact_width: 0.01              # [m] the weight comes off over +-5 mm around 0.30 m
    trajectory:
      z:
        times: [0.0, 2.0, 12.0, 32.0, 38.0]
        values: [0.0, 0.0, 0.40, 0.40, 0.20]
      psi:
        times: [0.0, 2.0, 12.0, 32.0, 38.0]
        values: [0.0, 0.0, 1.0471975511965976, 1.0471975511965976, -1.0471975511965976]
