"""The cost of a job estimated at submission, and the per-job budget it must fit.

A simulation's CPU time is its time steps × cars × :data:`STEP_CPU_S_PER_CAR` plus a set-up
(:data:`RUN_SETUP_CPU_S`: contact tables, line samples, static state, stability bound); a
sweep's is the sum over its cases (speeds × states × seeds); a wear forecast's is its mileage
steps × the sum of its load cases' runs. The steps follow from the run's length
(the line, clipped by ``line.start_chainage_m`` / ``end_chainage_m``, plus the train), its
lowest speed and its time step (the scenario's, else the default). Every figure is an upper
estimate on one core; a job over ``RAILWEAR_MAX_JOB_CPU_S`` is refused with a 422 that gives
the estimate, the budget and the setting, before any job row is written.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from sqlalchemy.orm import Session

from backend.api.errors import Problem
from backend.physics.scenario import MAX_SIMULATED_TIME_S, Scenario, ScenarioError, scenario_from_dict
from backend.physics.solver.engine import MAX_RECORD_BYTES, record_floats
from backend.physics.solver.validity import FLEXIBLE_IMPLICIT_MAX_STEP

#: CPU time of one time step per car of the compiled loop [s]: benchmarks/dynamics.py (Zhou2023
#: yard line at 25 km/h, profile contact, 2e-4 s step) measures 10.7 µs per step per car for 1
#: car and 11.4 µs for 6 cars with the machine's two cores shared by other jobs (≈ 2–3 µs on an
#: idle core); the estimate takes the loaded figure, rounded up.
STEP_CPU_S_PER_CAR = 12e-6
#: Set-up of one run before its time loop [s] (contact tables, line samples, static state and
#: stability bound: about 1–2 s on the yard line; the tables are cached across the cases of a job).
RUN_SETUP_CPU_S = 2.0
#: One synthetic load case of a quick-look forecast [s] (no dynamics: an analytic contact).
SYNTHETIC_CASE_CPU_S = 0.05
#: Train length per car used for the run's length [m] (a metro car is 17–23 m over couplers).
TRAIN_LENGTH_PER_CAR_M = 25.0
#: Contact points per wheel assumed for the record size (the profile tables of S1002/60E1 use 3;
#: the worker checks the size again with the real tables before it allocates).
ASSUMED_CONTACT_POINTS = 4
#: Time step assumed when the scenario gives none [s] (the default: at most 2e-4 s; the implicit
#: creep treatment at low speed takes 3e-4 s at ≈ 30 % more work per step).
DEFAULT_STEP_S = 2.0e-4
#: The explicit creep damping's stability bound grows about linearly with speed: ≈ 5e-5 s at
#: 5 km/h, 2e-4 s at 25 km/h [s per km/h] (a scenario forcing ``creep_damping = "explicit"``).
EXPLICIT_STEP_S_PER_KMH = 9e-6
#: The flexible track's time step when the scenario gives none [s]: the contact on the rails'
#: modes bounds it at 7.07e-5 s on the yard example (docs/track.md, "Step").
FLEXIBLE_STEP_S = 7.0e-5
#: The flexible track's cost per step and car over the lumped track's: 1.4-1.6 (1 and 6 cars, CPU
#: time and `benchmarks/dynamics.py --track lumped flexible`; docs/track.md, "Cost"), rounded up.
FLEXIBLE_COST_FACTOR = 2.0
#: With the rails' velocities in the creepages the flexible track's explicit step is bounded by their
#: creep damping, ≈ proportional to speed: 8.7e-7 s at 10 km/h (engine.rail_creep_rate, on the secant
#: creep block) [s per km/h] (a scenario forcing ``creep_damping = "explicit"``).
RAIL_CREEP_STEP_S_PER_KMH = 8.7e-8
#: The implicit treatment of the rails' rates (kernel.flexible_creep_filter, with the contact
#: stiffness and the modes' damping) steps at its validated cap [s] ...
FLEXIBLE_IMPLICIT_STEP_S = FLEXIBLE_IMPLICIT_MAX_STEP
#: ... except at low speed, where the wheelset's creep damping bounds it: 8.8e-5 s at 5 km/h starting
#: in the R 65 m curve (0.9 × its 9.73e-5 s bound: 8.76e-5 s), the cap from 10 km/h; taken as proportional to speed below
#: 8 km/h [s per km/h]
FLEXIBLE_IMPLICIT_STEP_S_PER_KMH = 1.75e-5
#: Its cost per step over the flexible track's without the rails' rates: 1.8 for 1 car and 1.9 for 6
#: (yard example at 25 km/h, `benchmarks/dynamics.py --track flexible flexible-rates-out`,
#: docs/track.md), rounded up.
RAIL_RATES_COST_FACTOR = 2.5
#: Most cases of one sweep (speeds × states × seeds).
MAX_SWEEP_CASES = 400
#: Most mileage steps of one forecast: ``to_km / step_km`` (the depth step control may split a
#: step, down to ``predict_wear``'s 100 km, where the wear is fast; the estimate counts the
#: nominal steps and the report mileages).
MAX_FORECAST_STEPS = 1000
#: Load cases assumed per forecast when the scenario's [wear] table cannot be read here.
DEFAULT_LOAD_CASES = 16
#: Cars of a forecast's load-case runs (one car of four axles).
FORECAST_CARS = 1
LIM_PER_CAR = 2


@dataclass(frozen=True)
class Estimate:
    """An upper estimate of one job's work."""

    cpu_s: float
    detail: str


#: Retry-After of a 429 for a full job quota [s] (a short run takes about this long).
QUOTA_RETRY_AFTER_S = 30


def check_quota(session: Session, principal: Any, settings: Any) -> None:
    """Refuse (429) a new job when the key already has its quota of queued + running jobs:
    ``RAILWEAR_MAX_ACTIVE_JOBS_PER_KEY`` for engineer keys, ``RAILWEAR_MAX_ACTIVE_JOBS_ADMIN`` for
    admin keys (and for every request when API keys are off)."""
    from backend.jobs.service import count_active

    admin = principal.role == "admin"
    quota = settings.max_active_jobs_admin if admin else settings.max_active_jobs_per_key
    setting = "RAILWEAR_MAX_ACTIVE_JOBS_ADMIN" if admin else "RAILWEAR_MAX_ACTIVE_JOBS_PER_KEY"
    active = count_active(session, created_by=principal.actor)
    if active >= quota:
        raise Problem(
            429,
            f"the key {principal.actor!r} has {active} queued or running jobs, its quota of {quota} ({setting}); "
            "wait for one to finish or cancel one, then submit again",
            title="Job quota reached", headers={"Retry-After": str(QUOTA_RETRY_AFTER_S)}, quota=quota,
            active=active, setting=setting)


def _over(field: str, detail: str) -> Problem:
    return Problem(422, f"{field}: {detail}", title="Request too large")


def check_budget(estimate: Estimate, budget_s: float, kind: str) -> None:
    """Refuse (422) a job whose estimate exceeds the per-job budget."""
    if estimate.cpu_s > budget_s:
        raise Problem(
            422,
            f"this {kind} is estimated at {estimate.cpu_s:,.0f} CPU seconds ({estimate.detail}), over the per-job "
            f"budget of {budget_s:,.0f} s; make it smaller, or raise the budget with RAILWEAR_MAX_JOB_CPU_S on "
            "the server",
            title="Job over the CPU budget", estimate_cpu_s=round(estimate.cpu_s, 1), budget_cpu_s=budget_s,
            setting="RAILWEAR_MAX_JOB_CPU_S")


def _line_of(session: Session, scenario: Scenario, line_id: int | None) -> Any:
    """The scenario's line (a stored one by id, a shipped one by name), or None for a line file
    (which only the CLI reads: it counts as the longest line accepted)."""
    if line_id is not None:
        from backend.lines.models import TrackLine
        from backend.lines.service import to_physics

        rec = session.get(TrackLine, line_id)
        return to_physics(rec) if rec is not None else None
    if scenario.line.name is not None:
        from backend.physics.solver.simulation import _shipped_line

        try:
            return _shipped_line(scenario.line.name)
        except (KeyError, ValueError, OSError) as exc:
            raise Problem(422, f"scenario.line.name: {exc}") from exc
    return None


def _extent(line: Any) -> tuple[float, float]:
    from backend.physics.track.line import MAX_LINE_LENGTH

    return (float(line.start_chainage), float(line.end_chainage)) if line is not None else (0.0, MAX_LINE_LENGTH)


def _scenario(row: Any) -> Scenario:
    try:
        return scenario_from_dict(dict(row.body))
    except ScenarioError as exc:
        raise Problem(422, str(exc)) from exc


def run_estimate(scenario: Scenario, extent: tuple[float, float], *, cars: int, speed_kmh: float | None,
                 prefix: str = "scenario.") -> Estimate:
    """One dynamics run: steps from length, lowest speed and step; refuses an over-long run or
    records over :data:`~backend.physics.solver.engine.MAX_RECORD_BYTES` (422 naming the field)."""
    sol = scenario.solver
    start = scenario.line.start_chainage_m if scenario.line.start_chainage_m is not None else extent[0]
    end = scenario.line.end_chainage_m if scenario.line.end_chainage_m is not None else extent[1]
    length = max(0.0, end - start) + TRAIN_LENGTH_PER_CAR_M * cars
    if speed_kmh is not None:
        v_kmh = speed_kmh
    elif scenario.speed.constant_kmh is not None:
        v_kmh = scenario.speed.constant_kmh
    else:
        v_kmh = min(v for _, v in scenario.speed.profile or [(0.0, 1.0)])
    duration = length / (v_kmh / 3.6) * 1.02 + 0.01
    if sol.max_simulated_time_s is not None:
        duration = min(duration, sol.max_simulated_time_s)
    if duration > MAX_SIMULATED_TIME_S:
        raise _over(f"{prefix}speed", f"the run covers {length / 1e3:.3g} km at {v_kmh:g} km/h: {duration:,.0f} s "
                    f"simulated, over the {MAX_SIMULATED_TIME_S:g} s limit; raise the speed, shorten the run "
                    f"({prefix}line.start_chainage_m / end_chainage_m) or set {prefix}solver.max_simulated_time_s")
    flexible = scenario.track.model == "flexible"
    rail_rates = flexible and sol.rail_rates(scenario.track.model)
    # the implicit treatment of the rails' rates ("auto" takes it): the flexible step, at its cost
    implicit_rates = rail_rates and sol.creep_damping != "explicit"
    if sol.time_step_s is not None:
        dt = sol.time_step_s
    elif implicit_rates:
        dt = min(FLEXIBLE_IMPLICIT_STEP_S, FLEXIBLE_IMPLICIT_STEP_S_PER_KMH * v_kmh)
    elif rail_rates:
        dt = min(FLEXIBLE_STEP_S, 0.9 * RAIL_CREEP_STEP_S_PER_KMH * v_kmh)
    elif sol.creep_damping == "explicit":
        dt = min(FLEXIBLE_STEP_S if flexible else DEFAULT_STEP_S, 0.9 * EXPLICIT_STEP_S_PER_KMH * v_kmh)
    elif flexible:
        from backend.physics.solver.simulation import IMPLICIT_MIN_GAIN

        # "auto" keeps the explicit step while the implicit one is not IMPLICIT_MIN_GAIN longer: down
        # to FLEXIBLE_STEP_S / IMPLICIT_MIN_GAIN where the creep damping bounds it (low speed)
        dt = min(FLEXIBLE_STEP_S, max(FLEXIBLE_STEP_S / IMPLICIT_MIN_GAIN, 0.9 * EXPLICIT_STEP_S_PER_KMH * v_kmh))
    else:
        dt = DEFAULT_STEP_S
    steps = math.ceil(duration / dt)
    rec_every = max(1, round(1.0 / (sol.record_rate_hz * dt)))
    n_wheelsets = 4 * cars
    floats = record_floats(2 * n_wheelsets, ASSUMED_CONTACT_POINTS, LIM_PER_CAR * cars, cars - 1, n_wheelsets,
                           cars, 6 * 7 * cars + 4 * n_wheelsets, record_points="contact_points" in scenario.channels,
                           record_state="state" in scenario.channels)
    size = 8 * (steps // rec_every + 2) * floats
    if size > MAX_RECORD_BYTES:
        raise _over(f"{prefix}solver.record_rate_hz", f"{steps // rec_every + 2:,} records of {cars} car(s) with the "
                    f"channels {scenario.channels} would take {size / 2**30:.1f} GiB, over the "
                    f"{MAX_RECORD_BYTES / 2**30:g} GiB limit; lower the record rate, shorten the run or drop the "
                    "'contact_points' / 'state' channels")
    factor = (FLEXIBLE_COST_FACTOR if flexible else 1.0) * (RAIL_RATES_COST_FACTOR if implicit_rates else 1.0)
    cpu = steps * cars * STEP_CPU_S_PER_CAR * factor + RUN_SETUP_CPU_S
    return Estimate(cpu, f"{steps:,} steps of {dt:.3g} s × {cars} car(s)" + (" on the flexible track" if flexible else ""))


def simulation_estimate(session: Session, row: Any, *, cars: int | None, speed_kmh: float | None) -> Estimate:
    scenario = _scenario(row)
    return run_estimate(scenario, _extent(_line_of(session, scenario, row.line_id)), cars=cars or scenario.cars,
                        speed_kmh=speed_kmh)


def sweep_estimate(session: Session, row: Any, *, speeds_kmh: Sequence[float], states: Sequence[str], seeds: Sequence[int],
                   cars: int | None) -> Estimate:
    n = len(speeds_kmh) * len(states) * len(seeds)
    if n > MAX_SWEEP_CASES:
        raise _over("speeds_kmh", f"{len(speeds_kmh)} speeds × {len(states)} states × {len(seeds)} seeds = {n} cases, "
                    f"over the {MAX_SWEEP_CASES} limit of one sweep; split it into several sweeps")
    scenario = _scenario(row)
    extent = _extent(_line_of(session, scenario, row.line_id))
    per_speed = [run_estimate(scenario, extent, cars=cars or scenario.cars, speed_kmh=v).cpu_s
                 for v in speeds_kmh if v > 0]
    cpu = sum(per_speed) * len(states) * len(seeds)
    return Estimate(cpu, f"{n} cases")


def forecast_steps(*, to_km: float, step_km: float, report_km: list[float] | None) -> int:
    """Mileage steps of a forecast (``to_km / step_km`` plus the report mileages); refuses (422)
    more than :data:`MAX_FORECAST_STEPS`."""
    nominal = math.ceil(to_km / step_km - 1e-9)
    if nominal > MAX_FORECAST_STEPS:
        raise _over("step_km", f"to_km / step_km = {to_km:g} / {step_km:g} = {nominal:,} mileage steps, over the "
                    f"{MAX_FORECAST_STEPS} limit; use step_km >= {to_km / MAX_FORECAST_STEPS:.4g}")
    return nominal + len(report_km or [])


def forecast_estimate(session: Session, row: Any, params: dict[str, Any]) -> Estimate:
    """Mileage steps (``to_km / step_km`` and the report mileages) × load cases × one load case
    (a 1-car run of its chainage range at its speed, or a synthetic case)."""
    to_km, step_km = float(params.get("to_km", 90000.0)), float(params.get("step_km", 10000.0))
    steps = forecast_steps(to_km=to_km, step_km=step_km, report_km=params.get("report_km"))
    scenario = _scenario(row)
    line = _line_of(session, scenario, row.line_id)
    cases: list[Any] = []
    if line is not None:
        from backend.physics.wear.linemix import mix_from_config

        try:
            cases = list(mix_from_config(dict(row.wear or {}), line).load_cases)
        except (ValueError, TypeError, KeyError) as exc:
            raise Problem(422, f"scenario.wear: {exc}") from exc
    if params.get("synthetic"):
        cpu = steps * max(1, len(cases)) * SYNTHETIC_CASE_CPU_S
    elif not cases:
        cpu = steps * DEFAULT_LOAD_CASES * run_estimate(scenario, _extent(line), cars=FORECAST_CARS,
                                                        speed_kmh=None).cpu_s
    else:
        cpu = 0.0
        for case in cases:
            sc = scenario.model_copy(update={"line": scenario.line.model_copy(update={
                "start_chainage_m": case.start_chainage_m, "end_chainage_m": case.end_chainage_m})})
            cpu += run_estimate(sc, _extent(line), cars=FORECAST_CARS, speed_kmh=case.speed_kmh or None).cpu_s
        cpu *= steps
    return Estimate(cpu, f"{steps} mileage steps × {max(1, len(cases))} load cases")
