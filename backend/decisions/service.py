"""Sweep submission (API and schedule) and bookkeeping: the sweep's cases, collecting per-case assessments into criteria rows and
speed decisions per line section and state (with the posted speed and a flag where posted > safe).
"""

from __future__ import annotations

import hashlib
import json
from typing import Any

from sqlalchemy import func, select, update
from sqlalchemy.orm import Session

from backend.api.errors import Problem
from backend.config import Settings
from backend.database import utcnow
from backend.decisions.models import SpeedDecision, Sweep, SweepCriterion
from backend.decisions.schemas import SweepCreate
from backend.demo import DEMO_TRIGGER
from backend.jobs import service as jobs
from backend.physics.names import DEFAULT_ASSESSMENT_PROFILE, DEFAULT_WEAR_STATE
from backend.simulations.models import SimulationRun


def sweep_provenance(sweep: Sweep) -> dict[str, Any]:
    """Where a sweep's decisions come from, for every page that shows one: the sweep, its line,
    wear states, cars (None: the scenario's), seeds, speeds, criteria, when it was decided and
    whether it is the demo's reduced sweep."""
    return {"sweep_id": sweep.id, "line": sweep.line_name, "states": list(sweep.states or []),
            "cars": sweep.cars, "seeds": list(sweep.seeds or []), "speeds_kmh": list(sweep.speeds_kmh or []),
            "criteria": sweep.profile, "status": sweep.status, "trigger": sweep.trigger,
            "demo": sweep.trigger == DEMO_TRIGGER, "created_at": sweep.created_at, "decided_at": sweep.decided_at}


def sweep_friction(params: dict[str, Any] | None) -> Any:
    """The sweep's friction dimension (``FrictionMix``) from its job params, or None."""
    from backend.physics.assessment.sweep import sweep_friction_mix

    p = params or {}
    return sweep_friction_mix(p.get("friction_states"), p.get("friction_shares"))


def seed_distributions(result: dict[str, Any] | None) -> dict[str, list[dict[str, Any]]]:
    """Per state and tested speed the decisive criteria's values over the decision's seeds, with their
    limit and statistics (``SweepResult.to_dict``'s ``seed_values``): what the speed-limit page
    draws per speed. A sweep decided without per-seed values gives an empty list for its state."""
    out: dict[str, list[dict[str, Any]]] = {}
    for state, block in ((result or {}).get("states") or {}).items():
        rows = []
        for row in block.get("speeds") or []:
            if "seed_values" not in row:
                continue
            crit = row.get("criteria") or {}
            rows.append({"speed_kmh": row.get("speed_kmh"), "seeds": row.get("seeds") or [],
                         "values": row["seed_values"],
                         "limits": {k: (crit.get(k) or {}).get("limit") for k in row["seed_values"]},
                         "decided": {k: (crit.get(k) or {}).get("value") for k in row["seed_values"]},
                         "statistics": row.get("statistics") or {},
                         "friction": row.get("seed_friction")})
        out[state] = rows
    return out


def cases(sweep: Sweep) -> list[dict[str, Any]]:
    """The sweep's (state, speed, seed) cases, state-major (as ``SweepRequest.cases``), then the cases
    its later stages added (:func:`add_stage`)."""
    grid = [
        {"state": s, "speed_kmh": float(v), "seed": int(seed)}
        for s in sweep.states
        for v in sweep.speeds_kmh
        for seed in sweep.seeds
    ]
    staged = [c for c in ((sweep.result or {}).get("staged_cases") or []) if c not in grid]
    return grid + staged


def staged_options(params: dict[str, Any] | None) -> dict[str, Any] | None:
    """The staged rules a sweep job asked for (``sequential``/``max_seeds``, ``resolve_kmh``) as
    :func:`backend.physics.assessment.sweep.plan_staged` keywords; None for a one-stage sweep."""
    p = params or {}
    if not p.get("sequential") and p.get("resolve_kmh") is None:
        return None
    return {"sequential": bool(p.get("sequential")), "max_seeds": p.get("max_seeds"),
            "resolve": None if p.get("resolve_kmh") is None else float(p["resolve_kmh"]) / 3.6}


def add_stage(sweep: Sweep, planned: Any) -> list[dict[str, Any]]:
    """Record a further stage's cases on the sweep (kept in ``result.staged_cases`` until it is decided)
    and set it running again; returns the new cases as task payloads."""
    new = [{"state": c.state, "speed_kmh": round(c.speed * 3.6, 9), "seed": int(c.seed)} for c in planned]
    known = (sweep.result or {}).get("staged_cases") or []
    sweep.result = {"staged_cases": known + [c for c in new if c not in known]}
    sweep.status = "running"
    return new


def runs_by_key(request: Any, done: Any) -> dict[tuple[str, float, int], Any]:
    """The done run rows' assessments keyed (state, speed [m/s], seed), a grid speed keyed exactly as
    the request holds it (the speed read back from the database may differ in its last bit)."""
    from backend.physics.assessment.run import RunAssessment

    out = {}
    for r in done:
        v = r.speed_kmh / 3.6
        v = next((s for s in request.speeds if abs(s - v) < 1e-9), v)
        out[(r.state, v, r.seed)] = RunAssessment.from_dict(r.assessment or {})
    return out


def done_runs(session: Session, sweep: Sweep) -> list[SimulationRun]:
    return list(
        session.scalars(
            select(SimulationRun).where(SimulationRun.job_id == sweep.job_id, SimulationRun.status == "completed")
        )
    )


def count_done(session: Session, sweep: Sweep) -> int:
    return int(
        session.scalar(
            select(func.count())
            .select_from(SimulationRun)
            .where(SimulationRun.job_id == sweep.job_id, SimulationRun.status == "completed")
        )
        or 0
    )


def elect_decider(session: Session, sweep_id: int) -> bool:
    """``running`` → ``deciding``: exactly one caller wins and sends the chord's decision task."""
    changed = session.execute(
        update(Sweep).where(Sweep.id == sweep_id, Sweep.status == "running").values(status="deciding")
    ).rowcount  # type: ignore[attr-defined]  # an UPDATE returns a CursorResult
    session.commit()
    return changed == 1


def friction_params(params: dict[str, Any] | None) -> dict[str, Any]:
    """The friction fields of a sweep's job params (``friction_states``, ``friction_shares``) that are set."""
    p = params or {}
    return {k: p[k] for k in ("friction_states", "friction_shares") if p.get(k) is not None}


def inputs_digest(scenario: dict[str, Any], sweep: Sweep, friction: dict[str, Any] | None = None) -> str:
    """SHA-256 over everything a decision depends on: the materialised scenario (a stored line is a
    file named by its content hash), the sweep's settings (with its friction states and shares,
    :func:`friction_params`, when it names any), the wear states' profile files and the dynamics'
    model version (a fix that moves results has every decision recomputed once)."""
    from backend.physics.assessment.sweep import WEAR_STATES
    from backend.physics.solver.simulation import DYNAMICS_MODEL_VERSION

    files = {}
    for name in sweep.states:
        state = WEAR_STATES.get(name)
        for path in (state.wheel, state.rail) if state else ():
            if path is not None and path.exists():
                files[str(path.name)] = hashlib.sha256(path.read_bytes()).hexdigest()
    doc = {"scenario": scenario, "speeds": sweep.speeds_kmh, "states": sweep.states, "seeds": sweep.seeds,
           "profile": sweep.profile, "overrides": sweep.overrides, "cars": sweep.cars, "files": files,
           "dynamics_model_version": DYNAMICS_MODEL_VERSION}
    if friction:
        doc["friction"] = friction
    return hashlib.sha256(json.dumps(doc, sort_keys=True, default=str).encode()).hexdigest()


def line_sections(scenario: Any) -> tuple[str, list[Any]]:
    """(line name, sections overlapping the scenario's chainage range)."""
    from backend.physics.track import line_by_name, read_line

    spec = scenario.line
    line = line_by_name(spec.name) if spec.name else read_line(scenario.resolve(spec.file))
    lo = spec.start_chainage_m if spec.start_chainage_m is not None else line.sections[0].start_chainage
    hi = spec.end_chainage_m if spec.end_chainage_m is not None else line.sections[-1].end_chainage
    secs = [(i, s) for i, s in enumerate(line.sections) if s.end_chainage > lo and s.start_chainage < hi]
    return line.name, secs


def write_decision(session: Session, sweep: Sweep, scenario: Any, result: Any,
                   contact_jumps: dict[str, list[dict[str, Any]]] | None = None) -> list[SpeedDecision]:
    """Criteria rows and one decision per (section, state); returns the decisions that changed (new,
    another safe speed, resolved against not resolved, or gained / lost a contact jump:
    ``_validity_flipped``).

    ``contact_jumps``: per state the tread-to-flange jumps of its contact tables
    (``backend.physics.assessment.sweep.state_contact_jumps``), stored in the sweep's result and
    counted on each of the state's decisions; None: not checked (the rows' count stays null).

    Runs in the caller's transaction; the unique constraints make a second call fail, so the
    caller checks ``sweep.status`` first (a re-delivered chord task finds ``decided``).
    """
    doc = result.to_dict()
    for state, block in doc["states"].items():
        for row in block["speeds"]:
            for name, c in row["criteria"].items():
                session.add(
                    SweepCriterion(
                        sweep_id=sweep.id,
                        state=state,
                        speed_kmh=row["speed_kmh"],
                        criterion=name,
                        value=_num(c.get("value")),
                        limit=_num(c.get("limit")),
                        passed=bool(c.get("passed")),
                        decisive=bool(c.get("decisive", True)),
                        detail=c,
                    )
                )
    line_name, sections = line_sections(scenario)
    changed: list[SpeedDecision] = []
    for state, block in doc["states"].items():
        d = block["decision"]
        safe = d.get("safe_speed_kmh")
        resolved = d.get("resolved")
        unresolved = resolved is False
        for position, sec in sections:
            posted = float(sec.posted_speed) * 3.6 if sec.posted_speed is not None else None
            previous = session.scalar(
                select(SpeedDecision).where(
                    SpeedDecision.line_name == line_name,
                    SpeedDecision.section_position == position,
                    SpeedDecision.state == state,
                    SpeedDecision.current.is_(True),
                )
            )
            jumps = None if contact_jumps is None or state not in contact_jumps else len(contact_jumps[state])
            is_change = previous is None or previous.safe_speed_kmh != safe or (
                (previous.resolved is False) != unresolved) or (
                jumps is not None and _validity_flipped(_last_checked_jumps(session, previous), jumps))
            if previous is not None:
                previous.current = False
            row = SpeedDecision(
                sweep_id=sweep.id,
                line_name=line_name,
                section_position=position,
                section_type=str(sec.type),
                start_chainage_m=float(sec.start_chainage),
                end_chainage_m=float(sec.end_chainage),
                state=state,
                safe_speed_kmh=safe,
                posted_speed_kmh=posted,
                # an unresolved decision has no safe speed to exceed: ``resolved`` flags it instead
                posted_exceeds_safe=bool(not unresolved and posted is not None and (safe is None or posted > safe + 1e-9)),
                governing_criterion=d.get("governing_criterion"),
                location=_clean(d.get("location") or {}),
                contact_jumps=jumps,
                resolved=resolved,
                unresolved_reason=d.get("unresolved_reason") if unresolved else None,
                current=True,
                changed=is_change and previous is not None,
            )
            session.add(row)
            if is_change:
                changed.append(row)
    sweep.line_name = line_name
    sweep.status = "decided"
    sweep.decided_at = utcnow()
    staged = (sweep.result or {}).get("staged_cases")
    if staged:  # the cases the later stages ran stay the sweep's
        doc = {**doc, "staged_cases": staged}
    sweep.result = _clean(doc if contact_jumps is None else {**doc, "contact_jumps": contact_jumps})
    session.flush()
    return changed


def _last_checked_jumps(session: Session, previous: SpeedDecision) -> int | None:
    """The contact-jump count of the latest decision of ``previous``'s section and state whose
    tables were checked (``previous`` itself unless an unchecked sweep came after it)."""
    if previous.contact_jumps is not None:
        return int(previous.contact_jumps)
    value = session.scalar(
        select(SpeedDecision.contact_jumps).where(
            SpeedDecision.line_name == previous.line_name,
            SpeedDecision.section_position == previous.section_position,
            SpeedDecision.state == previous.state,
            SpeedDecision.contact_jumps.is_not(None),
        ).order_by(SpeedDecision.id.desc()).limit(1)
    )
    return None if value is None else int(value)


def _validity_flipped(before: int | None, now: int | None) -> bool:
    """A decision at the same safe speed still changes when its state's contact tables gain or lose
    a tread-to-flange jump: with one the decision is not a finding (a conformal pair outside the
    Hertz point contact), without one it is. A count that stays above zero, or a state that has not
    been checked (None), is no change; an unchecked sweep in between is looked through
    (``_last_checked_jumps``)."""
    return before is not None and now is not None and (before > 0) != (now > 0)


def _num(v: Any) -> float | None:
    try:
        f = float(v)
    except (TypeError, ValueError):
        return None
    return f if f == f and abs(f) != float("inf") else None


def _clean(v: Any) -> Any:
    from backend.simulations.service import _json

    return _json(v)


def submit_sweep_job(session: Session, celery: Any, settings: Settings, *, scenario_row: Any, params: dict[str, Any],
                     trigger: str, created_by: str) -> Any:
    """Validate, then write the job and sweep rows in one transaction and enqueue ``sweeps.run``
    (the API and the schedule's re-runs)."""
    from backend.physics.assessment import AssessmentError
    from backend.physics.assessment.sweep import make_request
    from backend.simulations.service import scenario_dict

    if params.get("evaluator") and settings.env != "test":
        raise Problem(422, "evaluator: accepted only on test stacks (RAILWEAR_ENV=test)")
    speeds = [float(v) for v in params["speeds_kmh"]]
    try:
        doc = scenario_dict(session, scenario_row, settings.data_dir)
        make_request(doc, [v / 3.6 for v in speeds], states=params.get("states") or [DEFAULT_WEAR_STATE],
                     seeds=list(params.get("seeds") or [0]), profile=params.get("profile") or DEFAULT_ASSESSMENT_PROFILE,
                     overrides=params.get("overrides") or None, cars=params.get("cars"),
                     friction=sweep_friction(params))
    except (AssessmentError, ValueError) as exc:
        raise Problem(422, str(exc)) from exc
    job = jobs.create(session, kind="sweep", params={**params, "trigger": trigger}, max_attempts=settings.job_max_attempts)
    job.created_by = created_by
    sweep = Sweep(job_id=job.id, scenario_id=scenario_row.id, profile=params.get("profile") or DEFAULT_ASSESSMENT_PROFILE,
                  speeds_kmh=sorted(speeds), states=list(params.get("states") or [DEFAULT_WEAR_STATE]),
                  seeds=list(params.get("seeds") or [0]), cars=params.get("cars"),
                  overrides=params.get("overrides") or {}, trigger=trigger, created_by=created_by,
                  line_name=(doc.get("line") or {}).get("name"))
    sweep.inputs_digest = inputs_digest(doc, sweep, friction_params(params))
    session.add(sweep)
    session.commit()
    jobs.enqueue(session, celery, job, queue=settings.queue)
    return job


def submit_sweep(session: Session, celery: Any, settings: Settings, body: SweepCreate, who: Any) -> tuple[Any, int]:
    """``POST /sweeps``: the scenario, the CPU budget and the key's quota are checked, then the
    job is submitted; (job, sweep id)."""
    from backend.physics.assessment.sweep import staged_worst_case
    from backend.simulations import cost
    from backend.simulations.service import resolve_scenario

    row = resolve_scenario(session, body, who.actor)
    # a staged sweep is charged for the most cases its rules can reach
    speeds_kmh, seeds = staged_worst_case(body.speeds_kmh, body.seeds, sequential=body.sequential,
                                          max_seeds=body.max_seeds, resolve_kmh=body.resolve_kmh)
    cost.check_budget(cost.sweep_estimate(session, row, speeds_kmh=speeds_kmh, states=body.states,
                                          seeds=seeds, cars=body.cars), settings.max_job_cpu_s, "sweep")
    cost.check_quota(session, who, settings)
    params = body.model_dump(exclude={"scenario", "scenario_id"}, exclude_none=True)
    job = submit_sweep_job(session, celery, settings, scenario_row=row, params=params, trigger="api",
                           created_by=who.actor)
    sweep_id = session.scalar(select(Sweep.id).where(Sweep.job_id == job.id))
    return job, int(sweep_id or 0)


def notify_decision_changes(factory: Any, celery: Any, queue: str, sweep_id: int, decision_ids: list[int]) -> None:
    """``decision.changed`` to the webhooks (the sweep's fleet's, else every one) for the decision
    rows a sweep changed."""
    from backend.webhooks.service import record_deliveries, send_deliveries

    with factory() as session:
        sweep = session.get(Sweep, sweep_id)
        rows = [session.get(SpeedDecision, i) for i in decision_ids]
        payload = {"event": "decision.changed", "sweep_id": sweep_id, "line": sweep.line_name if sweep else None,
                   "decisions": [{"id": r.id, "section_position": r.section_position, "state": r.state,
                                  "safe_speed_kmh": r.safe_speed_kmh, "posted_speed_kmh": r.posted_speed_kmh,
                                  "posted_exceeds_safe": r.posted_exceeds_safe, "contact_jumps": r.contact_jumps,
                                  "resolved": r.resolved, "unresolved_reason": r.unresolved_reason}
                                 for r in rows if r is not None]}
        fleet = (sweep.overrides or {}).get("fleet_id") if sweep else None
        ids = record_deliveries(session, [fleet] if fleet else None, "decision.changed", f"sweep:{sweep_id}", payload)
    send_deliveries(factory, celery, queue, ids)

