"""Worn wheel profiles on the Zhou2023 yard line (docs/studies/zhou2023.md, "Fixed").

Before the fix the worn-worn state lifted wheels (ΔP/P̄ = 1.0), gave axle lateral forces H of
0.1–16 MN and stopped as derailed: (1) the measured heavy-haul wheel's lowest contact point
jumps across its hollow tread at |y| = 4.1 mm (51 → 42.5 mm on the wheel) and the table's
nearest-node rule turned the jump into a 60 % step of the penetration (P chattering 0 … 207 kN);
(2) on the measured worn rail site_b_hr.prr that wheel's table has no contact at all at
|y| = 10.4–11.4 mm (flange contact).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from backend.physics.assessment.adapters import simulate_kwargs
from backend.physics.assessment.sweep import SweepCase
from backend.physics.contact import geometry as G
from backend.physics.profiles import read_profile, standard_profile
from backend.physics.scenario import load_scenario
from backend.physics.solver.profile_contact import (
    ProfilePairError,
    TrackAssembly,
    bridge_point_jumps,
    profile_contact,
)
from backend.physics.solver.simulation import simulate

ROOT = Path(__file__).resolve().parents[3]
SCENARIO = ROOT / "examples" / "zhou2023-yard.toml"
HEAVY_HAUL = ROOT / "tests" / "data" / "measured" / "worn_high_mileage.prw"
WORN_RAIL = ROOT / "tests" / "data" / "measured" / "site_b_hr.prr"

MU = 0.3  # yard friction (examples/zhou2023-yard.toml)
FLANGE_ANGLE = math.radians(70.0)  # S1002-type flange angle (EN 13715)
#: Nadal's flange-climb limit (tan δ − μ)/(1 + μ tan δ) = 1.34 at δ = 70°, μ = 0.3 (EN 14363 §4.1)
NADAL = (math.tan(FLANGE_ANGLE) - MU) / (1.0 + MU * math.tan(FLANGE_ANGLE))
H_BOUND = 150e3  # [N] issue bound; below NADAL · 2 P̄ ≈ 171 kN for the yard car (P̄ ≈ 64 kN)


def _one(p):
    return p[0] if isinstance(p, (list, tuple)) else p


def _run(state: str, speed_kmh: float):
    case = SweepCase(str(SCENARIO), speed_kmh / 3.6, state, 0, cars=1)
    return simulate(load_scenario(SCENARIO), **simulate_kwargs(case))


def _check_physical(res):
    ch = res.channels
    assert res.outcome.status == "completed", res.outcome.message
    p = np.asarray(ch["wheel_vertical_force_P"])
    y = np.asarray(ch["wheel_lateral_force_track"])
    h = np.abs(y[0::2] + y[1::2])
    p_mean = float(p.mean())
    assert p.min() > 0.0, f"a wheel lifts: min P {p.min() / 1e3:.1f} kN"
    assert h.max() < H_BOUND, f"max |H| {h.max() / 1e3:.1f} kN"
    assert h.max() < NADAL * 2.0 * p_mean
    return p, h


def test_worn_worn_state_yard_25kmh_physical():
    """Zhou2023 §4.2 worn/worn state, 1 car, 25 km/h: no wheel lift, H within a physical bound.

    Bound on H = Y_L + Y_R: the flanging wheel carries at most Nadal's Q/P (1.34 at 70°, μ 0.3;
    EN 14363) times its load before it climbs, the inner one μ P, so |H| < 1.34 · 2 P̄ ≈ 171 kN (P̄ ≈ 64 kN);
    the test uses 150 kN (issue). Before the fix: ΔP/P̄ = 1.0, H 786 kN (25 km/h), 16 463 kN
    (5 km/h). After: min P 38 kN, H 35 kN (1 car, seed 0; tolerance: the bounds above).
    """
    p, h = _check_physical(_run("worn-worn", 25.0))
    assert p.min() > 20e3


def test_heavy_haul_wheel_on_new_rail_no_chatter():
    """Measured heavy-haul wheel on 60E1 at 1:40, 25 km/h: the contact jump at |y| = 4.1 mm.

    Before: P of axle 2 left 0 … 207 kN (chatter on the penetration step), after: min P 37 kN,
    max P 128 kN (quasi-static flanging ≈ 2 P̄). Bounds: P > 0, P < 2.5 P̄, H as above.
    """
    case = SweepCase(str(SCENARIO), 25 / 3.6, "new-new", 0, cars=1)
    kw = simulate_kwargs(case)
    kw["wheel_profiles"] = _one(read_profile(HEAVY_HAUL))
    res = simulate(load_scenario(SCENARIO), **kw)
    p, _ = _check_physical(res)
    assert p.max() < 2.5 * p.mean()


def test_bridge_keeps_the_gap_envelope_continuous():
    """Heavy-haul wheel / 60E1 table: across the jump the interpolated min gap is continuous.

    Geometry: the lower envelope min_k gap_k(y) of two continuous profiles is continuous, so on a
    10 µm sampling its second difference (slope change × 10 µm) stays ≪ the 59 µm step the
    nearest-node rule gave at mid-interval without the bridge; tolerance 2 µm.
    """
    w = _one(read_profile(HEAVY_HAUL))
    r = _one(standard_profile("60E1"))
    a = TrackAssembly(wheel_radius=0.365)
    track = G.WheelsetTrack(w, w, r, r, gauge=a.gauge, measuring_depth=a.measuring_depth,
                            inclination=a.inclination, flange_back=a.flange_back, wheel_radius=a.wheel_radius)
    tb = G.wheel_rail_table(track, "left", y_max=a.y_max, step=a.step, max_points=a.max_points,
                            prominence=a.prominence)
    pts = bridge_point_jumps(tb.points)
    header = np.array([tb.y[0], tb.y[1] - tb.y[0], len(tb.y), pts.shape[1], G.NFIELD])
    data = pts.reshape(-1).copy()
    out = np.zeros(pts.shape[1] * G.NFIELD)

    def envelope(y):
        G.wheel_rail_table_interpolate(header, data, y, out)
        o = out.reshape(-1, G.NFIELD)
        return min(o[k, G.F_GAP] for k in range(o.shape[0]) if o[k, G.F_VALID] > 0.5)

    ys = np.arange(-8e-3, 8e-3, 1e-6)
    env = np.array([envelope(y) for y in ys[::10]])
    jumps = np.abs(np.diff(env, 2))
    assert jumps.max() < 2e-6, f"max envelope step {jumps.max() * 1e6:.1f} µm"


def test_incompatible_pair_refused():
    """Heavy-haul wheel on the measured worn rail: a table hole at |y| = 10.4–11.4 mm is refused."""
    w = _one(read_profile(HEAVY_HAUL))
    r = _one(read_profile(WORN_RAIL))
    with pytest.raises(ProfilePairError, match=r"worn_high_mileage\.prw.*site_b_hr\.prr.*no contact point"):
        profile_contact([(w, w)], r, r, TrackAssembly(wheel_radius=0.365))


PREDICTED_WHEEL = ROOT / "tests" / "data" / "predicted" / "lma_90000km_axle4_right.whl"
PREDICTED_RAIL = ROOT / "tests" / "data" / "predicted" / "r100_outer_rail_90000km.ban"


def test_contact_jumps_finds_a_tread_to_flange_jump_within_one_slot():
    """A slot whose point moves 24 mm along the wheel and turns from 0.06 to 0.86 rad between two
    nodes is reported; a 10 mm jump with a 0.03 rad turn (S1002/60E1's tread jump) is not."""
    from backend.physics.solver.profile_contact import contact_jumps

    y = np.array([0.0052, 0.0053, 0.0054, 0.0055])
    pts = np.zeros((4, 2, G.NFIELD))
    pts[:, 0, G.F_VALID] = 1.0
    pts[:, 0, G.F_LAT_WHEEL] = [0.0594, 0.0593, 0.0352, 0.0341]
    pts[:, 0, G.F_ANGLE] = [0.06, 0.06, 0.86, 0.98]
    (j,) = contact_jumps(pts, y, climb_limit=0.02)
    assert j["y_mm"] == pytest.approx(5.3, abs=1e-9) and j["jump_mm"] == pytest.approx(24.1, abs=1e-9)
    assert (j["angle_from_rad"], j["angle_to_rad"]) == (0.06, 0.86)
    tread = pts.copy()
    tread[:, 0, G.F_LAT_WHEEL] = [0.0720, 0.0722, 0.0620, 0.0615]
    tread[:, 0, G.F_ANGLE] = [0.03, 0.03, 0.06, 0.06]
    assert contact_jumps(tread, y, climb_limit=0.02) == []
    # the same jump through a disappearing and an appearing slot (what bridge_point_jumps joins)
    split = np.zeros((4, 2, G.NFIELD))
    split[:2, 0] = pts[:2, 0]
    split[2:, 1] = pts[2:, 0]
    assert [round(x["jump_mm"], 6) for x in contact_jumps(split, y, climb_limit=0.02)] == [24.1]
    assert contact_jumps(pts, y, climb_limit=0.005) == []  # beyond the climb limit: not reported


def test_predicted_conformal_pair_is_reported_by_one_slot_tables_only():
    """docs/studies/zhou2023.md (predicted state): the 90 000 km LMA wheel on its own worn R 100 m
    rail is conformal from tread to flange root. In the default one-slot tables (``TrackAssembly.points
    = "lowest"``) its contact point jumps ~24-28 mm along the wheel in one 0.2 mm step of y with the
    contact angle turning from ~0.06 to > 0.8 rad, and the sweep reports it. The opt-in branch tables
    keep tread and flange root in slots of their own, each continued until its gap has opened
    (profile_contact.branch_points), so no slot jumps and nothing is reported (docs/contact.md: the
    pair's wheel loads stay 37-98 kN in the yard runs). The yard example's "auto" tables give the pair
    branch tables, so its sweep reports nothing. New S1002 and new LMA on 60E1: none either."""
    from backend.physics.solver.profile_contact import TrackAssembly, profile_contact
    from backend.physics.solver.simulation import contact_jumps_of

    new_lma = standard_profile("LMA")
    worn = read_profile(PREDICTED_WHEEL)
    rail = read_profile(PREDICTED_RAIL)
    sc = load_scenario(SCENARIO)
    assert sc.solver.contact_points == "auto"
    assert contact_jumps_of(sc, wheel_profiles=[(new_lma, worn)] * 4, rail_profiles=(rail, rail)) == []
    sc = sc.model_copy(update={"solver": sc.solver.model_copy(update={"contact_points": "lowest"})})
    jumps = contact_jumps_of(sc, wheel_profiles=[(new_lma, worn)] * 4, rail_profiles=(rail, rail))
    assert jumps, "the predicted pair's tread-to-flange jump was not found in the one-slot tables"
    j = jumps[0]
    assert j["side"] == "right" and 4.0 <= j["y_mm"] <= 7.0, j
    assert j["jump_mm"] > 20.0 and j["from_mm"] > 50.0 and j["to_mm"] < 40.0, j
    assert j["angle_from_rad"] < 0.1 and j["angle_to_rad"] > 0.8, j
    assert profile_contact([(new_lma, worn)], rail, rail, TrackAssembly(points="branches"))[0].jumps == ()
    assert contact_jumps_of(sc) == []  # the scenario's own new S1002 on new 60E1
    assert contact_jumps_of(sc, wheel_profiles=new_lma) == []
