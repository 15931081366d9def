"""Dynamics engine performance: real-time factor, compile / cache-load time, JIT speed-up.

    .venv/bin/python benchmarks/dynamics.py [--quick | --guard | --yard-matrix]

Prints (one core; figures are noisy when other jobs share the machine):
- real-time factor (wall / simulated) of the Zhou2023 yard example at 25 km/h for 1 car
  and 6 cars (issue 6 targets ≤ 0.01 and ≤ 0.06), with the time step used;
- first-call compile time of the kernels (fresh NUMBA_CACHE_DIR) and the cached-load time
  (second process, same cache), each in a subprocess;
- the compiled / interpreted ratio of one right-hand-side evaluation (interpreted:
  NUMBA_DISABLE_JIT=1 in a subprocess).

``--guard`` is the CI performance guard (`make bench-guard`, run by `.ci/run`): a few simulated
seconds of the 1-car yard run against a fixed reference kernel timed in the same process; it
exits non-zero when the ratio of the two exceeds the allowed multiple (see ``GUARD_MAX_RATIO``).
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "zhou2023-yard.toml"

_FIRST_CALL = r"""
import time, json, sys
t0 = time.perf_counter()
from backend.physics.scenario import load_scenario
from backend.physics.solver.simulation import simulate
t1 = time.perf_counter()
r = simulate(load_scenario(sys.argv[1]), cars=1, speed_kmh=25.0, max_simulated_time_s=0.01)
t2 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "first_call_s": t2 - t1}))
"""

_RHS = r"""
import time, json, sys
import numpy as np
from numba import njit
from backend.physics.scenario import load_scenario
from backend.physics.solver import kernel, layout as L, simulation as S
from backend.physics.solver.engine import _args, static_state
from backend.physics.vehicle import parameter_set
from backend.physics.vehicle.consist import build_train


@njit
def rhs_loop(n, q, qd, s, v, body, conn, ws, rail, cp, th, td, ld, ls0, lds, lim, limt, gp, cpl, trk, trt, trm):
    frames = np.zeros((body.shape[0], kernel.NFRAME))
    acc = np.zeros(q.shape[0])
    nwh = 2 * ws.shape[0]
    kk = int(th[0, 3])
    rw = np.zeros((nwh, L.NRW))
    rp = np.zeros((nwh, kk, L.NRP))
    rl = np.zeros((lim.shape[0], 4))
    rc = np.zeros(cpl.shape[0])
    st = np.zeros(4, np.int64)
    work = np.zeros((22, 3))
    cbuf = np.zeros((ws.shape[0], 2 * kk + 2, kernel.NCB))
    tp = np.zeros(kk * int(th[0, 4]))
    cd = np.zeros((ws.shape[0], kernel.NCD, kernel.NCD))
    cw = np.zeros((kernel.CD_ROWS, kernel.NCD))
    tw = np.zeros((nwh, L.NTW))
    x = 0.0
    b = kernel.borrowed  # as in kernel.run_loop: no reference counting per call
    q, qd, body, conn, ws, rail, cp = b(q), b(qd), b(body), b(conn), b(ws), b(rail), b(cp)
    th, td, ld, lim, limt, gp, cpl = b(th), b(td), b(ld), b(lim), b(limt), b(gp), b(cpl)
    frames, acc, rw, rp, rl, rc, st, work, cbuf, tp = (b(frames), b(acc), b(rw), b(rp), b(rl), b(rc), b(st),
                                                      b(work), b(cbuf), b(tp))
    cd, cw, trk, trt, trm, tw = b(cd), b(cw), b(trk), b(trt), b(trm), b(tw)
    for _ in range(n):
        kernel.rhs(q, qd, s, v, 0.0, body, conn, ws, rail, cp, th, td, ld, ls0, lds, lim, limt, gp, cpl, trk, trt,
                   trm, tw, frames, acc, False, rw, rp, rl, rc, st, work, cbuf, tp, cd, cw)
        x += acc[1]
    return x


sc = load_scenario(sys.argv[1])
p = parameter_set("Zhou2023")
contact, index = S._contact(sc, 4, None, None, p)
model = build_train(p, 1, table_index=index)
line, _ = S._line(sc, 14.0, False, "none", None, 0)
q = static_state(model, contact, line, 40.0, 6.94)
qd = np.zeros_like(q)
args = _args(model, contact, line)
rhs_loop(2, q, qd, 40.0, 6.94, *args)
n = int(sys.argv[2])
best = 1e9
for _ in range(5):
    t = time.perf_counter()
    rhs_loop(n, q, qd, 40.0, 6.94, *args)
    best = min(best, (time.perf_counter() - t) / n)
print(json.dumps({"rhs_s": best}))
"""


def _sub(code: str, *args: str, env: dict | None = None) -> dict:
    e = dict(os.environ)
    e.update(env or {})
    e.setdefault("PYTHONPATH", str(ROOT))
    out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, env=e, cwd=ROOT,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


#: --track names: the track models, and the flexible track without the rails' rates in the creepages
#: (their default there; the comparison with the step before the implicit treatment of those rates)
TRACK_CHOICES = {"lumped": ("lumped", None), "flexible": ("flexible", None),
                 "flexible-rates-out": ("flexible", False)}


def real_time_factor(cars: int, track: str = "lumped") -> dict:
    from backend.physics.scenario import load_scenario
    from backend.physics.solver.simulation import simulate

    sc = load_scenario(EXAMPLE)
    model, rates = TRACK_CHOICES[track]
    if rates is not None:
        sc.solver.rail_velocity_in_creepage = rates
    _warm()
    t = time.perf_counter()
    res = simulate(sc, cars=cars, speed_kmh=25.0, track=model)
    total = time.perf_counter() - t
    s = res.summary
    modes = res.model.track.modes if res.model.track.on else 0
    return {"cars": cars, "track": track, "outcome": s["outcome"]["status"], "simulated_s": s["simulated_time_s"],
            "loop_wall_s": s["wall_time_s"], "total_wall_s": total, "time_step_s": s["time_step_s"],
            "rtf_loop": s["wall_time_s"] / s["simulated_time_s"], "rtf_total": total / s["simulated_time_s"],
            "us_per_step_per_car": s["wall_time_s"] / s["steps"] / cars * 1e6, "modes_per_rail": modes}


# --- performance guard --------------------------------------------------------------------------
# The reference kernel: REFERENCE_ITERATIONS dependent steps of "look a value up in a table with
# linear interpolation at a position set by the current state, rotate a 2-vector by it, normalise"
# (about 20 floating-point operations with one square root and one division each, every step
# waiting on the last). Like the dynamics right-hand side (contact-table interpolation, then
# dependent arithmetic) it is bound by floating-point latency and by loads from a table larger than
# the first-level cache (REFERENCE_TABLE doubles, 256 KiB), so its time per unit follows the core's
# speed, its share of the core and the cache pressure from other jobs the way the dynamics do.
REFERENCE_ITERATIONS = 64
REFERENCE_TABLE = 32768
REFERENCE_UNITS = 8000  # units per timed repeat (20-80 ms on the development machine)
GUARD_SIMULATED_S = 2.0  # simulated seconds per guard run (10 000 steps at dt 2e-4 s)
GUARD_RUNS = 7  # dynamics runs, each with its own ratio; the median ratio is guarded
GUARD_REFERENCE_REPEATS = 3  # reference repeats before, between and after the runs (median each)
# Allowed per_step_us / reference_us of the 1-car yard run at 25 km/h. Measured on the
# 2-core development machine (AMD EPYC) shared with other jobs, load average 7.8-14.1: the guarded
# ratio was 1.06-1.69 over 23 runs (6 of them with the reference timed only before and after all
# runs; 8 pinned to one core with taskset), highest under the heaviest load, while the per-step
# cost itself ranged 3.5-21.6 µs and the reference 2.7-12.1 µs. The limit is 1.5x the worst ratio
# (1.69): load noise does not fail CI, a step about 80 % slower than the typical 1.4 does.
# RAILWEAR_PERF_GUARD_MAX_RATIO overrides it (another CPU family can shift the ratio).
GUARD_MAX_RATIO = 2.5


@functools.cache
def _reference_kernel() -> Callable[[int], float]:
    import math

    import numpy as np
    from numba import njit

    table = np.sin(np.linspace(0.0, 40.0 * np.pi, REFERENCE_TABLE)) * 0.01

    @njit(cache=False)
    def reference(units: int, table: np.ndarray) -> float:
        n = table.shape[0] - 1
        x, y = 1.0, 0.0
        acc = 0.0
        for _ in range(units):
            for _ in range(REFERENCE_ITERATIONS):
                u = (x * 7919.0 + y * 104729.0) % 1.0 * n  # a position in [0, n) set by the state
                i = int(u)
                w = u - i
                a = 0.01 + table[i] * (1.0 - w) + table[i + 1] * w  # rotation angle (small)
                c, s = 1.0 - 0.5 * a * a, a
                x, y = c * x - s * y, s * x + c * y
                r = 1.0 / math.sqrt(x * x + y * y)
                x, y = x * r, y * r
            acc += x
        return acc

    reference(1, table)  # compile (not timed)
    return functools.partial(reference, table=table)


def reference_us(repeats: int = GUARD_REFERENCE_REPEATS, units: int = REFERENCE_UNITS) -> list[float]:
    """Wall time of one reference unit [µs], once per repeat (compiled beforehand)."""
    kernel = _reference_kernel()
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        kernel(units)
        out.append((time.perf_counter() - t) / units * 1e6)
    return out


def dynamics_us_per_step(simulated_s: float = GUARD_SIMULATED_S) -> float:
    """Time-loop wall time per step of the 1-car yard run at 25 km/h [µs] (the loop only, as the
    engine reports it: no setup, no compile; warm the kernels beforehand with :func:`_warm`)."""
    from backend.physics.scenario import load_scenario
    from backend.physics.solver.simulation import simulate

    s = simulate(load_scenario(EXAMPLE), cars=1, speed_kmh=25.0, max_simulated_time_s=simulated_s).summary
    return s["wall_time_s"] / s["steps"] * 1e6


def _spread(xs: list[float]) -> str:
    return f"median {statistics.median(xs):.3f}, min {min(xs):.3f}, max {max(xs):.3f}"


def guard(max_ratio: float) -> int:
    """The CI performance guard; 1 when the ratio exceeds ``max_ratio``.

    The reference kernel is timed (median of GUARD_REFERENCE_REPEATS) before the first dynamics run,
    between the runs and after the last, so each run's ratio uses the reference timed right before
    and after it: a change of the machine's load during the guard moves both alike. The guarded
    figure is the median of the GUARD_RUNS per-run ratios."""
    load = os.getloadavg()
    t0 = time.perf_counter()
    warm_dynamics_s = _warm()
    t1 = time.perf_counter()
    _reference_kernel()
    ref_compile_s = time.perf_counter() - t1
    refs = [statistics.median(reference_us())]
    steps: list[float] = []
    for _ in range(GUARD_RUNS):
        steps.append(dynamics_us_per_step())
        refs.append(statistics.median(reference_us()))
    ratios = [st / ((r0 + r1) / 2) for st, r0, r1 in zip(steps, refs[:-1], refs[1:], strict=True)]
    ratio = statistics.median(ratios)
    per_step, ref = statistics.median(steps), statistics.median(refs)
    print(f"perf guard: load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} at start, "
          f"{os.getloadavg()[0]:.2f} at end; CPUs available {len(os.sched_getaffinity(0))}")
    print(f"perf guard: warm-up (compile or cache load, not timed) dynamics {warm_dynamics_s:.1f} s, "
          f"reference kernel {ref_compile_s:.2f} s")
    print(f"perf guard: reference_us before {refs[0]:.3f}, after {refs[-1]:.3f}; all {_spread(refs)}")
    print(f"perf guard: per_step_us (1 car, yard 25 km/h, {GUARD_SIMULATED_S:g} s simulated, {GUARD_RUNS} runs) "
          f"{_spread(steps)}")
    print(f"perf guard: ratio per run {' '.join(f'{r:.3f}' for r in ratios)}")
    print(f"per_step_us={per_step:.3f} reference_us={ref:.3f} ratio={ratio:.4f} max_ratio={max_ratio:.4f} "
          f"loadavg={load[0]:.2f} wall_s={time.perf_counter() - t0:.1f}")
    if ratio > max_ratio:
        print(f"perf guard: FAILED: the 1-car dynamics step costs {ratio:.4f} reference units, more than the "
              f"allowed {max_ratio:.4f} (RAILWEAR_PERF_GUARD_MAX_RATIO overrides it)", file=sys.stderr)
        return 1
    print("perf guard: ok")
    return 0


def _warm() -> float:
    """Compile (or load from the numba cache) the dynamics kernels with a short run; its wall time [s]."""
    from backend.physics.scenario import load_scenario
    from backend.physics.solver.simulation import simulate

    t = time.perf_counter()
    simulate(load_scenario(EXAMPLE), cars=1, speed_kmh=25.0, max_simulated_time_s=0.01)
    return time.perf_counter() - t


def yard_matrix(tracks: list[str], cars_list: tuple[int, ...] = (1, 6), rail_velocity: bool | None = None,
                speeds: tuple[float, ...] = (5.0, 10.0, 15.0, 20.0, 25.0)) -> None:
    """The yard example for 1 and 6 cars at 5–25 km/h on each track model, with where the largest
    Q/P and H occur (long; not a test). ΔP/P̄ is the largest |P − P0| / P0 after the first 0.2 s
    (the settling of the static state); the RTF is the loop's wall over the simulated time.
    ``rail_velocity``: the rails' velocities in the creepages (``solver.rail_velocity_in_creepage``;
    None: the scenario's, by default on the flexible track and off on the lumped)."""
    import numpy as np

    from backend.physics.scenario import load_scenario
    from backend.physics.solver.simulation import simulate

    sc = load_scenario(EXAMPLE)
    if rail_velocity is not None:
        sc.solver.rail_velocity_in_creepage = rail_velocity
    print("rail velocities in the creepages: " + ("the track model's default (flexible: on, lumped: off)"
                                                  if rail_velocity is None else str(rail_velocity)))
    print(f"machine load average: {os.getloadavg()[0]:.2f}; reference kernel {statistics.median(reference_us()):.3f} µs per unit")
    print("cars km/h track     outcome    max Q/P (car axle side @ m)  max H kN (car axle @ m)  max dP/P0  "
          "roll mrad  spread mm  gap mm  dt us  RTF")
    for cars in cars_list:
        for v in speeds:
            for track in tracks:
                name, rates = TRACK_CHOICES[track]
                run_sc = sc if rates is None else sc.model_copy(
                    update={"solver": sc.solver.model_copy(update={"rail_velocity_in_creepage": rates})})
                r = simulate(run_sc, cars=cars, speed_kmh=v, track=name)
                ch, sm = r.channels, r.summary
                t = np.asarray(ch["time"])
                i0 = min(t.size - 1, int(np.searchsorted(t, t[0] + 0.2)))
                p = np.asarray(ch["wheel_vertical_force_P"])
                q = np.asarray(ch["wheel_lateral_force_Q"])
                qp = np.where(p > 1.0, q / np.maximum(p, 1.0), 0.0)
                iw, it = np.unravel_index(int(np.argmax(qp)), qp.shape)
                labels = r.model.wheel_labels
                s_w = np.asarray(ch["wheelset_chainage"])
                fy = np.asarray(ch["wheel_lateral_force_track"])
                h = np.abs(fy[0::2] + fy[1::2])
                ws, ih = np.unravel_index(int(np.argmax(h)), h.shape)
                p0 = np.asarray(r.model.static_wheel_load)[:, None]
                dp = float(np.max(np.abs(p[:, i0:] - p0) / p0))
                car, axle, side = labels[iw]
                hc, ha = r.model.wheelset_labels[ws]
                print(f"{cars:4d} {v:4.0f} {track:9s} {sm['outcome']['status']:10s} "
                      f"{qp.max():5.3f} ({car} {axle} {side:5s} @ {s_w[iw // 2, it]:5.1f})  "
                      f"{h.max() / 1e3:6.1f} ({hc} {ha} @ {s_w[ws, ih]:5.1f})        {dp:5.2f}  "
                      f"{sm['max_rail_roll_mrad']:9.1f}  {sm['max_gauge_spreading_mm']:9.2f}  "
                      f"{sm['min_air_gap_mm']:6.2f}  {sm['time_step_s'] * 1e6:5.3g}  {sm['real_time_factor']:.3f}",
                      flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="skip the 6-car run")
    ap.add_argument("--track", nargs="+", choices=tuple(TRACK_CHOICES), default=["lumped", "flexible"],
                    help="track models to time (default lumped and flexible; flexible-rates-out: the flexible "
                         "track without the rails' rates in the creepages)")
    ap.add_argument("--yard-matrix", action="store_true",
                    help="run the yard example for 1 and 6 cars at 5-25 km/h and print the key results")
    ap.add_argument("--rail-velocity", action="store_true", default=None,
                    help="--yard-matrix: the rails' velocities in the creepages on either track "
                         "(solver.rail_velocity_in_creepage; default: the track model's, on for the flexible track)")
    ap.add_argument("--no-rail-velocity", dest="rail_velocity", action="store_false",
                    help="--yard-matrix: the rails' velocities out of the creepages on either track")
    ap.add_argument("--speeds", type=float, nargs="+", default=[5.0, 10.0, 15.0, 20.0, 25.0],
                    help="--yard-matrix: speeds [km/h]")
    ap.add_argument("--guard", action="store_true",
                    help="CI performance guard: exit 1 when the 1-car step exceeds the allowed multiple of a "
                         "reference kernel (RAILWEAR_PERF_GUARD_MAX_RATIO, default GUARD_MAX_RATIO)")
    args = ap.parse_args()
    if args.guard:
        sys.exit(guard(float(os.environ.get("RAILWEAR_PERF_GUARD_MAX_RATIO") or GUARD_MAX_RATIO)))
    if args.yard_matrix:
        yard_matrix(args.track, (1,) if args.quick else (1, 6), rail_velocity=args.rail_velocity,
                    speeds=tuple(args.speeds))
        return
    print(f"machine load average: {os.getloadavg()[0]:.2f} (2 cores shared; figures are noisy under load)")
    with tempfile.TemporaryDirectory() as cache:
        env = {"NUMBA_CACHE_DIR": cache}
        first = _sub(_FIRST_CALL, str(EXAMPLE), env=env)
        cached = _sub(_FIRST_CALL, str(EXAMPLE), env=env)
    print(f"first call (fresh cache, compiles):   {first['first_call_s']:.2f} s  (import {first['import_s']:.2f} s)")
    print(f"first call (cached kernels, loads):   {cached['first_call_s']:.2f} s  (import {cached['import_s']:.2f} s)")
    jit = _sub(_RHS, str(EXAMPLE), "20000")
    interp = _sub(_RHS, str(EXAMPLE), "20", env={"NUMBA_DISABLE_JIT": "1"})
    print(f"one RHS evaluation (1 car: 7 bodies, 8 wheels, S1002/60E1 tables): compiled {jit['rhs_s'] * 1e6:.2f} µs, "
          f"interpreted {interp['rhs_s'] * 1e3:.2f} ms, ratio compiled/interpreted = "
          f"{jit['rhs_s'] / interp['rhs_s']:.2e} (speed-up {interp['rhs_s'] / jit['rhs_s']:.0f}x)")
    ref = statistics.median(reference_us())
    print(f"reference kernel (perf guard's): {ref:.3f} µs per unit")
    targets = {("lumped", 1): 0.01, ("lumped", 6): 0.06, ("flexible", 1): 0.05, ("flexible", 6): 0.3,
               ("flexible-rates-out", 1): 0.05, ("flexible-rates-out", 6): 0.3}
    for track in args.track:
        for cars in (1,) if args.quick else (1, 6):
            r = real_time_factor(cars, track)
            extra = ""
            if r["modes_per_rail"]:
                per_mode = r["us_per_step_per_car"] * 1e3 / (2 * r["modes_per_rail"])
                extra = f"; {r['modes_per_rail']} modes per rail and car ({per_mode:.1f} ns per step per modal DOF)"
            print(f"yard line 25 km/h, {cars} car(s), {track} track: {r['simulated_s']:.1f} s simulated, "
                  f"dt {r['time_step_s']:.2e} s, loop {r['loop_wall_s']:.2f} s -> real-time factor "
                  f"{r['rtf_loop']:.4f} (target <= {targets[(track, cars)]}); incl. setup {r['rtf_total']:.4f}; "
                  f"{r['us_per_step_per_car']:.2f} µs per step per car = "
                  f"{r['us_per_step_per_car'] / ref:.2f} reference units{extra}; outcome {r['outcome']}")


if __name__ == "__main__":
    main()
