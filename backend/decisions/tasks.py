"""Speed sweeps: ``sweeps.run`` fans a Celery group of ``sweeps.case`` out (one per state, speed
and seed); the case that completes the set sends ``sweeps.decide`` (the chord's body).

The chord's join is kept in SQL instead of a Celery result backend: each case writes its run row
(unique per job/state/speed/seed) and then counts the completed rows; the one that sees the set
complete wins a conditional ``UPDATE sweep SET status='deciding' WHERE status='running'`` and
sends the decision task. This join survives a SIGKILLed worker, a re-delivered or duplicated
message and a restarted broker — the states a result-backend chord loses track of. When a case
message is lost with its worker, the reconciler (``jobs.reconcile``) re-queues the stale job and
``sweeps.run`` re-sends only the cases without a row (or the decision, when all are there).
"""

from __future__ import annotations

import importlib
import logging
from typing import Any

from celery import group, shared_task
from sqlalchemy import select

from backend.config import get_settings
from backend.decisions import service as decisions
from backend.decisions.models import Sweep
from backend.decisions.schemas import SweepParams
from backend.jobs import service as jobs
from backend.simulations import service as sims
from backend.simulations.service import load_scenario_row, scenario_dict
from worker.jobs import (
    chunk_reporter,
    error_text,
    factory_of,
    fail_job,
    finish_job,
    heartbeating,
    host_of,
    is_transient,
    job_running,
    report,
    send,
    transient_retried,
)

log = logging.getLogger(__name__)


def _sweep_of(session: Any, job_id: str) -> Sweep | None:
    return session.scalar(select(Sweep).where(Sweep.job_id == job_id))


def _request(sweep: Sweep, scenario: dict[str, Any], params: dict[str, Any] | None) -> Any:
    from backend.physics.assessment.sweep import make_request

    return make_request(scenario, [v / 3.6 for v in sweep.speeds_kmh], states=sweep.states, seeds=list(sweep.seeds),
                        profile=sweep.profile, overrides=sweep.overrides or None, cars=sweep.cars,
                        friction=decisions.sweep_friction(params))


def _evaluator(name: str | None) -> Any:
    """The engine evaluator, or (test settings only) ``module:function`` from the job params."""
    if not name:
        return None
    if get_settings().env != "test":
        raise ValueError("a custom evaluator is accepted only with RAILWEAR_ENV=test")
    module, _, attr = name.partition(":")
    return getattr(importlib.import_module(module), attr)


@shared_task(bind=True, name="sweeps.run", acks_late=True)
def run_sweep(self: Any, job_id: str) -> dict[str, Any]:
    """Claim the sweep job and send the group of cases that have no result row yet."""
    with factory_of(self)() as session:
        job = jobs.claim(session, job_id=job_id, worker_host=host_of(self), task_id=self.request.id)
        if job is None:
            return {"job_id": job_id, "skipped": "not queued"}
        sweep = _sweep_of(session, job_id)
        if sweep is None:
            fail_job(session, job_id, "the sweep row of this job is missing")
            return {"job_id": job_id, "status": "failed"}
        done = {(r.state, r.speed_kmh, r.seed) for r in decisions.done_runs(session, sweep)}
        missing = [c for c in decisions.cases(sweep) if (c["state"], c["speed_kmh"], c["seed"]) not in done]
        total = len(decisions.cases(sweep))
        report(session, job_id, len(done), total, job.started_at, f"{len(done)}/{total} cases done, {len(missing)} sent")
        if not missing:
            send(self, "sweeps.decide", job_id)
            return {"job_id": job_id, "sent": 0}
        queue = get_settings().queue
        group(sweep_case.si(job_id, c) for c in missing).apply_async(queue=queue)
        return {"job_id": job_id, "sent": len(missing)}


@shared_task(bind=True, name="sweeps.case", acks_late=True, max_retries=8)
def sweep_case(self: Any, job_id: str, case: dict[str, Any]) -> dict[str, Any]:
    """One (state, speed, seed): simulate, assess, store the run row; the last one sends the decision."""
    return _sweep_case(self, job_id, case)


@transient_retried
def _sweep_case(task: Any, job_id: str, case: dict[str, Any]) -> dict[str, Any]:
    state, speed_kmh, seed = case["state"], float(case["speed_kmh"]), int(case["seed"])
    with factory_of(task)() as session:
        job = job_running(session, job_id)
        if job is None:
            return {"skipped": "job finished or cancelled"}
        sweep = _sweep_of(session, job_id)
        if sweep is None:
            return {"skipped": "no sweep"}
        if sims.find_run(session, job_id, state, speed_kmh, seed) is None:
            row = load_scenario_row(session, sweep.scenario_id)
            scenario = scenario_dict(session, row, get_settings().data_dir)
            try:
                params = SweepParams.model_validate(job.params or {})
                request = _request(sweep, scenario, job.params)
                sc = request.case(state, speed_kmh / 3.6, seed)
                with heartbeating(task, job_id):
                    summary, channels, assessment = _evaluate(sc, request.profile, params.evaluator,
                                                              _cancel_check(task, job_id))
            except CaseCancelled:
                log.info("sweep case %s stopped: its job was cancelled", case)
                return {"skipped": "job cancelled"}
            except Exception as exc:
                if is_transient(exc):
                    raise
                error = error_text(exc, f"sweep case {case} of job {job_id} failed")
                session.rollback()
                sims.store_run(session, job_id=job_id, state=state, speed_kmh=speed_kmh, seed=seed,
                               sweep_id=sweep.id, scenario_id=sweep.scenario_id, status="failed",
                               error=error, trigger=sweep.trigger, worker_host=host_of(task))
                fail_job(session, job_id, f"sweep case state {state!r}, {speed_kmh:g} km/h, seed {seed} failed: "
                                          + error)
                sweep.status = "failed"  # its job failed: the sweep will not be decided
                session.commit()
                return {"status": "failed"}
            sims.store_run(session, job_id=job_id, state=state, speed_kmh=speed_kmh, seed=seed, summary=summary,
                           channels=channels, assessment=assessment, sweep_id=sweep.id,
                           scenario_id=sweep.scenario_id, trigger=sweep.trigger, created_by=sweep.created_by,
                           worker_host=host_of(task))
        total = len(decisions.cases(sweep))
        done = decisions.count_done(session, sweep)
        report(session, job_id, done, total, job.started_at, f"{done}/{total} cases done")
        if done >= total and decisions.elect_decider(session, sweep.id):
            send(task, "sweeps.decide", job_id)
        return {"status": "stored", "done": done, "total": total}


class CaseCancelled(Exception):
    """The sweep's job was cancelled while one of its cases ran."""


def _cancel_check(task: Any, job_id: str) -> Any:
    """An ``on_chunk`` callback that raises :class:`CaseCancelled` once the job is no longer
    queued or running (read at most every ``CHUNK_REPORT_S``)."""

    def progress(_fraction: float, _stage: str) -> None:
        with factory_of(task)() as session:
            if job_running(session, job_id) is None:
                raise CaseCancelled(job_id)

    return chunk_reporter(progress, 0.0, 1.0, "")


def _evaluate(case: Any, profile: Any, evaluator_name: str | None,
              on_chunk: Any = None) -> tuple[dict, dict, dict]:
    evaluator = _evaluator(evaluator_name)
    if evaluator is not None:
        res = evaluator(case, profile)
        return {"speed_kmh": case.speed * 3.6}, {}, res.to_dict()
    from backend.physics.assessment import assess_run
    from backend.physics.assessment.adapters import case_scenario, channels_from_engine, simulate_kwargs
    from backend.physics.solver.simulation import simulate

    scenario = case_scenario(case)
    result = simulate(scenario, on_chunk=on_chunk, **simulate_kwargs(case))
    assessment = assess_run(channels_from_engine(result), profile)
    return result.summary, result.channels, assessment.to_dict()


def _contact_jumps(scenario: Any, states: Any) -> dict[str, list[dict[str, Any]]] | None:
    """Per state, where the contact tables' point jumps from tread to flange (a conformal pair
    whose criteria depend on the table step; backend.physics.assessment.sweep.state_contact_jumps).
    Advisory: None when a state's tables cannot be built here (the decision stands)."""
    from backend.physics.assessment.sweep import state_contact_jumps

    try:
        return {st: state_contact_jumps(scenario, st) for st in states}
    except Exception:  # noqa: BLE001 - a warning must not fail the decision
        log.warning("contact check of the sweep's states failed", exc_info=True)
        return None


@shared_task(bind=True, name="sweeps.decide", acks_late=True, max_retries=8)
def decide(self: Any, job_id: str) -> dict[str, Any]:
    """The chord body: collect the cases, write criteria rows and decisions, finish the job."""
    return _decide(self, job_id)


@transient_retried
def _decide(task: Any, job_id: str) -> dict[str, Any]:
    from backend.physics.assessment.run import RunAssessment
    from backend.physics.assessment.sweep import collect
    from backend.physics.scenario import scenario_from_dict

    with factory_of(task)() as session:
        sweep = _sweep_of(session, job_id)
        if sweep is None:
            return {"skipped": "no sweep"}
        if sweep.status == "decided":  # a re-delivered or duplicated chord message
            finish_job(session, job_id, {"sweep_id": sweep.id}, f"/api/v1/sweeps/{sweep.id}")
            return {"skipped": "already decided"}
        job = job_running(session, job_id)
        if job is None:
            return {"skipped": "job finished or cancelled"}
        row = load_scenario_row(session, sweep.scenario_id)
        scenario_doc = scenario_dict(session, row, get_settings().data_dir)
        try:
            request = _request(sweep, scenario_doc, job.params)
            runs = {(r.state, r.speed_kmh / 3.6, r.seed): RunAssessment.from_dict(r.assessment or {})
                    for r in decisions.done_runs(session, sweep)}
            # match speeds exactly as the request holds them
            keyed = {}
            for c in request.cases():
                key = next((k for k in runs if k[0] == c.state and abs(k[1] - c.speed) < 1e-9 and k[2] == c.seed), None)
                if key is not None:
                    keyed[(c.state, c.speed, c.seed)] = runs[key]
            staged = decisions.staged_options(job.params)
            if staged is None:
                result = collect(request, keyed)
            else:
                from backend.physics.assessment.sweep import plan_staged

                planned = plan_staged(request, decisions.runs_by_key(request, decisions.done_runs(session, sweep)),
                                      **staged)
                if isinstance(planned, list):  # the rules need a further stage of cases
                    more = decisions.add_stage(sweep, planned)
                    session.commit()
                    group(sweep_case.si(job_id, c) for c in more).apply_async(queue=get_settings().queue)
                    return {"status": "next stage", "sent": len(more)}
                result = planned
            scenario = scenario_from_dict(scenario_doc)
            jumps = None if SweepParams.model_validate(job.params or {}).evaluator else _contact_jumps(scenario,
                                                                                                       request.states)
            changed = decisions.write_decision(session, sweep, scenario, result, contact_jumps=jumps)
            changed_ids = [d.id for d in changed]
            session.commit()
        except Exception as exc:
            if is_transient(exc):
                raise
            session.rollback()
            error = error_text(exc, f"sweep decision of job {job_id} failed")
            sweep = _sweep_of(session, job_id)
            if sweep is not None:
                sweep.status, sweep.error = "failed", error
                session.commit()
            fail_job(session, job_id, "decision failed: " + error)
            return {"status": "failed"}
        decisions_summary = {s: b["decision"] for s, b in (sweep.result or {}).get("states", {}).items()}
        finish_job(session, job_id, {"sweep_id": sweep.id, "decisions": decisions_summary},
                   f"/api/v1/sweeps/{sweep.id}")
    if changed_ids:
        decisions.notify_decision_changes(factory_of(task), task.app, get_settings().queue, sweep.id, changed_ids)
    return {"status": "decided", "sweep_id": sweep.id}
