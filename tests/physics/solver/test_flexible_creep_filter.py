"""The implicit creep-damping treatment on the flexible track (kernel.track.flexible_creep_filter)
against the linear systems it stands for.

With the rails' rates in the creepages, the creep damping ties each wheelset to the rail head under
its wheels. The linearly implicit step (Rosenbrock–Euler; Hairer & Wanner 1996, "Solving Ordinary
Differential Equations II", §IV.7) replaces the accelerations a by the solution a' of
(M + κΔt Jᵀ C J) a' = M a, where C is each wheelset's 9 × 9 creep damping block over its local
rates (wheelset x, y, z, roll, yaw; the rail head's lateral and vertical rates under the left and
the right wheel) and J maps the global rates to them: the wheelset's own DOFs, and for the rails
Σ φ_m(x) η̇_m over the mass-normalised modes of the car's window (the head's lateral rate adds
h Σ φ_m η̇_m over the roll modes). The reference here assembles J and M densely and solves the
global system with numpy; the kernel eliminates per wheelset and solves the rails' coordinates per
window. They must agree to round-off: 1e-9 of the largest acceleration.
"""

from __future__ import annotations

import numpy as np
import pytest

from backend.physics.solver import layout as L
from backend.physics.solver.kernel.common import (
    CB_KN,
    CB_LEAD,
    CB_N0Y,
    CB_N0Z,
    CB_NPT,
    CB_PSI,
    CB_RR,
    CB_SIDE,
    CB_YC,
    NCB,
    NCD,
)
from backend.physics.solver.kernel.track import _shape_index, flexible_creep_filter, flexible_creep_work
from backend.physics.track.flexible import flexible_default
from backend.physics.track.flexible.coupling import flexible_arrays

#: two cars (two windows): leading and trailing wheelset chainage offsets [m]; three wheelsets on the
#: first car's window and two on the second's, at random window positions
CAR_WHEELSETS = [(7.0, -7.0), (-12.0, -26.0)]
WHEELSET_CARS = [0, 0, 0, 1, 1]
N_BODY_DOF = 6 * 5  # one body per wheelset, as the solver state has before the rail DOFs
DOF_OFFSET = N_BODY_DOF + 10  # then 10 other DOFs (the lumped rails, at rest on this track)


@pytest.fixture(scope="module")
def track():
    ta = flexible_arrays(flexible_default(), car_wheelsets=CAR_WHEELSETS, dof_offset=DOF_OFFSET)
    ta.place(100.0, [tail for _lead, tail in CAR_WHEELSETS])
    return ta


def _problem(track, seed, strength):
    """Random wheelsets on the windows: positions, masses, creep blocks and accelerations."""
    rng = np.random.default_rng(seed)
    trk, tab, _ = track.args()
    cars = WHEELSET_CARS
    nws = len(cars)
    ws = np.zeros((nws, L.NWS))
    ws[:, L.W_CAR] = cars
    ws[:, L.W_BODY] = np.arange(nws)
    tw = np.zeros((2 * nws, L.NTW))
    x = rng.uniform(0.1 * track.rail.length, 0.9 * track.rail.length, nws)
    tw[0::2, L.TW_X] = x
    tw[1::2, L.TW_X] = x
    cidx = np.full((nws, NCD), -1, np.int64)
    cmass = np.ones((nws, NCD))
    for w in range(nws):
        cidx[w, :5] = 6 * w + np.array([0, 1, 2, 3, 5])
        cmass[w, :5] = [1400.0, 1400.0, 1400.0, 700.0, 700.0]
    # creep blocks of the size f/v at low speed (≈ 1e7 N s/m), not symmetric (the saturation's tangent)
    cdamp = strength * rng.normal(0.0, 1.0, (nws, NCD, NCD))
    for w in range(nws):
        cdamp[w] += strength * 4.0 * np.eye(NCD)
    n = DOF_OFFSET + track.n_modal
    a = rng.normal(0.0, 1.0, n)
    return ws, tw, cidx, cmass, cdamp, a, trk, tab


def _points(nws, seed):
    """Contact points of each wheelset for the stiffness term: one to three per wheel, tread to
    flange (δ 0.02–1.2 rad), Hertz stiffness 0.2–2 GN/m, yaw up to 20 mrad."""
    rng = np.random.default_rng(100 + seed)
    cbuf = np.zeros((nws, 8, NCB))
    for w in range(nws):
        psi = rng.uniform(-0.02, 0.02)
        npt = 0
        for side in range(2):
            sg = -1.0 if side == 0 else 1.0
            for _ in range(int(rng.integers(1, 4))):
                delta = rng.uniform(0.02, 1.2)
                cbuf[w, npt, CB_SIDE] = side
                cbuf[w, npt, CB_KN] = rng.uniform(2e8, 2e9)
                cbuf[w, npt, CB_PSI] = psi
                cbuf[w, npt, CB_N0Y] = sg * np.sin(delta)
                cbuf[w, npt, CB_N0Z] = np.cos(delta)
                cbuf[w, npt, CB_RR] = rng.uniform(0.35, 0.39)
                cbuf[w, npt, CB_YC] = sg * rng.uniform(0.70, 0.76)
                cbuf[w, npt, CB_LEAD] = rng.uniform(-0.01, 0.01)
                npt += 1
        cbuf[w, 0, CB_NPT] = npt
    return cbuf


def _stiffness_blocks(cbuf):
    """Σ k_n g gᵀ per wheelset, g the gradient of each point's normal approach: the contact point at
    r = (lead, yc, rr) from the wheelset centre moves by the translations and ω × r (ω = (roll, 0,
    yaw)), the rail head under it by its own lateral and vertical; the approach is the relative
    displacement along n = (−ψ n0y, n0y, n0z)."""
    nws = cbuf.shape[0]
    out = np.zeros((nws, NCD, NCD))
    for w in range(nws):
        for ip in range(int(cbuf[w, 0, CB_NPT])):
            c = cbuf[w, ip]
            nvec = np.array([-c[CB_PSI] * c[CB_N0Y], c[CB_N0Y], c[CB_N0Z]])
            r = np.array([c[CB_LEAD], c[CB_YC], c[CB_RR]])
            g = np.zeros(NCD)
            for j, e in enumerate(np.eye(3)):  # x, y, z
                g[j] = nvec @ e
            g[3] = nvec @ np.cross([1.0, 0.0, 0.0], r)  # roll
            g[4] = nvec @ np.cross([0.0, 0.0, 1.0], r)  # yaw
            ro = 5 + 2 * int(c[CB_SIDE])
            g[ro] = -nvec[1]
            g[ro + 1] = -nvec[2]
            out[w] += c[CB_KN] * np.outer(g, g)
    return out


def _jacobian(track, ws, tw, cidx, trk, tab, n):
    """J (9 per wheelset × n): the wheelset's DOFs, and the mode shapes at each wheel's position."""
    r = track.modes
    head = trk[0, L.TK_HEAD]
    b = [int(trk[0, L.TK_BLOCK + d]) for d in range(4)]
    nws = ws.shape[0]
    jac = np.zeros((NCD * nws, n))
    for w in range(nws):
        for i in range(5):
            jac[NCD * w + i, cidx[w, i]] = 1.0
        i, f = _shape_index(trk, tw[2 * w, L.TW_X])
        sh = tab[i] * (1.0 - f) + tab[i + 1] * f
        base = int(trk[int(ws[w, L.W_CAR]), L.TK_OFFSET])
        for side in range(2):
            o = base + side * r
            ry = NCD * w + 5 + 2 * side
            jac[ry, o + b[0]:o + b[1]] = sh[b[0]:b[1]]
            jac[ry, o + b[2]:o + b[3]] = head * sh[b[2]:b[3]]
            jac[ry + 1, o + b[1]:o + b[2]] = sh[b[1]:b[2]]
    return jac


def _system(track, ws, tw, cidx, cmass, cdamp, trk, tab, n):
    """J, the diagonal of M, and the block diagonal of the wheelsets' creep blocks C."""
    jac = _jacobian(track, ws, tw, cidx, trk, tab, n)
    mass = np.ones(n)
    for w in range(ws.shape[0]):
        mass[cidx[w, :5]] = cmass[w, :5]
    cblk = np.zeros((jac.shape[0], jac.shape[0]))
    for w in range(ws.shape[0]):
        cblk[NCD * w:NCD * (w + 1), NCD * w:NCD * (w + 1)] = cdamp[w]
    return jac, mass, cblk


@pytest.mark.parametrize("seed,strength,rail_factor", [(0, 1e5, 1.0), (1, 1e7, 1.0), (2, 1e8, 1.0), (1, 1e7, 2.0)])
def test_the_filter_solves_wheelsets_and_rail_modes_together(track, seed, strength, rail_factor):
    """The kernel's filtered accelerations equal the dense solve of (M + Δt Jᵀ K C J) a' = M a, K = κ
    on the wheelset's rows and ``rail_factor`` κ on the rails' (the engine takes 1 and 2), for creep
    blocks from weak (the correction small) to far stiffer than the rail head's effective mass (the
    regime the filter is for: κΔt c / m_head ≈ 1e3)."""
    ws, tw, cidx, cmass, cdamp, a, trk, tab = _problem(track, seed, strength)
    kdt = 7e-5
    kdt_rail = rail_factor * kdt
    jac, mass, cblk = _system(track, ws, tw, cidx, cmass, cdamp, trk, tab, a.size)
    rows = np.tile(np.r_[np.full(5, kdt), np.full(4, kdt_rail)], ws.shape[0])
    expected = np.linalg.solve(np.diag(mass) + jac.T @ (rows[:, None] * cblk) @ jac, mass * a)
    got = a.copy()
    no_points = np.zeros((ws.shape[0], 1, NCB))
    flexible_creep_filter(got, cdamp, no_points, cidx, cmass, kdt, kdt_rail, 0.0, np.ones(track.modes), ws, trk,
                          tab, tw, flexible_creep_work(ws, trk))
    scale = np.abs(a).max()
    assert np.abs(got - expected).max() <= 1e-9 * scale
    # the correction is not trivially small: it changes the wheelsets' and the rails' accelerations
    assert np.abs(expected - a).max() > 1e-3 * scale
    # the rails' factor matters: with κ on every row the step differs
    if rail_factor != 1.0:
        same = np.linalg.solve(np.diag(mass) + kdt * jac.T @ cblk @ jac, mass * a)
        assert np.abs(same - expected).max() > 1e3 * np.abs(got - expected).max()
    # and the wheelsets of one window are coupled through the rails' transfer mobility: solved one by
    # one (each with its own point mobility only), the step differs
    sep = np.zeros_like(cblk)
    mob = jac @ (jac.T / mass[:, None])
    for w in range(ws.shape[0]):
        sl = slice(NCD * w, NCD * (w + 1))
        sep[sl, sl] = mob[sl, sl]
    x = np.linalg.solve(np.eye(mob.shape[0]) + sep @ (rows[:, None] * cblk), jac @ a)
    one_by_one = a - (jac.T @ (rows * (cblk @ x))) / mass
    assert np.abs(one_by_one - expected).max() > 1e3 * np.abs(got - expected).max()


@pytest.mark.parametrize("seed,strength", [(0, 1e5), (2, 1e7)])
def test_the_filter_takes_the_contact_stiffness_and_modal_damping_implicitly(track, seed, strength):
    """With the contacts' normal stiffness S (``bdt2`` = β Δt²) and the modes' own damping C_m
    (``winv`` = 1 / (1 + Δt c_m)), the kernel's accelerations equal the dense solve of
    (M + Δt C_m + Jᵀ (Δt K C + β Δt² S) J) a' = M a, S assembled here from each point's approach
    gradient (:func:`_stiffness_blocks`), C_m the track's modal damping. At β Δt² k / m_head ≈ 1e2
    (Δt 2.4e-4 s, k 1 GN/m, the head's 5 kg) the correction is large, and a filter that left S's
    wheelset rows out, or the modal damping, would differ."""
    ws, tw, cidx, cmass, cdamp, a, trk, tab = _problem(track, seed, strength)
    cbuf = _points(ws.shape[0], seed)
    dt = 2.4e-4
    kdt, kdt_rail, bdt2 = dt, 2.0 * dt, dt * dt
    jac, mass, cblk = _system(track, ws, tw, cidx, cmass, cdamp, trk, tab, a.size)
    rows = np.tile(np.r_[np.full(5, kdt), np.full(4, kdt_rail)], ws.shape[0])
    sblk = np.zeros_like(cblk)
    for w, blk in enumerate(_stiffness_blocks(cbuf)):
        sblk[NCD * w:NCD * (w + 1), NCD * w:NCD * (w + 1)] = blk
    dmat = rows[:, None] * cblk + bdt2 * sblk
    damp = track.modal[1]
    wdiag = np.zeros(a.size)
    for w0 in range(track.n_windows):
        for side in range(2):
            o = int(trk[w0, L.TK_OFFSET]) + side * track.modes
            wdiag[o:o + track.modes] = dt * damp
    lhs = np.diag(mass + wdiag) + jac.T @ dmat @ jac
    expected = np.linalg.solve(lhs, mass * a)
    got = a.copy()
    flexible_creep_filter(got, cdamp, cbuf, cidx, cmass, kdt, kdt_rail, bdt2, 1.0 / (1.0 + dt * damp), ws, trk, tab,
                          tw, flexible_creep_work(ws, trk))
    scale = np.abs(a).max()
    assert np.abs(got - expected).max() <= 1e-9 * scale
    without = np.linalg.solve(np.diag(mass + wdiag) + jac.T @ (rows[:, None] * cblk) @ jac, mass * a)
    assert np.abs(without - expected).max() > max(1e-3 * scale, 1e3 * np.abs(got - expected).max())
    undamped = np.linalg.solve(np.diag(mass) + jac.T @ dmat @ jac, mass * a)
    assert np.abs(undamped - expected).max() > 1e3 * np.abs(got - expected).max()
    # S only on the rails' rows and columns (the wheel held): a different step
    rail_only = sblk.copy()
    for w in range(ws.shape[0]):
        rail_only[NCD * w:NCD * w + 5, :] = 0.0
        rail_only[:, NCD * w:NCD * w + 5] = 0.0
    held = np.linalg.solve(np.diag(mass + wdiag) + jac.T @ (rows[:, None] * cblk + bdt2 * rail_only) @ jac, mass * a)
    assert np.abs(held - expected).max() > 1e3 * np.abs(got - expected).max()
