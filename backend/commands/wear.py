"""``railwear wear`` — predict wheel and rail wear over mileage with the dynamics engine.

    railwear wear SCENARIO --to-km 90000 [--report-km 30000,60000,90000] [--law pearce_sherratt]
                  --out DIR [--json] [--step-km 10000] [--depth-step-mm 0.1] [--both-directions | --one-direction]
                  [--scale K] [--distribution slip_field|energy|fastsim] [--patch hertz|kik_piotrowski] [--irregularity none|...]
                  [--trains-per-day N] [--vehicle-km-per-day KM] [--synthetic] [--workers N]
                  [--integrator euler|heun] [--check-step] [--reuse-tolerance-mm MM] [--limit-set NAME|FILE.json]

SCENARIO is a dynamics scenario (TOML/JSON, :mod:`backend.physics.scenario`) with an
optional ``[wear]`` table (:mod:`backend.physics.wear.linemix`); without it the load cases
are the line's curves and straights at their posted speeds. Every mileage step simulates
every load case with the current profiles (``--synthetic``: a synthetic load-case model
instead of the simulation, for quick looks; ``--reuse-tolerance-mm``: only those whose contact
band moved by more than that since their last simulation, the others keep their rates).
Writes, per report mileage, the predicted
wheel profiles as MiniProf files ``DIR/<km>km/wheel_axle<N>_<side>.whl`` (and the rails
``rail_<site>_<side>.ban``), which ``railwear profile info`` reads back, and
``DIR/wear.json``. ``--json`` prints that JSON: ``reports`` (per report mileage per wheel
``flange_height_mm``, ``flange_thickness_mm``, ``qr_mm``, ``worn_area_mm2``,
``max_depth_mm``, ``diameter_mm``, ``flange_face_wear_mm``: the flange face's retreat at the new
wheel's Sd point, which the datum-referenced Sd hides when the tread wears) and ``forecast`` per wheel with ``limit_reached_km`` per
measure (null when beyond the horizon; the measures are Sd, Sh, qR and ``lim_air_gap_mm``, the
LIM air gap of the wheel's axle, against ``--limit-set``; ``limits_mm`` lists the limits used), and
``load_case_budget`` (which load case wears each wheel and where, at the start and at each report
mileage but the last: ``backend.physics.wear.mileage.load_case_budget``), ``mileage_steps`` (per
step ``from_km``, ``to_km`` and ``wall_time_s``), ``step_check`` (with ``--check-step``: the same forecast at half the
step, ``difference_mm`` per measure (Sd, Sh, qR) the largest change at a report mileage with its wheel and
km, ``converged`` when all are within 0.1 mm; not converged is also said on stderr) and ``outcome``: ``completed``, or
``out_of_service`` where the predicted profiles no longer fit the track (the dynamics refuse
their contact geometry): the forecast ends there, with ``out_of_service_km``,
``out_of_service_reason``, ``out_of_service_measure`` (``contact_geometry``, or the stopped run's
outcome: ``derailed``, ``diverged``, ``yaw_out_of_range``) and ``out_of_service_limits`` (every wheel limit crossed by then: wheel, measure, bound, limit, km);
the profiles at that mileage are written as a report.
The setup (load collective, start profiles, law, steps, limits) is
:func:`backend.physics.wear.forecast.forecast_setup`, the one the service's forecasts use.
Exit codes: 0 done (also when the profile went out of service), 2 invalid input.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def _report_km(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--report-km: expected comma-separated km, got {text!r}") from None
    if not values or any(v <= 0 for v in values):
        raise argparse.ArgumentTypeError(f"--report-km: values must be > 0, got {text!r}")
    return values


def _handler(args: argparse.Namespace) -> int:
    from backend.physics.profiles.writers import write_miniprof
    from backend.physics.scenario import ScenarioError, read_scenario_file
    from backend.physics.wear import WheelLimits
    from backend.physics.wear.forecast import forecast_setup
    from backend.physics.wear.laws import UnknownWearLaw
    from backend.physics.wear.mileage import OperatingMixError, wheel_name
    from backend.physics.wear.simulation import available_cpus

    t0 = time.perf_counter()
    try:
        scenario, cfg = read_scenario_file(args.scenario)

        def setup_with(step_km, depth_step_mm):
            return forecast_setup(
                scenario, cfg, law=args.law, scale=args.scale,
                traffic={"trains_per_day": args.trains_per_day, "vehicle_km_per_day": args.vehicle_km_per_day},
                both_directions=True if args.both_directions else (False if args.one_direction else None),
                limits=WheelLimits.from_limit_set(_limit_set(args.limit_set)), to_km=args.to_km,
                report_km=args.report_km, step_km=step_km, depth_step_mm=depth_step_mm,
                integrator=args.integrator, reuse_tolerance_mm=args.reuse_tolerance_mm,
                distribution=args.distribution, patch=args.patch,
                irregularity=args.irregularity, synthetic=args.synthetic)

        setup = setup_with(args.step_km, args.depth_step_mm)
        loop = setup.loop()
        # the same forecast at half the step (both the largest step and the depth control)
        halved = setup_with(args.step_km / 2.0, args.depth_step_mm / 2.0).loop() if args.check_step else None
        check: dict = {}
    except (ScenarioError, OperatingMixError, UnknownWearLaw, ValueError, OSError) as exc:
        print(f"railwear wear: {exc}", file=sys.stderr)
        return 2
    if setup.start_diameter is None:
        print(f"railwear wear: {scenario.profiles.wheel}: no wheel diameter in the file (MiniProf "
              "DiameterTaperline): its diameter and LIM air gap are not forecast", file=sys.stderr)
    mix = setup.mix
    runs: list[dict] = []

    def on_run(case, res):
        runs.append({"load_case": case.name, "outcome": res.outcome.status,
                     "wall_time_s": res.summary.get("wall_time_s")})
        if args.verbose:
            print(f"  {case.name}: {res.outcome.status} ({res.summary.get('wall_time_s', 0):.1f} s)", file=sys.stderr)

    workers = args.workers if args.workers and args.workers > 0 else available_cpus()
    f = setup.load_case_function(workers=workers, on_run=on_run)
    steps: list[dict] = []
    try:
        while not loop.done:
            km0, t_step = loop.km, time.perf_counter()
            loop.step(f)
            steps.append({"from_km": km0, "to_km": loop.km, "wall_time_s": time.perf_counter() - t_step})
            if args.verbose:
                print(f"mileage step {loop.steps}: {km0:.0f} -> {loop.km:.0f} of {setup.options.to_km:.0f} km "
                      f"({steps[-1]['wall_time_s']:.1f} s)", file=sys.stderr)
        pred = loop.result()
        n_runs = len(runs)  # the forecast's own simulations; the check's are counted apart
        if halved is not None:
            if args.verbose:
                print("step check: the same forecast at half the step", file=sys.stderr)
            try:
                check = step_check(pred, halved.run(f), halved.options)
            except (ValueError, ArithmeticError) as exc:  # the forecast stands; its check could not be made
                check = {"converged": False, "reason": f"the forecast at half the step failed: {exc}"}
            check["simulations"] = len(runs) - n_runs
    except (ValueError, ArithmeticError) as exc:
        print(f"railwear wear: {exc}", file=sys.stderr)
        return 2
    finally:
        if hasattr(f, "close"):
            f.close()
    del runs[n_runs:]
    if pred.out_of_service_reason:
        print(f"railwear wear: {pred.out_of_service_reason}", file=sys.stderr)
    if halved is not None and not check["converged"]:
        print(f"railwear wear: the mileage step is not converged: {check['reason']}; the forecast's figures are "
              f"not resolved to {STEP_CHECK_TOLERANCE_MM:g} mm: run it with a smaller --step-km and --depth-step-mm "
              "(or --depth-step-mm 0: fixed steps)", file=sys.stderr)
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    summary = pred.to_dict()
    files = []
    for km, st in sorted(pred.reports.items()):
        d = out_dir / f"{km:.0f}km"
        d.mkdir(exist_ok=True)
        rep = next(r for r in summary["reports"] if r["mileage_km"] == km)
        for key, prof in st.wheels.items():
            path = d / f"wheel_{wheel_name(key)}.whl"
            write_miniprof(_as_profile(prof, "wheel"), path, measures=rep["wheels"][wheel_name(key)])
            files.append(str(path))
        for (site, side), prof in st.rails.items():
            path = d / f"rail_{site}_{side}.ban"
            write_miniprof(_as_profile(prof, "rail"), path)
            files.append(str(path))
    rails_out = {}
    for (site, side), ms in pred.rail_measures.items():
        rails_out[f"{site}_{side}"] = {
            "axle_passages": [float(v) for v in pred.rail_passes[(site, side)]],
            "w1_mm": [_mm(m["w1"]) for m in ms], "w2_mm": [_mm(m["w2"]) for m in ms], "w3_mm": [_mm(m["w3"]) for m in ms],
        }
    summary.update({
        "scenario": scenario.name, "law": setup.law, "to_km": args.to_km, "mileage_km": [float(k) for k in pred.km],
        "flange_thickness_mm": {wheel_name(k): [v * 1e3 for v in pred.measure_series(k, "flange_thickness")]
                                for k in pred.wheel_measures},
        "lim_air_gap_mm": {str(a): [g * 1e3 for g in v] for a, v in pred.lim_gap.items()},
        "rails": rails_out, "load_cases": [c.name for c in mix.load_cases], "load_case_evaluations": pred.load_case_calls,
        "simulations": len(runs), "simulation_outcomes": _outcomes(runs), "synthetic": bool(args.synthetic),
        "mileage_steps": steps, "files": files, "wall_time_s": time.perf_counter() - t0,
    })
    if halved is not None:
        summary["step_check"] = check
    (out_dir / "wear.json").write_text(json.dumps(summary, indent=2))
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        last = summary["reports"][-1]
        print(f"wear predicted to {loop.km:.0f} km of {args.to_km:.0f} km ({pred.load_case_calls} load-case "
              f"evaluations, {summary['wall_time_s']:.1f} s); results in {out_dir}")
        for name, w in last["wheels"].items():
            print(f"  {name}: Sd {w['flange_thickness_mm']:.2f} mm, Sh {w['flange_height_mm']:.2f} mm, "
                  f"qR {w['qr_mm']:.2f} mm, worn area {w['worn_area_mm2']:.1f} mm²")
    return 0


#: Largest change of a wheel measure when the step is halved for the forecast to count as converged
#: [mm] (issue 23: Sd within 0.1 mm between a step and its half)
STEP_CHECK_TOLERANCE_MM = 0.1
#: The measures ``--check-step`` compares (boundary names of a report's wheel)
STEP_CHECK_MEASURES = ("flange_thickness_mm", "flange_height_mm", "qr_mm")


def step_check(pred, halved, halved_options) -> dict:
    """How much halving the mileage step moves the forecast: per wheel measure (Sd, Sh, qR), the
    largest difference between ``pred`` and ``halved`` (the same forecast at half the step) at the
    report mileages both reached, with where it is. ``converged`` when both runs ended alike (the
    same outcome; out of service within one of the longer run's steps of each other), shared at
    least one report mileage, and every difference is within :data:`STEP_CHECK_TOLERANCE_MM`;
    ``reason`` says why not. JSON-ready (mm, km)."""
    a = {r["mileage_km"]: r["wheels"] for r in pred.to_dict()["reports"]}
    b = {r["mileage_km"]: r["wheels"] for r in halved.to_dict()["reports"]}
    worst: dict = {}
    for km in sorted(set(a) & set(b)):
        for wheel, ms in a[km].items():
            for m in STEP_CHECK_MEASURES:
                va, vb = ms.get(m), b[km].get(wheel, {}).get(m)
                if va is None or vb is None:
                    continue
                d = abs(float(va) - float(vb))
                if m not in worst or d > worst[m]["value"]:
                    worst[m] = {"measure": m, "value": d, "wheel": wheel, "km": float(km)}
    top = max(worst.values(), key=lambda w: w["value"], default={"measure": None, "value": 0.0, "wheel": None,
                                                                    "km": None})
    depth = halved_options.depth_step
    reason = None
    if pred.outcome != halved.outcome:
        reason = (f"the forecast ended {pred.outcome}"
                  + (f" at {pred.out_of_service_km:.0f} km" if pred.out_of_service_km is not None else "")
                  + f", at half the step {halved.outcome}"
                  + (f" at {halved.out_of_service_km:.0f} km" if halved.out_of_service_km is not None else ""))
    elif pred.out_of_service_km is not None and halved.out_of_service_km is not None and \
            abs(pred.out_of_service_km - halved.out_of_service_km) > max(pred.steps_km or [0.0]):
        reason = (f"out of service at {pred.out_of_service_km:.0f} km, at half the step at "
                  f"{halved.out_of_service_km:.0f} km")
    elif not worst:
        reason = "the two runs share no report mileage"
    elif float(top["value"] or 0.0) > STEP_CHECK_TOLERANCE_MM:
        reason = (f"halving it moves {top['measure']} of {top['wheel']} by {top['value']:.3f} mm at "
                  f"{top['km']:.0f} km (more than {STEP_CHECK_TOLERANCE_MM:g} mm)")
    return {
        "halved_step_km": halved_options.step_km,
        "halved_depth_step_mm": 0.0 if depth is None else depth * 1e3,
        "tolerance_mm": STEP_CHECK_TOLERANCE_MM,
        "compared_km": sorted(set(a) & set(b)),
        "difference_mm": {m: w for m, w in sorted(worst.items())},
        "max_difference_mm": top,
        "converged": reason is None,
        "reason": reason,
        "halved_outcome": halved.outcome,
        "halved_out_of_service_km": halved.out_of_service_km,
        "halved_evaluations": int(halved.load_case_calls),
    }


def _limit_set(ref: str | None):
    """The forecast's limit set: None = the default (EN 15313, 330-760 mm wheels, LIM gap 8-12 mm),
    a built-in name, or a JSON file ``{"name": ..., "limits": {measure: {"min", "max"}}}`` [mm]."""
    from backend.physics.profiles.limits import DEFAULT_LIMIT_SET, limit_set_from_dict

    if ref is None or ref == DEFAULT_LIMIT_SET.name:
        return DEFAULT_LIMIT_SET
    p = Path(ref)
    if not p.is_file():
        raise ValueError(f"--limit-set: {ref!r} is neither a built-in limit set ({DEFAULT_LIMIT_SET.name}) nor a file")
    try:
        return limit_set_from_dict(json.loads(p.read_text("utf-8")))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"--limit-set {p}: not JSON: {exc}") from None
    except (ValueError, TypeError, AttributeError) as exc:
        raise ValueError(f"--limit-set {p}: {exc} (expected {{\"name\": ..., \"limits\": {{measure: "
                         f"{{\"min\": mm, \"max\": mm}}}}}})") from None


def _mm(v):
    return None if v is None or v != v else float(v) * 1e3


def _outcomes(runs: list[dict]) -> dict[str, int]:
    out: dict[str, int] = {}
    for r in runs:
        out[r["outcome"]] = out.get(r["outcome"], 0) + 1
    return out


def _as_profile(prof, kind):
    from backend.physics.wear.curves import to_profile

    return to_profile(prof, kind)


def register(subparsers) -> None:
    from backend.physics.names import DEFAULT_WEAR_LAW, WEAR_LAW_NAMES

    p = subparsers.add_parser("wear", help="predict wheel/rail wear over mileage (reprofiling forecast)",
                              description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("scenario", metavar="SCENARIO", help="scenario TOML/JSON (optional [wear] table)")
    p.add_argument("--to-km", type=float, default=90000.0, help="target mileage [km] (default 90000)")
    p.add_argument("--report-km", type=_report_km, default=None,
                   help="comma-separated report mileages [km] (default 30000,60000,90000)")
    p.add_argument("--law", choices=WEAR_LAW_NAMES, default=None,
                   help=f"wear law (default {DEFAULT_WEAR_LAW} or the scenario's [wear] law)")
    p.add_argument("--out", required=True, help="output directory")
    p.add_argument("--json", action="store_true", help="print the JSON summary")
    p.add_argument("--step-km", type=float, default=10000.0, help="largest mileage step [km] (default 10000)")
    p.add_argument("--depth-step-mm", type=float, default=0.1,
                   help="largest wear depth per step [mm] (default 0.1; 0 = fixed steps)")
    way = p.add_mutually_exclusive_group()
    way.add_argument("--both-directions", action="store_true",
                     help="also run every load case in reverse (a shuttle; default: the [wear] table's both_directions)")
    way.add_argument("--one-direction", action="store_true",
                     help="run every load case one way only (a loop line), whatever the [wear] table says")
    p.add_argument("--limit-set", default=None, metavar="NAME|FILE.json",
                   help="limits of the forecast: a built-in limit set or a JSON file {name, limits: {measure: "
                        "{min, max}}} in mm (default EN15313-330-760: Sd >= 27.5, Sh <= 36, qR >= 6.5, LIM air gap "
                        ">= 8 mm)")
    p.add_argument("--integrator", choices=("euler", "heun"), default="euler",
                   help="mileage step: euler (wear rate at the step's start) or heun (mean of the rates at both "
                        "ends: removes step-to-step alternation, twice the simulations)")
    p.add_argument("--check-step", action="store_true",
                   help="run the forecast again at half the step (--step-km and --depth-step-mm halved) and report "
                        "in the JSON's step_check how much that moves Sd, Sh and qR at the report mileages, "
                        f"converged when within {STEP_CHECK_TOLERANCE_MM:g} mm (about twice the cost)")
    p.add_argument("--reuse-tolerance-mm", type=float, default=None, metavar="MM",
                   help="simulate a load case again only when a profile it ran on moved by more than MM inside its "
                        "contact band since its last simulation (default: every load case at every step)")
    p.add_argument("--scale", type=float, default=None, help="wear-rate factor (calibration) [-]")
    p.add_argument("--distribution", choices=("slip_field", "energy", "fastsim"), default=None,
                   help="wear over each contact patch (default: the [wear] table's distribution, else slip_field): "
                        "slip_field (FASTSIM strip by strip over the "
                        "Hertz or Kik-Piotrowski patch, each strip's wear from its own frictional power and slip), "
                        "energy (the old pressure-weighted deposit: Ding2022 energy flow density, then re-spread "
                        "over the patch) or fastsim (the contact package's FASTSIM grid on the Hertz ellipse)")
    p.add_argument("--patch", choices=("hertz", "kik_piotrowski"), default="kik_piotrowski",
                   help="lateral spread of each contact's wear: Hertz ellipse or Kik-Piotrowski gap band")
    p.add_argument("--irregularity", default=None, help="override the scenario's irregularity (none, fra5, ...)")
    p.add_argument("--trains-per-day", type=float, default=None, help="trains per day over the line (rail wear)")
    p.add_argument("--vehicle-km-per-day", type=float, default=None, help="km per day of the car (rail wear)")
    p.add_argument("--synthetic", action="store_true", help="synthetic load cases instead of the simulation")
    p.add_argument("--workers", type=int, default=0,
                   help="processes for the load cases of each mileage step (default 0: one per available CPU)")
    p.add_argument("--verbose", action="store_true", help="print every simulation and mileage step (with its wall time) on stderr")
    p.set_defaults(func=_handler)
