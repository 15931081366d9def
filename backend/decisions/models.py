"""Tables: ``sweep``, ``sweep_criterion`` (per state, speed and criterion) and ``speed_decision``.

The per-(state, speed, seed) runs of a sweep are ``simulation_run`` rows (their ``assessment``
column holds the run's criteria); the chord step collects them into criteria rows and one
decision row per line section and state.
"""

from __future__ import annotations

from datetime import datetime
from typing import Any

from sqlalchemy import JSON, Boolean, Float, ForeignKey, Integer, String, Text, UniqueConstraint, func
from sqlalchemy.orm import Mapped, mapped_column

from backend.database import Base, UTCDateTime, utcnow
from backend.physics.names import DEFAULT_ASSESSMENT_PROFILE


class Sweep(Base):
    __tablename__ = "sweep"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    job_id: Mapped[str] = mapped_column(String(36), unique=True)
    scenario_id: Mapped[int | None] = mapped_column(ForeignKey("scenario.id", ondelete="SET NULL"), index=True)
    line_name: Mapped[str | None] = mapped_column(String(100), index=True)
    profile: Mapped[str] = mapped_column(String(40), default=DEFAULT_ASSESSMENT_PROFILE)
    speeds_kmh: Mapped[list[float]] = mapped_column(JSON)
    states: Mapped[list[str]] = mapped_column(JSON)
    seeds: Mapped[list[int]] = mapped_column(JSON)
    cars: Mapped[int | None] = mapped_column(Integer)
    overrides: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    status: Mapped[str] = mapped_column(String(16), default="running")  # running | deciding | decided | failed
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON)
    error: Mapped[str | None] = mapped_column(Text)
    trigger: Mapped[str] = mapped_column(String(200), default="api")
    inputs_digest: Mapped[str | None] = mapped_column(String(64))
    created_by: Mapped[str] = mapped_column(String(100), default="anonymous")
    created_at: Mapped[datetime] = mapped_column(
        UTCDateTime(), default=utcnow, server_default=func.current_timestamp(), index=True
    )
    decided_at: Mapped[datetime | None] = mapped_column(UTCDateTime())


class SweepCriterion(Base):
    """One criterion at one speed and wear state (seeds combined to the worst case)."""

    __tablename__ = "sweep_criterion"
    __table_args__ = (
        UniqueConstraint("sweep_id", "state", "speed_kmh", "criterion", name="uq_sweep_criterion_row"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    sweep_id: Mapped[int] = mapped_column(ForeignKey("sweep.id", ondelete="CASCADE"), index=True)
    state: Mapped[str] = mapped_column(String(40))
    speed_kmh: Mapped[float] = mapped_column(Float)
    criterion: Mapped[str] = mapped_column(String(60))
    value: Mapped[float | None] = mapped_column(Float)
    limit: Mapped[float | None] = mapped_column(Float)
    passed: Mapped[bool] = mapped_column(Boolean)
    decisive: Mapped[bool] = mapped_column(Boolean)
    detail: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)


class SpeedDecision(Base):
    """Safe speed of one line section in one wear state, from one sweep; ``current`` marks the latest."""

    __tablename__ = "speed_decision"
    __table_args__ = (
        UniqueConstraint("sweep_id", "section_position", "state", name="uq_speed_decision_section"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    sweep_id: Mapped[int] = mapped_column(ForeignKey("sweep.id", ondelete="CASCADE"), index=True)
    line_name: Mapped[str] = mapped_column(String(100), index=True)
    section_position: Mapped[int] = mapped_column(Integer)
    section_type: Mapped[str] = mapped_column(String(10))
    start_chainage_m: Mapped[float] = mapped_column(Float)
    end_chainage_m: Mapped[float] = mapped_column(Float)
    state: Mapped[str] = mapped_column(String(40), index=True)
    safe_speed_kmh: Mapped[float | None] = mapped_column(Float)
    posted_speed_kmh: Mapped[float | None] = mapped_column(Float)
    posted_exceeds_safe: Mapped[bool] = mapped_column(Boolean, default=False)
    governing_criterion: Mapped[str | None] = mapped_column(String(60))
    location: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    # tread-to-flange jumps in the state's contact tables (the sweep's ``contact_jumps``): > 0 means a
    # conformal pair outside the single-point Hertz contact, whose criteria depend on the table step;
    # None: not checked (decided before it was recorded, or the check could not run)
    contact_jumps: Mapped[int | None] = mapped_column(Integer, nullable=True)
    # the sweep's verdict on its own decision: False when the model could not support one (two seed
    # sets that disagree, a track model without what the forces depend on): no safe speed then, and
    # ``unresolved_reason`` says why; True when the sequential seed rule settled it; None: not checked
    resolved: Mapped[bool | None] = mapped_column(Boolean, nullable=True)
    unresolved_reason: Mapped[str | None] = mapped_column(Text, nullable=True)
    current: Mapped[bool] = mapped_column(Boolean, default=True, index=True)
    changed: Mapped[bool] = mapped_column(Boolean, default=False)
    created_at: Mapped[datetime] = mapped_column(
        UTCDateTime(), default=utcnow, server_default=func.current_timestamp()
    )
