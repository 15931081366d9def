"""Benchmark: wall time of the 90 000 km wear prediction of one car on a wear example.

    .venv/bin/python benchmarks/wear.py [--example examples/lim-metro-line.toml] [--to-km 90000]
                                        [--step-km 10000] [--depth-step-mm 0.1] [--integrator euler]
                                        [--reuse-tolerance-mm MM] [--workers N] [--one-direction]
                                        [--quick]

Prints (no assertions; figures are noisy when the machine is shared):

* the full prediction with the dynamics engine: the example's wear command with the traffic,
  directions and friction shares of its ``[wear]`` table (default ``examples/lim-metro-line.toml``,
  the LIM metro line's load collective: 20 load cases, 10 a way, the car shuttling;
  ``examples/ding2022-line.toml``: Ding2022's main line, 16 load cases), the CLI's default step
  control (≤ 10 000 km and ≤ 0.1 mm of depth per step), load cases in ``--workers`` processes
  (default one per CPU; a site's cases in one, sharing their contact tables;
  ``--reuse-tolerance-mm``: only the cases whose contact band moved re-run): wall time,
  mileage steps, simulations run, time per load-case evaluation, their outcomes, and Sd of
  every wheel at each report mileage (30 000 / 60 000 / 90 000 km within the horizon). ``--one-direction``: every load case one way only (a car
  that always runs the same way round, as on a loop line: the wheels of one side hollow);
* how the wall time scales with the number of load cases (1, 2, 4, all; one mileage step, with as many
  contact tables as on a worn state);
* where one serial evaluation of all load cases goes (cProfile, in process): the time loops, the
  contact tables (lowest-point searches, Hertz/Kalker fields, the rest of the table build), the
  wear accumulation and the rest (``--no-split`` skips it);
* the accumulation alone (``compute_load_case_wear`` on a 10 000-sample, 8-wheel,
  2-point series) in samples per second, for the pressure (``energy``) and the slip-field
  deposits, on Hertz strips and on the Kik-Piotrowski band;
* the step API (``MileageLoop``) as the service's chain uses it, on synthetic load cases: the
  loop stored and resumed before every evaluation, the time per step at the start and the end
  of the forecast (flat: a step does not replay the ones before it) and the size of a state.

The full prediction also prints the wall time of its first and last mileage steps (the loop
stored and resumed before each, as in the service). The reference kernel of
benchmarks/dynamics.py is timed at the start and after the prediction, so a figure can be compared
with one taken on a faster or slower day.

Target (issues 8 and 23): ≤ 3 min for the 90 000 km prediction of one car on 2 cores, on the real
line's collective.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import importlib.util
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _state(mix, wheel, rail, offset: int | None = None):
    """Every wheel ``wheel`` and every site's rail ``rail`` (one contact table serves every case), or
    with ``offset`` each wheel and each site's rail raised by its own few nanometres (``offset`` more
    for profiles no cache has seen): the same contact as new, but as many distinct wheel–rail pairs
    (contact tables) as on a worn state, where every wheel and every site's rails differ."""
    from backend.physics.wear.mileage import WearState

    def raised(profile, k):
        if offset is None:
            return profile
        return dataclasses.replace(profile, height=np.asarray(profile.height) + (k + offset) * 1e-9)

    sites = sorted({c.site for c in mix.load_cases})
    return WearState({(a, s): raised(wheel, 2 * a + (s == "right")) for a in (1, 2, 3, 4) for s in ("left", "right")},
                     {(site, s): raised(rail, 2 * i + (s == "right") + 1) for i, site in enumerate(sites)
                      for s in ("left", "right")})


@functools.cache
def _dynamics_benchmark():
    spec = importlib.util.spec_from_file_location("bench_dynamics", ROOT / "benchmarks" / "dynamics.py")
    assert spec and spec.loader
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def reference_kernel_us() -> float:
    """One unit of benchmarks/dynamics.py's reference kernel [µs], median of its repeats, timed now:
    the machine's speed beside the figures of this run."""
    return statistics.median(_dynamics_benchmark().reference_us())


def _steps(seconds: list[float]) -> str:
    """Wall time of the first and last mileage steps (the first one includes compilation)."""
    n = max(1, min(5, len(seconds) // 4))
    first, last = seconds[1:1 + n] or seconds[:1], seconds[-n:]
    return (f"time per step {np.mean(first):.3f} s at steps 2-{1 + len(first)}, {np.mean(last):.3f} s at the last "
            f"{len(last)} (first step {seconds[0]:.3f} s)")


#: the parts of an evaluation by the functions that do them (cProfile's cumulative time of each, the
#: tables' own parts inside the table build)
SPLIT = {
    "time loops (integrator.run_loop)": ("integrator.py", "run_loop"),
    "contact tables (solver.profile_contact)": ("profile_contact.py", "profile_contact"),
    "  of which lowest-point searches (geometry._wheel_table_kernel)": ("geometry.py", "_wheel_table_kernel"),
    "  of which Hertz/Kalker fields (profile_contact._augment)": ("profile_contact.py", "_augment"),
    "wear accumulation (loadcase.compute_load_case_wear)": ("loadcase.py", "compute_load_case_wear"),
}


def _evaluation_split(scenario, mix, state) -> None:
    """One serial evaluation of every load case under cProfile (kernels compiled or loaded by the
    evaluations before) on the distinct profiles of :func:`_state`: the wall time of each part of :data:`SPLIT` and
    the rest."""
    import cProfile
    import pstats

    from backend.physics.wear.simulation import simulation_load_case_function

    f = simulation_load_case_function(scenario, mix, workers=1)
    prof = cProfile.Profile()
    t = time.perf_counter()
    prof.enable()
    f(state)
    prof.disable()
    total = time.perf_counter() - t
    f.close()
    stats = pstats.Stats(prof).stats  # type: ignore[attr-defined]
    print(f"one serial evaluation of {len(mix.load_cases)} load cases on new profiles, every wheel and site's rail "
          f"distinct (the tables of a worn state), profiled: {total:.2f} s")
    top = 0.0
    for label, (file, func) in SPLIT.items():
        cum = sum(v[3] for k, v in stats.items() if k[0].endswith(file) and k[2] == func)
        if not label.startswith(" "):
            top += cum
        print(f"  {label}: {cum:.2f} s ({cum / total:.0%})")
    print(f"  the rest: {total - top:.2f} s ({(total - top) / total:.0%})")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--example", default=str(ROOT / "examples" / "lim-metro-line.toml"),
                    help="wear example (a scenario with a [wear] table)")
    ap.add_argument("--to-km", type=float, default=90000.0)
    ap.add_argument("--integrator", choices=("euler", "heun"), default="euler")
    ap.add_argument("--step-km", type=float, default=10000.0)
    ap.add_argument("--depth-step-mm", type=float, default=0.1, help="0 = fixed steps of --step-km")
    ap.add_argument("--reuse-tolerance-mm", type=float, default=None,
                    help="re-run only the load cases whose contact band moved more than this (default: all)")
    ap.add_argument("--workers", type=int, default=0, help="load-case processes (0: one per available CPU)")
    direction = ap.add_mutually_exclusive_group()
    direction.add_argument("--one-direction", action="store_true",
                           help="every load case one way only (default: both ways, the example's command)")
    direction.add_argument("--both-directions", action="store_true", help="the default (kept for scripts)")
    ap.add_argument("--quick", action="store_true", help="skip the full prediction")
    ap.add_argument("--no-split", action="store_true", help="skip the profiled evaluation")
    args = ap.parse_args(argv)

    from backend.physics.scenario import read_scenario_file as _read
    from backend.physics.wear.forecast import forecast_setup, sub_mix
    from backend.physics.wear.loadcase import ContactSeries, compute_load_case_wear
    from backend.physics.wear.mileage import LoadCaseError, MileageLoop, WearRangeError, wheel_name
    from backend.physics.wear.simulation import available_cpus, simulation_load_case_function

    workers = args.workers if args.workers > 0 else available_cpus()
    print(f"cpus visible: {os.cpu_count()}, available: {available_cpus()}, load average {os.getloadavg()[0]:.2f} "
          f"(figures are noisy on a shared machine); reference kernel {reference_kernel_us():.3f} µs")
    scenario, table = _read(args.example)
    if not table:
        ap.error(f"{args.example}: no [wear] table (a wear example names its load cases and traffic there)")
    # the example's own traffic: the rails wear too and share the step control
    setup = forecast_setup(scenario, table, both_directions=False if args.one_direction else None,
                           to_km=args.to_km, step_km=args.step_km, depth_step_mm=args.depth_step_mm,
                           integrator=args.integrator, reuse_tolerance_mm=args.reuse_tolerance_mm)
    mix = setup.mix
    print(f"example {Path(args.example).name}: {len(mix.load_cases)} load cases, "
          f"{mix.trains_per_day:g} trains and {mix.vehicle_km_per_day} vehicle-km a day")
    wheel = setup.initial.wheels[(1, "left")]
    rail = setup.initial.rails[(mix.load_cases[0].site, "left")]

    # accumulation alone
    n = 10000
    ch = {"lateral_wheel": np.full((n, 2), 0.070), "lateral_rail": np.zeros((n, 2)),
          "normal_force": np.tile([60e3, 20e3], (n, 1)), "semi_axis_a": np.full((n, 2), 6e-3),
          "semi_axis_b": np.full((n, 2), 4e-3), "creepage_longitudinal": np.full((n, 2), 1e-3),
          "creepage_lateral": np.full((n, 2), 3e-3), "spin": np.full((n, 2), 0.1),
          "force_longitudinal": np.full((n, 2), -5e3), "force_lateral": np.full((n, 2), -12e3)}
    ch["lateral_wheel"][:, 1] = 0.032
    series = [ContactSeries.from_channels(ch, axle=a, side=s, speed=np.full(n, 15.0), distance_step=np.full(n, 0.075))
              for a in (1, 2, 3, 4) for s in ("left", "right")]
    wheels = {(a, s): wheel for a in (1, 2, 3, 4) for s in ("left", "right")}
    rails = {"left": rail, "right": rail}
    for penetration in (0.0, 5e-5):  # none: Hertz strips; 50 μm: the Kik-Piotrowski band of the point
        for ser in series:
            ser.channels["penetration"] = np.full((n, 2), penetration)
        patch = "Kik-Piotrowski band" if penetration else "Hertz strips"
        for dist in ("energy", "slip_field"):
            compute_load_case_wear(series[:1], {(1, "left"): wheel}, {"left": rail}, distribution=dist)  # compile
            t = time.perf_counter()
            compute_load_case_wear(series, wheels, rails, distribution=dist, grid=(8, 12))
            dt = time.perf_counter() - t
            print(f"accumulation ({dist}, {patch}, 8x12 grid): {8 * n * 2 / dt:,.0f} contact samples/s "
                  f"({dt:.2f} s for 8 wheels x {n} x 2)")

    # scaling with the number of load cases (one mileage step: the profiles are new at every step,
    # so the contact tables are built again, one per wheel and site's rail; the line samples are kept
    # from step to step)
    state = _state(mix, wheel, rail)
    simulation_load_case_function(scenario, sub_mix(mix, [mix.load_cases[0].name]))(state)  # compile / load the kernels
    runs = 0
    for k in sorted({1, 2, 4, 8, len(mix.load_cases)}):
        sub = sub_mix(mix, [c.name for c in mix.load_cases[:k]])
        for n_proc in sorted({1, workers if k == len(mix.load_cases) else 1}):
            f = simulation_load_case_function(scenario, sub, workers=n_proc)
            f(state)  # the line samples (and, with workers, the processes) as in a step after the first
            # profiles the tables' caches have not seen, one per wheel and site's rail, as after a step
            runs += 1
            nudged = _state(mix, wheel, rail, offset=100 * runs)
            t = time.perf_counter()
            f(nudged)
            print(f"load cases {k:2d}: one evaluation {time.perf_counter() - t:6.2f} s in {n_proc} process(es)")
            f.close()

    if not args.no_split:
        _evaluation_split(scenario, mix, _state(mix, wheel, rail, offset=10_000))

    # the step API on synthetic load cases, stored and resumed before every evaluation
    synthetic = dataclasses.replace(setup, synthetic=True)
    f_syn = synthetic.load_case_function()
    loop = synthetic.loop()
    per_step, size = [], 0
    while not loop.done:
        t = time.perf_counter()
        data = loop.dump()
        loop = MileageLoop.load(data, mix)
        loop.step(f_syn)
        per_step.append(time.perf_counter() - t)
        size = len(data)
    print(f"step API, synthetic load cases, stored and resumed at every step: {len(per_step)} steps to "
          f"{loop.km:.0f} km; {_steps(per_step)}; stored state {size / 1e6:.1f} MB")

    if not args.quick:
        outcomes: dict[str, int] = {}

        def on_run(case, res):
            outcomes[res.outcome.status] = outcomes.get(res.outcome.status, 0) + 1

        f = setup.load_case_function(on_run=on_run, workers=workers)
        loop = setup.loop()
        per_step = []
        t = time.perf_counter()
        try:
            while not loop.done:
                t_step = time.perf_counter()
                loop = MileageLoop.load(loop.dump(), mix)
                loop.step(f)
                per_step.append(time.perf_counter() - t_step)
        except (WearRangeError, LoadCaseError) as exc:  # e.g. fixed 5000 km steps: the R 100 m root runs away
            print(f"prediction stopped after {time.perf_counter() - t:.1f} s: {exc}")
            return 1
        finally:
            f.close()
        wall = time.perf_counter() - t
        print(f"reference kernel after the prediction {reference_kernel_us():.3f} µs, load average {os.getloadavg()[0]:.2f}")
        p = loop.result()
        sd = p.measure_series((1, "left"), "flange_thickness")
        sd_r = p.measure_series((1, "right"), "flange_thickness")
        steps = f"step <= {args.step_km:.0f} km" + (f" and <= {args.depth_step_mm:g} mm" if setup.options.depth_step else "")
        print(f"prediction to {args.to_km:.0f} km, {len(mix.load_cases)} load cases, {steps}, {workers} workers: "
              f"{wall:.1f} s wall ({len(p.steps_km)} steps, {p.load_case_calls} evaluations, {sum(outcomes.values())} simulations, "
              f"{wall / max(p.load_case_calls, 1):.1f} s per evaluation), outcomes {outcomes}")
        print(f"  {_steps(per_step)}; outcome {p.outcome}" + (f": {p.out_of_service_reason}" if p.out_of_service_reason else ""))
        print(f"  axle 1 Sd left {sd[0] * 1e3:.2f} -> {sd[-1] * 1e3:.2f} mm, right {sd_r[0] * 1e3:.2f} -> "
              f"{sd_r[-1] * 1e3:.2f} mm; max balance error {max(p.balance_errors, default=0):.2e}")
        for key in sorted(p.wheel_measures):
            m = p.wheel_measures[key][-1]
            print(f"  axle {key[0]} {key[1]:5s}: Sd {m['flange_thickness'] * 1e3:.2f} Sh {m['flange_height'] * 1e3:.2f} "
                  f"qR {m['qr'] * 1e3:.2f} D {m['diameter'] * 1e3:.2f} mm")
        reports = p.to_dict()["reports"]
        print("  Sd [mm] at " + ", ".join(f"{k:.0f}" for k in [0.0, *(r["mileage_km"] for r in reports)]) + " km:")
        for key in sorted(p.wheel_measures):
            new_sd = p.measure_series(key, "flange_thickness")[0] * 1e3
            print(f"    axle {key[0]} {key[1]:5s}: {new_sd:.3f} " + " ".join(
                f"{r['wheels'][wheel_name(key)]['flange_thickness_mm']:.3f}" for r in reports))
    return 0


if __name__ == "__main__":
    sys.exit(main())
