"""The forecast chain on the step API (backend/forecasts/tasks.py ``_loop``): each link resumes the
mileage loop from its last stored state and the load cases stored for the next evaluation, not
from 0 km; a load case stored as a refusal of the profiles' contact geometry ends the forecast
out of service; a state stored as bare profiles (an older version) is replayed from 0 km. Both
databases."""

from __future__ import annotations

import pickle
import uuid
from pathlib import Path

import numpy as np
import pytest

from backend.forecasts.models import ForecastLoadCase, ForecastStepState, WearForecast
from backend.forecasts.tasks import _evaluation_state, _loop
from backend.physics.wear.forecast import forecast_setup
from backend.physics.wear.mileage import OUT_OF_SERVICE
from backend.physics.wear.simulation import LoadCaseContactError

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "ding2022-line.toml"


def _setup():
    from backend.physics.scenario import read_scenario_file as _read

    scenario, table = _read(str(EXAMPLE))
    return forecast_setup(scenario, table, to_km=3000.0, report_km=(3000.0,), step_km=1000.0, depth_step_mm=0.0,
                          synthetic=True)


def _store(session, fc, step, data, rates):
    session.add(ForecastStepState(forecast_id=fc.id, step=step, n_load_cases=len(rates), state=data))
    for name, value in rates.items():
        session.add(ForecastLoadCase(forecast_id=fc.id, step=step, load_case=name, data=pickle.dumps(value)))
    session.flush()


def _rates(setup, state):
    return {c.name: setup.load_case_function(cases=[c.name])(state)[c.name] for c in setup.mix.load_cases}


def test_a_link_resumes_from_the_last_stored_state(db_session):
    setup = _setup()
    fc = WearForecast(job_id=str(uuid.uuid4()), params={})
    db_session.add(fc)
    db_session.flush()
    loop = _loop(db_session, fc, setup)
    assert loop.evaluations == 0 and loop.km == 0.0 and not loop.done
    # evaluation 0 stored: the next link is at 1000 km
    _store(db_session, fc, 0, loop.dump(), _rates(setup, _evaluation_state(setup, loop.dump())))
    loop = _loop(db_session, fc, setup)
    assert loop.evaluations == 1 and loop.km == pytest.approx(1000.0, abs=1e-9)
    # evaluation 1 stored with its state, the earlier rows deleted: resumed from state 1 alone
    state1 = loop.dump()
    _store(db_session, fc, 1, state1, _rates(setup, _evaluation_state(setup, state1)))
    db_session.query(ForecastLoadCase).filter_by(forecast_id=fc.id, step=0).delete()
    db_session.query(ForecastStepState).filter_by(forecast_id=fc.id, step=0).delete()
    loop = _loop(db_session, fc, setup)
    assert loop.evaluations == 2 and loop.km == pytest.approx(2000.0, abs=1e-9)
    # the same as the loop run in one go (all load cases in one call: equal to round-off)
    every_case = setup.load_case_function()
    whole = setup.loop()
    whole.step(every_case)
    whole.step(every_case)
    assert loop.result().km == whole.result().km
    for key in whole.state.wheels:
        np.testing.assert_allclose(loop.state.wheels[key].height, whole.state.wheels[key].height, rtol=0, atol=1e-15)
    # evaluation 2: one load case refused the profiles' contact geometry -> out of service at 2000 km
    state2 = loop.dump()
    rates = _rates(setup, _evaluation_state(setup, state2))
    rates["straight"] = LoadCaseContactError("load case 'straight': profiles: left wheel: the centred wheelset "
                                             "touches on its flange")
    _store(db_session, fc, 2, state2, rates)
    loop = _loop(db_session, fc, setup)
    pred = loop.result()
    assert loop.done and pred.outcome == OUT_OF_SERVICE and pred.out_of_service_km == pytest.approx(2000.0, abs=1e-9)
    assert "touches on its flange" in pred.out_of_service_reason


def test_a_state_stored_as_bare_profiles_is_replayed_from_0_km(db_session):
    setup = _setup()
    fc = WearForecast(job_id=str(uuid.uuid4()), params={})
    db_session.add(fc)
    db_session.flush()
    _store(db_session, fc, 0, pickle.dumps(setup.initial), _rates(setup, setup.initial))
    old = _evaluation_state(setup, pickle.dumps(setup.initial))
    assert set(old.wheels) == set(setup.initial.wheels)
    assert old.wheels[(1, "left")].height.tolist() == setup.initial.wheels[(1, "left")].height.tolist()
    loop = _loop(db_session, fc, setup)
    assert loop.evaluations == 1 and loop.km == pytest.approx(1000.0, abs=1e-9)
