"""State estimation: Leonard's depth sensor and IMU -> the estimated state eta, nu (/uwv/odom).

The vehicle side: the same code runs in the in-process runner and in the ``uwv-estimator``
node, and on a real vehicle the node takes the drivers' topics instead of the simulator's.
"""

# Names are imported on first use (uwv_dynamics._lazy).
from uwv_dynamics._lazy import lazy_exports

_EXPORTS = {
    'DepthSensorSpec': 'specs',
    'ImuSpec': 'specs',
    'SensorSpecs': 'specs',
    'DepthReading': 'specs',
    'ImuReading': 'specs',
    'EstimatorGains': 'estimator',
    'StateEstimator': 'estimator',
    'ImuRateCheck': 'imu_check',
    'GyroBias': 'imu_check',
}
__getattr__, __all__ = lazy_exports(__name__, _EXPORTS)
