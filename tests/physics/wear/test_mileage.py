"""Mileage loop: step control, step-size convergence, curve vs straight mix, reports, forecast."""

import numpy as np
import pytest

from backend.physics.wear.measures import rail_measures, wheel_measures
from backend.physics.wear.mileage import (
    LoadCase,
    OperatingMix,
    OperatingMixError,
    Route,
    WearState,
    WheelLimits,
    predict_wear,
)
from backend.physics.wear.synthetic import synthetic_load_case_function

AXLES = (1, 2)


def _mix(curve_share: float):
    """A line of 2 km straight plus 300 m right and 300 m left curves (R 300 m); the
    curve-dominated variant runs the curves ``curve_share`` more often."""
    cases = [
        LoadCase("straight", "S", 2000.0, 60.0),
        LoadCase("curve_right", "CR", 300.0, 40.0, curve_radius_m=300.0, curve_side="right"),
        LoadCase("curve_left", "CL", 300.0, 40.0, curve_radius_m=300.0, curve_side="left"),
    ]
    routes = [
        Route("main", 1.0, {"straight": 1.0, "curve_right": curve_share, "curve_left": curve_share}),
    ]
    return OperatingMix(cases, routes, trains_per_day=50.0, axles_per_train=24, vehicle_km_per_day=400.0)


def _state(s1002, rail60):
    wheels = {(a, s): s1002 for a in AXLES for s in ("left", "right")}
    rails = {(site, s): rail60 for site in ("S", "CR", "CL") for s in ("left", "right")}
    return WearState(wheels, rails)


def _predict(s1002, rail60, mix, **kw):
    f = synthetic_load_case_function(mix, axles=AXLES, n_samples=3)
    return predict_wear(_state(s1002, rail60), f, mix, **kw)


def test_halving_the_step_changes_flange_thickness_little(s1002, rail60):
    """Issue 8 step control: halving the mileage step (5000 → 2500 km) changes the
    90 000 km flange thickness of the outer leading wheel by < 0.1 mm (synthetic but
    physically shaped load cases with profile feedback)."""
    mix = _mix(1.0)
    a = _predict(s1002, rail60, mix, step_km=5000.0, depth_step=None)
    b = _predict(s1002, rail60, mix, step_km=2500.0, depth_step=None)
    for key in ((1, "left"), (1, "right")):
        sd_a = a.measure_series(key, "flange_thickness")[-1]
        sd_b = b.measure_series(key, "flange_thickness")[-1]
        assert sd_a < 0.0325 - 1e-3, "the flange does wear (> 1 mm) in this mix"
        assert abs(sd_a - sd_b) < 1e-4
    assert a.km[-1] == pytest.approx(90000.0) and len(b.steps_km) == 2 * len(a.steps_km)


def test_curve_dominated_mix_thins_outer_flange_faster(s1002, rail60):
    """More curve traversals per km → the outer (flange-contact) wheel's Sd falls faster."""
    curvy = _predict(s1002, rail60, _mix(3.0), to_km=30000.0, report_km=(30000.0,))
    straight = _predict(s1002, rail60, _mix(0.2), to_km=30000.0, report_km=(30000.0,))
    for key in ((1, "left"), (1, "right")):
        loss_c = 0.0325 - curvy.measure_series(key, "flange_thickness")[-1]
        loss_s = 0.0325 - straight.measure_series(key, "flange_thickness")[-1]
        assert loss_c > 2.0 * max(loss_s, 0.0) and loss_c > 2e-4


def test_default_step_control_balance_reports_and_outputs(s1002, rail60):
    """Depth-controlled steps (≤ 0.1 mm per step), volume balance < 1 %, profiles
    kept at 30/60/90 thousand km, Sd monotone falling, LIM gap follows the wheel radius."""
    p = _predict(s1002, rail60, _mix(1.0))
    assert sorted(p.reports) == [30000.0, 60000.0, 90000.0]
    assert max(p.balance_errors) < 0.01
    sd = p.measure_series((1, "left"), "flange_thickness")
    assert np.all(np.diff(sd) <= 1e-7)
    # no wheel lost more than ~0.1 mm (+ smoothing slack) in one step
    for key in p.wheel_max_depth:
        assert np.max(np.diff(p.wheel_max_depth[key])) < 1.2e-4
    # LIM air gap = nominal − (r_new − r_now), mean of the axle's two wheels
    d = 0.5 * (p.measure_series((1, "left"), "diameter") + p.measure_series((1, "right"), "diameter"))
    np.testing.assert_allclose(p.lim_gap[1], 0.010 - (0.365 - d / 2), atol=1e-12)
    assert p.lim_gap[1][-1] < 0.010
    out = p.to_dict()
    w = out["reports"][-1]["wheels"]["axle1_left"]
    assert set(w) >= {"flange_height_mm", "flange_thickness_mm", "qr_mm", "worn_area_mm2", "max_depth_mm"}
    assert w["flange_thickness_mm"] == pytest.approx(sd[-1] * 1e3)
    assert out["forecast"]["axle1_left"]["limit_reached_km"]["flange_thickness_mm"] is None
    # rails wear with passages at the curve sites; W3 (gauge corner) grows
    rk = ("CR", "left")
    passes = np.asarray(p.rail_passes[rk])
    w3 = np.array([m["w3"] for m in p.rail_measures[rk]])
    assert passes[-1] > 0 and np.all(np.diff(passes) > 0)
    assert w3[-1] > w3[1] > 0


def test_forecast_interpolates_limit_km(s1002, rail60):
    """With the flange-thickness limit just below the new value, the reprofiling forecast is
    the interpolated crossing km; with a limit never reached it is None (beyond horizon)."""
    limits = WheelLimits(flange_thickness_min=0.0320)
    p = _predict(s1002, rail60, _mix(1.0), to_km=30000.0, report_km=(30000.0,), limits=limits)
    km = np.asarray(p.km)
    sd = p.measure_series((1, "left"), "flange_thickness")
    got = p.forecast[(1, "left")]["flange_thickness_mm"]
    assert got is not None
    j = int(np.nonzero(sd <= 0.0320)[0][0])
    assert km[j - 1] <= got <= km[j]
    assert p.forecast[(1, "left")]["qr_mm"] is None


def test_operating_mix_validation():
    c = [LoadCase("a", "S", 100.0)]
    with pytest.raises(OperatingMixError, match="unknown load case"):
        OperatingMix(c, [Route("r", 1.0, {"b": 1})])
    with pytest.raises(OperatingMixError, match="share"):
        OperatingMix(c, [Route("r", -1.0, {"a": 1})])
    with pytest.raises(OperatingMixError, match="length_m"):
        LoadCase("x", "S", 0.0)
    mix = OperatingMix(c + [LoadCase("b", "T", 400.0)],
                       [Route("r1", 3.0, {"a": 2}), Route("r2", 1.0, {"b": 1}, length_km=1.0)],
                       trains_per_day=10, axles_per_train=8)
    # mean trip 0.75·0.2 + 0.25·1.0 = 0.4 km; traversals per km a: 0.75·2/0.4, b: 0.25/0.4
    t = mix.traversals_per_km()
    assert t["a"] == pytest.approx(3.75) and t["b"] == pytest.approx(0.625)
    assert mix.axle_passages_per_day()["a"] == pytest.approx(10 * 8 * 0.75 * 2)


def test_measures_of_standard_profiles(s1002, rail60):
    """S1002 (EN 13715): Sh 28.000, Sd 32.500, qR 10.794 mm (±0.005 mm); a rail
    worn by a uniform 1 mm normal offset has W1 = W3 = 1 mm (±0.01 mm)."""
    m = wheel_measures(s1002)
    assert m["flange_height"] * 1e3 == pytest.approx(28.000, abs=5e-3)
    assert m["flange_thickness"] * 1e3 == pytest.approx(32.500, abs=5e-3)
    assert m["qr"] * 1e3 == pytest.approx(10.794, abs=5e-3)
    from backend.physics.profiles import Profile
    from backend.physics.wear.curves import offset_by_depth

    worn = Profile("rail", *offset_by_depth(rail60.lateral, rail60.height, np.full(rail60.lateral.size, 1e-3)))
    r = rail_measures(worn, rail60)
    assert r["w1"] * 1e3 == pytest.approx(1.0, abs=0.01)
    assert r["w3"] * 1e3 == pytest.approx(1.0, abs=0.01)
    assert r["w2"] * 1e3 == pytest.approx(1.0, abs=0.1)


def _flip_flop_wear(s1002, key, a_lat=0.036, b_lat=0.050, rate=2e-11):
    """A bistable contact: each evaluation wears whichever of two bands (A at ``a_lat``, B at
    ``b_lat`` on the wheel, 1 mm wide) is the less worn so far (the higher spot takes the
    contact), as the worn LMA flange root does between its root and tread minima."""
    from backend.physics.wear import curves
    from backend.physics.wear.loadcase import LoadCaseWear
    from backend.physics.wear.patch import node_widths

    lat0, hei0 = curves.as_arrays(s1002)
    band_a = np.abs(lat0 - a_lat) < 5e-4
    band_b = np.abs(lat0 - b_lat) < 5e-4

    def worn(profile, band):  # mean wear depth normal to the new profile over the band [m]
        lat, hei = curves.as_arrays(profile)
        return float(np.mean(np.nan_to_num(curves.signed_normal_distance(lat0, hei0, lat, hei))[band]))

    def f(state):
        prof = state.wheels[key]
        band = band_a if worn(prof, band_a) <= worn(prof, band_b) else band_b
        lat, hei = curves.as_arrays(prof)
        depth = np.where(band, rate, 0.0)
        area = float(np.sum(depth * node_widths(curves.arc_length(lat, hei))))
        return {"c": LoadCaseWear(distance=1.0, wheel_depth_per_m={key: depth}, wheel_area_per_m={key: area})}

    return f, (lambda p: worn(p, band_a)), (lambda p: worn(p, band_b))


@pytest.mark.parametrize("integrator", ["euler", "heun"])
def test_heun_wears_a_flip_flop_contact_every_step(s1002, integrator):
    """Explicit (Euler) mileage steps on a contact that jumps between two places depending on the
    profile wear them in alternate steps: band A gains depth only every other step (the measures
    of a worn LMA root zig-zag with a 2-step period whatever the step size). The trapezoidal rule
    (``integrator='heun'``) averages the rates at both ends of the step and wears both bands by
    half in every step: A's depth then grows by the same amount each step (to 1 %)."""
    key = (1, "left")
    f, depth_a, depth_b = _flip_flop_wear(s1002, key)
    mix = OperatingMix([LoadCase("c", "S", 1000.0)], [Route("r", 1.0, {"c": 1.0})])
    p = predict_wear(WearState({key: s1002}), f, mix, to_km=8000.0, report_km=(2000.0, 4000.0, 6000.0, 8000.0),
                     step_km=1000.0, depth_step=None, smoothing_length=0.0, integrator=integrator)
    states = [s1002] + [p.reports[k].wheels[key] for k in sorted(p.reports)]
    inc = np.diff([depth_a(w) for w in states])  # per 2 steps: equal in both schemes
    assert np.allclose(inc, inc[0], rtol=0.02) and inc[0] > 0
    km = np.asarray(p.km)
    assert km[-1] == pytest.approx(8000.0) and len(km) == 9
    assert p.load_case_calls == (8 if integrator == "euler" else 16)
    if integrator == "heun":
        # every step wears both bands equally
        assert depth_a(states[-1]) == pytest.approx(depth_b(states[-1]), rel=0.02)


def test_euler_flip_flop_steps_alternate_and_heun_does_not(s1002):
    key = (1, "left")
    out = {}
    for integrator in ("euler", "heun"):
        f, depth_a, _ = _flip_flop_wear(s1002, key)
        mix = OperatingMix([LoadCase("c", "S", 1000.0)], [Route("r", 1.0, {"c": 1.0})])
        steps = {float(k): None for k in range(1000, 7000, 1000)}
        p = predict_wear(WearState({key: s1002}), f, mix, to_km=6000.0, report_km=tuple(steps), step_km=1000.0,
                         depth_step=None, smoothing_length=0.0, integrator=integrator)
        out[integrator] = np.diff([0.0] + [depth_a(p.reports[k].wheels[key]) for k in sorted(p.reports)])
    assert np.all(out["euler"][1::2] < 0.01 * out["euler"][0])  # A untouched every other step
    assert np.allclose(out["heun"], out["heun"][0], rtol=0.02)


def test_unknown_integrator_is_refused(s1002):
    mix = OperatingMix([LoadCase("c", "S", 1000.0)], [Route("r", 1.0, {"c": 1.0})])
    with pytest.raises(ValueError, match="integrator"):
        predict_wear(WearState({(1, "left"): s1002}), lambda s: {}, mix, integrator="rk4")


def test_a_wheel_worn_past_the_model_range_stops_the_prediction(s1002, rail60):
    """A prediction that wears a wheel deeper than ``max_wheel_depth`` (here the synthetic cases at
    50× with fixed 30 000 km steps) stops with an error that names the wheel and the mileage,
    instead of carrying on with a meaningless profile."""
    from backend.physics.wear.mileage import MAX_WHEEL_DEPTH, WearRangeError

    mix = _mix(3.0)
    f = synthetic_load_case_function(mix, axles=AXLES, n_samples=3, scale=50.0)
    with pytest.raises(WearRangeError, match=r"wheel axle\d_(left|right) is worn [\d.]+ mm deep at 30000 km"):
        predict_wear(_state(s1002, rail60), f, mix, to_km=90000.0, step_km=30000.0, depth_step=None)
    # the same run at scale 1 stays within the range
    p = _predict(s1002, rail60, mix, to_km=30000.0, report_km=(30000.0,), step_km=30000.0, depth_step=None)
    assert max(max(v) for v in p.wheel_max_depth.values()) < MAX_WHEEL_DEPTH


def test_stored_predictions_carry_the_wear_model_version():
    """A forecast kept for years says which model made it: ``to_dict`` records the version;
    a result stored before versions were recorded (no key) is version 1, the μg/m reading of
    Ding2022 eq. 7 (24.5x less wear), and is flagged as not current; so are version 2, whose
    mid-line load cases started on full irregularity, and version 3, whose steep faces were
    clamped to a wall before the area rescale."""
    from backend.physics.wear.mileage import WEAR_MODEL_HISTORY, WEAR_MODEL_VERSION, wear_model_status

    assert WEAR_MODEL_VERSION == max(WEAR_MODEL_HISTORY) == 4
    old = wear_model_status({"forecast": {}, "max_balance_error": 0.0})
    assert old["wear_model_version"] == 1 and old["wear_model_current"] is False
    assert "24.5" in old["wear_model_note"] and "re-run" in old["wear_model_note"]
    # version 2: load cases starting mid-line began on full irregularity
    two = wear_model_status({"wear_model_version": 2})
    assert two["wear_model_current"] is False and "irregularity" in two["wear_model_note"]
    assert "Re-run" in two["wear_model_note"]
    # version 3: a steep face clamped to a wall before the area rescale
    three = wear_model_status({"wear_model_version": 3})
    assert three["wear_model_current"] is False and "clamped" in three["wear_model_note"]
    now = wear_model_status({"wear_model_version": WEAR_MODEL_VERSION})
    assert now["wear_model_current"] is True and now["wear_model_note"] == WEAR_MODEL_HISTORY[WEAR_MODEL_VERSION]
    assert wear_model_status(None)["wear_model_version"] is None


def test_a_load_case_that_fails_midway_stops_with_the_mileage(s1002):
    """A load case that cannot be computed on the state reached for a reason other than the
    profiles' contact geometry (here a plain ValueError) stops the prediction with an error that
    says at which mileage, and keeps the cause."""
    from backend.physics.wear import curves
    from backend.physics.wear.loadcase import LoadCaseWear
    from backend.physics.wear.mileage import LoadCaseError
    from backend.physics.wear.patch import node_widths

    key = (1, "left")
    lat0, _ = curves.as_arrays(s1002)
    calls = {"n": 0}

    def f(state):
        calls["n"] += 1
        if calls["n"] == 3:
            raise ValueError("solver: the step is below the minimum")
        lat, hei = curves.as_arrays(state.wheels[key])
        depth = 1e-10 * np.exp(-0.5 * ((lat0 - 0.070) / 3e-3) ** 2)
        area = float(np.sum(depth * node_widths(curves.arc_length(lat, hei))))
        return {"c": LoadCaseWear(distance=1.0, wheel_depth_per_m={key: depth}, wheel_area_per_m={key: area})}

    mix = OperatingMix([LoadCase("c", "S", 1000.0)], [Route("r", 1.0, {"c": 1.0})])
    with pytest.raises(LoadCaseError, match=r"stopped at 2000 km: a load case failed on the profiles predicted for "
                                            r"2000 km: solver: the step") as info:
        predict_wear(WearState({key: s1002}), f, mix, to_km=5000.0, report_km=(5000.0,), step_km=1000.0,
                     depth_step=None)
    assert isinstance(info.value.__cause__, ValueError)
    calls["n"] = 2  # the first evaluation fails: the initial profiles
    with pytest.raises(LoadCaseError, match=r"stopped at 0 km: a load case failed on the initial profiles"):
        predict_wear(WearState({key: s1002}), f, mix, to_km=5000.0, step_km=1000.0, depth_step=None)


def test_forecast_includes_the_lim_air_gap_and_follows_a_limit_set(s1002, rail60):
    """The LIM air gap = nominal − (r_new − r_now) must stay in the operator's band
    (default 8-12 mm): the forecast gives the km at which each wheel's axle gap falls to the
    minimum, interpolated between records like the profile measures. The limits come from a
    profile limit set (EN 15313 by default; a fleet's own set: here Sd >= 26 mm, no qR limit, a
    gap minimum just under the nominal 10 mm so it is reached within 30 000 km)."""
    from backend.physics.profiles.limits import DEFAULT_LIMIT_SET, limit_set_from_dict

    default = WheelLimits.from_limit_set(DEFAULT_LIMIT_SET)
    assert default == WheelLimits()
    assert default.forecast_mm() == pytest.approx({"flange_thickness_mm": 27.5, "flange_height_mm": 36.0, "qr_mm": 6.5,
                                                   "lim_air_gap_mm": 8.0}, abs=1e-9)
    own = WheelLimits.from_limit_set(limit_set_from_dict({"name": "op", "limits": {
        "flange_thickness_mm": {"min": 26.0}, "flange_height_mm": {"max": 36.0}, "lim_air_gap_mm": {"min": 9.95}}}))
    assert own.qr_min is None and own.flange_thickness_min == pytest.approx(0.026, abs=1e-12)
    p = _predict(s1002, rail60, _mix(1.0), to_km=30000.0, report_km=(30000.0,), limits=own)
    gap = np.asarray(p.lim_gap[1])
    assert gap[0] == pytest.approx(0.010, abs=1e-9) and gap[-1] < 0.00995
    for side in ("left", "right"):
        got = p.forecast[(1, side)]
        assert set(got) == {"flange_thickness_mm", "flange_height_mm", "lim_air_gap_mm"}  # no qR limit: not forecast
        km = got["lim_air_gap_mm"]
        j = int(np.nonzero(gap <= 0.00995)[0][0])
        assert p.km[j - 1] <= km <= p.km[j]
        # linear between the two records
        t = (gap[j - 1] - 0.00995) / (gap[j - 1] - gap[j])
        assert km == pytest.approx(p.km[j - 1] + t * (p.km[j] - p.km[j - 1]), rel=1e-12)
    out = p.to_dict()
    assert out["limits_mm"] == pytest.approx({"flange_thickness_mm": 26.0, "flange_height_mm": 36.0,
                                              "lim_air_gap_mm": 9.95}, abs=1e-9)
    assert out["reports"][-1]["wheels"]["axle1_left"]["lim_air_gap_mm"] == pytest.approx(gap[-1] * 1e3, abs=1e-9)
    j = int(np.nonzero(gap <= 0.00995)[0][0])
    t = (gap[j - 1] - 0.00995) / (gap[j - 1] - gap[j])
    assert out["forecast"]["axle1_left"]["limit_reached_km"]["lim_air_gap_mm"] == pytest.approx(
        p.km[j - 1] + t * (p.km[j] - p.km[j - 1]), rel=1e-12)


def test_a_measured_start_carries_its_diameter_into_the_gap_and_an_unknown_one_is_not_forecast(s1002, rail60):
    """LIM air gap = nominal − (r_new − r_now). A forecast that starts from a measured wheel of
    720.11 mm (``start_radius``) starts its diameter there and its gap at 10 − (730 − 720.11)/2 =
    5.05 mm, already below 8 mm: the gap limit is reached at 0 km. Without a known diameter
    (``nominal_gap=None``) the gap is neither tracked nor forecast."""
    mix = _mix(1.0)
    p = _predict(s1002, rail60, mix, to_km=10000.0, report_km=(10000.0,), start_radius=0.72011 / 2)
    d0 = 0.5 * (p.measure_series((1, "left"), "diameter")[0] + p.measure_series((1, "right"), "diameter")[0])
    assert d0 == pytest.approx(0.72011, abs=1e-9)
    assert p.lim_gap[1][0] == pytest.approx(0.010 - (0.730 - 0.72011) / 2, abs=1e-9)
    assert p.forecast[(1, "left")]["lim_air_gap_mm"] == 0.0
    q = _predict(s1002, rail60, mix, to_km=10000.0, report_km=(10000.0,), nominal_gap=None)
    assert q.lim_gap == {} and "lim_air_gap_mm" not in q.forecast[(1, "left")]
    assert q.to_dict()["reports"][-1]["wheels"]["axle1_left"]["lim_air_gap_mm"] is None
    # the wear itself does not depend on where the diameter starts
    np.testing.assert_allclose(p.measure_series((1, "left"), "flange_thickness"),
                               q.measure_series((1, "left"), "flange_thickness"), rtol=0, atol=1e-12)


def test_load_case_budget_says_which_case_wears_which_wheel_where(s1002, rail60):
    """The budget of the start profiles (and of each report's state) splits the mileage rates by
    load case: its worn areas add up to the rates the step applies (the volume balance's) to
    1e-9, the curve cases wear more per km than the straight, the flanging wheels' curve cases
    wear the Sd point, and nothing wears it on the straight (S1002, synthetic load cases)."""
    mix = _mix(1.0)
    p = _predict(s1002, rail60, mix, to_km=20000.0, report_km=(10000.0,), step_km=10000.0, depth_step=None)
    doc = p.to_dict()["load_case_budget"]
    assert [b["mileage_km"] for b in doc] == [0.0, 10000.0]  # the last report is not evaluated again
    start = doc[0]["load_cases"]
    assert set(start) == {"straight", "curve_right", "curve_left"}
    assert sum(c["share_of_mileage"] for c in start.values()) == pytest.approx(1.0, rel=1e-12)
    # the same split as the step's rates: Σ over cases of the area = the law's area per vehicle km
    f = synthetic_load_case_function(mix, axles=AXLES, n_samples=3)
    rates = f(_state(s1002, rail60))
    per_km = mix.traversals_per_km()
    for key in ((1, "left"), (1, "right")):
        law = sum(per_km[n] * mix.cases[n].length_m * rates[n].wheel_area_per_m[key] for n in rates) * 1e4 * 1e6
        name = f"axle{key[0]}_{key[1]}"
        assert sum(c["wheels"][name]["worn_area_mm2_per_10000km"] for c in start.values()) == pytest.approx(law, rel=1e-9)
        per_share = {n: c["wheels"][name]["worn_area_mm2_per_10000km"] / c["share_of_mileage"] for n, c in start.items()}
        assert min(per_share["curve_right"], per_share["curve_left"]) > per_share["straight"]
        assert start["straight"]["wheels"][name]["sd_point_wear_mm_per_10000km"] == 0.0
        assert start["straight"]["wheels"][name]["tread_datum_wear_mm_per_10000km"] > 0.0
    # the outer wheel of each curve (left wheel in a right curve) is worn at its Sd point
    assert start["curve_right"]["wheels"]["axle1_left"]["sd_point_wear_mm_per_10000km"] > 0.0
    assert start["curve_left"]["wheels"]["axle1_right"]["sd_point_wear_mm_per_10000km"] > 0.0


def test_limit_crossings_check_every_bound():
    """Both bounds of every measure are forecast: Sd rising through its maximum is reached
    (interpolated), a gap starting above its maximum is reached at 0 km, and a measure that
    reaches neither bound reports the one a wearing wheel crosses (Sd: its minimum)."""
    from backend.physics.wear.mileage import WearPrediction, limit_crossings

    pred = WearPrediction(km=[0.0, 10000.0, 20000.0])
    pred.wheel_measures[(1, "left")] = [
        {"flange_thickness": sd, "flange_height": 0.028, "qr": 0.010, "diameter": 0.730}
        for sd in (0.0325, 0.0329, 0.0333)]
    pred.lim_gap[1] = [0.0125, 0.0124, 0.0123]
    limits = WheelLimits(flange_thickness_min=0.0275, flange_thickness_max=0.033, lim_air_gap_min=0.008,
                         lim_air_gap_max=0.012, flange_height_max=0.036, qr_min=None)
    got = limit_crossings(pred, limits)[(1, "left")]
    km, bound, limit = got["flange_thickness_mm"]
    assert (bound, limit) == ("max", pytest.approx(33.0)) and km == pytest.approx(12500.0)
    assert got["lim_air_gap_mm"] == (0.0, "max", pytest.approx(12.0))
    assert got["flange_height_mm"] == (None, "max", pytest.approx(36.0))
    assert "qr_mm" not in got
    pred.wheel_measures[(1, "left")] = [dict(m, flange_thickness=0.0320) for m in pred.wheel_measures[(1, "left")]]
    assert limit_crossings(pred, limits)[(1, "left")]["flange_thickness_mm"] == (None, "min", pytest.approx(27.5))


def _tread_wear(s1002, key, fail_at=None, error=None):
    """A load case wearing a Gaussian band on the tread of wheel ``key``; with ``fail_at`` its
    ``fail_at``-th call raises ``error``."""
    from backend.physics.wear import curves
    from backend.physics.wear.loadcase import LoadCaseWear
    from backend.physics.wear.patch import node_widths

    lat0, _ = curves.as_arrays(s1002)
    calls = {"n": 0}

    def f(state):
        calls["n"] += 1
        if fail_at is not None and calls["n"] == fail_at:
            raise error
        lat, hei = curves.as_arrays(state.wheels[key])
        depth = 1e-10 * np.exp(-0.5 * ((lat0 - 0.070) / 3e-3) ** 2)
        area = float(np.sum(depth * node_widths(curves.arc_length(lat, hei))))
        return {"c": LoadCaseWear(distance=1.0, wheel_depth_per_m={key: depth}, wheel_area_per_m={key: area})}

    return f, calls


def test_a_predicted_profile_the_dynamics_refuse_ends_the_forecast_out_of_service(s1002):
    """Predicted profiles whose contact geometry the dynamics refuse (``LoadCaseProfileError``, the
    flange no longer fits the track) end the forecast with the outcome ``out_of_service`` at the
    mileage reached, the reason, the measure (the contact geometry) and the limits crossed by
    then, and keep the profiles there as a report; they are no error. The same refusal of the
    initial profiles is an input error."""
    from backend.physics.wear.mileage import (
        CONTACT_GEOMETRY,
        OUT_OF_SERVICE,
        LoadCaseError,
        LoadCaseProfileError,
    )

    key = (1, "left")
    refusal = LoadCaseProfileError("load case 'c': profiles: left wheel: the centred wheelset touches on its flange")
    f, _ = _tread_wear(s1002, key, fail_at=3, error=refusal)
    mix = OperatingMix([LoadCase("c", "S", 1000.0)], [Route("r", 1.0, {"c": 1.0})])
    limits = WheelLimits(flange_height_max=0.028 + 1e-9)  # S1002's Sh is 28 mm: crossed as the tread wears
    p = predict_wear(WearState({key: s1002}), f, mix, to_km=5000.0, report_km=(5000.0,), step_km=1000.0,
                     depth_step=None, limits=limits, nominal_gap=None)
    assert p.outcome == OUT_OF_SERVICE and p.out_of_service_km == pytest.approx(2000.0, abs=1e-9)
    assert p.km[-1] == pytest.approx(2000.0, abs=1e-9) and sorted(p.reports) == [2000.0]
    assert p.out_of_service_measure == CONTACT_GEOMETRY
    assert "profile out of service at 2000 km" in p.out_of_service_reason
    assert "touches on its flange" in p.out_of_service_reason
    crossed = {(b["wheel"], b["measure"], b["bound"]) for b in p.out_of_service_limits}
    assert ("axle1_left", "flange_height_mm", "max") in crossed
    doc = p.to_dict()
    assert doc["outcome"] == "out_of_service" and doc["out_of_service_km"] == pytest.approx(2000.0, abs=1e-9)
    assert doc["reports"][-1]["mileage_km"] == 2000.0
    f, _ = _tread_wear(s1002, key, fail_at=1, error=refusal)
    with pytest.raises(LoadCaseError, match="stopped at 0 km: a load case failed on the initial profiles"):
        predict_wear(WearState({key: s1002}), f, mix, to_km=5000.0, step_km=1000.0, depth_step=None)
    f, _ = _tread_wear(s1002, key)
    done = predict_wear(WearState({key: s1002}), f, mix, to_km=5000.0, step_km=1000.0, depth_step=None)
    assert done.outcome == "completed" and done.to_dict()["out_of_service_km"] is None
    # a load-case run that stops on the predicted profiles: the measure is the run's outcome
    from backend.physics.wear.simulation import LoadCaseRunStopped

    stopped = LoadCaseRunStopped("load case 'c': the run stopped derailed at 1.25 s, chainage 42.0 m", "derailed")
    f, _ = _tread_wear(s1002, key, fail_at=3, error=stopped)
    p = predict_wear(WearState({key: s1002}), f, mix, to_km=5000.0, step_km=1000.0, depth_step=None, nominal_gap=None)
    assert p.outcome == OUT_OF_SERVICE and p.out_of_service_km == pytest.approx(2000.0, abs=1e-9)
    assert p.out_of_service_measure == "derailed" and "stopped derailed" in p.out_of_service_reason


@pytest.mark.parametrize("integrator", ["euler", "heun"])
def test_the_step_api_resumed_from_its_stored_state_continues_the_same_forecast(s1002, rail60, integrator):
    """``MileageLoop``: a loop stored (``dump``) and resumed (``load``) before every load-case
    evaluation — as the service's chain does between its links — gives the same prediction, to
    the bit, as the loop run in one go (the profile updates are pure functions of the stored
    state and rates), also between Heun's two evaluations of a step. Its progress is the mileage
    reached over the mileage asked, known from the start, and rises to 1."""
    from backend.physics.wear.mileage import LoopOptions, MileageLoop

    mix = _mix(3.0)
    opts = LoopOptions(to_km=20000.0, report_km=(10000.0,), step_km=5000.0, depth_step=5e-5, integrator=integrator)
    f = synthetic_load_case_function(mix, axles=AXLES, n_samples=3)
    whole = MileageLoop(_state(s1002, rail60), mix, opts).run(f)
    loop = MileageLoop(_state(s1002, rail60), mix, opts)
    progress = [loop.progress]
    while not loop.done:
        data = loop.dump()
        loop = MileageLoop.load(data, mix)
        ev = loop.request()
        assert ev.index == loop.evaluations and ev.trial == (integrator == "heun" and ev.index % 2 == 1)
        loop.supply(f(ev.state))
        progress.append(loop.progress)
        assert loop.progress == pytest.approx(min(1.0, loop.km / 20000.0), abs=1e-12) or loop.done
    resumed = loop.result()
    assert resumed.km == whole.km and len(resumed.km) > 4
    assert np.all(np.diff(progress) >= 0) and progress[0] == 0.0 and progress[-1] == 1.0
    assert resumed.load_case_calls == whole.load_case_calls == (1 if integrator == "euler" else 2) * loop.steps
    for key in whole.wheel_measures:
        assert resumed.measure_series(key, "flange_thickness").tolist() == \
            whole.measure_series(key, "flange_thickness").tolist()
        np.testing.assert_array_equal(resumed.reports[20000.0].wheels[key].height,
                                      whole.reports[20000.0].wheels[key].height)
    assert resumed.to_dict()["forecast"] == whole.to_dict()["forecast"]
    with pytest.raises(ValueError, match="load cases"):
        MileageLoop.load(data, OperatingMix([LoadCase("c", "S", 1000.0)], [Route("r", 1.0, {"c": 1.0})]))
    with pytest.raises(RuntimeError, match="done"):
        loop.request()


def _two_band_wear(s1002, key, calls, flange_rate=1e-9, tread_ratio=0.1):
    """Two load cases on one wheel: 'flange' wears a 2 mm band at 36 mm from the inner face at
    ``flange_rate``, 'tread' a band at 70 mm at ``tread_ratio`` of it, faster the deeper its band
    is worn already (so its rates do depend on the profile). ``calls`` counts each case's
    evaluations; the function takes the loop's ``cases``."""
    from backend.physics.wear import curves
    from backend.physics.wear.loadcase import LoadCaseWear
    from backend.physics.wear.patch import node_widths

    lat0, hei0 = curves.as_arrays(s1002)
    bands = {"flange": np.abs(lat0 - 0.036) < 1e-3, "tread": np.abs(lat0 - 0.070) < 1e-3}

    def f(state, cases=None):
        prof = state.wheels[key]
        lat, hei = curves.as_arrays(prof)
        worn = np.nan_to_num(curves.signed_normal_distance(lat0, hei0, lat, hei))
        widths = node_widths(curves.arc_length(lat, hei))
        out = {}
        for name in cases if cases is not None else ("flange", "tread"):
            calls[name] = calls.get(name, 0) + 1
            rate = flange_rate if name == "flange" else \
                flange_rate * tread_ratio * (1.0 + float(np.mean(worn[bands["tread"]])) / 5e-4)
            depth = np.where(bands[name], rate, 0.0)
            out[name] = LoadCaseWear(distance=1.0, wheel_depth_per_m={key: depth},
                                     wheel_area_per_m={key: float(np.sum(depth * widths))})
        return out

    return f, (lambda p: float(np.mean(np.nan_to_num(curves.signed_normal_distance(
        lat0, hei0, *curves.as_arrays(p)))[bands["tread"]])))


def test_kept_rates_evaluate_only_the_load_cases_whose_contact_moved(s1002):
    """``LoopOptions.reuse_tolerance``: a load case is evaluated again only when a profile it ran
    on has moved by more than the tolerance inside its contact band since its kept rates. Here the
    step control (0.1 mm a step) follows the flange band, and the tread band moves 0.01-0.02 mm a
    step: at 0.035 mm the tread case runs at fewer than half the evaluations (8 of 20), the
    flange case at every one, and the tread wear stays within 5 % of evaluating every case every
    time (its rate grows with its own wear: 1.5 times faster at 0.25 mm). The kept rates are part
    of the stored loop: the loop here is stored and resumed before every evaluation."""
    from backend.physics.wear.mileage import LoopOptions, MileageLoop

    key = (1, "left")
    mix = OperatingMix([LoadCase("flange", "S", 1000.0), LoadCase("tread", "S", 1000.0)],
                       [Route("r", 1.0, {"flange": 1.0, "tread": 1.0})])
    results = {}
    for tol in (None, 3.5e-5):
        calls: dict = {}
        f, tread_depth = _two_band_wear(s1002, key, calls)
        opts = LoopOptions(to_km=4000.0, report_km=(4000.0,), step_km=1000.0, depth_step=1e-4, min_step_km=1.0,
                           smoothing_length=0.0, nominal_gap=None, reuse_tolerance=tol)
        loop = MileageLoop(WearState({key: s1002}), mix, opts)
        asked = []
        while not loop.done:
            loop = MileageLoop.load(loop.dump(), mix)
            asked.append(loop.request().cases)
            loop.evaluate(f)
        p = loop.result()
        results[tol] = (p, calls, asked, tread_depth(p.reports[4000.0].wheels[key]))
    p_all, calls_all, asked_all, depth_all = results[None]
    p_kept, calls_kept, asked_kept, depth_kept = results[3.5e-5]
    n = p_kept.load_case_calls
    assert n >= 12 and all(a == ("flange", "tread") for a in asked_all)
    assert calls_all == {"flange": p_all.load_case_calls, "tread": p_all.load_case_calls}
    assert calls_kept["flange"] == n and 3 <= calls_kept["tread"] <= n // 2
    assert p_kept.load_case_runs == calls_kept["flange"] + calls_kept["tread"] == sum(len(a) for a in asked_kept)
    assert p_all.load_case_runs == 2 * p_all.load_case_calls
    assert depth_all > 5e-5 and depth_kept == pytest.approx(depth_all, rel=0.05)
    assert p_kept.to_dict()["load_case_runs"] == p_kept.load_case_runs
    with pytest.raises(ValueError, match="reuse_tolerance"):
        LoopOptions(reuse_tolerance=-1e-6)


def test_a_contact_band_is_the_worn_nodes_widened_by_the_margin(s1002):
    from backend.physics.profiles.types import Profile
    from backend.physics.wear import curves
    from backend.physics.wear.mileage import band_displacement, contact_band

    lat, hei = curves.as_arrays(s1002)
    s = curves.arc_length(lat, hei)
    depth = np.where(np.abs(s - s[s.size // 2]) < 1e-4, 1e-9, 0.0)
    band = contact_band(depth, s1002, margin=2e-3)
    assert np.all(np.abs(s[band] - s[s.size // 2]) <= 2.1e-3) and band.sum() > 10
    assert not contact_band(np.zeros(s.size), s1002).any()
    # outside the band the profile moved 1 mm, inside it 10 µm
    moved = Profile("wheel", lat, np.where(band, hei - 1e-5, hei - 1e-3))
    assert band_displacement(s1002, moved, band) == pytest.approx(1e-5, rel=1e-6)
    assert band_displacement(s1002, Profile("wheel", lat[1:], hei[1:]), band) == float("inf")
    assert band_displacement(s1002, None, band) == float("inf")
