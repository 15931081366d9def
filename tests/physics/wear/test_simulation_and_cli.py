"""Simulation adapter (solver channels → contact series), line-derived mix, ``railwear wear``."""

import json
from pathlib import Path

import numpy as np
import pytest

from backend.cli import main
from backend.physics.wear.linemix import mix_from_config, mix_from_line
from backend.physics.wear.mileage import (
    LoadCase,
    OperatingMix,
    OperatingMixError,
    Route,
    WearState,
    predict_wear,
)
from backend.physics.wear.simulation import (
    SimulationChannelError,
    series_from_channels,
    simulation_load_case_function,
)


def _channels(n_t=50, n_w=2, k=2):
    """Recorded channels shaped like the solver's (wheel, point, time)."""
    t = np.arange(n_t) * 0.01
    shape = (n_w, k, n_t)
    ch = {
        "time": t, "speed": np.full(n_t, 10.0), "wheel_labels": np.array(["1-1-left", "1-1-right"][:n_w]),
        "contact_normal_force": np.zeros(shape), "contact_lateral_wheel": np.full(shape, 0.070),
        "contact_lateral_rail": np.zeros(shape), "semi_axis_a": np.full(shape, 6e-3),
        "semi_axis_b": np.full(shape, 4e-3), "creepage_longitudinal": np.full(shape, 1e-3),
        "creepage_lateral": np.full(shape, 3e-3), "spin": np.full(shape, 0.1),
        "force_longitudinal": np.full(shape, -5e3), "force_lateral": np.full(shape, -12e3),
        "spin_moment": np.zeros(shape), "rolling_radius": np.full(shape, 0.365),
    }
    ch["contact_normal_force"][:, 0, :] = 60e3
    ch["contact_lateral_wheel"][:, 1, :] = np.nan  # inactive second point
    return ch


def test_series_from_solver_channels():
    """Channel mapping: (wheel, point, time) → (time, point); Δs = V Δt; label car-axle-side;
    inactive points (NaN geometry, zero force) drop out; the run-in is skipped."""
    s = series_from_channels(_channels(), skip_start_m=0.25)
    assert [(x.axle, x.side) for x in s] == [(1, "left"), (1, "right")]
    assert s[0].channels["normal_force"].shape == (50, 2)
    assert np.all(s[0].channels["normal_force"][:, 1] == 0)
    assert np.sum(s[0].distance_step) == pytest.approx(50 * 0.1 - 0.2, abs=1e-9)
    bad = _channels()
    del bad["spin"]
    with pytest.raises(SimulationChannelError, match="spin"):
        series_from_channels(bad)


def test_series_carry_orientation_and_the_dynamics_friction():
    """Each series carries its side's contact-frame orientation on the wheel profile (t along
    the track's +y, docs/nomenclature.md: against the canonical wheel's arc length on a left wheel,
    along it on a right one) and, where the run recorded the rails' coefficients and the contact
    angles, μ per point by the dynamics' own tread/flange blend (``friction.zone_friction``): the
    tread coefficient on the tread, the flange coefficient on the flange."""
    from backend.physics.friction import FLANGE_ZONE_END_RAD, FLANGE_ZONE_START_RAD

    ch = _channels()
    assert "friction" not in series_from_channels(ch)[0].channels
    ch["friction"] = np.array([0.15, 0.5])  # flange, per rail (left, right)
    ch["friction_tread"] = np.array([0.4, 0.3])
    ch["contact_angle"] = np.zeros((2, 2, 50))
    ch["contact_angle"][:, 1, :] = FLANGE_ZONE_END_RAD + 0.1
    ch["contact_angle"][:, 0, 25:] = 0.5 * (FLANGE_ZONE_START_RAD + FLANGE_ZONE_END_RAD)
    left, right = series_from_channels(ch)
    assert (left.orientation, right.orientation) == (-1.0, 1.0)
    assert np.all(left.channels["friction"][:25, 0] == 0.4) and np.all(left.channels["friction"][:, 1] == 0.15)
    assert np.all(right.channels["friction"][:25, 0] == 0.3) and np.all(right.channels["friction"][:, 1] == 0.5)
    assert np.allclose(left.channels["friction"][25:, 0], 0.5 * (0.4 + 0.15))  # smoothstep midpoint


class _Result:
    def __init__(self, ch):
        self.channels = ch
        self.summary = {"wall_time_s": 0.0}

        class Outcome:
            status = "completed"

        self.outcome = Outcome()


def test_simulation_driver_passes_state_profiles_and_maps_reverse(s1002, rail60):
    """Each load case is one simulate() call with the state's wheel profiles per wheelset and
    the site's rails; a reverse case runs mirrored and maps axle i → n + 1 − i, side → other.
    The simulated left rail of a reverse run is the site's right rail, so what the simulated
    left wheel (the physical right wheel) wears off lands on the site's right rail."""
    from backend.physics.scenario import scenario_from_dict

    sc = scenario_from_dict({"line": {"name": "zhou2023-yard"}, "speed": {"constant_kmh": 10.0}})
    calls = []

    def fake_simulate(scenario, **kw):
        calls.append(kw)
        ch = _channels(n_w=8)
        ch["wheel_labels"] = np.array([f"1-{a}-{s}" for a in (1, 2, 3, 4) for s in ("left", "right")])
        ch["force_longitudinal"][0, 0, :] = -20e3  # simulated axle 1 left: larger creep force
        return _Result(ch)

    mix = OperatingMix([LoadCase("fwd", "A", 100.0, 10.0), LoadCase("rev", "A", 100.0, 10.0, "reverse")],
                       [Route("r", 1.0, {"fwd": 1, "rev": 1})])
    rail_right = rail60.copy()
    state = WearState({(a, s): s1002 for a in (1, 2, 3, 4) for s in ("left", "right")},
                      {("A", "left"): rail60, ("A", "right"): rail_right})
    f = simulation_load_case_function(sc, mix, simulate_fn=fake_simulate, skip_start_m=0.0)
    out = f(state)
    assert len(calls) == 2 and "mirror" not in calls[0] and calls[1]["mirror"] is True
    assert len(calls[0]["wheel_profiles"]) == 4 and calls[0]["rail_profiles"][0] is rail60
    fwd, rev = out["fwd"], out["rev"]
    v = {k: fwd.wheel_volume_per_m[k] for k in fwd.wheel_volume_per_m}
    assert v[(1, "left")] > v[(1, "right")]
    assert rev.wheel_volume_per_m[(4, "right")] == pytest.approx(v[(1, "left")], rel=1e-12, abs=0)
    # rails: forward sim left = site left; reverse sim left = site right
    assert calls[1]["rail_profiles"][0] is rail_right and calls[1]["rail_profiles"][1] is rail60
    fa, ra = fwd.rail_area_per_passage, rev.rail_area_per_passage
    assert fa["left"] > fa["right"] > 0
    assert ra["right"] == pytest.approx(fa["left"], rel=1e-9, abs=0) and ra["left"] == pytest.approx(fa["right"], rel=1e-9, abs=0)



def test_a_refused_load_case_names_itself(s1002, rail60):
    """When the dynamics refuse a load case's input (here the scenario check of a worn pair), the
    error names the load case, its site, speed and direction (predict_wear then adds the mileage:
    test_mileage.py, test_a_load_case_that_fails_midway_stops_with_the_mileage)."""
    from backend.physics.scenario import ScenarioError, scenario_from_dict
    from backend.physics.wear.simulation import LoadCaseSimulationError

    sc = scenario_from_dict({"line": {"name": "zhou2023-yard"}, "speed": {"constant_kmh": 10.0}})

    def refusing(scenario, **kw):
        raise ScenarioError("profiles: right wheel: the centred wheelset touches at a contact angle of 0.54 rad")

    mix = OperatingMix([LoadCase("R65", "A", 100.0, 10.0, "reverse")], [Route("r", 1.0, {"R65": 1})])
    state = WearState({(x, s): s1002 for x in (1, 2, 3, 4) for s in ("left", "right")},
                      {("A", "left"): rail60, ("A", "right"): rail60})
    f = simulation_load_case_function(sc, mix, simulate_fn=refusing, skip_start_m=0.0)
    with pytest.raises(LoadCaseSimulationError, match=r"load case 'R65' \(site A, 10 km/h, reverse\): profiles: right"):
        f(state)

def test_a_load_case_run_that_stops_ends_out_of_service_with_its_outcome(s1002, rail60):
    """A load-case run that stops before its end (here derailed) gives no wear for the part it
    covered: the driver raises LoadCaseRunStopped naming the case and the outcome, which the
    mileage loop takes as the predicted profiles no longer running that case (out of service,
    measure = the run's outcome status: test_mileage.py)."""
    from backend.physics.scenario import scenario_from_dict
    from backend.physics.wear.simulation import LoadCaseRunStopped

    sc = scenario_from_dict({"line": {"name": "zhou2023-yard"}, "speed": {"constant_kmh": 10.0}})

    class _Stopped:
        status, message, time_s, chainage_m = "derailed", "wheel 1-1-left: Q/P above the climb limit", 1.25, 42.0

    def stopping(scenario, **kw):
        res = _Result(_channels(n_w=8))
        res.outcome = _Stopped()
        return res

    mix = OperatingMix([LoadCase("R65", "A", 100.0, 10.0)], [Route("r", 1.0, {"R65": 1})])
    state = WearState({(x, s): s1002 for x in (1, 2, 3, 4) for s in ("left", "right")},
                      {("A", "left"): rail60, ("A", "right"): rail60})
    f = simulation_load_case_function(sc, mix, simulate_fn=stopping, skip_start_m=0.0)
    with pytest.raises(LoadCaseRunStopped, match=r"load case 'R65' \(site A, 10 km/h, forward\): the run stopped "
                                                  r"derailed at 1\.25 s, chainage 42\.0 m") as info:
        f(state)
    assert info.value.measure == "derailed"


def test_mix_from_shipped_line():
    """The ding2022-line: one load case per curve (with transitions) + one straight case whose
    length is every straight metre; the trip is the whole line."""
    from backend.physics.track import line_by_name

    line = line_by_name("ding2022-line")
    mix = mix_from_line(line, both_directions=True)
    curves = [s for s in line.sections if s.type == "curve"]
    assert len(mix.load_cases) == 2 * (len(curves) + 1)
    straight = next(c for c in mix.load_cases if c.name == "straight")
    total = sum(s.end_chainage - s.start_chainage for s in line.sections if s.type == "straight")
    assert straight.length_m == pytest.approx(total)
    assert straight.end_chainage_m - straight.start_chainage_m <= 220.0 + 1e-9
    per_km = mix.traversals_per_km()
    trip_km = 2 * (line.sections[-1].end_chainage - line.sections[0].start_chainage) / 1000
    assert all(v == pytest.approx(1 / trip_km) for v in per_km.values())


def test_explicit_load_cases_honour_both_directions():
    """``both_directions = true`` with explicit ``[[wear.load_cases]]`` (examples/ding2022-scurve.toml)
    adds each case run in reverse, as often as the forward one, and makes the trip a round trip
    (the S-curve car runs both ways)."""
    from backend.physics.track import line_by_name

    table = {"both_directions": True, "load_cases": [
        {"name": "S", "site": "S", "start_chainage_m": 2730.0, "end_chainage_m": 3430.0, "speed_kmh": 65.0,
         "length_m": 680.0}], "routes": [{"name": "r", "share": 1.0, "length_km": 0.68, "passes": {"S": 1}}]}
    mix = mix_from_config(table, line_by_name("ding2022-line"))
    cases = mix.cases
    assert set(cases) == {"S", "S_rev"}
    assert cases["S"].direction == "forward" and cases["S_rev"].direction == "reverse"
    assert cases["S_rev"].site == "S" and cases["S_rev"].start_chainage_m == 2730.0
    per_km = mix.traversals_per_km()
    assert per_km["S"] == pytest.approx(1 / 1.36) and per_km["S_rev"] == pytest.approx(per_km["S"])
    one_way = mix_from_config({**table, "both_directions": False}, line_by_name("ding2022-line"))
    assert set(one_way.cases) == {"S"} and one_way.traversals_per_km()["S"] == pytest.approx(1 / 0.68)


def test_a_shuttle_passes_each_rail_site_trains_per_day_times_axles_a_day():
    """``trains_per_day`` counts train runs over the line (README: ``trains_per_day`` ×
    ``axles_per_train`` axle passages a day): a shuttle's round trip is two runs, so each rail
    site sees the same passages a day as one way, half of them in each direction."""
    from backend.physics.track import line_by_name

    line = line_by_name("ding2022-line")
    traffic = {"trains_per_day": 150.0, "axles_per_train": 24, "vehicle_km_per_day": 400.0}
    one_way = mix_from_line(line, both_directions=False, **traffic).axle_passages_per_day()
    shuttle = mix_from_line(line, both_directions=True, **traffic).axle_passages_per_day()
    for name, per_day in one_way.items():
        assert per_day == pytest.approx(150 * 24)
        assert shuttle[name] + shuttle[name + "_rev"] == pytest.approx(150 * 24)
        assert shuttle[name] == pytest.approx(shuttle[name + "_rev"])
    explicit = mix_from_config({**traffic, "both_directions": True, "load_cases": [
        {"name": "S", "site": "S", "start_chainage_m": 2730.0, "end_chainage_m": 3430.0, "length_m": 680.0}]}, line)
    passes = explicit.axle_passages_per_day()
    assert passes["S"] + passes["S_rev"] == pytest.approx(150 * 24)


def test_cli_wear_synthetic_writes_miniprof_and_json(tmp_path, capsys):
    """``railwear wear SCENARIO --to-km … --out DIR --json`` (synthetic load cases): the JSON
    contract per report km per wheel, the forecast, and MiniProf files that
    ``railwear profile info`` reads back with the same flange thickness."""
    from pathlib import Path

    scenario = Path(__file__).resolve().parents[3] / "examples" / "ding2022-line.toml"
    rc = main(["wear", str(scenario), "--to-km", "20000", "--report-km", "10000,20000", "--out", str(tmp_path),
               "--json", "--synthetic", "--depth-step-mm", "0", "--step-km", "10000"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert [r["mileage_km"] for r in out["reports"]] == [10000.0, 20000.0]
    w = out["reports"][-1]["wheels"]["axle1_left"]
    for key in ("flange_height_mm", "flange_thickness_mm", "qr_mm", "worn_area_mm2", "max_depth_mm",
                "flange_face_wear_mm"):
        assert isinstance(w[key], float)
    assert set(out["forecast"]["axle1_left"]["limit_reached_km"]) >= {"flange_thickness_mm", "flange_height_mm", "qr_mm"}
    assert out["forecast"]["axle1_left"]["limit_reached_km"]["flange_thickness_mm"] is None
    # the LIM air gap of the axle: in every report and forecast against the default 8 mm
    assert isinstance(w["lim_air_gap_mm"], float) and w["lim_air_gap_mm"] < 10.0
    assert out["limits_mm"]["lim_air_gap_mm"] == 8.0 and out["limits_mm"]["flange_thickness_mm"] == 27.5
    assert "lim_air_gap_mm" in out["forecast"]["axle1_left"]["limit_reached_km"]
    whl = tmp_path / "20000km" / "wheel_axle1_left.whl"
    assert whl.is_file()
    rc = main(["profile", "info", str(whl), "--json"])
    info = json.loads(capsys.readouterr().out)[0]
    assert rc == 0 and info["flange_thickness_mm"] == pytest.approx(w["flange_thickness_mm"], abs=1e-3)


def test_cli_wear_limit_set(tmp_path, capsys):
    """``--limit-set FILE.json``: the forecast against an operator's own limits (here a LIM air gap
    minimum of 9.99 mm, reached within 20 000 km of synthetic wear; no qR limit, so none is
    forecast); a missing or malformed set exits 2 and says why."""
    from pathlib import Path

    scenario = Path(__file__).resolve().parents[3] / "examples" / "ding2022-line.toml"
    ls = tmp_path / "op.json"
    ls.write_text(json.dumps({"name": "op", "limits": {"flange_thickness_mm": {"min": 26.0},
                                                        "lim_air_gap_mm": {"min": 9.99, "max": 12.0}}}))
    base = ["wear", str(scenario), "--to-km", "20000", "--report-km", "20000", "--out", str(tmp_path / "o"), "--json",
            "--synthetic", "--depth-step-mm", "0", "--step-km", "10000"]
    assert main([*base, "--limit-set", str(ls)]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["limits_mm"] == {"flange_thickness_mm": 26.0, "lim_air_gap_mm": 9.99}
    got = out["forecast"]["axle1_left"]["limit_reached_km"]
    assert set(got) == {"flange_thickness_mm", "lim_air_gap_mm"}
    assert got["lim_air_gap_mm"] is not None and 0 < got["lim_air_gap_mm"] <= 20000.0
    assert main([*base, "--limit-set", str(tmp_path / "none.json")]) == 2
    assert "neither a built-in limit set" in capsys.readouterr().err
    ls.write_text('{"name": "op", "limits": {"flange_thickness_mm": {"min": 30, "max": 20}}}')
    assert main([*base, "--limit-set", str(ls)]) == 2
    assert f"--limit-set {ls}" in capsys.readouterr().err


def test_cli_wear_lim_gap_starts_at_the_vehicles_nominal_gap(tmp_path, capsys):
    """The forecast's LIM air gap starts from the scenario's vehicle (``vehicle.overrides.lim.
    nominal_gap``, 10 mm in the shipped sets) and falls by the wheel radius loss."""
    from pathlib import Path

    text = (Path(__file__).resolve().parents[3] / "examples" / "ding2022-line.toml").read_text()
    sc = tmp_path / "gap12.toml"
    sc.write_text(text.replace('parameter_set = "Ding2022"', 'parameter_set = "Ding2022"\noverrides = { lim = { nominal_gap = 0.012 } }'))
    assert main(["wear", str(sc), "--to-km", "10000", "--report-km", "10000", "--out", str(tmp_path / "o"), "--json",
                 "--synthetic", "--depth-step-mm", "0", "--step-km", "10000"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["lim_air_gap_mm"]["1"][0] == pytest.approx(12.0, abs=1e-9)
    w = out["reports"][-1]["wheels"]
    loss = (730.0 - 0.5 * (w["axle1_left"]["diameter_mm"] + w["axle1_right"]["diameter_mm"])) / 2.0
    assert w["axle1_left"]["lim_air_gap_mm"] == pytest.approx(12.0 - loss, abs=1e-6) and loss > 0


def test_cli_wear_measured_start_wheel_diameter(tmp_path, capsys):
    """A scenario whose wheel is a measured MiniProf file starts from the file's diameter
    (DiameterTaperline 719.1924 mm): the LIM gap starts at 10 − (730 − 719.19)/2 = 4.60 mm, below
    its 8 mm minimum at 0 km. A file without a diameter: the gap and the diameter are not
    forecast, and the CLI says so."""
    from pathlib import Path

    root = Path(__file__).resolve().parents[3]
    text = (root / "examples" / "ding2022-line.toml").read_text()
    base = ["--to-km", "10000", "--report-km", "10000", "--json", "--synthetic", "--depth-step-mm", "0",
            "--step-km", "10000"]
    for name in ("left-wheel-v1-pre-dry.whl", "avg_wheel.whl"):
        sc = tmp_path / f"{name}.toml"
        sc.write_text(text.replace('wheel = "LMA"', f'wheel = "{(root / "tests" / "data" / "miniprof" / name).as_posix()}"'))
        assert main(["wear", str(sc), "--out", str(tmp_path / name), *base]) == 0
        out = json.loads(capsys.readouterr().out) if name.startswith("left") else None
        if out is not None:
            assert out["lim_air_gap_mm"]["1"][0] == pytest.approx(10.0 - (730.0 - 719.1924) / 2, abs=1e-6)
            assert out["forecast"]["axle1_left"]["limit_reached_km"]["lim_air_gap_mm"] == 0.0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert "no wheel diameter in the file" in captured.err
    assert out["lim_air_gap_mm"] == {} and "lim_air_gap_mm" not in out["forecast"]["axle1_left"]["limit_reached_km"]


def test_cli_wear_bad_input(tmp_path, capsys):
    assert main(["wear", str(tmp_path / "missing.toml"), "--out", str(tmp_path)]) == 2
    assert "not found" in capsys.readouterr().err
    bad = tmp_path / "bad.toml"
    bad.write_text('[line]\nname = "ding2022-line"\n[speed]\nconstant_kmh = 60.0\n[wear]\n[[wear.load_cases]]\nname = "x"\n')
    assert main(["wear", str(bad), "--out", str(tmp_path)]) == 2
    assert "length_m" in capsys.readouterr().err


def test_predict_with_real_simulation_short(s1002, rail60):
    """One real simulate() load case (Zhou2023 yard S-curve, 65 m radius, 10 km/h, 1 car):
    the loop runs, the outer wheels wear and the volume balance holds within 1 %."""
    from backend.physics.profiles import standard_profile
    from backend.physics.scenario import scenario_from_dict

    sc = scenario_from_dict({"line": {"name": "zhou2023-yard", "start_chainage_m": 25.0, "end_chainage_m": 75.0},
                             "speed": {"constant_kmh": 10.0}, "profiles": {"wheel": "S1002"}})
    mix = OperatingMix([LoadCase("yard", "Y", 50.0, 10.0)], [Route("r", 1.0, {"yard": 1})])
    state = WearState({(a, s): standard_profile("S1002") for a in (1, 2, 3, 4) for s in ("left", "right")},
                      {("Y", "left"): standard_profile("60E1"), ("Y", "right"): standard_profile("60E1")})
    f = simulation_load_case_function(sc, mix, skip_start_m=5.0)
    # 100 km of nothing but the R 65 m curve: ~0.1 mm on the flange, the depth of one controlled step
    p = predict_wear(state, f, mix, to_km=100.0, report_km=(100.0,), step_km=100.0, depth_step=None)
    assert p.load_case_calls == 1
    assert max(p.balance_errors) < 0.01
    assert max(p.wheel_worn_area[k][-1] for k in p.wheel_worn_area) > 0


def test_cli_wear_integrator_heun(tmp_path, capsys):
    """``--integrator heun`` (mileage step with the mean of the wear rates at both ends) runs the same
    contract; with the synthetic load cases the worn area after 20 000 km stays within 10 % of Euler's."""
    from pathlib import Path

    scenario = Path(__file__).resolve().parents[3] / "examples" / "ding2022-line.toml"
    areas = {}
    for integ in ("euler", "heun"):
        rc = main(["wear", str(scenario), "--to-km", "20000", "--report-km", "20000", "--out", str(tmp_path / integ),
                   "--json", "--synthetic", "--depth-step-mm", "0", "--step-km", "10000",
                       "--integrator", integ])
        assert rc == 0
        areas[integ] = json.loads(capsys.readouterr().out)["reports"][-1]["wheels"]["axle1_left"]["worn_area_mm2"]
    assert areas["heun"] > 0 and areas["heun"] == pytest.approx(areas["euler"], rel=0.10)
    with pytest.raises(SystemExit):
        main(["wear", str(scenario), "--out", str(tmp_path), "--integrator", "rk4"])


def test_cli_wear_check_step(tmp_path, capsys):
    """``--check-step`` runs the forecast again at half the step and reports in ``step_check`` how far
    that moves Sd, Sh and qR at the report mileages: the figure equals the difference to a separate
    run at the halved step, and the forecast counts as converged only within 0.1 mm (issue 23). The
    synthetic load cases at scale 1 converge at 10 000 km steps; at scale 30 they wear the flange
    millimetres per step, halving moves Sd by more than 0.1 mm, and stderr says so."""
    from pathlib import Path

    scenario = Path(__file__).resolve().parents[3] / "examples" / "ding2022-line.toml"
    base = ["wear", str(scenario), "--to-km", "20000", "--report-km", "10000,20000", "--json", "--synthetic",
            "--depth-step-mm", "0"]
    checks = {}
    for scale in ("1", "30"):
        assert main([*base, "--scale", scale, "--step-km", "10000", "--check-step", "--out",
                     str(tmp_path / scale)]) == 0
        cap = capsys.readouterr()
        out = json.loads(cap.out)
        checks[scale] = (out, cap.err)
        c = out["step_check"]
        assert c["halved_step_km"] == 5000.0 and c["halved_depth_step_mm"] == 0.0 and c["tolerance_mm"] == 0.1
        assert c["compared_km"] == [10000.0, 20000.0] and c["halved_evaluations"] == 4
        assert set(c["difference_mm"]) == {"flange_thickness_mm", "flange_height_mm", "qr_mm"}
        assert main([*base, "--scale", scale, "--step-km", "5000", "--out", str(tmp_path / f"{scale}h")]) == 0
        half = json.loads(capsys.readouterr().out)
        sd = c["difference_mm"]["flange_thickness_mm"]
        ours = {r["mileage_km"]: r["wheels"] for r in out["reports"]}[sd["km"]][sd["wheel"]]["flange_thickness_mm"]
        theirs = {r["mileage_km"]: r["wheels"] for r in half["reports"]}[sd["km"]][sd["wheel"]]["flange_thickness_mm"]
        assert sd["value"] == pytest.approx(abs(ours - theirs), abs=1e-9)
        assert c["converged"] == (c["max_difference_mm"]["value"] <= 0.1)
    assert checks["1"][0]["step_check"]["converged"] and "not converged" not in checks["1"][1]
    assert not checks["30"][0]["step_check"]["converged"]
    assert "the mileage step is not converged" in checks["30"][1]
    # without the flag the JSON has no check
    assert main([*base, "--step-km", "10000", "--out", str(tmp_path / "plain")]) == 0
    assert "step_check" not in json.loads(capsys.readouterr().out)


def test_step_check_needs_both_runs_to_end_alike():
    """``step_check``: a forecast whose halved run ends out of service (or far from where the forecast
    did), or that shares no report mileage with it, is not converged, whatever its measures; the
    reason says which."""
    from types import SimpleNamespace

    from backend.commands.wear import step_check
    from backend.physics.wear.mileage import LoopOptions

    def pred(outcome="completed", oos=None, reports=(10000.0,), sd=32.0):
        rep = [{"mileage_km": km, "wheels": {"axle1_left": {"flange_thickness_mm": sd, "flange_height_mm": 28.0,
                                                            "qr_mm": 10.0}}} for km in reports]
        return SimpleNamespace(outcome=outcome, out_of_service_km=oos, steps_km=[5000.0, 5000.0],
                               load_case_calls=4, to_dict=lambda: {"reports": rep})

    opts = LoopOptions(to_km=10000.0, report_km=(10000.0,), step_km=2500.0, depth_step=None)
    assert step_check(pred(), pred(sd=32.05), opts)["converged"]
    c = step_check(pred(), pred(sd=32.2), opts)
    assert not c["converged"] and "flange_thickness_mm of axle1_left by 0.200 mm at 10000 km" in c["reason"]
    c = step_check(pred(), pred(outcome="out_of_service", oos=10000.0), opts)
    assert not c["converged"] and "at half the step out_of_service at 10000 km" in c["reason"]
    c = step_check(pred("out_of_service", 4000.0, (4000.0,)), pred("out_of_service", 9500.0, (9500.0,)), opts)
    assert not c["converged"] and "out of service at 4000 km, at half the step at 9500 km" in c["reason"]
    c = step_check(pred("out_of_service", 4000.0, (4000.0,)), pred("out_of_service", 4500.0, (4500.0,)), opts)
    assert not c["converged"] and c["reason"] == "the two runs share no report mileage"


def test_cli_wear_reuse_tolerance(tmp_path, capsys):
    """``--reuse-tolerance-mm`` is taken (the synthetic load cases run every case anyway, so every
    case counts as run) and a negative tolerance is refused naming the option and its unit."""
    scenario = Path(__file__).resolve().parents[3] / "examples" / "ding2022-line.toml"
    rc = main(["wear", str(scenario), "--to-km", "20000", "--report-km", "20000", "--out", str(tmp_path / "ok"),
               "--json", "--synthetic", "--reuse-tolerance-mm", "0.05"])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["load_case_evaluations"] >= 2
    assert doc["load_case_runs"] == doc["load_case_evaluations"] * len(doc["load_cases"])
    rc = main(["wear", str(scenario), "--to-km", "20000", "--out", str(tmp_path / "bad"), "--synthetic",
               "--reuse-tolerance-mm", "-1"])
    assert rc == 2 and "reuse_tolerance_mm must be >= 0 mm" in capsys.readouterr().err


def test_parallel_load_cases_equal_serial(s1002, rail60):
    """``workers=2`` runs the load cases in forked processes, the cases of a site in one of them
    (here both directions of the yard: the reverse run on the forward run's mirrored contact
    tables): the same wear as the serial run (each case is independent), and ``on_run`` gets each
    case's outcome. Given ``cases``, only those run."""
    from backend.physics.scenario import scenario_from_dict

    sc = scenario_from_dict({"line": {"name": "zhou2023-yard", "start_chainage_m": 25.0, "end_chainage_m": 55.0},
                             "speed": {"constant_kmh": 10.0}, "profiles": {"wheel": "S1002"}})
    mix = OperatingMix([LoadCase("fwd", "Y", 30.0, 10.0), LoadCase("rev", "Y", 30.0, 10.0, "reverse")],
                       [Route("r", 1.0, {"fwd": 1, "rev": 1})])
    state = WearState({(a, s): s1002 for a in (1, 2, 3, 4) for s in ("left", "right")},
                      {("Y", "left"): rail60, ("Y", "right"): rail60.copy()})
    seen = []
    serial = simulation_load_case_function(sc, mix, skip_start_m=5.0)(state)
    par = simulation_load_case_function(sc, mix, skip_start_m=5.0, workers=2,
                                        on_run=lambda case, res: seen.append((case.name, res.outcome.status)))
    try:
        out = par(state)
        only = par(state, cases=["rev"])  # the loop's cases whose kept rates are stale
        with pytest.raises(OperatingMixError, match="not in the operating mix"):
            par(state, cases=["rev", "sideways"])
    finally:
        par.close()
    assert list(only) == ["rev"]
    for key, depth in serial["rev"].wheel_depth_per_m.items():
        np.testing.assert_array_equal(only["rev"].wheel_depth_per_m[key], depth)
    assert sorted(seen) == [("fwd", "completed"), ("rev", "completed"), ("rev", "completed")]
    assert max(float(d.max()) for lc in serial.values() for d in lc.wheel_depth_per_m.values()) > 0
    for name in ("fwd", "rev"):
        for key, depth in serial[name].wheel_depth_per_m.items():
            np.testing.assert_array_equal(out[name].wheel_depth_per_m[key], depth)
        for side, depth in serial[name].rail_depth_per_passage.items():
            np.testing.assert_array_equal(out[name].rail_depth_per_passage[side], depth)
    with pytest.raises(ValueError, match="serial"):
        simulation_load_case_function(sc, mix, workers=2, simulate_fn=lambda *a, **k: None)


def test_load_cases_run_at_the_stability_bounded_step_and_their_wear_converges():
    """The wear loop's load cases use 0.9 × the stability bound (WEAR_MAX_TIME_STEP caps it)
    instead of the dynamics' 0.2 ms default, which is set for peak criteria: the wear a load
    case integrates is the same within 1 % (worn area; peak depth 3 %) as at 0.2 ms. Ding2022
    main line, the R 300 m curve's entry at its posted 65 km/h, TB/T 3352 irregularity, LMA on
    60E1 (docs/studies/ding2022.md: ≤ 0.06 % / 1.3 % over the line's 8 load cases)."""
    from pathlib import Path

    from backend.physics.scenario import read_scenario_file as _read
    from backend.physics.solver.simulation import scenario_profile

    sc, _ = _read(str(Path(__file__).resolve().parents[3] / "examples" / "ding2022-line.toml"))
    wheel, rail = scenario_profile("LMA", sc, "wheel", "wheel"), scenario_profile("60E1", sc, "rail", "rail")
    mix = OperatingMix([LoadCase("R300", "R300", 60.0, 65.0, start_chainage_m=2790.0, end_chainage_m=2870.0)],
                       [Route("r", 1.0, {"R300": 1})])
    state = WearState({(a, s): wheel for a in (1, 2, 3, 4) for s in ("left", "right")},
                      {("R300", "left"): rail, ("R300", "right"): rail})
    steps, out = {}, {}
    for name, dt in (("wear", None), ("dynamics", 2e-4)):
        s = sc.model_copy(deep=True)
        s.solver.time_step_s = dt
        f = simulation_load_case_function(s, mix, on_run=lambda case, res, n=name: steps.__setitem__(n, res.summary["time_step_s"]))
        out[name] = f(state)["R300"]
    assert steps["dynamics"] == 2e-4 and 3.0e-4 < steps["wear"] <= 4.0e-4
    a, b = out["wear"], out["dynamics"]
    area = sum(a.wheel_area_per_m.values()), sum(b.wheel_area_per_m.values())
    assert area[1] > 0 and area[0] == pytest.approx(area[1], rel=0.01)
    peak = max(float(d.max()) for d in a.wheel_depth_per_m.values()), max(float(d.max()) for d in b.wheel_depth_per_m.values())
    assert peak[0] == pytest.approx(peak[1], rel=0.03)


def test_a_refused_contact_geometry_is_recognisable_as_such(s1002, rail60):
    """The dynamics' refusal of the profiles' contact geometry (``ProfileContactError``) reaches the
    mileage loop as a ``LoadCaseProfileError`` (which ends a forecast out of service), with the
    load case in front; other refusals stay plain ``LoadCaseSimulationError``."""
    from backend.physics.scenario import scenario_from_dict
    from backend.physics.solver.simulation import ProfileContactError
    from backend.physics.wear.mileage import LoadCaseProfileError
    from backend.physics.wear.simulation import LoadCaseContactError

    sc = scenario_from_dict({"line": {"name": "zhou2023-yard"}, "speed": {"constant_kmh": 10.0}})

    def refusing(scenario, **kw):
        raise ProfileContactError("profiles: left wheel: the centred wheelset touches on its flange")

    mix = OperatingMix([LoadCase("R65", "A", 100.0, 10.0)], [Route("r", 1.0, {"R65": 1})])
    state = WearState({(x, s): s1002 for x in (1, 2, 3, 4) for s in ("left", "right")},
                      {("A", "left"): rail60, ("A", "right"): rail60})
    f = simulation_load_case_function(sc, mix, simulate_fn=refusing, skip_start_m=0.0)
    with pytest.raises(LoadCaseContactError, match=r"load case 'R65' \(site A, 10 km/h, forward\): profiles") as err:
        f(state)
    assert isinstance(err.value, LoadCaseProfileError)


def test_cli_wear_ends_out_of_service_where_the_worn_flange_no_longer_fits(tmp_path, capsys):
    """``railwear wear`` from the hollow-worn LMA the loop predicted at 71 714 km
    (tests/data/predicted) on a wheelset pressed out to a 1372 mm flange-back: centred, it rests on
    its flange root 9.5 mm above the datum, inside the dynamics' 10 mm (EN 15313's Sd height);
    the next 0.5 mm of tread wear on the straight lifts that contact onto the flange. The forecast
    ends there with the outcome ``out_of_service``, the mileage, the reason and the measure, the
    profiles at that mileage written as a report, exit code 0: not an error."""
    root = Path(__file__).resolve().parents[3]
    worn = root / "tests" / "data" / "predicted" / "lma_71714km_axle4_left.whl"
    text = (root / "examples" / "ding2022-line.toml").read_text().split("\n[wear]")[0]  # its own load cases below
    sc = tmp_path / "tight.toml"
    sc.write_text(text.replace('wheel = "LMA"', f'wheel = "{worn.as_posix()}"')
                  .replace("flange_back_mm = 1353.0", "flange_back_mm = 1372.0")
                  + '\n[wear]\n[[wear.load_cases]]\nname = "straight"\nstart_chainage_m = 0.0\n'
                    'end_chainage_m = 120.0\nspeed_kmh = 60.0\nlength_m = 100.0\n')
    out_dir = tmp_path / "out"
    rc = main(["wear", str(sc), "--to-km", "5000", "--report-km", "5000", "--depth-step-mm", "0.5", "--out",
               str(out_dir), "--json", "--workers", "1"])
    captured = capsys.readouterr()
    assert rc == 0, captured.err
    out = json.loads(captured.out)
    km = out["out_of_service_km"]
    assert out["outcome"] == "out_of_service" and 0.0 < km < 5000.0
    assert out["out_of_service_measure"] == "contact_geometry"
    assert f"profile out of service at {km:.0f} km" in out["out_of_service_reason"]
    assert "touches on its flange" in out["out_of_service_reason"]
    assert "profile out of service" in captured.err
    assert out["mileage_km"][-1] == pytest.approx(km, abs=1e-9) and out["reports"][-1]["mileage_km"] == km
    assert (out_dir / f"{km:.0f}km" / "wheel_axle1_left.whl").is_file()
    assert [s["to_km"] for s in out["mileage_steps"]][-1] == pytest.approx(km, abs=1e-9)
    assert json.loads((out_dir / "wear.json").read_text())["outcome"] == "out_of_service"


def test_cli_wear_runs_the_examples_operation_unless_told_one_way(tmp_path, capsys):
    """examples/ding2022-line.toml's ``[wear]`` table says the car shuttles (``both_directions``): the
    issue's command without a direction flag runs its 8 load cases both ways (16);
    ``--one-direction`` runs them one way; the two flags together are refused."""
    example = Path(__file__).resolve().parents[3] / "examples" / "ding2022-line.toml"
    base = ["wear", str(example), "--to-km", "1000", "--report-km", "1000", "--synthetic", "--depth-step-mm", "0",
            "--step-km", "1000", "--json"]
    counts = {}
    for flag in ([], ["--one-direction"]):
        assert main([*base, *flag, "--out", str(tmp_path / (flag[0][2:] if flag else "table"))]) == 0
        cases = json.loads(capsys.readouterr().out)["load_cases"]
        counts[tuple(flag)] = len(cases)
    assert counts == {(): 16, ("--one-direction",): 8}
    with pytest.raises(SystemExit) as exit_:
        main([*base, "--both-directions", "--one-direction", "--out", str(tmp_path / "x")])
    assert exit_.value.code == 2
    assert "not allowed with argument" in capsys.readouterr().err

