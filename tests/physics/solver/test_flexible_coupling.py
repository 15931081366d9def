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


@pytest.mark.parametrize("rates", [False, None])
def test_the_rail_contact_bound_is_linearised_once_per_treatment(monkeypatch, rates):
    """With ``creep_damping = "auto"`` the step bound is taken for explicit and then, at low speed,
    for implicit creep damping. Without the rails' rates in the creepages the flexible rails' contact
    bound is the same for both and is linearised once. With them (the default) the implicit step takes
    the contact stiffness into its filter, so its bound is its own: once for each treatment."""
    from backend.physics.solver import engine

    calls = []
    real = engine._flexible_contact_bound

    def counted(*args, **kwargs):
        calls.append(args[6] if len(args) > 6 else kwargs.get("beta", 0.0))
        return real(*args, **kwargs)

    monkeypatch.setattr(engine, "_flexible_contact_bound", counted)
    sc = _yard()
    sc = sc.model_copy(update={"solver": sc.solver.model_copy(update={"rail_velocity_in_creepage": rates})})
    res = simulate(sc, cars=1, speed_kmh=5.0, irregularity="none", track="flexible", max_simulated_time_s=0.01)
    assert res.summary["outcome"]["status"] == "completed"
    assert res.summary["stability"]["creep_damping"] == "implicit"
    assert calls == ([0.0] if rates is False else [0.0, engine.RAIL_CONTACT_BETA])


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


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT") == "1", reason="two whole-line runs")
def test_the_flexible_cap_follows_the_small_step_on_the_conformal_worn_pair():
    """The flexible track's implicit step at its cap (solver.validity.FLEXIBLE_IMPLICIT_MAX_STEP, 1.4e-4 s)
    against 7.07e-5 s on the conformal pair that limits it: the measured worn wheel car7422 on the
    measured worn rail site_b_hr (both rails; the sweeps' worn-worn profiles,
    backend/physics/assessment/data), 1 car, 25 km/h, FRA 5 seed 1. The max Q/P agrees within 1 %
    and lies at the same curving peak (measured 0.6528 and 0.6505, both at 87.0 m). At 2.1e-4 s the
    same run gives 0.904 at 44.8 m and at 2.38e-4 s (0.9 × the stability bound) 0.993 at 44.4 m: a
    conformal flange contact stiffens faster within a step than the filter's margin (docs/track.md)."""
    from backend.physics.solver.simulation import FLEXIBLE_IMPLICIT_MAX_STEP

    data = Path(__file__).resolve().parents[3] / "backend" / "physics" / "assessment" / "data"
    worn = _yard().profiles.model_copy(update={"wheel": str(data / "worn_car7422.whl"),
                                               "rail_left": str(data / "site_b_hr.prr"),
                                               "rail_right": str(data / "site_b_hr.prr")})
    out = {}
    for dt in (None, 7.07e-5):
        sc = _yard(profiles=worn, solver=_yard().solver.model_copy(update={"time_step_s": dt}))
        r = simulate(sc, cars=1, speed_kmh=25.0, seed=1, track="flexible")
        assert r.summary["outcome"]["status"] == "completed"
        p = np.asarray(r.channels["wheel_vertical_force_P"])
        q = np.asarray(r.channels["wheel_lateral_force_Q"])
        qp = np.where(p > 1.0, q / np.maximum(p, 1.0), 0.0)
        iw, it = np.unravel_index(int(np.argmax(qp)), qp.shape)
        out[dt] = (float(qp.max()), float(np.asarray(r.channels["wheelset_chainage"])[iw // 2, it]),
                   r.summary["time_step_s"])
    assert out[None][2] == pytest.approx(FLEXIBLE_IMPLICIT_MAX_STEP)
    assert out[None][0] == pytest.approx(out[7.07e-5][0], rel=0.01), out
    assert abs(out[None][1] - out[7.07e-5][1]) < 1.0, out


def _filtered_step_radius(model, contact, line, q, s_ref, v, dofs, jq, jv, dt, implicit_stiffness):
    """Spectral radius of Zhai's one-step map of the linearised subsystem ``dofs`` with the
    accelerations passed through the kernel's ``flexible_creep_filter`` at step dt (its matrix over
    ``dofs``, column by column): creep damping implicit (κ 1 and RAIL_CREEP_KAPPA), and with
    ``implicit_stiffness`` the contact stiffness (β Δt²) and the modes' damping too."""
    from backend.physics.solver import engine, kernel
    from backend.physics.solver.kernel.checked import Workspace
    from backend.physics.solver.kernel.common import RAIL_CONTACT_BETA, RAIL_CREEP_KAPPA
    from backend.physics.solver.kernel.track import flexible_creep_filter, flexible_creep_work
    from backend.physics.solver.zhai import zhai_step_matrix

    w = Workspace.for_model(model, contact)
    acc = np.zeros(model.n_dof)
    kernel.rhs(q, np.zeros_like(q), float(s_ref), float(v), 0.0, *engine._args(model, contact, line), w.trk_work,
               w.frames, acc, False, w.rec_wheel, w.rec_pts, w.rec_lim, w.rec_cpl, w.status, w.work, w.cbuf, w.tp_all,
               w.cdamp, w.cwork)
    cidx, cmass = engine.creep_dof_map(model)
    trk, tab = model.track.trk, model.track.tab
    fw = flexible_creep_work(model.ws, trk)
    bdt2 = RAIL_CONTACT_BETA * dt * dt if implicit_stiffness else 0.0
    winv = 1.0 / (1.0 + dt * model.track.modal[1]) if implicit_stiffness else np.ones(model.track.modes)
    f = np.zeros((len(dofs), len(dofs)))
    for j, d in enumerate(dofs):
        a = np.zeros(model.n_dof)
        a[d] = 1.0
        flexible_creep_filter(a, w.cdamp, w.cbuf, cidx, cmass, dt, RAIL_CREEP_KAPPA * dt, bdt2, winv, model.ws, trk,
                              tab, w.trk_work, fw)
        f[:, j] = a[dofs]
    return float(np.max(np.abs(np.linalg.eigvals(zhai_step_matrix(f @ jq, f @ jv, dt)))))


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT") == "1", reason="linearises a 384-DOF model")
def test_the_implicit_step_bound_is_where_the_filtered_step_map_turns_unstable(monkeypatch):
    """The implicit step's bound (engine._flexible_contact_bound with β > 0) against the one-step map
    of the linearised car's four wheelsets on their window's 2 × 189 modes at 5 km/h (the creep damping
    the largest), the accelerations passed through the kernel's filter (Zhai 1996; Rosenbrock–Euler
    for the creep and modal damping, Newmark's β Δt² on the contact stiffness: docs/track.md). With
    the contact stiffness and the modal damping implicit the map is stable (spectral radius
    ≤ 1 + 1e-6) at 0.9 × the bound (2.38e-4 s; the default step is capped lower, at 1.4e-4 s, for
    fidelity), and unstable 10 % above the rails' top mode's 2/ω; with the creep damping alone implicit it is unstable at
    that step (measured 2.52). All four wheelsets move: the filter eliminates each wheelset's DOFs,
    so a subsystem that held the trailing wheelsets would see their creep damping on the rails as
    grounded and unfiltered (spectral radius 3.1 at this step)."""
    model, contact, line, q0, s_ref, v, engine = _flexible_setup(monkeypatch, 5.0)
    bound, _omega = engine._flexible_contact_bound(model, contact, line, q0, s_ref, v, engine.RAIL_CONTACT_BETA)
    top = 2.0 / math.sqrt(float(model.track.modal[0].max()))
    assert bound == pytest.approx(top, rel=0.02)
    off = model.track.offset
    dofs = np.concatenate([np.concatenate([engine._wheelset_dofs(model, k) for k in range(4)]),
                           np.arange(off, off + 2 * model.track.modes)])
    jq, jv = engine.linearise(model, contact, line, q0, np.zeros_like(q0), s_ref, v, dofs=dofs)
    args = (model, contact, line, q0, s_ref, v, dofs, jq, jv)
    assert _filtered_step_radius(*args, 0.9 * bound, True) <= 1.0 + 1e-6
    assert _filtered_step_radius(*args, 1.1 * top, True) > 1.01
    assert _filtered_step_radius(*args, 0.9 * bound, False) > 1.2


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
    """The flexible track with the rails' rates in the creepages at its default step (the cap,
    1.4e-4 s: the implicit treatment of the creep damping, the contact stiffness and the modal
    damping, kernel.flexible_creep_filter) against the explicit step at 0.9 × the rails'
    creep-damping bound (1.2e-6 s): 1 car, the yard example's FRA 5 seed 1, 15 km/h, chainage 0–12 m.
    Near 10 m the right wheel of axle 2 slides laterally on its rail head. After the first 0.2 s (the
    settling), every wheel's Q and P averaged over 20 ms stay within 3 kN of the explicit run's
    (measured: 0.61 kN; 1.33 kN at 2.38e-4 s), and fewer than 0.5 % of the samples differ by more than
    5 kN (single samples where the head's lateral rate is disturbed: the implicit step relaxes it over
    several steps, the explicit one within microseconds; 3.6–7.1 kN at 7.07e-5 s, depending on the
    step's phase). With the saturated creep law's tangent in the filter instead of its secant the
    head's slip is not damped: 38.9 kN over 20 ms (docs/track.md)."""
    runs = {}
    for mode in ("auto", "explicit"):
        sc = _yard(solver=_yard().solver.model_copy(update={"creep_damping": mode}),
                   line=_yard().line.model_copy(update={"end_chainage_m": 12.0}))
        runs[mode] = simulate(sc, cars=1, speed_kmh=15.0, track="flexible")
    implicit, explicit = runs["auto"], runs["explicit"]
    assert implicit.summary["stability"]["creep_damping"] == "implicit"
    assert implicit.summary["time_step_s"] > 100 * explicit.summary["time_step_s"]
    ti = np.asarray(implicit.channels["time"])
    te = np.asarray(explicit.channels["time"])
    late = ti > 0.2
    n = max(1, int(round(0.02 / (ti[1] - ti[0]))))
    for name in ("wheel_lateral_force_Q", "wheel_vertical_force_P"):
        a = np.asarray(implicit.channels[name])
        b = np.asarray(explicit.channels[name])
        for iw in range(a.shape[0]):
            d = (a[iw] - np.interp(ti, te, b[iw]))[late]
            mean = np.convolve(d, np.ones(n) / n, mode="valid")
            assert np.abs(mean).max() < 3e3, (name, iw, np.abs(mean).max())
            assert (np.abs(d) > 5e3).mean() < 5e-3, (name, iw, (np.abs(d) > 5e3).mean())


def test_a_flexible_step_above_the_cap_carries_a_warning():
    """A scenario may ask the flexible track's implicit step for any step up to its stability bound
    (2.64e-4 s on the yard), but above ``FLEXIBLE_IMPLICIT_MAX_STEP`` (1.4e-4 s) the step was not
    faithful on the conformal worn pair (docs/track.md): the run's ``track_warnings`` say so, and a
    sweep of that scenario is not resolved (``model_limitations``). At the cap, and unset, nothing."""
    from backend.physics.assessment.sweep import model_limitations
    from backend.physics.solver.validity import FLEXIBLE_IMPLICIT_MAX_STEP

    def flexible(dt):
        sc = _yard(solver=_yard().solver.model_copy(update={"time_step_s": dt}))
        return sc.model_copy(update={"track": sc.track.model_copy(update={"model": "flexible"})})

    above = simulate(flexible(2.0e-4), cars=1, speed_kmh=V_KMH, irregularity="none", max_simulated_time_s=0.02)
    assert above.summary["outcome"]["status"] == "completed"
    assert len(above.summary["track_warnings"]) == 1
    assert "0.0002 s" in above.summary["track_warnings"][0] and "solver.time_step_s" in above.summary["track_warnings"][0]
    assert model_limitations(flexible(2.0e-4)) == above.summary["track_warnings"]
    at_cap = simulate(flexible(FLEXIBLE_IMPLICIT_MAX_STEP), cars=1, speed_kmh=V_KMH, irregularity="none",
                      max_simulated_time_s=0.02)
    assert at_cap.summary["track_warnings"] == [] and model_limitations(flexible(None)) == []
    # the explicit treatment at a step above the cap is the explicit bound's business, not this warning's
    assert model_limitations(flexible(2.0e-4).model_copy(update={"solver": flexible(2.0e-4).solver.model_copy(
        update={"creep_damping": "explicit"})})) == []
