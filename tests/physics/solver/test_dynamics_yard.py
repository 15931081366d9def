"""The Zhou2023 yard example through the full model (profile contact), 1 car at 25 km/h."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from backend.physics.scenario import load_scenario
from backend.physics.solver.simulation import simulate

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "zhou2023-yard.toml"


@pytest.fixture(scope="module")
def yard_run():
    return simulate(load_scenario(EXAMPLE), cars=1, speed_kmh=25.0)


def _in(ch, w, a, b):
    s = ch["wheelset_chainage"][w]
    return (s > a) & (s < b)


def test_yard_leading_outer_wheel_flanges_and_attack_angle_changes_sign(yard_run):
    """Zhou2023 §4.1, Figs. 11a and 16: in the R 65 m circular curves of the S-curve (right 30–70 m,
    left 80–120 m) the leading wheelset runs against the outer rail: the outer wheel (left in the
    first curve, right in the second) is in flange contact (contact angle > 0.5 rad, S1002 flange
    root/flank) and the attack angle has opposite signs in the two curves."""
    res = yard_run
    assert res.outcome.status == "completed"
    ch = res.channels
    ang = ch["wheel_max_contact_angle"]
    att = ch["attack_angle"][0]
    y = ch["wheel_lateral_displacement_rel_rail"][0]  # axle 1 relative to its (irregular) left rail
    c1 = _in(ch, 0, 36.0, 68.0)
    c2 = _in(ch, 0, 86.0, 118.0)
    assert np.mean(ang[0][c1] > 0.5) > 0.9  # left (outer) wheel of axle 1 flanging in the right curve
    assert np.mean(ang[1][c2] > 0.5) > 0.9  # right (outer) wheel in the left curve
    assert np.mean(ang[1][c1] > 0.5) < 0.1 and np.mean(ang[0][c2] > 0.5) < 0.1
    assert np.median(y[c1]) < -0.004 and np.median(y[c2]) > 0.004  # outwards, against the flange
    a1, a2 = np.median(att[c1]), np.median(att[c2])
    assert a1 * a2 < 0 and min(abs(a1), abs(a2)) > 0.005


def test_yard_forces_are_plausible(yard_run):
    """Zhou2023 Figs. 15a/16 (new wheel / new rail, μ 0.3): flange forces in the circular curves —
    the outer wheel of the leading axle carries a quasi-static lateral force of tens of kN
    (Q/P between 0.3 and 1.2), the axle lateral force H = Y_L + Y_R is tens of kN — while the
    wheels stay on the rail; the mean vertical force of each wheel over the run stays the
    static load within 5 %."""
    res = yard_run
    ch = res.channels
    for name in ("wheel_vertical_force_P", "wheel_lateral_force_Q", "attack_angle", "lim_air_gap"):
        assert np.all(np.isfinite(ch[name]))
    c1 = _in(ch, 0, 36.0, 68.0)
    h = ch["wheel_lateral_force_track"][0] + ch["wheel_lateral_force_track"][1]
    assert np.median(np.abs(h[c1])) > 15e3
    assert np.median(ch["wheel_lateral_force_Q"][0][c1]) > 25e3
    q_outer = ch["wheel_lateral_force_Q"][0][c1]
    p_outer = ch["wheel_vertical_force_P"][0][c1]
    assert 0.3 < np.median(q_outer / p_outer) < 1.2
    for w in res.summary["wheels"]:
        assert w["mean_vertical_force_kN"] == pytest.approx(w["static_vertical_force_kN"], rel=0.05)
    gap = ch["lim_air_gap"]
    assert 0.008 < gap.min() and gap.max() < 0.014  # the operator's band 8–12 mm ± dynamics


def test_yard_mirrored_line_mirrors_the_wheel_forces(yard_run):
    """Symmetry of the full model (profile tables, irregularity, curve geometry): on the mirrored
    yard line (left curve first, rails' irregularities swapped and mirrored) every wheel's P and Q
    equal those of the opposite wheel on the original line within 1 % of the peak, but for at most
    0.1 % of the samples, which stay within 3 %: at a flange run-up the branch tables pass the load
    from the flange root to the flange over ≈ 0.2 mm of y as the exact geometry does (docs/contact.md),
    so the two runs' lateral positions, 10 µm apart there, give wheel loads up to 2 % of the peak apart
    in one record sample (wheel 2 at 80.5 m, 57.2 / 59.1 kN)."""
    mirrored = simulate(load_scenario(EXAMPLE), cars=1, speed_kmh=25.0, mirror=True)
    assert mirrored.outcome.status == "completed"
    swap = np.arange(8).reshape(-1, 2)[:, ::-1].ravel()
    for name in ("wheel_vertical_force_P", "wheel_lateral_force_Q"):
        a = yard_run.channels[name]
        b = mirrored.channels[name][swap]
        n = min(a.shape[1], b.shape[1])
        d = np.abs(a[:, :n] - b[:, :n]) / np.abs(a).max()
        assert np.mean(d > 0.01) <= 1e-3 and d.max() < 0.03, (name, np.mean(d > 0.01), d.max())


def test_yard_halving_the_step_keeps_peak_q_over_p(yard_run):
    """Convergence of the full model: each flanging wheel's peak Q/P (above 0.5) on the yard line at
    the default step (2e-4 s at 25 km/h) is within 2 % of the run at a quarter of it (5e-5 s), the
    reference being the finest step. Seed 1: wheel 1 0.9525 / 0.9538 / 0.9548 / 0.9552 at 2e-4 /
    1e-4 / 5e-5 / 2.5e-5 s (43.6 m), wheel 5 0.8469 / 0.8502 / 0.8515 / 0.8521. The wheels off the
    flange (peaks 0.38–0.47, at the curve entries) peak in short tread transients that one record
    sample (2 ms) catches or not: wheel 3 0.3875 / 0.3875 / 0.3825 / 0.3875, not monotone
    (±1.3 %); they are held to 0.02 of Q/P, far below what moves a
    decision (the limit is 0.8)."""
    # the default step: 0.9 × the stability bound, capped at 2e-4 s (the branch tables' points, each loaded by
    # its own approach, make the static contact stiffer than one slot per wheel: 1.92e-4 s)
    bound = yard_run.summary["stability"]["time_step_bound_s"]
    assert yard_run.summary["time_step_s"] == pytest.approx(min(2e-4, 0.9 * bound))
    assert yard_run.summary["time_step_s"] > 1.5e-4
    half = simulate(load_scenario(EXAMPLE), cars=1, speed_kmh=25.0, time_step_s=5e-5)
    a = np.array([w["max_q_over_p"] for w in yard_run.summary["wheels"]])
    b = np.array([w["max_q_over_p"] for w in half.summary["wheels"]])
    # the check is about flanging wheels: the leading outer wheels carry Q/P above 0.5 in the R 65 m
    # curves (the model's peak is about 0.65 with the gauge held within its FRA tolerance, below the
    # 0.8 Zhou2023 §4.1 reports: that gap is the open contact question, not asserted here)
    assert a.max() > 0.5
    flanging = b > 0.5
    assert flanging.sum() >= 2
    assert np.max(np.abs(a - b)[flanging] / b[flanging]) < 0.02, (a, b)
    assert np.max(np.abs(a - b)[~flanging]) < 0.02, (a, b)
