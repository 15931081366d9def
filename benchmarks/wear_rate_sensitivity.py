"""Diagnostic: how fast a load case's wear at the Sd point changes within one mileage step.

    .venv/bin/python benchmarks/wear_rate_sensitivity.py [--example examples/lim-metro-line.toml]
                                                         [--at-km 20000] [--cases R100,R100_lubricated]
                                                         [--dk-km 0,5,10,20,40,80,160,320,640]
                                                         [--wheels axle1_left,axle1_right]
                                                         [--report-km 10000,20000,30000,60000,90000]

Runs the example's forecast to 90 000 km (Euler, the CLI's default step control, steps landing on
``--report-km``, serial) as far as ``--at-km`` (one of the report mileages), takes
the rates of every load case on the profiles there, advances all profiles by ``dk`` km at those
rates, and evaluates ``--cases`` again on each advanced state. Prints, per dk and case, the
load-case budget of each wheel in ``--wheels``: the wear at the Sd point and the worn area per
10 000 km (``backend.physics.wear.mileage.load_case_budget``). A rate that changes by a large
factor over a dk shorter than one step (the forecast's steps are printed) means the step cannot
follow it; a worn area that stays while the Sd-point rate grows means the wear moves on the
profile. No assertions; about 8 min on 2 cores at 20 000 km.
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
    wheels = set(args.wheels.split(","))
    f = setup.load_case_function()
    loop = setup.loop()
    t = time.perf_counter()
    while loop.km < args.at_km - 1e-6:
        loop.step(f)
    steps = loop.result().steps_km
    print(f"forecast to {loop.km:.0f} km: {len(steps)} steps in {time.perf_counter() - t:.0f} s, the last ones "
          + ", ".join(f"{s:.0f}" for s in steps[-5:]) + " km long")
    state, o = loop.state, loop.options
    rates = mileage._mileage_rates(f(state), loop._cases, loop._per_km, loop._passes_day, loop.mix, state,
                                   loop._rails_move)
    g = setup.load_case_function(cases=cases)
    print("dk [km] | case | wheel: Sd-point wear [mm / 10 000 km], worn area [mm² / 10 000 km]")
    for dk in (float(x) for x in args.dk_km.split(",")):
        moved = state.copy()
        for key, rate in rates.wheel.items():
            moved.wheels[key] = apply_depth(state.wheels[key], rate * dk, o.smoothing_length, "wheel").profile
        for key, rate in rates.rail.items():
            moved.rails[key] = apply_depth(state.rails[key], rate * dk, o.smoothing_length, "rail").profile
        budget = mileage.load_case_budget(g(moved), loop._cases, loop._per_km, moved, o.smoothing_length)
        for name in cases:
            cells = [f"{w}: {v['sd_point_wear_mm_per_10000km'] or 0.0:.4f}, {v['worn_area_mm2_per_10000km']:.3f}"
                     for w, v in sorted(budget[name]["wheels"].items()) if w in wheels]
            print(f"{dk:7.0f} | {name} | " + "; ".join(cells), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
