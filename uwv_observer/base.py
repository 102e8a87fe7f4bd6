"""The observer interface: what every disturbance observer gives the controllers.

An observer is a class, the AGSTA-ESO (``uwv_observer.agsta_eso.AgstaEso``) or a plugin, with

* ``NAME``: its key in the params files. A plugin's gains are the group ``observer.<NAME>``;
  the AGSTA-ESO's are the paper's Table 2 (``observer.abs``) or Table 4 (``observer.anlpd``),
  whichever the controller's ``OBSERVER_SET`` names;
* ``Gains``: a frozen dataclass whose fields are made with ``uwv_dynamics.schema.param`` (key,
  kind, description, unit, bounds, default), from which the observer node declares its ROS
  parameters and the in-process runner validates the params files;
* ``__init__(gains, model)``, ``model`` the packed nominal model (``VehicleParams.packed``:
  ``uwv_dynamics.model.unpack_model`` or ``earth_fixed_form`` read it);
* ``update(eta, nu, tau_applied, dt) -> ObserverOutput``: the measurement at t_k (the estimated
  state, as on ``/uwv/odom``) and the body wrench applied over [t_k-1, t_k) (the allocator's
  output at t_k-1; zeros at the first step), returning the estimate for t_k;
* ``reset()``: back to the initial state;
* ``set_gains(gains)`` (optional): new gains while it runs, its state kept (the base class sets
  ``self.gains``: an observer that reads ``self.gains`` in ``update`` needs nothing more), and
  ``START_ONLY``, the gain keys that cannot change while it runs (initial values), each with
  the reason (``uwv_ros.live``: the observer node's live parameters).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ['Observer', 'ObserverOutput']


class ObserverOutput(NamedTuple):
    d_hat: np.ndarray  # (6,) the lumped disturbance of Eq. (9), earth-fixed acceleration [m/s^2, rad/s^2]
    force: np.ndarray  # (6,) M_eta d_hat, earth-fixed generalized force [N, N m] (/uwv/disturbance_estimate)
    k1: np.ndarray  # (6,) the observer's first gain per DOF (the AGSTA-ESO's adaptive k1; /uwv/observer/gains)
    k2: np.ndarray  # (6,) its second gain per DOF


class Observer:
    """Base class of every disturbance observer (see the module docstring)."""

    NAME = ''
    Gains: type = object
    START_ONLY: dict[str, str] = {}

    def __init__(self, gains, model: np.ndarray) -> None:
        self.gains = gains
        self.model = np.ascontiguousarray(model, dtype=float)
        self.reset()

    def reset(self) -> None:  # noqa: B027 - an observer with no state needs no reset
        pass

    def set_gains(self, gains) -> None:
        """New gains (validated, of ``Gains``) while it runs; the state is kept."""
        self.gains = gains

    def update(self, eta: np.ndarray, nu: np.ndarray, tau_applied: np.ndarray,
               dt: float) -> ObserverOutput:  # pragma: no cover
        raise NotImplementedError
