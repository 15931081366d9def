"""The track under the wheels: lumped rail masses on spring–dampers, or the flexible rails'
modal states on their moving windows (backend.physics.track.flexible).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..layout import (
    R_CY,
    R_CZ,
    R_F0Z,
    R_KY,
    R_KZ,
    R_RIGID,
    TK_BLOCK,
    TK_DX,
    TK_FRONT,
    TK_HEAD,
    TK_LEAD_OFFSET,
    TK_LENGTH,
    TK_MODES,
    TK_NGRID,
    TK_OFFSET,
    TK_ON,
    TK_SHIFT_SPANS,
    TK_SPAN,
    TK_X0,
    TW_FY,
    TW_VY,
    TW_X,
    TW_Y,
    W_CAR,
)
from .common import (
    CB_KN,
    CB_LEAD,
    CB_N0Y,
    CB_N0Z,
    CB_NPT,
    CB_PSI,
    CB_RR,
    CB_SIDE,
    CB_YC,
    FASTMATH,
    SECTION_INLINE,
    solve_in_place,
)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline=SECTION_INLINE)
def lumped_rail_forces(q, qd, rail, nbd, acc):
    """Support spring–dampers of the lumped rail masses (one per wheel, lateral and vertical)."""
    nwh = rail.shape[0]
    for iw in range(nwh):
        orr = nbd + 2 * iw
        if rail[iw, R_RIGID] > 0.5:
            continue
        acc[orr] += -rail[iw, R_KY] * q[orr] - rail[iw, R_CY] * qd[orr]
        acc[orr + 1] += -rail[iw, R_KZ] * q[orr + 1] - rail[iw, R_CZ] * qd[orr + 1] + rail[iw, R_F0Z]


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _shape_index(trk, x):
    """Grid cell and fraction of the window position x on the mode-shape grid (clamped)."""
    n_grid = int(trk[0, TK_NGRID])
    u = x / trk[0, TK_DX]
    if not (u > 0.0):
        u = 0.0
    i = int(u)
    if i > n_grid - 2:
        i = n_grid - 2
    return i, u - i


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _block_rows(trk, trk_tab, i, d):
    """Mode range [m0, m1) of direction d (lateral, vertical, roll) and the mode-shape table's rows
    i and i + 1 over it (views)."""
    m0 = int(trk[0, TK_BLOCK + d])
    m1 = int(trk[0, TK_BLOCK + d + 1])
    return m0, m1, trk_tab[i, m0:m1], trk_tab[i + 1, m0:m1]


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _shape_sums(a, b, g, f, left, right):
    """Σ_k (g a_k + f b_k) left_k and the same over right: the modal sums of both rails at one
    window position (a, b the table rows around it, g = 1 − f the interpolation weights)."""
    sl = 0.0
    sr = 0.0
    for k in range(a.shape[0]):
        sh = a[k] * g + b[k] * f
        sl += sh * left[k]
        sr += sh * right[k]
    return sl, sr


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def flexible_wheelset_motion(q, qd, trk, trk_tab, win, x, rates, tw, iw):
    """Displacement (y, z, roll) of both rails of window ``win`` at window position x into tw[iw]
    (left) and tw[iw + 1] (right), and their rates when ``rates`` (else zeros: the rails' rates
    enter only the creepages, and only with ``CP_RAIL_VELOCITY``).

    The two wheels of a wheelset stand at the same window position, so each rail's modal sum
    Σ φ_m(x) η_m runs over one interpolated row of the mode-shape table. The sums run over
    slices (contiguous views indexed from 0): numba then proves the index non-negative, drops
    the negative-index wrap-around, and LLVM vectorises the loops. Measured on the 1-car yard
    example (189 modes per rail): this and :func:`flexible_rail_accelerations` take 0.5 µs per
    right-hand side, against 2.9 µs with the table and the state indexed by the absolute mode
    number."""
    r = int(trk[0, TK_MODES])
    bl = int(trk[win, TK_OFFSET])
    br = bl + r
    i, f = _shape_index(trk, x)
    g = 1.0 - f
    for d in range(3):
        m0, m1, a, b = _block_rows(trk, trk_tab, i, d)
        ul, ur = _shape_sums(a, b, g, f, q[bl + m0:bl + m1], q[br + m0:br + m1])
        tw[iw, TW_Y + d] = ul
        tw[iw + 1, TW_Y + d] = ur
        vl, vr = _shape_sums(a, b, g, f, qd[bl + m0:bl + m1], qd[br + m0:br + m1]) if rates else (0.0, 0.0)
        tw[iw, TW_VY + d] = vl
        tw[iw + 1, TW_VY + d] = vr
    tw[iw, TW_X] = x
    tw[iw + 1, TW_X] = x


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def flexible_rail_accelerations(q, qd, ws, trk, trk_tab, trk_modal, tw, acc):
    """Modal accelerations of the rails of every window: −Ω² η − C η̇ + Φ(x_w)ᵀ (the wheels' loads
    on the rail) (mass-normalised eigenmodes, modal damping; backend.physics.track.flexible.reduced).
    Window k carries the wheels of car k; both wheels of a wheelset load their rails at one window
    position (one interpolated table row). Loops over slices, as in
    :func:`flexible_wheelset_motion`, so that they vectorise."""
    r = int(trk[0, TK_MODES])
    omega2 = trk_modal[0]
    damp = trk_modal[1]
    for win in range(trk.shape[0]):
        for side in range(2):
            base = int(trk[win, TK_OFFSET]) + side * r
            eta = q[base:base + r]
            etad = qd[base:base + r]
            out = acc[base:base + r]
            for m in range(r):
                out[m] = -omega2[m] * eta[m] - damp[m] * etad[m]
    for w in range(tw.shape[0] // 2):
        iw = 2 * w
        bl = int(trk[int(ws[w, W_CAR]), TK_OFFSET])
        br = bl + r
        i, f = _shape_index(trk, tw[iw, TW_X])
        g = 1.0 - f
        for d in range(3):
            ll = tw[iw, TW_FY + d]
            lr = tw[iw + 1, TW_FY + d]
            m0, m1, a, b = _block_rows(trk, trk_tab, i, d)
            al = acc[bl + m0:bl + m1]
            ar = acc[br + m0:br + m1]
            for k in range(a.shape[0]):
                sh = a[k] * g + b[k] * f
                al[k] += ll * sh
                ar[k] += lr * sh


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def flexible_window_shift(q, qd, a_prev, trk, trk_shift, tmp, s_ref):
    """Move a window on by whole fastener spans when its leading wheel nears its end: each
    rail's modal state (and its rates and last accelerations) projected on the moved window's
    modes (the field leaving the window is dropped, the part entering starts at rest)."""
    r = int(trk[0, TK_MODES])
    for win in range(trk.shape[0]):
        if s_ref + trk[win, TK_LEAD_OFFSET] - trk[win, TK_X0] <= trk[win, TK_LENGTH] - trk[win, TK_FRONT]:
            continue
        for side in range(2):
            base = int(trk[win, TK_OFFSET]) + side * r
            for vec in (q, qd, a_prev):
                for m in range(r):
                    acc_ = 0.0
                    for k in range(r):
                        acc_ += trk_shift[m, k] * vec[base + k]
                    tmp[m] = acc_
                for m in range(r):
                    vec[base + m] = tmp[m]
        trk[win, TK_X0] += trk[win, TK_SHIFT_SPANS] * trk[win, TK_SPAN]


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _dot(x, y):
    acc = 0.0
    for k in range(x.shape[0]):
        acc += x[k] * y[k]
    return acc


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _axpy(alpha, x, y):
    """y += alpha x"""
    for k in range(x.shape[0]):
        y[k] += alpha * x[k]


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline=SECTION_INLINE)
def _contact_stiffness(dmat, cbuf, w, bdt2):
    """Add β Δt² Σ k_n g gᵀ of wheelset ``w``'s contact points to its local block ``dmat``.

    g is the gradient of the point's normal approach δn over the local DOFs (wheelset x, y, z,
    roll, yaw; the rail head's lateral and vertical under each wheel): δn grows with the wheel's
    contact point moving along n = (−ψ n0y, n0y, n0z) relative to the rail's, the point at
    (rx, yc, rr) from the wheelset centre. The force on the wheel is −N n, so its generalised
    forces are −N g and the tangent stiffness k_n g gᵀ, k_n = dN/dδn (``CB_KN``).
    """
    npt = int(cbuf[w, 0, CB_NPT])
    for ip in range(npt):
        kn = cbuf[w, ip, CB_KN] * bdt2
        if not (kn > 0.0):
            continue
        psi = cbuf[w, ip, CB_PSI]
        n0y = cbuf[w, ip, CB_N0Y]
        n0z = cbuf[w, ip, CB_N0Z]
        rr = cbuf[w, ip, CB_RR]
        yc = cbuf[w, ip, CB_YC]
        rx = cbuf[w, ip, CB_LEAD]
        ro = 5 + 2 * int(cbuf[w, ip, CB_SIDE])
        g0 = -psi * n0y
        g3 = -rr * n0y + yc * n0z
        g4 = n0y * (psi * yc + rx)
        idx = (0, 1, 2, 3, 4, ro, ro + 1)
        gv = (g0, n0y, n0z, g3, g4, -n0y, -n0z)
        for i in range(7):
            ki = kn * gv[i]
            for j in range(7):
                dmat[idx[i], idx[j]] += ki * gv[j]


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def flexible_creep_filter(a, cdamp, cbuf, cidx, cmass, kdt, kdt_rail, bdt2, winv, ws, trk, trk_tab, tw, fw):
    """The implicit treatment of the creep damping, the normal contact stiffness and the rails' modal
    damping on the flexible track with the rails' rates in the creepages:
    a ← (M + Δt C_m + Jᵀ (Δt K C + β Δt² S) J)⁻¹ M a over the wheelsets and the rails' modes together.

    C is each wheelset's creep damping block (``contact_loads``; local DOFs wheelset x, y, z, roll,
    yaw and the rail head's lateral y + h φ and vertical z under each wheel), S its contacts' tangent
    normal stiffness (:func:`_contact_stiffness`; ``bdt2`` = β Δt², 0 leaves it out), J maps the
    global rates to those local rates (the wheelset's own DOFs; for the rails the mode shapes at the
    wheel, Σ φ_m(x) η̇_m), M the masses (1 for the mass-normalised modes), K = κ on the rows of each
    kind: ``kdt`` = κΔt on the wheelset's, ``kdt_rail`` on the rails'. C_m is the modes' own (modal)
    damping, ``winv`` = 1 / (1 + Δt c_m) per mode (ones: left out). The wheels of one car load the
    same window's modes, so their rail coordinates are coupled through the rail's point and transfer
    mobilities R_kl = Σ_m φ_m(x_k) φ_m(x_l) / (1 + Δt c_m) (+ h² over the roll modes for the head's
    lateral motion). With D = Δt K C + β Δt² S per wheelset, W = I + Δt C_m and x the filtered local
    accelerations, (I + J M̃⁻¹ Jᵀ D) x = J M̃⁻¹ M a (M̃ = M on the wheelsets, W on the modes): the
    wheelset DOFs are eliminated per wheelset (5 × 5), the rails' 4 coordinates of every wheelset are
    solved per window (4 n × 4 n for its n wheelsets), and the modes take W⁻¹ (a − Jᵀ D x). The
    creep and damping parts are the linearly implicit (Rosenbrock–Euler) correction of
    ``creep_filter`` on the lumped rails, whose point mobility is 1/m; the stiffness part lowers the
    contact modes' frequency as seen by the explicit step (``RAIL_CONTACT_BETA``). A steady state
    (a = 0) is unchanged.

    Three things the creep part needs, each measured on the 1-car yard run against the explicit
    step of 1–2 µs (docs/track.md):
    - the transfer mobilities: 1–2 % of the point mobility laterally and up to 7 % vertically between
      wheelsets 2.5 m apart, but without them Q/P is 1.70 at 15 km/h where the explicit step gives 0.61;
    - C the secant of the saturated creep law (``contact_loads``), not its tangent: where a rail head
      of 5 kg slides, the tangent vanishes along the force and the saturated force, explicit on that
      mass, sustains a slip of μ N Δt / m ≈ 0.25 m/s (at 15 km/h a 25 kN offset in one wheel's Q for
      20 m of line);
    - κ = 2 on the rails' rows (``RAIL_CREEP_KAPPA``).
    The vertical load's torsion arm on the rail (e Fz about the torsion axis) is left out of J: it
    changes the step's stability margin, not the accelerations of a steady state.

    ``fw``: the work arrays of :func:`flexible_creep_work`.
    """
    shp, rmob, wmat, wrhs, emat, evec, brl, big, brhs, wlist, dmat, shw = fw
    r = int(trk[0, TK_MODES])
    head = trk[0, TK_HEAD]
    m_lat0 = int(trk[0, TK_BLOCK])
    m_vert0 = int(trk[0, TK_BLOCK + 1])
    m_roll0 = int(trk[0, TK_BLOCK + 2])
    m_end = int(trk[0, TK_BLOCK + 3])
    for win in range(trk.shape[0]):
        bl = int(trk[win, TK_OFFSET])
        br = bl + r
        n = 0
        for w in range(ws.shape[0]):
            if int(ws[w, W_CAR]) != win:
                continue
            i, f = _shape_index(trk, tw[2 * w, TW_X])
            g = 1.0 - f
            row = shp[n, 0:r]
            roww = shw[n, 0:r]
            ta = trk_tab[i, 0:r]
            tb = trk_tab[i + 1, 0:r]
            wv = winv[0:r]
            for m in range(row.shape[0]):
                row[m] = ta[m] * g + tb[m] * f
                roww[m] = row[m] * wv[m]
            wlist[n] = w
            # D = Δt K C (+ β Δt² S)
            d = dmat[n]
            for i in range(9):
                kk = kdt if i < 5 else kdt_rail
                for j in range(9):
                    d[i, j] = kk * cdamp[w, i, j]
            if bdt2 > 0.0:
                _contact_stiffness(d, cbuf, w, bdt2)
            n += 1
        if n == 0:
            # no wheel on this window: its modes take their damping's W⁻¹ alone
            for m in range(r):
                a[bl + m] *= winv[m]
                a[br + m] *= winv[m]
            continue
        # mobilities between the window's wheel positions (both rails share the window's modes); the
        # sums run over slices, which numba indexes without the wrap-around check, so they vectorise
        for k in range(n):
            for j in range(k, n):
                sy = _dot(shp[k, m_lat0:m_vert0], shw[j, m_lat0:m_vert0])
                sz = _dot(shp[k, m_vert0:m_roll0], shw[j, m_vert0:m_roll0])
                sr = _dot(shp[k, m_roll0:m_end], shw[j, m_roll0:m_end])
                rmob[0, k, j] = sy + head * head * sr
                rmob[0, j, k] = rmob[0, k, j]
                rmob[1, k, j] = sz
                rmob[1, j, k] = sz
        for k in range(n):
            w = wlist[k]
            d = dmat[k]
            # the rails' local accelerations J W⁻¹ a under this wheelset: left y, z, right y, z
            brl[k, 0] = (_dot(shw[k, m_lat0:m_vert0], a[bl + m_lat0:bl + m_vert0])
                         + head * _dot(shw[k, m_roll0:m_end], a[bl + m_roll0:bl + m_end]))
            brl[k, 1] = _dot(shw[k, m_vert0:m_roll0], a[bl + m_vert0:bl + m_roll0])
            brl[k, 2] = (_dot(shw[k, m_lat0:m_vert0], a[br + m_lat0:br + m_vert0])
                         + head * _dot(shw[k, m_roll0:m_end], a[br + m_roll0:br + m_end]))
            brl[k, 3] = _dot(shw[k, m_vert0:m_roll0], a[br + m_vert0:br + m_roll0])
            # wheelset block: (I + M_w⁻¹ D_ww) [p | Q] = [b_w | M_w⁻¹ D_wr]
            rhs = wrhs[k]
            for i in range(5):
                km = 1.0 / cmass[w, i]
                for j in range(5):
                    wmat[i, j] = km * d[i, j]
                wmat[i, i] += 1.0
                rhs[i, 0] = a[cidx[w, i]]
                for j in range(4):
                    rhs[i, 1 + j] = km * d[i, 5 + j]
            solve_in_place(wmat, rhs, wmat.shape[0])
            # E = D_rr − D_rw Q and e = D_rw p
            for i in range(4):
                e = 0.0
                for m in range(5):
                    e += d[5 + i, m] * rhs[m, 0]
                evec[k, i] = e
                for j in range(4):
                    acc = d[5 + i, 5 + j]
                    for m in range(5):
                        acc -= d[5 + i, m] * rhs[m, 1 + j]
                    emat[k, i, j] = acc
        # the rails' coordinates of the window: (I + R E) x_r = b_r − R e, with R_(k,i),(l,i) = the
        # mobility of coordinate i's direction between wheelsets k and l (same rail, same direction;
        # the rails and the directions are not coupled by the modes)
        nr = 4 * n
        for k in range(n):
            for i in range(4):
                ri = 4 * k + i
                dd = i % 2
                acc = brl[k, i]
                for j in range(n):
                    acc -= rmob[dd, k, j] * evec[j, i]
                brhs[ri, 0] = acc
                for j in range(n):
                    rkj = rmob[dd, k, j]
                    for c in range(4):
                        big[ri, 4 * j + c] = rkj * emat[j, i, c]
                big[ri, ri] += 1.0
        solve_in_place(big, brhs, nr)
        # back: the wheelsets' x_w = p − Q x_r; the modes a − Jᵀ z with z = D_rw x_w + D_rr x_r
        for k in range(n):
            w = wlist[k]
            d = dmat[k]
            rhs = wrhs[k]
            for i in range(5):
                acc = rhs[i, 0]
                for j in range(4):
                    acc -= rhs[i, 1 + j] * brhs[4 * k + j, 0]
                a[cidx[w, i]] = acc
            for i in range(4):
                z = 0.0
                for m in range(5):
                    z += d[5 + i, m] * a[cidx[w, m]]
                for j in range(4):
                    z += d[5 + i, 5 + j] * brhs[4 * k + j, 0]
                evec[k, i] = z  # reused: the correction's local loads
        for k in range(n):
            _axpy(-evec[k, 0], shp[k, m_lat0:m_vert0], a[bl + m_lat0:bl + m_vert0])
            _axpy(-head * evec[k, 0], shp[k, m_roll0:m_end], a[bl + m_roll0:bl + m_end])
            _axpy(-evec[k, 1], shp[k, m_vert0:m_roll0], a[bl + m_vert0:bl + m_roll0])
            _axpy(-evec[k, 2], shp[k, m_lat0:m_vert0], a[br + m_lat0:br + m_vert0])
            _axpy(-head * evec[k, 2], shp[k, m_roll0:m_end], a[br + m_roll0:br + m_end])
            _axpy(-evec[k, 3], shp[k, m_vert0:m_roll0], a[br + m_vert0:br + m_roll0])
        for m in range(r):
            a[bl + m] *= winv[m]
            a[br + m] *= winv[m]


@njit(cache=True)
def flexible_creep_work(ws, trk):
    """Work arrays of :func:`flexible_creep_filter` for the wheelsets ``ws`` on the windows ``trk``."""
    r = max(1, int(trk[0, TK_MODES]))
    nmax = 1
    for w in range(ws.shape[0]):
        if trk[0, TK_ON] > 0.5 and int(ws[w, W_CAR]) >= trk.shape[0]:
            raise ValueError("flexible track: a wheelset's car has no rail window")
    if trk[0, TK_ON] > 0.5:
        for win in range(trk.shape[0]):
            c = 0
            for w in range(ws.shape[0]):
                if int(ws[w, W_CAR]) == win:
                    c += 1
            nmax = max(nmax, c)
    return (np.zeros((nmax, r)), np.zeros((2, nmax, nmax)), np.zeros((5, 5)), np.zeros((nmax, 5, 5)),
            np.zeros((nmax, 4, 4)), np.zeros((nmax, 4)), np.zeros((nmax, 4)), np.zeros((4 * nmax, 4 * nmax)),
            np.zeros((4 * nmax, 1)), np.zeros(nmax, np.int64), np.zeros((nmax, 9, 9)), np.zeros((nmax, r)))
