"""The solver's wheel–rail contact over lateral shift and yaw (profile_contact, kernel tables).

Sources: the flange lead of a yawed wheelset, x ≈ r tan δ tan ψ (lowest-point method for a
yawed surface of revolution; Shabana, Zaazaa & Sugiyama 2008, "Railroad Vehicle Dynamics: A
Computational Approach", ch. 5; Wickens 2003, "Fundamentals of Rail Vehicle Dynamics", §2.5);
Hertz's normal contact, N = (δ / C_h)^{3/2} (Johnson 1985, "Contact Mechanics", §4.2).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from backend.physics.profiles import standard_profile
from backend.physics.scenario import load_scenario
from backend.physics.solver import kernel
from backend.physics.solver import layout as L
from backend.physics.solver import simulation as S
from backend.physics.solver.engine import accelerations, static_state
from backend.physics.solver.profile_contact import TrackAssembly, profile_contact
from backend.physics.vehicle import parameter_set
from backend.physics.vehicle.consist import build_train

ROOT = Path(__file__).resolve().parents[3]
SCENARIO = ROOT / "examples" / "zhou2023-yard.toml"
YAW = TrackAssembly()  # the solver's yaw tables: ±40 mrad, 5 mrad steps
P0 = 64e3  # static wheel load of the yard car [N] (Zhou2023 parameter set: ≈ 64 kN)


def _one(p):
    return p[0] if isinstance(p, (list, tuple)) else p


def _setup(wheel: str, rail: str):
    w = _one(standard_profile(wheel))
    r = _one(standard_profile(rail))
    return profile_contact([(w, w)], r, r, YAW)[0]


def _points(setup, itab: int, y: float, yaw: float) -> np.ndarray:
    """(K, NTF) kernel table interpolation at (y, ψ); invalid slots have T_VALID 0."""
    kk = int(setup.table_header[itab, L.TH_K])
    out = np.zeros(kk * L.NTF)
    kernel._table_at(setup.table_header, setup.table_data, itab, y, yaw, out)
    return out.reshape(kk, L.NTF)


def _normal_force(pts: np.ndarray, approach: float) -> float:
    n = 0.0
    for p in pts:
        if p[L.T_VALID] > 0.5:
            pen = (approach - p[L.T_GAP]) * p[L.T_COS_ANGLE]
            if pen > 0.0:
                n += (pen / p[L.T_HERTZ_C]) ** 1.5
    return n


def _vertical_load(pts: np.ndarray, approach: float) -> float:
    """Σ N_k cos δ_k of the points at a vertical approach [m] (the wheel's vertical load)."""
    v = 0.0
    for p in pts:
        if p[L.T_VALID] > 0.5:
            pen = (approach - p[L.T_GAP]) * p[L.T_COS_ANGLE]
            if pen > 0.0:
                v += (pen / p[L.T_HERTZ_C]) ** 1.5 * p[L.T_COS_ANGLE]
    return v


def _equilibrium(pts: np.ndarray, load: float) -> float:
    """Approach at which the wheel carries ``load`` (bisection; the load rises with the approach)."""
    gmin = min(p[L.T_GAP] for p in pts if p[L.T_VALID] > 0.5)
    lo, hi = gmin, gmin + 2e-3
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if _vertical_load(pts, mid) < load:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


@pytest.mark.parametrize("wheel,rail", [("S1002", "60E1"), ("LMA", "60N")])
@pytest.mark.parametrize("yaw", [0.0, 0.012])
def test_normal_force_continuous_on_a_quasi_static_lateral_sweep(wheel, rail, yaw):
    """Quasi-static lateral sweep of the right wheel carrying P0 = 64 kN (10 µm steps, ψ = 0 and
    12 mrad), through the kernel's table interpolation:

    - on the tread (|y| <= 4.5 mm, where the contact crosses the tread jumps of both pairs) the
      total normal force Σ N_k changes by no more than 2 % of P0 per 0.1 mm of y;
    - over |y| <= 8 mm (tread, flange root and flange) the wheel's height above the rail (the
      equilibrium approach) has no step: sampled at 2 µm, its largest move inside any 10 µm of y
      is at most half of that 10 µm interval's move plus 0.2 µm (a continuous, piecewise smooth
      approach moves ≈ 1/5 of it in 2 µm; a jump of the table's gap would move it whole).

    At the flange transition the normal force itself follows N = P0 / cos δ as the contact angle
    rises from the root (≈ 0.45 rad) to the flange (1.22 rad) within one table interval: the two-
    point contact jump of the lowest-point geometry, not a table step."""
    setup = _setup(wheel, rail)
    itab = 1  # right wheel
    ys = np.arange(-8e-3, 8e-3 + 1e-9, 2e-6)
    n = np.empty(ys.size)
    a = np.empty(ys.size)
    for i, y in enumerate(ys):
        pts = _points(setup, itab, float(y), yaw)
        a[i] = _equilibrium(pts, P0)
        n[i] = _normal_force(pts, a[i])
    tread = np.abs(ys) <= 4.5e-3 + 1e-12
    nt = n[tread]
    per_01mm = np.abs(nt[50:] - nt[:-50])  # 50 steps of 2 µm
    worst = int(np.argmax(per_01mm))
    assert per_01mm.max() <= 0.02 * P0, (f"{wheel}/{rail} ψ = {yaw * 1e3:.0f} mrad: step "
                                         f"{per_01mm.max() / 1e3:.2f} kN per 0.1 mm at y = "
                                         f"{ys[tread][worst] * 1e3:.2f} mm")
    m = (a.size - 1) // 5 * 5
    coarse = np.abs(a[5:m + 1:5] - a[0:m - 4:5])  # per 10 µm
    fine = np.abs(np.diff(a[:m + 1])).reshape(-1, 5).max(axis=1)  # largest 2 µm move inside each
    bad = np.flatnonzero(fine > 0.5 * coarse + 2e-7)
    assert bad.size == 0, (f"{wheel}/{rail} ψ = {yaw * 1e3:.0f} mrad: approach step {fine[bad[0]] * 1e6:.1f} µm "
                           f"in 2 µm at y = {ys[5 * bad[0]] * 1e3:.3f} mm")


def _yard_model():
    sc = load_scenario(SCENARIO)
    p = parameter_set("Zhou2023")
    w = _one(standard_profile("S1002"))
    r = _one(standard_profile("60E1"))
    contact, index = profile_contact([(w, w)] * 4, r, r, TrackAssembly(wheel_radius=p.wheel_radius))
    model = build_train(p, 1, table_index=index)
    line, _ = S._line(sc, 14.0, False, "none", None, 0)
    return model, contact, line


@pytest.mark.parametrize("yaw", [0.005, 0.012, -0.012])
def test_flange_lead_from_the_solver_path(yaw):
    """Leading wheelset of the yard car shifted 8 mm onto its right flange (S1002/60E1) and yawed
    by ψ: the recorded flange point (the steepest loaded point of the right wheel) lies ahead of
    the axle's plane by x ≈ r tan δ ψ (small angle; Shabana, Zaazaa & Sugiyama 2008, ch. 5), to
    within 5 % (the lowest-point geometry gives r sin θ cos ψ with sin θ = tan δ_w tan ψ, and the
    bilinear interpolation over 5 mrad of ψ)."""
    model, contact, line = _yard_model()
    q = static_state(model, contact, line, 40.0, 6.94)
    o = 6 * int(model.ws[0, L.W_BODY])
    q[o + 1] += 0.008
    q[o + 5] = yaw
    _acc, rec = accelerations(model, contact, line, q, np.zeros_like(q), 40.0, 6.94, record=True)
    pts = rec["points"][1]  # wheel 1: wheelset 0, right
    k = int(np.argmax(np.where(pts[:, L.RP_NORMAL] > 0.0, pts[:, L.RP_ANGLE], -1.0)))
    delta = pts[k, L.RP_ANGLE]
    lead = pts[k, L.RP_LEAD]
    r = math.hypot(pts[k, L.RP_RADIUS], lead)
    assert delta > 1.0, f"no flange contact (δ = {delta:.3f} rad)"
    assert lead == pytest.approx(r * math.tan(delta) * yaw, rel=0.05)
    # the lead's vertical slip −ω_y·x turned into the flange's lateral direction: the lateral
    # creepage is −ψ (cos δ + sin δ tan δ) = −ψ / cos δ (at rest laterally; 10 %: the roll and
    # spin terms of the static state), not the −ψ cos δ of a contact in the axle's plane
    assert pts[k, L.RP_CY] == pytest.approx(-yaw / math.cos(delta), rel=0.1)


def test_yaw_beyond_the_tables_stops_the_run_naming_wheel_rail_side_and_range():
    """A wheelset yawed beyond the tables' ±40 mrad is an error, not a clamp."""
    from backend.physics.solver.engine import run

    model, contact, line = _yard_model()
    q = static_state(model, contact, line, 40.0, 6.94)
    q[6 * int(model.ws[0, L.W_BODY]) + 5] = 0.06
    res = run(model, contact, line, np.array([[0.0, 6.94], [1e4, 6.94]]), start=40.0, duration=0.01, dt=2e-4, q0=q,
              check_step=False)
    assert res.outcome.status == "yaw_out_of_range"
    assert "[-40.0, 40.0] mrad" in res.outcome.message and "'S1002'" in res.outcome.message
    assert "rail '60E1'" in res.outcome.message and "left wheel" in res.outcome.message


def test_short_yard_run_wheel_loads_bounded():
    """Zhou2023 yard example, 1 car, 25 km/h, 3 s: completes, no wheel lifts, and no wheel load
    above 2.5 × the mean (static) wheel load (the issue's bound outside flange impacts)."""
    from backend.physics.solver.simulation import simulate

    res = simulate(load_scenario(SCENARIO), cars=1, speed_kmh=25.0, max_simulated_time_s=3.0)
    assert res.outcome.status == "completed", res.outcome.message
    p = np.asarray(res.channels["wheel_vertical_force_P"])
    assert p.min() > 0.0 and p.max() < 2.5 * p.mean(), (p.min(), p.max(), p.mean())
    assert res.summary["contact_jumps"] == []


def test_zero_yaw_tables_stay_available():
    """``TrackAssembly(yaw_max=0)``: one yaw row (the zero-yaw per-wheel tables, separate slots,
    jumps bridged), no lead and no yaw dependence; the default tables depend on ψ at the flange."""
    w = _one(standard_profile("S1002"))
    r = _one(standard_profile("60E1"))
    flat = profile_contact([(w, w)], r, r, TrackAssembly(yaw_max=0.0))[0]
    assert flat.table_header[1, L.TH_NYAW] == 1.0
    a = _points(flat, 1, 0.008, 0.0)
    b = _points(flat, 1, 0.008, 0.03)
    assert np.array_equal(a, b) and np.all(a[:, L.T_LEAD] == 0.0)
    yawed = _setup("S1002", "60E1")
    assert yawed.table_header[1, L.TH_NYAW] == 17.0  # ±40 mrad in 5 mrad steps
    c = _points(yawed, 1, 0.008, 0.03)
    lead = c[c[:, L.T_VALID] > 0.5, L.T_LEAD]  # the flange point, in whichever slot its branch has
    assert lead.max() > 0.01  # ≈ r tan δ ψ = 0.43 m · 2.6 · 0.03 ≈ 34 mm on the flange


def test_a_yaw_row_with_a_hole_ends_that_tables_yaw_range():
    """The measured heavy-haul wheel (tests/data/measured/worn_high_mileage.prw) on 60E1 has contact
    at every y of the ±45 mrad rows but not of the ±50 mrad rows (its lowest point jumps from tread to
    flange with no gap minimum between). With a ±60 mrad assembly its tables keep ±45 mrad (a run
    yawing beyond stops as yaw_out_of_range, named by the table header), the S1002 wheelset's keep
    ±60 mrad, and the trimmed tables interpolate exactly as tables built for ±45 mrad alone."""
    from backend.physics.profiles import read_profile

    hh = read_profile(ROOT / "tests" / "data" / "measured" / "worn_high_mileage.prw", kind="wheel")
    s1002 = _one(standard_profile("S1002"))
    rail = _one(standard_profile("60E1"))
    mixed, index = profile_contact([(s1002, s1002), (hh, hh)], rail, rail, TrackAssembly(yaw_max=0.06))
    alone = profile_contact([(hh, hh)], rail, rail, TrackAssembly(yaw_max=0.045))[0]
    h = mixed.table_header
    assert h[:, L.TH_NYAW].tolist() == [25.0, 25.0, 19.0, 19.0]
    assert h[2:, L.TH_YAW0] == pytest.approx([-0.045, -0.045], abs=1e-12)
    assert index[1].tolist() == [2.0, 3.0]
    for side in (0, 1):
        np.testing.assert_array_equal(h[2 + side], alone.table_header[side])
        n = alone.table_data.shape[1]
        np.testing.assert_array_equal(mixed.table_data[2 + side, :n], alone.table_data[side])
        assert not mixed.table_data[2 + side, n:].any()
        for y, yaw in ((0.0, 0.0), (0.008, 0.044), (-0.009, -0.031)):
            np.testing.assert_array_equal(_points(mixed, 2 + side, y, yaw), _points(alone, side, y, yaw))
