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


def test_a_decision_that_gains_or_loses_a_jump_is_a_change(db_session):
    """Same safe speed, but the state's tables now jump from tread to flange (the decision is no
    longer a finding), or no longer do: the decision is marked changed and returned, so the
    decision webhook fires. A jump count that stays above zero, or an unchecked state, is no change;
    a flip across an unchecked sweep is one."""
    from backend.physics.scenario import scenario_from_dict

    jump = {"y_mm": 6.1, "from_lateral_mm": 59.3, "to_lateral_mm": 35.2, "angle_turn_rad": 0.8}
    scenario = scenario_from_dict({"line": {"name": "zhou2023-yard", "start_chainage_m": 25.0,
                                            "end_chainage_m": 35.0}, "speed": {"constant_kmh": 10.0}})
    state = f"predicted-{uuid.uuid4().hex[:6]}"  # a state of its own: no earlier test's rows

    def decide(jumps):
        sweep = Sweep(job_id=str(uuid.uuid4()), line_name="zhou2023-yard", speeds_kmh=[10.0], states=[state],
                      seeds=[0], status="running")
        db_session.add(sweep)
        db_session.flush()
        changed = write_decision(db_session, sweep, scenario, _Result({state: 15.0}),
                                 contact_jumps=None if jumps is None else {state: jumps})
        db_session.flush()
        rows = db_session.query(SpeedDecision).filter(SpeedDecision.sweep_id == sweep.id).all()
        return {r.section_position for r in changed}, {r.section_position: r.changed for r in rows}

    first, marks = decide([])
    assert first and not any(marks.values())  # new decisions: returned, not "changed" (nothing before)
    positions = set(marks)
    assert decide([]) == (set(), dict.fromkeys(positions, False))  # same speed, still no jump
    assert decide([jump]) == (positions, dict.fromkeys(positions, True))  # gains a jump
    assert decide([jump, jump]) == (set(), dict.fromkeys(positions, False))  # still jumps
    assert decide(None) == (set(), dict.fromkeys(positions, False))  # not checked
    assert decide([]) == (positions, dict.fromkeys(positions, True))  # loses it (the unchecked one looked through)
    assert decide(None) == (set(), dict.fromkeys(positions, False))
    assert decide([]) == (set(), dict.fromkeys(positions, False))  # last checked: none either
    assert decide([jump]) == (positions, dict.fromkeys(positions, True))
