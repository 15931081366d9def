"""The track under the wheels: lumped rail masses on spring–dampers, or the flexible rails'
modal states on their moving windows (backend.physics.track.flexible).
"""

from __future__ import annotations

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
    TK_LEAD_OFFSET,
    TK_LENGTH,
    TK_MODES,
    TK_NGRID,
    TK_OFFSET,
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
    FASTMATH,
    SECTION_INLINE,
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
def flexible_rail_motion(q, qd, trk, trk_tab, win, side, x, tw, iw):
    """Displacement and rates (y, z, roll) of rail ``side`` of window ``win`` at window position x
    into tw[iw]."""
    base = int(trk[win, TK_OFFSET]) + side * int(trk[0, TK_MODES])
    i, f = _shape_index(trk, x)
    g = 1.0 - f
    for d in range(3):
        u = 0.0
        ud = 0.0
        for m in range(int(trk[0, TK_BLOCK + d]), int(trk[0, TK_BLOCK + d + 1])):
            sh = trk_tab[i, m] * g + trk_tab[i + 1, m] * f
            u += sh * q[base + m]
            ud += sh * qd[base + m]
        tw[iw, TW_Y + d] = u
        tw[iw, TW_VY + d] = ud
    tw[iw, TW_X] = x


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def flexible_rail_accelerations(q, qd, ws, trk, trk_tab, trk_modal, tw, acc):
    """Modal accelerations of the rails of every window: −Ω² η − C η̇ + Φ(x_w)ᵀ (the wheels' loads
    on the rail) (mass-normalised eigenmodes, modal damping; backend.physics.track.flexible.reduced).
    Window k carries the wheels of car k."""
    r = int(trk[0, TK_MODES])
    for win in range(trk.shape[0]):
        for side in range(2):
            base = int(trk[win, TK_OFFSET]) + side * r
            for m in range(r):
                acc[base + m] = -trk_modal[0, m] * q[base + m] - trk_modal[1, m] * qd[base + m]
    for iw in range(tw.shape[0]):
        base = int(trk[int(ws[iw // 2, W_CAR]), TK_OFFSET]) + (iw % 2) * r
        i, f = _shape_index(trk, tw[iw, TW_X])
        g = 1.0 - f
        for d in range(3):
            load = tw[iw, TW_FY + d]
            if load == 0.0:
                continue
            for m in range(int(trk[0, TK_BLOCK + d]), int(trk[0, TK_BLOCK + d + 1])):
                acc[base + m] += load * (trk_tab[i, m] * g + trk_tab[i + 1, m] * f)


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
