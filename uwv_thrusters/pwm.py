"""Thrust [N] -> ESC pulse width [µs]: what a vehicle's thrusters take instead of the force the
allocator commands (``/uwv/thrusters/cmd``), the ``esc`` params group (``params/esc.yaml``).

An ESC of the Blue Robotics Basic ESC kind takes a pulse of 1100 µs (full reverse) to 1900 µs
(full forward), 1500 µs stop. With the normalised command u = (pulse - neutral) / range, the
T200's bollard thrust at 16 V is (../shared/reference/vehicle_params.md, section 5.1: a
least-squares fit to Blue Robotics' 100-µs points, error <= 0.04 kgf)::

    F = F_lim s^p,  s = (|u| - d) / (1 - d) for |u| > d, else F = 0

with the dead band d = 0.07 of full command (+-28 µs; the data's zero-thrust band is
1472-1528 µs), p = 1.36 forward and 1.32 reverse, and F_lim the thruster's forward or reverse
limit. The command for a force f is its inverse (:meth:`PwmMap.pulses`)::

    u = sign(f) (d + (1 - d) (|f| / F_lim)^(1 / p))

F_lim are the allocator's own limits (``thrusters.force_max`` / ``force_min``), so the full
pulse is the force the allocator believes the thruster has; at another supply voltage set those
(12 V: 36.4 / -28.6 N) and the curve scales with them (the exponents are the 16 V fit's, an
approximation for other voltages). ``esc.positive_force`` says per thruster whether a positive
force along its ``thrusters.directions`` is the propeller's forward thrust (a pulse above
neutral) or its reverse (below): a thruster mounted the other way round, or with its propeller
and motor wires reversed. The simulator's thrusters (``uwv_thrusters.thruster_model``) stand for
a driver that inverts its curve this way, with its errors (gain and dead band) as plant realism.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from uwv_dynamics.errors import ConfigError
from uwv_dynamics.schema import build, param, specs

from .allocation import ThrusterConfig

__all__ = ['EscSpec', 'PwmMap', 'FORWARD', 'REVERSE']

FORWARD, REVERSE = 'forward', 'reverse'


@dataclass(frozen=True)
class EscSpec:
    """The ESCs and their thrust curve (T200 on a Basic ESC at 16 V by default), and the failsafe."""

    positive_force: tuple = param('positive_force', 'strings', 'per thruster, in thrusters.names order: what a '
                                  'positive force along its thrusters.directions is for the propeller, forward (a '
                                  'pulse above neutral) or reverse (below: a thruster mounted the other way round)')
    neutral: float = param('neutral', 'float', 'pulse width of zero thrust (and of the failsafe)', 'us',
                           minimum=0.0, strict_min=True, default=1500.0)
    range: float = param('range', 'float', 'pulse width from neutral to full thrust (1900 - 1500)', 'us',
                         minimum=0.0, strict_min=True, default=400.0)
    dead_band: float = param('dead_band', 'float', 'the ESC dead band around neutral, as a fraction of range '
                             '(the T200 at 16 V: 1472-1528 us, 0.07): a force beyond thrusters.dead_band starts '
                             'just outside it', minimum=0.0, maximum=0.5, default=0.07)
    exponent_forward: float = param('exponent_forward', 'float', 'p of F = F_lim s^p, forward thrust (T200 16 V '
                                    'fit: 1.36)', minimum=0.0, strict_min=True, maximum=5.0, default=1.36)
    exponent_reverse: float = param('exponent_reverse', 'float', 'p of F = F_lim s^p, reverse thrust (T200 16 V '
                                    'fit: 1.32)', minimum=0.0, strict_min=True, maximum=5.0, default=1.32)
    command_timeout: float = param('command_timeout', 'float', 'no /uwv/thrusters/cmd for this long: every ESC at '
                                   'neutral until commands come again', 's', minimum=0.0, strict_min=True,
                                   default=0.25)

    @classmethod
    def from_mapping(cls, d: dict[str, Any] | None, where: str = 'esc') -> EscSpec:
        return build(cls, d or {}, where)

    @staticmethod
    def table():
        """The group's Spec table, for the ROS declarations."""
        return [s for _, s in specs(EscSpec)]


class PwmMap:
    """Forces along the thrusters' directions [N] -> pulse widths [µs, whole], thruster by thruster."""

    def __init__(self, esc: EscSpec, thrusters: ThrusterConfig, where: str = 'esc') -> None:
        n = thrusters.count
        if len(esc.positive_force) != n:
            raise ConfigError(f'{where}.positive_force: expected {n} entries (one per thruster of thrusters.names '
                              f'{list(thrusters.names)}), got {len(esc.positive_force)}')
        bad = [v for v in esc.positive_force if v not in (FORWARD, REVERSE)]
        if bad:
            raise ConfigError(f'{where}.positive_force: expected each entry {FORWARD} or {REVERSE}, got {bad[0]!r}')
        if esc.range > esc.neutral:
            raise ConfigError(f'{where}.range: expected at most esc.neutral ({esc.neutral:g} us): a pulse width '
                              f'cannot be negative, got {esc.range:g}')
        self.esc = esc
        self.names = thrusters.names
        self.force_max = thrusters.force_max.copy()
        self.force_min = thrusters.force_min.copy()
        self.zero_band = thrusters.dead_band  # [N] the allocator's: commands below it give no thrust
        self.sign = np.array([1.0 if v == FORWARD else -1.0 for v in esc.positive_force])
        neutral = round(esc.neutral)
        self.neutral = np.full(n, neutral, dtype=np.uint16)
        self.lowest, self.highest = round(esc.neutral - esc.range), round(esc.neutral + esc.range)

    def pulses(self, force: np.ndarray) -> np.ndarray:
        """Pulse widths [µs] for the forces (each clipped to its limits); ValueError for a force
        that is not finite (the caller sends neutral instead)."""
        f = np.asarray(force, dtype=float)
        if f.shape != self.sign.shape:
            raise ValueError(f'expected {self.sign.size} forces, got {f.size}')
        if not np.all(np.isfinite(f)):
            raise ValueError(f'a force that is not finite: {f.tolist()}')
        esc = self.esc
        d = esc.dead_band
        out = self.neutral.copy()
        for i in range(f.size):
            if abs(f[i]) < self.zero_band or f[i] == 0.0:
                continue
            lim = self.force_max[i] if f[i] > 0.0 else -self.force_min[i]
            # the propeller's sense: forward when the force and its positive_force agree
            forward = (f[i] > 0.0) == (self.sign[i] > 0.0)
            p = esc.exponent_forward if forward else esc.exponent_reverse
            u = d + (1.0 - d) * min(abs(f[i]) / lim, 1.0) ** (1.0 / p)  # the curve's inverse
            width = esc.neutral + (1.0 if forward else -1.0) * esc.range * u
            out[i] = min(max(round(width), self.lowest), self.highest)
        return out

    def thrust(self, pulses: np.ndarray) -> np.ndarray:
        """The curve itself: the force [N, along the thrusters' directions] of pulse widths."""
        esc = self.esc
        d = esc.dead_band
        out = np.zeros(len(pulses))
        for i, width in enumerate(np.asarray(pulses, dtype=float)):
            u = (width - esc.neutral) / esc.range
            if abs(u) <= d:
                continue
            s = (min(abs(u), 1.0) - d) / (1.0 - d)
            forward = u > 0.0
            p = esc.exponent_forward if forward else esc.exponent_reverse
            along = (1.0 if forward else -1.0) * self.sign[i]  # +1: a force along the direction
            lim = self.force_max[i] if along > 0.0 else -self.force_min[i]
            out[i] = math.copysign(lim * s ** p, along)
        return out
