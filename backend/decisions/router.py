"""``/api/v1/sweeps`` (POST → sweep job, GET criteria + decision) and ``/api/v1/decisions``."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query, Request, Response, status
from sqlalchemy import bindparam, func, select
from sqlalchemy.orm import Session

from backend.api.deps import (
    CeleryDep,
    Limit,
    Offset,
    PrincipalDep,
    SessionDep,
    SettingsDep,
    get_or_404,
    not_found,
    valid_id,
)
from backend.api.errors import problem_responses
from backend.api.responses import (
    CSV_RESPONSES,
    JobAccepted,
    Page,
    accepted,
    cache_response,
    column_rows,
    csv_response,
    json_response,
    list_query,
    page_or_csv,
    page_rows,
    read_session,
    response_cache,
    row_dict,
    statement,
    wants_csv,
)
from backend.decisions import service
from backend.decisions.models import SpeedDecision, Sweep, SweepCriterion
from backend.decisions.schemas import SweepCreate

router = APIRouter(tags=["sweeps"])


SWEEP_COLUMNS = ["id", "job_id", "scenario_id", "line_name", "profile", "status", "error", "trigger", "created_by",
                 "created_at", "decided_at"]
DECISION_COLUMNS = ["id", "sweep_id", "line_name", "section_position", "section_type", "start_chainage_m",
                    "end_chainage_m", "state", "safe_speed_kmh", "posted_speed_kmh", "posted_exceeds_safe",
                    "governing_criterion", "current", "changed", "created_at", "contact_jumps", "resolved",
                    "unresolved_reason"]
DECISION_FILTERS = {"current": SpeedDecision.current, "line": SpeedDecision.line_name, "state": SpeedDecision.state,
                    "exceeded": SpeedDecision.posted_exceeds_safe, "resolved": SpeedDecision.resolved}
CRITERION_COLUMNS = ["state", "speed_kmh", "criterion", "value", "limit", "passed", "decisive"]


@router.post("/sweeps", status_code=status.HTTP_202_ACCEPTED, response_model=JobAccepted,
             responses=problem_responses(404, 422, 429, 503))
def submit_sweep(body: SweepCreate, response: Response, session: SessionDep, celery: CeleryDep,
                 settings: SettingsDep, who: PrincipalDep) -> dict[str, Any]:
    job, sweep_id = service.submit_sweep(session, celery, settings, body, who)
    return accepted(response, job, f"/api/v1/sweeps/{sweep_id}")


@router.get("/sweeps", response_model=Page, responses={**CSV_RESPONSES, **problem_responses(422)})
async def list_sweeps(request: Request, line: Annotated[str | None, Query(max_length=100)] = None,
                      status_: Annotated[str | None, Query(alias="status", max_length=16)] = None,
                      limit: Limit = 50, offset: Offset = 0) -> Any:
    q, params = list_query("sweeps", lambda: select(*(getattr(Sweep, c) for c in SWEEP_COLUMNS)).order_by(Sweep.id.desc()),
                           {"line": Sweep.line_name, "status": Sweep.status}, {"line": line, "status": status_})
    items, total = await read_session(request, page_rows, q, params, limit, offset)
    return page_or_csv(request, items, total, limit, offset, SWEEP_COLUMNS)


@router.get("/sweeps/{sweep_id}", responses={**CSV_RESPONSES, **problem_responses(404, 422)})
async def read_sweep(sweep_id: int, request: Request) -> Any:
    """Criteria per speed and state, the decision per state and the sweep's decision rows.

    A decided sweep never changes again except for its decision rows' ``current`` flag (a later
    sweep of the line supersedes them, and never the other way round), so its rendered answer
    is cached per API process under the count of its decisions still current: one small query
    per request instead of loading and encoding every criterion.
    """
    return await read_session(request, _read_sweep, sweep_id, wants_csv(request), response_cache(request.app))


def _read_sweep(session: Session, sweep_id: int, csv_wanted: bool, cache: Any) -> Response:
    head = session.connection().execute(statement("sweep head", lambda: select(
        Sweep.status, select(func.count(SpeedDecision.id)).where(
            SpeedDecision.sweep_id == Sweep.id, SpeedDecision.current.is_(True)).scalar_subquery())
        .where(Sweep.id == bindparam("id"))), {"id": sweep_id}).one_or_none() if valid_id(sweep_id) else None
    if head is None:
        raise not_found(f"no sweep with id {sweep_id}", "Sweep not found")
    key = ("sweep", sweep_id, csv_wanted)
    if head[0] != "decided":
        return _render_sweep(session, sweep_id, csv_wanted)
    return cache.get(key, head[1]) or cache_response(cache, key, _render_sweep(session, sweep_id, csv_wanted),
                                                     head[1])


def _render_sweep(session: Session, sweep_id: int, csv_wanted: bool) -> Response:
    sweep = get_or_404(session, Sweep, sweep_id, "sweep")
    criteria = column_rows(session, select(*(getattr(SweepCriterion, c) for c in CRITERION_COLUMNS))
                           .where(SweepCriterion.sweep_id == sweep.id)
                           .order_by(SweepCriterion.state, SweepCriterion.speed_kmh, SweepCriterion.criterion))
    if csv_wanted:
        return csv_response(criteria, CRITERION_COLUMNS)
    decisions = column_rows(session, select(*(getattr(SpeedDecision, c) for c in DECISION_COLUMNS))
                            .where(SpeedDecision.sweep_id == sweep.id)
                            .order_by(SpeedDecision.state, SpeedDecision.section_position))
    per_state = {s: b.get("decision") for s, b in ((sweep.result or {}).get("states") or {}).items()}
    return json_response({**row_dict(sweep, SWEEP_COLUMNS), "speeds_kmh": sweep.speeds_kmh, "states": sweep.states,
                          "seeds": sweep.seeds, "cars": sweep.cars, "provenance": service.sweep_provenance(sweep),
                          "cases": len(service.cases(sweep)),
                          "cases_done": service.count_done(session, sweep), "criteria": criteria,
                          "decision": per_state, "decisions": decisions,
                          "wear_effect": (sweep.result or {}).get("wear_effect"),
                          "distributions": service.seed_distributions(sweep.result),
                          # per state: where the contact point jumps from tread to flange (a conformal
                          # pair: its criteria depend on the contact-table step); null: not checked
                          "contact_jumps": (sweep.result or {}).get("contact_jumps")})


@router.get("/decisions", response_model=Page, responses={**CSV_RESPONSES, **problem_responses(422)})
async def list_decisions(request: Request, line: Annotated[str | None, Query(max_length=100)] = None,
                         state: Annotated[str | None, Query(max_length=40)] = None,
                         exceeded: Annotated[bool | None, Query(description="only sections where posted > safe")] = None,
                         resolved: Annotated[bool | None, Query(
                             description="false: only decisions the model could not support (no safe speed; "
                                         "unresolved_reason says why)")] = None,
                         current: bool = True, limit: Limit = 200, offset: Offset = 0) -> Any:
    """Safe speed per section and state with the posted speed; ``posted_exceeds_safe`` flags posted > safe;
    ``resolved`` is false where the model could not support a decision (then no safe speed, and
    ``unresolved_reason`` says why), true where the sequential seed rule settled it, null unchecked."""
    q, params = list_query("decisions", lambda: select(*(getattr(SpeedDecision, c) for c in DECISION_COLUMNS)).order_by(
        SpeedDecision.line_name, SpeedDecision.section_position, SpeedDecision.state, SpeedDecision.id),
        DECISION_FILTERS, {"current": True if current else None, "line": line, "state": state, "exceeded": exceeded,
                           "resolved": resolved})
    items, total = await read_session(request, page_rows, q, params, limit, offset)
    return page_or_csv(request, items, total, limit, offset, DECISION_COLUMNS)
