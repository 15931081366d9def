"""The hourly decision check (``schedule.recompute_decisions``) submits a line's changed inputs once
while that sweep is at work, and gives up after ``MAX_AUTOMATIC_FAILURES`` failed sweeps of the
same inputs. Both databases; no worker."""

from __future__ import annotations

import uuid

from backend.decisions import scheduled as decisions_scheduled
from backend.decisions.models import Sweep
from backend.jobs import service as jobs
from backend.jobs.models import Job
from backend.simulations.models import ScenarioRow
from tests.upkeep_support import scenario_row


def _decided_sweep(session, line: str, scenario: ScenarioRow) -> Sweep:
    job = Job(kind="sweep", status="succeeded", params={})
    session.add(job)
    session.flush()
    sweep = Sweep(job_id=job.id, scenario_id=scenario.id, line_name=line, speeds_kmh=[10.0], states=["new-new"],
                  seeds=[0], status="decided", inputs_digest="stale-digest-of-earlier-inputs")
    session.add(sweep)
    session.commit()
    return sweep


def test_changed_inputs_are_submitted_once_and_failures_end_the_retries(db_session, monkeypatch):
    line = f"upkeep-{uuid.uuid4().hex[:8]}"
    sc = scenario_row(db_session)
    decided = _decided_sweep(db_session, line, sc)
    monkeypatch.setattr(decisions_scheduled, "inputs_digest", lambda doc, sweep, friction=None: "digest-now")
    monkeypatch.setattr(decisions_scheduled, "scenario_dict", lambda session, row, data_dir: {})
    submitted: list[Sweep] = []

    def fake_submit(session, celery, settings, *, scenario_row, params, trigger, created_by):
        job = Job(kind="sweep", status="queued", params=params)
        session.add(job)
        session.flush()
        sweep = Sweep(job_id=job.id, scenario_id=scenario_row.id, line_name=line, speeds_kmh=params["speeds_kmh"],
                      states=params["states"], seeds=params["seeds"], trigger=trigger, created_by=created_by,
                      inputs_digest="digest-now")
        session.add(sweep)
        session.commit()
        submitted.append(sweep)
        return job

    monkeypatch.setattr(decisions_scheduled, "submit_sweep_job", fake_submit)
    assert decisions_scheduled._recompute_line(db_session, None, line, decided.id) is not None
    # the next hourly checks, while that sweep is queued and then running: nothing more
    assert decisions_scheduled._recompute_line(db_session, None, line, decided.id) is None
    db_session.get(Job, submitted[-1].job_id).status = "running"
    db_session.commit()
    assert decisions_scheduled._recompute_line(db_session, None, line, decided.id) is None
    assert len(submitted) == 1
    # it fails: retried, up to MAX_AUTOMATIC_FAILURES failures of the same inputs
    for _ in range(jobs.MAX_AUTOMATIC_FAILURES):
        db_session.get(Job, submitted[-1].job_id).status = "failed"
        submitted[-1].status = "failed"
        db_session.commit()
        decisions_scheduled._recompute_line(db_session, None, line, decided.id)
    assert len(submitted) == jobs.MAX_AUTOMATIC_FAILURES
    assert db_session.get(Job, submitted[-1].job_id).status == "failed"  # the last one was not retried
