"""The friction dimension of a sweep (``FrictionMix``): each seed runs on one named friction state,
drawn by the states' shares, so the decision's statistic is over the share-weighted mixture."""

import json

import pytest

from backend.cli import main
from backend.physics.assessment.sweep import FrictionMix, make_request, run_sweep, sweep_friction_mix

FRICTION = "assessment_fakes:friction_evaluator"
SPEEDS = [v / 3.6 for v in (5, 10, 15, 20, 25)]


@pytest.mark.parametrize("shares", [(0.7, 0.2, 0.1), (0.9571, 0.0310, 0.0119), (1 / 3, 1 / 3, 1 / 3)])
@pytest.mark.parametrize(("n", "tolerance"), [(20, 2.0), (200, 3.0)])
def test_consecutive_seeds_run_each_state_on_its_share(shares, n, tolerance):
    """Any n consecutive seeds give each state n·share of them within ±2 (n = 20) / ±3 (n = 200): the
    golden-ratio Kronecker sequence's discrepancy is O(log n / n) (Kuipers & Niederreiter 1974), so
    the count error grows like log n, not like the √n of independent draws (±4.2 / ±13 at 2σ for a
    share of 1/3)."""
    mix = FrictionMix(("dry", "wet", "lubricated"), shares)
    for start in (0, 100, 1000, 123457):
        counts = mix.counts(range(start, start + n))
        assert sum(counts.values()) == n
        for state, share in zip(mix.states, shares, strict=True):
            assert abs(counts[state] - n * share) <= tolerance, (start, counts)


def test_a_seed_always_runs_the_same_state_and_one_state_runs_every_seed():
    mix = FrictionMix(("dry", "wet"), (0.8, 0.2))
    assert [mix.state_of(k) for k in range(50)] == [mix.state_of(k) for k in range(50)]
    assert {sweep_friction_mix(["wet"]).state_of(k) for k in range(50)} == {"wet"}
    assert sweep_friction_mix(["dry", "wet"]).shares == (0.5, 0.5)
    assert sweep_friction_mix(None) is None


def _decision(friction, statistic="maximum"):
    overrides = {"decision_statistic": "percentile", "decision_percentile": 95.0} if statistic == "percentile" else None
    req = make_request("x.toml", SPEEDS, states=["new-new"], seeds=20, overrides=overrides, friction=friction)
    return run_sweep(req, _friction_evaluator(), max_workers=1).decisions["new-new"]


def _friction_evaluator():
    import assessment_fakes

    return assessment_fakes.friction_evaluator


def test_the_decision_is_over_the_mixture():
    """Constructed margin curve (dry seeds hold 15 km/h, wet ones 10 km/h); seeds 0-19 at shares
    0.9 / 0.1 run one wet seed (seed 8). The worst seed is that wet seed: 10 km/h. The 95th
    percentile (Hyndman & Fan definition 7) of 19 dry values and one wet one lies 5 % of the way from
    the largest dry value to the wet one: 15 km/h. All dry: 15 km/h on either rule."""
    mix = FrictionMix(("dry", "wet"), (0.9, 0.1))
    assert [k for k in range(20) if mix.state_of(k) == "wet"] == [8]
    assert _decision(None).safe_speed * 3.6 == pytest.approx(15.0)
    assert _decision(mix).safe_speed * 3.6 == pytest.approx(10.0)
    assert _decision(mix, "percentile").safe_speed * 3.6 == pytest.approx(15.0)
    assert _decision(FrictionMix(("dry", "wet"), (0.8, 0.2)), "percentile").safe_speed * 3.6 == pytest.approx(10.0)


def test_cli_reports_the_mix_the_state_of_each_seed_and_the_statistics(capsys):
    code = main(["sweep", "x.toml", "--speeds", "5,10,15,20,25", "--states", "new-new", "--workers", "1",
                 "--evaluator", FRICTION, "--seeds", "20", "--friction-states", "dry,wet",
                 "--friction-shares", "0.9,0.1", "--json"])
    out = capsys.readouterr()
    assert code == 0, out.err
    doc = json.loads(out.out)
    assert doc["friction"] == {"states": ["dry", "wet"], "shares": [0.9, 0.1]}
    block = doc["states"]["new-new"]
    assert block["friction_counts"] == {"dry": 19, "wet": 1}
    assert block["decision"]["safe_speed_kmh"] == pytest.approx(10.0)
    row = block["speeds"][2]  # 15 km/h: the wet seed fails it
    assert row["seed_friction"][8] == "wet" and row["seed_friction"].count("dry") == 19
    # the worst-seed rule still reports the maximum and the 95th percentile with its interval
    st = row["statistics"]["q_over_p_over_limit_s"]
    assert st["n"] == 20 and st["q"] == 95.0
    assert st["maximum"] == pytest.approx(max(row["seed_values"]["q_over_p_over_limit_s"]))
    assert st["percentile_ci"][0] <= st["percentile"] <= st["percentile_ci"][1]


def test_each_case_runs_its_friction_state():
    """``adapters.case_scenario``: a case's named state replaces the scenario's ``[friction]`` on both rails."""
    from pathlib import Path

    from backend.physics.assessment.adapters import case_scenario
    from backend.physics.assessment.sweep import SweepCase

    yard = str(Path(__file__).resolve().parents[3] / "examples" / "zhou2023-yard.toml")
    wet = case_scenario(SweepCase(yard, 10 / 3.6, "new-new", 3, 1, "wet"))
    assert wet.friction.state == "wet"
    assert wet.friction.zones() == ((0.2, 0.25), (0.2, 0.25))  # tread, flange per rail (backend.physics.friction)
    plain = case_scenario(SweepCase(yard, 10 / 3.6, "new-new", 3, 1))
    assert plain.friction.state is None
    assert SweepCase.from_dict(SweepCase(yard, 1.0, "new-new", 3, 1, "wet").to_dict()).friction == "wet"
