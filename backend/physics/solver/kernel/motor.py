"""Linear induction motors (attraction, lateral guidance, thrust of the speed hold) and the
running resistance.
"""

from __future__ import annotations

from numba import njit

from ..layout import (
    AIR_GAP_CLOSED,
    B_KIND,
    B_MASS,
    DIVERGED,
    G_CTRL_OMEGA,
    G_RES_CONST,
    G_RES_V2,
    G_SPEED_CONTROL,
    G_TRAIN_MASS,
    M_EXP,
    M_FREF,
    M_GAP0,
    M_GMIN,
    M_GREF,
    M_KY,
    M_NTAB,
    M_ON,
    M_TMAX,
    M_W1,
    M_W2,
    M_Z_REF,
    OK,
    RL_FX,
    RL_FY,
    RL_FZ,
    RL_GAP,
    W_BODY,
)
from .common import (
    F_YL,
    F_YR,
    F_ZL,
    F_ZR,
    FASTMATH,
    SECTION_INLINE,
)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _lim_attraction(gap, lim, lim_tab, il):
    """Vertical LIM attraction [N] of motor ``il`` at air gap ``gap`` [m] (:func:`lim_attraction`)."""
    if lim[il, M_ON] < 0.5:
        return 0.0
    nt = int(lim[il, M_NTAB])
    if nt > 1:
        if gap <= lim_tab[il, 0, 0]:
            return lim_tab[il, 0, 1]
        if gap >= lim_tab[il, nt - 1, 0]:
            return lim_tab[il, nt - 1, 1]
        for j in range(nt - 1):
            g0 = lim_tab[il, j, 0]
            g1 = lim_tab[il, j + 1, 0]
            if gap <= g1:
                f = (gap - g0) / (g1 - g0)
                return (1.0 - f) * lim_tab[il, j, 1] + f * lim_tab[il, j + 1, 1]
        return lim_tab[il, nt - 1, 1]
    g = gap
    if not (g > lim[il, M_GMIN]):
        g = lim[il, M_GMIN]
    r = lim[il, M_GREF] / g
    if lim[il, M_EXP] == 2.0:  # the default law: r² without a pow() call per step
        return lim[il, M_FREF] * (r * r)
    return lim[il, M_FREF] * r ** lim[il, M_EXP]


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def lim_attraction(gap, lim_row, lim_tab_row):
    """Vertical LIM attraction [N] at air gap ``gap`` [m].

    Notes
    -----
    Parametric default ``F = F_ref (g_ref / max(g, g_min))^n`` (an assumption of
    10–20 kN per motor at 10 mm, growing as the gap closes), or linear interpolation of a
    (gap, force) table when one is supplied (clamped at its ends).
    """
    return _lim_attraction(gap, lim_row.reshape((1, lim_row.shape[0])),
                           lim_tab_row.reshape((1, lim_tab_row.shape[0], lim_tab_row.shape[1])), 0)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline=SECTION_INLINE)
def motor_forces(q, qd, v, vdot, body, ws, lim, lim_tab, gp, frames, record, rec_lim, status, acc):
    """Loads of the linear induction motors on their axles into ``acc``.

    Per motor: the vertical attraction at the air gap between primary and reaction plate
    (:func:`lim_attraction`; the plate follows the mean vertical irregularity of the two rails),
    a lateral restoring force ``−k_y`` times the motor's mean lateral offset from the track, and
    the thrust of the speed hold (feed-forward of the running resistance and ``m v̇``, plus a
    critically damped correction of the train's mean longitudinal drift in the moving frame),
    limited to the motor's maximum thrust; each shared equally by the motor's two axles. A
    closed air gap sets ``status`` (AIR_GAP_CLOSED, motor).
    """
    nb = body.shape[0]
    nlim = lim.shape[0]
    if nlim > 0:
        # speed hold: thrust = feed-forward (resistance + m v̇) + critically damped
        # correction of the train's mean longitudinal drift in the moving frame
        mt = gp[G_TRAIN_MASS]
        xm = 0.0
        xdm = 0.0
        for i in range(nb):
            xm += body[i, B_MASS] * q[6 * i]
            xdm += body[i, B_MASS] * qd[6 * i]
        xm /= mt
        xdm /= mt
        om = gp[G_CTRL_OMEGA]
        thrust_total = 0.0
        if gp[G_SPEED_CONTROL] > 0.5:
            thrust_total = gp[G_RES_CONST] + gp[G_RES_V2] * v * v + mt * vdot - mt * (
                2.0 * om * xdm + om * om * xm
            )
        thrust = thrust_total / nlim
    for il in range(nlim):
        w1 = int(lim[il, M_W1])
        w2 = int(lim[il, M_W2])
        o1 = 6 * int(ws[w1, W_BODY])
        o2 = 6 * int(ws[w2, W_BODY])
        b1 = int(ws[w1, W_BODY])
        b2 = int(ws[w2, W_BODY])
        # reaction plate follows the mean vertical irregularity of the two rails
        plate1 = 0.5 * (frames[b1, F_ZL] + frames[b1, F_ZR])
        plate2 = 0.5 * (frames[b2, F_ZL] + frames[b2, F_ZR])
        gap = lim[il, M_GAP0] - 0.5 * ((q[o1 + 2] - plate1) + (q[o2 + 2] - plate2)) + lim[il, M_Z_REF]
        if not (gap > 0.0) and status[0] == OK:
            status[0] = AIR_GAP_CLOSED if gap == gap else DIVERGED
            status[1] = il
        fz = _lim_attraction(gap, lim, lim_tab, il)
        ylat = 0.5 * ((q[o1 + 1] - 0.5 * (frames[b1, F_YL] + frames[b1, F_YR]))
                      + (q[o2 + 1] - 0.5 * (frames[b2, F_YL] + frames[b2, F_YR])))
        fy = -lim[il, M_KY] * ylat
        fx = thrust
        tmax = lim[il, M_TMAX]
        if tmax > 0.0:
            if fx > tmax:
                fx = tmax
            elif fx < -tmax:
                fx = -tmax
        acc[o1 + 2] += 0.5 * fz
        acc[o2 + 2] += 0.5 * fz
        acc[o1 + 1] += 0.5 * fy
        acc[o2 + 1] += 0.5 * fy
        acc[o1 + 0] += 0.5 * fx
        acc[o2 + 0] += 0.5 * fx
        if record:
            rec_lim[il, RL_GAP] = gap
            rec_lim[il, RL_FZ] = fz
            rec_lim[il, RL_FY] = fy
            rec_lim[il, RL_FX] = fx


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline=SECTION_INLINE)
def running_resistance(v, body, gp, acc):
    """The train's running resistance ``R0 + R2 v²``, in equal shares on the car bodies."""
    nb = body.shape[0]
    if gp[G_RES_CONST] != 0.0 or gp[G_RES_V2] != 0.0:
        ncar = 0
        for i in range(nb):
            if body[i, B_KIND] == 0.0:
                ncar += 1
        if ncar > 0:
            fres = (gp[G_RES_CONST] + gp[G_RES_V2] * v * v) / ncar
            for i in range(nb):
                if body[i, B_KIND] == 0.0:
                    acc[6 * i] -= fres
