"""Wheel–rail contact in the time loop: contact points from the tables, normal and creep forces.

Every wheel has up to K contact points (the contact tables over (y, ψ) of
:mod:`backend.physics.solver.profile_contact`): normal force from the penetration (Hertz),
creepages from the wheel and rail velocities at the point (Zhou2023 eq. 28), creep forces
from Kalker's linear law, optionally saturated by Shen–Hedrick–Elkins (Zhou2023 eqs. 29–33).
"""

from __future__ import annotations

import math

from numba import njit

from backend.physics.contact.geometry import table_node
from backend.physics.contact.saturation import she_factor, she_slope
from backend.physics.friction import zone_friction

from ..layout import (
    B_OFFSET,
    CP_CONICITY,
    CP_CONTACT_ANGLE,
    CP_CREEP,
    CP_F11,
    CP_F22,
    CP_F23,
    CP_F33,
    CP_HERTZ_G,
    CP_K_LINEAR,
    CP_K_POINTS,
    CP_MODEL,
    CP_NORMAL,
    CP_RAIL_VELOCITY,
    CP_SEMI_A,
    CP_SEMI_B,
    CP_SHARE_OVERLAPS,
    CP_SHEAR_MODULUS,
    CP_SPIN_QS,
    CP_Y_LIMIT,
    DERAILED,
    DIVERGED,
    NRP,
    NRW,
    OK,
    R_RIGID,
    RP_ANGLE,
    RP_CX,
    RP_CY,
    RP_FX,
    RP_FY,
    RP_LAT_RAIL,
    RP_LAT_WHEEL,
    RP_LEAD,
    RP_MZ,
    RP_NORMAL,
    RP_PENETRATION,
    RP_RADIUS,
    RP_SEMI_A,
    RP_SEMI_B,
    RP_SPIN,
    RW_FY,
    RW_FZ,
    RW_MAX_ANGLE,
    RW_NACTIVE,
    RW_P,
    RW_Q,
    RW_RAIL_ROLL,
    RW_RAIL_Y,
    RW_RAIL_Z,
    RW_YREL,
    T_ANGLE,
    T_C11,
    T_C22,
    T_C23,
    T_C33,
    T_COS_ANGLE,
    T_GAP,
    T_HERTZ_C,
    T_LAT_RAIL,
    T_LAT_WHEEL,
    T_LEAD,
    T_RADIUS,
    T_SEMI_A,
    T_SEMI_B,
    T_SIN_ANGLE,
    T_VALID,
    TK_HEAD,
    TK_ON,
    TK_X0,
    TW_FY,
    TW_FZ,
    TW_MX,
    TW_PHI,
    TW_VPHI,
    TW_VY,
    TW_VZ,
    TW_Y,
    TW_Z,
    W_BB,
    W_BODY,
    W_CAR,
    W_E,
    W_MU_L,
    W_MU_R,
    W_MUF_L,
    W_MUF_R,
    W_R0,
    W_TAB_L,
    W_TAB_R,
    YAW_RANGE,
)
from .common import (
    CB_A,
    CB_B,
    CB_CX,
    CB_CY,
    CB_DELTA,
    CB_F11,
    CB_F22,
    CB_F23,
    CB_F33,
    CB_K,
    CB_KN,
    CB_LEAD,
    CB_LR,
    CB_LW,
    CB_MU,
    CB_N,
    CB_N0Y,
    CB_N0Z,
    CB_NPT,
    CB_PN,
    CB_PSI,
    CB_RR,
    CB_SHARE,
    CB_SIDE,
    CB_SPIN,
    CB_T0Z,
    CB_YC,
    F_CURV,
    F_DYL,
    F_DYR,
    F_DZL,
    F_DZR,
    F_GAUGE,
    F_YL,
    F_YR,
    F_ZL,
    F_ZR,
    FASTMATH,
    NCD,
    SECTION_INLINE,
)
from .track import flexible_wheelset_motion


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _table_at(tab_header, tab_data, itab, y, yaw, out):
    """Row ``itab`` of the augmented contact tables interpolated at (y, yaw) into ``out`` [K*NTF].

    The rule of :func:`backend.physics.contact.geometry.wheel_rail_table_interpolate_yaw`:
    bilinear in (y, ψ) where the slot is valid at the four corners of the cell; otherwise the
    point exists if its slot is valid at the nearest corner, with the bilinear weights
    renormalised over the corners where it is valid. A slot holds one physical contact point
    (``_label_branches`` of the contact module), so two different points are never blended.
    Only ``T_VALID`` is written for an absent point. On the 2-D table arrays without taking
    row views (a view costs a reference count per call in the time loop); the caller
    guarantees (y, ψ) inside the table.
    """
    y0 = tab_header[itab, 0]
    dy = tab_header[itab, 1]
    ny = int(tab_header[itab, 2])
    kk = int(tab_header[itab, 3])
    nf = int(tab_header[itab, 4])
    npsi = int(tab_header[itab, 7])
    i, t = table_node(y, y0, dy, ny)
    if npsi > 1:
        jj, u = table_node(yaw, tab_header[itab, 5], tab_header[itab, 6], npsi)
        j1 = jj + 1
    else:
        jj = 0
        j1 = 0
        u = 0.0
    for k in range(kk):
        o00 = ((jj * ny + i) * kk + k) * nf
        o01 = o00 + kk * nf
        o10 = ((j1 * ny + i) * kk + k) * nf
        o11 = o10 + kk * nf
        v00 = tab_data[itab, o00] > 0.5
        v01 = tab_data[itab, o01] > 0.5
        v10 = tab_data[itab, o10] > 0.5
        v11 = tab_data[itab, o11] > 0.5
        ob = k * nf
        w00 = (1.0 - u) * (1.0 - t)
        w01 = (1.0 - u) * t
        w10 = u * (1.0 - t)
        w11 = u * t
        if not (v00 and v01 and v10 and v11):
            # nearest corner decides whether the point exists
            if t < 0.5:
                vc = v00 if u < 0.5 else v10
            else:
                vc = v01 if u < 0.5 else v11
            if not vc:
                out[ob] = 0.0
                continue
            if not v00:
                w00 = 0.0
            if not v01:
                w01 = 0.0
            if not v10:
                w10 = 0.0
            if not v11:
                w11 = 0.0
            wsum = w00 + w01 + w10 + w11
            if wsum <= 0.0:  # at the nearest corner itself with zero weight (t or u exactly 0 / 1)
                if t < 0.5:
                    oc = o00 if u < 0.5 else o10
                else:
                    oc = o01 if u < 0.5 else o11
                for f in range(nf):
                    out[ob + f] = tab_data[itab, oc + f]
                continue
            inv = 1.0 / wsum
            w00 *= inv
            w01 *= inv
            w10 *= inv
            w11 *= inv
        for f in range(nf):
            out[ob + f] = (w00 * tab_data[itab, o00 + f] + w01 * tab_data[itab, o01 + f]
                           + w10 * tab_data[itab, o10 + f] + w11 * tab_data[itab, o11 + f])
        out[ob] = 1.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _creep_rows(cbuf, w, ip, psi, v, rail_vel, cwork):
    """Velocity gradients of the creepages and force directions of one contact point.

    Rows of ``cwork`` over the local DOFs of the wheelset block (:data:`NCD`): 0–2 the
    gradients ∂(cx, cy, spin)/∂q̇ (the creepages are linear in the rates, see pass A of
    :func:`rhs`), 3–5 the generalised forces of a unit Fx, Fy, Mz (pass B). The pitch rate is
    left out: with the quasi-static spin it is eliminated (row 6 holds that projection).
    """
    side = int(cbuf[w, ip, CB_SIDE])
    ro = 5 + 2 * side
    t0y = cbuf[w, ip, CB_N0Z]
    t0z = cbuf[w, ip, CB_T0Z]
    n0y = cbuf[w, ip, CB_N0Y]
    n0z = cbuf[w, ip, CB_N0Z]
    rr = cbuf[w, ip, CB_RR]
    yc = cbuf[w, ip, CB_YC]
    rx = cbuf[w, ip, CB_LEAD]
    iv = 1.0 / v
    for r in range(6):
        for j in range(NCD):
            cwork[r, j] = 0.0
    # gx = (∂dvx + ψ ∂dvy)/v with ∂dvx = e_x − yc e_yaw, ∂dvy = e_y + rx e_yaw − rr e_roll − rv e_ry,
    # ∂dvz = e_z + yc e_roll − rv e_rz
    cwork[0, 0] = iv
    cwork[0, 1] = psi * iv
    cwork[0, 3] = -psi * rr * iv
    cwork[0, 4] = (-yc + psi * rx) * iv
    cwork[0, ro] = -psi * rail_vel * iv
    # gy = (−ψ t0y ∂dvx + t0y ∂dvy + t0z ∂dvz)/v
    cwork[1, 0] = -psi * t0y * iv
    cwork[1, 1] = t0y * iv
    cwork[1, 2] = t0z * iv
    cwork[1, 3] = (-t0y * rr + t0z * yc) * iv
    cwork[1, 4] = (psi * t0y * yc + t0y * rx) * iv
    cwork[1, ro] = -t0y * rail_vel * iv
    cwork[1, ro + 1] = -t0z * rail_vel * iv
    # gs: spin = (wx (−ψ n0y) + wy n0y + wz n0z)/v
    cwork[2, 3] = -psi * n0y * iv
    cwork[2, 4] = n0z * iv
    # generalised forces of Fx, Fy, Mz on the wheelset and its rails (as applied in pass B)
    cwork[3, 0] = 1.0
    cwork[3, 1] = psi
    cwork[3, 3] = -rr * psi
    cwork[3, 4] = rx * psi - yc
    cwork[3, ro] = -psi
    cwork[4, 0] = -psi * t0y
    cwork[4, 1] = t0y
    cwork[4, 2] = t0z
    cwork[4, 3] = yc * t0z - rr * t0y
    cwork[4, 4] = rx * t0y + yc * psi * t0y
    cwork[4, ro] = -t0y
    cwork[4, ro + 1] = -t0z
    cwork[5, 3] = -psi * n0y
    cwork[5, 4] = n0z


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def pitch_moment(cbuf, w, npt, v, dom):
    """Σ r Fx of wheelset ``w``'s points with the spin perturbation ``dom`` [rad/s], the creep
    forces saturated by Shen–Hedrick–Elkins, and Σ r μ N (the largest it can be) [N m]."""
    g = 0.0
    cap = 0.0
    for ip in range(npt):
        rr = cbuf[w, ip, CB_RR]
        nf = cbuf[w, ip, CB_N]
        mu = cbuf[w, ip, CB_MU]
        cx = cbuf[w, ip, CB_CX] + dom * rr / v
        spin = cbuf[w, ip, CB_SPIN] + dom * cbuf[w, ip, CB_N0Y] / v
        fx = -cbuf[w, ip, CB_F11] * cx
        fy = -cbuf[w, ip, CB_F22] * cbuf[w, ip, CB_CY] - cbuf[w, ip, CB_F23] * spin
        g += rr * fx * she_factor(fx, fy, mu, nf)
        cap += rr * mu * nf
    return g, cap


#: the quasi-static spin's saturated pitch moment is solved to this share of Σ r μ N
SPIN_TOLERANCE = 1e-3


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def saturated_spin(cbuf, w, npt, v, dom, den):
    """The spin perturbation [rad/s] that zeroes the saturated pitch moment of wheelset ``w``.

    The linear balance (``dom``, from Σ f11 r cx + Σ f11 r² dom / v = 0) zeroes Σ r Fx of the
    linear forces; where Shen–Hedrick–Elkins saturates them unevenly (a flange point whose
    lateral creepage uses up its adhesion beside unsaturated tread points) the saturated pitch
    moment stays far from zero and the wheelset would carry a braking or driving creep force its
    free spin cannot carry. Σ r Fx is non-increasing in dom (each Fx is, as its cx grows), and
    each point's r Fx has the sign of −cx: at the smallest dom that zeroes a loaded point's cx
    every cx is ≤ 0 and Σ r Fx ≥ 0, at the largest every cx is ≥ 0 and Σ r Fx ≤ 0. The root lies
    between them. A secant iteration from the linear solution, bisecting where a step leaves
    that bracket (narrowed by every iterate), finds it to SPIN_TOLERANCE · Σ r μ N. Without the
    bracket, a step from a point where every force is saturated the same way (Σ r Fx flat at
    ∓Σ r μ N) could leave for 10⁶ rad/s.
    """
    g0, cap = pitch_moment(cbuf, w, npt, v, dom)
    tol = SPIN_TOLERANCE * cap
    if abs(g0) <= tol or cap <= 0.0:
        return dom
    lo = math.inf
    hi = -math.inf
    for ip in range(npt):
        if cbuf[w, ip, CB_N] > 0.0 and cbuf[w, ip, CB_MU] > 0.0 and cbuf[w, ip, CB_F11] > 0.0:
            d = -cbuf[w, ip, CB_CX] * v / cbuf[w, ip, CB_RR]
            lo = min(lo, d)
            hi = max(hi, d)
    if not (lo < hi):  # one zero of every cx: the root
        return lo if lo == hi else dom
    if lo < dom < hi:  # the linear solution narrows it
        if g0 > 0.0:
            lo = dom
        else:
            hi = dom
    # first step with the linear slope −den / v (the saturated slope is smaller in magnitude)
    a = dom
    ga = g0
    b = dom + ga * v / den
    if not (lo < b < hi):
        b = 0.5 * (lo + hi)
    gb, _ = pitch_moment(cbuf, w, npt, v, b)
    for _ in range(40):
        if abs(gb) <= tol:
            return b
        if gb > 0.0:  # g non-increasing: the root lies above b
            lo = max(lo, b)
        else:
            hi = min(hi, b)
        c = b - gb * (b - a) / (gb - ga) if gb != ga else 0.5 * (lo + hi)
        if not (lo < c < hi):
            c = 0.5 * (lo + hi)
        gc, _ = pitch_moment(cbuf, w, npt, v, c)
        a, ga, b, gb = b, gb, c, gc
    return b


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def patch_overlap(cbuf, w, i, j):
    """How far the Hertz patches of points i and j of one wheel overlap: 1 − r, 0 when apart.

    r is the distance between the points in units of the sum of their semi-axes, longitudinally
    (the leads, semi-axes a) and along the profile (the rail lateral positions over the mean
    cosine of the contact angles, semi-axes b): r ≥ 1 where the two ellipses do not reach each other.
    """
    rb = cbuf[w, i, CB_B] + cbuf[w, j, CB_B]
    ds = abs(cbuf[w, i, CB_LR] - cbuf[w, j, CB_LR]) / max(0.5 * (cbuf[w, i, CB_N0Z] + cbuf[w, j, CB_N0Z]), 0.1)
    if not (ds < rb):
        return 0.0
    ra = cbuf[w, i, CB_A] + cbuf[w, j, CB_A]
    if not (ra > 0.0):
        return 0.0
    dx = abs(cbuf[w, i, CB_LEAD] - cbuf[w, j, CB_LEAD])
    r2 = (dx / ra) ** 2 + (ds / rb) ** 2
    if r2 >= 1.0:
        return 0.0
    return 1.0 - math.sqrt(r2)


# One explicit signature: type inference reaches the call first with literal bounds (0) and would
# compile a specialisation for each before the int64 one it keeps.
@njit("void(float64[:, :, ::1], int64, int64, int64)", cache=True, fastmath=FASTMATH, error_model="numpy")
def share_overlaps(cbuf, w, start, stop):
    """Points start … stop−1 of one wheel whose Hertz patches overlap share their force.

    Each point's Hertz force N_i (from its own penetration) becomes N_i' = N_i s_i with
    s_i = N_i / (N_i + Σ_j o_ij N_j), o_ij the overlap of the two patches
    (:func:`patch_overlap`, 0 for patches apart, 1 for coincident points). Points whose patches do
    not touch keep their Hertz forces; n coincident equal points carry one point's force between
    them; a small patch inside a large one carries ≈ N_small²/N_large and leaves the large one's
    force nearly unchanged. Every factor is continuous in the points' positions and penetrations,
    so a point entering or leaving another's patch changes the forces without a step. The
    semi-axes follow the shared force as Hertz's (a, b ∝ N^(1/3)) and with them Kalker's
    coefficients (f11, f22 ∝ ab, f23 ∝ (ab)^(3/2), f33 ∝ (ab)²).

    This is a multi-Hertzian treatment (each point its own ellipse, in the line of Pascal &
    Sauvage 1993, Vehicle System Dynamics 22 suppl.: 263–275), not a non-Hertzian patch: it
    removes the multiple counting of one conformal region by several table points (a table
    holds every gap minimum and, past a minimum's end, its continuation: several points within
    one patch where the surfaces are conformal), but the shape and stiffness of a conformal
    patch stay those of the Hertz ellipses (Kik & Piotrowski 1996, or Ayasse & Chollet 2005,
    would be the patch itself).
    """
    if stop - start < 2:
        return
    for i in range(start, stop):
        ni = cbuf[w, i, CB_N]
        den = ni
        for j in range(start, stop):
            if j != i:
                den += patch_overlap(cbuf, w, i, j) * cbuf[w, j, CB_N]
        cbuf[w, i, CB_SHARE] = ni / den if den > 0.0 else 1.0
    for i in range(start, stop):
        s = cbuf[w, i, CB_SHARE]
        if s >= 1.0:
            continue
        c3 = s ** (1.0 / 3.0)
        c2 = c3 * c3
        cbuf[w, i, CB_N] *= s
        cbuf[w, i, CB_KN] *= s
        cbuf[w, i, CB_A] *= c3
        cbuf[w, i, CB_B] *= c3
        cbuf[w, i, CB_F11] *= c2
        cbuf[w, i, CB_F22] *= c2
        cbuf[w, i, CB_F23] *= s
        cbuf[w, i, CB_F33] *= c2 * c2


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline=SECTION_INLINE)
def contact_points(q, qd, s_ref, v, body, ws, cp, tab_header, tab_data, trk, trk_tab, trk_work, frames,
                   record, rec_wheel, rec_pts, status, cbuf, tp_all):
    """Pass A: every active contact point of both wheels of each wheelset ``w`` into ``cbuf[w]``.

    Per wheel: the rail under it (lumped mass or flexible rail, on the irregularity), the
    wheel's lateral position on it, the contact tables at (y, ψ) (or the conical model), and per
    point its normal force from the penetration (Hertz, or linear), the patch's semi-axes,
    Kalker's coefficients and the creepages from the wheel and rail velocities at the point
    (Zhou2023 eq. 28). The number of points of wheelset w goes to ``cbuf[w, 0, CB_NPT]``. A wheel
    off its table or beyond the flange-side limit sets ``status`` (DERAILED), a yaw beyond the
    tables YAW_RANGE.
    """
    nbd = 6 * body.shape[0]
    model = int(cp[CP_MODEL])
    creep = int(cp[CP_CREEP])
    rail_vel = 1.0 if cp[CP_RAIL_VELOCITY] > 0.5 else 0.0
    flex = trk[0, TK_ON] > 0.5
    head = trk[0, TK_HEAD]
    gmod = cp[CP_SHEAR_MODULUS]
    ylim = cp[CP_Y_LIMIT]
    ntf = int(tab_header[0, 4])
    kpts = int(cp[CP_K_POINTS])
    share = model != 0 and kpts > 1 and cp[CP_SHARE_OVERLAPS] > 0.5
    for w in range(ws.shape[0]):
        ibody = int(ws[w, W_BODY])
        o = 6 * ibody
        r0 = ws[w, W_R0]
        yw = q[o + 1]
        zw = q[o + 2]
        phi = q[o + 3]
        psi = q[o + 5]
        kap = frames[ibody, F_CURV]
        omt = -v / r0 + qd[o + 4]  # total spin rate about the axle
        wx = qd[o + 3] - omt * psi
        wy = omt
        wz = qd[o + 5] + v * kap + omt * phi
        npt = 0
        if flex:
            # the flexible rails under both wheels (one window position per wheelset)
            win = int(ws[w, W_CAR])
            flexible_wheelset_motion(q, qd, trk, trk_tab, win, s_ref + body[ibody, B_OFFSET] - trk[win, TK_X0],
                                     rail_vel > 0.0, trk_work, 2 * w)
        for side in range(2):
            iw = 2 * w + side
            sg = -1.0 if side == 0 else 1.0
            orr = nbd + 2 * iw
            if side == 0:
                yirr = frames[ibody, F_YL] - frames[ibody, F_GAUGE]
                zirr = frames[ibody, F_ZL]
                dyirr = frames[ibody, F_DYL]
                dzirr = frames[ibody, F_DZL]
                mu_t = ws[w, W_MU_L]
                mu_f = ws[w, W_MUF_L]
                itab = int(ws[w, W_TAB_L])
            else:
                yirr = frames[ibody, F_YR] + frames[ibody, F_GAUGE]
                zirr = frames[ibody, F_ZR]
                dyirr = frames[ibody, F_DYR]
                dzirr = frames[ibody, F_DZR]
                mu_t = ws[w, W_MU_R]
                mu_f = ws[w, W_MUF_R]
                itab = int(ws[w, W_TAB_R])
            if flex:
                # the flexible rail under the wheel: its head moves laterally by y + h φ
                phir = trk_work[iw, TW_PHI]
                yrail = yirr + trk_work[iw, TW_Y] + head * phir
                zrail = zirr + trk_work[iw, TW_Z]
                vyrail = v * dyirr + rail_vel * (trk_work[iw, TW_VY] + head * trk_work[iw, TW_VPHI])
                vzrail = v * dzirr + rail_vel * trk_work[iw, TW_VZ]
                trk_work[iw, TW_FY] = 0.0
                trk_work[iw, TW_FZ] = 0.0
                trk_work[iw, TW_MX] = 0.0
            else:
                phir = 0.0
                yrail = yirr + q[orr]
                zrail = zirr + q[orr + 1]
                vyrail = v * dyirr + rail_vel * qd[orr]
                vzrail = v * dzirr + rail_vel * qd[orr + 1]
            yrel = yw - phi * r0 - yrail
            if record:
                for j in range(NRW):
                    rec_wheel[iw, j] = 0.0
                for k in range(rec_pts.shape[1]):
                    for j in range(NRP):
                        rec_pts[iw, k, j] = 0.0
                rec_wheel[iw, RW_YREL] = yrel
                rec_wheel[iw, RW_RAIL_Y] = yrail - yirr
                rec_wheel[iw, RW_RAIL_Z] = zrail - zirr
                rec_wheel[iw, RW_RAIL_ROLL] = phir
            if model != 0:
                ylo = tab_header[itab, 0]
                yhi = tab_header[itab, 0] + tab_header[itab, 1] * (tab_header[itab, 2] - 1.0)
                # off the rail: beyond the table, or climbed past the flange-side limit
                inside = yrel > ylo and yrel < yhi and sg * yrel < ylim
                if inside:
                    plo = tab_header[itab, 5]
                    phi_ = plo + tab_header[itab, 6] * (tab_header[itab, 7] - 1.0)
                    if tab_header[itab, 7] > 1.5 and not (psi >= plo and psi <= phi_):
                        # yaw beyond the tables: an error, not a clamp (engine.run names the range)
                        if status[0] == OK:
                            status[0] = YAW_RANGE if psi == psi else DIVERGED
                            status[1] = iw
                        continue
                    _table_at(tab_header, tab_data, itab, yrel, psi, tp_all)
            else:
                inside = abs(yrel) < ylim
            if not inside:
                if status[0] == OK:
                    status[0] = DERAILED if yrel == yrel else DIVERGED
                    status[1] = iw
                continue
            first = npt
            for k in range(kpts):
                if model == 0:
                    if k > 0:
                        break
                    delta = cp[CP_CONTACT_ANGLE]
                    gap = -sg * math.tan(delta) * yrel
                    rr = r0 + sg * cp[CP_CONICITY] * yrel
                    yc = sg * ws[w, W_E]
                    lw = 0.0
                    lr = 0.0
                    lead = 0.0
                    hc = cp[CP_HERTZ_G]
                    sa = cp[CP_SEMI_A]
                    sb = cp[CP_SEMI_B]
                    ob_ = 0
                    cd = math.cos(delta)
                    sd = math.sin(delta)
                else:
                    ob_ = k * ntf
                    if tp_all[ob_ + T_VALID] < 0.5:
                        continue
                    delta = tp_all[ob_ + T_ANGLE]
                    gap = tp_all[ob_ + T_GAP]
                    rr = tp_all[ob_ + T_RADIUS]
                    lw = tp_all[ob_ + T_LAT_WHEEL]
                    lr = tp_all[ob_ + T_LAT_RAIL]
                    yc = sg * (ws[w, W_BB] + lw)
                    lead = tp_all[ob_ + T_LEAD]
                    hc = tp_all[ob_ + T_HERTZ_C]
                    sa = tp_all[ob_ + T_SEMI_A]
                    sb = tp_all[ob_ + T_SEMI_B]
                    cd = tp_all[ob_ + T_COS_ANGLE]
                    sd = tp_all[ob_ + T_SIN_ANGLE]
                # a rolled rail lifts (z up) its point at e from the rail centreline (gauge side +) by e φ
                approach = zw + phi * yc - zrail - (-sg * lr) * phir
                pen = approach - gap
                pn = pen * cd
                if not (pn > 0.0):
                    if not (pn <= 0.0):  # NaN
                        if status[0] == OK:
                            status[0] = DIVERGED
                            status[1] = iw
                    continue
                if model == 0 and cp[CP_NORMAL] > 0.5:
                    nf = cp[CP_K_LINEAR] * pn
                    cbrt = nf ** (1.0 / 3.0)
                    kn = cp[CP_K_LINEAR]
                else:
                    cbrt = math.sqrt(pn / hc)  # N^(1/3)
                    nf = cbrt * cbrt * cbrt  # N = (δn / C)^(3/2)
                    kn = 1.5 * nf / pn
                a_s = sa * cbrt
                b_s = sb * cbrt
                if model != 0:
                    ab = a_s * b_s
                    sab = math.sqrt(ab)
                    f11 = gmod * ab * tp_all[ob_ + T_C11]
                    f22 = gmod * ab * tp_all[ob_ + T_C22]
                    f23 = gmod * ab * sab * tp_all[ob_ + T_C23]
                    f33 = gmod * ab * ab * tp_all[ob_ + T_C33]
                else:
                    f11 = cp[CP_F11]
                    f22 = cp[CP_F22]
                    f23 = cp[CP_F23]
                    f33 = cp[CP_F33]
                # contact frame (yawed): x_c = (1, ψ, 0); t = (−ψ t0y, t0y, t0z); n = (−ψ n0y, n0y, n0z)
                t0y = cd
                t0z = -sg * sd
                n0y = sg * sd
                n0z = cd
                # contact point relative to the wheelset centre, r = (lead − ψ yc, yc, rr): the
                # yawed axle puts the wheel's vertical plane at x = −ψ yc, and a point of a yawed
                # flange touches ahead of (or behind) that plane by its lead (≈ r tan δ tan ψ;
                # Shabana, Zaazaa & Sugiyama 2008, ch. 5); rr is the point's height below the axle.
                # With it ω × r gives the lead's vertical slip −ω_y·lead, which the steep flange's
                # lateral direction t turns into lateral creepage (≈ −ψ tan δ sin δ on top of −ψ cos δ)
                rx = -psi * yc + lead
                # wheel contact point velocity (ground) minus rail velocity, track axes
                dvx = v + qd[o + 0] + (wy * rr - wz * yc)
                dvy = qd[o + 1] + (wz * rx - wx * rr) - vyrail
                dvz = qd[o + 2] + (wx * yc - wy * rx) - vzrail
                cx = 0.0
                cy = 0.0
                spin = 0.0
                if creep > 0 and v > 1e-3:
                    cx = (dvx + psi * dvy) / v
                    cy = (-psi * t0y * dvx + t0y * dvy + t0z * dvz) / v
                    spin = (wx * (-psi * n0y) + wy * n0y + wz * n0z) / v
                cbuf[w, npt, CB_SIDE] = side
                cbuf[w, npt, CB_K] = k
                cbuf[w, npt, CB_N] = nf
                cbuf[w, npt, CB_DELTA] = delta
                cbuf[w, npt, CB_T0Z] = t0z
                cbuf[w, npt, CB_N0Y] = n0y
                cbuf[w, npt, CB_N0Z] = n0z
                cbuf[w, npt, CB_RR] = rr
                cbuf[w, npt, CB_YC] = yc
                cbuf[w, npt, CB_F11] = f11
                cbuf[w, npt, CB_F22] = f22
                cbuf[w, npt, CB_F23] = f23
                cbuf[w, npt, CB_F33] = f33
                cbuf[w, npt, CB_CX] = cx
                cbuf[w, npt, CB_CY] = cy
                cbuf[w, npt, CB_SPIN] = spin
                # tread or flange coefficient by the point's contact angle (smooth across the root);
                # one coefficient for both zones skips the blend
                cbuf[w, npt, CB_MU] = mu_t if mu_f == mu_t else zone_friction(delta, mu_t, mu_f)
                cbuf[w, npt, CB_A] = a_s
                cbuf[w, npt, CB_B] = b_s
                cbuf[w, npt, CB_LW] = lw
                cbuf[w, npt, CB_LR] = lr
                cbuf[w, npt, CB_PN] = pn
                cbuf[w, npt, CB_LEAD] = rx
                cbuf[w, npt, CB_SHARE] = 1.0
                cbuf[w, npt, CB_KN] = kn
                cbuf[w, npt, CB_PSI] = psi
                npt += 1
            if share:
                share_overlaps(cbuf, w, first, npt)
        cbuf[w, 0, CB_NPT] = npt


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline=SECTION_INLINE)
def contact_loads(q, v, body, ws, rail, cp, trk, trk_work, acc, record, rec_wheel, rec_pts, cbuf, cdamp, cwork):
    """Pass B: per wheelset ``w``, the creep forces of its points in ``cbuf[w]`` and their loads.

    With the quasi-static spin, the spin perturbation that zeroes the linear pitch moment; per
    point Kalker's linear creep forces, saturated by Shen–Hedrick–Elkins (Zhou2023 eqs. 29–33);
    the loads on the wheelset and on the rail (lumped mass, or the flexible rail's load at the
    point); the wheelset's secant creep damping block into ``cdamp`` (:func:`creep_filter`); the
    wheel and point channels when ``record``.
    """
    nbd = 6 * body.shape[0]
    creep = int(cp[CP_CREEP])
    spin_qs = cp[CP_SPIN_QS] > 0.5
    rail_vel = 1.0 if cp[CP_RAIL_VELOCITY] > 0.5 else 0.0
    flex = trk[0, TK_ON] > 0.5
    head = trk[0, TK_HEAD]
    # on the flexible rails with their rates in the creepages the block is the saturated law's secant
    # ε K G (track.flexible_creep_filter: the light rail head slides where the tangent vanishes)
    secant = flex and rail_vel > 0.0
    for w in range(ws.shape[0]):
        npt = int(cbuf[w, 0, CB_NPT])
        o = 6 * int(ws[w, W_BODY])
        phi = q[o + 3]
        psi = q[o + 5]
        # quasi-static spin: the spin perturbation that zeroes the pitch moment Σ r Fx, linear
        # first, then (saturated creep) of the saturated forces
        dom = 0.0
        den = 0.0  # Σ f11 r²: also the creep damping's elimination of the pitch rate (row 6 below)
        if spin_qs and creep > 0 and v > 1e-3:
            num = 0.0
            for ip in range(npt):
                num += cbuf[w, ip, CB_F11] * cbuf[w, ip, CB_RR] * cbuf[w, ip, CB_CX]
                den += cbuf[w, ip, CB_F11] * cbuf[w, ip, CB_RR] * cbuf[w, ip, CB_RR]
            if den > 0.0:
                dom = -v * num / den
                if creep > 1:
                    dom = saturated_spin(cbuf, w, npt, v, dom, den)
        # creep damping block of this wheelset (for creep_filter); with the quasi-static spin the
        # pitch rate is eliminated: ∂cx/∂q̇ = gx − rr Σ f11 rr gx / Σ f11 rr² (row 6)
        ncd_col = NCD if rail_vel > 0.0 else 5
        for i in range(NCD):
            for j in range(ncd_col):
                cdamp[w, i, j] = 0.0
        want_cd = creep > 0 and v > 1e-3
        if want_cd:
            for j in range(NCD):
                cwork[6, j] = 0.0
            if spin_qs and den > 0.0:
                # Σ f11 rr gx / den with gx of :func:`_creep_rows` (row 0)
                for ip in range(npt):
                    f = cbuf[w, ip, CB_F11] * cbuf[w, ip, CB_RR] / (den * v)
                    yc = cbuf[w, ip, CB_YC]
                    ro = 5 + 2 * int(cbuf[w, ip, CB_SIDE])
                    cwork[6, 0] += f
                    cwork[6, 1] += f * psi
                    cwork[6, 3] -= f * psi * cbuf[w, ip, CB_RR]
                    cwork[6, 4] += f * (-yc + psi * cbuf[w, ip, CB_LEAD])
                    cwork[6, ro] -= f * psi * rail_vel
        fwy0 = 0.0
        fwz0 = 0.0
        fwy1 = 0.0
        fwz1 = 0.0
        ang0 = 0.0
        ang1 = 0.0
        nact0 = 0
        nact1 = 0
        for ip in range(npt):
            side = int(cbuf[w, ip, CB_SIDE])
            iw = 2 * w + side
            orr = nbd + 2 * iw
            nf = cbuf[w, ip, CB_N]
            t0y = cbuf[w, ip, CB_N0Z]  # = cos δ
            t0z = cbuf[w, ip, CB_T0Z]
            n0y = cbuf[w, ip, CB_N0Y]
            n0z = cbuf[w, ip, CB_N0Z]
            rr = cbuf[w, ip, CB_RR]
            yc = cbuf[w, ip, CB_YC]
            cx = cbuf[w, ip, CB_CX] + dom * rr / v if dom != 0.0 else cbuf[w, ip, CB_CX]
            cy = cbuf[w, ip, CB_CY]
            spin = cbuf[w, ip, CB_SPIN] + dom * n0y / v if dom != 0.0 else cbuf[w, ip, CB_SPIN]
            fx = 0.0
            fy = 0.0
            mz = 0.0
            if creep > 0 and v > 1e-3:
                fx = -cbuf[w, ip, CB_F11] * cx
                fy = -cbuf[w, ip, CB_F22] * cy - cbuf[w, ip, CB_F23] * spin
                mz = cbuf[w, ip, CB_F23] * cy - cbuf[w, ip, CB_F33] * spin
                fxl = fx
                fyl = fy
                mzl = mz
                eps = 1.0
                slope = 0.0
                if creep > 1:
                    eps = she_factor(fx, fy, cbuf[w, ip, CB_MU], nf)
                    slope = 0.0 if secant else she_slope(fx, fy, cbuf[w, ip, CB_MU], nf)
                    fx *= eps
                    fy *= eps
                    mz *= eps
                # tangent creep damping C = Σ H T K G: G = ∂(cx, cy, spin)/∂q̇, K the creep coefficients,
                # T = ε I + (dε/dβ)/(|F| μN) F Fᵀ the saturation's tangent (β from Fx, Fy only; the
                # secant ε I where ``secant``)
                _creep_rows(cbuf, w, ip, psi, v, rail_vel, cwork)
                for j in range(NCD):
                    cwork[0, j] -= rr * cwork[6, j]
                f11 = cbuf[w, ip, CB_F11]
                f22 = cbuf[w, ip, CB_F22]
                f23 = cbuf[w, ip, CB_F23]
                f33 = cbuf[w, ip, CB_F33]
                for j in range(ncd_col):
                    p0 = f11 * cwork[0, j]
                    p1 = f22 * cwork[1, j] + f23 * cwork[2, j]
                    p2 = f33 * cwork[2, j] - f23 * cwork[1, j]
                    if p0 == 0.0 and p1 == 0.0 and p2 == 0.0:
                        continue
                    dot = slope * (fxl * p0 + fyl * p1)
                    tp0 = eps * p0 + dot * fxl
                    tp1 = eps * p1 + dot * fyl
                    tp2 = eps * p2 + dot * mzl
                    for i in range(5):
                        cdamp[w, i, j] += cwork[3, i] * tp0 + cwork[4, i] * tp1 + cwork[5, i] * tp2
                    ro = 5 + 2 * side
                    cdamp[w, ro, j] += cwork[3, ro] * tp0 + cwork[4, ro] * tp1
                    cdamp[w, ro + 1, j] += cwork[4, ro + 1] * tp1
            rx = cbuf[w, ip, CB_LEAD]
            # force on the wheel: −N n + Fx x_c + Fy t   (track axes)
            fvx = -nf * (-psi * n0y) + fx + fy * (-psi * t0y)
            fvy = -nf * n0y + fx * psi + fy * t0y
            fvz = -nf * n0z + fy * t0z
            # moment about the wheelset centre: r × f + Mz n
            mx = yc * fvz - rr * fvy + mz * (-psi * n0y)
            my = rr * fvx - rx * fvz + mz * n0y
            mzz = rx * fvy - yc * fvx + mz * n0z
            acc[o + 0] += fvx
            acc[o + 1] += fvy
            acc[o + 2] += fvz
            acc[o + 3] += mx
            # pitch DOF = rotation about the axle a = (−ψ, 1, φ)
            acc[o + 4] += -psi * mx + my + phi * mzz
            acc[o + 5] += mzz
            if flex:
                # the wheel's load on the rail at (e, −h) from the rail's torsion axis: M = e Fz + h Fy
                e_r = -(-1.0 if side == 0 else 1.0) * cbuf[w, ip, CB_LR]
                trk_work[iw, TW_FY] -= fvy
                trk_work[iw, TW_FZ] -= fvz
                trk_work[iw, TW_MX] -= e_r * fvz + head * fvy
            elif rail[iw, R_RIGID] < 0.5:
                acc[orr] -= fvy
                acc[orr + 1] -= fvz
            delta = cbuf[w, ip, CB_DELTA]
            if side == 0:
                fwy0 += fvy
                fwz0 += fvz
                nact0 += 1
                if delta > ang0:
                    ang0 = delta
            else:
                fwy1 += fvy
                fwz1 += fvz
                nact1 += 1
                if delta > ang1:
                    ang1 = delta
            k = int(cbuf[w, ip, CB_K])
            if record and k < rec_pts.shape[1]:
                rec_pts[iw, k, RP_NORMAL] = nf
                rec_pts[iw, k, RP_ANGLE] = delta
                rec_pts[iw, k, RP_CX] = cx
                rec_pts[iw, k, RP_CY] = cy
                rec_pts[iw, k, RP_SPIN] = spin
                rec_pts[iw, k, RP_FX] = fx
                rec_pts[iw, k, RP_FY] = fy
                rec_pts[iw, k, RP_MZ] = mz
                rec_pts[iw, k, RP_LAT_WHEEL] = cbuf[w, ip, CB_LW]
                rec_pts[iw, k, RP_LAT_RAIL] = cbuf[w, ip, CB_LR]
                rec_pts[iw, k, RP_SEMI_A] = cbuf[w, ip, CB_A]
                rec_pts[iw, k, RP_SEMI_B] = cbuf[w, ip, CB_B]
                rec_pts[iw, k, RP_RADIUS] = rr
                rec_pts[iw, k, RP_PENETRATION] = cbuf[w, ip, CB_PN]
                rec_pts[iw, k, RP_LEAD] = rx + psi * yc  # the lead: ahead of the axle's vertical plane
        if spin_qs:
            acc[o + 4] = 0.0
        if record:
            for side in range(2):
                iw = 2 * w + side
                sg = -1.0 if side == 0 else 1.0
                fwy = fwy0 if side == 0 else fwy1
                fwz = fwz0 if side == 0 else fwz1
                rec_wheel[iw, RW_FY] = fwy
                rec_wheel[iw, RW_FZ] = fwz
                rec_wheel[iw, RW_Q] = -sg * fwy
                rec_wheel[iw, RW_P] = -fwz
                rec_wheel[iw, RW_MAX_ANGLE] = ang0 if side == 0 else ang1
                rec_wheel[iw, RW_NACTIVE] = nact0 if side == 0 else nact1


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline=SECTION_INLINE)
def contact_forces(q, qd, s_ref, v, body, ws, rail, cp, tab_header, tab_data, trk, trk_tab, trk_work, frames, acc,
                   record, rec_wheel, rec_pts, status, cbuf, tp_all, cdamp, cwork):
    """Wheel–rail contact loads of every wheelset into ``acc``: pass A over all wheelsets, then pass B.

    Each pass runs once per evaluation with its loop over the wheelsets inside: inlined into
    :func:`.rhs.rhs`, a pass's array arguments are bound (and reference-counted) once per call, so
    a call per wheelset would repeat that for every wheelset. :func:`.rhs.rhs` calls the two passes
    itself (one level of inlining compiles faster than two); this entry serves the checked Python
    entries (:mod:`.checked`).
    """
    contact_points(q, qd, s_ref, v, body, ws, cp, tab_header, tab_data, trk, trk_tab, trk_work, frames, record,
                   rec_wheel, rec_pts, status, cbuf, tp_all)
    contact_loads(q, v, body, ws, rail, cp, trk, trk_work, acc, record, rec_wheel, rec_pts, cbuf, cdamp, cwork)
