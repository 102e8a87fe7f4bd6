# Scenario 1, nominal case (paper Sec. 5.4): depth 0 -> 0.30 m, hold 20 s, -> 0.20 m; yaw 0 -> 60 deg, hold 20 s, -> -60 deg in 6 s.
# Times in s, depth in m (positive down), angles in rad.
/**:
  ros__parameters:
    scenario:
      name: nominal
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
      enabled: false
    trajectory:
      z:
        times: [0.0, 2.0, 12.0, 32.0, 38.0]
        values: [0.0, 0.0, 0.30, 0.30, 0.20]
      psi:
        times: [0.0, 2.0, 12.0, 32.0, 38.0]
        values: [0.0, 0.0, 1.0471975511965976, 1.0471975511965976, -1.0471975511965976]
