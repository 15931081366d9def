"""Read models of the dashboard: one answer per page where the domain routes would need many.

``fleet_overview``: every wheel with its latest measurement (Sd, Sh, qR, diameter, LIM air
gap), the alarms of that measurement, the latest forecast per wheel (km and date to each
limit, when the forecasts domain is installed) and the decisions where the posted speed is
above the safe speed (when the decisions domain is installed). Reads the other domains'
tables through their models; never writes.
"""

from __future__ import annotations

import importlib
import logging
from pathlib import Path
from typing import Any, NotRequired, TypedDict

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from backend.demo import DEMO_TRIGGER
from backend.fleet.models import Axle, Fleet, Vehicle, Wheel
from backend.fleet.service import NEW_DIAMETER_MM, NOMINAL_AIR_GAP_MM, air_gap_mm
from backend.physics.profiles import DEFAULT_LIMIT_SET
from backend.profiles.models import ProfileAlarm, ProfileMeasurement

log = logging.getLogger(__name__)

#: Measures shown per wheel (boundary names).
WHEEL_MEASURES = ("flange_thickness_mm", "flange_height_mm", "qr_mm", "diameter_mm")


def _optional(module: str) -> Any:
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name and module.startswith(exc.name):
            return None
        raise


def fleet_overview(session: Session, *, fleet: str | None = None, nominal_gap_mm: float = NOMINAL_AIR_GAP_MM,
                   new_diameter_mm: float = NEW_DIAMETER_MM, decisions_sweep: int | None = None,
                   decisions_demo: bool = True) -> dict[str, Any]:
    q = (select(Wheel.id, Wheel.side, Axle.axle, Vehicle.car, Fleet.name, Fleet.id)
         .join(Axle, Axle.id == Wheel.axle_id).join(Vehicle, Vehicle.id == Axle.vehicle_id)
         .join(Fleet, Fleet.id == Vehicle.fleet_id))
    if fleet:
        q = q.where(Fleet.name == fleet)
    sets = fleet_limit_sets(session)
    wheels = {wid: {"id": wid, "fleet": fname, "fleet_id": fid, "car": car, "axle": axle, "side": side,
                    "label": f"{fname}/{car}/{axle}/{side}", "measurements": 0, "latest": None, "alarms": [],
                    "alarm_level": None, "air_gap_mm": None, "forecast": None,
                    "limit_set": sets["by_fleet"].get(fid, DEFAULT_LIMIT_SET.name)}
              for wid, side, axle, car, fname, fid in session.execute(q)}
    if wheels:
        cols = (ProfileMeasurement.id, ProfileMeasurement.wheel_id, ProfileMeasurement.mileage_km,
                ProfileMeasurement.measured_on, ProfileMeasurement.alarm_level, ProfileMeasurement.source_filename,
                *[getattr(ProfileMeasurement, m) for m in WHEEL_MEASURES])
        mq = (select(*cols).where(ProfileMeasurement.wheel_id.in_(list(wheels)))
              .order_by(ProfileMeasurement.wheel_id, ProfileMeasurement.mileage_km.is_(None),
                        ProfileMeasurement.mileage_km, ProfileMeasurement.measured_on, ProfileMeasurement.id))
        latest_ids: dict[int, int] = {}
        for row in session.execute(mq):
            mid, wid, km, on, level, src, *values = row
            w = wheels[wid]
            w["measurements"] += 1
            w["latest"] = {"measurement_id": mid, "mileage_km": km, "measured_on": on, "source_filename": src,
                           **dict(zip(WHEEL_MEASURES, values, strict=True))}
            w["alarm_level"] = level
            latest_ids[wid] = mid
        for w in wheels.values():
            if w["latest"] is not None:
                w["air_gap_mm"] = air_gap_mm(w["latest"]["diameter_mm"], nominal_gap_mm=nominal_gap_mm,
                                             new_diameter_mm=new_diameter_mm)
        if latest_ids:
            aq = select(ProfileAlarm).where(ProfileAlarm.measurement_id.in_(list(latest_ids.values())))
            for a in session.scalars(aq.order_by(ProfileAlarm.id)):
                if a.wheel_id in wheels:
                    wheels[a.wheel_id]["alarms"].append({"measure": a.measure, "level": a.level, "bound": a.bound,
                                                         "value_mm": a.value_mm, "limit_mm": a.limit_mm})
        _attach_forecasts(session, wheels)
    items = sorted(wheels.values(), key=lambda w: (w["fleet"], w["car"], w["axle"], w["side"]))
    used = {w["limit_set"] for w in items} or {DEFAULT_LIMIT_SET.name}
    shown = next(iter(used)) if len(used) == 1 else DEFAULT_LIMIT_SET.name
    gap = sets["sets"].get(shown, {}).get("limits", {}).get("lim_air_gap_mm") or {}
    return {
        "items": items,
        "total": len(items),
        "fleets": sorted({w["fleet"] for w in items}),
        "air_gap": {"nominal_gap_mm": nominal_gap_mm, "new_diameter_mm": new_diameter_mm,
                    "band_mm": [gap.get("min_mm"), gap.get("max_mm")], "limit_set": shown,
                    "source": "gap = nominal − (new radius − current radius); band: the limit set's lim_air_gap_mm"},
        "limit_sets": {name: ls for name, ls in sets["sets"].items() if name in used},
        "decisions": decision_summary(session, sweep_id=decisions_sweep, demo=decisions_demo),
        "notes": _demo_notes({w["fleet"] for w in items}),
        "results": latest_results(session),
    }


def fleet_limit_sets(session: Session) -> dict[str, Any]:
    """``by_fleet``: fleet id -> the name of its limit set; ``sets``: name -> ``{name, source,
    limits: {measure: {min_mm, max_mm, warning_band_mm}}}`` of every set a fleet uses (and the
    default): the one set per fleet its alarms were raised and its forecasts are judged by."""
    from sqlalchemy.orm import selectinload

    from backend.fleet.service import fleet_limit_set, limits_to_api

    by_fleet: dict[int, str] = {}
    sets = {DEFAULT_LIMIT_SET.name: {"name": DEFAULT_LIMIT_SET.name, "source": DEFAULT_LIMIT_SET.source,
                                     "limits": limits_to_api(DEFAULT_LIMIT_SET)}}
    for f in session.scalars(select(Fleet).options(selectinload(Fleet.limit_set))):
        ls = fleet_limit_set(f)
        by_fleet[f.id] = ls.name
        sets.setdefault(ls.name, {"name": ls.name, "source": ls.source, "limits": limits_to_api(ls)})
    return {"by_fleet": by_fleet, "sets": sets}


def _demo_notes(fleets: set[str]) -> list[str]:
    from backend.dashboard.demo import DEMO_FLEET_NAME, DEMO_NOTE

    return [DEMO_NOTE] if DEMO_FLEET_NAME in fleets else []


def _attach_forecasts(session: Session, wheels: dict[int, dict[str, Any]]) -> None:
    """The latest forecast of each wheel (``wheel_forecast`` rows of its newest forecast)."""
    models = _optional("backend.forecasts.models")
    if models is None:
        return
    wf, fc = models.WheelForecast, models.WearForecast
    q = (select(wf.wheel_id, wf.forecast_id, wf.wheel, wf.measure, wf.limit, wf.km_to_limit, wf.date_to_limit,
                wf.within_horizon, fc.created_at, fc.job_id, wf.bound, fc.trigger, fc.params, fc.finished_at)
         .join(fc, fc.id == wf.forecast_id)
         .where(wf.wheel_id.in_(list(wheels)), fc.status == "done")
         .order_by(wf.wheel_id, fc.created_at.desc(), wf.forecast_id.desc(), wf.measure))
    try:
        rows = list(session.execute(q))
    except Exception:  # a schema mid-migration must not take the overview down
        log.exception("forecasts for the fleet overview failed")
        session.rollback()
        return
    for wid, fid, wheel, measure, limit, km, on, within, created, job_id, bound, trigger, params, finished in rows:
        w = wheels.get(wid)
        if w is None:
            continue
        f = w["forecast"]
        if f is None:
            f = w["forecast"] = {"forecast_id": fid, "job_id": job_id, "wheel": wheel, "created_at": created,
                                 "limits": {}, "provenance": forecast_provenance(fid, trigger, params, created, finished)}
        if f["forecast_id"] != fid:
            continue  # an older forecast of the same wheel
        f["limits"][measure] = {"limit": limit, "bound": bound, "km": km, "date": on, "within_horizon": within}


def forecast_provenance(forecast_id: int, trigger: str | None, params: Any, created_at: Any,
                        finished_at: Any) -> dict[str, Any]:
    """Where a forecast comes from, for every page that shows one: its id, scenario, horizon,
    whether its load cases were synthetic (a quick look, not a prediction), its wear scale and the
    fleet calibration that gave it (null: none), when it ran and whether it is the demo's."""
    p = params if isinstance(params, dict) else {}
    return {"forecast_id": forecast_id, "scenario": p.get("scenario"), "to_km": p.get("to_km"),
            "synthetic": bool(p.get("synthetic")), "scale": p.get("scale"), "calibration": p.get("calibration"),
            "trigger": trigger, "demo": trigger == DEMO_TRIGGER,
            "created_at": created_at, "finished_at": finished_at}


def decision_summary(session: Session, *, sweep_id: int | None = None, demo: bool = True) -> dict[str, Any] | None:
    """The latest decision per line section and wear state with where it came from; the items
    are the sections whose posted speed is above the safe speed, and those whose decision the model
    could not support (``resolved`` false, with its reason). None before any decision.

    ``sweep_id``: only that sweep's decisions (KeyError when it has none); ``demo=False``: the
    latest decision per section and state from a sweep that is not the demo's reduced one (the
    default takes every sweep: the ``current`` rows). ``sweeps`` lists the decided sweeps with
    their provenance, for choosing."""
    models = _optional("backend.decisions.models")
    if models is None:
        return None
    from backend.decisions.service import sweep_provenance

    d, sw = models.SpeedDecision, models.Sweep
    try:
        sweeps = {s.id: sweep_provenance(s) for s in session.scalars(
            select(sw).where(sw.status == "decided").order_by(sw.id.desc()).limit(100))}
        q = select(d)
        if sweep_id is not None:
            q = q.where(d.sweep_id == sweep_id)
        elif demo:
            q = q.where(d.current.is_(True))
        else:
            q = q.join(sw, sw.id == d.sweep_id).where(sw.trigger != DEMO_TRIGGER)
        latest: dict[tuple[str, int, str], Any] = {}
        for r in session.scalars(q.order_by(d.id.desc())):
            latest.setdefault((r.line_name, r.section_position, r.state), r)
        if sweep_id is not None and not latest:
            raise KeyError(sweep_id)
        if not latest and not sweeps:
            return None
        for r in latest.values():  # a sweep older than the 100 listed
            if r.sweep_id not in sweeps:
                row = session.get(sw, r.sweep_id)
                if row is not None:
                    sweeps[row.id] = sweep_provenance(row)
        rows = sorted(latest.values(), key=lambda r: (r.line_name, r.section_position, r.state))
        items = [{"line": r.line_name, "section": r.section_position, "section_type": r.section_type,
                  "start_chainage_m": r.start_chainage_m, "end_chainage_m": r.end_chainage_m, "state": r.state,
                  "posted_speed_kmh": r.posted_speed_kmh, "safe_speed_kmh": r.safe_speed_kmh,
                  "governing_criterion": r.governing_criterion, "sweep_id": r.sweep_id, "decided_at": r.created_at,
                  "resolved": r.resolved, "unresolved_reason": r.unresolved_reason if r.resolved is False else None,
                  "sweep": sweeps.get(r.sweep_id)} for r in rows if r.posted_exceeds_safe or r.resolved is False]
    except KeyError:
        raise
    except Exception:
        log.exception("decision summary for the fleet overview failed")
        session.rollback()
        return None
    used = sorted({r.sweep_id for r in latest.values()}, reverse=True)
    return {"total_sections": len(latest), "items": items,
            "basis": {"sweep_id": sweep_id, "demo": demo,
                      "rule": (f"sweep {sweep_id}" if sweep_id is not None else
                               "latest decision per section and wear state" + ("" if demo else ", demo sweeps left out"))},
            "sweeps_used": [sweeps[i] for i in used if i in sweeps],
            "sweeps": sorted(sweeps.values(), key=lambda p: -int(p["sweep_id"]))}


def latest_results(session: Session, limit: int = 5) -> dict[str, list[dict[str, Any]]]:
    """The latest sweeps, forecasts and single runs, for the links of the landing page."""
    out: dict[str, list[dict[str, Any]]] = {"sweeps": [], "forecasts": [], "runs": []}
    dec = _optional("backend.decisions.models")
    fc = _optional("backend.forecasts.models")
    sim = _optional("backend.simulations.models")
    try:
        if dec is not None:
            out["sweeps"] = [{"id": r.id, "job_id": r.job_id, "line": r.line_name, "status": r.status,
                              "states": r.states, "created_at": r.created_at}
                             for r in session.scalars(select(dec.Sweep).order_by(dec.Sweep.id.desc()).limit(limit))]
        if fc is not None:
            out["forecasts"] = [{"id": r.id, "job_id": r.job_id, "wheel_id": r.wheel_id, "fleet_id": r.fleet_id,
                                 "status": r.status, "created_at": r.created_at}
                                for r in session.scalars(select(fc.WearForecast).order_by(fc.WearForecast.id.desc())
                                                         .limit(limit))]
        if sim is not None:
            run = sim.SimulationRun
            out["runs"] = [{"id": r.id, "job_id": r.job_id, "sweep_id": r.sweep_id, "state": r.state,
                            "speed_kmh": r.speed_kmh, "created_at": r.created_at}
                           for r in session.scalars(select(run).order_by(run.sweep_id.is_not(None), run.id.desc())
                                                    .limit(limit))]
    except Exception:
        log.exception("latest results for the fleet overview failed")
        session.rollback()
    return out


# ---------------------------------------------------------------- wear progression of a forecast
def _km(value: float | None) -> str:
    """A mileage as the pages write it: 80 000."""
    return f"{round(value or 0.0):,}".replace(",", " ")


def _interp_height(lat_base: Any, h_base: Any, lat: Any) -> Any:
    import numpy as np

    order = np.argsort(lat_base)
    xb, hb = np.asarray(lat_base)[order], np.asarray(h_base)[order]
    out = np.interp(lat, xb, hb, left=np.nan, right=np.nan)
    return out


def _rounded(values: Any, digits: int = 4) -> list[float | None]:
    import numpy as np

    arr = np.round(np.asarray(values, dtype=float), digits)
    return [None if not np.isfinite(v) else float(v) for v in arr]


def forecast_progression(session: Session, forecast_id: int) -> dict[str, Any] | None:
    """A forecast with its predicted profiles (mm), wear depth along each profile against the
    starting profile, and the km/date to each limit; None when there is no such forecast."""
    import numpy as np

    from backend.fleet.service import get_wheel, wheel_read
    from backend.physics.wear.mileage import wear_model_status
    from backend.profiles.models import unpack_coords

    models = _optional("backend.forecasts.models")
    if models is None:
        return None
    fc = session.get(models.WearForecast, forecast_id)
    if fc is None:
        return None
    pp = models.PredictedProfile
    rows = list(session.scalars(select(pp).where(pp.forecast_id == forecast_id).order_by(pp.wheel, pp.mileage_km)))
    limits = [{"wheel": r.wheel, "wheel_id": r.wheel_id, "measure": r.measure, "limit": r.limit, "bound": r.bound,
               "km_to_limit": r.km_to_limit, "date_to_limit": r.date_to_limit, "within_horizon": r.within_horizon}
              for r in session.scalars(select(models.WheelForecast).where(models.WheelForecast.forecast_id == forecast_id)
                                       .order_by(models.WheelForecast.wheel, models.WheelForecast.measure))]
    base_measurement = None
    if fc.measurement_id is not None:
        m = session.get(ProfileMeasurement, fc.measurement_id)
        if m is not None:
            lat, hgt = unpack_coords(m.coords)
            base_measurement = {"kind": "measurement", "measurement_id": m.id, "mileage_km": m.mileage_km,
                                "measures": {k: getattr(m, k) for k in WHEEL_MEASURES},
                                "label": f"measured {m.measured_on or ''} {_km(m.mileage_km)} km".strip(),
                                "lateral": lat, "height": hgt}
    reference = None
    profiles: list[dict[str, Any]] = []
    bases: dict[str, dict[str, Any]] = {}
    by_wheel: dict[str, list[Any]] = {}
    for r in rows:
        by_wheel.setdefault(r.wheel, []).append(r)
    for wheel, items in by_wheel.items():
        first = items[0]
        if first.mileage_km == 0 or (base_measurement is None and first.source != "predicted"):
            lat, hgt = unpack_coords(first.coords)
            base = {"kind": "start", "mileage_km": first.mileage_km, "label": f"start {_km(first.mileage_km)} km",
                    "lateral": lat, "height": hgt}
        elif base_measurement is not None:
            base = base_measurement
        else:
            if reference is None:
                from backend.physics.profiles import standard_profile

                name = _scenario_wheel(session, fc) or "S1002"
                ref = standard_profile(name)
                reference = {"kind": "reference", "label": f"{name} (the scenario's new wheel)",
                             "lateral": np.asarray(ref.lateral) * 1e3, "height": np.asarray(ref.height) * 1e3}
            base = reference
        if "measures" not in base:
            base["measures"] = _measures_mm(base["lateral"], base["height"])
        bases[wheel] = {"kind": base["kind"], "label": base["label"], "mileage_km": base.get("mileage_km"),
                        "measures": base["measures"],
                        "lateral_mm": _rounded(base["lateral"], 3), "height_mm": _rounded(base["height"], 4)}
        for r in items:
            lat, hgt = unpack_coords(r.coords)
            depth = _interp_height(base["lateral"], base["height"], lat) - hgt
            profiles.append({"wheel": wheel, "wheel_id": r.wheel_id, "mileage_km": r.mileage_km, "source": r.source,
                             "points": r.points, "measures": r.measures, "lateral_mm": _rounded(lat, 3),
                             "height_mm": _rounded(hgt, 4), "depth_mm": _rounded(depth, 4)})
    wheel_label = None
    if fc.wheel_id is not None:
        w = get_wheel(session, fc.wheel_id)
        wheel_label = wheel_read(w) if w is not None else None
    return {
        "id": fc.id, "job_id": fc.job_id, "status": fc.status, "error": fc.error, "params": fc.params,
        "wheel_id": fc.wheel_id, "wheel": wheel_label, "fleet_id": fc.fleet_id, "measurement_id": fc.measurement_id,
        "steps_done": fc.steps_done, "start_date": fc.start_date, "km_per_day": fc.km_per_day, "trigger": fc.trigger,
        "created_at": fc.created_at, "finished_at": fc.finished_at, "result": fc.result,
        "provenance": forecast_provenance(fc.id, fc.trigger, fc.params, fc.created_at, fc.finished_at),
        **wear_model_status(fc.result), "wheels": sorted(by_wheel), "profiles": profiles, "bases": bases, "limits": limits,
        "line": _scenario_line(session, fc),
    }


def forecast_rails(session: Session, forecast_id: int, *, rail: str | None = None,
                   max_points: int | None = 450) -> dict[str, Any] | None:
    """A forecast's rails: per rail the W1/W2/W3 and worn-area series against km, axle passages and
    tonnage, and the start and predicted profiles of one rail (``rail``, default the most worn)
    with the wear depth along the start profile; None when there is no such forecast; KeyError
    when it has no such rail."""
    models = _optional("backend.forecasts.models")
    if models is None or session.get(models.WearForecast, forecast_id) is None:
        return None
    from backend.forecasts import rails

    series = rails.rail_series(rails.rail_points(session, forecast_id))
    if rail is not None and rail not in series:
        raise KeyError(rail)
    pick = rail or rails.most_worn_rail(series)
    return {"forecast_id": forecast_id, "rails": series, "rail": pick,
            "traffic": any(p > 0 for s in series.values() for p in s["axle_passages"]),
            "profiles": rails.rail_profiles(session, forecast_id, pick, max_points=max_points) if pick else None}


def _measures_mm(lateral_mm: Any, height_mm: Any) -> dict[str, float | None]:
    """Sd, Sh, qR [mm] of a wheel profile given in mm (None where it cannot be measured)."""
    import numpy as np

    from backend.physics.profiles import Profile, measure_wheel

    try:
        m = measure_wheel(Profile("wheel", np.asarray(lateral_mm) / 1e3, np.asarray(height_mm) / 1e3))
    except Exception:  # a profile the measures do not apply to
        return {"flange_thickness_mm": None, "flange_height_mm": None, "qr_mm": None}
    return {"flange_thickness_mm": m.flange_thickness * 1e3, "flange_height_mm": m.flange_height * 1e3,
            "qr_mm": m.qr * 1e3}


def _scenario_line(session: Session, fc: Any) -> str | None:
    """The name of the line the forecast's scenario runs on (stored line or the scenario's own)."""
    sim = _optional("backend.simulations.models")
    if sim is None or fc.scenario_id is None:
        return None
    row = session.get(sim.ScenarioRow, fc.scenario_id)
    if row is None:
        return None
    if row.line_id is not None:
        from backend.lines.models import TrackLine

        line = session.get(TrackLine, row.line_id)
        if line is not None:
            return str(line.name)
    name = ((row.body or {}).get("line") or {}).get("name")
    return str(name) if name else None


def _scenario_wheel(session: Session, fc: Any) -> str | None:
    """The standard wheel profile name of the forecast's scenario (e.g. LMA), if it names one."""
    from backend.physics.profiles import standard_profile_names

    sim = _optional("backend.simulations.models")
    if sim is None or fc.scenario_id is None:
        return None
    row = session.get(sim.ScenarioRow, fc.scenario_id)
    name = ((row.body or {}).get("profiles") or {}).get("wheel") if row is not None else None
    return name if isinstance(name, str) and name in standard_profile_names() else None


def list_forecasts(session: Session, *, wheel_id: int | None = None, limit: int = 100) -> list[dict[str, Any]]:
    from backend.physics.wear.mileage import wear_model_status

    models = _optional("backend.forecasts.models")
    if models is None:
        return []
    f = models.WearForecast
    q = select(f).order_by(f.id.desc()).limit(limit)
    if wheel_id is not None:
        q = q.where(f.wheel_id == wheel_id)
    return [{"id": r.id, "job_id": r.job_id, "status": r.status, "wheel_id": r.wheel_id, "fleet_id": r.fleet_id,
             "trigger": r.trigger, "created_at": r.created_at, "finished_at": r.finished_at,
             "provenance": forecast_provenance(r.id, r.trigger, r.params, r.created_at, r.finished_at),
             "scenario": (r.params or {}).get("scenario") if isinstance(r.params, dict) else None,
             "wear_model_version": wear_model_status(r.result)["wear_model_version"]}
            for r in session.scalars(q)]


# ---------------------------------------------------------------- Q/P of a run, per wheel
class QOverPInterval(TypedDict):
    """One excursion of a wheel's filtered Q/P above the threshold."""

    t0_s: float
    t1_s: float
    duration_s: float
    chainage0_m: float | None
    chainage1_m: float | None
    exceeds_duration: bool


class WheelQOverP(TypedDict):
    """One wheel of :func:`run_q_over_p` (``values``/``chainage`` are added once decimated)."""

    index: int
    car: int | None
    axle: int | None
    side: str | None
    label: str
    max_q_over_p: float | None
    max_q_over_p_filtered: float | None
    max_over_limit_s: float
    intervals: list[QOverPInterval]
    values: NotRequired[list[float | None]]
    chainage: NotRequired[list[float | None]]


def run_q_over_p(session: Session, run_id: int, *, max_points: int = 2000, threshold: float = 0.8,
                 min_duration_s: float = 0.015, cutoff_hz: float = 20.0) -> dict[str, Any] | None:
    """Q/P per wheel of a stored run (low-pass filtered as the assessment does), decimated for
    drawing, with the intervals above ``threshold`` found on the full-rate signal.

    None when the run does not exist; ``wheels`` is empty when Q or P were not recorded.
    """
    import numpy as np

    from backend.physics.assessment.derailment import filtered_derailment_coefficient, over_limit_intervals

    sim = _optional("backend.simulations.models")
    if sim is None:
        return None
    run = session.get(sim.SimulationRun, run_id)
    if run is None:
        return None

    def channel(name: str) -> Any:
        row = session.get(sim.RunChannel, (run.id, name))
        return None if row is None else row.array()

    from backend.simulations.recording import channel_time

    t_rec = channel("time")
    q, p = channel("wheel_lateral_force_Q"), channel("wheel_vertical_force_P")
    out: dict[str, Any] = {"run_id": run.id, "threshold": threshold, "min_duration_s": min_duration_s,
                           "cutoff_hz": cutoff_hz, "time": [], "chainage": [], "wheels": []}
    if t_rec is None or q is None or p is None or q.shape[-1] < 3 or q.shape != p.shape:
        return out
    recording = (run.summary or {}).get("recording")
    t = channel_time(t_rec, recording, "wheel_lateral_force_Q", q.shape[-1])  # Q and P share their class
    q, p = q.reshape(-1, t.size), p.reshape(-1, t.size)
    dt = float(np.median(np.diff(t)))
    rate = 1.0 / dt if dt > 0 else 1.0
    cut = cutoff_hz if cutoff_hz < 0.45 * rate else 0.45 * rate

    def on_t(name: str) -> Any:
        """A channel on the forces' time axis (the chainages are stored at their own rate)."""
        v = channel(name)
        if v is None:
            return None
        rows = v.reshape(-1, v.shape[-1])
        tv = channel_time(t_rec, recording, name, rows.shape[-1])
        return np.stack([np.interp(t, tv, r) for r in rows]) if tv.size != t.size else rows

    chain = on_t("reference_chainage")
    chain = None if chain is None else chain[0]
    ws_chain = on_t("wheelset_chainage")
    labels = [(w.get("car"), w.get("axle"), w.get("side")) for w in (run.summary or {}).get("wheels", [])]
    series: list[np.ndarray] = []
    infos: list[WheelQOverP] = []
    for i in range(q.shape[0]):
        _, filt = filtered_derailment_coefficient(q[i], p[i], rate, cutoff=cut, minimum_vertical_force=1.0)
        finite = np.where(np.isfinite(filt), filt, np.nan)
        intervals = over_limit_intervals(np.nan_to_num(filt, nan=0.0, posinf=1e6), rate, threshold)
        car, axle, side = labels[i] if i < len(labels) else (None, None, None)
        s_i = ws_chain.reshape(-1, t.size)[i // 2] if ws_chain is not None and ws_chain.size >= (i // 2 + 1) * t.size \
            else chain
        ivs: list[QOverPInterval] = []
        for a, b in intervals:
            ta, tb = float(t[0] + a), float(t[0] + b)
            ivs.append({"t0_s": ta, "t1_s": tb, "duration_s": tb - ta,
                        "chainage0_m": None if s_i is None else float(np.interp(ta, t, s_i)),
                        "chainage1_m": None if s_i is None else float(np.interp(tb, t, s_i)),
                        "exceeds_duration": (tb - ta) > min_duration_s})
        series.append(finite)
        infos.append({"index": i, "car": car, "axle": axle, "side": side,
                      "label": f"car {car} axle {axle} {side}" if car is not None else f"wheel {i}",
                      # filtered at cutoff_hz (the key kept; max_q_over_p_filtered names it)
                      "max_q_over_p": None if np.all(np.isnan(finite)) else float(np.nanmax(finite)),
                      "max_q_over_p_filtered": None if np.all(np.isnan(finite)) else float(np.nanmax(finite)),
                      "max_over_limit_s": max((v["duration_s"] for v in ivs), default=0.0), "intervals": ivs})
    keep = np.arange(t.size)
    if t.size > max_points:
        from backend.simulations.service import decimate

        per = max(2, max_points // max(1, len(series)))
        idx = np.arange(t.size, dtype=float)
        keep = np.unique(np.concatenate([decimate(idx, np.nan_to_num(s, nan=0.0), per)[0] for s in series]).astype(int))
    out["time"] = _rounded(t[keep], 5)
    out["chainage"] = [] if chain is None else _rounded(chain.reshape(-1)[keep], 3)
    for info, s in zip(infos, series, strict=True):
        info["values"] = _rounded(s[keep], 4)
        if ws_chain is not None and ws_chain.size >= (info["index"] // 2 + 1) * t.size:
            info["chainage"] = _rounded(ws_chain.reshape(-1, t.size)[info["index"] // 2][keep], 3)
        out["wheels"].append(info)
    return out


# ---------------------------------------------------------------- scenario templates (jobs page)
EXAMPLES_DIR = Path(__file__).resolve().parents[2] / "examples"


def scenario_templates() -> list[dict[str, Any]]:
    """The shipped example scenarios (``examples/*.toml``) as JSON, for the jobs page's forms.

    Each has ``name``, ``description`` (the file's leading comment), ``scenario`` (the TOML as
    the Scenario model's JSON, ``[wear]`` split off into ``wear``) and ``line`` (its line name).
    """
    import tomllib

    out = []
    for path in sorted(EXAMPLES_DIR.glob("*.toml")):
        text = path.read_text("utf-8")
        data = tomllib.loads(text)
        comment = " ".join(line.lstrip("# ").strip() for line in text.splitlines() if line.startswith("#"))
        wear = data.pop("wear", None)
        out.append({"name": data.get("name", path.stem), "file": path.name, "description": comment,
                    "line": (data.get("line") or {}).get("name"), "scenario": data, "wear": wear})
    return out


# ---------------------------------------------------------------- storage (the service card)
def _dir_bytes(path: Path) -> int:
    total = 0
    for p in path.rglob("*"):
        try:
            if p.is_file() and not p.is_symlink():
                total += p.stat().st_size
        except OSError:  # a file removed while walking (the broker's messages)
            continue
    return total


def storage_summary(session: Session, settings: Any) -> dict[str, Any]:
    """Bytes on disk and in the database: the data dir, the database, the run channels (with the
    largest runs) and the recording policy and retention in force. The data dir's path is not
    given (server paths are only in the operator's ``/health/details``)."""
    from backend.simulations.recording import RecordingPolicy
    from backend.simulations.service import channel_bytes

    data_dir = Path(settings.data_dir)
    per_run = channel_bytes(session)
    db_bytes: int | None = None
    try:
        if settings.database_backend == "postgresql":
            db_bytes = int(session.scalar(select(func.pg_database_size(func.current_database()))) or 0)
        elif settings.database_url.startswith("sqlite:///"):
            path = Path(settings.database_url.removeprefix("sqlite:///"))
            db_bytes = sum(f.stat().st_size for f in (path, Path(f"{path}-wal")) if f.exists())
    except Exception:  # a size the database will not tell is left out, not an error page
        log.exception("database size for the storage summary failed")
        session.rollback()
    largest = sorted(per_run.items(), key=lambda kv: -kv[1])[:5]
    policy = RecordingPolicy.from_settings(settings)
    return {"data_dir_bytes": _dir_bytes(data_dir) if data_dir.exists() else 0,
            "database_bytes": db_bytes, "channels_bytes": sum(per_run.values()), "runs_with_channels": len(per_run),
            "largest_runs": [{"run_id": r, "channels_bytes": b} for r, b in largest],
            "policy": {"force_rate_hz": policy.force_rate_hz, "body_rate_hz": policy.body_rate_hz,
                       "contact_rate_hz": policy.contact_rate_hz, "motion_rate_hz": policy.motion_rate_hz,
                       "retention_days": settings.channel_retention_days,
                       "longterm_rate_hz": settings.channel_longterm_rate_hz}}
