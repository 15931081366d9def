"""Implicit treatment of the creep damping (kernel.creep_filter): its Jacobian, stability and accuracy.

At low speed Kalker's creep forces damp the wheelset rates by f/v (Zhou2023 eq. 28: creepage =
relative velocity / v), which bounds Zhai's explicit step (Zhai 1996) to ≈ m v / f. The
kernel divides the wheelset blocks' accelerations by I + κΔt M⁻¹C with C the tangent creep
damping matrix; these tests check C against a numerical Jacobian, the step it allows and that the
assessed run agrees with the explicit method at its own (small) step.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from backend.physics.assessment import assess_run
from backend.physics.assessment.adapters import channels_from_engine
from backend.physics.contact.saturation import she_factor, she_slope
from backend.physics.scenario import load_scenario
from backend.physics.solver import engine as E
from backend.physics.solver import layout as L
from backend.physics.solver import simulation as S
from backend.physics.solver.simulation import simulate
from backend.physics.vehicle import parameter_set
from backend.physics.vehicle.consist import build_train

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "zhou2023-yard.toml"


@pytest.fixture(scope="module")
def yard_model():
    sc = load_scenario(EXAMPLE)
    p = parameter_set("Zhou2023")
    model = build_train(p, 1, friction=(0.3, 0.3))
    contact, index = S._contact(sc, model.ws.shape[0], None, None, p)
    model = build_train(p, 1, friction=(0.3, 0.3), table_index=index)
    samples, _ = S._line(sc, model.lead_wheelset_offset() - model.tail_wheelset_offset(), False, "none", None, 0,
                         0.0)
    return model, contact, samples


def test_she_slope_is_the_derivative_of_the_saturated_force():
    """SHE law (Zhou2023 eqs. 30–32): F_R' = μN(β − β²/3 + β³/27), β < 3. she_slope gives
    (dε/dβ)/(F_R μN), so d(ε F_lin)/dF_lin along F_lin = ε + she_slope·F_R²; central difference,
    relative tolerance 1e-6, below and beyond full sliding (β = 3)."""
    mu, n = 0.3, 60e3
    for fr in (2e3, 9e3, 30e3, 80e3):
        fx, fy = 0.6 * fr, 0.8 * fr
        h = fr * 1e-6
        num = ((1 + h / fr) * she_factor(fx * (1 + h / fr), fy * (1 + h / fr), mu, n) * fr
               - (1 - h / fr) * she_factor(fx * (1 - h / fr), fy * (1 - h / fr), mu, n) * fr) / (2 * h)
        ana = she_factor(fx, fy, mu, n) + she_slope(fx, fy, mu, n) * fr * fr
        assert ana == pytest.approx(num, rel=1e-6, abs=1e-9)
    assert she_slope(0.0, 0.0, mu, n) == 0.0 and she_slope(1e3, 0.0, mu, 0.0) == 0.0


@pytest.mark.parametrize("s_ref,kmh", [(10.0, 5.0), (55.0, 5.0), (55.0, 25.0)])
def test_creep_damping_matrix_matches_the_numerical_jacobian(yard_model, s_ref, kmh):
    """C of the kernel (tangent of the SHE-saturated Kalker forces, quasi-static spin eliminated)
    equals the creep part of −∂q̈/∂q̇ (central differences with creep on minus creep off: the
    suspension dampers and the wheelset's gyroscopic term drop out) over the wheelset's lateral,
    vertical, roll and yaw rates within 1 % of the largest entry — on the straight (10 m) and in the
    R 65 m curve in flange contact (55 m), where saturation makes the tangent far smaller than
    the secant."""
    model, contact, samples = yard_model
    v = kmh / 3.6
    q0 = E.static_state(model, contact, samples, s_ref, v)
    qd = np.zeros_like(q0)
    dofs = E._wheelset_dofs(model, 0)
    _, jv = E.linearise(model, contact, samples, q0, qd, s_ref, v, dofs=dofs)
    no_creep = replace(contact, cp=contact.cp.copy())
    no_creep.cp[L.CP_CREEP] = 0.0
    _, jv0 = E.linearise(model, no_creep, samples, q0, qd, s_ref, v, dofs=dofs)
    mc = E.creep_damping_matrix(model, contact, samples, q0, qd, s_ref, v, dofs, 0)
    keep = [1, 2, 3, 5]  # y, z, roll, yaw (pitch is quasi-static)
    num, ana = -(jv - jv0)[np.ix_(keep, keep)], mc[np.ix_(keep, keep)]
    assert np.abs(num).max() > 100.0  # the creep damping dominates these rates [1/s]
    assert np.abs(num - ana).max() <= 0.01 * np.abs(num).max()


def test_implicit_creep_lifts_the_low_speed_step_bound(yard_model):
    """Explicit: the bound shrinks with speed (creep damping ∝ 1/v): at 5 km/h < 6e-5 s. Implicit:
    the contact (Hertz) bound, the same at 5 and 25 km/h and above 3e-4 s (Zhai's stability test
    on the one-step map of the filtered linearised system)."""
    model, contact, samples = yard_model
    bounds = {}
    for kmh in (5.0, 25.0):
        v = kmh / 3.6
        q0 = E.static_state(model, contact, samples, 10.0, v)
        for mode in ("explicit", "implicit"):
            bounds[mode, kmh] = E.time_step_bound(model, contact, samples, 10.0, v, q0=q0,
                                                  creep_damping=mode)["time_step_bound_s"]
    assert bounds["explicit", 5.0] < 6e-5
    assert bounds["explicit", 25.0] > 3.5 * bounds["explicit", 5.0]
    assert bounds["implicit", 5.0] > 3e-4
    assert bounds["implicit", 5.0] == pytest.approx(bounds["implicit", 25.0], rel=0.05)


def test_implicit_run_agrees_with_the_explicit_run_at_5_kmh():
    """Zhou2023 yard line (documented default S-curve, R 65 m), 1 car, 5 km/h, seed 0: the implicit run
    (Δt = 3e-4 s, 7 × fewer steps) and the explicit run at its own bound (≈ 4.3e-5 s) give the
    assessment criteria within 3 % (max Q/P, max ΔP/P̄, max H, Sperling W) and, in the circular
    curves where the leading outer wheel is in flange contact, the same 20 Hz mean lateral force
    within 0.5 kN."""
    sc = load_scenario(EXAMPLE)
    runs = {}
    for mode in ("implicit", "explicit"):
        s2 = sc.model_copy(update={"solver": sc.solver.model_copy(update={"creep_damping": mode})})
        res = simulate(s2, cars=1, speed_kmh=5.0, seed=0)
        assert res.outcome.status == "completed"
        assert res.summary["stability"]["creep_damping"] == mode
        runs[mode] = (res, assess_run(channels_from_engine(res), "zhou2023").summary)
    (ri, ai), (re_, ae) = runs["implicit"], runs["explicit"]
    # the implicit cap 3e-4 s, or 0.9 × the run's bound below it (2.74e-4 s with the branch tables)
    assert ri.summary["time_step_s"] == pytest.approx(min(3e-4, 0.9 * ri.summary["stability"]["time_step_bound_s"]))
    assert ri.summary["time_step_s"] > 5 * re_.summary["time_step_s"]
    assert re_.summary["time_step_s"] < 5e-5
    for key in ("max_q_over_p", "max_unloading", "max_axle_lateral_force", "sperling_lateral", "sperling_vertical"):
        assert ai[key] == pytest.approx(ae[key], rel=0.03), key
    for res_ in (ri, re_):
        ch = res_.channels
        s = ch["wheelset_chainage"][0]
        res_.curve_q = [float(np.mean(ch["wheel_lateral_force_Q"][0][(s > 40) & (s < 65)])),
                        float(np.mean(ch["wheel_lateral_force_Q"][1][(s > 90) & (s < 115)]))]
    assert ri.curve_q[0] > 25e3 and ri.curve_q[1] > 25e3  # flange contact of the outer wheel
    assert np.allclose(ri.curve_q, re_.curve_q, atol=500.0)


def test_auto_mode_is_explicit_where_the_explicit_step_suffices():
    """``creep_damping = "auto"`` (the default): explicit at 25 km/h (its bound allows ≈ 2e-4 s),
    implicit at 5 km/h — recorded in the run summary's stability block."""
    sc = load_scenario(EXAMPLE)
    modes = {}
    for kmh in (5.0, 25.0):
        res = simulate(sc, cars=1, speed_kmh=kmh, seed=0, max_simulated_time_s=0.05)
        modes[kmh] = res.summary["stability"]["creep_damping"]
    assert modes == {5.0: "implicit", 25.0: "explicit"}


def test_auto_mode_stays_explicit_where_the_implicit_step_is_no_longer():
    """On the flexible track without the rails' rates in the creepages the rails' contact modes bound
    the step with either creep treatment (7.9e-5 s on the yard at 25 km/h), so "auto" keeps the
    explicit one, which costs ≈ 13 % less per flexible step: the implicit filter is taken only where
    its own bound lengthens the step by ``IMPLICIT_MIN_GAIN`` (the lumped track at 5 km/h: 3e-4 s
    against 1.4e-4 s). With the rails' rates in (the flexible track's default) the explicit step is
    bounded by their creep damping (2e-6 s at 25 km/h), so "auto" takes the implicit treatment, which
    takes the contact stiffness implicitly too: stable up to the rails' own modes' bound (2.64e-4 s
    on the yard), it steps at its validated cap ``FLEXIBLE_IMPLICIT_MAX_STEP`` (1.4e-4 s), more than
    ``IMPLICIT_MIN_GAIN`` times the explicit step without the rates."""
    from backend.physics.solver import simulation as S

    sc = load_scenario(EXAMPLE)
    flexible = sc.model_copy(update={"track": sc.track.model_copy(update={"model": "flexible"}),
                                     "solver": sc.solver.model_copy(update={"rail_velocity_in_creepage": False})})
    res = simulate(flexible, cars=1, speed_kmh=25.0, seed=0, max_simulated_time_s=0.01)
    stab = res.summary["stability"]
    assert stab["creep_damping"] == "explicit"
    assert res.summary["time_step_s"] == pytest.approx(0.9 * stab["time_step_bound_s"])
    assert res.summary["time_step_s"] * S.IMPLICIT_MIN_GAIN < S.DEFAULT_MAX_STEP  # short of the lumped cap
    rates = flexible.model_copy(update={"solver": sc.solver})
    with_rates = simulate(rates, cars=1, speed_kmh=25.0, seed=0, max_simulated_time_s=0.01)
    assert with_rates.summary["stability"]["creep_damping"] == "implicit"
    assert with_rates.summary["time_step_s"] == pytest.approx(
        min(S.FLEXIBLE_IMPLICIT_MAX_STEP, 0.9 * with_rates.summary["stability"]["time_step_bound_s"]), rel=1e-9)
    assert with_rates.summary["time_step_s"] > S.IMPLICIT_MIN_GAIN * res.summary["time_step_s"]
    lumped = simulate(sc, cars=1, speed_kmh=5.0, seed=0, max_simulated_time_s=0.01)
    assert lumped.summary["stability"]["creep_damping"] == "implicit"
    assert lumped.summary["time_step_s"] == pytest.approx(S.IMPLICIT_MAX_STEP)
    # a caller's cap on the step caps the step, it does not choose the treatment
    capped = simulate(sc, cars=1, speed_kmh=25.0, seed=0, max_simulated_time_s=0.01, max_time_step_s=1e-4)
    assert capped.summary["stability"]["creep_damping"] == "explicit"
    assert capped.summary["time_step_s"] == pytest.approx(1e-4)

