"""``railwear sweep``: speed sweep over wear states and irregularity seeds, with the speed decision.

``railwear sweep SCENARIO --speeds 5,10,15,20,25 [--cars N] [--states new-new,new-worn,worn-worn]
[--seeds 3] [--seed-start 0] [--percentile 95] [--sequential] [--max-seeds M] [--resolve-kmh 1]
[--friction-states dry,wet [--friction-shares 0.9,0.1]] [--sensitivity [--sensitivity-seeds 1]] [--profile zhou2023] [--track lumped|flexible]
[--override KEY=VALUE ...] [--workers N] --json``

The decision rule: by default a speed holds when every seed holds (the worst of the seeds
``K .. K+N-1``). ``--percentile P`` decides on the P-th percentile of each criterion over the
seeds instead, with the sequential seed rule: seeds ``K .. K+N-1`` and the next N must give
the same safe speed (and so must both together); otherwise N doubles, up to ``--max-seeds``
per set (default 4 N), after which the decision is ``resolved: false`` with the reason and no
safe speed. ``--sequential`` applies the same sequential rule to the profile's own statistic
(the worst of the seeds by default). ``--resolve-kmh R`` bisects between the last safe and the first failing speed of
the grid until they are R km/h apart, each bisection speed on the decision's seeds.
``--friction-states`` with several states gives each seed one of them, drawn by
``--friction-shares`` (``FrictionMix``): the decision's statistic is then over the share-weighted
mixture of irregularities and friction states.

Prints per state and speed the criteria (``max_q_over_p``, ``q_over_p_over_limit_s``,
``max_unloading``, ``max_axle_lateral_force_kN``, ``axle_lateral_force_limit_kN``,
``sperling_lateral``, ``sperling_vertical``) and per state the ``decision``
(``safe_speed_kmh`` — null if no tested speed is safe, or if the decision is not resolved
(``resolved`` false, ``unresolved_reason`` says why) —, ``governing_criterion``, ``location``). Exit code 0 on success, 2 for a bad request, 1 when a simulation fails.

A hidden ``--evaluator MODULE:FUNCTION`` replaces the dynamics engine by another picklable
``evaluator(case, profile) -> RunAssessment`` (used by the tests).
"""

from __future__ import annotations

import argparse
import importlib
import json
import math
import sys
from typing import Any

from backend.physics.names import (
    ASSESSMENT_PROFILE_NAMES,
    DEFAULT_ASSESSMENT_PROFILE,
    FRICTION_STATE_NAMES,
    TRACK_MODEL_NAMES,
)

DEFAULT_STATES = "new-new,new-worn,worn-worn"


def _parse_speeds(text: str) -> list[float]:
    """'5,10,15' [km/h] → [5.0, 10.0, 15.0] [km/h]; raises ValueError naming the bad item."""
    items = [p.strip() for p in text.split(",")]
    if not text.strip() or all(not p for p in items):
        raise ValueError("--speeds: no speeds given; e.g. --speeds 5,10,15,20,25 (km/h)")
    out = []
    for i, p in enumerate(items):
        if not p:
            raise ValueError(f"--speeds: item {i + 1} is empty in {text!r}")
        try:
            out.append(float(p))
        except ValueError:
            raise ValueError(f"--speeds: item {i + 1} {p!r} is not a number (km/h)") from None
    return out


def _parse_value(text: str) -> Any:
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        return float(text)
    except ValueError:
        return text


def _parse_overrides(items: list[str] | None) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise ValueError(f"--override: expected KEY=VALUE, got {item!r} (e.g. max_q_over_p.limit=0.9)")
        out[key.strip()] = _parse_value(value.strip())
    return out


def _load_evaluator(path: str | None):
    if path is None:
        from backend.physics.assessment.sweep import evaluate_case

        return evaluate_case
    module_name, sep, attr = path.partition(":")
    if not sep:
        raise ValueError(f"--evaluator: expected MODULE:FUNCTION, got {path!r}")
    try:
        module = importlib.import_module(module_name)
        return getattr(module, attr)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"--evaluator: cannot load {path!r}: {exc}") from None


def _print_table(doc: dict[str, Any]) -> None:
    print(f"profile {doc['profile']}, seeds {doc['seeds']}")
    for state, block in doc["states"].items():
        print(f"\n{state}")
        print(f"  {'km/h':>6} {'Q/P filt':>8} {'t>lim ms':>9} {'dP/P':>6} {'H kN':>7} {'Hlim':>6} {'W lat':>6} {'W vert':>6}  ok")
        for row in block["speeds"]:
            def f(v, fmt):
                return "-" if v is None else format(v, fmt)

            dur = None if row["q_over_p_over_limit_s"] is None else row["q_over_p_over_limit_s"] * 1e3
            print(
                f"  {row['speed_kmh']:6.1f} {f(row['max_q_over_p'], '8.3f')} {f(dur, '9.1f')} "
                f"{f(row['max_unloading'], '6.3f')} {f(row['max_axle_lateral_force_kN'], '7.1f')} "
                f"{f(row['axle_lateral_force_limit_kN'], '6.1f')} {f(row['sperling_lateral'], '6.2f')} "
                f"{f(row['sperling_vertical'], '6.2f')}  {'yes' if row['passed'] else 'NO'}"
            )
        d = block["decision"]
        safe = ("not resolved (see the decision)" if d.get("resolved") is False
                else "none" if d["safe_speed_kmh"] is None else f"{d['safe_speed_kmh']:g} km/h")
        loc = d["location"]
        where = ", ".join(f"{k} {v}" for k, v in loc.items() if v is not None and k in ("car", "axle", "side"))
        if loc.get("chainage") is not None:
            where += f", chainage {loc['chainage']:.1f} m"
        print(f"  safe speed {safe}; governing {d['governing_criterion']} ({where})")
        print(f"  decision: {d['statement']}")
        for r in d.get("sensitivity") or []:
            def m(v):
                return "-" if v is None else f"{v:+.3f}"

            def sp(v):
                return "none" if v is None else f"{v:g}"

            print(f"  sensitivity {r['parameter']:<22} {r['low']!s:>8} .. {r['high']!s:<8} {r['unit']:<4} margin "
                  f"{m(r['margin_low'])} / {m(r['margin_high'])} (base {m(r['margin'])}), safe speed "
                  f"{sp(r['safe_speed_low_kmh'])} / {sp(r['safe_speed_high_kmh'])} km/h")
            for end in ("low", "high"):
                if r.get(f"unresolved_{end}"):
                    print(f"    {end} end unresolved: {r[f'unresolved_{end}']}")
    for state, eff in doc.get("wear_effect", {}).items():
        change = eff["safe_speed_change_kmh"]
        ch = "n/a (a safe speed is none)" if change is None else f"{change:+g} km/h"
        gov = f"governing {eff['governing_criterion']}" + (" (changed)" if eff["governing_changed"] else "")
        print(f"\nwear effect {state} vs {eff['reference']}: safe speed {ch}; {gov}")
    for state, jumps in doc.get("contact_jumps", {}).items():
        if jumps:
            j = jumps[0]
            print(f"\nwarning: {state}: the contact point jumps across the wheel in {len(jumps)} place(s) of the "
                  f"contact tables, largest {j['jump_mm']:.1f} mm ({j['from_mm']:.1f} -> {j['to_mm']:.1f} mm on the "
                  f"{j['side']} wheel {j['wheel']!r} at y = {j['y_mm']:.1f} mm): a conformal pair that the Hertz "
                  f"point contact does not describe; criteria on those wheels are not a finding until checked "
                  f"(e.g. with [solver] table_step_mm 0.1 and 0.05)")
    t = doc["timing"]
    eff = t["parallel_efficiency"]
    print(f"\nwall time {t['wall_time_s']:.2f} s on {t['workers']} worker(s)"
          + ("" if eff is None else f", parallel efficiency {eff:.2f}"))


def _parse_shares(text: str) -> list[float]:
    out = []
    for i, part in enumerate(p.strip() for p in text.split(",")):
        try:
            out.append(float(part))
        except ValueError:
            raise ValueError(f"--friction-shares: share #{i + 1} {part!r} is not a number") from None
    return out


def _sweep(args) -> int:
    from backend.physics.assessment import AssessmentError
    from backend.physics.assessment.sweep import make_request, run_sweep

    prog = "railwear sweep"
    try:
        speeds_kmh = _parse_speeds(args.speeds)
        overrides = _parse_overrides(args.override)
        states = [s.strip() for s in args.states.split(",") if s.strip()]
        if args.wear_state_dir:
            from backend.physics.assessment.sweep import PREDICTED_STATE, predicted_wear_state

            predicted_wear_state(args.wear_state_dir, rail_site=args.wear_state_rail_site)
            if PREDICTED_STATE not in states:
                states.append(PREDICTED_STATE)
        evaluator = _load_evaluator(args.evaluator)
        from backend.physics.assessment.sweep import sweep_friction_mix

        friction = sweep_friction_mix(
            None if args.friction_states is None else [s.strip() for s in args.friction_states.split(",") if s.strip()],
            None if args.friction_shares is None else _parse_shares(args.friction_shares), "--friction-states")
        scenario = args.scenario
        if args.evaluator is None:  # the dynamics engine: read and validate the scenario once, here
            from backend.physics.scenario import load_scenario

            scenario = load_scenario(args.scenario)
            if args.track is not None:
                scenario.track = scenario.track.model_copy(update={"model": args.track})
        if args.workers is not None and args.workers < 1:
            raise ValueError(f"--workers must be >= 1, got {args.workers}")
        if args.seeds < 1:
            raise ValueError(f"--seeds: the number of seeds must be >= 1, got {args.seeds}")
        if args.seed_start < 0:
            raise ValueError(f"--seed-start must be >= 0, got {args.seed_start}")
        if args.resolve_kmh is not None and not (args.resolve_kmh > 0 and math.isfinite(args.resolve_kmh)):
            raise ValueError(f"--resolve-kmh must be a number > 0 (km/h), got {args.resolve_kmh:g}")
        if args.sensitivity_seeds < 1:
            raise ValueError(f"--sensitivity-seeds must be >= 1, got {args.sensitivity_seeds}")
        sequential = args.sequential or args.percentile is not None
        if args.max_seeds is not None and not sequential:
            raise ValueError("--max-seeds applies to the sequential seed rule; give --sequential or --percentile too")
        if args.max_seeds is not None and args.max_seeds < args.seeds:
            raise ValueError(f"--max-seeds ({args.max_seeds}) must be >= --seeds ({args.seeds})")
        if args.percentile is not None:
            if not (0 < args.percentile <= 100):
                raise ValueError(f"--percentile must be in (0, 100], got {args.percentile:g}")
            overrides = {**overrides, "decision_statistic": "percentile", "decision_percentile": args.percentile}
        seeds: int | list[int] = (args.seeds if args.seed_start == 0
                                  else list(range(args.seed_start, args.seed_start + args.seeds)))
        request = make_request(
            scenario,
            [v / 3.6 for v in speeds_kmh],
            states=states,
            seeds=seeds,
            profile=args.profile,
            overrides=overrides,
            cars=args.cars,
            friction=friction,
        )
    except (AssessmentError, ValueError) as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 2
    try:
        result = run_sweep(request, evaluator, max_workers=args.workers, sequential=sequential,
                           max_seeds=args.max_seeds,
                           resolve=None if args.resolve_kmh is None else args.resolve_kmh / 3.6)
    except AssessmentError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 1
    if args.sensitivity:
        from backend.physics.assessment.sensitivity import with_sensitivity

        try:
            costs = with_sensitivity(result, evaluator, seeds=args.sensitivity_seeds)
        except AssessmentError as exc:
            print(f"{prog}: {exc}", file=sys.stderr)
            return 1
    doc = result.to_dict()
    doc["scenario"] = str(args.scenario)
    if args.sensitivity:
        doc["sensitivity_cost"] = costs
    if args.evaluator is None:
        from backend.physics.assessment.sweep import state_contact_jumps
        from backend.physics.scenario import ScenarioError

        # conformal wheel/rail pairs: a contact point jumping across the wheel makes that wheel's
        # criteria depend on the contact-table step (docs/studies/zhou2023.md)
        try:
            doc["contact_jumps"] = {st: state_contact_jumps(scenario, st) for st in states}
        except ScenarioError as exc:
            print(f"{prog}: contact check: {exc}", file=sys.stderr)
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        _print_table(doc)
    return 0


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep",
        help="speed sweep over wear states and seeds; safe speed per state",
        description=__doc__.split("\n\n")[0],
    )
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file (e.g. examples/zhou2023-yard.toml)")
    p.add_argument("--speeds", required=True, help="comma-separated speeds in km/h, e.g. 5,10,15,20,25")
    p.add_argument("--cars", type=int, default=None, help="number of cars (default: the scenario's)")
    p.add_argument("--states", default=DEFAULT_STATES, help=f"comma-separated wear states (default {DEFAULT_STATES})")
    p.add_argument("--seeds", type=int, default=1, help="number of irregularity seeds N (default 1)")
    p.add_argument("--seed-start", type=int, default=0, metavar="K",
                   help="first irregularity seed: the seeds are K .. K+N-1 (default 0)")
    p.add_argument("--percentile", type=float, default=None, metavar="P",
                   help="decide on the P-th percentile over the seeds (0 < P <= 100, e.g. 95) with the "
                        "sequential seed rule (default: the worst seed decides)")
    p.add_argument("--sequential", action="store_true",
                   help="the sequential seed rule on the profile's own statistic: seeds K .. K+N-1 and the next N "
                        "must give the same safe speed, else N doubles up to --max-seeds (implied by --percentile)")
    p.add_argument("--max-seeds", type=int, default=None, metavar="M",
                   help="with --sequential or --percentile: largest seed set of the sequential rule (default 4 N)")
    p.add_argument("--resolve-kmh", type=float, default=None, metavar="R",
                   help="bisect the boundary speed to R km/h after the grid (default: the grid only)")
    p.add_argument("--track", choices=TRACK_MODEL_NAMES, default=None,
                   help="track model of every case (lumped | flexible), replacing the scenario's [track] model")
    p.add_argument("--friction-states", default=None, metavar="NAMES",
                   help=f"comma-separated named friction states ({', '.join(FRICTION_STATE_NAMES)}), each on both "
                        "rails; with several, each seed runs on one state, drawn by the shares, so the decision's "
                        "statistic is over the mixture (default: every case on the scenario's [friction])")
    p.add_argument("--friction-shares", default=None, metavar="SHARES",
                   help="comma-separated shares of the running of --friction-states, in their order, summing to 1, "
                        "e.g. 0.9,0.1 (default: equal shares)")
    p.add_argument("--sensitivity", action="store_true",
                   help="after the decision, re-run its boundary speeds with each named parameter at the ends of "
                        "its uncertainty (friction, gauge, irregularity amplitude, wheel and rail state, motor "
                        "attraction, primary yaw stiffness, car load): the decision's sensitivity rows; costs "
                        "8 x 2 x (1-2 speeds) x --sensitivity-seeds simulations per state")
    p.add_argument("--sensitivity-seeds", type=int, default=1, metavar="S",
                   help="with --sensitivity: the decision's S worst seeds at the governing speed are re-run (default 1)")
    p.add_argument("--profile", choices=ASSESSMENT_PROFILE_NAMES, default=DEFAULT_ASSESSMENT_PROFILE,
                   help=f"assessment profile (default {DEFAULT_ASSESSMENT_PROFILE})")
    p.add_argument(
        "--override", action="append", metavar="KEY=VALUE",
        help="edit the profile, e.g. max_q_over_p.limit=0.9 or axle_lateral_force.decisive=true (repeatable)",
    )
    p.add_argument(
        "--wear-state-dir", default=None, metavar="DIR",
        help="add the state worn-worn-predicted from a wear prediction's report directory "
             "(railwear wear --out OUT: OUT/90000km): predicted wheels per axle/side, predicted outer rail",
    )
    p.add_argument("--wear-state-rail-site", default=None, metavar="SITE",
                   help="rail site of --wear-state-dir (default: the curve of the smallest radius)")
    p.add_argument("--workers", type=int, default=None, help="worker processes (default: the local cores)")
    # Hidden: MODULE:FUNCTION evaluator(case, profile) -> RunAssessment (tests, custom engines).
    p.add_argument("--evaluator", default=None, help=argparse.SUPPRESS)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_sweep)

