"""Line frames of the bodies and the loads of the moving frames (curve, cant, gyroscopic terms).

Each body has its own track-following frame at chainage ``s_ref + offset``: the line's
centreline frame (heading h, cant c), so a body carries the curve terms of Zhou2023 §2.1.1.
"""

from __future__ import annotations

import math

from numba import njit

from ..layout import (
    B_IY,
    B_IZ,
    B_KIND,
    B_MASS,
    B_OFFSET,
    B_SPIN_RADIUS,
    B_Z0,
    L_CANT,
    L_COS_C,
    L_COS_H,
    L_CURV,
    L_DCANT,
    L_DCURV,
    L_GAUGE_HALF,
    L_HEADING,
    L_SIN_C,
    L_SIN_H,
    L_X,
    L_Y,
    L_Y_LEFT,
    L_Y_RIGHT,
    L_Z_LEFT,
    L_Z_RIGHT,
)
from .common import (
    F_CANT,
    F_COSH,
    F_CURV,
    F_DCANT,
    F_DCURV,
    F_DR,
    F_DYL,
    F_DYR,
    F_DZL,
    F_DZR,
    F_GAUGE,
    F_H,
    F_R,
    F_S,
    F_SINH,
    F_X,
    F_Y,
    F_YL,
    F_YR,
    F_ZL,
    F_ZR,
    FASTMATH,
    SECTION_INLINE,
)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def line_index(line_s0, line_ds, n_grid, s):
    """Cell index and fraction of chainage ``s`` on the uniform line grid (clamped, NaN-safe)."""
    u = (s - line_s0) / line_ds
    if not (u > 0.0):  # also catches NaN
        return 0, 0.0
    if u >= n_grid - 1:
        return n_grid - 2, 1.0
    i = int(u)
    if i > n_grid - 2:
        i = n_grid - 2
    return i, u - i


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def fill_frame(line, line_s0, line_ds, s, fr, ib, rails=True):
    """Line frame at chainage s into row ``ib`` of the frame cache ``fr``: centreline point,
    rotation R = Rz(h) Rx(c) and dR/ds; with ``rails`` also the gauge widening and the rail
    irregularities (and their d/ds)."""
    ng = line.shape[0]
    i, f = line_index(line_s0, line_ds, ng, s)
    g = 1.0 - f
    fr[ib, F_S] = s
    h = g * line[i, L_HEADING] + f * line[i + 1, L_HEADING]
    # centreline position: interpolate, corrected along the local tangent (exact to O(ds²κ))
    x0 = line[i, L_X]
    y0 = line[i, L_Y]
    x1 = line[i + 1, L_X]
    y1 = line[i + 1, L_Y]
    fr[ib, F_X] = g * x0 + f * x1
    fr[ib, F_Y] = g * y0 + f * y1
    k = g * line[i, L_CURV] + f * line[i + 1, L_CURV]
    fr[ib, F_CURV] = k
    fr[ib, F_DCURV] = g * line[i, L_DCURV] + f * line[i + 1, L_DCURV]
    c = g * line[i, L_CANT] + f * line[i + 1, L_CANT]
    fr[ib, F_CANT] = c
    dc = g * line[i, L_DCANT] + f * line[i + 1, L_DCANT]
    fr[ib, F_DCANT] = dc
    if rails:
        fr[ib, F_GAUGE] = g * line[i, L_GAUGE_HALF] + f * line[i + 1, L_GAUGE_HALF]
        fr[ib, F_YL] = g * line[i, L_Y_LEFT] + f * line[i + 1, L_Y_LEFT]
        fr[ib, F_ZL] = g * line[i, L_Z_LEFT] + f * line[i + 1, L_Z_LEFT]
        fr[ib, F_YR] = g * line[i, L_Y_RIGHT] + f * line[i + 1, L_Y_RIGHT]
        fr[ib, F_ZR] = g * line[i, L_Z_RIGHT] + f * line[i + 1, L_Z_RIGHT]
        inv = 1.0 / line_ds
        fr[ib, F_DYL] = (line[i + 1, L_Y_LEFT] - line[i, L_Y_LEFT]) * inv
        fr[ib, F_DZL] = (line[i + 1, L_Z_LEFT] - line[i, L_Z_LEFT]) * inv
        fr[ib, F_DYR] = (line[i + 1, L_Y_RIGHT] - line[i, L_Y_RIGHT]) * inv
        fr[ib, F_DZR] = (line[i + 1, L_Z_RIGHT] - line[i, L_Z_RIGHT]) * inv
    # cos/sin interpolated from the grid and renormalised (error O((κ ds)^4)), no trig per call
    ch = g * line[i, L_COS_H] + f * line[i + 1, L_COS_H]
    sh = g * line[i, L_SIN_H] + f * line[i + 1, L_SIN_H]
    nrm = 1.0 / math.sqrt(ch * ch + sh * sh)
    ch *= nrm
    sh *= nrm
    cc = g * line[i, L_COS_C] + f * line[i + 1, L_COS_C]
    sc = g * line[i, L_SIN_C] + f * line[i + 1, L_SIN_C]
    nrm = 1.0 / math.sqrt(cc * cc + sc * sc)
    cc *= nrm
    sc *= nrm
    fr[ib, F_H] = h
    fr[ib, F_COSH] = ch
    fr[ib, F_SINH] = sh
    # R = Rz(h) Rx(c)
    fr[ib, F_R + 0] = ch
    fr[ib, F_R + 1] = -sh * cc
    fr[ib, F_R + 2] = sh * sc
    fr[ib, F_R + 3] = sh
    fr[ib, F_R + 4] = ch * cc
    fr[ib, F_R + 5] = -ch * sc
    fr[ib, F_R + 6] = 0.0
    fr[ib, F_R + 7] = sc
    fr[ib, F_R + 8] = cc
    # dR/ds = κ dR/dh + c' dR/dc
    fr[ib, F_DR + 0] = k * (-sh)
    fr[ib, F_DR + 1] = k * (-ch * cc) + dc * (sh * sc)
    fr[ib, F_DR + 2] = k * (ch * sc) + dc * (sh * cc)
    fr[ib, F_DR + 3] = k * ch
    fr[ib, F_DR + 4] = k * (-sh * cc) + dc * (-ch * sc)
    fr[ib, F_DR + 5] = k * (sh * sc) + dc * (-ch * cc)
    fr[ib, F_DR + 6] = 0.0
    fr[ib, F_DR + 7] = dc * cc
    fr[ib, F_DR + 8] = dc * (-sc)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _world_point(fr, ib, p0, p1, p2):
    """World position of the point (p0, p1, p2) local to frame ib: C + R p."""
    return (fr[ib, F_X] + fr[ib, F_R + 0] * p0 + fr[ib, F_R + 1] * p1 + fr[ib, F_R + 2] * p2,
            fr[ib, F_Y] + fr[ib, F_R + 3] * p0 + fr[ib, F_R + 4] * p1 + fr[ib, F_R + 5] * p2,
            fr[ib, F_R + 6] * p0 + fr[ib, F_R + 7] * p1 + fr[ib, F_R + 8] * p2)

@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _world_velocity(fr, ib, p0, p1, p2, pd0, pd1, pd2, v):
    """World velocity of a point with local position p and local rate pd in frame ib moving at v."""
    return (v * (fr[ib, F_COSH] + fr[ib, F_DR + 0] * p0 + fr[ib, F_DR + 1] * p1 + fr[ib, F_DR + 2] * p2)
            + (fr[ib, F_R + 0] * pd0 + fr[ib, F_R + 1] * pd1 + fr[ib, F_R + 2] * pd2),
            v * (fr[ib, F_SINH] + fr[ib, F_DR + 3] * p0 + fr[ib, F_DR + 4] * p1 + fr[ib, F_DR + 5] * p2)
            + (fr[ib, F_R + 3] * pd0 + fr[ib, F_R + 4] * pd1 + fr[ib, F_R + 5] * pd2),
            v * (fr[ib, F_DR + 6] * p0 + fr[ib, F_DR + 7] * p1 + fr[ib, F_DR + 8] * p2)
            + (fr[ib, F_R + 6] * pd0 + fr[ib, F_R + 7] * pd1 + fr[ib, F_R + 8] * pd2))

@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _body_point_world(fr, body, q, qd, ib, p0, p1, p2, v):
    """World position and velocity of the point p fixed to body ib (small rotations)."""
    o = 6 * ib
    x0 = p0 + q[o + 0] + (q[o + 4] * p2 - q[o + 5] * p1)
    x1 = p1 + q[o + 1] + (q[o + 5] * p0 - q[o + 3] * p2)
    x2 = body[ib, B_Z0] + p2 + q[o + 2] + (q[o + 3] * p1 - q[o + 4] * p0)
    w0, w1, w2 = _world_point(fr, ib, x0, x1, x2)
    u0, u1, u2 = _world_velocity(fr, ib, x0, x1, x2,
                                 qd[o + 0] + (qd[o + 4] * p2 - qd[o + 5] * p1),
                                 qd[o + 1] + (qd[o + 5] * p0 - qd[o + 3] * p2),
                                 qd[o + 2] + (qd[o + 3] * p1 - qd[o + 4] * p0), v)
    return w0, w1, w2, u0, u1, u2


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _to_frame(fr, ib, w0, w1, w2):
    """Rᵀ w for frame ib."""
    return (fr[ib, F_R + 0] * w0 + fr[ib, F_R + 3] * w1 + fr[ib, F_R + 6] * w2,
            fr[ib, F_R + 1] * w0 + fr[ib, F_R + 4] * w1 + fr[ib, F_R + 7] * w2,
            fr[ib, F_R + 2] * w0 + fr[ib, F_R + 5] * w1 + fr[ib, F_R + 8] * w2)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _pair_transform(fr, ia, ib, v, work):
    """Relative kinematics of frame b seen from frame a (rows 14–21 of ``work``).

    Notes
    -----
    With W = C + R l (centreline point C, rotation R, frame-local point l) and both frames moving
    along the line at v: Δ = R_aᵀ(W_b − W_a) = D + T l_b − l_a and
    Δ̇ = E + U l_b + T l̇_b − l̇_a, where T = R_aᵀR_b, D = R_aᵀ(C_b − C_a),
    E = v[R_aᵀ(C'_b − C'_a) + R'_aᵀ(C_b − C_a)], U = v(R_aᵀR'_b + R'_aᵀR_b) (the l_a term
    vanishes since R_aᵀR'_a is skew); ' = d/ds.
    """
    dx = fr[ib, F_X] - fr[ia, F_X]
    dy = fr[ib, F_Y] - fr[ia, F_Y]
    dcx = fr[ib, F_COSH] - fr[ia, F_COSH]
    dcy = fr[ib, F_SINH] - fr[ia, F_SINH]
    for i in range(3):
        ra0 = fr[ia, F_R + i]
        ra1 = fr[ia, F_R + 3 + i]
        ra2 = fr[ia, F_R + 6 + i]
        da0 = fr[ia, F_DR + i]
        da1 = fr[ia, F_DR + 3 + i]
        da2 = fr[ia, F_DR + 6 + i]
        work[14, i] = ra0 * dx + ra1 * dy
        work[15, i] = v * (ra0 * dcx + ra1 * dcy + da0 * dx + da1 * dy)
        for k in range(3):
            rb0 = fr[ib, F_R + k]
            rb1 = fr[ib, F_R + 3 + k]
            rb2 = fr[ib, F_R + 6 + k]
            work[16 + i, k] = ra0 * rb0 + ra1 * rb1 + ra2 * rb2
            work[19 + i, k] = v * (ra0 * fr[ib, F_DR + k] + ra1 * fr[ib, F_DR + 3 + k] + ra2 * fr[ib, F_DR + 6 + k]
                                   + da0 * rb0 + da1 * rb1 + da2 * rb2)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline=SECTION_INLINE)
def inertial_loads(line, line_s0, line_ds, s_ref, v, vdot, qd, body, g, frames, acc):
    """Every body's frame at its chainage into ``frames``, and the loads of the moving frames.

    Per body (mass m, curvature κ, cant c of its frame): ``−m v̇`` longitudinally,
    ``m (g sin c − v²κ cos c)`` laterally, ``m (g cos c + v²κ sin c)`` vertically and
    ``−I_z (v² dκ/ds + v̇ κ)`` in yaw (Zhou2023 §2.1.1); on a spinning wheelset the gyroscopic
    moments ``I_y ω_y ω_z`` (roll) and ``−I_y ω_y ω_x`` (yaw) and the spin-up ``I_y v̇ / r0``.
    Added to ``acc`` (generalised forces, before the division by the masses).
    """
    nb = body.shape[0]
    for i in range(nb):
        fill_frame(line, line_s0, line_ds, s_ref + body[i, B_OFFSET], frames, i, body[i, B_KIND] == 2.0)
        m = body[i, B_MASS]
        kap = frames[i, F_CURV]
        o = 6 * i
        acc[o + 0] += -m * vdot
        sc_ = frames[i, F_R + 7]
        cc_ = frames[i, F_R + 8]
        acc[o + 1] += m * (g * sc_ - v * v * kap * cc_)
        acc[o + 2] += m * (g * cc_ + v * v * kap * sc_)
        acc[o + 5] += -body[i, B_IZ] * (v * v * frames[i, F_DCURV] + vdot * kap)
        r0 = body[i, B_SPIN_RADIUS]
        if r0 > 0.0:
            # gyroscopic moments of the spinning wheelset; ω_y = −Ω + β̇
            wy = -v / r0 + qd[o + 4]
            wx = qd[o + 3]
            wz = qd[o + 5] + v * kap
            iy = body[i, B_IY]
            acc[o + 3] += iy * wy * wz
            acc[o + 5] += -iy * wy * wx
            acc[o + 4] += iy * vdot / r0  # spin-up of the nominal rolling speed (dynamic spin)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def body_point_acceleration(acc, o, px, pz, fr, v, vdot, g):
    """Lateral and vertical acceleration [m/s²] of the body point (px, 0, pz) (track-frame axes).

    Notes
    -----
    Inertial, with the frame terms: lateral ÿ + px (ψ̈ + v² dκ/ds + v̇ κ) − pz φ̈ plus the
    uncompensated lateral acceleration v²κ cos c − g sin c (what an accelerometer on the floor
    reads, in track axes); vertical z̈ − px β̈ (gravity excluded).
    """
    yaw_abs = acc[o + 5] + v * v * fr[F_DCURV] + vdot * fr[F_CURV]
    ay = acc[o + 1] + yaw_abs * px - acc[o + 3] * pz + v * v * fr[F_CURV] * fr[F_R + 8] - g * fr[F_R + 7]
    az = acc[o + 2] - acc[o + 4] * px
    return ay, az
