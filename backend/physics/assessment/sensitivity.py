"""Sensitivity of a speed decision: the governing margin (and the safe speed, where it moves) with
each named parameter at the low and the high end of its stated uncertainty.

The study re-runs only the decision's boundary: the last safe and the first failing speed of the
state (one of them when the state holds everywhere or nowhere), on one short seed set (the first
``seeds`` of the decision's seeds), once per parameter and end. The perturbation's change is taken
on that set against the sweep's own runs of the same seeds, and added to the decision's statistic:
value = decided + (perturbed − base on the short set), so a row compares like with like and its base
is the decision's own margin (with every decision seed in the set it is the perturbed statistic). Cost: parameters × 2 × (1 or 2
speeds) × seeds simulations per state — 8 × 2 × 2 × 1 = 32 with the defaults; :func:`sensitivity_cost`
states it before the runs.

Where the safe speed moves: the state is decided again on its tested speeds with the two boundary
speeds' criteria replaced by the perturbed ones; the other speeds keep the sweep's results. The
study therefore sees the boundary move by at most one grid step either way (an assumption stated
with the rows: the perturbations are small against the grid).

:data:`SENSITIVITY_PARAMETERS` holds every parameter, its uncertainty and where that comes from.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from dataclasses import replace as _replace
from typing import Any

from .decision import Decision, combine_seeds_statistic, decide
from .errors import SweepRequestError

_OLOFSSON_LEWIS = "Olofsson & Lewis, 'Tribology of the wheel-rail contact', Handbook of Railway Vehicle Dynamics (CRC 2006)"


@dataclass(frozen=True)
class Perturbation:
    """One named parameter of the sensitivity study.

    ``apply(doc, state, end)`` returns the (scenario mapping, wear state name) of the run with the
    parameter at ``end`` (``"low"`` or ``"high"``); ``values(doc, state)`` the (low, high) values in
    ``unit`` as shown in the table.
    """

    name: str
    unit: str
    uncertainty: str
    source: str
    values: Callable[[Mapping[str, Any], str], tuple[Any, Any]]
    apply: Callable[[Mapping[str, Any], str, str], tuple[dict[str, Any], str]]


def _copy(doc: Mapping[str, Any]) -> dict[str, Any]:
    import copy

    return copy.deepcopy(dict(doc))


def _friction_base(doc: Mapping[str, Any]) -> tuple[float, float]:
    from backend.physics.scenario import FrictionSpec

    (tl, fl), (tr, fr) = FrictionSpec.model_validate(doc.get("friction") or {}).zones()
    return (tl + tr) / 2.0, (fl + fr) / 2.0


FRICTION_DELTA = 0.1


def _friction_values(doc, state):
    t, f = _friction_base(doc)
    return (round(max(0.0, t - FRICTION_DELTA), 6), round(min(1.0, t + FRICTION_DELTA), 6))


def _friction_apply(doc, state, end):
    t, f = _friction_base(doc)
    d = -FRICTION_DELTA if end == "low" else FRICTION_DELTA
    out = _copy(doc)
    out["friction"] = {"tread": min(1.0, max(0.0, t + d)), "flange": min(1.0, max(0.0, f + d))}
    return out, state


def _tolerance(doc) -> tuple[float, float]:
    from backend.physics.track.tolerance import default_gauge_tolerance

    line = doc.get("line") or {}
    if line.get("gauge_tolerance_mm") is not None:
        lo, hi = line["gauge_tolerance_mm"]
        return float(lo), float(hi)
    ir = doc.get("irregularity") or {}
    t = default_gauge_tolerance(ir.get("spectrum") if ir.get("kind") == "spectrum" else None)
    return t.min * 1e3, t.max * 1e3


def _gauge(doc) -> float:
    return float((doc.get("profiles") or {}).get("gauge_mm", 1435.0))


def _gauge_values(doc, state):
    lo, hi = _tolerance(doc)
    return (round(_gauge(doc) + lo, 6), round(_gauge(doc) + hi, 6))


def _gauge_apply(doc, state, end):
    out = _copy(doc)
    out.setdefault("profiles", {})
    out["profiles"]["gauge_mm"] = _gauge_values(doc, state)[0 if end == "low" else 1]
    return out, state


AMPLITUDE_FACTORS = (0.75, 1.25)


def _amp_values(doc, state):
    s = float((doc.get("irregularity") or {}).get("scale", 1.0))
    return (round(s * AMPLITUDE_FACTORS[0], 6), round(s * AMPLITUDE_FACTORS[1], 6))


def _amp_apply(doc, state, end):
    out = _copy(doc)
    out.setdefault("irregularity", {})
    out["irregularity"]["scale"] = _amp_values(doc, state)[0 if end == "low" else 1]
    return out, state


def _profile_swap(kind: str) -> tuple[Callable, Callable]:
    """Wheel or rail state: the new profile (low) against the measured worn one (high)."""

    def values(doc, state):
        return ("new", "worn")

    def apply(doc, state, end):
        from .sweep import WORN_RAIL, WORN_WHEEL, WearState, register_wear_state, wear_state

        base = wear_state(state)
        worn = end == "high"
        wheel, rail, wheels = base.wheel, base.rail, base.wheels
        if kind == "wheel":
            wheel, wheels = (WORN_WHEEL if worn else None), None
        else:
            rail = WORN_RAIL if worn else None
        name = f"{state}~{kind}-{'worn' if worn else 'new'}"
        register_wear_state(WearState(name, wheel, rail, f"{base.description}; sensitivity: {kind} "
                                                         f"{'worn' if worn else 'new'}", wheels))
        return _copy(doc), name

    return values, apply


def _vehicle_param(doc) -> Any:
    from backend.physics.vehicle import parameter_set, with_overrides

    v = doc.get("vehicle") or {}
    return with_overrides(parameter_set(v.get("parameter_set", "Zhou2023")), v.get("overrides") or {})


def _with_vehicle(doc, updates: Mapping[str, Any]) -> dict[str, Any]:
    out = _copy(doc)
    v = out.setdefault("vehicle", {})
    ov = dict(v.get("overrides") or {})
    for k, val in updates.items():
        if isinstance(val, dict):
            ov[k] = {**(ov.get(k) or {}), **val}
        else:
            ov[k] = val
    v["overrides"] = ov
    return out


ATTRACTION_RANGE_N = (10.0e3, 20.0e3)


def _attr_values(doc, state):
    return (ATTRACTION_RANGE_N[0] / 1e3, ATTRACTION_RANGE_N[1] / 1e3)


def _attr_apply(doc, state, end):
    return _with_vehicle(doc, {"lim": {"attraction_ref": ATTRACTION_RANGE_N[0 if end == "low" else 1]}}), state


YAW_FACTORS = (0.8, 1.2)


def _yaw_values(doc, state):
    kx = _vehicle_param(doc).primary_stiffness[0]
    return (round(kx * YAW_FACTORS[0] / 1e6, 6), round(kx * YAW_FACTORS[1] / 1e6, 6))


def _yaw_apply(doc, state, end):
    kx, ky, kz = _vehicle_param(doc).primary_stiffness
    f = YAW_FACTORS[0 if end == "low" else 1]
    return _with_vehicle(doc, {"primary_stiffness": [kx * f, ky, kz]}), state


CRUSH_PAYLOAD_KG = 300 * 70.0


def _load_values(doc, state):
    m = _vehicle_param(doc).car_body_mass
    return (round(m / 1e3, 6), round((m + CRUSH_PAYLOAD_KG) / 1e3, 6))


def _load_apply(doc, state, end):
    m = _vehicle_param(doc).car_body_mass
    return _with_vehicle(doc, {"car_body_mass": m if end == "low" else m + CRUSH_PAYLOAD_KG}), state


_WHEEL = _profile_swap("wheel")
_RAIL = _profile_swap("rail")

#: The parameters of the study, in table order.
SENSITIVITY_PARAMETERS: dict[str, Perturbation] = {p.name: p for p in (
    Perturbation("friction", "-", f"tread and flange coefficient ±{FRICTION_DELTA:g} about the scenario's",
                 f"assumed: a third of the dry range 0.3-0.6 ({_OLOFSSON_LEWIS})", _friction_values, _friction_apply),
    Perturbation("gauge", "mm", "the track gauge at the narrow and the wide end of the section's gauge tolerance",
                 "the scenario's gauge tolerance (default 49 CFR §213.53(b) for the spectrum's FRA class, "
                 "backend.physics.track.tolerance)", _gauge_values, _gauge_apply),
    Perturbation("irregularity_amplitude", "x", f"irregularity scale ×{AMPLITUDE_FACTORS[0]:g} / ×{AMPLITUDE_FACTORS[1]:g}",
                 "assumed: ±25 % of the rms (no source found for the scatter of a site's irregularity about "
                 "its class spectrum)", _amp_values, _amp_apply),
    Perturbation("wheel_state", "", "new wheel (the scenario's) against the measured worn wheel Car7422",
                 "the measured profiles of the sweep's wear states (backend/physics/assessment/data/README)",
                 *_WHEEL),
    Perturbation("rail_state", "", "new rail (the scenario's) against the measured worn rail site_b_hr",
                 "the measured profiles of the sweep's wear states (backend/physics/assessment/data/README)",
                 *_RAIL),
    Perturbation("motor_attraction", "kN", "LIM attraction per motor at the reference gap 10 / 20 kN",
                 "assumed range of backend.physics.vehicle.parameters.LimParameters.attraction_ref (Zhou2023 "
                 "gives no value)", _attr_values, _attr_apply),
    Perturbation("primary_yaw_stiffness", "MN/m", "primary longitudinal stiffness (the wheelset yaw stiffness "
                 f"k_px·d_w²) ×{YAW_FACTORS[0]:g} / ×{YAW_FACTORS[1]:g}",
                 "assumed: ±20 % for an elastomer spring's stiffness", _yaw_values, _yaw_apply),
    Perturbation("car_load", "t", "car body mass tare (the parameter set's) and crush (+21 t)",
                 "assumed crush payload 300 passengers × 70 kg on a 17 m metro car", _load_values, _load_apply),
)}


def _scenario_doc(scenario: Any) -> dict[str, Any]:
    from backend.physics.scenario import Scenario, load_scenario

    if isinstance(scenario, Scenario):
        return scenario.model_dump(exclude_none=True)
    if isinstance(scenario, Mapping):
        return dict(scenario)
    return load_scenario(scenario).model_dump(exclude_none=True)


def boundary_speeds(decision: Decision, speeds: Sequence[float]) -> list[float]:
    """The speeds [m/s] the study re-runs: the last safe and the first failing one (those that exist)."""
    out = [v for v in (decision.safe_speed, decision.first_failing_speed) if v is not None]
    return sorted(set(out)) if out else [min(speeds)]


def sensitivity_cost(n_parameters: int, n_speeds: int, n_seeds: int) -> int:
    """Simulations of one state's study: parameters × 2 ends × speeds × seeds."""
    return n_parameters * 2 * n_speeds * n_seeds


def study_state(
    result: Any,
    state: str,
    evaluator: Callable[[Any, Any], Any],
    *,
    parameters: Sequence[str] | None = None,
    seeds: int = 1,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The sensitivity rows of one state of a :class:`~backend.physics.assessment.sweep.SweepResult`.

    Parameters
    ----------
    result : SweepResult
        The sweep whose decision is studied (its runs give the base margin).
    state : str
        Wear state.
    evaluator : callable
        ``evaluator(case, profile) -> RunAssessment`` (the sweep's).
    parameters : sequence of str, optional
        Names of :data:`SENSITIVITY_PARAMETERS` (default all).
    seeds : int
        How many of the decision's seeds are re-run (≥ 1): those with the lowest margin of the
        governing criterion at its speed, worst first (the seeds that set a worst-of-seeds or
        high-percentile statistic; ties in seed order).

    Returns
    -------
    (rows, cost)
        Rows ``{parameter, low, high, unit, margin_low, margin_high, safe_speed_low_kmh,
        safe_speed_high_kmh, criterion, speed_kmh, margin, uncertainty, source}`` (margins of the
        governing criterion at its speed; ``margin`` the base) and ``{runs, case_time_s, seeds,
        speeds_kmh, note}``.
    """
    names = list(SENSITIVITY_PARAMETERS) if parameters is None else list(parameters)
    for n in names:
        if n not in SENSITIVITY_PARAMETERS:
            raise SweepRequestError(f"sensitivity: unknown parameter {n!r}; accepted: {', '.join(SENSITIVITY_PARAMETERS)}")
    if isinstance(seeds, bool) or not isinstance(seeds, int) or seeds < 1:
        raise SweepRequestError(f"sensitivity: seeds must be an integer >= 1, got {seeds!r}")
    request = result.request
    profile = request.profile
    decision: Decision = result.decisions[state]
    if decision.governing_criterion is None or decision.governing_speed is None:
        return [], {"runs": 0, "case_time_s": 0.0, "note": "no governing criterion"}
    decided_seeds = sorted({sd for (st, _v, sd) in result.runs if st == state})
    gov_c, gov_v = decision.governing_criterion, decision.governing_speed

    def governing_margin(sd: int) -> float:
        row = result.runs[(state, gov_v, sd)].criteria.get(gov_c) if (state, gov_v, sd) in result.runs else None
        m = None if row is None else row.margin
        return float("inf") if m is None else float(m)

    # a seed on which the governing criterion holds easily shows none of the perturbation's effect
    # on the statistic: the worst seeds are the ones re-run
    use_seeds = sorted(decided_seeds, key=governing_margin)[:seeds]
    tested = sorted(result.tables[state])
    probe = boundary_speeds(decision, tested)
    doc = _scenario_doc(request.scenario)
    gov, gov_speed = decision.governing_criterion, decision.governing_speed

    def table_at(runs_at: Mapping[int, Any]) -> dict[str, Any]:
        return combine_seeds_statistic([runs_at[sd] for sd in use_seeds], profile.decision_statistic,
                                       profile.decision_percentile)

    base_tables = {v: table_at({sd: result.runs[(state, v, sd)] for sd in use_seeds}) for v in probe}
    base_margin = result.tables[state][gov_speed][gov].margin if gov in result.tables[state][gov_speed] else None
    from .sweep import WEAR_STATES

    known_before = set(WEAR_STATES)
    try:
        rows, runs, case_time = _perturb_all(names, doc, state, probe, use_seeds, tested, gov, gov_speed, base_margin,
                                             base_tables, result, request, profile, evaluator, table_at)
    finally:  # the wheel and rail variants are registered for these runs only
        for extra in set(WEAR_STATES) - known_before:
            del WEAR_STATES[extra]
    cost = {"runs": runs, "case_time_s": case_time, "seeds": use_seeds,
            "speeds_kmh": [round(v * 3.6, 9) for v in probe],
            "note": "boundary speeds re-run, other tested speeds kept from the sweep: the safe speed "
                    "can move by one grid step at most"}
    return rows, cost


def _perturb_all(names, doc, state, probe, use_seeds, tested, gov, gov_speed, base_margin, base_tables, result,
                 request, profile, evaluator, table_at) -> tuple[list[dict[str, Any]], int, float]:
    from .sweep import SweepCase, with_friction_state

    # with a friction mix each seed runs on its own friction state: the perturbations apply to that
    # seed's scenario (the friction ends are then about the seed's state)
    mix = request.friction
    seed_docs = {sd: (doc if mix is None else with_friction_state(doc, mix.state_of(sd))) for sd in use_seeds}
    rows: list[dict[str, Any]] = []
    runs = 0
    case_time = 0.0
    for name in names:
        p = SENSITIVITY_PARAMETERS[name]
        low, high = p.values(seed_docs[use_seeds[0]], state)
        row: dict[str, Any] = {"parameter": name, "low": low, "high": high, "unit": p.unit}
        for end in ("low", "high"):
            applied = {sd: p.apply(seed_docs[sd], state, end) for sd in use_seeds}
            perturbed = {}
            refused = None
            for v in probe:
                at = {}
                for sd in use_seeds:
                    sdoc, sstate = applied[sd]
                    t0 = time.perf_counter()
                    try:
                        at[sd] = evaluator(SweepCase(sdoc, v, sstate, sd, request.cars), profile)
                    except ValueError as exc:
                        # the model refuses the perturbed input (e.g. a gauge the profiles do not fit):
                        # this end is unresolved, with the reason, not a number
                        refused = f"at {v * 3.6:g} km/h, seed {sd}: {exc}"
                        break
                    except Exception as exc:
                        raise SweepRequestError(f"sensitivity {name} {end} at {v * 3.6:g} km/h, seed {sd} "
                                                f"failed: {exc}") from exc
                    finally:
                        case_time += time.perf_counter() - t0
                        runs += 1
                if refused is not None:
                    break
                perturbed[v] = _shifted(result.tables[state][v], base_tables[v], table_at(at))
            if refused is not None:
                row[f"margin_{end}"] = None
                row[f"safe_speed_{end}_kmh"] = None
                row[f"unresolved_{end}"] = refused
                continue
            merged = {v: perturbed.get(v, result.tables[state][v]) for v in tested}
            dec = decide(merged)
            crit = perturbed[gov_speed].get(gov)
            row[f"margin_{end}"] = None if crit is None else crit.margin
            row[f"safe_speed_{end}_kmh"] = None if dec.safe_speed is None else round(dec.safe_speed * 3.6, 9)
        row.update({"criterion": gov, "speed_kmh": round(gov_speed * 3.6, 9), "margin": base_margin,
                    "uncertainty": p.uncertainty, "source": p.source})
        rows.append(row)
    return rows, runs, case_time


def _shifted(full: Mapping[str, Any], base: Mapping[str, Any], pert: Mapping[str, Any]) -> dict[str, Any]:
    """The decision's criteria at one speed moved by the perturbation's change on the short seed set:
    value = full + (perturbed − base), both on the same seeds (equal to the perturbed statistic when
    the set is the decision's own seeds); margin and verdict from the moved value."""
    import math

    from .run import margin as _margin

    out: dict[str, Any] = {}
    for key, r in full.items():
        b, p = base.get(key), pert.get(key)
        if r.value is None or b is None or p is None or b.value is None or p.value is None:
            out[key] = r if p is None else p
            continue
        v = float(p.value) if not all(math.isfinite(float(x)) for x in (r.value, b.value, p.value)) \
            else float(r.value) + float(p.value) - float(b.value)
        out[key] = r if r.limit is None else _replace(r, value=v, margin=_margin(v, r.limit), passed=v <= r.limit)
    return out


def with_sensitivity(result: Any, evaluator: Callable[[Any, Any], Any], *, parameters: Sequence[str] | None = None,
                     seeds: int = 1) -> dict[str, dict[str, Any]]:
    """Fill every state's ``Decision.sensitivity`` of ``result`` in place; returns the cost per state."""
    costs = {}
    for state in list(result.decisions):
        dec = result.decisions[state]
        if dec.resolved is False:
            costs[state] = {"runs": 0, "case_time_s": 0.0, "note": "decision not resolved"}
            continue
        rows, cost = study_state(result, state, evaluator, parameters=parameters, seeds=seeds)
        result.decisions[state] = _replace(dec, sensitivity=tuple(rows))
        costs[state] = cost
    return costs


__all__ = [
    "SENSITIVITY_PARAMETERS",
    "Perturbation",
    "boundary_speeds",
    "sensitivity_cost",
    "study_state",
    "with_sensitivity",
]
