"""``POST /api/v1/sweeps`` with the statistical decision options: bad requests are a 422 naming the
field before any job row; a good one stores the seed list and the decision rule the worker applies."""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from typing import Any

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from backend.main import create_app

YARD = {
    "name": "stat-yard", "cars": 1, "line": {"name": "zhou2023-yard", "start_chainage_m": 25.0, "end_chainage_m": 30.5},
    "irregularity": {"kind": "none"}, "speed": {"constant_kmh": 15.0}, "solver": {"record_rate_hz": 50.0},
}


@pytest.fixture(scope="module")
def app_client(db_settings: Any) -> Iterator[tuple[TestClient, Any]]:
    """The app on both stacks with a queue no worker reads (an accepted job stays queued)."""
    settings = db_settings.model_copy(update={"queue": f"stat-unconsumed-{uuid.uuid4().hex[:8]}"})
    app = create_app(settings)
    with TestClient(app) as client:
        yield client, app
    app.state.engine.dispose()


def _count(app: Any, model: Any) -> int:
    with app.state.session_factory() as session:
        return int(session.scalar(select(func.count()).select_from(model)) or 0)


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        ({"seed_count": 0}, "seed_count"),
        ({"seeds": []}, "seeds"),
        ({"percentile": 0}, "percentile"),
        ({"percentile": 100.5}, "percentile"),
        ({"percentile": -5}, "percentile"),
        ({"seed_start": -1}, "seed_start"),
        ({"resolve_kmh": 0}, "resolve_kmh"),
        ({"resolve_kmh": 25}, "resolve_kmh"),
        ({"max_seeds": 8}, "max_seeds"),
        ({"seed_count": 4, "sequential": True, "max_seeds": 2}, "max_seeds"),
        ({"seeds": [0, 1], "seed_count": 2}, "seed_count"),
        ({"seed_count": 0, "seed_start": 5}, "seed_count"),
        ({"friction_states": ["icy"]}, "friction_states"),
        ({"friction_states": []}, "friction_states"),
        ({"friction_states": ["dry", "dry"]}, "friction_states"),
        ({"friction_shares": [1.0]}, "friction_shares"),
        ({"friction_states": ["dry", "wet"], "friction_shares": [0.9]}, "friction_shares"),
        ({"friction_states": ["dry", "wet"], "friction_shares": [0.9, 0.2]}, "friction_shares"),
        ({"friction_states": ["dry", "wet"], "friction_shares": [1.0, 0.0]}, "friction_shares"),
    ],
)
def test_bad_statistical_options_are_a_422_naming_the_field(app_client, extra, field) -> None:
    from backend.jobs.models import Job

    client, app = app_client
    before = _count(app, Job)
    r = client.post("/api/v1/sweeps", json={"scenario": {"scenario": YARD}, "speeds_kmh": [10.0], **extra})
    assert r.status_code == 422, r.text
    assert r.headers["content-type"].startswith("application/problem+json")
    assert field in r.text
    assert _count(app, Job) == before


def test_seed_count_and_percentile_become_the_seed_list_and_the_decision_rule(app_client) -> None:
    from backend.decisions.models import Sweep

    client, app = app_client
    r = client.post("/api/v1/sweeps", json={"scenario": {"scenario": YARD}, "speeds_kmh": [10.0, 15.0], "seed_count": 3,
                                            "seed_start": 7, "percentile": 90})
    assert r.status_code == 202, r.text
    with app.state.session_factory() as session:
        sweep = session.scalars(select(Sweep).order_by(Sweep.id.desc())).first()
        assert list(sweep.seeds) == [7, 8, 9]
        assert sweep.overrides == {"decision_statistic": "percentile", "decision_percentile": 90.0}
        # the worker builds its request from the row: the profile carries the rule
        from backend.physics.assessment.sweep import make_request

        req = make_request("yard", [v / 3.6 for v in sweep.speeds_kmh], seeds=list(sweep.seeds),
                           profile=sweep.profile, overrides=sweep.overrides)
        assert (req.profile.decision_statistic, req.profile.decision_percentile) == ("percentile", 90.0)


def test_friction_states_are_the_friction_of_the_cases_and_in_the_digest(app_client) -> None:
    """The request's friction states (``friction_states``, ``friction_shares``) give each case its seed's
    state (``FrictionMix.state_of``) in the worker's request, and enter the decision's inputs digest."""
    from backend.decisions.models import Sweep
    from backend.decisions.tasks import _request
    from backend.jobs.models import Job
    from backend.simulations.models import ScenarioRow
    from backend.simulations.service import scenario_dict

    client, app = app_client
    digests = []
    bodies = ({}, {"friction_states": ["wet"]}, {"friction_states": ["dry", "wet"], "friction_shares": [0.75, 0.25]})
    for body in bodies:
        r = client.post("/api/v1/sweeps", json={"scenario": {"scenario": YARD}, "speeds_kmh": [10.0],
                                                "seed_count": 8, **body})
        assert r.status_code == 202, r.text
        with app.state.session_factory() as session:
            sweep = session.scalars(select(Sweep).order_by(Sweep.id.desc())).first()
            job = session.get(Job, sweep.job_id)
            row = session.get(ScenarioRow, sweep.scenario_id)
            doc = scenario_dict(session, row, app.state.settings.data_dir)
            request = _request(sweep, doc, job.params)
            digests.append(sweep.inputs_digest)
            frictions = [c.friction for c in request.cases()]
            if not body:
                assert frictions == [None] * 8
            elif len(body["friction_states"]) == 1:
                assert frictions == ["wet"] * 8
            else:
                assert frictions == [request.friction.state_of(sd) for sd in range(8)]
                assert set(frictions) == {"dry", "wet"} and frictions.count("wet") in (1, 2, 3)
                assert job.params["friction_shares"] == [0.75, 0.25]
    assert len(set(digests)) == 3
