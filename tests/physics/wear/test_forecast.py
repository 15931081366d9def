"""The one forecast setup (``backend.physics.wear.forecast``) the CLI and the service share."""

from pathlib import Path

import pytest

from backend.physics.wear.forecast import forecast_setup, split_by_friction, sub_mix
from backend.physics.wear.mileage import OperatingMixError, WheelLimits

ROOT = Path(__file__).resolve().parents[3]
EXAMPLE = ROOT / "examples" / "ding2022-line.toml"


def _example():
    from backend.physics.scenario import read_scenario_file as _read

    return _read(str(EXAMPLE))


def test_the_setup_of_the_example_line():
    """The example's setup: the line's load cases (its 7 curves and the straights), LMA on every
    wheel of the car as a new wheel of the Ding2022 car's 730 mm (r 365 mm, its LIM air gap 10 mm),
    60E1 on both rails of every site, the default law, and the loop's options in SI."""
    from backend.physics.names import DEFAULT_WEAR_LAW
    from backend.physics.profiles import standard_profile

    scenario, table = _example()
    setup = forecast_setup(scenario, table, to_km=20000.0, report_km=(10000.0, 30000.0), step_km=5000.0,
                           depth_step_mm=0.05)
    # the example's [wear] table: the car shuttles (every case also reversed), 150 trains a day
    names = [c.name for c in setup.mix.load_cases]
    assert len(names) == 16 and names[7] == "straight" and names[8:] == [n + "_rev" for n in names[:8]]
    assert setup.mix.trains_per_day == 150.0
    assert len(forecast_setup(scenario, table, both_directions=False).mix.load_cases) == 8
    assert set(setup.initial.wheels) == {(a, s) for a in (1, 2, 3, 4) for s in ("left", "right")}
    assert setup.initial.wheels[(1, "left")].lateral.tolist() == standard_profile("LMA").lateral.tolist()
    assert set(setup.initial.rails) == {(c.site, s) for c in setup.mix.load_cases for s in ("left", "right")}
    assert setup.law == DEFAULT_WEAR_LAW and setup.scale == 1.0
    assert setup.start_diameter == pytest.approx(0.730, abs=1e-12)
    o = setup.options
    assert o.start_radius == pytest.approx(0.365, abs=1e-12) and o.nominal_gap == pytest.approx(0.010, abs=1e-12)
    assert o.reports == [10000.0, 20000.0] and o.step_km == 5000.0 and o.depth_step == pytest.approx(5e-5, abs=1e-15)
    assert o.limits == WheelLimits()
    fixed = forecast_setup(scenario, table, depth_step_mm=0.0, both_directions=True, law="usfd", scale=2.0)
    assert fixed.options.depth_step is None and len(fixed.mix.load_cases) == 16
    assert fixed.law == "usfd" and fixed.scale == 2.0
    assert setup.distribution == "slip_field"
    assert forecast_setup(scenario, {**table, "distribution": "energy"}).distribution == "energy"
    assert forecast_setup(scenario, {**table, "distribution": "energy"}, distribution="fastsim").distribution == "fastsim"


def test_a_start_wheel_without_a_diameter_has_no_gap_forecast(tmp_path):
    """A start wheel whose diameter is unknown (a MiniProf file without DiameterTaperline, or a
    measured wheel stored without one): its diameter and LIM air gap are neither tracked nor
    forecast. A measured wheel with a diameter starts from it."""
    from backend.physics.profiles import read_profile
    from backend.physics.scenario import scenario_from_dict

    scenario, table = _example()
    doc = scenario.model_dump()
    doc["profiles"]["wheel"] = str(ROOT / "tests" / "data" / "miniprof" / "avg_wheel.whl")
    setup = forecast_setup(scenario_from_dict(doc), table)
    assert setup.start_diameter is None and setup.options.nominal_gap is None and setup.options.start_radius is None
    assert setup.options.limits.lim_air_gap_min is None and setup.options.limits.diameter_min is None
    measured = read_profile(ROOT / "tests" / "data" / "miniprof" / "left-wheel-v1-pre-dry.whl", kind="wheel")
    own = forecast_setup(scenario, table, wheel=measured, wheel_diameter=0.7191924)
    assert own.options.start_radius == pytest.approx(0.3595962, abs=1e-12)
    assert own.initial.wheels[(4, "right")] is measured and own.options.limits.lim_air_gap_min == 0.008


def test_friction_shares_split_every_load_case_by_mileage():
    """``friction_shares``: each load case without its own friction state runs in each state, counted
    by the state's share of the mileage; the traversals per vehicle km of a case's copies add up
    to the case's, and its rails stay one site."""
    from backend.physics.track import line_by_name
    from backend.physics.wear.linemix import mix_from_line

    mix = mix_from_line(line_by_name("ding2022-line"))
    split = split_by_friction(mix, {"dry": 3.0, "wet": 1.0})
    per_km, per_km_split = mix.traversals_per_km(), split.traversals_per_km()
    for c in mix.load_cases:
        dry, wet = split.cases[f"{c.name}@dry"], split.cases[f"{c.name}@wet"]
        assert dry.friction_state == "dry" and wet.friction_state == "wet" and dry.site == wet.site == c.site
        assert per_km_split[dry.name] == pytest.approx(0.75 * per_km[c.name], rel=1e-12)
        assert per_km_split[wet.name] + per_km_split[dry.name] == pytest.approx(per_km[c.name], rel=1e-12)
    with pytest.raises(OperatingMixError, match="unknown friction state"):
        split_by_friction(mix, {"icy": 1.0})
    one = sub_mix(split, ["straight@wet"])
    assert [c.name for c in one.load_cases] == ["straight@wet"]
    with pytest.raises(OperatingMixError, match="unknown load case"):
        sub_mix(mix, ["nowhere"])


def test_bad_setup_input_names_what_was_wrong():
    from backend.physics.wear.laws import UnknownWearLaw

    scenario, table = _example()
    with pytest.raises(UnknownWearLaw):
        forecast_setup(scenario, table, law="nope")
    with pytest.raises(ValueError, match="integrator"):
        forecast_setup(scenario, table, integrator="rk4")
    with pytest.raises(ValueError, match="wear.distribution.*slip_field"):
        forecast_setup(scenario, {**table, "distribution": "pressure"})
    with pytest.raises(OperatingMixError, match="length_m"):
        forecast_setup(scenario, {"load_cases": [{"name": "x"}]})
