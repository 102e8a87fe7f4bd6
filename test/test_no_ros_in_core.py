"""The math core never imports rclpy or ROS message packages."""

import subprocess
import sys

CORE_MODULES = [
    'uwv_dynamics', 'uwv_dynamics.model', 'uwv_dynamics.kinematics', 'uwv_dynamics.integrators',
    'uwv_dynamics.paramfile', 'uwv_dynamics.validation', 'uwv_dynamics.small',
    'uwv_observer', 'uwv_observer.agsta_eso',
    'uwv_control', 'uwv_control.laws', 'uwv_control.controllers',
    'uwv_thrusters', 'uwv_thrusters.allocation', 'uwv_thrusters.thruster_model', 'uwv_thrusters.pwm',
    'uwv_control.registry',
    'uwv_estimation', 'uwv_estimation.specs', 'uwv_estimation.estimator',
    'uwv_sim', 'uwv_sim.trajectory', 'uwv_sim.scenarios', 'uwv_sim.plant', 'uwv_sim.runner', 'uwv_sim.batch',
    'uwv_sim.realism', 'uwv_sim.sensors', 'uwv_sim.tune', 'uwv_sim.sensitivity', 'uwv_sim.sweep',
    'uwv_wire.cdr',
    'uwv_analysis', 'uwv_analysis.metrics', 'uwv_analysis.paper_data', 'uwv_analysis.report', 'uwv_analysis.bagio',
    'uwv_analysis.mcapio', 'uwv_analysis.analyze',
    'uwv_bringup', 'uwv_bringup.launch',
]

BLOCKED = ['rclpy', 'rosgraph_msgs', 'nav_msgs', 'geometry_msgs', 'std_msgs', 'sensor_msgs',
           'trajectory_msgs', 'builtin_interfaces']


def test_core_imports_without_ros():
    # A fresh interpreter in which importing any ROS package fails.
    code = (
        'import sys\n'
        f'for m in {BLOCKED!r}: sys.modules[m] = None\n'
        f'import importlib\n'
        f'for m in {CORE_MODULES!r}: importlib.import_module(m)\n'
        f'bad = [m for m in sys.modules if m.split(".")[0] in {BLOCKED!r} and sys.modules[m] is not None]\n'
        'assert not bad, bad\n'
        'print("ok")\n'
    )
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip().endswith('ok')
