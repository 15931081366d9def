"""speed_decision.resolved and unresolved_reason: a decision the model could not support (two seed
sets that disagree, a track model without what the forces depend on) has no safe speed and says why;
null for a decision made without such a check

Revision ID: 0011
Revises: 0010
Create Date: 2026-12-24
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0011"
down_revision: str | None = "0010"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("speed_decision") as batch:
        batch.add_column(sa.Column("resolved", sa.Boolean(), nullable=True))
        batch.add_column(sa.Column("unresolved_reason", sa.Text(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("speed_decision") as batch:
        batch.drop_column("unresolved_reason")
        batch.drop_column("resolved")
