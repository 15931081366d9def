"""The right-hand side of the equations of motion: the sum of the loads of each concept
(frames, suspension, couplers, motors, track, wheel–rail contact) over the diagonal masses.
"""

from __future__ import annotations

from numba import njit

from ..layout import (
    B_IX,
    B_IY,
    B_IZ,
    B_MASS,
    B_SPIN_RADIUS,
    CP_SPIN_QS,
    G_GRAVITY,
    R_MASS,
    R_RIGID,
    TK_ON,
)
from .common import (
    FASTMATH,
    SECTION_INLINE,
)
from .contact import contact_loads, contact_points
from .couplers import coupler_forces
from .frames import inertial_loads
from .motor import motor_forces, running_resistance
from .suspension import suspension_forces
from .track import flexible_rail_accelerations, lumped_rail_forces


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def rhs(
    q,
    qd,
    s_ref,
    v,
    vdot,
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
    trk_work,
    frames,
    acc,
    record,
    rec_wheel,
    rec_pts,
    rec_lim,
    rec_cpl,
    status,
    work,
    cbuf,
    tp_all,
    cdamp,
    cwork,
):
    """Accelerations of all DOFs; optionally fills the recording arrays.

    Parameters
    ----------
    q, qd : float64[n]  state and rates (see :mod:`layout`) [m, rad, m/s, rad/s]
    s_ref : float  reference chainage (leading car centre) [m]
    v, vdot : float  running speed [m/s] and its rate [m/s²]
    body, conn, ws, rail, cp, line, lim, lim_tab, gp, cpl : model arrays (layout)
    tab_header, tab_data : (ntab, NTH), (ntab, nyaw*ny*K*NTF)  augmented per-wheel contact tables
        over (y, ψ) in the layout of
        :func:`backend.physics.contact.geometry.wheel_rail_table_interpolate_yaw` (header
        :data:`layout.TH_*`, fields :data:`layout.T_*`)
    frames : float64[nb, NFRAME]  work array
    work, cbuf, tp_all : float64[22, 3], [nws, 2 K + 2, NCB], [K NTF]  work arrays (no allocation per call)
    cdamp : float64[nws, NCD, NCD]  output: secant creep damping matrix C of each wheelset block
        (generalised creep force = −C q̇ over the block's rates, see :func:`creep_filter`)
    cwork : float64[CD_ROWS, NCD]  work array
    acc : float64[n]  output accelerations
    record : bool  fill rec_* arrays
    status : int64[4]  set to (code, wheel, 0, 0) on derailment / divergence

    Notes
    -----
    Equations of motion ``M q̈ = f(q, q̇, t)`` with diagonal M per body
    (m, m, m, I_x, I_y, I_z); see the module docstring.
    """
    nb = body.shape[0]
    nbd = 6 * nb
    for i in range(acc.shape[0]):
        acc[i] = 0.0
    inertial_loads(line, line_s0, line_ds, s_ref, v, vdot, qd, body, gp[G_GRAVITY], frames, acc)
    suspension_forces(q, qd, v, body, conn, frames, work, acc)
    coupler_forces(q, qd, v, body, cpl, frames, record, rec_cpl, acc)
    motor_forces(q, qd, v, vdot, body, ws, lim, lim_tab, gp, frames, record, rec_lim, status, acc)
    running_resistance(v, body, gp, acc)
    lumped_rail_forces(q, qd, rail, nbd, acc)
    # the two contact passes of :func:`.contact.contact_forces`, called here rather than through it:
    # numba inlines a section by deep-copying its IR block by block, each block with the whole
    # variable scope, so inlining the two passes inside contact_forces and then contact_forces
    # into rhs (nested) cost ~4 s of first compile more than inlining each pass once (same code)
    contact_points(q, qd, s_ref, v, body, ws, cp, tab_header, tab_data, trk, trk_tab, trk_work, frames, record,
                   rec_wheel, rec_pts, status, cbuf, tp_all)
    contact_loads(q, v, body, ws, rail, cp, trk, trk_work, acc, record, rec_wheel, rec_pts, cbuf, cdamp, cwork)
    if trk[0, TK_ON] > 0.5:
        flexible_rail_accelerations(q, qd, ws, trk, trk_tab, trk_modal, trk_work, acc)
    divide_by_masses(body, rail, cp, acc)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy", inline=SECTION_INLINE)
def divide_by_masses(body, rail, cp, acc):
    """Generalised forces to accelerations (diagonal mass matrix per body and rail mass); with the
    quasi-static spin the wheelsets' pitch acceleration is zero; a rigid rail does not move."""
    nb = body.shape[0]
    nbd = 6 * nb
    nwh = rail.shape[0]
    spin_qs = cp[CP_SPIN_QS] > 0.5
    for i in range(nb):
        o = 6 * i
        m = body[i, B_MASS]
        acc[o + 0] /= m
        acc[o + 1] /= m
        acc[o + 2] /= m
        acc[o + 3] /= body[i, B_IX]
        acc[o + 4] /= body[i, B_IY]
        acc[o + 5] /= body[i, B_IZ]
        if spin_qs and body[i, B_SPIN_RADIUS] > 0.0:
            acc[o + 4] = 0.0
    for iw in range(nwh):
        orr = nbd + 2 * iw
        if rail[iw, R_RIGID] > 0.5:
            acc[orr] = 0.0
            acc[orr + 1] = 0.0
        else:
            acc[orr] /= rail[iw, R_MASS]
            acc[orr + 1] /= rail[iw, R_MASS]
