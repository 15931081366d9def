"""A decision the model could not support (two seed sets that disagree, a flexible track without
the rails' velocities in the creepages) is stored as such: no safe speed, ``resolved`` false and
the reason, and not flagged as a posted speed above a safe one. Maintenance systems read the
decision rows (``/api/v1/decisions``, the decision webhook), the dashboard its overview. Both stacks."""

from __future__ import annotations

import uuid

from fastapi.testclient import TestClient

from backend.decisions.models import SpeedDecision, Sweep
from backend.decisions.service import write_decision
from backend.main import create_app

REASON = "the sequential seed rule did not settle: seeds 0-19 give 14 km/h, seeds 20-39 give 25 km/h"


class _Result:
    def __init__(self, decisions):
        self.decisions = decisions

    def to_dict(self):
        return {"states": {s: {"speeds": [], "decision": {"governing_criterion": "q_over_p_over_limit_s",
                                                          "location": {}, **d}} for s, d in self.decisions.items()}}


def _scenario():
    from backend.physics.scenario import scenario_from_dict

    # the yard line's sections have posted speeds (25 km/h): an unresolved decision must not read as exceeded
    return scenario_from_dict({"line": {"name": "zhou2023-yard"}, "speed": {"constant_kmh": 10.0}})


def _decide(session, line, decisions):
    sweep = Sweep(job_id=str(uuid.uuid4()), line_name=line, speeds_kmh=[10.0], states=list(decisions), seeds=[0],
                  status="running")
    session.add(sweep)
    session.flush()
    changed = write_decision(session, sweep, _scenario(), _Result(decisions))
    session.flush()
    rows = session.query(SpeedDecision).filter(SpeedDecision.sweep_id == sweep.id).all()
    return sweep, changed, rows


def test_an_unresolved_decision_is_stored_with_its_reason(db_settings):
    app = create_app(db_settings.model_copy(update={"queue": "unresolved-unconsumed"}))
    state_open, state_ok = (f"{s}-{uuid.uuid4().hex[:6]}" for s in ("open", "ok"))
    with app.state.session_factory() as session:
        sweep, _, rows = _decide(session, "zhou2023-yard", {
            state_open: {"safe_speed_kmh": None, "resolved": False, "unresolved_reason": REASON},
            state_ok: {"safe_speed_kmh": 10.0, "resolved": True}})
        line = rows[0].line_name
        open_rows = [r for r in rows if r.state == state_open]
        ok_rows = [r for r in rows if r.state == state_ok]
        assert open_rows and ok_rows
        assert {(r.safe_speed_kmh, r.resolved, r.unresolved_reason, r.posted_exceeds_safe) for r in open_rows} == {
            (None, False, REASON, False)}
        posted = {r.posted_speed_kmh for r in ok_rows}
        assert posted and all(p is not None and p > 10.0 for p in posted)  # the yard's sections post more than 10
        assert {(r.resolved, r.unresolved_reason, r.posted_exceeds_safe) for r in ok_rows} == {(True, None, True)}
        session.commit()
        first = sweep.id

        # the same state settled by a later sweep is a change, whatever its speed; so is a decision
        # without a safe speed that is no longer unresolved (none of the tested speeds safe, the same null)
        for settled in ({"safe_speed_kmh": 10.0, "resolved": True}, {"safe_speed_kmh": None, "resolved": True}):
            _, changed, later = _decide(session, "zhou2023-yard", {state_open: settled})
            assert {r.section_position for r in changed} == {r.section_position for r in later}
            assert all(r.changed for r in later)
            session.rollback()

    with TestClient(app) as c:
        doc = c.get("/api/v1/decisions", params={"line": line, "state": state_open, "resolved": "false"}).json()
        assert doc["total"] == len(open_rows)
        assert {(d["sweep_id"], d["resolved"], d["unresolved_reason"], d["safe_speed_kmh"]) for d in doc["items"]} == {
            (first, False, REASON, None)}
        assert c.get("/api/v1/decisions", params={"state": state_ok, "resolved": "false"}).json()["total"] == 0
        assert c.get("/api/v1/decisions", params={"state": state_open, "exceeded": "true"}).json()["total"] == 0

    from backend.dashboard.service import decision_summary

    with app.state.session_factory() as session:
        summary = decision_summary(session, sweep_id=first)
    flagged = {(x["state"], x["unresolved_reason"]) for x in summary["items"]}
    assert (state_open, REASON) in flagged and (state_ok, None) in flagged
    app.state.engine.dispose()
