"""A speed decision says whether its wear state's contact tables hold a tread-to-flange jump
(session 4's finding: such a conformal pair is outside the single-point Hertz contact and its
criteria depend on the table step, docs/studies/ding2022.md). Maintenance systems read the
decisions, not the sweep's result: ``speed_decision.contact_jumps`` carries the count per row
(0 = checked, none; null = not checked). Both stacks."""

from __future__ import annotations

import uuid

from backend.decisions.models import SpeedDecision, Sweep
from backend.decisions.service import write_decision


class _Result:
    def __init__(self, states):
        self.states = states

    def to_dict(self):
        return {"states": {s: {"speeds": [], "decision": {"safe_speed_kmh": v, "governing_criterion": "max_q_over_p",
                                                          "location": {}}} for s, v in self.states.items()}}


def _decide(session, jumps):
    from backend.physics.scenario import scenario_from_dict

    scenario = scenario_from_dict({"line": {"name": "zhou2023-yard", "start_chainage_m": 25.0, "end_chainage_m": 35.0},
                                   "speed": {"constant_kmh": 10.0}})
    sweep = Sweep(job_id=str(uuid.uuid4()), line_name="zhou2023-yard", speeds_kmh=[10.0], states=["new-new", "worn-worn"],
                  seeds=[0], status="running")
    session.add(sweep)
    session.flush()
    write_decision(session, sweep, scenario, _Result({"new-new": 10.0, "worn-worn": None}), contact_jumps=jumps)
    session.flush()
    rows = session.query(SpeedDecision).filter(SpeedDecision.sweep_id == sweep.id).all()
    return sweep, {(r.state, r.section_position): r.contact_jumps for r in rows}


def test_decisions_carry_the_states_contact_jumps(db_session):
    jump = {"y_mm": 6.1, "from_lateral_mm": 59.3, "to_lateral_mm": 35.2, "angle_turn_rad": 0.8}
    sweep, rows = _decide(db_session, {"new-new": [], "worn-worn": [jump, jump]})
    assert rows and {v for (s, _), v in rows.items() if s == "new-new"} == {0}
    assert {v for (s, _), v in rows.items() if s == "worn-worn"} == {2}
    assert sweep.result["contact_jumps"]["worn-worn"][0]["to_lateral_mm"] == 35.2
    # the check could not run (or an evaluator stack): not checked, null on every row
    sweep, rows = _decide(db_session, None)
    assert set(rows.values()) == {None} and "contact_jumps" not in sweep.result
