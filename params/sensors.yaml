# Leonard's sensors as the vehicle knows them, and the state estimator (uwv_estimation).
# The simulator generates readings with these properties; the estimator (in process and the
# uwv_estimator node) uses them for its filter and, in lockstep, to know which readings belong
# to a control step. Rates and delays: whole numbers of control periods (10 ms).
# Values, ranges and sources: docs/plant_realism.md.
/**:
  ros__parameters:
    sensors:
      depth:                           # MS5837-02BA class pressure sensor (Bar02) at OSR 8192
        rate: 50.0                     # [Hz] one D1 (17.2 ms max at OSR 8192) per reading, D2 rarely; range 25-80
        delay: 0.02                    # [s] range 0.01-0.04 (one conversion, then the link)
        noise_std: 0.00016             # [m] 0.016 mbar RMS (datasheet, OSR 8192); range 0.16 mm-20 mm
        resolution: 1.0                # [Pa] 0.01 mbar output LSB of the 02BA
        water_density: 997.0           # [kg/m^3] fresh water at 25 C
        atmospheric_pressure: 101325.0 # [Pa]
        gravity: 9.81                  # [m/s^2]
        position: [0.0, 0.0, 0.0]      # [m] the pressure port, body FRD from the CG (Leonard's: not published; the CG's depth)
      imu:                             # AHRS (BNO055 / MPU-6000 class)
        rate: 100.0                    # [Hz] range 50-400
        delay: 0.01                    # [s] range 0.005-0.02 (fusion and tether link)
        roll_pitch_noise_std: 5.0e-5   # [rad] 0.003 deg white noise of a fused attitude
        yaw_noise_std: 5.0e-5          # [rad] 0.003 deg; range 0.0003-0.5 deg (docs/plant_realism.md)
        yaw_offset: 0.0                # [rad] heading referenced at the start of each run
        yaw_drift: 2.1e-5              # [rad/s] 0.0012 deg/s: MPU-6050 bias instability 4.3 deg/h
        gyro_noise_density: 8.7e-5     # [rad/s/sqrt(Hz)] 0.005 deg/s/sqrt(Hz) (MPU-6000)
        gyro_bias: [2.0e-4, -1.5e-4, 1.0e-4]   # [rad/s] left after the boot calibration
        mount_rpy: [0.0, 0.0, 0.0]     # [rad] the IMU's FRD axes in the body's (upside down: [3.141592653589793, 0, 0])
        frame_id: base_link_frd        # FRD body axes, orientation to world_ned; the estimator refuses other frames
    estimator:
      accel_std: 2.0                   # [m/s^2] depth filter process noise: the vehicle's peak heave acceleration
      initial_depth: 0.0               # [m] prior before the first pressure reading
      initial_depth_std: 0.05          # [m]
      compensate_delay: true           # bring readings forward over their delay
      check_imu_rates: true            # stop when the gyro's yaw rate does not integrate to the heading's change (docs/vehicle.md)
      tilt_limit: 1.0471975511965976   # [rad] 60 deg: stop at a reading of a roll or pitch beyond (an IMU mounted rotated)
      depth_gate: 10.0                 # [sigma] leave out a pressure reading this far from the prediction (a glitch)
      depth_gate_reset: 5              # readings in a row left out before the depth filter starts again from them
