"""The solver kernel's flexible-track sections (backend.physics.solver.kernel.track) against the
track-only reduced rail (backend.physics.track.flexible.reduced), on random modal states.

The kernel reads both rails of a wheelset at one window position and runs its modal sums over
contiguous slices (so that they vectorise); the reduced rail's ``reduced_motion_at`` and
``reduced_rhs`` are a separate, plain implementation of the same laws (rail motion Σ φ_m(x) η_m,
modal accelerations −Ω² η − C η̇ + Φ(x)ᵀ f). The two differ only by the order of the floating-point
sums, so they must agree to round-off: 1e-12 of the sum of the terms' magnitudes.
"""

from __future__ import annotations

import numpy as np
import pytest

from backend.physics.solver import layout as L
from backend.physics.solver.kernel.track import flexible_rail_accelerations, flexible_wheelset_motion
from backend.physics.track.flexible import flexible_default
from backend.physics.track.flexible.coupling import flexible_arrays
from backend.physics.track.flexible.reduced import reduced_motion_at, reduced_rhs

RTOL = 1e-12
#: two cars (two windows) of two wheelsets each: chainage offsets of the wheelsets [m]
CAR_WHEELSETS = [(7.0, -7.0), (-12.0, -26.0)]
DOF_OFFSET = 10  # modal coordinates after some other DOFs, as in the solver state


@pytest.fixture(scope="module")
def track():
    ta = flexible_arrays(flexible_default(), car_wheelsets=CAR_WHEELSETS, dof_offset=DOF_OFFSET)
    ta.place(100.0, [tail for _lead, tail in CAR_WHEELSETS])
    return ta


def _state(track, seed):
    rng = np.random.default_rng(seed)
    n = DOF_OFFSET + track.n_modal
    return rng.normal(0.0, 1e-4, n), rng.normal(0.0, 1e-2, n)


def _rail(track, q, win, side):
    r = track.modes
    o = DOF_OFFSET + (2 * win + side) * r
    return q[o:o + r]


def _positions(track, rng):
    """Window positions: random, on grid nodes, and in the first and last cells."""
    dx, length = track.rail.dx, track.rail.length
    return np.concatenate([rng.uniform(0.0, length, 6), dx * np.array([0.0, 17.0, 400.0]),
                           [0.3 * dx, length - 0.3 * dx]])


@pytest.mark.parametrize("seed", [0, 1])
def test_wheelset_motion_is_the_reduced_rails_motion(track, seed):
    """Both rails' displacement and rates under a wheelset equal the reduced rail's
    ``reduced_motion_at`` of each rail's modal state; without rates, the same displacements and
    zero rates."""
    trk, tab, _ = track.args()
    red = track.rail
    q, qd = _state(track, seed)
    for win in range(track.n_windows):
        for x in _positions(track, np.random.default_rng(seed + 10)):
            tw = np.full((2, L.NTW), np.nan)
            flexible_wheelset_motion(q, qd, trk, tab, win, float(x), True, tw, 0)
            tw_no = np.full((2, L.NTW), np.nan)
            flexible_wheelset_motion(q, qd, trk, tab, win, float(x), False, tw_no, 0)
            for side in range(2):
                eta, etad = _rail(track, q, win, side), _rail(track, qd, win, side)
                ref = np.empty(6)
                reduced_motion_at(eta, etad, red.blocks, red.table, red.dx, float(x), ref)
                scale = np.empty(6)
                reduced_motion_at(np.abs(eta), np.abs(etad), red.blocks, np.abs(red.table), red.dx, float(x), scale)
                got = tw[side, L.TW_Y:L.TW_VPHI + 1]
                assert np.all(np.abs(got - ref) <= RTOL * scale), (win, x, side)
                assert np.array_equal(tw_no[side, L.TW_Y:L.TW_PHI + 1], got[:3])
                assert np.all(tw_no[side, L.TW_VY:L.TW_VPHI + 1] == 0.0)
                assert tw[side, L.TW_X] == tw_no[side, L.TW_X] == x


@pytest.mark.parametrize("seed", [0, 1])
def test_rail_accelerations_are_the_reduced_rails(track, seed):
    """The modal accelerations of every window's rails under random wheel loads (lateral,
    vertical, roll moment; both wheels of a wheelset at one position) equal the reduced rail's
    ``reduced_rhs`` (modal damping) with each rail's own wheels; the other DOFs are untouched."""
    trk, tab, modal = track.args()
    red = track.rail
    rng = np.random.default_rng(seed + 20)
    q, qd = _state(track, seed)
    nws = 2 * len(CAR_WHEELSETS)
    ws = np.zeros((nws, L.NWS))
    ws[:, L.W_CAR] = np.repeat(np.arange(len(CAR_WHEELSETS)), 2)
    tw = np.zeros((2 * nws, L.NTW))
    x = rng.uniform(2.0, red.length - 2.0, nws)
    tw[:, L.TW_X] = np.repeat(x, 2)
    tw[:, L.TW_FY:L.TW_MX + 1] = rng.normal(0.0, 1.0, (2 * nws, 3)) * [2e4, 8e4, 3e3]
    tw[3, L.TW_FY:L.TW_MX + 1] = 0.0  # a wheel off its rail
    acc = np.full_like(q, np.nan)
    flexible_rail_accelerations(q, qd, ws, trk, tab, modal, tw, acc)
    assert np.all(np.isnan(acc[:DOF_OFFSET]))
    for win in range(track.n_windows):
        for side in range(2):
            mine = [2 * w + side for w in range(nws) if ws[w, L.W_CAR] == win]
            wx = tw[mine, L.TW_X].copy()
            wl = tw[mine, L.TW_FY:L.TW_MX + 1].copy()
            eta, etad = _rail(track, q, win, side), _rail(track, qd, win, side)
            ref = np.empty(track.modes)
            reduced_rhs(eta, etad, red.omega2, red.damp_diag, red.damp_full, False, red.blocks, red.table, red.dx,
                        wx, wl, ref)
            scale = np.empty(track.modes)
            reduced_rhs(-np.abs(eta), -np.abs(etad), red.omega2, red.damp_diag, red.damp_full, False, red.blocks,
                        np.abs(red.table), red.dx, wx, np.abs(wl), scale)
            got = _rail(track, acc, win, side)
            assert np.all(np.abs(got - ref) <= RTOL * scale), (win, side)
