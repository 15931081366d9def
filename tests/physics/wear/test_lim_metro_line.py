"""examples/lim-metro-line.toml: the LIM metro line's load collective (docs/studies/lim-metro-line.md).

The documented figures asserted here, and their sources (the study's tables):
- 14.4 % of the main line's length in curves below R 400 m ("Asymmetrical wear of metro vehicle
  wheels and cause analysis", 2024, abstract), i.e. 14.31 % of the vehicle's mileage once the
  depot moves are added;
- depot moves 0.600 % of the mileage (2 × 1.2 km a day of 400 km, an assumption), of which the
  R 65 m S-curves and turnouts (Zhou et al., Appl. Sci. 2023, 13, 4163) are 0.150 %;
- friction states: wet 3.10 %, flange-lubricated 1.19 %, dry the rest (assumptions);
- trains shuttle (reversing at the termini): every case is also run reversed, as often.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from backend.cli import main
from backend.physics.scenario import read_scenario_file as _read
from backend.physics.solver.simulation import scenario_line
from backend.physics.wear.linemix import mix_from_config

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "lim-metro-line.toml"
SUB_400 = ("R350", "R200", "R100", "R100_lubricated")  # the bands below R 400 m (R 65 m yard apart)


def _shares():
    scenario, cfg = _read(str(EXAMPLE))
    mix = mix_from_config(cfg, scenario_line(scenario))
    per_km = mix.traversals_per_km()
    return scenario, mix, {name: per_km[name] * case.length_m / 1000.0 for name, case in mix.cases.items()}


def _base(name: str) -> str:
    return name.removesuffix("_rev")


def test_example_loads_and_validates():
    scenario, mix, _ = _shares()
    assert scenario.profiles.wheel == "LMA" and scenario.vehicle.parameter_set == "Ding2022"
    line = scenario_line(scenario)
    assert min(s.radius for s in line.sections if s.type == "curve") == pytest.approx(65.0)
    # every load case's simulated range lies on the line; explicit cases carry no radius, so the
    # range is what sets the curve it simulates
    end = line.sections[-1].end_chainage
    for case in mix.load_cases:
        assert 0.0 <= case.start_chainage_m < case.end_chainage_m <= end + 1e-9, case.name
    # shuttle: each case also runs reversed, as often (both_directions = true)
    names = {c.name for c in mix.load_cases}
    assert {n + "_rev" for n in names if not n.endswith("_rev")} <= names


def test_collective_shares_are_the_documented_ones():
    """Shares of the vehicle's mileage sum to 1; sub-400 m, yard and friction shares as documented."""
    _, mix, share = _shares()
    assert sum(share.values()) == pytest.approx(1.0, abs=1e-9)
    sub400 = sum(v for n, v in share.items() if _base(n) in SUB_400)
    assert sub400 == pytest.approx(0.1431, abs=5e-5)
    yard_curves = sum(v for n, v in share.items() if _base(n) == "yard_R65")
    assert yard_curves == pytest.approx(0.00150, abs=5e-6)
    # the depot route's whole mileage (R 65 m curves plus the yard straight on the 40 km/h case)
    depot = next(r for r in mix.routes if r.name == "depot")
    service = next(r for r in mix.routes if r.name == "service")
    depot_km = depot.share * mix.route_length_km(depot)
    total_km = depot_km + service.share * mix.route_length_km(service)
    assert depot_km / total_km == pytest.approx(0.00600, abs=5e-6)
    # the main line's own sub-400 m share (without the depot moves): the cited 14.4 %
    assert sub400 / (1 - depot_km / total_km) == pytest.approx(0.144, abs=5e-5)
    friction = {state: sum(v for n, v in share.items() if mix.cases[n].friction_state == state)
                for state in ("wet", "lubricated", None)}
    assert friction["wet"] == pytest.approx(0.0310, abs=5e-5)
    assert friction["lubricated"] == pytest.approx(0.0119, abs=5e-5)
    assert friction[None] == pytest.approx(1 - 0.0310 - 0.0119, abs=1e-4)


def test_short_forecast_completes(tmp_path, capsys):
    """`railwear wear examples/lim-metro-line.toml --to-km 400` (one mileage step, every load case
    simulated once) completes and reports the eight wheels."""
    rc = main(["wear", str(EXAMPLE), "--to-km", "400", "--report-km", "400", "--step-km", "400",
               "--depth-step-mm", "0", "--out", str(tmp_path), "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["simulation_outcomes"] == {"completed": 20}
    report = out["reports"][-1]
    assert report["mileage_km"] == pytest.approx(400.0)
    assert len(report["wheels"]) == 8
    budget = out["load_case_budget"][0]["load_cases"]
    assert sum(c["share_of_mileage"] for c in budget.values()) == pytest.approx(1.0, abs=1e-9)
