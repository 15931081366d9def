"""The flexible track coupled to the vehicle solver (backend.physics.track.flexible.coupling).

One car of the Zhou2023 yard example on the line's straight lead-in without irregularity, and on
its R 65 m curve: the wheels stand on the rail's static deflection, the per-car window moves on
without disturbing the wheel loads, the rails roll and spread under the curving forces, and a
closing air gap ends the run with its motor named.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import numpy as np
import pytest

from backend.physics.scenario import ScenarioError, load_scenario, scenario_from_dict
from backend.physics.solver.simulation import simulate
from backend.physics.track.flexible import flexible_default, winkler_deflection
from backend.physics.track.flexible.coupling import SHIFT_SPANS

YARD = Path(__file__).resolve().parents[3] / "examples" / "zhou2023-yard.toml"
V_KMH = 25.0


def _yard(**changes):
    sc = load_scenario(YARD)
    return sc.model_copy(update=changes)


@pytest.fixture(scope="module")
def straight_run():
    """1 car, 25 km/h, no irregularity, 1.6 s on the straight lead-in (11 m: 4 window moves)."""
    return simulate(_yard(), cars=1, speed_kmh=V_KMH, irregularity="none", track="flexible",
                    max_simulated_time_s=1.6)


def test_straight_lead_in_is_straight():
    """Precondition of the straight-track checks: the yard line's first section is a straight of
    30 m, longer than the 11 m the leading wheelset runs in 1.6 s at 25 km/h."""
    from backend.physics.solver.simulation import scenario_line

    first = scenario_line(_yard()).sections[0]
    assert first.type == "straight" and first.end_chainage >= 30.0 > 1.6 * V_KMH / 3.6


def test_wheels_stand_on_the_rails_static_deflection(straight_run):
    """Each wheel's rail deflects under its own load as the beam on an elastic foundation does
    (Zimmermann / Winkler, w0 = P β / (2k), k = k_f / a; Hetényi 1946) within 10 % (discrete
    fasteners +4 %, modes above the cut-off −1.2 %, the bogie's other wheel 2.2 m away −2 %)."""
    ch = straight_run.channels
    assert straight_run.summary["outcome"]["status"] == "completed"
    assert straight_run.summary["track_model"] == "flexible"
    t = ch["time"]
    late = t > t[0] + 0.3
    p = flexible_default()
    for iw in range(ch["rail_vertical_displacement"].shape[0]):
        load = ch["wheel_vertical_force_P"][iw, late].mean()
        w0 = winkler_deflection(load, p.rail.bending_stiffness_vertical, p.fastener.vertical_stiffness,
                                p.fastener.spacing)
        assert ch["rail_vertical_displacement"][iw, late].mean() == pytest.approx(w0, rel=0.10)


def test_window_moves_on_without_disturbing_the_wheel_loads(straight_run):
    """The run passes 4 window moves (SHIFT_SPANS spans each); the wheel loads stay within 1.5 % of
    their mean (fastener passing alone: 0.3 % peak to peak, docs/track.md) and the rail deflection
    under each wheel within 3 % of its mean: a move that lost or added rail field would show."""
    ch = straight_run.channels
    travelled = ch["reference_chainage"][-1] - ch["reference_chainage"][0]
    assert travelled > 4 * SHIFT_SPANS * flexible_default().fastener.spacing
    late = ch["time"] > ch["time"][0] + 0.3
    P = ch["wheel_vertical_force_P"][:, late]
    assert np.abs(P - P.mean(axis=1, keepdims=True)).max() < 0.015 * P.mean()
    z = ch["rail_vertical_displacement"][:, late]
    assert np.abs(z - z.mean(axis=1, keepdims=True)).max() < 0.03 * z.mean()


@pytest.fixture(scope="module")
def curve_runs():
    """1 car, 25 km/h, no irregularity, through the first R 65 m curve (lumped and flexible)."""
    sc = _yard(line=_yard().line.model_copy(update={"start_chainage_m": 30.0, "end_chainage_m": 75.0}))
    return {t: simulate(sc, cars=1, speed_kmh=V_KMH, irregularity="none", track=t) for t in ("lumped", "flexible")}


def test_rails_roll_and_spread_in_the_curve(curve_runs):
    """Curving forces on the flexible rails: the rail head moves by its lateral bending, 0.32 mm per
    10 kN, plus its roll, h × 3.6 mrad per kN m (docs/track.md static checks), i.e. about 4 times the
    lumped rail's 0.25 mm per 10 kN (40 MN/m): the flexible gauge spreads more than twice as much,
    and the rails roll (the lumped rail cannot)."""
    lum, flex = curve_runs["lumped"].summary, curve_runs["flexible"].summary
    assert lum["outcome"]["status"] == flex["outcome"]["status"] == "completed"
    assert lum["max_rail_roll_mrad"] == 0.0
    assert flex["max_rail_roll_mrad"] > 1.0
    assert flex["max_gauge_spreading_mm"] > 2.0 * lum["max_gauge_spreading_mm"] > 0.0
    # the curving forces themselves change little: the same wheels on the same curve
    h = {k: max(a["max_axle_lateral_force_kN"] for a in r.summary["axles"]) for k, r in curve_runs.items()}
    assert h["flexible"] == pytest.approx(h["lumped"], rel=0.25)


def test_air_gap_closed_stops_the_run_naming_the_motor():
    """A motor hung so low (0.05 mm nominal gap, less than the axles' Hertz settlement) that the air
    gap closes: the run stops with outcome air_gap_closed, the time, chainage, car and motor, as a
    derailment does."""
    sc = _yard(vehicle=_yard().vehicle.model_copy(update={"overrides": {"lim": {"nominal_gap": 0.00005}}}))
    res = simulate(sc, cars=1, speed_kmh=V_KMH, track="flexible", max_simulated_time_s=3.0)
    out = res.summary["outcome"]
    assert out["status"] == "air_gap_closed"
    assert out["motor"]["car"] == 1 and out["motor"]["motor"] in (1, 2)
    assert out["time_s"] < 3.0
    assert "car 1 motor" in out["message"] and "reference chainage" in out["message"]


def test_scenario_refuses_flexible_with_a_rigid_rail():
    data = {"line": {"name": "zhou2023-yard"}, "speed": {"constant_kmh": 10.0},
            "solver": {"rail": "rigid"}, "track": {"model": "flexible"}}
    with pytest.raises(ScenarioError, match="track.model 'flexible' and solver.rail 'rigid'"):
        scenario_from_dict(data)
    with pytest.raises(ScenarioError, match="track.rail_section: .*unknown rail section 'UIC54'"):
        scenario_from_dict({**data, "solver": {}, "track": {"model": "flexible", "rail_section": "UIC54"}})


def test_flexible_runs_without_the_rails_velocities_carry_a_warning():
    """A flexible-track run without the rails' velocities in the creepages says so in its summary
    (``track_warnings``: at 5–20 km/h the yard's wheel loads chatter without them, docs/track.md);
    with them (the flexible track's default when the scenario leaves them unset), and on the lumped
    track (where unset means without), there is no warning."""
    off = _yard(solver=_yard().solver.model_copy(update={"rail_velocity_in_creepage": False}))
    without = simulate(off, cars=1, speed_kmh=V_KMH, irregularity="none", track="flexible",
                       max_simulated_time_s=0.02)
    assert without.summary["rail_velocity_in_creepage"] is False
    assert len(without.summary["track_warnings"]) == 1
    assert "solver.rail_velocity_in_creepage = true" in without.summary["track_warnings"][0]
    assert _yard().solver.rail_velocity_in_creepage is None
    with_rates = simulate(_yard(), cars=1, speed_kmh=V_KMH, irregularity="none", track="flexible",
                          max_simulated_time_s=0.02)
    assert with_rates.summary["rail_velocity_in_creepage"] is True
    assert with_rates.summary["outcome"]["status"] == "completed"
    # the implicit creep treatment takes the rails' rates at the flexible track's own step
    assert with_rates.summary["time_step_s"] > 5e-5 and with_rates.summary["track_warnings"] == []
    lumped = simulate(_yard(), cars=1, speed_kmh=V_KMH, irregularity="none", max_simulated_time_s=0.02)
    assert lumped.summary["track_warnings"] == [] and lumped.summary["rail_velocity_in_creepage"] is False


def test_cli_simulate_track_flag(tmp_path, capsys):
    """``railwear simulate … --track flexible --json``: the summary names the track model and
    gives max_rail_roll_mrad, max_gauge_spreading_mm and min_air_gap_mm (the CLI contract)."""
    from backend.cli import main

    rc = main(["simulate", str(YARD), "--out", str(tmp_path), "--cars", "1", "--speed-kmh", "25",
               "--irregularity", "none", "--max-time-s", "0.3", "--track", "flexible", "--json"])
    assert rc == 0
    s = json.loads(capsys.readouterr().out)
    assert s["track_model"] == "flexible"
    for key in ("max_rail_roll_mrad", "max_gauge_spreading_mm", "min_air_gap_mm"):
        assert math.isfinite(s[key])
    # the standing train's air gap is the nominal one less the wear allowance: the rails' static
    # deflection under the axles is part of the standing state, not a closing of the gap
    assert s["min_air_gap_mm"] == pytest.approx(s["lim"]["max_air_gap_mm"], abs=0.2)


def test_the_rail_contact_bound_is_linearised_once(monkeypatch):
    """With ``creep_damping = "auto"`` the step bound is taken for explicit and then, at low speed,
    for implicit creep damping; the flexible rails' contact bound (the same for both) is linearised once."""
    from backend.physics.solver import engine

    calls = []
    real = engine._flexible_contact_bound

    def counted(*args, **kwargs):
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(engine, "_flexible_contact_bound", counted)
    res = simulate(_yard(), cars=1, speed_kmh=5.0, irregularity="none", track="flexible", max_simulated_time_s=0.01)
    assert res.summary["outcome"]["status"] == "completed"
    assert res.summary["stability"]["creep_damping"] == "implicit"
    assert len(calls) == 1


def _flexible_setup(monkeypatch, speed_kmh: float, **solver):
    """(model, contact, line, q0, s_ref, v) of a 1-car yard run on the flexible track, captured
    where the engine takes its step bound (the run itself is not made)."""
    from backend.physics.solver import engine, simulation

    seen = {}

    def capture(model, contact, line, s_ref, v, q0=None, **kwargs):
        seen.update(model=model, contact=contact, line=line, q0=q0, s_ref=s_ref, v=v)
        raise _Captured

    monkeypatch.setattr(simulation, "time_step_bound", capture)
    sc = _yard(solver=_yard().solver.model_copy(update=solver))
    with pytest.raises(_Captured):
        simulate(sc, cars=1, speed_kmh=speed_kmh, track="flexible", max_simulated_time_s=0.01)
    return tuple(seen[k] for k in ("model", "contact", "line", "q0", "s_ref", "v")) + (engine,)


class _Captured(Exception):
    pass


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT") == "1", reason="linearises a 384-DOF model")
def test_rail_creep_bound_is_where_the_linearised_step_map_turns_unstable(monkeypatch):
    """With the rails' velocities in the creepages, the creep damping c = f22/v acts on the rail
    head's contact point, whose effective mass on the window's mass-normalised modes is
    1/Σφ² ≈ 5 kg (the roll modes: ρI₀/h² ≈ 17 kg/m at the head). Zhai's velocity update is the
    two-step Adams–Bashforth rule, stable on ẋ = −λx for λΔt ≤ 1 (Zhai 1996; Hairer & Wanner,
    Solving ODEs II, the AB2 stability interval [−1, 0]). Check against the one-step map of the
    linearised wheelset on its window's 2 × 189 modes at 10 km/h: spectral radius ≤ 1 + 1e-6 at
    0.8 / λ, above 1.2 at 2 / λ."""
    from backend.physics.solver.zhai import zhai_step_matrix

    model, contact, line, q0, s_ref, v, engine = _flexible_setup(monkeypatch, 10.0, rail_velocity_in_creepage=True)
    lam = engine.rail_creep_rate(model, contact, line, q0, s_ref, v)
    m_eff = 1.0 / engine.rail_point_mobility(model, s_ref)[0, 0]
    assert 2.0 < m_eff < 10.0
    off = model.track.offset
    dofs = np.concatenate([engine._wheelset_dofs(model, 0), np.arange(off, off + 2 * model.track.modes)])
    jq, jv = engine.linearise(model, contact, line, q0, np.zeros_like(q0), s_ref, v, dofs=dofs)

    def radius(dt):
        return float(np.max(np.abs(np.linalg.eigvals(zhai_step_matrix(jq, jv, dt)))))

    assert radius(0.8 / lam) <= 1.0 + 1e-6
    assert radius(2.0 / lam) > 1.2


def test_rail_velocity_in_the_creepages_sets_the_flexible_step(monkeypatch):
    """``solver.rail_velocity_in_creepage`` is accepted on the flexible track. With the explicit creep
    treatment the step bound then includes the rails' creep damping (``rail_creep_bound_s``), far
    below the contact bound at 10 km/h, and the engine may choose a step below the 1e-5 s a scenario
    may ask for; with the implicit one (kernel.flexible_creep_filter, the wheelsets and the rails'
    modes solved together) the contact on the rails' modes bounds it, as without the rails' rates."""
    from backend.physics.solver import engine

    sc = scenario_from_dict({"line": {"name": "zhou2023-yard"}, "speed": {"constant_kmh": 10.0},
                             "solver": {"rail_velocity_in_creepage": True}, "track": {"model": "flexible"}})
    assert sc.solver.rail_velocity_in_creepage and sc.track.model == "flexible"
    model, contact, line, q0, s_ref, v, _ = _flexible_setup(monkeypatch, 10.0, rail_velocity_in_creepage=True)
    explicit = engine.time_step_bound(model, contact, line, s_ref, v, q0=q0, creep_damping="explicit")
    assert explicit["rail_creep_bound_s"] < 0.1 * explicit["rail_contact_bound_s"]
    assert explicit["time_step_bound_s"] < 1e-5
    implicit = engine.time_step_bound(model, contact, line, s_ref, v, q0=q0, creep_damping="implicit",
                                      rail_contact=(explicit["rail_contact_bound_s"],
                                                    explicit["rail_contact_omega_rad_s"]))
    assert "rail_creep_bound_s" not in implicit
    assert implicit["time_step_bound_s"] > 5e-5
    model, contact, line, q0, s_ref, v, _ = _flexible_setup(monkeypatch, 10.0, rail_velocity_in_creepage=False)
    without = engine.time_step_bound(model, contact, line, s_ref, v, q0=q0, creep_damping="implicit")
    assert "rail_creep_bound_s" not in without
    assert without["time_step_bound_s"] > 5e-5


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT") == "1", reason="2.4 million explicit steps")
def test_the_implicit_rail_rates_follow_the_explicit_step_where_a_rail_head_slides():
    """The flexible track with the rails' rates in the creepages at its own step (7.07e-5 s, the
    implicit creep treatment, kernel.flexible_creep_filter) against the explicit step at 0.9 × the
    rails' creep-damping bound (1.2e-6 s): 1 car, the yard example's FRA 5 seed 1, 15 km/h, chainage
    0–12 m. Near 10 m the right wheel of axle 2 slides laterally on its rail head. Every wheel's Q and
    P after the first 0.2 s (the settling) stay within 5 kN of the explicit run's (measured: 3.6 and
    1.9 kN). With the saturated creep law's tangent in the filter instead of its secant the head's
    slip is not damped and the difference reaches 34 kN in Q (docs/track.md)."""
    runs = {}
    for mode in ("auto", "explicit"):
        sc = _yard(solver=_yard().solver.model_copy(update={"creep_damping": mode}),
                   line=_yard().line.model_copy(update={"end_chainage_m": 12.0}))
        runs[mode] = simulate(sc, cars=1, speed_kmh=15.0, track="flexible")
    implicit, explicit = runs["auto"], runs["explicit"]
    assert implicit.summary["stability"]["creep_damping"] == "implicit"
    assert implicit.summary["time_step_s"] > 50 * explicit.summary["time_step_s"]
    ti = np.asarray(implicit.channels["time"])
    te = np.asarray(explicit.channels["time"])
    late = ti > 0.2
    for name in ("wheel_lateral_force_Q", "wheel_vertical_force_P"):
        a = np.asarray(implicit.channels[name])
        b = np.asarray(explicit.channels[name])
        for iw in range(a.shape[0]):
            worst = np.abs(a[iw] - np.interp(ti, te, b[iw]))[late].max()
            assert worst < 5e3, (name, iw, worst)
