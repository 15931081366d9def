"""``railwear sweep`` with the statistical decision options on constructed evaluators."""

import json

import pytest

from backend.cli import main

CURVE = "assessment_fakes:curve_evaluator"
DRIFT = "assessment_fakes:drift_evaluator"


def _sweep(argv, capsys):
    code = main(["sweep", "x.toml", "--speeds", "5,10,15,20,25", "--states", "new-new", "--workers", "1", *argv])
    out = capsys.readouterr()
    return code, out


def test_statistical_flags_json(capsys):
    code, out = _sweep(["--evaluator", CURVE, "--seeds", "2", "--seed-start", "10", "--percentile", "95",
                        "--resolve-kmh", "1", "--json"], capsys)
    assert code == 0, out.err
    d = json.loads(out.out)["states"]["new-new"]["decision"]
    assert d["safe_speed_kmh"] == pytest.approx(17.0)
    assert d["first_failing_speed_kmh"] == pytest.approx(18.0)
    assert d["governing_criterion"] == "q_over_p_over_limit_s"
    assert (d["statistic"], d["percentile"], d["seeds"], d["resolved"]) == ("percentile", 95.0, 4, True)
    assert d["sensitivity"] == []
    assert [s["seeds"] for s in d["seed_sets"]] == [[10, 11], [12, 13]]
    assert d["statement"] == "safe up to 17 km/h (95th percentile of 4 seeds)"
    rows = json.loads(out.out)["states"]["new-new"]["speeds"]
    assert [r["speed_kmh"] for r in rows] == pytest.approx([5, 10, 15, 17, 18, 20, 25])
    assert rows[3]["statistics"]["q_over_p_over_limit_s"]["n"] == 4


def test_unresolved_decision_in_table_and_json(capsys):
    code, out = _sweep(["--evaluator", DRIFT, "--percentile", "95", "--max-seeds", "2", "--json"], capsys)
    assert code == 0, out.err
    d = json.loads(out.out)["states"]["new-new"]["decision"]
    assert d["resolved"] is False and d["safe_speed_kmh"] is None
    assert "did not settle" in d["unresolved_reason"]
    code, out = _sweep(["--evaluator", DRIFT, "--percentile", "95", "--max-seeds", "2"], capsys)
    assert code == 0
    assert "decision: not resolved (95th percentile of 4 seeds): the sequential seed rule did not settle" in out.out
    assert "safe speed not resolved (see the decision)" in out.out and "safe speed none" not in out.out


def test_sequential_rule_on_the_worst_of_seeds(capsys):
    """--sequential without --percentile: the profile's own statistic (the maximum) over two disjoint
    seed sets; the drifting evaluator's sets never agree, so the decision is not resolved."""
    code, out = _sweep(["--evaluator", DRIFT, "--sequential", "--max-seeds", "2", "--json"], capsys)
    assert code == 0, out.err
    d = json.loads(out.out)["states"]["new-new"]["decision"]
    assert (d["statistic"], d["percentile"], d["resolved"], d["safe_speed_kmh"]) == ("maximum", None, False, None)
    assert "did not settle" in d["unresolved_reason"]
    code, out = _sweep(["--evaluator", CURVE, "--seeds", "2", "--sequential", "--json"], capsys)
    assert code == 0, out.err
    d = json.loads(out.out)["states"]["new-new"]["decision"]
    assert (d["statistic"], d["resolved"], d["seeds"]) == ("maximum", True, 4)
    assert [s["seeds"] for s in d["seed_sets"]] == [[0, 1], [2, 3]]


def test_default_is_worst_of_seeds(capsys):
    code, out = _sweep(["--evaluator", CURVE, "--seeds", "3", "--json"], capsys)
    assert code == 0
    d = json.loads(out.out)["states"]["new-new"]["decision"]
    assert (d["statistic"], d["percentile"], d["seeds"], d["resolved"]) == ("maximum", None, 3, None)
    assert d["safe_speed_kmh"] == pytest.approx(15.0) and d["seed_sets"] == []
    assert d["statement"] == "safe up to 15 km/h (maximum of 3 seeds)"


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--percentile", "0"], "--percentile must be in (0, 100]"),
        (["--percentile", "100.5"], "--percentile must be in (0, 100]"),
        (["--percentile", "nan"], "--percentile must be in (0, 100]"),
        (["--resolve-kmh", "0"], "--resolve-kmh must be a number > 0"),
        (["--seed-start", "-1"], "--seed-start must be >= 0"),
        (["--seeds", "0", "--seed-start", "5"], "seeds must be >= 1"),
        (["--percentile", "95", "--seeds", "4", "--max-seeds", "2"], "--max-seeds (2) must be >= --seeds (4)"),
        (["--max-seeds", "8"], "give --sequential or --percentile too"),
        (["--friction-states", "icy"], "--friction-states: unknown friction state 'icy'; accepted: dry, wet, lubricated"),
        (["--friction-states", "dry,dry"], "--friction-states: repeated friction state"),
        (["--friction-states", "dry,wet", "--friction-shares", "0.9"], "--friction-shares: 1 share(s) for 2"),
        (["--friction-states", "dry,wet", "--friction-shares", "0.9,x"], "--friction-shares: share #2 'x'"),
        (["--friction-states", "dry,wet", "--friction-shares", "0.5,0.6"], "--friction-shares: the shares must sum to 1"),
        (["--friction-shares", "1"], "--friction-shares: give the friction states"),
    ],
)
def test_bad_statistical_options_exit_2(argv, message, capsys):
    code, out = _sweep(["--evaluator", CURVE, *argv], capsys)
    assert code == 2
    assert message in out.err
