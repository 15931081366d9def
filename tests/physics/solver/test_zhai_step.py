"""The one-step map of Zhai's method (backend/physics/solver/zhai.py), on which every stability bound
of the engine rests, against the update the time loop takes (kernel.integrator.run_loop).

Zhai W.M. (1996), "Two simple fast integration methods for large-scale dynamic problems in
engineering", Int. J. Numer. Meth. Eng. 39:4199–4214, eq. (1) with ψ = φ = ½:
X_{n+1} = X_n + Ẋ_n Δt + Ẍ_n Δt² − ½ Ẍ_{n−1} Δt², Ẋ_{n+1} = Ẋ_n + 1.5 Ẍ_n Δt − ½ Ẍ_{n−1} Δt.
"""

from __future__ import annotations

import numpy as np
import pytest

from backend.physics.solver.zhai import stability_bound, zhai_step_matrix


def _loop_step(jq, jv, q, v, a_prev, dt):
    """One step of the linear system a = J_q q + J_v v as kernel.integrator.run_loop takes it."""
    a = jq @ q + jv @ v
    return q + v * dt + a * dt * dt - 0.5 * a_prev * dt * dt, v + 1.5 * a * dt - 0.5 * a_prev * dt, a


def test_the_step_matrix_is_the_time_loops_update():
    """The map of (q_n, v_n, a_{n−1}) equals the loop's update to round-off (1e-12 relative), on a
    random damped 4-DOF system over 50 steps."""
    rng = np.random.default_rng(3)
    n = 4
    k = rng.normal(size=(n, n))
    jq = -(k @ k.T + n * np.eye(n)) * 1e6
    jv = -np.diag(rng.uniform(1.0, 50.0, n))
    dt = 1e-3
    m = zhai_step_matrix(jq, jv, dt)
    x = np.concatenate([rng.normal(size=n), rng.normal(size=n), rng.normal(size=n)])
    q, v, a_prev = x[:n].copy(), x[n:2 * n].copy(), x[2 * n:].copy()
    for _ in range(50):
        x = m @ x
        q, v, a_prev = _loop_step(jq, jv, q, v, a_prev, dt)
        ref = np.concatenate([q, v, a_prev])
        assert np.abs(x - ref).max() <= 1e-12 * np.abs(ref).max()


def test_the_undamped_bound_is_two_over_omega():
    """Zhai (1996): for ψ = φ = ½ an undamped mode is stable for ω Δt < 2. The bisection of
    ``stability_bound`` (1 % resolution) finds 2/ω within 1.5 %."""
    omega = 5000.0
    out = stability_bound(np.array([[-omega * omega]]), np.zeros((1, 1)))
    assert out["time_step_bound_s"] == pytest.approx(2.0 / omega, rel=0.015)
    assert out["undamped_bound_s"] == pytest.approx(2.0 / omega, rel=1e-12)
