"""Sweep runner with a fake evaluator: request validation, parallel execution, decisions per state."""

import json
import os

import pytest
from assessment_fakes import failing_evaluator, fake_evaluator, pid_evaluator

from backend.physics.assessment import SweepRequestError
from backend.physics.assessment.sweep import WEAR_STATES, collect, make_request, run_sweep

KMH = 1 / 3.6
SPEEDS = [v * KMH for v in (5, 10, 15, 20, 25)]
STATES = ("new-new", "new-worn", "worn-worn")


def test_serial_sweep_decisions_follow_constructed_durations():
    """Constructed Zhou2023 §4 pattern: new/new safe at 20 km/h, new wheel/worn rail at 15, worn/worn at 25.

    Governing criterion at the first failing speed: the Q/P over-limit duration, on car 3 axle 1 left.
    """
    req = make_request("yard", SPEEDS, states=STATES, seeds=1)
    res = run_sweep(req, fake_evaluator, max_workers=1)
    assert res.decisions["new-new"].safe_speed == pytest.approx(20 * KMH)
    assert res.decisions["new-worn"].safe_speed == pytest.approx(15 * KMH)
    assert res.decisions["worn-worn"].safe_speed == pytest.approx(25 * KMH)
    gov = res.decisions["new-new"]
    assert gov.governing_criterion == "q_over_p_over_limit_s"
    assert (gov.location["car"], gov.location["axle"], gov.location["side"]) == (3, 1, "left")
    assert res.wear["new-worn"]["safe_speed_change"] == pytest.approx(-5 * KMH)
    out = res.to_dict()
    json.dumps(out)  # JSON-ready
    row = out["states"]["new-new"]["speeds"][4]
    assert row["speed_kmh"] == pytest.approx(25.0)
    for key in ("max_q_over_p", "q_over_p_over_limit_s", "max_unloading", "max_axle_lateral_force_kN",
                "axle_lateral_force_limit_kN", "sperling_lateral", "sperling_vertical"):
        assert key in row
    assert row["q_over_p_over_limit_s"] == pytest.approx(0.024, abs=1e-9)
    assert row["axle_lateral_force_limit_kN"] == pytest.approx(55.0)
    assert row["max_axle_lateral_force_kN"] == pytest.approx(60.0)
    assert out["states"]["new-new"]["decision"]["safe_speed_kmh"] == pytest.approx(20.0)
    assert out["states"]["new-worn"]["decision"]["governing_criterion"] == "q_over_p_over_limit_s"


def test_seeds_combine_to_worst_case():
    """Seed k lengthens the pulse by k ms: with 3 seeds, 20 km/h new/new (12 + 2 ms = 14 ms) still holds; 5 seeds (16 ms) fail it."""
    res3 = run_sweep(make_request("yard", SPEEDS, seeds=3), fake_evaluator, max_workers=1)
    assert res3.summaries["new-new"][20 * KMH]["q_over_p_over_limit_s"] == pytest.approx(0.014, abs=1e-9)
    assert res3.decisions["new-new"].safe_speed == pytest.approx(20 * KMH)
    res5 = run_sweep(make_request("yard", SPEEDS, seeds=5), fake_evaluator, max_workers=1)
    assert res5.decisions["new-new"].safe_speed == pytest.approx(15 * KMH)


def test_parallel_matches_serial_and_uses_processes():
    """ProcessPoolExecutor on the local cores gives the same decisions as the serial run."""
    req = make_request("yard", SPEEDS, states=STATES, seeds=1)
    serial = run_sweep(req, fake_evaluator, max_workers=1)
    parallel = run_sweep(req, pid_evaluator, max_workers=2)
    assert parallel.workers == 2
    for s in STATES:
        assert parallel.decisions[s].safe_speed == serial.decisions[s].safe_speed
        assert parallel.decisions[s].governing_criterion == serial.decisions[s].governing_criterion
    pids = {r.grades["pid"] for r in parallel.runs.values()}
    assert str(os.getpid()) not in pids
    assert parallel.case_time > 0 and parallel.wall_time > 0


def test_failing_case_is_named():
    req = make_request("yard", SPEEDS, seeds=1)
    with pytest.raises(SweepRequestError, match=r"state 'new-new', 15 km/h, seed 0 failed: solver diverged"):
        run_sweep(req, failing_evaluator, max_workers=1)
    with pytest.raises(SweepRequestError, match="15 km/h"):
        run_sweep(req, failing_evaluator, max_workers=2)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"speeds": []}, "no speeds"),
        ({"speeds": [5 * KMH, -10 * KMH]}, r"speed #2 is -2.77778 m/s \(-10 km/h\)"),
        ({"speeds": [0.0]}, "> 0"),
        ({"speeds": [float("nan")]}, "finite"),
        ({"speeds": ["fast"]}, "not a number"),
        ({"speeds": [500.0]}, "largest accepted"),
        ({"speeds": [5 * KMH, 5 * KMH]}, "duplicate speeds"),
        ({"states": ("new-new", "half-worn")}, r"unknown wear state 'half-worn'; accepted: new-new, new-worn, worn-worn"),
        ({"states": ()}, "no wear state"),
        ({"profile": "uic518"}, r"unknown assessment profile 'uic518'"),
        ({"overrides": {"max_q_over_p.limit": -1}}, "limit"),
        ({"seeds": 0}, "seeds must be >= 1"),
        ({"seeds": [1, -2]}, "integers >= 0"),
        ({"cars": 0}, "cars must be an integer >= 1"),
    ],
)
def test_bad_requests(kwargs, message):
    """Issue 7 'Done when' 4: no speeds, negative speed, unknown profile or state → clear errors."""
    args = {"speeds": SPEEDS} | kwargs
    speeds = args.pop("speeds")
    with pytest.raises(SweepRequestError, match=message):
        make_request("yard", speeds, **args)


def test_extra_states_and_sorting():
    req = make_request("yard", [20 * KMH, 5 * KMH], states=("measured-2024",), extra_states=("measured-2024",))
    assert req.speeds == (5 * KMH, 20 * KMH)
    assert set(WEAR_STATES) == {"new-new", "new-worn", "worn-worn"}
    assert len(req.cases()) == 2


def test_collect_requires_every_case():
    req = make_request("yard", SPEEDS, seeds=1)
    with pytest.raises(SweepRequestError, match="no result for 5 case"):
        collect(req, {})


def test_default_evaluator_names_a_bad_scenario():
    """The default evaluator (the dynamics engine) reports an unreadable scenario clearly."""
    from backend.physics.assessment.sweep import evaluate_case

    req = make_request("no/such/scenario.toml", [5 * KMH])
    with pytest.raises(SweepRequestError, match="scenario file not found"):
        evaluate_case(req.cases()[0], req.profile)


def test_json_transport_roundtrip():
    """Cases and assessments survive JSON (the Celery fan-out path): collect gives the same decision."""
    from backend.physics.assessment import RunAssessment
    from backend.physics.assessment.sweep import SweepCase

    req = make_request("yard.toml", SPEEDS, states=("new-new",), seeds=1)
    runs = {}
    for case in req.cases():
        wire = json.loads(json.dumps(case.to_dict()))
        back = SweepCase.from_dict(wire)
        assert back == case
        res = fake_evaluator(back, req.profile)
        runs[(case.state, case.speed, case.seed)] = RunAssessment.from_dict(json.loads(json.dumps(res.to_dict())))
    result = collect(req, runs)
    direct = run_sweep(req, fake_evaluator, max_workers=1)
    assert result.decisions["new-new"].safe_speed == direct.decisions["new-new"].safe_speed
    assert result.decisions["new-new"].governing_criterion == direct.decisions["new-new"].governing_criterion
    assert result.decisions["new-new"].margin == pytest.approx(direct.decisions["new-new"].margin)


def test_worn_state_profiles_are_shipped_and_readable():
    """Issue 7: worn states use the measured worn profiles (shared/data/profiles/measured, CONTACT, Apache-2.0)."""
    from backend.physics.assessment.sweep import wear_state
    from backend.physics.profiles import read_profile

    assert wear_state("new-new").wheel is None and wear_state("new-new").rail is None
    ww = wear_state("worn-worn")
    wheel = read_profile(ww.wheel, kind="wheel")
    rail = read_profile(ww.rail, kind="rail")
    assert wheel.kind == "wheel" and rail.kind == "rail"
    assert wear_state("new-worn").wheel is None and wear_state("new-worn").rail == ww.rail
    assert (ww.wheel.parent / "README.md").read_text().count("Apache-2.0") >= 1
    with pytest.raises(SweepRequestError, match="unknown wear state"):
        wear_state("half")


def test_a_flexible_track_without_the_rails_rates_gives_no_decision():
    """A decision the model cannot support is reported as not resolved with the reason, never as a
    speed: on the flexible track without the rails' velocities in the creepages the yard's wheel
    loads chatter at 5–20 km/h (docs/track.md), so every state's decision is unresolved and names
    the option, on the plain and the staged (sequential seed rule) path and for a scenario given
    as a mapping (the service's form). The per-speed tables keep their values; with the option on
    (set, or unset: the flexible track's default), or on the lumped track, the decisions are the
    constructed ones."""
    from backend.physics.scenario import load_scenario

    sc = load_scenario(os.path.join(os.path.dirname(__file__), "..", "..", "..", "examples", "zhou2023-yard.toml"))
    flexible = sc.model_copy(update={"track": sc.track.model_copy(update={"model": "flexible"}),
                                     "solver": sc.solver.model_copy(update={"rail_velocity_in_creepage": False})})
    with_rates = flexible.model_copy(update={"solver": sc.solver.model_copy(update={"rail_velocity_in_creepage": True})})
    unset = flexible.model_copy(update={"solver": sc.solver})  # the flexible track's default: with them
    for scenario in (flexible, flexible.model_dump(mode="json")):
        for staged in (False, True):
            res = run_sweep(make_request(scenario, SPEEDS, states=STATES, seeds=1), fake_evaluator, max_workers=1,
                            sequential=staged)
            for st in STATES:
                d = res.decisions[st]
                assert d.safe_speed is None and d.resolved is False, (st, staged)
                assert "rail_velocity_in_creepage = true" in d.unresolved_reason
                assert d.statement().startswith("not resolved")
            assert res.wear == {}
            # the staged rule runs no further seeds for a decision it cannot resolve: seed 0's 24 ms
            assert res.tables["new-new"][SPEEDS[4]]["q_over_p_over_limit_s"].value == pytest.approx(0.024, abs=1e-9)
            assert {sd for (_, _, sd) in res.runs} == {0}
    for scenario in (with_rates, unset, unset.model_dump(mode="json"), sc):
        res = run_sweep(make_request(scenario, SPEEDS, states=STATES, seeds=1), fake_evaluator, max_workers=1)
        assert res.decisions["new-new"].safe_speed == pytest.approx(20 * KMH)
        assert res.decisions["new-new"].resolved is None
