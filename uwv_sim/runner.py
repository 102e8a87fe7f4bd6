"""The in-process closed loop: plant, noise, observer, controller, allocator in one process.

Step k (t_k = k T), the same sequence the ROS nodes follow in lockstep:

1. the plant state x(t_k) is measured -> (eta_k, nu_k): by Leonard's sensors (the readings
   published at step k) and the state estimator, or with ``realism.model: ideal`` by adding
   Gaussian noise to the true state;
2. the observer takes (eta_k, nu_k) and the wrench allocated at t_{k-1} (applied over
   [t_{k-1}, t_k)) and gives d_hat_k;
3. the controller takes (eta_k, nu_k), the reference at t_k and d_hat_k and gives tau_eta_k
   and tau_k = J^T tau_eta_k;
4. the allocator maps tau_k to thruster forces f_k (within limits) and their wrench B f_k;
5. the plant integrates [t_k, t_{k+1}) with f_k held (thruster lag, load, sub-steps).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from uwv_analysis.metrics import T1, T2, estimation_metrics, tracking_metrics
from uwv_dynamics.errors import UWVError
from uwv_thrusters.allocation import Allocator

from .plant import SensorNoise, true_disturbance_series
from .scenarios import Case, load_case
from .sensors import LeonardSensors

__all__ = ['SimResult', 'run_case', 'run', 'SimulationError']


class SimulationError(UWVError, RuntimeError):
    """The closed loop went non-finite."""


@dataclass
class SimResult:
    """Time histories of one run; row k is t_k. Units SI, frames as in docs/design.md."""

    scenario: str
    controller: str
    seed: int
    t: np.ndarray  # (N,)
    x_true: np.ndarray  # (N, 12) true [eta, nu]
    eta_meas: np.ndarray  # (N, 6)
    nu_meas: np.ndarray  # (N, 6)
    eta_d: np.ndarray  # (N, 6)
    deta_d: np.ndarray  # (N, 6)
    ddeta_d: np.ndarray  # (N, 6)
    tau_eta: np.ndarray  # (N, 6) controller output, earth-fixed
    tau: np.ndarray  # (N, 6) body wrench demanded
    tau_alloc: np.ndarray  # (N, 6) body wrench of the allocated forces
    f_cmd: np.ndarray  # (N, n) thruster force commands
    f_thrust: np.ndarray  # (N, n) thrust produced at t_k
    d_hat: np.ndarray  # (N, 6) chi_hat, acceleration
    d_hat_force: np.ndarray  # (N, 6) M_eta d_hat [N, N m]
    d_true_force: np.ndarray  # (N, 6) M_eta_hat d, the true disturbance of Eq. (9) [N, N m]
    k1: np.ndarray  # (N, 6)
    k2: np.ndarray  # (N, 6)
    wall_time: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def eta_true(self) -> np.ndarray:
        return self.x_true[:, :6]

    def metrics(self, t1: float = T1, t2: float = T2) -> dict[str, float]:
        """RMSE_z [m], RMSE_psi [deg], INT_z [N s], INT_psi [N m s] (paper Sec. 5.3) from the
        state the vehicle knows (the estimate, /uwv/odom), as the paper could compute them;
        rmse_z_true_m and rmse_psi_true_deg against the true state; and the observer's
        estimation error est_rmse_z_n [N], est_rmse_psi_nm [N m] from t1 on."""
        out = tracking_metrics(self.t, self.eta_meas, self.eta_d, self.tau_eta, t1, t2)
        true = tracking_metrics(self.t, self.eta_true, self.eta_d, self.tau_eta, t1, t2)
        out['rmse_z_true_m'] = true['rmse_z_m']
        out['rmse_psi_true_deg'] = true['rmse_psi_deg']
        out.update(estimation_metrics(self.t, self.d_hat_force, self.d_true_force, t1))
        return out

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        if self.wall_time <= 0.0:
            return math.inf
        return float(self.t.size * (self.t[1] - self.t[0]) / self.wall_time) if self.t.size > 1 else math.inf


def run_case(case: Case) -> SimResult:
    """Run one case closed-loop in this process and return its time histories."""
    sc = case.scenario
    N = sc.steps
    T = sc.control_period
    nthr = case.thrusters.count
    plant = case.make_plant()
    if case.realism.ideal:
        noise = SensorNoise(sc.noise, sc.seed)
        sensors = estimator = None
    else:
        sensors = LeonardSensors(case.sensors, T, sc.seed)
        estimator = case.make_estimator()
    period_ns = int(round(T * 1e9))
    observer = case.make_observer()
    controller = case.make_controller()
    allocator = Allocator(case.thrusters)

    t = np.arange(N) * T
    eta_d, deta_d, ddeta_d = sc.trajectory.sample(t)
    rec = {
        name: np.empty((N, width))
        for name, width in (
            ('x_true', 12), ('eta_meas', 6), ('nu_meas', 6), ('tau_eta', 6), ('tau', 6),
            ('tau_alloc', 6), ('f_cmd', nthr), ('f_thrust', nthr), ('d_hat', 6),
            ('d_hat_force', 6), ('k1', 6), ('k2', 6),
        )
    }
    tau_applied = np.zeros(6)
    w_ext = np.zeros((N, plant.external_wrench().size))  # the scheduled external action of each step
    start = time.perf_counter()
    for k in range(N):
        x = plant.x.copy()
        rec['x_true'][k] = x
        rec['f_thrust'][k] = plant.produced
        w_ext[k] = plant.external_wrench()  # the scheduled wrench of this step (zeros without events)
        if estimator is None:
            eta_m, nu_m = noise.measure(x)
        else:
            eta_m, nu_m = estimator.update(k * period_ns, *sensors.readings(k, x))
        obs = observer.update(eta_m, nu_m, tau_applied, T)
        out = controller.step(eta_m, nu_m, eta_d[k], deta_d[k], ddeta_d[k], obs.d_hat, T)
        f_cmd, tau_alloc = allocator.allocate(out.tau)
        plant.advance(f_cmd, T)
        tau_applied = tau_alloc
        rec['eta_meas'][k] = eta_m
        rec['nu_meas'][k] = nu_m
        rec['tau_eta'][k] = out.tau_eta
        rec['tau'][k] = out.tau
        rec['tau_alloc'][k] = tau_alloc
        rec['f_cmd'][k] = f_cmd
        rec['d_hat'][k] = obs.d_hat
        rec['d_hat_force'][k] = obs.force
        rec['k1'][k] = obs.k1
        rec['k2'][k] = obs.k2
        if k % 100 == 99 and not math.isfinite(float(plant.x.sum())):
            raise SimulationError(
                f'{sc.name}/{case.controller_name}: the plant state became non-finite at t = {t[k]:.3f} s'
            )
    # the true disturbance of step k, against the wrench the observer was told for it (the one
    # allocated at k-1), in one compiled call: the simulator node computes the same per step
    told = np.vstack([np.zeros((1, 6)), rec['tau_alloc'][:-1]])
    rec['d_true_force'] = true_disturbance_series(rec['x_true'], rec['f_thrust'], told,
                                                  np.ascontiguousarray(case.thrusters.matrix), sc.load.as_array(),
                                                  case.realism.tether(), w_ext, case.plant_vehicle.packed,
                                                  case.nominal.packed)
    wall = time.perf_counter() - start
    return SimResult(
        scenario=sc.name,
        controller=case.controller_name,
        seed=sc.seed,
        t=t,
        eta_d=eta_d,
        deta_d=deta_d,
        ddeta_d=ddeta_d,
        wall_time=wall,
        **rec,
    )


def run(scenario: str = 'nominal', controller: str = 'anlpd', **kwargs) -> SimResult:
    """Load a case (see :func:`load_case`) and run it."""
    return run_case(load_case(scenario, controller, **kwargs))
