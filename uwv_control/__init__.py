"""Depth and yaw (and optionally full 6-DOF) tracking controllers: BS, ABS, NLPD, ANLPD."""

from .controllers import (
    CONTROLLERS,
    DOF_NAMES,
    Backstepping,
    ControlOutput,
    Controller,
    NonlinearPD,
    dof_mask,
    make_controller,
)
from .laws import backstepping_law, nlpd_gain, nonlinear_pd_law, tracking_error

__all__ = [
    'CONTROLLERS',
    'DOF_NAMES',
    'Backstepping',
    'ControlOutput',
    'Controller',
    'NonlinearPD',
    'dof_mask',
    'make_controller',
    'backstepping_law',
    'nlpd_gain',
    'nonlinear_pd_law',
    'tracking_error',
]
