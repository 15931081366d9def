"""Spring–damper connections between bodies (primary and secondary suspension).
"""

from __future__ import annotations

from numba import njit

from ..layout import (
    B_Z0,
    C_A,
    C_B,
    C_C,
    C_CR,
    C_F0,
    C_K,
    C_KR,
    C_PA,
    C_PB,
)
from .common import (
    F_CANT,
    F_CURV,
    F_DCANT,
    F_H,
    FASTMATH,
    SECTION_INLINE,
)
from .frames import _pair_transform


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _rotational(e, conn, q, qd, oa, ob, fr, ia, ib, v, acc):
    """Rotational spring-damper of connection e (relative rotation incl. the frames' heading/cant)."""
    # rotational spring-dampers (relative rotation incl. the frames' heading/cant difference)
    kr0 = conn[e, C_KR + 0]
    kr1 = conn[e, C_KR + 1]
    kr2 = conn[e, C_KR + 2]
    cr0 = conn[e, C_CR + 0]
    cr1 = conn[e, C_CR + 1]
    cr2 = conn[e, C_CR + 2]
    if kr0 != 0.0 or kr1 != 0.0 or kr2 != 0.0 or cr0 != 0.0 or cr1 != 0.0 or cr2 != 0.0:
        if oa >= 0:
            dth0 = q[ob + 3] - q[oa + 3] + (fr[ib, F_CANT] - fr[ia, F_CANT])
            dth1 = q[ob + 4] - q[oa + 4]
            dth2 = q[ob + 5] - q[oa + 5] + (fr[ib, F_H] - fr[ia, F_H])
            dw0 = qd[ob + 3] - qd[oa + 3] + v * (fr[ib, F_DCANT] - fr[ia, F_DCANT])
            dw1 = qd[ob + 4] - qd[oa + 4]
            dw2 = qd[ob + 5] - qd[oa + 5] + v * (fr[ib, F_CURV] - fr[ia, F_CURV])
        else:
            dth0 = q[ob + 3]
            dth1 = q[ob + 4]
            dth2 = q[ob + 5]
            dw0 = qd[ob + 3]
            dw1 = qd[ob + 4]
            dw2 = qd[ob + 5]
        m0 = -kr0 * dth0 - cr0 * dw0
        m1 = -kr1 * dth1 - cr1 * dw1
        m2 = -kr2 * dth2 - cr2 * dw2
        acc[ob + 3] += m0
        acc[ob + 4] += m1
        acc[ob + 5] += m2
        if oa >= 0:
            acc[oa + 3] -= m0
            acc[oa + 4] -= m1
            acc[oa + 5] -= m2


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline=SECTION_INLINE)
def suspension_forces(q, qd, v, body, conn, frames, work, acc):
    """Loads of every spring–damper connection (primary and secondary suspension) into ``acc``.

    The deflection of a connection is taken between its two attachment points in world
    coordinates and expressed in the frame of end a (:func:`_pair_transform`), so the geometric
    offsets of a curve (car body on the chord, bogie yaw against the body) enter exactly; force
    ``f = −K Δ − C Δ̇ + F0`` on end b and its reaction on end a (end a < 0: the ground), plus the
    rotational spring–dampers of :func:`_rotational`. ``work`` holds the pair transform (rows
    14–21), reused while consecutive connections join the same two bodies.
    """
    # (scalars and 2-D indexing only: array views in the loop cost a reference count each)
    nc = conn.shape[0]
    last_a = -99
    last_b = -99
    for e in range(nc):
        ia = int(conn[e, C_A])
        ib = int(conn[e, C_B])
        ob = 6 * ib
        if ia >= 0:
            ja = ia
            oa = 6 * ia
            z0a = body[ia, B_Z0]
        else:
            ja = ib
            oa = -1
            z0a = 0.0
        k0 = conn[e, C_K + 0]
        k1 = conn[e, C_K + 1]
        k2 = conn[e, C_K + 2]
        c0 = conn[e, C_C + 0]
        c1 = conn[e, C_C + 1]
        c2 = conn[e, C_C + 2]
        f00 = conn[e, C_F0 + 0]
        f01 = conn[e, C_F0 + 1]
        f02 = conn[e, C_F0 + 2]
        translational = (k0 != 0.0 or k1 != 0.0 or k2 != 0.0 or c0 != 0.0 or c1 != 0.0 or c2 != 0.0
                         or f00 != 0.0 or f01 != 0.0 or f02 != 0.0)
        if not translational:
            _rotational(e, conn, q, qd, oa, ob, frames, ja, ib, v, acc)
            continue
        if ja != last_a or ib != last_b:
            _pair_transform(frames, ja, ib, v, work)
            last_a = ja
            last_b = ib
        # end a: local position and rate (frame a), end b (frame b)
        pa0 = conn[e, C_PA + 0]
        pa1 = conn[e, C_PA + 1]
        pa2 = conn[e, C_PA + 2]
        pb0 = conn[e, C_PB + 0]
        pb1 = conn[e, C_PB + 1]
        pb2 = conn[e, C_PB + 2]
        if oa >= 0:
            th0 = q[oa + 3]
            th1 = q[oa + 4]
            th2 = q[oa + 5]
            wa0 = pa0 + q[oa + 0] + (th1 * pa2 - th2 * pa1)
            wa1 = pa1 + q[oa + 1] + (th2 * pa0 - th0 * pa2)
            wa2 = z0a + pa2 + q[oa + 2] + (th0 * pa1 - th1 * pa0)
            w0 = qd[oa + 3]
            w1 = qd[oa + 4]
            w2 = qd[oa + 5]
            va0 = qd[oa + 0] + (w1 * pa2 - w2 * pa1)
            va1 = qd[oa + 1] + (w2 * pa0 - w0 * pa2)
            va2 = qd[oa + 2] + (w0 * pa1 - w1 * pa0)
        else:
            wa0 = pa0
            wa1 = pa1
            wa2 = pa2
            va0 = 0.0
            va1 = 0.0
            va2 = 0.0
        th0 = q[ob + 3]
        th1 = q[ob + 4]
        th2 = q[ob + 5]
        z0b = body[ib, B_Z0]
        wb0 = pb0 + q[ob + 0] + (th1 * pb2 - th2 * pb1)
        wb1 = pb1 + q[ob + 1] + (th2 * pb0 - th0 * pb2)
        wb2 = z0b + pb2 + q[ob + 2] + (th0 * pb1 - th1 * pb0)
        w0 = qd[ob + 3]
        w1 = qd[ob + 4]
        w2 = qd[ob + 5]
        vb0 = qd[ob + 0] + (w1 * pb2 - w2 * pb1)
        vb1 = qd[ob + 1] + (w2 * pb0 - w0 * pb2)
        vb2 = qd[ob + 2] + (w0 * pb1 - w1 * pb0)
        # Δ = D + T l_b − l_a ;  Δ̇ = E + U l_b + T l̇_b − l̇_a   (frame a; see _pair_transform)
        d0 = work[14, 0] + work[16, 0] * wb0 + work[16, 1] * wb1 + work[16, 2] * wb2 - wa0
        d1 = work[14, 1] + work[17, 0] * wb0 + work[17, 1] * wb1 + work[17, 2] * wb2 - wa1
        d2 = work[14, 2] + work[18, 0] * wb0 + work[18, 1] * wb1 + work[18, 2] * wb2 - wa2
        e0 = (work[15, 0] + work[19, 0] * wb0 + work[19, 1] * wb1 + work[19, 2] * wb2
              + work[16, 0] * vb0 + work[16, 1] * vb1 + work[16, 2] * vb2 - va0)
        e1 = (work[15, 1] + work[20, 0] * wb0 + work[20, 1] * wb1 + work[20, 2] * wb2
              + work[17, 0] * vb0 + work[17, 1] * vb1 + work[17, 2] * vb2 - va1)
        e2 = (work[15, 2] + work[21, 0] * wb0 + work[21, 1] * wb1 + work[21, 2] * wb2
              + work[18, 0] * vb0 + work[18, 1] * vb1 + work[18, 2] * vb2 - va2)
        # force on b in frame a
        fa0 = -k0 * d0 - c0 * e0 + f00
        fa1 = -k1 * d1 - c1 * e1 + f01
        fa2 = -k2 * d2 - c2 * e2 + f02
        # rotate to frame b: fb = Tᵀ fa  (T = R_aᵀ R_b)
        fb0 = work[16, 0] * fa0 + work[17, 0] * fa1 + work[18, 0] * fa2
        fb1 = work[16, 1] * fa0 + work[17, 1] * fa1 + work[18, 1] * fa2
        fb2 = work[16, 2] * fa0 + work[17, 2] * fa1 + work[18, 2] * fa2
        acc[ob + 0] += fb0
        acc[ob + 1] += fb1
        acc[ob + 2] += fb2
        acc[ob + 3] += pb1 * fb2 - pb2 * fb1
        acc[ob + 4] += pb2 * fb0 - pb0 * fb2
        acc[ob + 5] += pb0 * fb1 - pb1 * fb0
        if oa >= 0:
            acc[oa + 0] -= fa0
            acc[oa + 1] -= fa1
            acc[oa + 2] -= fa2
            acc[oa + 3] -= pa1 * fa2 - pa2 * fa1
            acc[oa + 4] -= pa2 * fa0 - pa0 * fa2
            acc[oa + 5] -= pa0 * fa1 - pa1 * fa0
        _rotational(e, conn, q, qd, oa, ob, frames, ja, ib, v, acc)
