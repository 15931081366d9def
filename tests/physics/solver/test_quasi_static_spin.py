"""The quasi-static wheelset spin balances the pitch moment of the saturated creep forces.

With the pitch DOF frozen (``spin = "quasi_static"``) the wheelset's spin perturbation is the one
at which the longitudinal creep forces carry no moment about the axle, Σ r Fx = 0 — what the pitch
DOF settles on within a fraction of a millisecond (τ ≈ I_y v / Σ f11 r² ≈ 0.3 ms for the Zhou2023
wheelset at 25 km/h). Where Shen–Hedrick–Elkins saturates a flange point by its lateral creepage
and leaves the tread points linear, the balance of the linear forces is far from that of the
saturated ones; the spin must balance the forces the wheelset actually carries.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from backend.physics.profiles import standard_profile
from backend.physics.scenario import load_scenario
from backend.physics.solver import layout as L
from backend.physics.solver import simulation as S
from backend.physics.solver.engine import accelerations, static_state
from backend.physics.solver.kernel.contact import SPIN_TOLERANCE
from backend.physics.solver.profile_contact import TrackAssembly, profile_contact
from backend.physics.vehicle import parameter_set
from backend.physics.vehicle.consist import build_train

ROOT = Path(__file__).resolve().parents[3]
SCENARIO = ROOT / "examples" / "zhou2023-yard.toml"
V = 6.94  # m/s
MU = 0.3


def _one(p):
    return p[0] if isinstance(p, (list, tuple)) else p


@pytest.fixture(scope="module")
def yard():
    p = parameter_set("Zhou2023")
    w = _one(standard_profile("S1002"))
    r = _one(standard_profile("60E1"))
    contact, index = profile_contact([(w, w)] * 4, r, r, TrackAssembly(wheel_radius=p.wheel_radius))
    model = build_train(p, 1, table_index=index, friction=(MU, MU))
    line, _ = S._line(load_scenario(SCENARIO), 14.0, False, "none", None, 0)
    return model, contact, line


@pytest.mark.parametrize("yaw", [0.015, 0.03, -0.02])
@pytest.mark.parametrize("shift_mm", [7.0, -7.0, 2.0])
def test_spin_zeroes_the_pitch_moment_of_the_saturated_forces(yard, yaw, shift_mm):
    """Leading wheelset of the yard car (S1002/60E1, μ 0.3, 25 km/h) shifted and yawed: the recorded
    creep forces of its points give Σ r Fx within SPIN_TOLERANCE · Σ r μ N of zero, on the tread
    (2 mm) and with a flange point in contact (±7 mm; its tangential force saturated to > 90 % of
    μ N at 30 mrad, so the linear balance would leave a moment of several kN m)."""
    model, contact, line = yard
    q = static_state(model, contact, line, 40.0, V)
    o = 6 * int(model.ws[0, L.W_BODY])
    q[o + 1] += shift_mm * 1e-3
    q[o + 5] = yaw
    _acc, rec = accelerations(model, contact, line, q, np.zeros_like(q), 40.0, V, record=True)
    pts = np.concatenate([rec["points"][0], rec["points"][1]])
    pts = pts[pts[:, L.RP_NORMAL] > 0.0]
    r, fx, n = pts[:, L.RP_RADIUS], pts[:, L.RP_FX], pts[:, L.RP_NORMAL]
    cap = float(np.sum(r * MU * n))
    assert abs(float(np.sum(r * fx))) <= SPIN_TOLERANCE * cap * 1.0001
    flange = pts[:, L.RP_ANGLE] > 1.0
    if abs(shift_mm) > 5.0:
        assert flange.any(), "no flange point at 7 mm"
        if abs(yaw) >= 0.03:
            ft = np.hypot(pts[flange, L.RP_FX], pts[flange, L.RP_FY])
            assert np.all(ft > 0.9 * MU * pts[flange, L.RP_NORMAL])
    # the spin does not stop the wheelset carrying creep forces: the treads still steer it
    assert math.isfinite(float(np.sum(fx)))


def test_the_conformal_pair_keeps_its_yaw_in_the_yard_curve():
    """The predicted 90 000 km LMA wheel on its predicted rail (tests/data/predicted), 1 car, 25 km/h,
    the yard S-curve to 45 m, the example's contact tables ("auto": this pair's one-slot
    table jumps, so it gets branch tables): with the spin balanced on the saturated forces the
    wheelsets yaw no more than 15 % beyond the S1002/60E1 car's on the same track, and below 35 mrad;
    no wheel load exceeds 2.5 P0. Measured on seeds 1 / 2 / 3: 31.9 / 28.9 / 27.7 mrad against
    29.4 / 27.3 / 25.6 mrad (+5 to +9 %). On the linear balance they ran away to the tables' 40 mrad
    at 23.8–30.7 m (and to 60 mrad on a ±60 mrad table), the treads braking at 13–20 kN per
    flanging wheelset."""
    sc = load_scenario(SCENARIO)
    assert sc.solver.contact_points == "auto"
    data = ROOT / "tests" / "data" / "predicted"
    prof = sc.profiles.model_copy(update={"wheel": str(data / "lma_90000km_axle4_right.whl"),
                                          "rail_left": str(data / "r100_outer_rail_90000km.ban"),
                                          "rail_right": str(data / "r100_outer_rail_90000km.ban")})
    reference = S.simulate(sc, cars=1, speed_kmh=25.0, max_simulated_time_s=45.0 / V)
    sc = sc.model_copy(update={"profiles": prof})
    res = S.simulate(sc, cars=1, speed_kmh=25.0, max_simulated_time_s=45.0 / V)
    assert res.outcome.status == "completed", res.outcome.message
    assert "branch tables" in res.summary["contact_tables"], res.summary["contact_tables"]
    assert res.summary["contact_jumps"] == []
    yaw, yaw_ref = (float(np.abs(r.channels["wheelset_yaw"]).max()) for r in (res, reference))
    assert yaw < 1.15 * yaw_ref and yaw < 0.035, (yaw, yaw_ref)
    assert res.channels["wheel_vertical_force_P"].max() < 2.5 * float(np.mean(res.model.static_wheel_load))


def test_auto_tables_branch_only_the_pairs_whose_one_slot_table_jumps():
    """``[solver] contact_points = "auto"`` (the yard example's): S1002/60E1 keeps its one-slot tables
    (K = 1, no jumps), LMA/60N, whose one-slot table jumps 28.6 mm across the left wheel at
    y = −5.8 mm (flange root δ 1.17 rad to tread δ 0.05 rad), gets branch tables on both wheels
    (3 slots) and reports no jumps; "lowest" on LMA/60N reports the jump."""
    sc = load_scenario(SCENARIO)
    p = parameter_set("Zhou2023")
    new, _ = S._contact(sc, 4, None, None, p)
    assert int(new.cp[L.CP_K_POINTS]) == 1 and new.jumps == ()
    lma = sc.model_copy(update={"profiles": sc.profiles.model_copy(update={"wheel": "LMA", "rail_left": "60N",
                                                                         "rail_right": "60N"})})
    auto, _ = S._contact(lma, 4, None, None, p)
    assert int(auto.cp[L.CP_K_POINTS]) == 3 and auto.jumps == ()
    assert "branch tables (the one-slot table jumped) for LMA / LMA on 60N / 60N" in auto.description
    one = lma.model_copy(update={"solver": lma.solver.model_copy(update={"contact_points": "lowest"})})
    lowest, _ = S._contact(one, 4, None, None, p)
    assert int(lowest.cp[L.CP_K_POINTS]) == 1
    assert lowest.jumps and lowest.jumps[0]["jump_mm"] > 20.0


def _spin_buffer(points):
    """A one-wheelset contact buffer with ``points``: (N, r, f11, f22, f23, cx, cy, spin, n0y, μ)."""
    from backend.physics.solver.kernel import common as C

    cb = np.zeros((1, max(len(points), 1), C.NCB))
    cols = (C.CB_N, C.CB_RR, C.CB_F11, C.CB_F22, C.CB_F23, C.CB_CX, C.CB_CY, C.CB_SPIN, C.CB_N0Y, C.CB_MU)
    for i, p in enumerate(points):
        for c, x in zip(cols, p, strict=True):
            cb[0, i, c] = x
    return cb


def _solve(cb, npt, v):
    from backend.physics.solver.kernel import common as C
    from backend.physics.solver.kernel.contact import pitch_moment, saturated_spin

    f11, rr, cx = cb[0, :npt, C.CB_F11], cb[0, :npt, C.CB_RR], cb[0, :npt, C.CB_CX]
    den = float(np.sum(f11 * rr * rr))
    dom = saturated_spin(cb, 0, npt, v, -v * float(np.sum(f11 * rr * cx)) / den, den)
    g, cap = pitch_moment(cb, 0, npt, v, dom)
    loaded = (cb[0, :npt, C.CB_N] > 0) & (cb[0, :npt, C.CB_MU] > 0) & (f11 > 0)
    zeros = -cx[loaded] * v / rr[loaded]  # the spin that zeroes each loaded point's cx
    return dom, g, cap, zeros.min(), zeros.max()


def test_spin_stays_between_the_points_creepage_zeros_where_every_force_saturates():
    """A lightly loaded point in full slip beside a loaded tread point: at the linear solution both
    forces saturate the same way and Σ r Fx is flat at −Σ r μ N, so a secant step from there went
    to 995 399 rad/s (a longitudinal creepage of 10⁵: in the LIM line's wear forecast one such
    step in a yard run put 29 mm of wear on a wheel). The root lies between the spins that zero
    the points' creepages (each r Fx has the sign of −cx); it is found there to the tolerance."""
    cb = _spin_buffer([(17.24, 0.3484, 5.683e6, 2252.5, -544.5, 0.35108, 0.050259, 0.17357, -0.72827, 0.47102),
                       (113570.0, 0.35349, 3.2535e6, 24171.0, -19864.0, 0.0037399, 0.016007, -0.11265, -0.54773,
                        0.37119)])
    dom, g, cap, lo, hi = _solve(cb, 2, 7.6467)
    assert lo <= dom <= hi, (dom, lo, hi)
    assert abs(g) <= SPIN_TOLERANCE * cap


def test_spin_is_found_within_its_bracket_for_random_contacts():
    """2 000 random wheelsets of 2–4 points (loads 0–120 kN, some of a few N; Kalker coefficients
    10–3·10⁷ N; creepages up to 0.2, spin up to 20 1/m; speeds 0.5–30 m/s): the spin always lies
    between the points' creepage zeros and zeroes Σ r Fx to SPIN_TOLERANCE · Σ r μ N."""
    rng = np.random.default_rng(23)
    for _ in range(2000):
        npt = int(rng.integers(2, 5))
        pts = []
        for _ in range(npt):
            load = rng.uniform(0, 120e3) if rng.random() > 0.1 else rng.uniform(0, 500)
            pts.append((load, rng.uniform(0.34, 0.39), 10 ** rng.uniform(1, 7.5), 10 ** rng.uniform(1, 7.5),
                        10 ** rng.uniform(2, 5) * rng.choice([-1, 1]), rng.normal(0, 0.02) * 10 ** rng.uniform(-2, 1),
                        rng.normal(0, 0.05), rng.normal(0, 2) * 10 ** rng.uniform(-1, 1), rng.uniform(-1, 1),
                        rng.uniform(0.1, 0.5)))
        v = float(rng.uniform(0.5, 30))
        dom, g, cap, lo, hi = _solve(_spin_buffer(pts), npt, v)
        margin = 1e-9 * max(1.0, abs(lo), abs(hi))
        assert lo - margin <= dom <= hi + margin, (pts, v, dom, lo, hi)
        assert abs(g) <= SPIN_TOLERANCE * cap * (1 + 1e-9), (pts, v, g / cap)
