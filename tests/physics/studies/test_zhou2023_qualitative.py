"""Zhou2023 yard-line study (Appl. Sci. 2023, 13, 4163, §4): the qualitative findings
our model reproduces, pinned cheaply (1 car instead of 6, speeds 10 and 25 km/h, irregularity
seed 0 of the scenario's US FRA class 5 spectrum). The full study and the findings the model
does not reproduce (Q/P and H above their limits, the over-limit duration > 15 ms at 25 km/h,
the safe speeds 20 / 15 km/h) are in docs/studies/zhou2023.md.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from backend.physics.assessment.sweep import make_request, run_sweep

YARD = Path(__file__).resolve().parents[3] / "examples" / "zhou2023-yard.toml"
SPEEDS_KMH = (10.0, 25.0)

# Four 1-car yard runs take ~20 s compiled and hours interpreted; the kernels' interpreted
# equivalence is the solver tests' job, so the study is skipped under NUMBA_DISABLE_JIT=1.
pytestmark = pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT", "0") == "1",
                                reason="study runs the compiled dynamics engine (hours when interpreted)")


@pytest.fixture(scope="module")
def study():
    """new-new, new-worn and worn-worn at 10 and 25 km/h, 1 car, seed 0: {state: {speed_kmh: summary}}."""
    from backend.physics.scenario import load_scenario

    req = make_request(load_scenario(YARD), [v / 3.6 for v in SPEEDS_KMH],
                       states=["new-new", "new-worn", "worn-worn"], seeds=[0], profile="zhou2023", cars=1)
    res = run_sweep(req, max_workers=1)
    return {s: {round(v * 3.6): res.summaries[s][v] for v in req.speeds} for s in req.states}, res


def test_unloading_rate_falls_with_speed_and_stays_within_limit(study):
    """Zhou2023 §4.1 (Fig. 15b): the wheel unloading rate decreases as the speed decreases and
    is within 0.6 (GB/T 14894-2005) below 25 km/h. Ours (docs/studies/zhou2023.md, 6 cars):
    0.19 at 10 km/h -> 0.34 at 25 km/h. Asserted: at least 0.05 lower at 10 than at 25 km/h,
    both <= 0.6."""
    s, _ = study
    low, high = s["new-new"][10]["max_unloading"], s["new-new"][25]["max_unloading"]
    assert high <= 0.6 and low <= 0.6
    assert high - low >= 0.05


def test_q_over_p_changes_little_with_speed(study):
    """Zhou2023 §4.1 (Fig. 15a): 'the changes in the derailment coefficient ... with the
    decrease in the speed are small' (new wheel / new rail). Asserted: max Q/P at 10 and
    25 km/h within 20 % of each other (ours: 0.59 / 0.63 with 6 cars)."""
    s, _ = study
    a, b = s["new-new"][10]["max_q_over_p"], s["new-new"][25]["max_q_over_p"]
    assert a > 0.2 and b > 0.2  # flange contact in the R 65 m curves, not a tread-only run
    assert abs(a - b) / max(a, b) <= 0.20


def test_worn_rail_raises_q_over_p(study):
    """Zhou2023 §4.2 (Figs. 15b, 20): the worn rail reduces safety against the new rail (new
    wheel). Ours: max Q/P higher on the measured worn rail at both speeds (6 cars: +0.05 to
    +0.14). Asserted: worn-rail Q/P >= new-rail Q/P + 0.02 at 10 km/h and not lower at 25 km/h."""
    s, _ = study
    assert s["new-worn"][10]["max_q_over_p"] >= s["new-new"][10]["max_q_over_p"] + 0.02
    assert s["new-worn"][25]["max_q_over_p"] >= s["new-new"][25]["max_q_over_p"] - 1e-9


def test_axle_lateral_force_below_the_limit_unlike_zhou2023(study):
    """Not reproduced, pinned so a model change shows up: Zhou2023 §4.1 finds H above
    15 + P0/3 = 55 kN at every speed; our axle lateral force stays below it (6 cars: 27-39 kN,
    docs/studies/zhou2023.md says why). Asserted: 15-55 kN at both speeds, P0 = 120.2 kN."""
    s, _ = study
    for v in SPEEDS_KMH:
        row = s["new-new"][round(v)]
        assert row["axle_lateral_force_limit"] == pytest.approx(15e3 + 120172.5 / 3, rel=1e-6)
        assert 15e3 <= row["max_axle_lateral_force"] <= row["axle_lateral_force_limit"]


@pytest.fixture(scope="module")
def worn_rail_seeds():
    """new-worn and worn-worn at 10 and 25 km/h, 1 car, worst of seeds 0-9: {state: {speed_kmh: summary}}."""
    from backend.physics.scenario import load_scenario

    req = make_request(load_scenario(YARD), [v / 3.6 for v in SPEEDS_KMH],
                       states=["new-worn", "worn-worn"], seeds=list(range(10)), profile="zhou2023", cars=1)
    res = run_sweep(req, max_workers=1)
    return {s: {round(v * 3.6): res.summaries[s][v] for v in req.speeds} for s in req.states}


def test_worn_wheel_on_worn_rail_lowers_q_over_p_against_new_wheel(worn_rail_seeds):
    """Zhou2023 §4.3 (Figs. 18, 19): with the worn wheel on the worn rail the derailment coefficient
    is within its limit and lower than with the new wheel on the worn rail — the larger
    rolling-radius difference of the worn pair helps curving. Ours (measured Car7422 wheel on the
    measured worn rail, 1 car, worst of seeds 0-9, dynamics model 5): 0.630 / 0.692 against
    0.761 / 0.815 at 10 and 25 km/h. Seed by seed the pairs are not separated (seed 6: 0.622
    against 0.603 at 10 km/h), and the worst of three seeds by less (seeds 0-2: 0.630 / 0.692
    against 0.756 / 0.739, and 0.016 apart at 25 km/h on other realisations), so the claim
    is taken as the decision takes it, on the worst of many seeds. Asserted: at least 0.05 lower at
    both speeds, and below 0.8."""
    s = worn_rail_seeds
    for v in SPEEDS_KMH:
        worn, new_wheel = s["worn-worn"][round(v)]["max_q_over_p"], s["new-worn"][round(v)]["max_q_over_p"]
        assert worn <= new_wheel - 0.05 and worn < 0.8
