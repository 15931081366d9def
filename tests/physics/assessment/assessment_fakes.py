"""Fake sweep evaluators (module level, so worker processes can unpickle them)."""

import os

import numpy as np

from backend.physics.assessment import RunChannels, assess_run

FS = 500.0
P0 = 120e3

# Over-limit duration [s] of the worst wheel per (state, speed km/h): Zhou2023 §4 patterns.
DURATION = {
    "new-new": {5: 0.0, 10: 0.004, 15: 0.008, 20: 0.012, 25: 0.024},
    "new-worn": {5: 0.0, 10: 0.006, 15: 0.012, 20: 0.02, 25: 0.03},
    "worn-worn": {5: 0.0, 10: 0.0, 15: 0.0, 20: 0.0, 25: 0.0},
}


def fake_evaluator(case, profile):
    """Channels with a trapezoidal flange pulse on car 3 axle 1 whose time above Q/P 0.8 is DURATION[state][speed].

    Seed k adds k·1 ms (a rougher irregularity sample). Peak Q/P 1.0 (0.7 in worn-worn: no exceedance).
    """
    d = DURATION[case.state][round(case.speed * 3.6)]
    if d > 0:
        d += 0.001 * case.seed
    return _pulse_run(case, profile, d)


def curve_duration(speed_kmh, seed=0, seed_step=0.0):
    """Constructed margin curve: the time above Q/P 0.8 [s] rises 4 ms per km/h through the
    15 ms limit between 17 and 18 km/h (13 ms at 17, 17 ms at 18); ``seed_step`` [s] per seed."""
    return max(0.0, 0.004 * (speed_kmh - 17.5) + 0.015 + seed_step * seed)


def curve_evaluator(case, profile):
    """:func:`curve_duration` without a seed effect: every seed set gives the same safe speed."""
    return _pulse_run(case, profile, curve_duration(case.speed * 3.6))


def drift_evaluator(case, profile):
    """:func:`curve_duration` with 12 ms more per seed index: a later seed set is always rougher
    (seed 0 holds 15 km/h, seed 1 only 10 km/h), so two disjoint seed sets never agree."""
    return _pulse_run(case, profile, curve_duration(case.speed * 3.6, case.seed, 0.012))


#: Extra time above Q/P 0.8 [s] per friction state of :func:`friction_evaluator`.
FRICTION_EXTRA = {None: 0.0, "dry": 0.0, "wet": 0.012, "lubricated": -0.004}


def friction_evaluator(case, profile):
    """:func:`curve_duration` plus :data:`FRICTION_EXTRA` of the case's friction state: a wet seed
    holds only 10 km/h, a dry one 15 km/h."""
    return _pulse_run(case, profile, curve_duration(case.speed * 3.6) + FRICTION_EXTRA[case.friction])


def _pulse_run(case, profile, d):
    n = int(FS * 1.5) + 1
    t = np.arange(n) / FS
    wheelsets = ((3, 1), (3, 2))
    y = np.zeros((2, 2, n))
    p = np.full((2, 2, n), P0 / 2)
    if d > 0:
        ramp = 0.01
        top = d - 2 * 0.2 * ramp  # time above 0.8 on a 0→1 trapezoid with ramps `ramp`
        up = np.clip((t - 0.7) / ramp, 0, 1)
        down = np.clip((0.7 + 2 * ramp + top - t) / ramp, 0, 1)
        y[0, 0] = P0 / 2 * np.minimum(up, down)
    elif case.state == "worn-worn":
        y[0, 0] = 0.7 * P0 / 2 * np.exp(-(((t - 1.0) / 0.05) ** 2))
    ch = RunChannels(
        time=t,
        wheelsets=wheelsets,
        wheelset_chainage=np.vstack([case.speed * t + 2.0, case.speed * t]),
        wheel_lateral_force=y,
        wheel_vertical_force=p,
        static_axle_load=P0,
        speed=case.speed,
    )
    return assess_run(ch, profile.with_overrides({"filter_cutoff": 1e6}))


def pid_evaluator(case, profile):
    """Records the worker's process id in the assessment metadata (via the speed field's run)."""
    res = fake_evaluator(case, profile)
    object.__setattr__(res, "grades", {**res.grades, "pid": str(os.getpid())})
    return res


def failing_evaluator(case, profile):
    if round(case.speed * 3.6) == 15:
        raise RuntimeError("solver diverged")
    return fake_evaluator(case, profile)


def sensitive_evaluator(case, profile):
    """:func:`curve_duration` plus constructed parameter effects read from the case's scenario mapping:
    +0.2 s per unit of tread friction above 0.3 (+20 ms at +0.1) and +16 ms per unit of irregularity
    scale above 1 (+4 ms at x1.25); the other parameters have no effect."""
    doc = case.scenario if isinstance(case.scenario, dict) else {}
    tread = (doc.get("friction") or {}).get("tread", 0.3)
    scale = (doc.get("irregularity") or {}).get("scale", 1.0)
    d = curve_duration(case.speed * 3.6) + 0.2 * (tread - 0.3) + 0.016 * (scale - 1.0)
    return _pulse_run(case, profile, max(0.0, d))
