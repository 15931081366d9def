"""Revision 0013 gives the scenarios stored before dynamics model 6 the track model's default for the
rails' velocities in the creepages: the false that every stored scenario held (the old default,
written out) becomes null; true and scenarios without a solver table stay as they were; downgrade
writes false back. SQLite and PostgreSQL."""

from __future__ import annotations

import json

from alembic import command
from sqlalchemy import text

from backend.database import alembic_config, make_engine
from backend.physics.scenario import scenario_from_dict
from tests.test_migrations import fresh_database_url  # noqa: F401  (the fixture)


def _body(rates):
    return {"name": "yard", "line": {"name": "zhou2023-yard"}, "speed": {"constant_kmh": 10.0}, "track": {"model": "flexible"},
            "solver": {"creep_damping": "auto", "rail_velocity_in_creepage": rates}}


def test_stored_scenarios_take_the_track_models_default_for_the_rails_rates(fresh_database_url):  # noqa: F811
    config = alembic_config(fresh_database_url)
    command.upgrade(config, "0012")
    bodies = {1: _body(False), 2: _body(True), 3: {"name": "bare", "line": {"name": "zhou2023-yard"}}}
    engine = make_engine(fresh_database_url)
    try:
        with engine.begin() as conn:
            for sid, body in bodies.items():
                conn.execute(text("INSERT INTO scenario (id, name, body, created_by) VALUES (:id, :n, :b, 'test')"),
                             {"id": sid, "n": body["name"], "b": json.dumps(body)})

        def stored():
            with engine.connect() as conn:
                rows = conn.execute(text("SELECT id, body FROM scenario ORDER BY id")).all()
            return {sid: (json.loads(b) if isinstance(b, str) else b) for sid, b in rows}

        command.upgrade(config, "0013")
        after = stored()
        assert after[1]["solver"] == {"creep_damping": "auto", "rail_velocity_in_creepage": None}
        assert after[2] == bodies[2] and after[3] == bodies[3]
        # the migrated flexible scenario now takes the rails' rates; a lumped one would not
        sc = scenario_from_dict(after[1])
        assert sc.solver.rail_rates("flexible") is True and sc.solver.rail_rates("lumped") is False
        command.downgrade(config, "0012")
        assert stored() == bodies
    finally:
        engine.dispose()
