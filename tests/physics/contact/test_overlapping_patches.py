"""Contact points of one wheel whose Hertz patches overlap share their normal force.

A branch table holds every gap minimum of a node and, past a minimum's end, its continuation at
its last rail point (``profile_contact.branch_points``). Where wheel and rail are conformal (a worn
tread on a worn rail head) several such points lie within one contact patch, each with its own
Hertz force from its own penetration: summed, one region is counted several times. The kernel's
``share_overlaps`` gives each point N_i² / (N_i + Σ_j o_ij N_j), o_ij the overlap of the two Hertz
ellipses (1 coincident, 0 apart). These tests check that rule's limits (Hertz for separate patches,
one point's force for coincident ones, continuity as one patch slides out of another), the tests'
numpy form of it against the kernel, and a load case of a wear forecast on the branch tables of
its own predicted worn profiles.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from backend.physics.profiles import read_profile
from backend.physics.scenario import ScenarioError, scenario_from_dict
from backend.physics.solver.kernel.common import (
    CB_A,
    CB_B,
    CB_DELTA,
    CB_F11,
    CB_F22,
    CB_F23,
    CB_F33,
    CB_LEAD,
    CB_LR,
    CB_N,
    CB_N0Z,
    CB_SHARE,
    NCB,
)
from backend.physics.solver.kernel.contact import share_overlaps
from backend.physics.solver.profile_contact import TrackAssembly, profile_contact
from backend.physics.solver.simulation import simulate

from .conftest import JIT_DISABLED
from .quasi_static import shared_forces

ROOT = Path(__file__).resolve().parents[3]
WORN = ROOT / "tests" / "data" / "predicted" / "ding2022_3721km"
N0 = 40e3  # a wheel load [N]
A0, B0 = 6e-3, 4e-3  # Hertz semi-axes at N0 [m] (a tread patch of a 60 kN metro wheel: a few mm)


def _cbuf(points):
    """(1, len(points) + 1, NCB) buffer of points given as (N, a, b, lat_rail, lead, angle)."""
    cbuf = np.zeros((1, len(points) + 1, NCB))
    for i, (n, a, b, lr, lead, delta) in enumerate(points):
        cbuf[0, i, CB_N] = n
        cbuf[0, i, CB_A] = a
        cbuf[0, i, CB_B] = b
        cbuf[0, i, CB_LR] = lr
        cbuf[0, i, CB_LEAD] = lead
        cbuf[0, i, CB_DELTA] = delta
        cbuf[0, i, CB_N0Z] = np.cos(delta)
        ab = a * b
        cbuf[0, i, CB_F11] = ab
        cbuf[0, i, CB_F22] = 2.0 * ab
        cbuf[0, i, CB_F23] = ab ** 1.5
        cbuf[0, i, CB_F33] = ab * ab
        cbuf[0, i, CB_SHARE] = 1.0
    return cbuf


def _shared(points):
    cbuf = _cbuf(points)
    share_overlaps(cbuf, 0, 0, len(points))
    return cbuf[0, :len(points)]


def test_patches_apart_keep_their_hertz_forces():
    """Tread and flange points 30 mm apart along the rail (their ellipses 8 mm wide): no change."""
    pts = [(N0, A0, B0, 0.0, 0.0, 0.05), (0.5 * N0, 3e-3, 2e-3, 30e-3, 12e-3, 1.1)]
    out = _shared(pts)
    assert out[:, CB_N] == pytest.approx([N0, 0.5 * N0], rel=1e-15)
    assert out[:, CB_SHARE] == pytest.approx([1.0, 1.0], rel=1e-15)


@pytest.mark.parametrize("count", [2, 3, 9])
def test_coincident_points_carry_one_points_force(count):
    """The branch table of a predicted worn pair held one rail point in up to 9 slots of a node: the
    copies carry the force of one point between them, each with Hertz's semi-axes and Kalker's
    coefficients of its share (a, b ∝ N^(1/3); f11, f22 ∝ ab, f23 ∝ (ab)^(3/2), f33 ∝ (ab)²;
    Kalker 1967 / Johnson 1985 §4.2)."""
    out = _shared([(N0, A0, B0, 5e-3, 0.0, 0.1)] * count)
    assert out[:, CB_N].sum() == pytest.approx(N0, rel=1e-12)
    s = 1.0 / count
    assert out[:, CB_A] == pytest.approx([A0 * s ** (1 / 3)] * count, rel=1e-12)
    assert out[:, CB_B] == pytest.approx([B0 * s ** (1 / 3)] * count, rel=1e-12)
    ab = A0 * B0
    assert out[:, CB_F11] == pytest.approx([ab * s ** (2 / 3)] * count, rel=1e-12)
    assert out[:, CB_F22] == pytest.approx([2 * ab * s ** (2 / 3)] * count, rel=1e-12)
    assert out[:, CB_F23] == pytest.approx([ab ** 1.5 * s] * count, rel=1e-12)
    assert out[:, CB_F33] == pytest.approx([ab * ab * s ** (4 / 3)] * count, rel=1e-12)


def test_small_patch_inside_a_large_one_leaves_it_nearly_unchanged():
    """A continuation carrying 1 % of the load 1 mm from a tread point: the total stays within 1 % of
    the tread point's force, the small point keeps ≈ N_small² / N_large."""
    out = _shared([(N0, A0, B0, 0.0, 0.0, 0.05), (0.01 * N0, A0 * 0.01 ** (1 / 3), B0 * 0.01 ** (1 / 3),
                                                   1e-3, 0.0, 0.05)])
    assert out[0, CB_N] == pytest.approx(N0, rel=0.01)
    assert out[1, CB_N] < 0.02 * 0.01 * N0  # < 2 % of its own Hertz force
    assert out[:, CB_N].sum() == pytest.approx(N0, rel=0.01)


def test_force_is_continuous_as_one_patch_slides_out_of_another():
    """Two equal points, one moved along the rail from on top of the other to 1.5 times the sum of
    their lateral semi-axes away in 3 000 steps: the total force rises from N0 to 2 N0 without a
    step larger than 0.1 % of N0 (the overlap is Lipschitz in the distance), and equals the Hertz
    sum once the ellipses no longer reach each other."""
    d = np.linspace(0.0, 1.5 * 2 * B0, 3001)
    total = np.array([_shared([(N0, A0, B0, 0.0, 0.0, 0.0), (N0, A0, B0, x, 0.0, 0.0)])[:, CB_N].sum()
                      for x in d])
    assert total[0] == pytest.approx(N0, rel=1e-12)
    assert np.all(np.diff(total) >= -1e-9 * N0)
    assert np.abs(np.diff(total)).max() < 1e-3 * N0
    assert total[d >= 2 * B0] == pytest.approx(2 * N0, rel=1e-12)


def test_numpy_form_of_the_rule_matches_the_kernel():
    """tests/physics/contact/quasi_static.shared_forces (the quasi-static table tests' normal law)
    against the kernel on 200 random sets of 2–6 points of one wheel, within 1e-12."""
    rng = np.random.default_rng(20)
    for _ in range(200):
        k = int(rng.integers(2, 7))
        n = rng.uniform(0.0, 2 * N0, k)
        scale = np.cbrt(n / N0)
        pts = [(n[i], A0 * scale[i], B0 * scale[i], rng.uniform(-8e-3, 8e-3), rng.uniform(-5e-3, 5e-3),
                rng.uniform(0.0, 1.2)) for i in range(k)]
        kern = _shared(pts)[:, CB_N]
        arr = np.array(pts).T[:, None, :]
        ref = shared_forces(arr[0], arr[1], arr[2], arr[3], arr[4], arr[5])[0]
        assert kern == pytest.approx(ref, rel=1e-12, abs=1e-9)


def _load_case(points: str, overlaps: str):
    """Load case R600_right_300 of the Ding2022 example's wear forecast (230–610 m at 80 km/h, TB/T
    3352 seed 1) on the forecast's own profiles at 3 721 km; returns (min P, max P) over the wheels [N]."""
    data = tomllib.loads((ROOT / "examples" / "ding2022-line.toml").read_text())
    data.pop("wear")
    data["line"].update(start_chainage_m=230.0, end_chainage_m=610.0)
    data["speed"] = {"constant_kmh": 80.0}
    data["solver"].update(contact_points=points, overlapping_points=overlaps)
    wheels = [tuple(read_profile(WORN / f"wheel_axle{a}_{side}.whl") for side in ("left", "right"))
              for a in (1, 2, 3, 4)]
    rails = tuple(read_profile(WORN / f"rail_R600_right_300_{side}.ban") for side in ("left", "right"))
    res = simulate(scenario_from_dict(data), wheel_profiles=wheels, rail_profiles=rails)
    assert res.outcome.status == "completed", res.outcome.message
    p = np.asarray(res.channels["wheel_vertical_force_P"])
    return float(p.min()), float(p.max())


@pytest.mark.skipif(JIT_DISABLED, reason="a dynamics run with branch tables")
def test_branch_tables_of_a_conformal_worn_pair_carry_the_one_slot_tables_loads():
    """On the worn pair the one-slot tables have no jump at the loaded treads, so their wheel loads are
    the reference: 21.8–37.6 kN (static 29.6 kN). The branch tables hold up to 13 points of one
    conformal patch per node; summed, those points gave 12.8–61.4 kN (the forecast derailed on them at
    3 721 km); shared, 21.6–38.2 kN. Bound: the shared extremes within 5 % of the one-slot ones, the
    summed maximum above 1.3 times theirs (the rule matters on this pair)."""
    lo_ref, hi_ref = _load_case("lowest", "share")
    lo, hi = _load_case("branches", "share")
    assert lo == pytest.approx(lo_ref, rel=0.05)
    assert hi == pytest.approx(hi_ref, rel=0.05)
    _lo_sum, hi_sum = _load_case("branches", "sum")
    assert hi_sum > 1.3 * hi_ref


def test_unknown_overlap_rule_is_refused_naming_the_choices():
    """A scenario's [solver] overlapping_points outside share / sum names the field and the choices;
    so does a TrackAssembly built in code."""
    with pytest.raises(ScenarioError, match=r"solver\.overlapping_points.*'share'.*'sum'"):
        scenario_from_dict({"solver": {"overlapping_points": "max"}})
    w = read_profile(WORN / "wheel_axle1_left.whl")
    r = read_profile(WORN / "rail_R600_right_300_left.ban")
    with pytest.raises(ValueError, match=r"TrackAssembly.overlaps: unknown 'max'; accepted: \['share', 'sum'\]"):
        profile_contact([(w, w)], r, r, TrackAssembly(overlaps="max"))


def test_a_changed_overlap_rule_reuses_the_cached_tables():
    """The tables do not depend on the overlap rule, the creep law or the spin model: the kernel reads
    those from the parameter vector. A run that changes only them reuses the cached tables (the same
    array, not rebuilt) with its own flags on a copy, and the earlier setup keeps its flags."""
    from backend.physics.solver import layout as L
    from backend.physics.solver.simulation import _contact
    from backend.physics.vehicle import parameter_set

    params = parameter_set("Zhou2023")
    data = tomllib.loads((ROOT / "examples" / "zhou2023-yard.toml").read_text())
    share, _ = _contact(scenario_from_dict(data), 4, None, None, params)
    data["solver"].update(overlapping_points="sum", creep="linear")
    summed, _ = _contact(scenario_from_dict(data), 4, None, None, params)
    assert summed.table_data is share.table_data
    assert (share.cp[L.CP_SHARE_OVERLAPS], summed.cp[L.CP_SHARE_OVERLAPS]) == (1.0, 0.0)
    assert share.cp[L.CP_CREEP] != summed.cp[L.CP_CREEP]
