"""Work per request is bounded at submission (issue 19 item 4), on both stacks: every cost field
is checked before the 202 (a 422 naming the field, no job row), a job estimated over the per-job
CPU budget is refused with the estimate, the budget and the setting, and an engineer key's
queued + running jobs are capped (429 with Retry-After)."""

from __future__ import annotations

import copy
import uuid
from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select, update

from backend.main import create_app

PROBLEM = "application/problem+json"
#: A test-sized simulation (as in tests/service): ~5 m of the yard line, 1 car, a few seconds.
YARD = {
    "name": "bounds-yard", "cars": 1, "line": {"name": "zhou2023-yard", "start_chainage_m": 25.0,
                                               "end_chainage_m": 30.5},
    "irregularity": {"kind": "none"}, "speed": {"constant_kmh": 15.0}, "solver": {"record_rate_hz": 50.0},
}
QUOTA = 2
BUDGET_S = 600.0


@pytest.fixture(scope="module")
def keyed(db_settings: Any) -> Iterator[tuple[TestClient, dict[str, dict[str, str]], Any]]:
    """The app with API keys on (an engineer and an admin key of this module), a queue no worker
    reads, a quota of 2 jobs per engineer key and a budget of 600 CPU seconds."""
    from backend.auth import service
    from backend.auth.models import ApiKey
    from backend.jobs.models import Job

    tag = uuid.uuid4().hex[:8]
    settings = db_settings.model_copy(update={"queue": f"bounds-unconsumed-{tag}", "max_active_jobs_per_key": QUOTA,
                                              "max_job_cpu_s": BUDGET_S})
    app = create_app(settings)
    keys = {}
    with app.state.session_factory() as session:
        for role in ("engineer", "admin"):
            _, plain = service.create_key(session, name=f"bounds-{role}-{tag}", role=role, created_by="test")
            keys[role] = {"X-API-Key": plain}
        session.commit()
    with TestClient(app) as client:
        yield client, keys, app
    with app.state.session_factory() as session:
        names = [f"bounds-{role}-{tag}" for role in ("engineer", "admin")]
        actors = [f"{name}#{key_id}" for name, key_id in session.execute(
            select(ApiKey.name, ApiKey.id).where(ApiKey.name.in_(names)))]
        session.execute(update(Job).where(Job.created_by.in_(actors), Job.status.in_(["queued", "running"]))
                        .values(status="cancelled", stage="cancelled"))
        for row in session.scalars(select(ApiKey).where(ApiKey.name.in_(names))):
            session.delete(row)
        session.commit()
    app.state.engine.dispose()


def _jobs(app: Any) -> int:
    from backend.jobs.models import Job

    with app.state.session_factory() as session:
        return int(session.scalar(select(func.count()).select_from(Job)) or 0)


def _scenario(**changes: Any) -> dict[str, Any]:
    doc = copy.deepcopy(YARD)
    for key, value in changes.items():
        doc[key] = {**doc.get(key, {}), **value} if isinstance(value, dict) else value
    return {"scenario": {"scenario": doc}}


def _refused(keyed: Any, path: str, body: dict[str, Any], *fields: str) -> dict[str, Any]:
    client, keys, app = keyed
    before = _jobs(app)
    response = client.post(path, json=body, headers=keys["engineer"])
    assert response.status_code == 422, response.text
    assert response.headers["content-type"].startswith(PROBLEM)
    for name in fields:
        assert name in response.text, (name, response.text)
    assert _jobs(app) == before
    return response.json()


def test_a_time_step_of_1e_7_s_is_refused_naming_the_field(keyed) -> None:
    _refused(keyed, "/api/v1/simulations", _scenario(solver={"time_step_s": 1e-7}), "time_step_s")


def test_records_over_the_limit_are_refused_naming_the_record_rate(keyed) -> None:
    """6 cars at 20 kHz with every channel over the yard line: ~27 GiB of records."""
    body = _scenario(cars=6, line={"name": "zhou2023-yard"}, speed={"constant_kmh": 25.0},
                     solver={"record_rate_hz": 20000.0, "time_step_s": 5e-5},
                     channels=["wheels", "contact_points", "wheelsets", "bodies", "lim", "couplers", "state"])
    body["scenario"]["scenario"]["line"] = {"name": "zhou2023-yard"}
    _refused(keyed, "/api/v1/simulations", body, "record_rate_hz", "GiB")


def test_a_run_over_an_hour_of_simulated_time_is_refused(keyed) -> None:
    body = _scenario(speed={"constant_kmh": 0.01})
    body["scenario"]["scenario"]["line"] = {"name": "zhou2023-yard"}
    _refused(keyed, "/api/v1/simulations", body, "speed", "3600")


def test_a_sweep_of_2400_cases_is_refused(keyed) -> None:
    body = {**_scenario(), "speeds_kmh": [5.0 + i for i in range(40)], "states": ["new-new", "new-worn", "worn-worn"],
            "seeds": list(range(20))}
    _refused(keyed, "/api/v1/sweeps", body, "speeds_kmh", "2400 cases")


def test_a_forecast_of_10_8_mileage_steps_is_refused(keyed) -> None:
    body = {**_scenario(), "to_km": 1e6, "step_km": 0.01, "depth_step_mm": 0, "synthetic": True}
    _refused(keyed, "/api/v1/forecasts", body, "step_km", "100,000,000")


def test_a_job_over_the_cpu_budget_is_refused_with_the_estimate_and_the_setting(keyed) -> None:
    """6 cars at 5 km/h over the whole yard line at 1e-5 s: ~2e7 steps, ~1600 CPU s > 600 s."""
    body = _scenario(cars=6, speed={"constant_kmh": 5.0}, solver={"time_step_s": 1e-5})
    body["scenario"]["scenario"]["line"] = {"name": "zhou2023-yard"}
    problem = _refused(keyed, "/api/v1/simulations", body, "RAILWEAR_MAX_JOB_CPU_S")
    assert problem["budget_cpu_s"] == BUDGET_S and problem["estimate_cpu_s"] > BUDGET_S
    assert f"{problem['estimate_cpu_s']:,.0f}" in problem["detail"]


def test_a_flexible_track_run_with_the_rails_velocities_is_estimated_at_its_own_step(keyed) -> None:
    """The flexible track with the rails' velocities in the creepages: with the explicit creep
    treatment it steps at ≈ 8e-7 s at 10 km/h (their creep damping, docs/track.md) and costs 2 times
    the lumped track per step, so the whole yard line at 10 km/h, 1 car, ≈ 8e7 steps, ≈ 1 900 CPU s,
    is over a 600 s budget; with the implicit treatment ("auto" takes it) it steps at the flexible
    track's 7e-5 s at 2 × 2.5 times the lumped cost, ≈ 1e6 steps, ≈ 55 CPU s, and is accepted, as is the
    same run on the lumped track (≈ 3e5 steps, ≈ 6 CPU s)."""
    client, keys, _ = keyed
    lumped = _scenario(speed={"constant_kmh": 10.0})
    lumped["scenario"]["scenario"]["line"] = {"name": "zhou2023-yard"}
    assert client.post("/api/v1/simulations", json=lumped, headers=keys["admin"]).status_code == 202
    body = _scenario(speed={"constant_kmh": 10.0}, track={"model": "flexible"},
                     solver={"rail_velocity_in_creepage": True, "creep_damping": "explicit"})
    body["scenario"]["scenario"]["line"] = {"name": "zhou2023-yard"}
    problem = _refused(keyed, "/api/v1/simulations", body, "RAILWEAR_MAX_JOB_CPU_S", "flexible track")
    assert 1200 < problem["estimate_cpu_s"] < 3000
    body["scenario"]["scenario"]["solver"]["creep_damping"] = "auto"
    assert client.post("/api/v1/simulations", json=body, headers=keys["admin"]).status_code == 202


def test_an_engineer_key_over_its_job_quota_gets_429_and_an_admin_key_does_not(keyed) -> None:
    from backend.jobs import service as jobs

    client, keys, app = keyed
    with app.state.session_factory() as session:
        name = client.get("/api/v1/auth/me", headers=keys["engineer"]).json()["actor"]  # what its jobs record as created_by
        active = jobs.count_active(session, created_by=name)
        for _ in range(QUOTA - active):  # queued jobs of this key (no message: nothing runs them)
            job = jobs.create(session, kind="simulation", params={})
            job.created_by = name
        session.commit()
    before = _jobs(app)
    response = client.post("/api/v1/simulations", json=_scenario(), headers=keys["engineer"])
    assert response.status_code == 429, response.text
    assert response.headers["content-type"].startswith(PROBLEM)
    assert int(response.headers["retry-after"]) > 0
    problem = response.json()
    assert problem["quota"] == QUOTA and "RAILWEAR_MAX_ACTIVE_JOBS_PER_KEY" in problem["detail"]
    assert _jobs(app) == before
    admin = client.post("/api/v1/simulations", json=_scenario(), headers=keys["admin"])
    assert admin.status_code == 202, admin.text


def test_a_test_sized_simulation_is_accepted(keyed) -> None:
    client, keys, _ = keyed
    from backend.simulations import cost

    assert client.post("/api/v1/simulations", json=_scenario(), headers=keys["admin"]).status_code == 202
    assert cost.MAX_SWEEP_CASES >= 40 and cost.MAX_FORECAST_STEPS >= 90


def test_the_flexible_estimate_takes_the_explicit_step_auto_keeps_at_low_speed() -> None:
    """Without the rails' rates in the creepages, ``creep_damping = "auto"`` keeps the explicit step on
    the flexible track while the implicit one is not ``IMPLICIT_MIN_GAIN`` longer: where the creep
    damping bounds it (low speed) the step falls to 7e-5 / 1.4 = 5e-5 s, and the estimate counts those
    steps (at 25 km/h the rails' contact bound, 7e-5 s, holds). With them (the flexible track's
    default) "auto" takes the implicit treatment, which steps at its validated cap (1.4e-4 s) from
    8 km/h and in proportion to the speed below (the wheelset's creep damping bounds it at low speed:
    8.8e-5 s taken at 5 km/h), at ``RAIL_RATES_COST_FACTOR`` times the cost per step."""
    from backend.physics.scenario import scenario_from_dict
    from backend.simulations.cost import (
        FLEXIBLE_IMPLICIT_STEP_S,
        FLEXIBLE_STEP_S,
        RAIL_RATES_COST_FACTOR,
        RUN_SETUP_CPU_S,
        run_estimate,
    )

    sc = scenario_from_dict({"line": {"name": "zhou2023-yard"}, "track": {"model": "flexible"},
                             "speed": {"constant_kmh": 25.0}, "solver": {"rail_velocity_in_creepage": False}})
    fast = run_estimate(sc, (0.0, 150.0), cars=1, speed_kmh=25.0)
    slow = run_estimate(sc, (0.0, 150.0), cars=1, speed_kmh=6.0)
    assert f"of {FLEXIBLE_STEP_S:.3g} s" in fast.detail
    assert "of 5e-05 s" in slow.detail
    rates = scenario_from_dict({"line": {"name": "zhou2023-yard"}, "track": {"model": "flexible"},
                                "speed": {"constant_kmh": 25.0}})
    for v, without, step in ((25.0, fast, f"{FLEXIBLE_IMPLICIT_STEP_S:.3g}"), (5.0, None, "8.75e-05")):
        with_rates = run_estimate(rates, (0.0, 150.0), cars=1, speed_kmh=v)
        assert f"of {step} s" in with_rates.detail
        if without is None:
            continue
        steps = float(with_rates.detail.split(" steps")[0].replace(",", ""))
        steps_without = float(without.detail.split(" steps")[0].replace(",", ""))
        assert (with_rates.cpu_s - RUN_SETUP_CPU_S) / steps == pytest.approx(
            RAIL_RATES_COST_FACTOR * (without.cpu_s - RUN_SETUP_CPU_S) / steps_without, rel=1e-9)
