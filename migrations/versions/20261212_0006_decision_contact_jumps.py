"""speed_decision.contact_jumps: how many tread-to-flange contact jumps the decided state's contact tables have (a conformal wheel/rail pair whose criteria depend on the table step; null for decisions made before it was recorded)

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-12
"""

from collections.abc import Sequence

import sqlalchemy as sa
from alembic import op

revision: str = "0006"
down_revision: str | None = "0005"
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table("speed_decision") as batch:
        batch.add_column(sa.Column("contact_jumps", sa.Integer(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table("speed_decision") as batch:
        batch.drop_column("contact_jumps")
