"""The paper's reported results, Tables 5-8 (Guerrero et al., Ocean Eng. 200 (2020) 107080)."""

from __future__ import annotations

__all__ = ['PAPER', 'PAPER_INT_RATIOS']

# PAPER[scenario][controller] = (RMSE_z [m], RMSE_psi [deg], INT_z [N s], INT_psi [N m s])
PAPER: dict[str, dict[str, tuple[float, float, float, float]]] = {
    'nominal': {
        'bs': (0.0043, 0.1041, 546.0, 33.0),
        'abs': (0.0001, 0.1071, 557.0, 28.0),
        'nlpd': (0.0023, 0.0265, 567.0, 25.0),
        'anlpd': (0.0007, 0.0099, 557.0, 29.0),
    },
    'parametric': {
        'bs': (0.0530, 0.4891, 1064.0, 48.0),
        'abs': (0.0031, 0.1487, 1077.0, 48.0),
        'nlpd': (0.0374, 0.3371, 1099.0, 51.0),
        'anlpd': (0.0018, 0.4068, 1054.0, 52.0),
    },
    'load_drop': {
        'bs': (0.0476, 0.1210, 373.0, 28.0),
        'abs': (0.0053, 0.0661, 361.0, 27.0),
        'nlpd': (0.0522, 0.0571, 361.0, 32.0),
        'anlpd': (0.0079, 0.0170, 405.0, 35.0),
    },
}

# The INT ratios the paper quotes in Secs. 5.4-5.6, as (numerator, denominator, value).
PAPER_INT_RATIOS: dict[str, dict[str, tuple[str, str, float]]] = {
    'nominal': {
        'bs_z': ('abs', 'bs', 1.02),
        'bs_psi': ('bs', 'abs', 1.18),
        'nlpd_z': ('nlpd', 'anlpd', 1.02),
        'nlpd_psi': ('anlpd', 'nlpd', 1.16),
    },
    'parametric': {
        'bs_z': ('abs', 'bs', 1.01),
        'bs_psi': ('abs', 'bs', 1.0),
        'nlpd_z': ('nlpd', 'anlpd', 1.04),
        'nlpd_psi': ('anlpd', 'nlpd', 1.02),
    },
    'load_drop': {
        'bs_z': ('bs', 'abs', 1.03),
        'bs_psi': ('bs', 'abs', 1.03),
        'nlpd_z': ('anlpd', 'nlpd', 1.12),
        'nlpd_psi': ('anlpd', 'nlpd', 1.09),
    },
}
