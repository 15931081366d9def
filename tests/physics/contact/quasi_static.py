"""Quasi-static normal force of one wheel under a fixed vertical load, on the solver's contact tables
or on the online search (helpers of the contact-table tests).

Each contact point k at vertical approach a has the normal penetration (a − g_k) cos δ_k and the
Hertz force N_k = ((a − g_k) cos δ_k / C_k)^{3/2} (Johnson 1985, "Contact Mechanics", §4.2; C_k the
exact Hertz coefficient of the point's curvatures); the wheel's vertical load is Σ N_k cos δ_k and
the approach that carries a given load is found by bisection (the load rises with the approach).
Points of the wheel whose Hertz patches overlap share their force as the solver's kernel does
(``kernel.contact.share_overlaps``; :func:`shared_forces` is an independent numpy form of that rule,
checked against the kernel in tests/physics/solver/test_overlapping_patches.py); ``share=False``
sums each point's own Hertz force.
"""

from __future__ import annotations

import numpy as np

from backend.physics.contact import geometry as G
from backend.physics.solver import kernel
from backend.physics.solver import layout as L
from backend.physics.solver.profile_contact import augment_table

#: steel (the solver's defaults in profile_contact): Young's modulus [Pa], Poisson's ratio
YOUNG = 2.1e11
POISSON = 0.28


def table_points(setup, itab: int, y: float, yaw: float) -> np.ndarray:
    """(K, NTF) kernel table interpolation at (y, ψ); invalid slots have T_VALID 0."""
    kk = int(setup.table_header[itab, L.TH_K])
    out = np.zeros(kk * L.NTF)
    kernel._table_at(setup.table_header, setup.table_data, itab, y, yaw, out)
    return out.reshape(kk, L.NTF)


def table_sweep(setup, itab: int, ys: np.ndarray, yaw: float) -> np.ndarray:
    """(n, K, NTF) kernel table points along ys at yaw ψ."""
    return np.stack([table_points(setup, itab, float(y), yaw) for y in ys])


def online_sweep(track, side: str, ys: np.ndarray, yaw: float, max_points: int = 3, window: float = 2e-3,
                 prominence: float = 1e-7) -> np.ndarray:
    """(n, max_points, NTF) online-search points along ys at yaw ψ, augmented like the solver's tables."""
    raw = np.zeros((ys.size, max_points, G.NFIELD))
    for i, y in enumerate(ys):
        d = track.search(side, y=float(y), yaw=yaw, max_points=max_points, window=window, prominence=prominence)
        for j, name in enumerate(G.FIELD_NAMES):
            raw[i, :d["valid"].size, j] = d[name]
    return augment_table(None, YOUNG, POISSON, raw)


def shared_forces(n: np.ndarray, a: np.ndarray, b: np.ndarray, lat_rail: np.ndarray, lead: np.ndarray,
                  angle: np.ndarray) -> np.ndarray:
    """(rows, K) forces N_i² / (N_i + Σ_j o_ij N_j) of points with Hertz forces ``n`` and semi-axes
    ``a`` (longitudinal), ``b`` (along the profile), o_ij = max(0, 1 − r_ij) with r_ij² =
    (Δlead / (a_i + a_j))² + (Δlat_rail / mean(cos angle) / (b_i + b_j))²."""
    ra = a[:, :, None] + a[:, None, :]
    rb = b[:, :, None] + b[:, None, :]
    cos = np.cos(angle)
    c = np.maximum(0.5 * (cos[:, :, None] + cos[:, None, :]), 0.1)
    ds = np.abs(lat_rail[:, :, None] - lat_rail[:, None, :]) / c
    dx = np.abs(lead[:, :, None] - lead[:, None, :])
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.sqrt((dx / ra) ** 2 + (ds / rb) ** 2)
    o = np.where((ra > 0.0) & (rb > 0.0) & (r < 1.0), 1.0 - r, 0.0)
    k = n.shape[1]
    o[:, np.arange(k), np.arange(k)] = 1.0
    den = np.einsum("rij,rj->ri", o, n)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0.0, n * n / den, 0.0)


def _forces(pts: np.ndarray, approach: np.ndarray, share: bool = True) -> tuple[np.ndarray, np.ndarray]:
    valid = pts[..., L.T_VALID] > 0.5
    pen = np.where(valid, (approach[:, None] - pts[..., L.T_GAP]) * pts[..., L.T_COS_ANGLE], 0.0)
    hc = np.where(valid, pts[..., L.T_HERTZ_C], 1.0)
    n = np.where(pen > 0.0, np.maximum(pen, 0.0) / hc, 0.0) ** 1.5
    if share and n.shape[1] > 1:
        cbrt = np.cbrt(n)
        n = shared_forces(n, pts[..., L.T_SEMI_A] * cbrt, pts[..., L.T_SEMI_B] * cbrt, pts[..., L.T_LAT_RAIL],
                          pts[..., L.T_LEAD], pts[..., L.T_ANGLE])
    return n.sum(axis=1), (n * pts[..., L.T_COS_ANGLE]).sum(axis=1)


def equilibrium(pts: np.ndarray, load: float, share: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Approach [m] and total normal force Σ N_k [N] at which each row of ``pts`` (n, K, NTF)
    carries the vertical ``load`` [N] (bisection to 1e-12 m); ``share``: overlapping patches share
    their force (the solver's default)."""
    valid = pts[..., L.T_VALID] > 0.5
    if not np.all(valid.any(axis=1)):
        raise ValueError("a row without any contact point")
    lo = np.where(valid, pts[..., L.T_GAP], np.inf).min(axis=1)
    hi = lo + 5e-3
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        low = _forces(pts, mid, share)[1] < load
        lo = np.where(low, mid, lo)
        hi = np.where(low, hi, mid)
    a = 0.5 * (lo + hi)
    return a, _forces(pts, a, share)[0]


def largest_step(values: np.ndarray, dy: float, span: float = 1e-4) -> np.ndarray:
    """|values[i + m] − values[i]| for m = span / dy samples (the change over ``span`` of y)."""
    m = int(round(span / dy))
    return np.abs(values[m:] - values[:-m])
