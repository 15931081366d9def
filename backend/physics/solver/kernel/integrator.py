"""The time loop: Zhai's explicit two-step method over the right-hand side, the implicit
creep-damping correction, the speed profile, the recording.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..layout import (
    CP_RAIL_VELOCITY,
    DIVERGED,
    G_FLOOR_DX,
    G_FLOOR_DZ,
    G_GRAVITY,
    NRP,
    NRW,
    NTW,
    OK,
    TK_MODES,
    TK_ON,
    W_BODY,
)
from .common import (
    CD_ROWS,
    FASTMATH,
    NCB,
    NCD,
    NFRAME,
    RAIL_CONTACT_BETA,
    RAIL_CREEP_KAPPA,
    borrowed,
    solve_in_place,
)
from .frames import body_point_acceleration
from .rhs import rhs
from .track import flexible_creep_filter, flexible_creep_work, flexible_window_shift


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def speed_at(sp, s):
    """Speed [m/s] and dv/ds [1/s] at chainage s from the profile table sp (n, 2)."""
    n = sp.shape[0]
    if n == 1:
        return sp[0, 1], 0.0
    if not (s > sp[0, 0]):
        return sp[0, 1], 0.0
    if s >= sp[n - 1, 0]:
        return sp[n - 1, 1], 0.0
    for j in range(n - 1):
        if s <= sp[j + 1, 0]:
            d = sp[j + 1, 0] - sp[j, 0]
            f = (s - sp[j, 0]) / d
            return (1.0 - f) * sp[j, 1] + f * sp[j + 1, 1], (sp[j + 1, 1] - sp[j, 1]) / d
    return sp[n - 1, 1], 0.0


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def creep_filter(a, cdamp, cidx, cmass, kdt, mat, vec, nsol):
    """Implicit treatment of the creep damping: per wheelset block a ← (I + kdt M⁻¹C)⁻¹ a.

    At low speed the creep forces act as dampers of order f/v on the wheelset (and rail) rates,
    far stiffer than any other term (Zhou2023 eq. 28 with Kalker's coefficients: f22/v ≈ 7e6 N·s/m
    per wheel at 5 km/h against a 1 t wheelset), and bound an explicit step to Δt < m v / f.
    Dividing the block's accelerations by I + κΔt M⁻¹C (C the secant creep damping matrix of
    :func:`rhs` — the tangent of the saturated creep law —, M the block's masses and inertias)
    is a linearly implicit (Rosenbrock–Euler, κ = 1) correction: a steady state (q̈ = 0) is
    unchanged, a damped rate relaxes in ≈ κΔt instead of m/c, and the damped modes' effective
    Δt·λ = Δtλ/(1 + κΔtλ) stays below 1, inside the stability interval of Zhai's velocity update.
    The price is an added inertia ≈ κΔt·c on the block for motions faster than the creep
    relaxation: negligible where creep forces dominate the inertia (low speed), harmful near a
    hunting limit (it lowers the critical speed) — the engine therefore uses it only where the
    explicit bound is the limit (``creep_damping = "auto"``). ``cidx`` maps the local DOFs to global ones (−1: not a
    DOF, e.g. a rigid rail), ``cmass`` their masses [kg, kg m²]; ``mat``, ``vec`` work arrays.
    ``nsol`` = 5 when the rail rates do not enter the creepages (the rail columns of C are zero:
    the block is [[A_ww, 0], [A_rw, I]] and only the wheelset's 5 × 5 part is solved), else NCD.
    """
    nws = cdamp.shape[0]
    for w in range(nws):
        ncol = nsol
        for i in range(NCD):
            gi = cidx[w, i]
            if gi < 0 and i >= nsol:
                continue  # no rail DOF here (a rigid rail; the flexible track): nothing to solve
            km = kdt / cmass[w, i]
            for j in range(ncol):
                mat[i, j] = km * cdamp[w, i, j] if (gi >= 0 and cidx[w, j] >= 0) else 0.0
            if i < ncol:
                mat[i, i] += 1.0
            vec[i, 0] = a[gi] if gi >= 0 else 0.0
        solve_in_place(mat, vec, nsol)  # the columns from nsol on are not read
        for i in range(nsol, NCD):  # rails: x_r = a_r − A_rw x_w
            if cidx[w, i] < 0:
                continue
            acc = vec[i, 0]
            for j in range(nsol):
                acc -= mat[i, j] * vec[j, 0]
            vec[i, 0] = acc
        for i in range(NCD):
            gi = cidx[w, i]
            if gi >= 0:
                a[gi] = vec[i, 0]


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def run_loop(
    q,
    qd,
    s_start,
    t_start,
    dt,
    n_steps,
    rec_every,
    speed_profile,
    body,
    conn,
    ws,
    rail,
    cp,
    tab_header,
    tab_data,
    line,
    line_s0,
    line_ds,
    lim,
    lim_tab,
    gp,
    cpl,
    trk,
    trk_tab,
    trk_modal,
    trk_shift,
    car_body_index,
    out_t,
    out_s,
    out_v,
    out_wheel,
    out_pts,
    out_lim,
    out_cpl,
    out_ws,
    out_car,
    out_state,
    s_stop,
    status,
    creep_kappa,
    cidx,
    cmass,
    a_prev,
    step0,
    step_end,
    irec0,
    clock,
):
    """Integrate ``n_steps`` Zhai steps in compiled code and record every ``rec_every`` steps.

    Zhai's explicit two-step method (Zhai 1996):
    X_{n+1} = X_n + Ẋ_n Δt + (½ + ψ) Ẍ_n Δt² − ψ Ẍ_{n−1} Δt²,
    Ẋ_{n+1} = Ẋ_n + (1 + φ) Ẍ_n Δt − φ Ẍ_{n−1} Δt, ψ = φ = ½ (0 on the first step).
    The reference chainage follows ṡ = v(s) (forward Euler on the same step).
    With ``creep_kappa`` > 0 the wheelset blocks' accelerations pass through
    :func:`creep_filter` (κ = ``creep_kappa``; ``cidx``, ``cmass`` its DOF map and masses)
    before the update: the creep damping is treated implicitly; 0 keeps the explicit method.

    The loop may run in chunks: one call takes the steps ``step0 <= step < step_end`` of the
    run (``step0 = 0``, ``step_end > n_steps``: the whole run), starting from ``q``, ``qd``,
    ``a_prev`` (the previous step's accelerations, zeros at the start), the reference chainage
    ``s_start`` and time ``t_start``, with ``irec0`` records already written. It leaves the
    state for the next chunk in ``q``, ``qd``, ``a_prev`` and ``clock`` = (s, t): chunked and
    whole runs take the same operations in the same order.

    Returns the number of records written (``irec0`` included); ``status`` = (code, wheel,
    step, finished): ``finished`` is 1 when the run ended (its last step, the stop chainage or
    a failure), 0 when this chunk ended before it.
    """
    n = q.shape[0]
    nb = body.shape[0]
    frames = np.zeros((nb, NFRAME))
    a = np.zeros(n)
    nwh = 2 * ws.shape[0]
    kp = out_pts.shape[2]
    rec_wheel = np.zeros((nwh, NRW))
    rec_pts = np.zeros((nwh, kp, NRP))
    rec_lim = np.zeros((lim.shape[0], 4))
    rec_cpl = np.zeros(cpl.shape[0])
    work = np.zeros((22, 3))
    cbuf = np.zeros((ws.shape[0], 2 * int(tab_header[0, 3]) + 2, NCB))
    tp_all = np.zeros(int(tab_header[0, 3]) * int(tab_header[0, 4]))
    cdamp = np.zeros((ws.shape[0], NCD, NCD))
    cwork = np.zeros((CD_ROWS, NCD))
    cmat = np.zeros((NCD, NCD))
    trk_work = np.zeros((nwh, NTW))
    trk_tmp = np.zeros(max(1, int(trk[0, TK_MODES])))
    flex = trk[0, TK_ON] > 0.5
    cvec = np.zeros((NCD, 1))
    kdt = creep_kappa * dt
    csol = NCD if cp[CP_RAIL_VELOCITY] > 0.5 else 5
    # the flexible rails' rates in the creepages: the filter solves wheelsets and modes together
    flex_creep = flex and csol == NCD and kdt > 0.0
    fw = flexible_creep_work(ws, trk)
    # and their normal contact stiffness (β Δt² S) and the modes' own damping (W = I + Δt C_m)
    bdt2 = RAIL_CONTACT_BETA * dt * dt if flex_creep else 0.0
    winv = np.ones(max(1, int(trk[0, TK_MODES])))
    if flex_creep:
        for m in range(int(trk[0, TK_MODES])):
            winv[m] = 1.0 / (1.0 + dt * trk_modal[1, m])
    s = s_start
    t = t_start
    irec = irec0
    nrec_max = out_t.shape[0]
    floor_dz = gp[G_FLOOR_DZ]
    floor_dx = gp[G_FLOOR_DX]
    ncar = car_body_index.shape[0]
    # borrowed references for the per-step call (this function owns every array throughout)
    bq = borrowed(q)
    bqd = borrowed(qd)
    bbody = borrowed(body)
    bconn = borrowed(conn)
    bws = borrowed(ws)
    brail = borrowed(rail)
    bcp = borrowed(cp)
    bth = borrowed(tab_header)
    btd = borrowed(tab_data)
    bline = borrowed(line)
    blim = borrowed(lim)
    blimt = borrowed(lim_tab)
    bgp = borrowed(gp)
    bcpl = borrowed(cpl)
    btrk = borrowed(trk)
    btrt = borrowed(trk_tab)
    btrm = borrowed(trk_modal)
    btrw = borrowed(trk_work)
    bframes = borrowed(frames)
    ba = borrowed(a)
    brw = borrowed(rec_wheel)
    brp = borrowed(rec_pts)
    brl = borrowed(rec_lim)
    brc = borrowed(rec_cpl)
    bst = borrowed(status)
    bwork = borrowed(work)
    bcbuf = borrowed(cbuf)
    btp = borrowed(tp_all)
    bcd = borrowed(cdamp)
    bcw = borrowed(cwork)
    for step in range(step0, min(step_end, n_steps + 1)):
        v, dvds = speed_at(speed_profile, s)
        vdot = v * dvds
        do_rec = (step % rec_every == 0) and irec < nrec_max
        rhs(bq, bqd, s, v, vdot, bbody, bconn, bws, brail, bcp, bth, btd, bline, line_s0, line_ds,
            blim, blimt, bgp, bcpl, btrk, btrt, btrm, btrw, bframes, ba, do_rec, brw, brp, brl, brc, bst, bwork, bcbuf, btp, bcd, bcw)
        if flex_creep:
            # the creep block is zero below 1e-3 m/s; the contact stiffness is filtered at any speed
            flexible_creep_filter(a, cdamp, cbuf, cidx, cmass, kdt, RAIL_CREEP_KAPPA * dt, bdt2, winv, ws, trk, trk_tab,
                                  trk_work, fw)
        elif kdt > 0.0 and v > 1e-3:
            creep_filter(a, cdamp, cidx, cmass, kdt, cmat, cvec, csol)
        nbad = 0  # branch-free count (vectorises); NaN counts as bad
        for i in range(n):
            nbad += 0 if (abs(a[i]) < 1e12 and abs(q[i]) < 1e3) else 1
        finite = nbad == 0
        if not finite and status[0] == OK:
            status[0] = DIVERGED
            status[1] = -1
        if not finite:
            do_rec = False  # keep the recorded channels finite: stop before the runaway sample
        if do_rec:
            out_t[irec] = t
            out_s[irec] = s
            out_v[irec] = v
            for iw in range(nwh):
                for j in range(NRW):
                    out_wheel[irec, iw, j] = rec_wheel[iw, j]
                for k in range(kp):
                    for j in range(NRP):
                        out_pts[irec, iw, k, j] = rec_pts[iw, k, j]
            for il in range(lim.shape[0]):
                for j in range(4):
                    out_lim[irec, il, j] = rec_lim[il, j]
            for e in range(cpl.shape[0]):
                out_cpl[irec, e] = rec_cpl[e]
            for w in range(ws.shape[0]):
                ob = 6 * int(ws[w, W_BODY])
                out_ws[irec, w, 0] = q[ob + 1]
                out_ws[irec, w, 1] = q[ob + 5]
                out_ws[irec, w, 2] = q[ob + 2]
                out_ws[irec, w, 3] = q[ob + 3]
            for c in range(ncar):
                ob = 6 * car_body_index[c]
                for j in range(3):
                    px = floor_dx * (1.0 - j)  # j = 0 front (+dx), 1 centre, 2 rear (−dx)
                    ay, az = body_point_acceleration(a, ob, px, floor_dz, frames[car_body_index[c]], v, vdot,
                                                     gp[G_GRAVITY])
                    out_car[irec, c, j, 0] = ay
                    out_car[irec, c, j, 1] = az
            if out_state.shape[0] > 0:
                for i in range(n):
                    out_state[irec, 0, i] = q[i]
                    out_state[irec, 1, i] = qd[i]
            irec += 1
        if status[0] != OK:
            status[2] = step
            status[3] = 1
            return irec
        if step == n_steps or s >= s_stop:
            status[2] = step
            status[3] = 1
            return irec
        if step == 0:
            for i in range(n):
                q[i] = q[i] + qd[i] * dt + 0.5 * a[i] * dt * dt
                qd[i] = qd[i] + a[i] * dt
                a_prev[i] = a[i]
        else:
            for i in range(n):
                q[i] = q[i] + qd[i] * dt + a[i] * dt * dt - 0.5 * a_prev[i] * dt * dt
                qd[i] = qd[i] + 1.5 * a[i] * dt - 0.5 * a_prev[i] * dt
                a_prev[i] = a[i]
        s += v * dt
        t += dt
        if flex:
            flexible_window_shift(q, qd, a_prev, trk, trk_shift, trk_tmp, s)
    # the chunk ended before the run: hand the state on
    status[2] = min(step_end, n_steps + 1)
    status[3] = 0
    clock[0] = s
    clock[1] = t
    return irec
