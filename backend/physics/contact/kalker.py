"""Kalker's linear creep coefficients C11, C22, C23, C33 and linear creep forces.

Table: Kalker (1990) *Three-dimensional elastic bodies in rolling contact*,
Table E.3 (C11, C22, C23 for ν = 0, 0.25, 0.5), as also tabulated in CONTACT's
``src/m_hertz.f90``. Interpolation as CONTACT does it: linear in
g = min(a/b, b/a) between table rows, then quadratic Lagrange interpolation in ν
of 1/C through ν = 0, 0.25, 0.5. Beyond the table (g < 0.1) Kalker's
asymptotes (Kalker 1990, as coded in CONTACT m_hertz.f90 ``linrol``).

C33 (spin moment from spin) is not in CONTACT. Values used: the commonly
reproduced Kalker table (Kalker 1967 thesis, reprinted e.g. in Garg &
Dukkipati, *Dynamics of Railway Vehicle Systems*, 1984, and Iwnicki (ed.),
*Handbook of Railway Vehicle Dynamics*, 2006); its ν = 0.25 column equals the
commonly reproduced C33 list (Iwnicki 2006). The ν = 0 and ν = 0.5 columns are from the same
table and are PROVISIONAL (not cross-checked against a second source here).
Below g = 0.1, C33 is extrapolated ∝ 1/g for a/b → 0 (the trend of the table,
C33·g ≈ const) and held at its b/a = 0.1 value for b/a → 0: these are
extrapolations, not Kalker asymptotes.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .errors import ContactInputError, check_finite, check_positive

__all__ = [
    "KALKER_TABLE_A_LT_B",
    "KALKER_TABLE_A_GT_B",
    "kalker_coefficients",
    "kalker_coefficients_kernel",
    "kalker_coefficients_tuple",
    "kalker_linear_forces_kernel",
    "kalker_linear_forces",
]

# rows g = 0.1 ... 1.0; columns: C11(ν=0,.25,.5), C22(...), C23(...), C33(...)
KALKER_TABLE_A_LT_B = np.array(
    [
        [2.51, 3.31, 4.85, 2.51, 2.52, 2.53, 0.334, 0.473, 0.731, 6.42, 8.28, 11.7],
        [2.59, 3.37, 4.81, 2.59, 2.63, 2.66, 0.483, 0.603, 0.809, 3.46, 4.27, 5.66],
        [2.68, 3.44, 4.80, 2.68, 2.75, 2.81, 0.607, 0.715, 0.889, 2.49, 2.96, 3.72],
        [2.78, 3.53, 4.82, 2.78, 2.88, 2.98, 0.720, 0.823, 0.977, 2.02, 2.32, 2.77],
        [2.88, 3.62, 4.83, 2.88, 3.01, 3.14, 0.827, 0.929, 1.07, 1.74, 1.93, 2.22],
        [2.98, 3.72, 4.91, 2.98, 3.14, 3.31, 0.930, 1.03, 1.18, 1.56, 1.68, 1.86],
        [3.09, 3.81, 4.97, 3.09, 3.28, 3.48, 1.03, 1.14, 1.29, 1.43, 1.50, 1.60],
        [3.19, 3.91, 5.05, 3.19, 3.41, 3.65, 1.13, 1.25, 1.40, 1.34, 1.37, 1.42],
        [3.29, 4.01, 5.12, 3.29, 3.54, 3.82, 1.23, 1.36, 1.51, 1.27, 1.27, 1.27],
        [3.40, 4.12, 5.20, 3.40, 3.67, 3.98, 1.33, 1.47, 1.63, 1.21, 1.19, 1.16],
    ],
    dtype=np.float64,
)
"""Kalker Table E.3, a/b = 0.1 … 1.0 (C33 columns: see module docstring)."""

# rows b/a = 0.1 ... 1.0 (last row equals a/b = 1)
KALKER_TABLE_A_GT_B = np.array(
    [
        [10.7, 11.7, 12.9, 10.7, 12.8, 16.0, 12.2, 14.6, 18.0, 0.795, 0.526, 0.228],
        [6.96, 7.78, 8.82, 6.96, 8.14, 9.79, 5.72, 6.63, 7.89, 0.828, 0.601, 0.341],
        [5.57, 6.34, 7.34, 5.57, 6.40, 7.51, 3.79, 4.32, 5.01, 0.868, 0.674, 0.446],
        [4.84, 5.57, 6.57, 4.84, 5.48, 6.31, 2.88, 3.24, 3.70, 0.912, 0.747, 0.549],
        [4.37, 5.10, 6.11, 4.37, 4.90, 5.56, 2.35, 2.62, 2.96, 0.958, 0.819, 0.650],
        [4.06, 4.78, 5.80, 4.06, 4.50, 5.04, 2.01, 2.23, 2.50, 1.01, 0.892, 0.751],
        [3.82, 4.54, 5.58, 3.82, 4.21, 4.67, 1.76, 1.95, 2.18, 1.05, 0.965, 0.852],
        [3.65, 4.36, 5.42, 3.65, 3.99, 4.39, 1.58, 1.75, 1.94, 1.10, 1.04, 0.954],
        [3.51, 4.22, 5.30, 3.51, 3.81, 4.16, 1.44, 1.59, 1.77, 1.16, 1.11, 1.06],
        [3.40, 4.12, 5.20, 3.40, 3.67, 3.98, 1.33, 1.47, 1.63, 1.21, 1.19, 1.16],
    ],
    dtype=np.float64,
)
"""Kalker Table E.3, b/a = 0.1 … 1.0 (C33 columns: see module docstring)."""


@njit(cache=True)
def _lagrange_inverse(c0, c25, c50, nu):
    """Quadratic Lagrange interpolation of 1/C through ν = 0, 0.25, 0.5 (CONTACT)."""
    inv = (
        (nu - 0.25) * (nu - 0.5) * 8.0 / c0
        - (nu - 0.5) * nu * 16.0 / c25
        + nu * (nu - 0.25) * 8.0 / c50
    )
    return 1.0 / inv


@njit(cache=True)
def _table_coef(table, irow, fac, icoef, nu):
    col = 3 * icoef
    c0 = (1.0 - fac) * table[irow, col] + fac * table[irow + 1, col]
    c1 = (1.0 - fac) * table[irow, col + 1] + fac * table[irow + 1, col + 1]
    c2 = (1.0 - fac) * table[irow, col + 2] + fac * table[irow + 1, col + 2]
    return _lagrange_inverse(c0, c1, c2, nu)


@njit(cache=True)
def kalker_coefficients_tuple(a_over_b, poisson_ratio, table_lt, table_gt):
    """Compiled Kalker coefficients as a tuple (c11, c22, c23, c33); see :func:`kalker_coefficients`.

    ``table_lt``/``table_gt`` are :data:`KALKER_TABLE_A_LT_B` / ``_A_GT_B``. Allocation-free.
    """
    nu = poisson_ratio
    if a_over_b <= 1.0:
        g = a_over_b
        case = 1
        table = table_lt
    else:
        g = 1.0 / a_over_b
        case = 2
        table = table_gt
    if g < 0.1:
        if case == 1:
            c11 = math.pi**2 / 4.0 / (1.0 - nu)
            c22 = math.pi**2 / 4.0
            c23 = math.pi * math.sqrt(g) / 3.0 / (1.0 - nu) * (1.0 + nu * (math.log(16.0 / g) - 5.0))
            c33 = _lagrange_inverse(table[0, 9], table[0, 10], table[0, 11], nu) * 0.1 / g
        else:
            al = math.log(16.0 / (g * g))
            c11 = 2.0 * math.pi / (al - 2.0 * nu) / g * (1.0 + (3.0 - math.log(4.0)) / (al - 2.0 * nu))
            den = (1.0 - nu) * al + 2.0 * nu
            c22 = 2.0 * math.pi / g * (1.0 + (1.0 - nu) * (3.0 - math.log(4.0)) / den) / den
            c23 = 2.0 * math.pi / 3.0 / g**1.5 / ((1.0 - nu) * al - 2.0 + 4.0 * nu)
            c33 = _lagrange_inverse(table[0, 9], table[0, 10], table[0, 11], nu)
        return c11, c22, c23, c33
    pos = 10.0 * g - 1.0  # 0 at g = 0.1, 9 at g = 1.0
    irow = int(pos)
    if irow > 8:
        irow = 8
    if irow < 0:
        irow = 0
    fac = pos - irow
    return (_table_coef(table, irow, fac, 0, nu), _table_coef(table, irow, fac, 1, nu),
            _table_coef(table, irow, fac, 2, nu), _table_coef(table, irow, fac, 3, nu))


@njit(cache=True)
def kalker_coefficients_kernel(a_over_b, poisson_ratio, table_lt, table_gt):
    """Compiled Kalker coefficients as a float64[4] array (c11, c22, c23, c33)."""
    c = kalker_coefficients_tuple(a_over_b, poisson_ratio, table_lt, table_gt)
    out = np.empty(4)
    out[0] = c[0]
    out[1] = c[1]
    out[2] = c[2]
    out[3] = c[3]
    return out


def kalker_coefficients(a_over_b: float, poisson_ratio: float) -> tuple[float, float, float, float]:
    """Kalker's linear creepage coefficients.

    Parameters
    ----------
    a_over_b : float
        Semi-axis ratio a/b [-] (a along the rolling direction), > 0.
    poisson_ratio : float
        ν [-] in [0, 0.5].

    Returns
    -------
    (c11, c22, c23, c33) : tuple of float  [-]

    Notes
    -----
    Inside the table (0.1 ≤ g ≤ 1, g = min(a/b, b/a)): linear interpolation in g
    of each ν column, then 1/C(ν) = Σ Lᵢ(ν)/C(νᵢ) with the quadratic Lagrange
    basis through νᵢ = 0, 0.25, 0.5. For g < 0.1 Kalker's asymptotes, e.g. for
    a/b → 0: C11 = π²/(4(1−ν)), C22 = π²/4,
    C23 = π√g/(3(1−ν)) (1 + ν(ln(16/g) − 5)).

    References
    ----------
    Kalker (1990), Table E.3; CONTACT ``m_hertz.f90`` (linrol).
    C33: see the module docstring (provisional).
    """
    check_positive("a_over_b", a_over_b, "kalker_coefficients")
    check_finite("poisson_ratio", poisson_ratio, "kalker_coefficients")
    if not (0.0 <= poisson_ratio <= 0.5):
        raise ContactInputError(
            f"poisson_ratio (kalker_coefficients) must be in [0, 0.5]; got {poisson_ratio!r}"
        )
    c = kalker_coefficients_kernel(
        float(a_over_b), float(poisson_ratio), KALKER_TABLE_A_LT_B, KALKER_TABLE_A_GT_B
    )
    return float(c[0]), float(c[1]), float(c[2]), float(c[3])


@njit(cache=True)
def kalker_linear_forces_kernel(a, b, cx, cy, spin, shear_modulus, c11, c22, c23, c33):
    """Kalker linear creep forces.

    Returns
    -------
    (Fx, Fy, Mz) : [N, N, N·m]

    Notes
    -----
    Fx = −G a b C11 ξx; Fy = −G a b C22 ξy − G (ab)^{3/2} C23 φ;
    Mz = G (ab)^{3/2} C23 ξy − G (ab)² C33 φ.
    """
    ab = a * b
    g = shear_modulus
    fx = -g * ab * c11 * cx
    fy = -g * ab * c22 * cy - g * ab**1.5 * c23 * spin
    mz = g * ab**1.5 * c23 * cy - g * ab * ab * c33 * spin
    return fx, fy, mz


def kalker_linear_forces(
    semi_axis_a, semi_axis_b, creepage_longitudinal, creepage_lateral, spin, shear_modulus, poisson_ratio
):
    """Kalker linear creep forces (Fx [N], Fy [N], Mz [N·m]); see the kernel for the equations."""
    c11, c22, c23, c33 = kalker_coefficients(semi_axis_a / semi_axis_b, poisson_ratio)
    return kalker_linear_forces_kernel(
        float(semi_axis_a), float(semi_axis_b), float(creepage_longitudinal), float(creepage_lateral),
        float(spin), float(shear_modulus), c11, c22, c23, c33,
    )
