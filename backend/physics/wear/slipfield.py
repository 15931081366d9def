"""Slip-field wear deposit: the wear of each contact from its frictional-power field.

Each recorded contact's patch is cut into lateral strips and every strip is run through
Kalker's strip theory (FASTSIM: J.J. Kalker, "A fast algorithm for the simplified theory of
rolling contact", Vehicle System Dynamics 11 (1982) 1–13): from the leading edge the elastic
traction grows with the rigid slip w = (ξ − φ y, η + φ x) over the flexibilities
L1 = 8a/(3 C11 G), L2 = 8a/(3 C22 G), L3 = π a √(a/b)/(4 C23 G); where it exceeds the bound
μ p it is cut to it and the element slips with s = L (p − p*)/Δx. Every element's frictional
power per unit rolling speed |p · s| [N/m²] (its local Tγ/A) and sliding speed V |s| go into
the wear law's element kernel (``laws``), so the wear follows the slip and not the pressure:
elements in adhesion wear nothing, and at the flange root the spin's rigid slip −φ y moves
the frictional work toward the lateral edge of the patch where ξ − φ y is largest.

Strips. On the Hertz ellipse (semi-axes a, b): strip j at y_j has half-length
a_j = a √(1 − y_j²/b²) and the Hertz pressure p0 √(1 − y_j²/b²) √(1 − x²/a_j²) along it. On a
Kik–Piotrowski patch (``kik_piotrowski``: Kik & Piotrowski 1996; Piotrowski & Kik, VSD 46
(2008) 27–48) strip k of interpenetration h_k has half-length a √(h_k/(ε δ)), the load
share of the band and the elliptic pressure along x; the flexibilities keep the point's
Hertz a, b (the equivalent ellipse of the patch). The strip's lateral coordinate is along
the common tangent, so it maps onto each profile's arc length (``kik_piotrowski.band_fill``,
``patch.deposit``). A band whose strips outnumber the buffers (b below ≈ 0.1 mm) takes the Hertz
strips.

Power. Each slipping element dissipates its slip against the mean traction of its step; with
the stored elastic energy released at the trailing edge the elements add up to the creep power
|F_x ξ + F_y η| of pure creepage (within 2 % on a 25-element strip, 0.2 % on 100). With spin the
sum differs from |M_z φ|: Kalker's spin flexibility L3 is fitted to the spin's force, not to its
power (about +25 % on Kalker's reference patch).

Amount. The field's shape is FASTSIM's; its magnitude is the recorded contact's own wear
number Tγ = |F_x ξ + F_y η + M_z φ| (the creep forces of the dynamics' creep law): the element
powers are scaled by Tγ / Σ|p · s| dA and the sliding speeds by the same factor, so the
frictional work of a contact is the one the dynamics dissipated, whatever the deposit (and a
law of the total Tγ, Pearce–Sherratt, wears the same amount as with the pressure deposit).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from backend.physics.contact.fastsim import traction_step
from backend.physics.contact.kalker import KALKER_TABLE_A_GT_B, KALKER_TABLE_A_LT_B, kalker_coefficients_tuple

from .kik_piotrowski import MAX_HALF_WIDTH, _deposit_at, band_fill
from .laws import law_patch_rate
from .patch import deposit, strip_depths

#: wheel and rail steel, the dynamics' contact model's values (``solver.profile_contact``:
#: E = 210 GPa, ν = 0.28); G = E / (2 (1 + ν))
POISSON_RATIO = 0.28
SHEAR_MODULUS = 2.1e11 / (2.0 * (1.0 + POISSON_RATIO))
#: friction coefficient where a recording carries none: the scenario's default (``FrictionSpec``)
DEFAULT_FRICTION = 0.3


@njit(cache=True)
def flexibilities(a, b, poisson_ratio, shear_modulus):
    """Kalker's (1982) FASTSIM flexibilities (L1, L2, L3) [m/Pa] of an ellipse a × b [m]."""
    c11, c22, c23, _c33 = kalker_coefficients_tuple(a / b, poisson_ratio, KALKER_TABLE_A_LT_B, KALKER_TABLE_A_GT_B)
    l1 = 8.0 * a / (3.0 * c11 * shear_modulus)
    l2 = 8.0 * a / (3.0 * c22 * shear_modulus)
    l3 = math.pi * a * math.sqrt(a / b) / (4.0 * c23 * shear_modulus)
    return l1, l2, l3


@njit(cache=True)
def strip_field(y, half_length, peak_pressure, count, du, cx, cy, spin, friction, l1, l2, l3, nx,
                pressure, power, slip, dx, strip_power):
    """FASTSIM over ``count`` lateral strips of width ``du`` [m].

    Strip k: lateral coordinate ``y[k]`` [m], half-length ``half_length[k]`` [m], pressure
    ``peak_pressure[k]`` √(1 − x²/a_k²) [Pa]; ``nx`` elements from the leading edge x = +a_k.
    Fills, row-major (strip, element), ``pressure`` [Pa], ``power`` |p · s| [N/m²] (frictional
    power per unit area and unit rolling speed) and ``slip`` |s| [–] (relative slip, 0 in
    adhesion), ``dx[k]`` the element length [m] and ``strip_power[k]`` Σ_i power dx [N/m].
    Returns (F_x, F_y, M_z, Σ power dA) [N, N, N·m, N], the forces of the traction on the body
    whose creepages are (ξ, η, φ)."""
    fx = 0.0
    fy = 0.0
    mz = 0.0
    total = 0.0
    for k in range(count):
        ak = half_length[k]
        yk = y[k]
        step_x = 2.0 * ak / nx
        dx[k] = step_x
        da = step_x * du
        qx = 0.0
        qy = 0.0
        along = 0.0
        for i in range(nx):
            e = k * nx + i
            x = ak - (i + 0.5) * step_x
            step = 0.5 * step_x if i == 0 else step_x
            r = 1.0 - (x / ak) ** 2 if ak > 0.0 else 0.0
            pz = peak_pressure[k] * math.sqrt(r) if r > 0.0 else 0.0
            pressure[e] = pz
            nqx, nqy, tx, ty, slipping = traction_step(qx, qy, cx, cy, spin, yk, x + 0.5 * step, step,
                                                       friction * pz, l1, l2, l3)
            sx = 0.0
            sy = 0.0
            w = 0.0
            if slipping:
                sx = l1 * (nqx - tx) / step
                sy = l2 * (nqy - ty) / step
                # dissipation over the step: the slip against the step's mean traction; the rigid
                # slip's work less the change of stored elastic energy, so the steps add up to the
                # creep power (with the release at the trailing edge below)
                w = max(0.0, -(0.5 * (nqx + qx) * sx + 0.5 * (nqy + qy) * sy) * step / step_x)
            qx = nqx
            qy = nqy
            power[e] = w
            slip[e] = math.sqrt(sx * sx + sy * sy)
            along += w * step_x
            fx += qx * da
            fy += qy * da
            mz += (x * qy - yk * qx) * da
        if nx > 0 and step_x > 0.0:
            # the traction still held at the last element centre leaves the patch through slip
            # between it and the trailing edge, where the bound falls to zero: its stored elastic
            # energy ½ (L1 qx² + L2 qy²) per unit width is dissipated there (without it the
            # frictional power misses the trailing edge's share, all of it at small creepage
            # on a coarse strip)
            e = k * nx + nx - 1
            # its slip L q / Δx against the mean traction q / 2 (so μ p s stays the power, Archard)
            release = 0.5 * (l1 * qx * qx + l2 * qy * qy) / step_x
            power[e] += release
            slip[e] += 0.5 * math.sqrt((l1 * qx) ** 2 + (l2 * qy) ** 2) / step_x
            along += release * step_x
        strip_power[k] = along
        total += along * du
    return fx, fy, mz, total


@njit(cache=True)
def hertz_strips(a, b, normal_force, ny, y, half_length, peak_pressure):
    """The ``ny`` strips of a Hertz ellipse into ``y``, ``half_length``, ``peak_pressure``;
    returns the strip width [m]. Pressure p0 √(1 − x²/a² − y²/b²), p0 = 3N/(2πab)."""
    dy = 2.0 * b / ny
    p0 = 3.0 * normal_force / (2.0 * math.pi * a * b)
    for j in range(ny):
        yj = -b + (j + 0.5) * dy
        r = max(0.0, 1.0 - (yj / b) ** 2)
        y[j] = yj
        half_length[j] = a * math.sqrt(r)
        peak_pressure[j] = p0 * math.sqrt(r)
    return dy


@njit(cache=True)
def kp_strips(a, normal_force, h0, count, du, h, weight, half_length, peak_pressure):
    """Half-length a √(h_k/h0) and pressure of the ``count`` Kik–Piotrowski strips of
    interpenetration ``h`` and load share ``weight`` (Σ = 1): strip load N w_k spread as an
    ellipse along x, peak 2 N w_k / (π a_k du)."""
    for k in range(count):
        ak = a * math.sqrt(max(h[k], 0.0) / h0)
        half_length[k] = ak
        peak_pressure[k] = 2.0 * normal_force * weight[k] / (math.pi * ak * du) if ak > 0.0 else 0.0


def slip_field_work(nx: int, nmax: int):
    """Buffers of :func:`accumulate_slip_field`: strips (y, half-length, peak pressure, dx, strip
    power) for up to ``nmax`` strips and element fields (pressure, power, slip, sliding speed) of
    ``nx`` each."""
    return tuple(np.zeros(nmax) for _ in range(5)) + tuple(np.zeros(nmax * nx) for _ in range(4))


@njit(cache=True)
def accumulate_slip_field(kernel_id, params, rail_kernel_id, rail_params, density, rail_density,
                          s_w, s_r, a, b, n_force, tg, xix, xiy, phi, mu, speed, ds, radius,
                          nodes_w, nodes_r, nx, ny, orient_w, orient_r, scale, rail_scale,
                          kp, lat_w, hei_w, lat_r, hei_r, pen, epsilon, poisson_ratio, shear_modulus,
                          patch_total, band, work):
    """Slip-field wear of one wheel's contacts (arrays (n_samples, n_contacts)) onto the wheel
    and rail nodes. Returns (amount_w, amount_r, mass_w, ring_w, mass_r, lost_w, lost_r) as
    ``loadcase._accumulate_energy``. ``kernel_id``, ``rail_kernel_id``: the wheel's and the rail's law
    kernels (``WearLaw.kernel_id``). ``patch_total``: both laws are laws of the contact's Tγ that
    share their mass in proportion to the power (``WearLaw.patch_rate``, Pearce–Sherratt): the
    strips then take the mass by their power without the element kernels. ``band``:
    ``kik_piotrowski.band_work`` buffers; ``work``: :func:`slip_field_work` buffers."""
    amount_w = np.zeros(nodes_w.shape[0])
    amount_r = np.zeros(nodes_r.shape[0])
    mass_w = 0.0
    ring_w = 0.0
    mass_r = 0.0
    lost_w = 0.0
    lost_r = 0.0
    y_h, len_h, peak_h, dx_s, strip_power, pressure, power, slip, slide = work
    nmax = y_h.shape[0]
    depth_w = np.zeros(nmax)
    depth_r = np.zeros(nmax)
    n, k = a.shape
    for i in range(n):
        if ds[i] <= 0.0:
            continue
        v = abs(speed[i])
        params[params.shape[0] - 1] = v
        rail_params[rail_params.shape[0] - 1] = v
        for c in range(k):
            if not (n_force[i, c] > 0.0) or not (a[i, c] > 0.0) or not (b[i, c] > 0.0) or not (tg[i, c] > 0.0):
                continue
            ai = a[i, c]
            bi = b[i, c]
            du = 2.0 * bi / ny
            count = 0
            if kp:
                count, _lo, _hi = band_fill(lat_w, hei_w, nodes_w, s_w[i, c], orient_w, lat_r, hei_r, nodes_r,
                                            s_r[i, c], orient_r, pen[i, c], epsilon, du, MAX_HALF_WIDTH, ai, band)
                if count > nmax:
                    count = -1
            on_band = count > 0
            if on_band:
                ys = band[0]
                kp_strips(ai, n_force[i, c], epsilon * pen[i, c], count, du, band[1], band[6], len_h, peak_h)
            else:
                count = ny
                du = hertz_strips(ai, bi, n_force[i, c], ny, y_h, len_h, peak_h)
                ys = y_h
            l1, l2, l3 = flexibilities(ai, bi, poisson_ratio, shear_modulus)
            _fx, _fy, _mz, total = strip_field(ys, len_h, peak_h, count, du, xix[i, c], xiy[i, c], phi[i, c],
                                               mu[i, c], l1, l2, l3, nx, pressure, power, slip, dx_s, strip_power)
            if not (total > 0.0):
                continue
            if patch_total:
                m_w = law_patch_rate(kernel_id, tg[i, c], params)  # the contact's mass per metre rolled [kg/m]
                m_r = law_patch_rate(rail_kernel_id, tg[i, c], rail_params)
                for j in range(count):
                    depth_w[j] = m_w * strip_power[j] / (total * density)
                    depth_r[j] = m_r * strip_power[j] / (total * rail_density)
            else:
                ratio = tg[i, c] / total
                m = count * nx
                for e in range(m):
                    power[e] *= ratio
                    slide[e] = v * slip[e] * ratio
                dw, m_w = strip_depths(kernel_id, params, pressure[:m], power[:m], slide[:m], dx_s[:count], du, nx,
                                       count, density)
                dr, m_r = strip_depths(rail_kernel_id, rail_params, pressure[:m], power[:m], slide[:m], dx_s[:count],
                                       du, nx, count, rail_density)
                depth_w[:count] = dw
                depth_r[:count] = dr
            r = radius[i, c]
            ring = 2.0 * np.pi * r
            fw = scale * ds[i] / ring
            fr = rail_scale * ds[i]
            mass_w += scale * m_w * ds[i]
            ring_w += scale * m_w * ds[i] / ring
            mass_r += rail_scale * m_r * ds[i]
            for j in range(count):
                qw = depth_w[j] * du * fw
                qr = depth_r[j] * du * fr
                if on_band:
                    if qw > 0.0:
                        lost_w += _deposit_at(amount_w, nodes_w, int(band[4][j]), band[2][j], qw) * ring
                    if qr > 0.0:
                        lost_r += _deposit_at(amount_r, nodes_r, int(band[5][j]), band[3][j], qr)
                else:
                    if qw > 0.0:
                        lost_w += deposit(amount_w, nodes_w, s_w[i, c] + orient_w * ys[j], qw) * ring
                    if qr > 0.0:
                        lost_r += deposit(amount_r, nodes_r, s_r[i, c] + orient_r * ys[j], qr)
    return amount_w, amount_r, mass_w, ring_w, mass_r, lost_w, lost_r
