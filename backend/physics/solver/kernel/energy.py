"""Mechanical energy of the model (verification of the integrator).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..layout import (
    B_IX,
    B_IY,
    B_IZ,
    B_MASS,
    B_OFFSET,
    B_Z0,
    C_A,
    C_B,
    C_F0,
    C_K,
    C_KR,
    C_PA,
    C_PB,
    CP_CONTACT_ANGLE,
    CP_HERTZ_G,
    CP_K_LINEAR,
    CP_NORMAL,
    G_GRAVITY,
    R_F0Z,
    R_KY,
    R_KZ,
    R_MASS,
    R_RIGID,
    W_BODY,
    W_E,
    W_R0,
)
from .common import (
    F_R,
    NFRAME,
)
from .frames import _to_frame, _world_point, fill_frame


@njit(cache=True)
def mechanical_energy(q, qd, s_ref, body, conn, ws, rail, cp, line, line_s0, line_ds, gp):
    """Kinetic + potential energy [J] of the model (verification of the integrator).

    Notes
    -----
    T = ½ Σ m ẋ² + ½ Σ I θ̇² (the pitch rate is the spin perturbation, the nominal spin
    energy being constant); V = Σ (½ Δᵀ K Δ − F0·Δ + ½ Δθᵀ K_r Δθ) over the connections,
    − Σ m g z_world (z down), rail supports ½ k y² + ½ k z² − F0 z, and the Hertzian
    contact energy (2/5) N_v p (linear law: ½ N_v p), N_v = N cos δ, p the vertical
    penetration. Valid for the conical model on straight, level track without LIM
    attraction (the cases where the model is conservative once damping and creep are off).
    """
    nb = body.shape[0]
    nws = ws.shape[0]
    nbd = 6 * nb
    g = gp[G_GRAVITY]
    frames = np.zeros((nb, NFRAME))
    for i in range(nb):
        fill_frame(line, line_s0, line_ds, s_ref + body[i, B_OFFSET], frames, i)
    e_kin = 0.0
    e_pot = 0.0
    for i in range(nb):
        o = 6 * i
        m = body[i, B_MASS]
        e_kin += 0.5 * m * (qd[o] ** 2 + qd[o + 1] ** 2 + qd[o + 2] ** 2)
        e_kin += 0.5 * (body[i, B_IX] * qd[o + 3] ** 2 + body[i, B_IY] * qd[o + 4] ** 2
                        + body[i, B_IZ] * qd[o + 5] ** 2)
        zw = frames[i, F_R + 7] * q[o + 1] + frames[i, F_R + 8] * (body[i, B_Z0] + q[o + 2])
        e_pot += -m * g * zw
    lp = np.empty(3)
    dd = np.empty(3)
    for e in range(conn.shape[0]):
        ia = int(conn[e, C_A])
        ib = int(conn[e, C_B])
        ob = 6 * ib
        if ia >= 0:
            ja = ia
            oa = 6 * ia
            lp[0] = conn[e, C_PA] + q[oa] + (q[oa + 4] * conn[e, C_PA + 2] - q[oa + 5] * conn[e, C_PA + 1])
            lp[1] = conn[e, C_PA + 1] + q[oa + 1] + (q[oa + 5] * conn[e, C_PA] - q[oa + 3] * conn[e, C_PA + 2])
            lp[2] = body[ia, B_Z0] + conn[e, C_PA + 2] + q[oa + 2] + (
                q[oa + 3] * conn[e, C_PA + 1] - q[oa + 4] * conn[e, C_PA])
        else:
            ja = ib
            oa = -1
            lp[0] = conn[e, C_PA]
            lp[1] = conn[e, C_PA + 1]
            lp[2] = conn[e, C_PA + 2]
        wa0, wa1, wa2 = _world_point(frames, ja, lp[0], lp[1], lp[2])
        pb0 = conn[e, C_PB]
        pb1 = conn[e, C_PB + 1]
        pb2 = conn[e, C_PB + 2]
        lp[0] = pb0 + q[ob] + (q[ob + 4] * pb2 - q[ob + 5] * pb1)
        lp[1] = pb1 + q[ob + 1] + (q[ob + 5] * pb0 - q[ob + 3] * pb2)
        lp[2] = body[ib, B_Z0] + pb2 + q[ob + 2] + (q[ob + 3] * pb1 - q[ob + 4] * pb0)
        wb0, wb1, wb2 = _world_point(frames, ib, lp[0], lp[1], lp[2])
        dd[0], dd[1], dd[2] = _to_frame(frames, ja, wb0 - wa0, wb1 - wa1, wb2 - wa2)
        for j in range(3):
            e_pot += 0.5 * conn[e, C_K + j] * dd[j] ** 2 - conn[e, C_F0 + j] * dd[j]
        for j in range(3):
            if oa >= 0:
                dth = q[ob + 3 + j] - q[oa + 3 + j]
            else:
                dth = q[ob + 3 + j]
            e_pot += 0.5 * conn[e, C_KR + j] * dth * dth
    for iw in range(2 * nws):
        orr = nbd + 2 * iw
        if rail[iw, R_RIGID] < 0.5:
            e_kin += 0.5 * rail[iw, R_MASS] * (qd[orr] ** 2 + qd[orr + 1] ** 2)
            e_pot += 0.5 * rail[iw, R_KY] * q[orr] ** 2 + 0.5 * rail[iw, R_KZ] * q[orr + 1] ** 2
            e_pot += -rail[iw, R_F0Z] * q[orr + 1]
    for w in range(nws):
        o = 6 * int(ws[w, W_BODY])
        r0 = ws[w, W_R0]
        for side in range(2):
            iw = 2 * w + side
            sg = -1.0 if side == 0 else 1.0
            orr = nbd + 2 * iw
            yrel = q[o + 1] - q[o + 3] * r0 - q[orr]
            delta = cp[CP_CONTACT_ANGLE]
            gap = -sg * math.tan(delta) * yrel
            yc = sg * ws[w, W_E]
            pen = q[o + 2] + q[o + 3] * yc - q[orr + 1] - gap
            pn = pen * math.cos(delta)
            if pn > 0.0:
                if cp[CP_NORMAL] > 0.5:
                    nf = cp[CP_K_LINEAR] * pn
                    e_pot += 0.5 * nf * math.cos(delta) * pen
                else:
                    nf = (pn / cp[CP_HERTZ_G]) ** 1.5
                    e_pot += 0.4 * nf * math.cos(delta) * pen
    return e_kin + e_pot
