"""Zhai's explicit integration method and its stability bound for a linearised model.

Zhai W.M. (1996) "Two simple fast integration methods for large-scale dynamic problems
in engineering", Int. J. Numer. Meth. Eng. 39:4199–4214:

X_{n+1} = X_n + Ẋ_n Δt + (½ + ψ) Ẍ_n Δt² − ψ Ẍ_{n−1} Δt²
Ẋ_{n+1} = Ẋ_n + (1 + φ) Ẍ_n Δt − φ Ẍ_{n−1} Δt,   ψ = φ = ½ (0 on the first step).

For an undamped mode the method is stable for ω Δt < 2 (Zhai 1996). For the coupled model the
bound follows from the spectral radius of the one-step map of the linearised system
``ẍ = J_q x + J_v ẋ`` (stiffness and damping, creep damping f/v included).
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def zhai_step(q, qd, a, a_prev, dt, first):
    """One Zhai step in place (ψ = φ = ½, or 0 when ``first``)."""
    p = 0.0 if first else 0.5
    for i in range(q.shape[0]):
        q[i] = q[i] + qd[i] * dt + (0.5 + p) * a[i] * dt * dt - p * a_prev[i] * dt * dt
        qd[i] = qd[i] + (1.0 + p) * a[i] * dt - p * a_prev[i] * dt


def zhai_step_matrix(jq: np.ndarray, jv: np.ndarray, dt: float) -> np.ndarray:
    """One-step map of (q_n, v_n, a_{n−1}) for the linear system a = J_q q + J_v v (ψ = φ = ½: the
    position takes (½ + ψ) Ẍ_n Δt² = Ẍ_n Δt², the velocity (1 + φ) Ẍ_n Δt = 1.5 Ẍ_n Δt)."""
    n = jq.shape[0]
    eye = np.eye(n)
    m = np.zeros((3 * n, 3 * n))
    m[:n, :n] = eye + dt * dt * jq
    m[:n, n:2 * n] = dt * eye + dt * dt * jv
    m[:n, 2 * n:] = -0.5 * dt * dt * eye
    m[n:2 * n, :n] = 1.5 * dt * jq
    m[n:2 * n, n:2 * n] = eye + 1.5 * dt * jv
    m[n:2 * n, 2 * n:] = -0.5 * dt * eye
    m[2 * n:, :n] = jq
    m[2 * n:, n:2 * n] = jv
    return m


def stability_bound(jq: np.ndarray, jv: np.ndarray, dt_min: float = 1e-7, dt_max: float = 1e-2,
                    filter_matrix: np.ndarray | None = None, kappa: float = 2.0) -> dict:
    """Largest stable Zhai step for the linearised model.

    ``filter_matrix`` (M⁻¹C of the creep damping, same DOFs as ``jq``): the step integrates the
    filtered accelerations (I + κΔt M⁻¹C)⁻¹ (J_q q + J_v v) of the implicit creep treatment.

    A step is stable when the spectral radius of the one-step map does not exceed the
    physical growth ``exp(max Re λ · Δt)`` of the continuous system (λ the eigenvalues of
    [[0, I], [J_q, J_v]]) by more than 1e-7. Also returns the stiffest undamped frequency
    ω_max = √(max eig(−J_q)) and the undamped estimate 2/ω_max.
    """
    n = jq.shape[0]
    a = np.zeros((2 * n, 2 * n))
    a[:n, n:] = np.eye(n)
    a[n:, :n] = jq
    a[n:, n:] = jv
    lam = np.linalg.eigvals(a)
    growth = max(0.0, float(np.max(lam.real)))
    w2 = np.linalg.eigvals(-jq).real
    omega_max = float(np.sqrt(max(w2.max(), 0.0)))

    def stable(dt: float) -> bool:
        if filter_matrix is None:
            fq, fv = jq, jv
        else:
            f = np.linalg.inv(np.eye(n) + kappa * dt * filter_matrix)
            fq, fv = f @ jq, f @ jv
        rho = float(np.max(np.abs(np.linalg.eigvals(zhai_step_matrix(fq, fv, dt)))))
        return rho <= np.exp(growth * dt) + 1e-7

    lo, hi = dt_min, dt_max
    if not stable(lo):
        return {"time_step_bound_s": lo, "omega_max_rad_s": omega_max, "undamped_bound_s": 2.0 / omega_max}
    if stable(hi):
        lo = hi
    else:
        for _ in range(40):
            mid = np.sqrt(lo * hi)
            if stable(mid):
                lo = mid
            else:
                hi = mid
            if hi / lo < 1.01:
                break
    return {
        "time_step_bound_s": float(lo),
        "omega_max_rad_s": omega_max,
        "undamped_bound_s": 2.0 / omega_max if omega_max > 0 else float("inf"),
        "max_growth_rate_1_s": growth,
    }
