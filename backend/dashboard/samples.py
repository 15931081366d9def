"""Synthetic result rows (a decided sweep with its runs, a wear forecast with predicted profiles)
for the dashboard's browser tests and ``benchmarks/pages.py``.

They are written through the result domains' own models and services
(``backend.decisions.service.write_decision``, ``backend.simulations.service.store_run``) so the
pages read them exactly as they read the rows of real jobs; only the numbers are synthetic:

- sweep: a trapezoidal flange-force pulse on car 3 axle 1 whose time above Q/P 0.8 grows with
  speed (the Zhou2023 §4 pattern: new-new safe to 20 km/h, new-worn to 15, worn-worn within
  limits), assessed by the real ``zhou2023`` criteria (``assess_run``);
- forecast: S1002 worn by a flange-root and a tread Gaussian whose depth grows linearly with
  mileage, reported at 30 000 / 60 000 / 90 000 km, the measures computed by the real
  ``measure_wheel``; two 60E1 rails of an R 300 m curve worn along the normal by the wear
  loop's own ``apply_depth`` — the outer rail at the 45° gauge corner (peak 1 mm at 90 000 km)
  and on the crown (0.3 mm), the inner rail on the crown (0.3 mm) — every 10 000 km, their
  W1/W2/W3 from the real ``rail_measures``, written by the forecasts domain's own
  ``rail_results`` / ``write_rail_results``.

Nothing here runs a dynamics simulation: the whole sample is written in about a second.
"""

from __future__ import annotations

import uuid
from datetime import date, timedelta
from pathlib import Path
from typing import Any

import numpy as np

FS = 500.0  # sample rate of the synthetic channels [Hz]
P0 = 120e3  # static axle load [N] (Zhou2023 Table 2)
DURATION_S = {  # time above Q/P 0.8 of the worst wheel per (state, speed km/h) [s]
    "new-new": {5: 0.0, 10: 0.004, 15: 0.008, 20: 0.012, 25: 0.024},
    "new-worn": {5: 0.0, 10: 0.006, 15: 0.012, 20: 0.02, 25: 0.03},
    "worn-worn": {5: 0.0, 10: 0.0, 15: 0.0, 20: 0.0, 25: 0.0},
}
WHEELSETS = ((3, 1), (3, 2))
SCENARIO = Path(__file__).resolve().parents[2] / "examples" / "zhou2023-yard.toml"


def _effect(scenario: Any) -> float:
    """Synthetic effect of a sensitivity perturbation on the pulse [s]: +0.1 s per unit of tread friction
    above 0.3, +8 ms per unit of irregularity scale above 1, +0.2 ms per tonne of car body above 42.8 t."""
    if not isinstance(scenario, dict):
        return 0.0
    tread = (scenario.get("friction") or {}).get("tread", 0.3)
    scale = (scenario.get("irregularity") or {}).get("scale", 1.0)
    body = ((scenario.get("vehicle") or {}).get("overrides") or {}).get("car_body_mass", 42800.0)
    return 0.1 * (tread - 0.3) + 0.008 * (scale - 1.0) + 0.2e-3 * (body - 42800.0) / 1e3


def _channels(state: str, speed_ms: float, seed: int, extra_s: float = 0.0) -> dict[str, np.ndarray]:
    n = int(FS * 1.5) + 1
    t = np.arange(n) / FS
    q = np.zeros((4, n))
    p = np.full((4, n), P0 / 2)
    d = DURATION_S.get(state.split("~")[0], {}).get(round(speed_ms * 3.6), 0.0)
    if d > 0:
        d = max(0.002, d + 0.001 * seed + extra_s)
        ramp = 0.01
        top = d - 2 * 0.2 * ramp
        up = np.clip((t - 0.7) / ramp, 0, 1)
        down = np.clip((0.7 + 2 * ramp + top - t) / ramp, 0, 1)
        q[0] = P0 / 2 * np.minimum(up, down)
        p[1] = P0 / 2 * (1 - 0.25 * np.minimum(up, down))  # the other wheel of the axle unloads
    elif state.split("~")[0] == "worn-worn":
        q[0] = 0.7 * P0 / 2 * np.exp(-(((t - 1.0) / 0.05) ** 2))
    s = speed_ms * t
    rng = np.random.default_rng(seed)
    a = 0.15 + 0.2 * speed_ms * 3.6 / 25.0  # body acceleration amplitude [m/s²], growing with speed
    phase = rng.uniform(0, 2 * np.pi, 3)
    body_lat = np.stack([a * np.sin(2 * np.pi * 1.2 * t + ph) + 0.02 * rng.standard_normal(n) for ph in phase])[None]
    body_ver = np.stack([0.8 * a * np.sin(2 * np.pi * 1.6 * t + ph) + 0.02 * rng.standard_normal(n) for ph in phase])[None]
    return {
        "time": t, "reference_chainage": s + 30.0, "speed": np.full(n, speed_ms),
        "wheelset_chainage": np.vstack([s + 32.0, s + 30.0]),
        "wheel_lateral_force_Q": q, "wheel_vertical_force_P": p,
        "wheel_lateral_force_track": np.vstack([q[0], -q[1] * 0, q[2] * 0, q[3] * 0]),
        "attack_angle": np.vstack([0.004 * np.sin(2 * np.pi * 0.5 * t), 0.002 * np.sin(2 * np.pi * 0.5 * t + 1)]),
        "wheelset_lateral_displacement": np.vstack([0.006 * np.tanh(4 * (t - 0.5)), 0.004 * np.tanh(4 * (t - 0.6))]),
        "body_acceleration_lateral": body_lat,
        "body_acceleration_vertical": body_ver,
        "lim_air_gap": np.vstack([0.010 + 0.0005 * np.sin(2 * np.pi * 1.3 * t)]),
    }


def _summary(ch: dict[str, np.ndarray]) -> dict[str, Any]:
    wheels = []
    for i, (car, axle) in enumerate([w for w in WHEELSETS for _ in (0, 1)]):
        side = "left" if i % 2 == 0 else "right"
        q, p = ch["wheel_lateral_force_Q"][i], ch["wheel_vertical_force_P"][i]
        wheels.append({"car": car, "axle": axle, "side": side, "max_q_over_p": float(np.max(q / p)),
                       "max_lateral_force_kN": float(q.max() / 1e3), "max_vertical_force_kN": float(p.max() / 1e3),
                       "min_vertical_force_kN": float(p.min() / 1e3)})
    t = ch["time"]
    return {"outcome": {"status": "completed", "message": "run completed (synthetic sample)"},
            "simulated_time_s": float(t[-1]), "wall_time_s": 0.0, "wheels": wheels,
            "axles": [{"car": c, "axle": a} for c, a in WHEELSETS], "cars": [{"car": 3}],
            "synthetic": True}


def sample_evaluator(case: Any, profile: Any) -> Any:
    """Sweep evaluator on the synthetic channels, assessed by the real criteria."""
    from backend.physics.assessment import RunChannels, assess_run

    ch = _channels(case.state, case.speed, case.seed, _effect(case.scenario))
    rc = RunChannels(time=ch["time"], wheelsets=WHEELSETS, wheelset_chainage=ch["wheelset_chainage"],
                     wheel_lateral_force=ch["wheel_lateral_force_Q"].reshape(2, 2, -1),
                     wheel_vertical_force=ch["wheel_vertical_force_P"].reshape(2, 2, -1),
                     static_axle_load=P0, speed=case.speed,
                     body_cars=(3, 3, 3), body_points=("front", "centre", "rear"),
                     body_acceleration_lateral=ch["body_acceleration_lateral"][0],
                     body_acceleration_vertical=ch["body_acceleration_vertical"][0])
    return assess_run(rc, profile.with_overrides({"filter_cutoff": 1e6}))


def seed_sample_sweep(session_factory: Any, *, speeds_kmh: tuple[float, ...] = (5, 10, 15, 20, 25),
                      states: tuple[str, ...] = ("new-new", "new-worn", "worn-worn"), seed: int = 1,
                      trigger: str = "sample", cars: int | None = None, seeds: int = 1,
                      percentile: float | None = None, sensitivity: bool = False,
                      friction: tuple[tuple[str, ...], tuple[float, ...]] | None = None) -> int:
    """A decided sweep on ``zhou2023-yard`` with one stored run per (state, speed, seed); its id
    (``trigger="demo"`` stands for the demo's reduced sweep). ``seeds`` > 1 runs seeds 0 .. seeds-1
    (each adds 1 ms to the pulse), ``percentile`` decides on that percentile over them,
    ``sensitivity`` fills the decisions' sensitivity rows (:func:`sample_evaluator`'s effects) and
    ``friction`` (states, shares) gives each seed its friction state (recorded; the sample's pulse
    does not depend on it)."""
    from backend.decisions.models import Sweep
    from backend.decisions.service import write_decision
    from backend.physics.assessment.sweep import make_request, run_sweep, sweep_friction_mix
    from backend.physics.scenario import load_scenario
    from backend.simulations.recording import RecordingPolicy
    from backend.simulations.service import store_run

    scenario = load_scenario(SCENARIO)
    overrides = {} if percentile is None else {"decision_statistic": "percentile", "decision_percentile": percentile}
    request = make_request(scenario, [v / 3.6 for v in speeds_kmh], states=list(states), seeds=seeds,
                           profile="zhou2023", overrides=overrides or None,
                           friction=None if friction is None else sweep_friction_mix(*friction))
    result = run_sweep(request, sample_evaluator, max_workers=1)
    if sensitivity:
        from backend.physics.assessment.sensitivity import with_sensitivity

        with_sensitivity(result, sample_evaluator)
    job_id = str(uuid.uuid4())
    with session_factory() as session:
        sweep = Sweep(job_id=job_id, line_name="zhou2023-yard", profile="zhou2023", speeds_kmh=list(speeds_kmh),
                      states=list(states), seeds=[seed] if seeds == 1 else list(request.seeds), cars=cars,
                      overrides=overrides, status="deciding", trigger=trigger)
        session.add(sweep)
        session.flush()
        write_decision(session, sweep, scenario, result)
        session.commit()
        sweep_id = sweep.id
        for case in request.cases():
            ch = _channels(case.state, case.speed, case.seed)
            run_assessment = result.runs.get((case.state, case.speed, case.seed))
            assessment = None if run_assessment is None else run_assessment.to_dict()
            store_run(session, job_id=job_id, state=case.state, speed_kmh=round(case.speed * 3.6, 9), seed=case.seed,
                      summary=_summary(ch), channels=ch, assessment=assessment, sweep_id=sweep_id, trigger=trigger,
                      recording=RecordingPolicy.full())  # 1.5 s synthetic channels: kept as made
    return int(sweep_id)


def _worn(lat: np.ndarray, h: np.ndarray, depth_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """A wheel profile [mm] with flange-root and tread wear of peak ``depth_mm`` (canonical frame)."""
    wear = depth_mm * (np.exp(-(((lat - 30.0) / 5.0) ** 2)) + 0.6 * np.exp(-(((lat - 70.0) / 12.0) ** 2)))
    return lat, h - wear


def seed_sample_forecast(session_factory: Any, *, wheel_id: int | None = None, fleet_id: int | None = None,
                         measurement_id: int | None = None, report_km: tuple[float, ...] = (30000, 60000, 90000),
                         depth_per_km_mm: float = 1.5 / 90000, km_per_day: float = 400.0) -> int:
    """A finished forecast with predicted profiles of two wheels (axle1_left, axle1_right); its id.

    From the measurement ``measurement_id`` when given (as a forecast of a measured wheel starts),
    else from S1002 with the 0 km profile stored as the start.
    """
    from backend.database import utcnow
    from backend.forecasts.models import PredictedProfile, WearForecast, WheelForecast
    from backend.physics.profiles import Profile, measure_wheel, standard_profile
    from backend.physics.wear.mileage import WEAR_MODEL_VERSION
    from backend.profiles.models import pack_coords

    if measurement_id is not None:
        from backend.profiles.models import ProfileMeasurement

        with session_factory() as session:
            lat0, h0 = session.get(ProfileMeasurement, measurement_id).coordinates_mm()
        mileages: tuple[float, ...] = tuple(report_km)
    else:
        ref = standard_profile("S1002")
        lat0, h0 = np.asarray(ref.lateral) * 1e3, np.asarray(ref.height) * 1e3
        mileages = (0.0, *report_km)
    start = date(2026, 1, 15)
    reports: list[dict[str, Any]] = []
    series: dict[str, list[tuple[float, dict[str, float]]]] = {}
    with session_factory() as session:
        fc = WearForecast(job_id=str(uuid.uuid4()), wheel_id=wheel_id, fleet_id=fleet_id,
                          measurement_id=measurement_id, status="done", steps_done=len(report_km),
                          params={"scenario": "ding2022-line", "to_km": max(report_km), "report_km": list(report_km),
                                  "synthetic": True}, trigger="sample", start_date=start, km_per_day=km_per_day,
                          finished_at=utcnow())
        session.add(fc)
        session.flush()
        for wheel, factor in (("axle1_left", 1.0), ("axle1_right", 0.8)):
            for km in mileages:
                lat, h = _worn(lat0, h0, depth_per_km_mm * km * factor)
                m = measure_wheel(Profile("wheel", lat / 1e3, h / 1e3))
                measures = {"flange_thickness_mm": m.flange_thickness * 1e3, "flange_height_mm": m.flange_height * 1e3,
                            "qr_mm": m.qr * 1e3, "max_depth_mm": depth_per_km_mm * km * factor,
                            "worn_area_mm2": float(np.trapezoid(h0 - h, lat))}
                series.setdefault(wheel, []).append((km, measures))
                session.add(PredictedProfile(forecast_id=fc.id, wheel=wheel, wheel_id=wheel_id if factor == 1.0 else None,
                                             mileage_km=km, source="start" if km == 0 else "predicted",
                                             points=int(lat.size), coords=pack_coords(lat, h), measures=measures))
        for km in report_km:
            reports.append({"mileage_km": km, "wheels": {w: dict(next(ms for k, ms in s if k == km)) for w, s in series.items()}})
        limits = {"flange_thickness_mm": 27.5, "flange_height_mm": 36.0, "qr_mm": 6.5}
        forecast_doc: dict[str, Any] = {}
        for wheel, s in series.items():
            kms = np.array([k for k, _ in s])
            if kms.size < 2:
                continue
            doc: dict[str, Any] = {}
            for measure, limit in limits.items():
                vals = np.array([ms[measure] for _, ms in s])
                slope = (vals[-1] - vals[0]) / (kms[-1] - kms[0])
                km_lim = None if slope == 0 else float(kms[0] + (limit - vals[0]) / slope)
                if km_lim is not None and km_lim <= 0:
                    km_lim = None
                km_to_limit = km_lim if km_lim is not None and km_lim <= 3 * kms[-1] else None  # within the horizon
                doc[measure] = km_to_limit
                session.add(WheelForecast(forecast_id=fc.id, wheel=wheel, wheel_id=wheel_id if wheel == "axle1_left" else None,
                                          measure=measure, limit=limit, km_to_limit=km_to_limit,
                                          date_to_limit=(start + timedelta(days=km_to_limit / km_per_day)
                                                         if km_to_limit is not None else None),
                                          within_horizon=km_to_limit is not None))
            forecast_doc[wheel] = {"limit_reached_km": doc}
        _sample_rails(session, fc.id, report_km)
        fc.result = {"reports": reports, "forecast": forecast_doc, "mileage_km": [0.0, *report_km],
                     "worn_area_mm2": {w: [ms["worn_area_mm2"] for _, ms in s] for w, s in series.items()},
                     "synthetic": True, "wear_model_version": WEAR_MODEL_VERSION}
        session.commit()
        return int(fc.id)


#: Axle passages per vehicle km of the sample rails (150 trains of 24 axles a day, 400 km a day).
SAMPLE_PASSES_PER_KM = 150 * 24 / 400.0
SAMPLE_RAIL_SITE = "R300_right"
#: Peak wear depth at 90 000 km [m]: (gauge corner, crown) per side of the sample curve.
SAMPLE_RAIL_DEPTH = {"left": (1.0e-3, 0.3e-3), "right": (0.0, 0.3e-3)}


def _sample_rails(session: Any, forecast_id: int, report_km: tuple[float, ...], step_km: float = 10000.0) -> None:
    """Rail rows of the sample forecast (see the module docstring), through ``rail_results``."""
    from backend.forecasts.rails import rail_results, write_rail_results
    from backend.physics.profiles import standard_profile
    from backend.physics.vehicle import parameter_set
    from backend.physics.wear import curves
    from backend.physics.wear.measures import rail_measures
    from backend.physics.wear.mileage import WearPrediction, WearState
    from backend.physics.wear.update import apply_depth

    rail = standard_profile("60E1")
    lat, h = curves.as_arrays(rail)
    s = curves.arc_length(lat, h)
    s = s - s[int(np.argmin(np.abs(lat)))]
    slope = np.gradient(h, s)
    corner = s[int(np.argmin(np.abs(slope + np.sqrt(0.5)) + 10.0 * (lat < 0)))]  # the 45° gauge corner
    shape = {side: g * np.exp(-(((s - corner) / 0.004) ** 2)) + c * np.exp(-((s / 0.012) ** 2))
             for side, (g, c) in SAMPLE_RAIL_DEPTH.items()}
    horizon = max(report_km)
    kms = [float(k) for k in np.arange(0.0, horizon + 1.0, step_km)]
    pred = WearPrediction(km=kms)
    for side, depth in shape.items():
        key = (SAMPLE_RAIL_SITE, side)
        for km in kms:
            prof = rail if km == 0 else apply_depth(rail, depth * km / horizon, 0.001, "rail").profile
            pred.rail_passes.setdefault(key, []).append(SAMPLE_PASSES_PER_KM * km)
            pred.rail_measures.setdefault(key, []).append(rail_measures(prof, rail))
            pred.rail_worn_area.setdefault(key, []).append(curves.area_between(lat, h, *curves.as_arrays(prof)))
            if km in report_km:
                pred.reports.setdefault(km, WearState({}, {})).rails[key] = prof
    axle_mass_t = parameter_set("Ding2022").car_mass / 4.0 / 1000.0
    start = {(SAMPLE_RAIL_SITE, side): rail for side in shape}
    write_rail_results(session, forecast_id, rail_results(pred, start, axle_mass_t=axle_mass_t))
