"""Fossen's 6-DOF model of a marine craft, paper Eqs. (2)-(3) and (9).

Symbols (Fossen 2021; all in NED/FRD, SI units):

============  =================================================================
eta (6,)      [x y z phi theta psi], world_ned position [m] and zyx Euler angles [rad]
nu (6,)       [u v w p q r], base_link_frd velocities [m/s, rad/s]
tau (6,)      [X Y Z K M N], body wrench [N, N m]
M             M_RB + M_A, rigid-body plus added mass (Fossen Eqs. 3.44, 6.32)
C(nu)         C_RB(nu) + C_A(nu), Coriolis-centripetal, skew form (Fossen Eq. 6.43)
D(nu)         diag(D_lin + D_quad |nu|), linear plus quadratic damping
g(eta)        restoring forces from W, B, r_g, r_b (Fossen Eq. 4.6)
============  =================================================================

Body equation, paper Eq. (2):   M nu_dot + C(nu) nu + D(nu) nu + g(eta) = tau + w_e
Earth-fixed, paper Eq. (3):     M_eta eta_ddot + C_eta eta_dot + D_eta eta_dot + g_eta = tau_eta
    with M_eta = J^-T M J^-1, C_eta = J^-T (C - M J^-1 J_dot) J^-1, D_eta = J^-T D J^-1,
    g_eta = J^-T g, tau_eta = J^-T tau (Fossen Eq. 7.190 ff.).
Regular form, paper Eq. (9):    zeta1_dot = zeta2, zeta2_dot = F_bar + G tau_eta + d
    with G = M_eta^-1 = J M^-1 J^T and F_bar = -G (C_eta eta_dot + D_eta eta_dot + g_eta).
"""

# ruff: noqa: N802, N803, N806
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np

from ._jit import jit, jit_inline
from .errors import ConfigError
from .kinematics import J, J_dot, J_inv, check_theta, eta_rate_trig, skew
from .small import mm, mtv, mv
from .validation import as_float, as_matrix, as_vector, check_keys

__all__ = [
    'VehicleParams',
    'ModelArrays',
    'pack_model',
    'unpack_model',
    'coriolis',
    'coriolis_force',
    'damping',
    'restoring',
    'body_acceleration',
    'state_derivative',
    'earth_fixed_form',
    'regular_form',
    'kinetic_energy',
    'disturbance_from_force',
]


class ModelArrays(NamedTuple):
    """The numbers the compiled kernels need, derived once from :class:`VehicleParams`."""

    M: np.ndarray  # (6, 6) M_RB + M_A
    M_inv: np.ndarray  # (6, 6)
    D_lin: np.ndarray  # (6,) linear damping magnitudes
    D_quad: np.ndarray  # (6,) quadratic damping magnitudes
    W: float  # weight [N]
    B: float  # buoyancy [N]
    r_g: np.ndarray  # (3,) centre of gravity in body frame [m]
    r_b: np.ndarray  # (3,) centre of buoyancy in body frame [m]


# Layout of the packed model vector (one float64 array; cheap to hand to compiled code).
_PACK = (('M', 36), ('M_inv', 36), ('D_lin', 6), ('D_quad', 6), ('W', 1), ('B', 1), ('r_g', 3), ('r_b', 3))
MODEL_SIZE = sum(n for _, n in _PACK)


def pack_model(a: ModelArrays) -> np.ndarray:
    """ModelArrays -> one contiguous float64 vector (see :func:`unpack_model`)."""
    return np.concatenate([np.asarray(getattr(a, k), dtype=float).reshape(-1) for k, _ in _PACK])


@jit_inline
def unpack_model(P: np.ndarray) -> ModelArrays:
    """The packed vector as ModelArrays of views (inside compiled code: no copy)."""
    return ModelArrays(
        P[0:36].reshape((6, 6)),
        P[36:72].reshape((6, 6)),
        P[72:78],
        P[78:84],
        P[84],
        P[85],
        P[86:89],
        P[89:92],
    )


_VEHICLE_KEYS = (
    'mass',
    'gravity',
    'buoyancy',
    'r_g',
    'r_b',
    'inertia',
    'added_mass',
    'damping_linear',
    'damping_quadratic',
)


@dataclass(frozen=True)
class VehicleParams:
    """Validated vehicle parameters (``vehicle.*`` in ``params/vehicle.yaml``).

    Added mass and damping are positive magnitudes (M_A = diag(|X_u_dot|, ...), D = diag(|X_u|
    + |X_u|u|| |u|, ...)); the inertia tensor is about the centre of gravity.
    """

    mass: float
    gravity: float
    buoyancy: float
    r_g: np.ndarray
    r_b: np.ndarray
    inertia: np.ndarray  # (3, 3) about the CG [kg m^2]
    added_mass: np.ndarray  # (6,)
    damping_linear: np.ndarray  # (6,)
    damping_quadratic: np.ndarray  # (6,)
    arrays: ModelArrays = field(init=False, repr=False, compare=False)
    packed: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        w = 'vehicle'
        as_float(self.mass, f'{w}.mass', minimum=0.0, strict_min=True)
        as_float(self.gravity, f'{w}.gravity', minimum=0.0, strict_min=True)
        as_float(self.buoyancy, f'{w}.buoyancy', minimum=0.0)
        as_vector(self.r_g, 3, f'{w}.r_g')
        as_vector(self.r_b, 3, f'{w}.r_b')
        as_vector(self.added_mass, 6, f'{w}.added_mass', minimum=0.0)
        as_vector(self.damping_linear, 6, f'{w}.damping_linear', minimum=0.0)
        as_vector(self.damping_quadratic, 6, f'{w}.damping_quadratic', minimum=0.0)
        I_g = as_matrix(self.inertia, (3, 3), f'{w}.inertia')
        if not np.allclose(I_g, I_g.T, rtol=0.0, atol=1e-12):
            raise ConfigError(f'{w}.inertia: expected a symmetric 3x3 tensor, got {I_g.tolist()}')
        if np.min(np.linalg.eigvalsh(I_g)) <= 0.0:
            raise ConfigError(
                f'{w}.inertia: expected a positive definite tensor, got eigenvalues '
                f'{np.round(np.linalg.eigvalsh(I_g), 6).tolist()}'
            )
        M = self.mass_matrix()
        eig = np.linalg.eigvalsh(M)
        if np.min(eig) <= 0.0:
            raise ConfigError(
                f'{w}: the mass matrix M = M_RB + M_A is not positive definite '
                f'(eigenvalues {np.round(eig, 6).tolist()})'
            )
        arrays = ModelArrays(
            M=M,
            M_inv=np.linalg.inv(M),
            D_lin=np.asarray(self.damping_linear, dtype=float).copy(),
            D_quad=np.asarray(self.damping_quadratic, dtype=float).copy(),
            W=float(self.mass * self.gravity),
            B=float(self.buoyancy),
            r_g=np.asarray(self.r_g, dtype=float).copy(),
            r_b=np.asarray(self.r_b, dtype=float).copy(),
        )
        object.__setattr__(self, 'arrays', arrays)
        object.__setattr__(self, 'packed', pack_model(arrays))

    # -- construction -------------------------------------------------------------------
    @classmethod
    def from_mapping(cls, d: Mapping[str, Any], where: str = 'vehicle') -> VehicleParams:
        """Build from a ``vehicle`` parameter group; unknown keys are errors."""
        check_keys(d, _VEHICLE_KEYS, (), where)
        return cls(
            mass=as_float(d['mass'], f'{where}.mass', minimum=0.0, strict_min=True),
            gravity=as_float(d['gravity'], f'{where}.gravity', minimum=0.0, strict_min=True),
            buoyancy=as_float(d['buoyancy'], f'{where}.buoyancy', minimum=0.0),
            r_g=as_vector(d['r_g'], 3, f'{where}.r_g'),
            r_b=as_vector(d['r_b'], 3, f'{where}.r_b'),
            inertia=_inertia(d['inertia'], f'{where}.inertia'),
            added_mass=as_vector(d['added_mass'], 6, f'{where}.added_mass', minimum=0.0),
            damping_linear=as_vector(d['damping_linear'], 6, f'{where}.damping_linear', minimum=0.0),
            damping_quadratic=as_vector(
                d['damping_quadratic'], 6, f'{where}.damping_quadratic', minimum=0.0
            ),
        )

    def replaced(self, **changes: Any) -> VehicleParams:
        """A copy with some fields changed (validated again)."""
        return replace(self, **changes)

    # -- derived quantities -----------------------------------------------------------
    @property
    def weight(self) -> float:
        """W = m g [N]."""
        return self.mass * self.gravity

    @property
    def net_buoyancy(self) -> float:
        """B - W [N]; positive floats up."""
        return self.buoyancy - self.weight

    def rigid_body_mass(self) -> np.ndarray:
        """M_RB about the body origin (Fossen Eq. 3.44), inertia moved from the CG (Eq. 3.37)."""
        m = self.mass
        x, y, z = (float(v) for v in self.r_g)
        S = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])  # S(r_g), as kinematics.skew
        I_b = np.asarray(self.inertia, dtype=float).reshape(3, 3) - m * S @ S
        M_RB = np.zeros((6, 6))
        M_RB[:3, :3] = m * np.eye(3)
        M_RB[:3, 3:] = -m * S
        M_RB[3:, :3] = m * S
        M_RB[3:, 3:] = I_b
        return M_RB

    def added_mass_matrix(self) -> np.ndarray:
        """M_A = diag(|X_u_dot|, |Y_v_dot|, |Z_w_dot|, |K_p_dot|, |M_q_dot|, |N_r_dot|)."""
        return np.diag(np.asarray(self.added_mass, dtype=float))

    def mass_matrix(self) -> np.ndarray:
        """M = M_RB + M_A (paper Eq. 2)."""
        return self.rigid_body_mass() + self.added_mass_matrix()


def _inertia(value: Any, name: str) -> np.ndarray:
    """Inertia as 3 principal moments or a full 3x3 tensor (9 numbers, row-major)."""
    if hasattr(value, '__len__') and len(value) == 3 and not isinstance(value[0], (list, tuple)):
        return np.diag(as_vector(value, 3, name))
    return as_matrix(value, (3, 3), name)


# ---------------------------------------------------------------------------------------
# Compiled kernels. Inputs are float64 arrays of the documented shapes; nothing is checked
# here (the dataclasses and the nodes check at the boundary).
# ---------------------------------------------------------------------------------------


@jit
def coriolis(M: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """C(nu) from a mass matrix, skew-symmetric form (Fossen Eq. 6.43, "m2c").

    C_RB(nu) + C_A(nu) = coriolis(M_RB + M_A, nu) by linearity, so nu^T C(nu) nu = 0.
    """
    Ms = 0.5 * (M + M.T)
    nu1 = nu[:3].copy()
    nu2 = nu[3:].copy()
    a = mv(Ms[:3, :3], nu1) + mv(Ms[:3, 3:], nu2)
    b = mv(Ms[3:, :3], nu1) + mv(Ms[3:, 3:], nu2)
    C = np.zeros((6, 6))
    Sa = skew(a)
    C[:3, 3:] = -Sa
    C[3:, :3] = -Sa
    C[3:, 3:] = -skew(b)
    return C


@jit
def coriolis_force(M: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """C(nu) nu without forming C (the product of :func:`coriolis` with nu, Fossen Eq. 6.43).

    With a = M11 nu1 + M12 nu2 and b = M21 nu1 + M22 nu2 (M symmetrised):
    C(nu) nu = [nu2 x a; nu1 x a + nu2 x b].
    """
    a0 = a1 = a2 = b0 = b1 = b2 = 0.0
    for j in range(6):
        a0 += 0.5 * (M[0, j] + M[j, 0]) * nu[j]
        a1 += 0.5 * (M[1, j] + M[j, 1]) * nu[j]
        a2 += 0.5 * (M[2, j] + M[j, 2]) * nu[j]
        b0 += 0.5 * (M[3, j] + M[j, 3]) * nu[j]
        b1 += 0.5 * (M[4, j] + M[j, 4]) * nu[j]
        b2 += 0.5 * (M[5, j] + M[j, 5]) * nu[j]
    u, v, w, p, q, r = nu[0], nu[1], nu[2], nu[3], nu[4], nu[5]
    f = np.empty(6)
    f[0] = q * a2 - r * a1
    f[1] = r * a0 - p * a2
    f[2] = p * a1 - q * a0
    f[3] = v * a2 - w * a1 + q * b2 - r * b1
    f[4] = w * a0 - u * a2 + r * b0 - p * b2
    f[5] = u * a1 - v * a0 + p * b1 - q * b0
    return f


@jit
def damping(D_lin: np.ndarray, D_quad: np.ndarray, nu: np.ndarray) -> np.ndarray:
    """D(nu) = diag(D_lin + D_quad |nu|), positive definite for D_lin > 0."""
    return np.diag(D_lin + D_quad * np.abs(nu))


@jit
def restoring_trig(cphi, sphi, cth, sth, W: float, B: float, r_g: np.ndarray, r_b: np.ndarray, g: np.ndarray) -> None:
    """g[:] = g(eta) from the sines and cosines of phi and theta (Fossen Eq. 4.6)."""
    xg, yg, zg = r_g[0], r_g[1], r_g[2]
    xb, yb, zb = r_b[0], r_b[1], r_b[2]
    g[0] = (W - B) * sth
    g[1] = -(W - B) * cth * sphi
    g[2] = -(W - B) * cth * cphi
    g[3] = -(yg * W - yb * B) * cth * cphi + (zg * W - zb * B) * cth * sphi
    g[4] = (zg * W - zb * B) * sth + (xg * W - xb * B) * cth * cphi
    g[5] = -(xg * W - xb * B) * cth * sphi - (yg * W - yb * B) * sth


@jit
def restoring(eta: np.ndarray, W: float, B: float, r_g: np.ndarray, r_b: np.ndarray) -> np.ndarray:
    """g(eta), gravity and buoyancy in the body frame (Fossen Eq. 4.6)."""
    g = np.empty(6)
    restoring_trig(math.cos(eta[3]), math.sin(eta[3]), math.cos(eta[4]), math.sin(eta[4]), W, B, r_g, r_b, g)
    return g


@jit
def _acceleration(nu: np.ndarray, tau: np.ndarray, g: np.ndarray, p: ModelArrays, out: np.ndarray) -> None:
    """out[:6] = M^-1 (tau - C(nu) nu - D(nu) nu - g); ``g`` is overwritten."""
    cf = coriolis_force(p.M, nu)
    for i in range(6):
        g[i] = tau[i] - cf[i] - (p.D_lin[i] + p.D_quad[i] * abs(nu[i])) * nu[i] - g[i]
    for i in range(6):
        s = 0.0
        for j in range(6):
            s += p.M_inv[i, j] * g[j]
        out[i] = s


@jit
def body_acceleration(eta: np.ndarray, nu: np.ndarray, tau: np.ndarray, p: ModelArrays) -> np.ndarray:
    """nu_dot = M^-1 (tau - C(nu) nu - D(nu) nu - g(eta)), paper Eq. (2)."""
    g = restoring(eta, p.W, p.B, p.r_g, p.r_b)
    out = np.empty(6)
    _acceleration(nu, tau, g, p, out)
    return out


@jit
def state_derivative(x: np.ndarray, tau: np.ndarray, p: ModelArrays) -> np.ndarray:
    """x_dot for x = [eta, nu]: [J(eta) nu, nu_dot] (paper Eqs. 1-2)."""
    cth = math.cos(x[4])
    check_theta(cth)
    cphi, sphi, sth = math.cos(x[3]), math.sin(x[3]), math.sin(x[4])
    nu = x[6:12]
    xd = np.empty(12)
    eta_rate_trig(cphi, sphi, cth, sth, math.cos(x[5]), math.sin(x[5]), nu, xd)
    g = np.empty(6)
    restoring_trig(cphi, sphi, cth, sth, p.W, p.B, p.r_g, p.r_b, g)
    _acceleration(nu, tau, g, p, xd[6:])
    return xd


@jit
def earth_fixed_form(eta: np.ndarray, nu: np.ndarray, p: ModelArrays):
    """(M_eta, C_eta, D_eta, g_eta) of paper Eq. (3) at (eta, nu)."""
    Ji = J_inv(eta)
    JiT = Ji.T.copy()
    MJi = mm(p.M, Ji)
    M_eta = mm(JiT, MJi)
    C_eta = mm(JiT, mm(coriolis(p.M, nu) - mm(MJi, J_dot(eta, nu)), Ji))
    D_eta = mm(JiT, mm(damping(p.D_lin, p.D_quad, nu), Ji))
    g_eta = mtv(Ji, restoring(eta, p.W, p.B, p.r_g, p.r_b))
    return M_eta, C_eta, D_eta, g_eta


@jit
def regular_form(eta: np.ndarray, nu: np.ndarray, p: ModelArrays):
    """(F_bar, G) of paper Eq. (9): zeta2_dot = F_bar + G tau_eta + d.

    G = M_eta^-1 = J M^-1 J^T, F_bar = -G (C_eta + D_eta) eta_dot - G g_eta.
    """
    Jm = J(eta)
    eta_dot = mv(Jm, nu)
    M_eta, C_eta, D_eta, g_eta = earth_fixed_form(eta, nu, p)
    G = mm(mm(Jm, p.M_inv), Jm.T.copy())
    F_bar = -mv(G, mv(C_eta + D_eta, eta_dot) + g_eta)
    return F_bar, G


@jit
def kinetic_energy(nu: np.ndarray, M: np.ndarray) -> float:
    """T = 1/2 nu^T M nu [J]."""
    return 0.5 * np.dot(nu, mv(M, nu))


@jit
def disturbance_from_force(eta: np.ndarray, nu: np.ndarray, force: np.ndarray, P: np.ndarray) -> np.ndarray:
    """d_hat = M_eta(eta)^-1 force: the acceleration estimate back from the published force
    (the controller node's side of the force the observer publishes, paper Eq. 3). P: packed model."""
    M_eta, _, _, _ = earth_fixed_form(eta, nu, unpack_model(P))
    return np.linalg.solve(M_eta, force)
