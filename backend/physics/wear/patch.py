"""Wear over one contact patch, in lateral strips, and its deposit onto a profile.

Two ways of distributing the frictional work over the Hertz ellipse (semi-axes a along the
rolling direction x, b lateral y) — the default ``slip_field`` distribution, FASTSIM strip by
strip over the Hertz or Kik–Piotrowski patch, is ``slipfield``:

``energy`` (Ding2022 eq. 5)
    The patch's frictional power per unit rolling speed, the wear number
    Tγ = |F_x ξ_x + F_y ξ_y + M_z φ| [N], is spread in proportion to the Hertz pressure:
    Ė_d / V = (Tγ / A) · p / p̄ inside the ellipse, 0 outside. ``p̄`` is the discrete mean
    over the element grid, so Σ (Ė_d / V) dA = Tγ exactly. The local sliding speed, needed
    only by Archard, is the rigid slip V·|(ξ_x − φ y, ξ_y + φ x)| (no adhesion zone: an
    upper bound; use ``fastsim`` for the slip field).
``fastsim``
    The traction and slip fields of the contact helper's ``fastsim`` (Kalker 1982) are used
    element by element: Ė_d / V = |τ · s| / V, sliding speed |s|.

The element mass rate of the wear law (``laws``) is integrated along x for each strip:
``strip_depth = Σ_x mass_rate dx / ρ`` [m] is the depth removed from the surface material
that crosses the patch once (one wheel revolution for the wheel, one wheel passage for the
rail). The strips lie along the common tangent of the profiles, so the patch lateral
coordinate maps onto the profile *arc length*: strip j is deposited at
``s_contact + orientation · y_j``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from .laws import law_kernel


@njit(cache=True)
def energy_patch_elements(semi_axis_a, semi_axis_b, wear_number, creepage_longitudinal, creepage_lateral, spin,
                          rolling_speed, nx, ny):
    """Element grid of Ding2022's energy flow density over a Hertz ellipse.

    Parameters
    ----------
    semi_axis_a, semi_axis_b : float
        Contact ellipse semi-axes along the rolling direction and laterally [m].
    wear_number : float
        Tγ of the patch [N] (frictional power / rolling speed).
    creepage_longitudinal, creepage_lateral : float
        ξ_x, ξ_y [–].
    spin : float
        φ [1/m].
    rolling_speed : float
        V [m/s].
    nx, ny : int
        Elements per strip along x, strips across y.

    Returns
    -------
    y_strip : (ny,) strip centres [m]; dy : strip width [m];
    dx : (ny,) element length of each strip [m];
    pressure_shape, wear_density, sliding_speed : (ny*nx,) arrays — p/p0 [–],
    Ė_d/V [N/m²], rigid sliding speed [m/s], row-major by strip.

    Notes
    -----
    Ding2022 eq. (5): Ė_d = (F_x V_x + F_y V_y + M_z ω_z)/A · p/p̄ inside the patch.
    Hertz: p = p0 √(1 − x²/a² − y²/b²).
    """
    y_strip = np.zeros(ny)
    dx = np.zeros(ny)
    n = nx * ny
    shape = np.zeros(n)
    dens = np.zeros(n)
    slide = np.zeros(n)
    if semi_axis_a <= 0.0 or semi_axis_b <= 0.0:
        return y_strip, 0.0, dx, shape, dens, slide
    dy = 2.0 * semi_axis_b / ny
    total = 0.0
    for j in range(ny):
        y = -semi_axis_b + (j + 0.5) * dy
        y_strip[j] = y
        half = semi_axis_a * math.sqrt(max(0.0, 1.0 - (y / semi_axis_b) ** 2))
        dx[j] = 2.0 * half / nx
        for i in range(nx):
            x = -half + (i + 0.5) * dx[j]
            r = 1.0 - (x / semi_axis_a) ** 2 - (y / semi_axis_b) ** 2
            s = math.sqrt(r) if r > 0.0 else 0.0
            k = j * nx + i
            shape[k] = s
            total += s * dx[j] * dy
            vx = creepage_longitudinal - spin * y
            vy = creepage_lateral + spin * x
            slide[k] = abs(rolling_speed) * math.sqrt(vx * vx + vy * vy)
    if total > 0.0 and wear_number > 0.0:
        for j in range(ny):
            for i in range(nx):
                k = j * nx + i
                dens[k] = wear_number * shape[k] / total
    return y_strip, dy, dx, shape, dens, slide


@njit(cache=True)
def strip_depths(kernel_id, params, pressure, wear_density, sliding_speed, dx, dy, nx, ny, density):
    """Depth per passage of each strip [m] and the patch mass rate per metre rolled [kg/m] of the law
    kernel ``kernel_id`` (``laws.LAW_KERNELS``).

    ``pressure``, ``wear_density``, ``sliding_speed`` are row-major (strip, element)."""
    area = np.empty(nx * ny)
    for j in range(ny):
        for i in range(nx):
            area[j * nx + i] = dx[j] * dy
    rate = law_kernel(kernel_id, pressure, wear_density, sliding_speed, area, params)
    depth = np.zeros(ny)
    mass = 0.0
    for j in range(ny):
        acc = 0.0
        for i in range(nx):
            acc += rate[j * nx + i] * dx[j]
        depth[j] = acc / density
        mass += acc * dy
    return depth, mass


@njit(cache=True)
def bracket(nodes_s, position):
    """(lo, hi, t): the node interval holding ``position`` (clamped to the ends) and the
    fraction along it (binary search on the increasing ``nodes_s``)."""
    lo = 0
    hi = nodes_s.shape[0] - 1
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if nodes_s[mid] <= position:
            lo = mid
        else:
            hi = mid
    span = nodes_s[hi] - nodes_s[lo]
    t = (position - nodes_s[lo]) / span if span > 0.0 else 0.0
    return lo, hi, min(max(t, 0.0), 1.0)


@njit(cache=True)
def deposit(amount, nodes_s, position, quantity):
    """Add ``quantity`` [m² — depth × width] at arc length ``position`` to the node amounts.

    Linear sharing between the two neighbouring nodes conserves Σ amount. Returns the part
    that fell outside the profile (not deposited)."""
    n = nodes_s.shape[0]
    if not (position == position):  # NaN guard
        return quantity
    if position < nodes_s[0] or position > nodes_s[n - 1]:
        return quantity
    lo, hi, t = bracket(nodes_s, position)
    amount[lo] += quantity * (1.0 - t)
    amount[hi] += quantity * t
    return 0.0


def node_widths(nodes_s: np.ndarray) -> np.ndarray:
    """Control-volume width of each node of a (non-uniform) arc-length grid [m]."""
    s = np.asarray(nodes_s, dtype=float)
    w = np.empty_like(s)
    w[1:-1] = 0.5 * (s[2:] - s[:-2])
    w[0] = 0.5 * (s[1] - s[0])
    w[-1] = 0.5 * (s[-1] - s[-2])
    return w


def wear_number(force_longitudinal, force_lateral, creepage_longitudinal, creepage_lateral, spin=0.0, spin_moment=0.0):
    """Wear number Tγ = |F_x ξ_x + F_y ξ_y + M_z φ| [N] (Ding2022 eq. 5 numerator / V).

    Parameters
    ----------
    force_longitudinal, force_lateral : array_like
        Creep forces [N].
    creepage_longitudinal, creepage_lateral : array_like
        ξ_x, ξ_y [–].
    spin : array_like
        φ [1/m].
    spin_moment : array_like
        M_z [N·m].

    Notes
    -----
    The creep forces oppose the creepages, so the sum is negative for the forces on the
    wheel; its magnitude is the frictional power per unit rolling speed whichever body the
    forces are reported on.
    """
    return np.abs(
        np.asarray(force_longitudinal) * np.asarray(creepage_longitudinal)
        + np.asarray(force_lateral) * np.asarray(creepage_lateral)
        + np.asarray(spin_moment) * np.asarray(spin)
    )


# ----------------------------------------------------------------------- FASTSIM adapter

_NAMES = {
    "x": ("x", "x_grid", "grid_x", "x_centres", "xc"),
    "y": ("y", "y_grid", "grid_y", "y_centres", "yc"),
    "pressure": ("normal_pressure", "pressure", "pn", "p"),
    "traction_x": ("traction_x", "traction_longitudinal", "px", "tau_x", "shear_x"),
    "traction_y": ("traction_y", "traction_lateral", "py", "tau_y", "shear_y"),
    "slip_x": ("slip_x", "slip_longitudinal", "sx", "slip_velocity_x"),
    "slip_y": ("slip_y", "slip_lateral", "sy", "slip_velocity_y"),
}


class FastsimContractError(ValueError):
    """The object returned by ``fastsim`` lacks a field the wear model needs."""


def _field(result, key):
    for name in _NAMES[key]:
        value = getattr(result, name, None)
        if value is None and isinstance(result, dict):
            value = result.get(name)
        if value is not None:
            return np.asarray(value, dtype=float)
    raise FastsimContractError(
        f"fastsim result {type(result).__name__} has no {key!r} field (tried {', '.join(_NAMES[key])})"
    )


def fastsim_patch_elements(result, rolling_speed: float, slip_is_relative: bool | None = None):
    """Strip-ordered element arrays from a FASTSIM result (contact helper's contract).

    Parameters
    ----------
    result : object
        Returned by ``backend.physics.contact.fastsim(...)``: grids of x, y [m] (1-D centres
        or 2-D meshes), pressure [Pa], traction_x/y [Pa], slip_x/y (slip velocity [m/s], or
        relative slip [–] when ``slip_is_relative`` or the attribute ``slip_is_relative``).
    rolling_speed : float
        V [m/s].

    Returns
    -------
    y_strip, dy, dx, pressure, wear_density, sliding_speed — as ``energy_patch_elements``
    (pressure in Pa here).
    """
    x = _field(result, "x")
    y = _field(result, "y")
    p = _field(result, "pressure")
    tx, ty = _field(result, "traction_x"), _field(result, "traction_y")
    sx, sy = _field(result, "slip_x"), _field(result, "slip_y")
    if slip_is_relative is None:
        slip_is_relative = bool(getattr(result, "slip_is_relative", type(result).__name__ == "FastsimResult"))
    if slip_is_relative:
        sx, sy = sx * abs(rolling_speed), sy * abs(rolling_speed)
    if p.ndim != 2:
        raise FastsimContractError(f"fastsim fields must be 2-D (strip, element) grids, got shape {p.shape}")
    if x.ndim == 1 and y.ndim == 1:
        if p.shape == (x.size, y.size) and x.size != y.size:
            p, tx, ty, sx, sy = (a.T for a in (p, tx, ty, sx, sy))
        xg = np.broadcast_to(x[None, :], p.shape)
        y_strip = y.copy()
    elif x.ndim == 2 and y.ndim == 1:  # the contact package's FastsimResult: x (ny, nx), y (ny,)
        xg = x
        y_strip = y.copy()
    elif x.ndim == 2 and y.ndim == 2:
        if not np.allclose(y[:, :1], y):  # rows must be strips of constant y
            x, y, p, tx, ty, sx, sy = (a.T for a in (x, y, p, tx, ty, sx, sy))
        xg = x
        y_strip = y[:, 0].copy()
    else:
        raise FastsimContractError("fastsim grids must be 1-D centres with 2-D fields, or 2-D meshes")
    ny, nx = p.shape
    dy = float(np.mean(np.abs(np.diff(y_strip)))) if ny > 1 else 0.0
    area = getattr(result, "element_area", None)
    if area is not None and dy > 0 and np.asarray(area).shape == (ny,):
        dxs = np.asarray(area, dtype=float) / dy
    else:
        dxs = np.array([np.mean(np.abs(np.diff(xg[j]))) if nx > 1 else 0.0 for j in range(ny)])
    v = max(abs(rolling_speed), 1e-12)
    dens = np.abs(tx * sx + ty * sy) / v
    slide = np.hypot(sx, sy)
    return y_strip, abs(dy), np.abs(dxs), np.ascontiguousarray(p).ravel(), np.ascontiguousarray(dens).ravel(), \
        np.ascontiguousarray(slide).ravel()
