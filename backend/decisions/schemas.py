"""Request body of ``POST /api/v1/sweeps`` and what the sweep tasks read of the job row's params.

The job row stores the request (without the scenario, which the sweep row names) and its
trigger; the speeds, states, seeds, profile, overrides and cars the cases run are the sweep
row's, so the tasks read only :class:`SweepParams` of the params.
"""

from __future__ import annotations

from typing import Annotated, Any

from pydantic import BaseModel, ConfigDict, Field

from backend.database import MAX_ID
from backend.physics.names import (
    ASSESSMENT_PROFILE_NAMES,
    BUILTIN_WEAR_STATES,
    DEFAULT_ASSESSMENT_PROFILE,
    DEFAULT_WEAR_STATE,
    FRICTION_STATE_NAMES,
    AssessmentProfileName,
    FrictionStateName,
    WearStateName,
)
from backend.physics.scenario import MAX_SPEED_KMH
from backend.simulations.schemas import ScenarioRef


class SweepCreate(ScenarioRef):
    speeds_kmh: list[Annotated[float, Field(gt=0, le=MAX_SPEED_KMH)]] = Field(
        min_length=1, max_length=40, description=f"candidate speeds [km/h], each > 0 and <= {MAX_SPEED_KMH:g}")
    states: list[WearStateName] = Field(default_factory=lambda: [DEFAULT_WEAR_STATE], min_length=1, max_length=10,
                                        description="wear states: " + ", ".join(BUILTIN_WEAR_STATES))
    seeds: list[int] = Field(default_factory=lambda: [0], min_length=1, max_length=20)
    profile: AssessmentProfileName = Field(DEFAULT_ASSESSMENT_PROFILE, description="assessment profile: "
                                           + ", ".join(ASSESSMENT_PROFILE_NAMES))
    overrides: dict[str, Any] = Field(default_factory=dict)
    cars: int | None = Field(None, ge=1, le=6)
    evaluator: str | None = Field(None, max_length=200, description="test stacks only (RAILWEAR_ENV=test)")
    seed_count: int | None = Field(None, ge=1, le=20, description="N seeds seed_start .. seed_start+N-1 (instead of seeds)")
    seed_start: int = Field(0, ge=0, le=MAX_ID, description="first seed of seed_count")
    percentile: float | None = Field(None, gt=0, le=100, description="decide on this percentile over the seeds [%]")
    resolve_kmh: float | None = Field(None, gt=0, le=20, description="bisect the boundary between the last safe and "
                                      "the first failing speed to this resolution [km/h] (further stages of cases)")
    sequential: bool = Field(False, description="the sequential seed rule: the next N seeds must give the same safe "
                                                "speed, else N doubles up to max_seeds (further stages of cases)")
    max_seeds: int | None = Field(None, ge=1, le=80, description="seed cap per set of the sequential rule (default 4 N)")
    friction_states: list[FrictionStateName] | None = Field(
        None, min_length=1, max_length=len(FRICTION_STATE_NAMES),
        description="named friction states, each on both rails: " + ", ".join(FRICTION_STATE_NAMES)
                    + "; with several, each seed runs on one of them, drawn by friction_shares, and the decision's "
                      "statistic is over that mixture; default every case on the scenario's [friction]")
    friction_shares: list[Annotated[float, Field(gt=0, le=1)]] | None = Field(
        None, min_length=1, max_length=len(FRICTION_STATE_NAMES),
        description="shares of the running of friction_states, in their order, summing to 1 (default equal)")

    def model_post_init(self, __context: Any) -> None:
        """seed_count/seed_start → seeds, percentile → the profile's decision rule (a 422 naming the field)."""
        from backend.physics.assessment.sweep import service_sweep_options, sweep_friction_mix

        self.seeds, self.overrides = service_sweep_options(
            seeds=self.seeds, seeds_given="seeds" in self.model_fields_set, seed_count=self.seed_count,
            seed_start=self.seed_start, percentile=self.percentile, resolve_kmh=self.resolve_kmh,
            overrides=self.overrides, sequential=self.sequential, max_seeds=self.max_seeds)
        sweep_friction_mix(self.friction_states, self.friction_shares)


class SweepParams(BaseModel):
    """The job params the sweep tasks use (``SweepParams.model_validate(job.params)``); the other
    keys are the request's, kept for the record."""

    model_config = ConfigDict(extra="ignore")

    evaluator: str | None = Field(None, max_length=200)
    trigger: str = "api"

