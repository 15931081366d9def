"""scenario.body: ``solver.rail_velocity_in_creepage`` false becomes null. A scenario was stored with
every field written out, so the rows stored before dynamics model 6 hold false, the default then
(the rails' velocities out of the creepages on either track). Since model 6 the field may be left
unset, which means on for the flexible track and off for the lumped one (the flexible track's
wheel loads chatter at 5-20 km/h without the rails' velocities). Null keeps a lumped scenario as
it ran and gives a flexible one the new default; a stored true stays true. Downgrade writes false
where the field is null (the old schema has no null).

Revision ID: 0013
Revises: 0012
Create Date: 2026-12-25
"""

from collections.abc import Sequence
from typing import Any

import sqlalchemy as sa
from alembic import op

revision: str = "0013"
down_revision: str | None = "0012"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None

FIELD = "rail_velocity_in_creepage"


def _rewrite(old: Any, new: Any) -> None:
    scenario = sa.table("scenario", sa.column("id", sa.Integer), sa.column("body", sa.JSON))
    conn = op.get_bind()
    last = 0
    while True:
        rows = conn.execute(sa.select(scenario.c.id, scenario.c.body).where(scenario.c.id > last)
                            .order_by(scenario.c.id).limit(500)).all()
        if not rows:
            return
        for sid, body in rows:
            solver = body.get("solver") if isinstance(body, dict) else None
            if isinstance(solver, dict) and FIELD in solver and solver[FIELD] is old:
                conn.execute(sa.update(scenario).where(scenario.c.id == sid).values(
                    body={**body, "solver": {**solver, FIELD: new}}))
        last = rows[-1][0]


def upgrade() -> None:
    _rewrite(False, None)


def downgrade() -> None:
    _rewrite(None, False)
