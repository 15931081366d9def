"""Diagnostic: how fast a load case's wear at the Sd point changes within one mileage step.

    .venv/bin/python benchmarks/wear_rate_sensitivity.py [--example examples/lim-metro-line.toml]
                                                         [--at-km 20000] [--cases R100,R100_lubricated]
                                                         [--dk-km 0,5,10,20,40,80,160,320,640]
                                                         [--wheels axle1_left,axle1_right]
                                                         [--report-km 10000,20000,30000,60000,90000]
                                                         [--seeds 1,2,3] [--workers 2] [--conformity]
                                                         [--advance all,wheel-flange,wheel-tread/R100]
                                                         [--distribution]

Runs the example's forecast to 90 000 km (Euler, the CLI's default step control, steps landing on
``--report-km``, serial) as far as ``--at-km`` (one of the report mileages), takes
the rates of every load case on the profiles there, advances all profiles by ``dk`` km at those
rates, and evaluates ``--cases`` again on each advanced state. Prints, per dk and case, the
load-case budget of each wheel in ``--wheels``: the wear at the Sd point and the worn area per
10 000 km (``backend.physics.wear.mileage.load_case_budget``). A rate that changes by a large
factor over a dk shorter than one step (the forecast's steps are printed) means the step cannot
follow it; a worn area that stays while the Sd-point rate grows means the wear moves on the
profile. No assertions; about 8 min on 2 cores at 20 000 km.

``--seeds``: the ``--cases`` are run on each of these irregularity seeds (the example's
``[irregularity] seed`` replaced), both for the rates the profiles are advanced with (the mean over
the seeds; the other load cases on the example's seed) and on each advanced state, which prints
every seed's figures and their mean. Whether the growth with dk is a property of the mean wear
(the wheel's many track realisations) or of one realisation's contact path.

``--conformity``: for the first of ``--wheels`` on its rail of the first case's site, the wheelset
centred in yaw and shifted laterally (nominal gauge, online search), at every y where the lowest
point lies on the flange root or flange (contact angle ≥ 0.25 rad): the angle, the point's lateral
track position and the width of the wheel–rail gap within 10 and 30 µm of its minimum, per dk. A
width of millimetres is a conformal contact, whose lowest point a small change of the profile moves
far.

``--advance``: which part of the wear the profiles are advanced by, one variant or several
(comma-separated; each variant runs the whole dk series). A variant is ``WHAT`` or ``WHAT/CASES``:
``WHAT`` is ``all`` (default), ``wheels`` or ``rails`` (only those profiles move), ``wheel-flange``
or ``wheel-tread`` (only the wheels, and on each only its nodes at least / less than 3 mm above
its tread datum: the flange face, or the tread with the lowest 3 mm of the flange root; the
update's smoothing, σ 1 mm, spreads a little across that edge); ``CASES`` (``+``-separated) takes the
rates of those load cases alone instead of the whole mix's. Which change of the profiles makes a
case's Sd-point rate grow: its own flange wear (a local feedback), the tread wear of the whole line
(the load moving between a two-point contact's tread and flange), or the rail's.

``--distribution``: for the first of ``--wheels``, per dk and case, where on its flange face the
case wears it: the smoothed wear depth [mm / 10 000 km] at the flange-face nodes nearest every
second mm of height above the current tread datum (0–20 mm; the Sd point is at 10 mm).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--example", default=str(ROOT / "examples" / "lim-metro-line.toml"))
    ap.add_argument("--at-km", type=float, default=20000.0)
    ap.add_argument("--cases", default="R100,R100_lubricated")
    ap.add_argument("--dk-km", default="0,5,10,20,40,80,160,320,640")
    ap.add_argument("--wheels", default="axle1_left,axle1_right")
    ap.add_argument("--report-km", default="10000,20000,30000,60000,90000")
    ap.add_argument("--seeds", default="", help="irregularity seeds of --cases (default: the example's)")
    ap.add_argument("--workers", type=int, default=1, help="processes for the forecast to --at-km")
    ap.add_argument("--conformity", action="store_true", help="the contact's conformity per dk (see above)")
    ap.add_argument("--advance", default="all", help="what the profiles are advanced by (see above)")
    ap.add_argument("--distribution", action="store_true", help="the wear along the flange face (see above)")
    args = ap.parse_args(argv)
    reports = [float(x) for x in args.report_km.split(",") if x]
    if not any(abs(r - args.at_km) < 1e-6 for r in reports):
        ap.error(f"--at-km {args.at_km:g} must be one of --report-km {args.report_km} (the steps land on them)")

    from backend.physics.scenario import read_scenario_file
    from backend.physics.wear import mileage
    from backend.physics.wear.forecast import forecast_setup
    from backend.physics.wear.update import apply_depth

    scenario, table = read_scenario_file(args.example)
    setup = forecast_setup(scenario, table, to_km=max(90000.0, *reports), report_km=reports)
    cases = [c for c in args.cases.split(",") if c]
    unknown = sorted(set(cases) - set(setup.mix.cases))
    if unknown:
        ap.error(f"load cases {unknown} not in the example (it has {sorted(setup.mix.cases)})")
    variants = [_variant(v, setup.mix.cases, ap) for v in args.advance.split(",") if v]
    wheels = set(args.wheels.split(","))
    seeds = [int(x) for x in args.seeds.split(",") if x.strip()]
    f = setup.load_case_function(workers=args.workers)
    loop = setup.loop()
    t = time.perf_counter()
    while loop.km < args.at_km - 1e-6:
        loop.step(f)
    steps = loop.result().steps_km
    print(f"forecast to {loop.km:.0f} km: {len(steps)} steps in {time.perf_counter() - t:.0f} s, the last ones "
          + ", ".join(f"{s:.0f}" for s in steps[-5:]) + " km long")
    state, o = loop.state, loop.options
    if seeds:
        per_seed = {k: _seeded(scenario, table, reports, k).load_case_function(cases=cases) for k in seeds}
    else:
        per_seed = {None: setup.load_case_function(cases=cases)}
    wear = f(state)
    wear.update(_mean({k: g(state) for k, g in per_seed.items()}, cases))
    print("dk [km] | advance | seed | case | wheel: Sd-point wear [mm / 10 000 km], worn area [mm² / 10 000 km]")
    for (what, by), dk in ((v, float(x)) for v in variants for x in args.dk_km.split(",")):
        chosen = wear if by is None else {n: wear[n] for n in by}
        rates = mileage._mileage_rates(chosen, loop._cases, loop._per_km, loop._passes_day, loop.mix, state,
                                       loop._rails_move)
        label_v = what + ("" if by is None else "/" + "+".join(by))
        moved = state.copy()
        if what != "rails":
            for key, rate in rates.wheel.items():
                moved.wheels[key] = apply_depth(state.wheels[key], _zone(state.wheels[key], rate, what) * dk,
                                                o.smoothing_length, "wheel").profile
        if what in ("all", "rails"):
            for key, rate in rates.rail.items():
                moved.rails[key] = apply_depth(state.rails[key], rate * dk, o.smoothing_length, "rail").profile
        if args.conformity:
            _conformity(setup, moved, cases[0], sorted(wheels)[0], dk)
        runs = {k: g(moved) for k, g in per_seed.items()}
        rows = list(runs.items()) + ([("mean", _mean(runs, cases))] if len(runs) > 1 else [])
        for label, got in rows:
            budget = mileage.load_case_budget(got, loop._cases, loop._per_km, moved, o.smoothing_length)
            for name in cases:
                cells = [f"{w}: {v['sd_point_wear_mm_per_10000km'] or 0.0:.4f}, {v['worn_area_mm2_per_10000km']:.3f}"
                         for w, v in sorted(budget[name]["wheels"].items()) if w in wheels]
                print(f"{dk:7.0f} | {label_v} | {label if label is not None else '-'} | {name} | "
                      + "; ".join(cells), flush=True)
                if args.distribution:
                    _flange_distribution(got[name], loop._per_km[name] * loop._cases[name].length_m, moved,
                                         sorted(wheels)[0], o.smoothing_length)
    return 0


def _flange_distribution(lc, weight, state, wheel_name, smoothing_length):
    """Print the case's smoothed wear depth on ``wheel_name``'s flange face per mm above its datum."""
    import numpy as np

    from backend.physics.profiles.wheel_measures import measure_wheel
    from backend.physics.wear import curves
    from backend.physics.wear.mileage import wheel_name as name_of
    from backend.physics.wear.update import smooth_depth

    key = next(k for k in state.wheels if name_of(k) == wheel_name)
    lat, hei = curves.as_arrays(state.wheels[key])
    m = measure_wheel(curves.to_profile(state.wheels[key], "wheel"))
    depth = smooth_depth(curves.arc_length(lat, hei), np.maximum(np.asarray(lc.wheel_depth_per_m[key]), 0.0),
                         smoothing_length) * weight * 1.0e4 * 1e3
    face = (lat < m.tread_datum_lateral) & (lat > m.flange_tip_lateral)  # between the tip and the datum
    idx = np.nonzero(face)[0]
    cells = []
    for dz in range(0, 21, 2):
        z = m.tread_datum_height + dz * 1e-3
        i = idx[int(np.argmin(np.abs(hei[idx] - z)))]
        cells.append(f"{dz:2d}:{depth[i]:.3f}")
    print("           flange face, mm above datum: wear [mm / 10 000 km]  " + " ".join(cells), flush=True)


ZONES = ("all", "wheels", "rails", "wheel-flange", "wheel-tread")
#: the wheel nodes of ``wheel-flange``: at least this height above the tread datum [m]
FLANGE_ZONE_HEIGHT = 3e-3


def _variant(text, cases, ap):
    what, _, by = text.partition("/")
    if what not in ZONES:
        ap.error(f"--advance {text!r}: {what!r} is not one of {', '.join(ZONES)}")
    names = [n for n in by.split("+") if n] if by else None
    unknown = sorted(set(names or ()) - set(cases))
    if unknown:
        ap.error(f"--advance {text!r}: load cases {unknown} not in the example")
    return what, names


def _zone(profile, rate, what):
    """``rate`` with the nodes outside ``what``'s zone of the wheel ``profile`` set to zero."""
    import numpy as np

    from backend.physics.profiles.wheel_measures import measure_wheel
    from backend.physics.wear import curves

    if what in ("all", "wheels"):
        return rate
    _, height = curves.as_arrays(profile)
    flange = height >= measure_wheel(curves.to_profile(profile, "wheel")).tread_datum_height + FLANGE_ZONE_HEIGHT
    return np.where(flange if what == "wheel-flange" else ~flange, rate, 0.0)


def _conformity(setup, state, case_name, wheel_name, dk):
    import numpy as np

    from backend.physics.contact import geometry as G
    from backend.physics.wear.mileage import wheel_name as name_of

    case = next(c for c in setup.mix.load_cases if c.name == case_name)
    key = next(k for k in state.wheels if name_of(k) == wheel_name)
    axle, side = key
    wl, wr = state.wheels[(axle, "left")], state.wheels[(axle, "right")]
    rl, rr = state.rails[(case.site, "left")], state.rails[(case.site, "right")]
    pr = setup.scenario.profiles
    from backend.physics.vehicle import scenario_vehicle

    track = G.WheelsetTrack(wl, wr, rl, rr, gauge=pr.gauge_mm / 1e3, measuring_depth=pr.measuring_depth_mm / 1e3,
                            inclination=pr.inclination, flange_back=pr.flange_back_mm / 1e3,
                            wheel_radius=float(scenario_vehicle(setup.scenario).wheel_radius))
    for y in np.arange(-14e-3, 14.001e-3, 0.5e-3):
        d = track.search(side, y=float(y), max_points=3, window=2e-3, prominence=1e-7)
        if d["gap"].size == 0:
            continue
        k = int(np.argmin(d["gap"]))
        if abs(d["contact_angle"][k]) < 0.25:
            continue
        y0 = d["lateral_track"][k]
        yt = y0 + np.arange(-30e-3, 30.001e-3, 0.05e-3)
        g = G.gap_at_rail_points(track, side, np.full(yt.size, y), np.zeros(yt.size), yt)
        gmin = float(np.min(g))
        widths = [float(np.sum(g <= gmin + tol)) * 0.05 for tol in (10e-6, 30e-6)]
        print(f"   conformity dk {dk:5.0f} km, {wheel_name} on {case.site} {side}: y {y * 1e3:6.1f} mm  angle "
              f"{d['contact_angle'][k]:+.3f} rad  point at {y0 * 1e3:8.2f} mm  width within 10 / 30 µm "
              f"{widths[0]:5.2f} / {widths[1]:5.2f} mm", flush=True)


def _seeded(scenario, table, reports, seed):
    """The forecast setup of ``scenario`` on irregularity seed ``seed``."""
    from backend.physics.wear.forecast import forecast_setup

    sc = scenario.model_copy(deep=True)
    sc.irregularity.seed = seed
    return forecast_setup(sc, table, to_km=max(90000.0, *reports), report_km=reports)


def _mean(runs, cases):
    """The mean over the runs (seed: {case: LoadCaseWear}) of each case's wear per metre."""
    from backend.physics.wear.loadcase import LoadCaseWear

    out = {}
    for name in cases:
        got = [r[name] for r in runs.values()]
        n = float(len(got))

        def avg(attr, got=got, n=n):
            return {k: sum(getattr(g, attr)[k] for g in got) / n for k in getattr(got[0], attr)}

        out[name] = LoadCaseWear(sum(g.distance for g in got) / n, avg("wheel_depth_per_m"),
                                 avg("rail_depth_per_passage"), avg("wheel_volume_per_m"), avg("wheel_area_per_m"),
                                 avg("rail_area_per_passage"), sum(g.undeposited_fraction for g in got) / n)
    return out


if __name__ == "__main__":
    sys.exit(main())
