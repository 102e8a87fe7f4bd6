"""Exceptions shared by every uwv package.

All subclass builtins, so callers may catch ``ValueError`` or ``ArithmeticError`` as usual.
"""

__all__ = ['UWVError', 'ConfigError', 'DimensionError', 'SingularityError', 'SensorError']


class UWVError(Exception):
    """Base class of every error raised by uwv."""


class ConfigError(UWVError, ValueError):
    """A parameter is missing, unknown, of the wrong type, size or sign, or not finite.

    The message always starts with the dotted name of the parameter.
    """


class DimensionError(UWVError, ValueError):
    """An array argument has the wrong shape."""


class SingularityError(UWVError, ArithmeticError):
    """The zyx Euler-angle kinematics are singular (pitch too close to +-90 deg)."""


class SensorError(UWVError, ValueError):
    """A sensor's readings contradict each other (an IMU whose rates do not follow its orientation):
    the sensor, or its driver's conventions, are not what the estimator takes."""
