"""The decisions' beat job: ``schedule.recompute_decisions`` re-runs the latest sweep of each line
whose inputs (the materialised scenario, e.g. an updated stored line) no longer match its digest,
unless a sweep of those inputs is still queued or running, or has failed
``MAX_AUTOMATIC_FAILURES`` times (:mod:`backend.jobs.service`). One line that cannot be
submitted does not stop the others. Its jobs record the trigger ``inputs changed``.
"""

from __future__ import annotations

import logging
from typing import Any

from celery import shared_task
from sqlalchemy import func, select

from backend.config import get_settings
from backend.decisions.models import Sweep
from backend.decisions.service import friction_params, inputs_digest, submit_sweep_job
from backend.jobs import service as jobs
from backend.jobs.models import Job
from backend.simulations.models import ScenarioRow
from backend.simulations.service import scenario_dict
from worker.jobs import factory_of

log = logging.getLogger(__name__)


@shared_task(bind=True, name="schedule.recompute_decisions", ignore_result=True)
def recompute_decisions(self: Any) -> dict[str, Any]:
    """Re-run the latest decided sweep of each line whose inputs changed since (see the module
    docstring for when a line is left alone)."""
    submitted, errors = [], []
    with factory_of(self)() as session:
        latest = session.execute(select(Sweep.line_name, func.max(Sweep.id)).where(Sweep.status == "decided")
                                 .group_by(Sweep.line_name)).all()
        for line_name, sweep_id in latest:
            try:
                job_id = _recompute_line(session, self.app, line_name, sweep_id)
            except Exception as exc:  # one line that cannot be submitted does not stop the others
                session.rollback()
                log.exception("decision of line %s not recomputed", line_name)
                errors.append({"line": line_name, "error": f"{type(exc).__name__}: {exc}"})
                continue
            if job_id is not None:
                submitted.append(job_id)
    return {"submitted": submitted, "errors": errors}


def _recompute_line(session: Any, celery: Any, line_name: str | None, sweep_id: int) -> str | None:
    sweep = session.get(Sweep, sweep_id)
    row = session.get(ScenarioRow, sweep.scenario_id) if sweep and sweep.scenario_id else None
    if row is None:
        return None
    decided_job = session.get(Job, sweep.job_id) if sweep.job_id else None
    friction = friction_params(decided_job.params if decided_job is not None else None)
    digest = inputs_digest(scenario_dict(session, row, get_settings().data_dir), sweep, friction)
    if digest == sweep.inputs_digest:
        return None
    # sweeps of the same inputs since the decision: one still at work is the re-run already
    later = session.execute(select(Sweep.status, Job.status, Job.error).join(Job, Job.id == Sweep.job_id, isouter=True)
                            .where(Sweep.line_name == line_name, Sweep.id > sweep.id,
                                   Sweep.inputs_digest == digest)).all()
    if any(job_status in jobs.PENDING for _, job_status, _ in later):
        return None
    failures = sum(1 for _, job_status, error in later if jobs.counted_failure(job_status, error))
    if failures >= jobs.MAX_AUTOMATIC_FAILURES:
        log.warning("line %s: %d sweeps of its changed inputs failed; not retried until the inputs change",
                    line_name, failures)
        return None
    job = submit_sweep_job(session, celery, get_settings(), scenario_row=row,
                           params={"speeds_kmh": sweep.speeds_kmh, "states": sweep.states,
                                   "seeds": sweep.seeds, "profile": sweep.profile,
                                   "overrides": sweep.overrides, "cars": sweep.cars, **friction},
                           trigger="inputs changed", created_by="schedule")
    return job.id
