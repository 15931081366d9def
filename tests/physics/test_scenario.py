"""Scenario model: TOML/JSON loading, validation errors naming the field, CLI contract."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from backend.physics.scenario import Scenario, ScenarioError, load_scenario, scenario_from_dict

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def test_examples_validate():
    yard = load_scenario(EXAMPLES / "zhou2023-yard.toml")
    assert yard.cars == 6 and yard.line.name == "zhou2023-yard"
    assert yard.speed.constant_kmh == 25.0 and yard.friction.left == 0.3
    assert yard.irregularity.spectrum == "fra5" and yard.profiles.wheel == "S1002"
    ding = load_scenario(EXAMPLES / "ding2022-line.toml")
    assert ding.vehicle.parameter_set == "Ding2022" and ding.profiles.wheel == "LMA"


def test_a_wear_table_is_read_apart_from_the_dynamics_scenario(tmp_path):
    """The examples with a ``[wear]`` table load as dynamics scenarios (``railwear simulate``) without
    it; ``read_scenario_file`` gives it to ``railwear wear``; a ``wear`` that is not a table is refused."""
    from backend.physics.scenario import read_scenario_file

    for name in ("ding2022-line.toml", "ding2022-scurve.toml", "lim-metro-line.toml"):
        scenario, wear = read_scenario_file(EXAMPLES / name)
        assert load_scenario(EXAMPLES / name).model_dump() == scenario.model_dump()
        assert wear, name
    assert read_scenario_file(EXAMPLES / "ding2022-line.toml")[1]["both_directions"] is True
    assert read_scenario_file(EXAMPLES / "zhou2023-yard.toml")[1] == {}
    bad = tmp_path / "bad.toml"
    bad.write_text('wear = "shuttle"\n' + (EXAMPLES / "zhou2023-yard.toml").read_text())
    with pytest.raises(ScenarioError, match=r"bad.toml: \[wear\] must be a table, got str"):
        load_scenario(bad)


def test_json_round_trip(tmp_path):
    yard = load_scenario(EXAMPLES / "zhou2023-yard.toml")
    p = tmp_path / "s.json"
    p.write_text(yard.model_dump_json())
    again = load_scenario(p)
    assert again.model_dump(exclude={"base_dir"}) == yard.model_dump(exclude={"base_dir"})


@pytest.mark.parametrize(
    "patch, field",
    [
        ({"cars": 7}, "cars"),
        ({"speed": {"constant_kmh": -5}}, "speed.constant_kmh"),
        ({"speed": {}}, "speed"),
        ({"friction": {"left": 3.0}}, "friction.left"),
        ({"irregularity": {"kind": "spectrum", "spectrum": "fra9"}}, "irregularity"),
        ({"line": {"name": "x", "file": "y"}}, "line"),
        ({"solver": {"time_step_s": 0.5}}, "solver.time_step_s"),
        ({"channels": ["wheels", "nonsense"]}, "channels"),
        ({"speeed": 3}, "speeed"),
    ],
)
def test_bad_scenarios_name_the_field(patch, field):
    base = {"line": {"name": "zhou2023-yard"}, "speed": {"constant_kmh": 25.0}}
    base.update(patch)
    with pytest.raises(ScenarioError) as err:
        scenario_from_dict(base, "test.toml")
    assert field in str(err.value)
    assert "test.toml" in str(err.value)


def test_unknown_vehicle_override_names_the_field():
    from backend.physics.solver.simulation import simulate

    sc = Scenario(line={"name": "zhou2023-yard"}, speed={"constant_kmh": 10.0},
                  vehicle={"overrides": {"car_body_mas": 1.0}})
    with pytest.raises(ScenarioError, match="vehicle.overrides.car_body_mas"):
        simulate(sc)


def test_unreadable_toml_names_the_file(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text("cars = [1,\n")
    with pytest.raises(ScenarioError, match="bad.toml"):
        load_scenario(p)


def test_cli_simulate_json_contract(tmp_path, capsys):
    """`railwear simulate SCENARIO --out DIR --json` prints the summary with the contract keys."""
    from backend.cli import main

    out = tmp_path / "run"
    rc = main(["simulate", str(EXAMPLES / "zhou2023-yard.toml"), "--out", str(out), "--cars", "1",
               "--speed-kmh", "20", "--irregularity", "none", "--max-time-s", "0.5", "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    for key in ("simulated_time_s", "wall_time_s", "steps", "time_step_s", "wheels", "axles", "cars"):
        assert key in summary
    assert len(summary["wheels"]) == 8
    w = summary["wheels"][0]
    assert set(w) >= {"car", "axle", "side", "static_vertical_force_kN", "max_vertical_force_kN",
                      "min_vertical_force_kN", "max_lateral_force_kN", "max_q_over_p", "max_contact_angle_rad"}
    assert (w["car"], w["axle"], w["side"]) == (1, 1, "left")
    assert "max_axle_lateral_force_kN" in summary["axles"][0]
    assert summary["simulated_time_s"] == pytest.approx(0.5, abs=1e-3)
    assert (out / "channels.npz").is_file() and (out / "summary.json").is_file()


def test_cli_bad_scenario_exit_code(tmp_path, capsys):
    from backend.cli import main

    p = tmp_path / "s.toml"
    p.write_text('cars = 9\n[line]\nname = "zhou2023-yard"\n[speed]\nconstant_kmh = 10\n')
    assert main(["simulate", str(p), "--out", str(tmp_path / "o")]) == 2
    assert "cars" in capsys.readouterr().err


def test_speed_profile_is_followed():
    """speed.profile ([chainage_m, speed_kmh] of the leading wheelset) drives the moving frame;
    the LIM speed hold supplies the thrust for the acceleration (positive, below the maximum)."""
    import numpy as np

    from backend.physics.solver.simulation import simulate

    sc = Scenario(line={"name": "zhou2023-yard"}, speed={"profile": [[0.0, 10.0], [20.0, 20.0]]},
                  irregularity={"kind": "none"}, solver={"record_rate_hz": 100.0})
    res = simulate(sc, max_simulated_time_s=3.0)
    assert res.outcome.status == "completed"
    lead = res.channels["wheelset_chainage"][0]
    expected = np.interp(lead, [0.0, 20.0], [10.0, 20.0]) / 3.6
    assert np.allclose(res.channels["speed"], expected, rtol=1e-3)
    thrust = res.channels["lim_thrust"][:, 50:]
    assert thrust.mean() > 1e3 and thrust.max() <= 12726.0 + 1e-6
