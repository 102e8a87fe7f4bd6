"""The simulated plant: true vehicle dynamics, thrusters, the hanging load, sensor noise.

State x = [eta (6), nu (6)]. Over one control period the thruster command is held; the plant
advances ``n_sub`` RK4 sub-steps of length h. The produced thrust follows the thruster model
(dead band, limits, first-order lag) and is held within each sub-step; the wrench on the body
is B (e f) plus the hanging block's weight, R(Theta)^T [0, 0, w (1 - c(z))] with c(z) the
fraction of the block resting on the floor (a linear ramp of width ``contact_width`` centred on
the touch-down depth), the tether, and the scheduled external wrench of the scenario's
``events`` (earth-fixed, turned into the body by R^T); e is each thruster's efficiency under the
scheduled faults (1 without).
"""

# ruff: noqa: N802, N803, N806
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from uwv_dynamics._jit import jit, jit_inline
from uwv_dynamics.integrators import make_rk4
from uwv_dynamics.kinematics import J_inv, rotation_zyx, wrap_angle
from uwv_dynamics.model import (
    VehicleParams,
    body_acceleration,
    coriolis_force,
    restoring,
    state_derivative,
    unpack_model,
)
from uwv_dynamics.small import mtv, mv
from uwv_thrusters.allocation import ThrusterConfig
from uwv_thrusters.thruster_model import thrust_curve, thrust_lag_step, thrust_setpoint

from .scenarios import LoadConfig, NoiseConfig

__all__ = ['Plant', 'SensorNoise', 'ThrusterArrays', 'load_force', 'tether_force', 'external_force', 'plant_advance',
           'true_disturbance_force', 'true_disturbance_series']


@jit
def load_force(x: np.ndarray, load: np.ndarray) -> np.ndarray:
    """Body wrench of the hanging block; ``load`` = [weight, touch depth, contact width]."""
    tau = np.zeros(6)
    w = load[0]
    if w == 0.0:
        return tau
    c = (x[2] - load[1]) / load[2] + 0.5
    F = w * (1.0 - min(max(c, 0.0), 1.0))
    # R(Theta)^T [0, 0, F]: the third row of R (Fossen Eq. 2.18) times F.
    cth = math.cos(x[4])
    tau[0] = -math.sin(x[4]) * F
    tau[1] = cth * math.sin(x[3]) * F
    tau[2] = cth * math.cos(x[3]) * F
    return tau


@jit
def tether_force(x: np.ndarray, tether: np.ndarray) -> np.ndarray:
    """Body wrench of the tether; ``tether`` = [drag c, Fx, Fy, Fz (NED), N].

    Drag -c |v| v on the body's translational velocity (c = 1/2 rho Cd d L of the length
    dragged), a steady pull F (earth-fixed, turned into the body by R^T, Fossen Eq. 2.18) and a
    steady yaw torque N.
    """
    tau = np.zeros(6)
    if tether[0] == 0.0 and tether[1] == 0.0 and tether[2] == 0.0 and tether[3] == 0.0 and tether[4] == 0.0:
        return tau
    u, v, w = x[6], x[7], x[8]
    speed = math.sqrt(u * u + v * v + w * w)
    R = rotation_zyx(x[3], x[4], x[5])
    for i in range(3):
        tau[i] = -tether[0] * speed * x[6 + i] + R[0, i] * tether[1] + R[1, i] * tether[2] + R[2, i] * tether[3]
    tau[5] = tether[4]
    return tau


@jit
def external_force(x: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Body wrench of an earth-fixed force and moment ``w`` = [F (3), M (3)] acting at the body
    origin: [R^T F, R^T M] (Fossen Eq. 2.18; a scenario's ``events.wrench``). With 21 entries,
    w[6:15] is G = sum_i r_i F_i^T (row-major) of those forces applied at body-fixed points
    r_i, whose moments about the origin add r_i x (R^T F_i), component a: eps_abc (G R)_bc;
    and w[15:21] a body-fixed wrench, added as it is."""
    tau = np.zeros(6)
    nonzero = False
    for i in range(w.shape[0]):
        if w[i] != 0.0:
            nonzero = True
            break
    if not nonzero:
        return tau
    R = rotation_zyx(x[3], x[4], x[5])
    for i in range(3):
        tau[i] = R[0, i] * w[0] + R[1, i] * w[1] + R[2, i] * w[2]
        tau[3 + i] = R[0, i] * w[3] + R[1, i] * w[4] + R[2, i] * w[5]
    if w.shape[0] >= 15:  # the lever arms: (G R)_bc, then its antisymmetric part
        GR = np.zeros((3, 3))
        for b in range(3):
            for c in range(3):
                GR[b, c] = w[6 + 3 * b] * R[0, c] + w[7 + 3 * b] * R[1, c] + w[8 + 3 * b] * R[2, c]
        tau[3] += GR[1, 2] - GR[2, 1]
        tau[4] += GR[2, 0] - GR[0, 2]
        tau[5] += GR[0, 1] - GR[1, 0]
    if w.shape[0] >= 21:  # the body-fixed wrench
        for i in range(6):
            tau[i] += w[15 + i]
    return tau


@jit_inline
def _plant_rhs(t: float, x: np.ndarray, tau: np.ndarray, p) -> np.ndarray:
    model, load, tether, ext = p
    return state_derivative(x, tau + load_force(x, load) + tether_force(x, tether) + external_force(x, ext), model)


_plant_rk4 = make_rk4(_plant_rhs)


class ThrusterArrays(NamedTuple):
    """What the compiled plant needs of the thrusters (from ``ThrusterConfig``)."""

    B: np.ndarray  # (6, n) configuration matrix: body wrench = B f
    f_min: np.ndarray  # (n,) reverse limits [N]
    f_max: np.ndarray  # (n,) forward limits [N]
    dead_band: float  # [N] commands below this give no thrust
    time_constant: float  # [s] first-order lag
    curve: np.ndarray  # [gain (n), true dead band (n), driver dead band]: uwv_sim.realism.Realism.curve


@jit
def plant_advance(x: np.ndarray, f: np.ndarray, f_cmd: np.ndarray, n_sub: int, h: float, P: np.ndarray,
                  thr: ThrusterArrays, load: np.ndarray, tether: np.ndarray, ext: np.ndarray,
                  eff: np.ndarray) -> None:
    """Advance (x, thrust f) in place over n_sub RK4 sub-steps of h with the command f_cmd held.

    ``P`` is the packed true-plant model (``VehicleParams.packed``), ``load`` the hanging
    block ([weight, touch depth, contact width]), ``tether`` the tether ([drag, F_ned, N]),
    ``ext`` the external earth-fixed wrench and ``eff`` the thrusters' efficiencies over this
    period (scheduled events; zeros and ones without). The set-point is the thruster curve of
    the command; the motors' thrust f is held within each sub-step and then follows the lag;
    the thrusters deliver eff * f.
    """
    s = thrust_curve(thrust_setpoint(f_cmd, thr.f_min, thr.f_max, thr.dead_band), thr.f_min, thr.f_max, thr.curve)
    p = (unpack_model(P), load, tether, ext)
    for _ in range(n_sub):
        tau = mv(thr.B, f * eff)
        x[:] = _plant_rk4(0.0, x, tau, h, p)
        f[:] = thrust_lag_step(f, s, h, thr.time_constant)


@jit
def true_disturbance_force(x: np.ndarray, tau_true: np.ndarray, tau_model: np.ndarray, P_true: np.ndarray,
                           P_nominal: np.ndarray) -> np.ndarray:
    """M_eta_hat d: the true lumped disturbance of paper Eq. (9), as a force (earth-fixed).

    Eq. (9) with the nominal model: zeta2_dot = F_bar_hat + G_hat tau_eta + d, so
        d = eta_ddot_true - F_bar_hat(eta, nu) - J M_hat^-1 tau_model,
    with eta_ddot_true from the true plant under the wrench that really acts (``tau_true``:
    the produced thrust and the hanging load), and ``tau_model`` the body wrench the observer
    is told (the allocator's output). So d holds everything the nominal model leaves out:
    buoyancy and damping mismatch, the load, the thrusters' lag, dead band and limits.
    Multiplied by M_eta_hat and written in body terms (paper Eq. 3, Fossen Eq. 7.190):
        M_eta_hat d = J^-T [M_hat nu_dot_true + C_hat(nu) nu + D_hat(nu) nu + g_hat(eta) - tau_model],
    the quantity and frame of /uwv/disturbance_estimate (test/uwv_sim/test_true_disturbance.py
    checks it against the earth-fixed form).
    """
    eta = x[:6]
    nu = x[6:]
    nu_dot = body_acceleration(eta, nu, tau_true, unpack_model(P_true))
    pn = unpack_model(P_nominal)
    r = mv(pn.M, nu_dot) + coriolis_force(pn.M, nu) + restoring(eta, pn.W, pn.B, pn.r_g, pn.r_b) - tau_model
    for i in range(6):
        r[i] += (pn.D_lin[i] + pn.D_quad[i] * abs(nu[i])) * nu[i]
    return mtv(J_inv(eta), r)


@jit
def true_disturbance_series(X: np.ndarray, F_thrust: np.ndarray, Tau_model: np.ndarray, B: np.ndarray,
                            load: np.ndarray, tether: np.ndarray, W_ext: np.ndarray, P_true: np.ndarray,
                            P_nominal: np.ndarray) -> np.ndarray:
    """:func:`true_disturbance_force` for every row of a run at once (the in-process runner):
    row k takes the state X[k], the produced thrust F_thrust[k], the external earth-fixed
    wrench W_ext[k] and the wrench Tau_model[k] the observer was told for step k."""
    out = np.empty((X.shape[0], 6))
    for k in range(X.shape[0]):
        tau_true = (mv(B, F_thrust[k]) + load_force(X[k], load) + tether_force(X[k], tether)
                    + external_force(X[k], W_ext[k]))
        out[k] = true_disturbance_force(X[k], tau_true, Tau_model[k], P_true, P_nominal)
    return out


class Plant:
    """The true vehicle with its thrusters, load and tether; ``advance(command, T)`` integrates.

    ``realism`` (``uwv_sim.realism.Realism``, default: ideal) gives the thruster curve, the
    tether and the command dead time (``dead_steps`` control periods: the command applied over
    [t_k, t_k+1) is the one sent d periods earlier, zero thrust before the first arrives).
    ``events`` (``uwv_sim.scenarios.EventSchedule``) schedules external wrenches and thruster
    faults over the control periods of ``period`` seconds, counted by ``advance``.
    """

    def __init__(
        self,
        vehicle: VehicleParams,
        thrusters: ThrusterConfig,
        load: LoadConfig,
        plant_step: float,
        eta0: np.ndarray,
        nu0: np.ndarray,
        realism=None,
        dead_steps: int = 0,
        events=None,
        period: float | None = None,
    ) -> None:
        from .realism import Realism

        realism = realism if realism is not None else Realism(model='ideal')
        realism.check_thrusters(thrusters.count)
        self.events = events if events is not None and not events.empty else None
        if self.events is not None:
            self.events.check_thrusters(tuple(thrusters.names))
            if period is None:
                raise ValueError('Plant: scheduled events need the control period')
        self.period = period
        self.k = 0  # the control period advance() integrates next
        # the events of that period, looked up once per period (constant without events)
        self._ext = np.zeros(6)
        self._eff = np.ones(thrusters.count)
        self.vehicle = vehicle
        self.thrusters = thrusters
        self.load = load
        self.realism = realism
        self.plant_step = plant_step
        self._load = load.as_array()
        self._tether = realism.tether()
        self._thr = ThrusterArrays(np.ascontiguousarray(thrusters.matrix), thrusters.force_min, thrusters.force_max,
                                   float(thrusters.dead_band), float(thrusters.time_constant),
                                   realism.curve(thrusters.count))
        self.x = np.concatenate([eta0, nu0]).astype(float)
        self.thrust = np.zeros(thrusters.count)
        self._pipe = [np.zeros(thrusters.count) for _ in range(int(dead_steps))]
        self._schedule()

    @property
    def eta(self) -> np.ndarray:
        return self.x[:6]

    @property
    def nu(self) -> np.ndarray:
        return self.x[6:]

    def _schedule(self) -> None:
        """The scheduled wrench and efficiencies of period k (once per period)."""
        if self.events is not None:
            t = self.k * self.period
            self._ext = self.events.action_at(t)
            self._eff = self.events.efficiency_at(t, tuple(self.thrusters.names))

    def external_wrench(self) -> np.ndarray:
        """The scheduled external action over the period advance() integrates next, as
        :func:`external_force` takes it (6 zeros without events, else
        :meth:`~uwv_sim.scenarios.EventSchedule.action_at`'s 21)."""
        return self._ext

    def efficiency(self) -> np.ndarray:
        """The thrusters' efficiencies over the period advance() integrates next."""
        return self._eff

    @property
    def produced(self) -> np.ndarray:
        """The thrust the thrusters deliver now [N]: the motors' thrust times the efficiency."""
        return self.thrust if self.events is None else self.thrust * self._eff

    def advance(self, command: np.ndarray, period: float) -> None:
        n_sub = max(1, int(round(period / self.plant_step)))
        cmd = np.ascontiguousarray(command, dtype=float)
        if self._pipe:
            self._pipe.append(cmd)
            cmd = self._pipe.pop(0)
        plant_advance(self.x, self.thrust, cmd, n_sub, period / n_sub, self.vehicle.packed, self._thr,
                      self._load, self._tether, self._ext, self._eff)
        self.k += 1
        self._schedule()

    def environment_force(self) -> np.ndarray:
        """Body wrench of the load, the tether and the scheduled wrench at the current state."""
        return (load_force(self.x, self._load) + tether_force(self.x, self._tether)
                + external_force(self.x, self._ext))

    def disturbance_force(self, tau_model: np.ndarray, nominal: VehicleParams) -> np.ndarray:
        """M_eta_hat d at the current state (see :func:`true_disturbance_force`): the produced
        thrust, the load, the tether and the scheduled wrench act on the true plant;
        ``tau_model`` is what the observer is told."""
        tau_true = self._thr.B @ self.produced + self.environment_force()
        return true_disturbance_force(self.x, tau_true, np.ascontiguousarray(tau_model, dtype=float),
                                      self.vehicle.packed, nominal.packed)

    def hanging_weight(self) -> float:
        """The block's weight currently carried by the vehicle [N]."""
        w, z_touch, width = self._load
        c = min(max((self.x[2] - z_touch) / width + 0.5, 0.0), 1.0)
        return float(w * (1.0 - c))


@jit
def _measure(x: np.ndarray, std: np.ndarray, z: np.ndarray):
    y = x + std * z
    eta = y[:6].copy()
    for i in range(3, 6):
        eta[i] = wrap_angle(eta[i])
    return eta, y[6:].copy()


class SensorNoise:
    """Seeded Gaussian noise; ``measure(x)`` returns measured (eta, nu), angles wrapped.

    Call k uses standard normals 12 k ... 12 k + 11 of ``default_rng(seed)``, so the same seed
    gives the same measurements in the in-process runner and in the simulator node. The
    normals are drawn in chunks (the same stream as drawing 12 at a time).
    """

    CHUNK = 512

    def __init__(self, config: NoiseConfig, seed: int) -> None:
        self.std = config.std
        self.rng = np.random.default_rng(seed)
        self._z = np.empty((0, 12))
        self._i = 0

    def measure(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if self._i >= self._z.shape[0]:
            self._z = self.rng.standard_normal((self.CHUNK, 12))
            self._i = 0
        z = self._z[self._i]
        self._i += 1
        return _measure(x, self.std, z)
