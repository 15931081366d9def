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
