# Beyond the paper: the nominal experiment (params/nominal.yaml) with two scheduled events the
# controllers and the observer are not told about (README "Scheduled events"):
#   - a 10 N downward push (a diver, a snagged line), earth-fixed, during the 0.30 m hold, 20-25 s;
#   - vertical thruster V2 fails (produced thrust x 0) in the final 0.20 m hold, from 45 s on.
# Times in s, depth in m (positive down), angles in rad.
#   uwv-batch examples/scenarios/push_and_thruster_fault.yaml abs
#   scripts/run_scenario.sh examples/scenarios/push_and_thruster_fault.yaml abs
/**:
  ros__parameters:
    scenario:
      name: push_and_thruster_fault
      duration: 60.0                   # [s]
      control_period: 0.01             # [s] 100 Hz
      plant_step: 0.001                # [s] plant RK4 sub-step
      seed: 1
      initial_eta: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
      initial_nu: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    plant:
      net_buoyancy_scale: 1.0
    load:
      enabled: false
    events:
      wrench:
        start: [20.0]
        end: [25.0]
        value: [0.0, 0.0, 10.0, 0.0, 0.0, 0.0]   # Fx Fy Fz [N] Mx My Mz [N m], earth-fixed (NED: +z down)
      thruster:
        name: [V2]
        start: [45.0]
        end: [60.0]
        efficiency: [0.0]
    trajectory:
      z:
        times: [0.0, 2.0, 12.0, 32.0, 38.0]
        values: [0.0, 0.0, 0.30, 0.30, 0.20]
      psi:
        times: [0.0, 2.0, 12.0, 32.0, 38.0]
        values: [0.0, 0.0, 1.0471975511965976, 1.0471975511965976, -1.0471975511965976]
