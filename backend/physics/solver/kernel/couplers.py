"""Vehicle-end couplers and draft gears between cars (Zhou2023 eq. 24).
"""

from __future__ import annotations

import math

from numba import njit

from ..layout import (
    K_A,
    K_B,
    K_C,
    K_DX0,
    K_K1,
    K_K2,
    K_L0,
    K_PA,
    K_PB,
    K_X0,
)
from .common import (
    FASTMATH,
    SECTION_INLINE,
)
from .frames import _body_point_world, _to_frame


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def coupler_force(dx, dx0, x0cb, k1, k2):
    """Coupler / draft-gear force [N] for elongation dx [m] (Zhou2023 eq. 24), tension positive.

    Notes
    -----
    F = 0 for |Δx| < Δx0; K1(|Δx| − Δx0) for Δx0 ≤ |Δx| ≤ x0CB;
    K1(x0CB − Δx0) + K2(|Δx| − x0CB) beyond; odd in Δx.
    """
    a = abs(dx)
    if a < dx0:
        return 0.0
    if a <= x0cb:
        f = k1 * (a - dx0)
    else:
        f = k1 * (x0cb - dx0) + k2 * (a - x0cb)
    return f if dx > 0.0 else -f


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline=SECTION_INLINE)
def coupler_forces(q, qd, v, body, cpl, frames, record, rec_cpl, acc):
    """Loads of the vehicle-end couplers into ``acc`` (and their forces into ``rec_cpl``).

    Each coupler joins a point of the front car (a) to one of the rear car (b) along the line
    between them: force ``coupler_force(|Δ| − L0) + c · d|Δ|/dt`` (Zhou2023 eq. 24), tension
    positive, on b towards a and its reaction on a.
    """
    ncp = cpl.shape[0]
    for e in range(ncp):
        ia = int(cpl[e, K_A])
        ib = int(cpl[e, K_B])
        oa = 6 * ia
        ob = 6 * ib
        pa0 = cpl[e, K_PA + 0]
        pa1 = cpl[e, K_PA + 1]
        pa2 = cpl[e, K_PA + 2]
        pb0 = cpl[e, K_PB + 0]
        pb1 = cpl[e, K_PB + 1]
        pb2 = cpl[e, K_PB + 2]
        wa0, wa1, wa2, va0, va1, va2 = _body_point_world(frames, body, q, qd, ia, pa0, pa1, pa2, v)
        wb0, wb1, wb2, vb0, vb1, vb2 = _body_point_world(frames, body, q, qd, ib, pb0, pb1, pb2, v)
        # vector from the front car's point (a) to the rear car's point (b)
        d0 = wb0 - wa0
        d1 = wb1 - wa1
        d2 = wb2 - wa2
        dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        if dist < 1e-9:
            dist = 1e-9
        u0 = d0 / dist
        u1 = d1 / dist
        u2 = d2 / dist
        rate = ((vb0 - va0) * u0 + (vb1 - va1) * u1 + (vb2 - va2) * u2)
        fmag = coupler_force(dist - cpl[e, K_L0], cpl[e, K_DX0], cpl[e, K_X0], cpl[e, K_K1], cpl[e, K_K2])
        fmag += cpl[e, K_C] * rate
        if record:
            rec_cpl[e] = fmag
        # tension pulls b towards a: force on b = −fmag u (world)
        fb0, fb1, fb2 = _to_frame(frames, ib, -fmag * u0, -fmag * u1, -fmag * u2)
        fa0, fa1, fa2 = _to_frame(frames, ia, -fmag * u0, -fmag * u1, -fmag * u2)
        acc[ob + 0] += fb0
        acc[ob + 1] += fb1
        acc[ob + 2] += fb2
        acc[ob + 3] += pb1 * fb2 - pb2 * fb1
        acc[ob + 4] += pb2 * fb0 - pb0 * fb2
        acc[ob + 5] += pb0 * fb1 - pb1 * fb0
        acc[oa + 0] -= fa0
        acc[oa + 1] -= fa1
        acc[oa + 2] -= fa2
        acc[oa + 3] -= pa1 * fa2 - pa2 * fa1
        acc[oa + 4] -= pa2 * fa0 - pa0 * fa2
        acc[oa + 5] -= pa0 * fa1 - pa1 * fa0
