"""A stored speed decision is recomputed by the nightly check when anything it depends on changed
(``decisions.service.inputs_digest``), including the dynamics' model version: a fix that moves
results (e.g. the irregularity's fade-in at each run's own start) re-decides every line once."""

from __future__ import annotations

from backend.decisions.models import Sweep
from backend.decisions.service import inputs_digest
from backend.physics.solver import simulation


def _sweep():
    return Sweep(job_id="j", line_name="zhou2023-yard", speeds_kmh=[10.0, 15.0], states=["new-new"], seeds=[0],
                 profile="zhou2023", overrides={}, cars=1, status="decided")


def test_the_digest_follows_the_dynamics_model_version(monkeypatch):
    scenario = {"line": {"name": "zhou2023-yard"}, "speed": {"constant_kmh": 10.0}}
    now = inputs_digest(scenario, _sweep())
    assert inputs_digest(scenario, _sweep()) == now  # same inputs, same digest
    assert simulation.DYNAMICS_MODEL_VERSION == max(simulation.DYNAMICS_MODEL_HISTORY) == 7
    monkeypatch.setattr(simulation, "DYNAMICS_MODEL_VERSION", 1)  # a decision made before the fix
    assert inputs_digest(scenario, _sweep()) != now
    assert inputs_digest({**scenario, "friction": {"left": 0.3}}, _sweep()) != now
