"""The online contact search (``contact_search_kernel`` and the ``_side_contacts`` core the tables and the
rigid solve call with reused work arrays) against its reference: the same search as it stood before
issue 20's work savings (tests/physics/contact/search_reference.py, commit 9ce131b), which places every
wheel point over the grid and every rail point before scanning.

The savings place only the wheel points a scan rasterises, rasterise without branching on each segment's
case and keep the candidate bookkeeping in the work arrays. Each point is still placed by the same
arithmetic and each grid node compares the same values in the same order, so every field must agree
to the last bit: the tolerance is zero. A point read before it was placed (stale from an earlier call,
or the NaN the work arrays are filled with here) changes a gap, a position or the set of points by far
more than rounding, and so does a candidate slot that another one overwrites.

Pairs: S1002/60E1 (1435 / 1360 mm, r0 460 mm) and LMA/60N (the solver's TrackAssembly defaults: 1360 mm,
r0 365 mm), both also with a 0.1 mm coarse step (every profile point, two fine cells a coarse one),
and the worn LMA of the wear loop on 60E1, whose left wheel's coarse minimum at y = -9.2 mm lies
beyond the fine rescan (the widening branch, tests/physics/wear/test_worn_contact.py).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from backend.physics.contact.geometry import (
    NFIELD,
    YAW_LIMIT,
    WheelsetTrack,
    _alloc_work,
    _side_contacts,
    contact_search_kernel,
)
from backend.physics.profiles import Profile, standard_profile

from .conftest import GRID_SPACING, JIT_DISABLED
from .search_reference import _side_contacts as reference_side_contacts
from .search_reference import reference_search, reference_work

WEAR_DATA = Path(__file__).resolve().parents[1] / "wear" / "data"
#: random poses per pair and side (interpreted: each reference search places all ~3000 points in Python)
DRAWS = 60 if JIT_DISABLED else 300


def _one(p):
    return p[0] if isinstance(p, (list, tuple)) else p


def _worn_lma():
    d = np.loadtxt(WEAR_DATA / "lma_worn_scurve_step5.csv", delimiter=",", comments="#", skiprows=6)
    return Profile("wheel", d[:, 0] * 1e-3, d[:, 1] * 1e-3)


def _pair(name: str, coarse_spacing: float = 5e-4) -> WheelsetTrack:
    if name == "S1002/60E1":
        w, r = _one(standard_profile("S1002")), _one(standard_profile("60E1"))
        kw = dict(flange_back=1.360, wheel_radius=0.46)
    elif name == "LMA/60N":
        w, r = _one(standard_profile("LMA")), _one(standard_profile("60N"))
        kw = dict(flange_back=1.360, wheel_radius=0.365)
    else:
        w, r = _worn_lma(), _one(standard_profile("60E1"))
        kw = dict(measuring_depth=0.016, flange_back=1.353, wheel_radius=0.365)
    return WheelsetTrack(w, w, r, r, inclination="1:40", grid_spacing=GRID_SPACING,
                         coarse_spacing=max(coarse_spacing, GRID_SPACING), **kw)


CASES = [("S1002/60E1", 5e-4), ("S1002/60E1", 1e-4), ("LMA/60N", 5e-4), ("LMA/60N", 1e-4), ("worn LMA/60E1", 5e-4)]


def _poses(rng, n):
    """n random (y, z, roll, yaw, rail lateral, rail vertical, rail roll, kmax, window, prominence); every
    fifth yaw and every fourth rail motion exactly zero (the unyawed placement, the unmoved rail)."""
    for i in range(n):
        yaw = 0.0 if i % 5 == 0 else rng.uniform(-YAW_LIMIT, YAW_LIMIT)
        if i % 4 == 0:
            rail = (0.0, 0.0, 0.0)
        else:
            rail = (rng.uniform(-3e-3, 3e-3), rng.uniform(-1e-3, 1e-3), rng.uniform(-0.02, 0.02))
        yield (rng.uniform(-0.012, 0.012), rng.uniform(-1e-3, 2e-3), rng.uniform(-0.01, 0.01), yaw, *rail,
               (1, 3, 4)[i % 3], (1e-3, 2e-3, 5e-3)[i % 3], (1e-7, 5e-5)[i % 2])


@pytest.mark.parametrize("name,coarse", CASES, ids=[f"{n}-coarse{c * 1e3:g}mm" for n, c in CASES])
def test_search_equals_reference(name, coarse):
    """``contact_search_kernel`` (fresh work arrays each call, ``out`` filled with NaN) against the
    reference on random poses of both wheels: the number of points, the minimum gap and every field
    of every point equal to the bit (tolerance 0, module docstring)."""
    track = _pair(name, coarse)
    rng = np.random.default_rng(2020)
    most = 0
    for side in ("right", "left"):
        arrays = track.side_arrays(side)
        s = 1.0 if side == "right" else -1.0
        poses = list(_poses(rng, DRAWS))
        if name.startswith("worn"):
            poses.append((s * 9.2e-3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3, 2e-3, 5e-5))  # the right one mirrored
        for pose in poses:
            *motion, kmax, window, prominence = pose
            out = np.full(kmax * NFIELD, np.nan)
            n, gmin = contact_search_kernel(s, *motion, *arrays, kmax, window, prominence, out)
            n_ref, gmin_ref, out_ref = reference_search(s, *motion, *arrays, kmax, window, prominence)
            assert (n, gmin) == (n_ref, gmin_ref), (name, side, pose)
            assert np.array_equal(out, out_ref), (name, side, pose, out - out_ref)
            most = max(most, n)
    assert most >= 2  # the sample reaches multi-point contact (the selection and ordering of points)


@pytest.mark.parametrize("name,coarse", CASES[:1] + CASES[-1:], ids=["S1002/60E1", "worn LMA/60E1"])
def test_core_with_reused_work_equals_reference(name, coarse):
    """``_side_contacts`` as the tables and the rigid solve call it: one set of work arrays reused over
    a sequence of poses, filled with NaN (floats) and -7 (integers) before the first. Same reference
    and tolerance (0) as test_search_equals_reference: nothing read may be left from an earlier call."""
    track = _pair(name, coarse)
    rng = np.random.default_rng(2021)
    for side in ("right", "left"):
        arrays = track.side_arrays(side)
        geo = arrays[-1]
        work = _alloc_work(arrays[0].size, arrays[3].size, int(geo[8]))
        for a in work:
            a[:] = np.nan if a.dtype.kind == "f" else -7
        ref_work = reference_work(arrays[0].size, arrays[3].size, int(geo[8]))
        for pose in _poses(rng, DRAWS):
            y, z, roll, yaw, r_lat, r_vert, r_roll, kmax, window, prominence = pose
            local = (y, geo[9] - z, roll, yaw, r_lat, -r_vert, r_roll)
            out = np.full(kmax * NFIELD, np.nan)
            got = _side_contacts(*local, *arrays, kmax, window, prominence, out, *work)
            out_ref = np.zeros(kmax * NFIELD)
            ref = reference_side_contacts(*local, *arrays, kmax, window, prominence, out_ref, *ref_work)
            assert got == ref, (name, side, pose)
            assert np.array_equal(out, out_ref), (name, side, pose, out - out_ref)
