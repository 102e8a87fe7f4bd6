# The thrusters' ESCs, for uwv-thruster-pwm (run_vehicle.sh --pwm): the force the allocator
# commands -> a pulse width per thruster (uwv_thrusters.pwm). Blue Robotics T200 on a Basic ESC
# at 16 V: 1100-1900 us, 1500 us stop, a dead band of +-0.07 of full command, and the exponents
# of the thrust curve F = F_lim s^p fitted to Blue Robotics' 16 V data (docs/vehicle.md,
# "Thrusters: force to pulse width"; ../shared/reference/vehicle_params.md sections 2.3, 5.1).
# The force limits are thrusters.force_max / force_min (params/vehicle.yaml).
/**:
  ros__parameters:
    esc:
      neutral: 1500.0                  # [us] stop (and the failsafe)
      range: 400.0                     # [us] neutral to full thrust
      dead_band: 0.07                  # fraction of range (T200 16 V: 1472-1528 us)
      exponent_forward: 1.36           # T200 16 V fit, error <= 0.04 kgf at 1600-1900 us
      exponent_reverse: 1.32           # error <= 0.03 kgf at 1100-1400 us
      # per thruster (H1 H2 H3 V1 V2 V3): a positive force along thrusters.directions is the
      # propeller's forward thrust (the stronger: the vertical ones push down forward, as a
      # positively buoyant ROV needs) or its reverse
      positive_force: [forward, forward, forward, forward, forward, forward]
      command_timeout: 0.25            # [s] no command for this long: every ESC at neutral
