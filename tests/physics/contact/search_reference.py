"""The online contact search as it stood before issue 20's work savings (commit 9ce131b), kept as the
reference the compiled search is tested against (test_search_reference.py).

Verbatim but for the decorators: the placement of every wheel point over the grid and every rail
point before the scans, the branching rasteriser and the per-call candidate arrays. The unchanged
helpers (``_gap_on_grid``, ``_locate``, ``_interp_seg``) and the field layout come from the module
under test. Not used by the application. Compiled without numba's cache: the cache records the
module's import name, which for a test module depends on how pytest is started.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from backend.physics.bisect import search_left
from backend.physics.contact.geometry import (
    B_MIN,
    F_A,
    F_ANGLE,
    F_B,
    F_GAP,
    F_LAT_RAIL,
    F_LAT_WHEEL,
    F_LEAD,
    F_RADIUS,
    F_VALID,
    F_X_TRACK,
    F_Y_TRACK,
    F_Z_TRACK,
    NFIELD,
    _gap_on_grid,
    _interp_seg,
    _locate,
)


@njit
def _place_rail_local(r_lat, r_h, cos_t, sin_t, half_gauge_plus_ug, dy_local, dz_up, rho_local, out_y, out_z):
    """Rail points in the local track frame (right side): inclination, placement, rail motion."""
    yc = half_gauge_plus_ug
    cr = math.cos(rho_local)
    sr = math.sin(rho_local)
    for i in range(r_lat.size):
        u = r_lat[i] * cos_t + r_h[i] * sin_t
        h = -r_lat[i] * sin_t + r_h[i] * cos_t
        yy = yc - u
        # rigid rail motion: rotation about (yc, 0) lowering +Y side, then translation
        dyy = yy - yc
        out_y[i] = yc + dyy * cr + h * sr + dy_local
        out_z[i] = -dyy * sr + h * cr + dz_up


@njit
def _place_wheel_local(w_lat, w_h, fb_half, r0, y_local, zc_up, phi_local, psi_local, out_y, out_z, out_x,
                       i_start, i_end):
    """Wheel points i_start..i_end-1 in the local track frame: axle at (y, zc_up + r0), roll lowers +Y.

    With yaw ψ each wheel circle (radius r(s)) is replaced by the point of its projection
    onto the track cross-section that lies on the lower envelope: sin θ = −r'(s) tan ψ,
    (Y, Z) = ((fb/2 + s) cos ψ + r sin θ sin ψ, −r cos θ), longitudinal position
    x = −(fb/2 + s) sin ψ + r sin θ cos ψ (lowest-point method for a yawed surface of
    revolution on a prismatic rail).
    """
    c = math.cos(phi_local)
    s = math.sin(phi_local)
    cp = math.cos(psi_local)
    sp = math.sin(psi_local)
    tp = math.tan(psi_local)
    n = w_lat.size
    for i in range(i_start, i_end):
        r = r0 + w_h[i]
        if psi_local != 0.0:
            i0 = i - 1 if i > 0 else 0
            i1 = i + 1 if i < n - 1 else n - 1
            dr = (w_h[i1] - w_h[i0]) / (w_lat[i1] - w_lat[i0])
            st = -dr * tp
            if st > 0.9:
                st = 0.9
            if st < -0.9:
                st = -0.9
            ct = math.sqrt(1.0 - st * st)
            yw = (fb_half + w_lat[i]) * cp + r * st * sp
            zw = -r * ct
            out_x[i] = -(fb_half + w_lat[i]) * sp + r * st * cp
        else:
            yw = fb_half + w_lat[i]
            zw = -r
            out_x[i] = 0.0
        out_y[i] = y_local + yw * c + zw * s
        out_z[i] = zc_up + r0 - yw * s + zw * c


# One explicit signature: the callers pass literal flags and bounds (0, 1), for which numba would
# otherwise compile a specialisation per combination of literals (four, ~0.5 s of compile each).
@njit("void(float64[::1], float64[::1], int64, int64, float64, float64, int64, int64, float64[::1], int64[::1], "
      "float64[::1], int64)")
def _rasterize(py, pz, i_start, i_end, y0, dy, ngrid, upper, env, seg, frac, stride):
    """Lower (upper=0) or upper (upper=1) envelope on a uniform grid of the polyline through
    points i_start, i_start+stride, …, i_end (segments of ``stride`` points)."""
    for k in range(ngrid):
        env[k] = -1e300 if upper == 1 else 1e300
        seg[k] = -1
        frac[k] = 0.0
    inv = 1.0 / dy
    gmax = float(ngrid - 1)
    i = i_start
    while i < i_end:
        j = i + stride
        if j > i_end:
            j = i_end
        ya = (py[i] - y0) * inv
        yb = (py[j] - y0) * inv
        if ya <= yb:
            lo = ya
            hi = yb
        else:
            lo = yb
            hi = ya
        if hi < 0.0 or lo > gmax:
            i = j
            continue
        if lo < 0.0:
            lo = 0.0
        if hi > gmax:
            hi = gmax
        klo = int(lo)
        if klo < lo:
            klo += 1
        khi = int(hi)
        if khi >= klo:
            span = yb - ya
            inv_span = 0.0 if span == 0.0 else 1.0 / span
            za = pz[i]
            dz = pz[j] - za
            if upper == 1:
                for k in range(klo, khi + 1):
                    t = (k - ya) * inv_span
                    zk = za + t * dz
                    if zk > env[k]:
                        env[k] = zk
                        seg[k] = i
                        frac[k] = t
            else:
                for k in range(klo, khi + 1):
                    t = (k - ya) * inv_span
                    zk = za + t * dz
                    if zk < env[k]:
                        env[k] = zk
                        seg[k] = i
                        frac[k] = t
        i = j



@njit
def _side_contacts(y_local, zc_up, phi_local, psi_local, rail_dy_local, rail_dz_up, rho_local,
                   w_lat, w_h, w_kap, r_lat, r_h, r_ang, r_kap, geo, kmax, window, prominence, out,
                   wy, wz, wx, ry, rz, env_w, env_r, seg_w, seg_r, frac_w, frac_r, gap, gapc, cand):
    """Contact points of one wheel on its rail in the local frame.

    geo = [r0, fb_half, half_gauge_plus_ug, cos_t, sin_t, theta, y0_grid, dy_grid, ngrid,
           zc_ref, coarse_stride, coarse_ratio]
    Two stages: a coarse scan (every ``coarse_stride``-th profile point on a grid
    ``coarse_ratio`` times coarser) finds the candidate minima; each candidate is
    rescanned at full resolution over ±2 coarse cells and refined by a parabola.
    Writes up to ``kmax`` points into out[k*NFIELD + f] (sorted by rail lateral,
    field side first); returns (number of points, min gap, edge flag).
    """
    r0 = geo[0]
    fb_half = geo[1]
    hgu = geo[2]
    cos_t = geo[3]
    sin_t = geo[4]
    theta = geo[5]
    y0 = geo[6] + rail_dy_local
    dyg = geo[7]
    ngrid = int(geo[8])
    stride = int(geo[10])
    ratio = int(geo[11])
    if stride < 1:
        stride = 1
    if ratio < 1:
        ratio = 1
    nr = r_lat.size
    _place_rail_local(r_lat, r_h, cos_t, sin_t, hgu, rail_dy_local, rail_dz_up, rho_local, ry, rz)
    # wheel points that can lie over the grid (roll moves them laterally by ~ (r0 + h) |phi|)
    margin = 2e-3 + 1.2 * (r0 + 0.05) * abs(phi_local)
    s_lo = (y0 - margin - y_local) - fb_half
    s_hi = (y0 + (ngrid - 1) * dyg + margin - y_local) - fb_half
    i_lo = search_left(w_lat, s_lo) - 1
    i_hi = search_left(w_lat, s_hi) + 1
    if i_lo < 0:
        i_lo = 0
    if i_hi > w_lat.size - 1:
        i_hi = w_lat.size - 1
    _place_wheel_local(w_lat, w_h, fb_half, r0, y_local, zc_up, phi_local, psi_local, wy, wz, wx, i_lo, i_hi + 1)
    for j in range(kmax * NFIELD):
        out[j] = 0.0
    big = 1e300
    # ---- coarse scan
    dyc = ratio * dyg
    ngc = (ngrid - 1) // ratio + 1
    _rasterize(ry, rz, 0, nr - 1, y0, dyc, ngc, 1, env_r, seg_r, frac_r, stride)
    _rasterize(wy, wz, i_lo, i_hi, y0, dyc, ngc, 0, env_w, seg_w, frac_w, stride)
    gminc, kminc = _gap_on_grid(env_w, env_r, seg_w, seg_r, ngc, gapc, big)
    if kminc < 0:
        return 0, big, 1
    edge = 0
    if kminc == 0 or kminc == ngc - 1 or gapc[kminc - 1] >= big or gapc[kminc + 1] >= big:
        edge = 1
    # coarse segment index ranges per coarse cell (to limit the fine rescans)
    slack = 2e-5  # coarse chord error allowance [m]
    cand_k = np.empty(64, dtype=np.int64)
    cand_rlo = np.empty(64, dtype=np.int64)
    cand_rhi = np.empty(64, dtype=np.int64)
    cand_wlo = np.empty(64, dtype=np.int64)
    cand_whi = np.empty(64, dtype=np.int64)
    ncand = 0
    run_max = -big
    for k in range(1, ngc - 1):
        g = gapc[k]
        if g >= big:
            run_max = big
            continue
        if ncand > 0 and g > run_max:
            run_max = g
        if gapc[k - 1] >= big or gapc[k + 1] >= big:
            continue
        if not (g <= gapc[k - 1] and g < gapc[k + 1]):
            continue
        if g > gminc + window + slack:
            continue
        if ncand > 0 and run_max - max(gapc[cand_k[ncand - 1]], g) < prominence:
            if g < gapc[cand_k[ncand - 1]]:
                cand_k[ncand - 1] = k
                run_max = g
            continue
        if ncand < 64:
            cand_k[ncand] = k
            ncand += 1
        run_max = g
    for c in range(ncand):
        k = cand_k[c]
        rlo = nr
        rhi = -1
        wlo = i_hi
        whi = -1
        for kk in range(max(0, k - 3), min(ngc, k + 4)):
            if seg_r[kk] >= 0:
                rlo = min(rlo, seg_r[kk])
                rhi = max(rhi, seg_r[kk])
            if seg_w[kk] >= 0:
                wlo = min(wlo, seg_w[kk])
                whi = max(whi, seg_w[kk])
        cand_rlo[c] = max(0, rlo - stride)
        cand_rhi[c] = min(nr - 1, rhi + 2 * stride)
        cand_wlo[c] = max(i_lo, wlo - stride)
        cand_whi[c] = min(i_hi, whi + 2 * stride)
    # ---- fine rescans
    nfound = 0
    for c in range(ncand):
        kc = cand_k[c]
        k0 = (kc - 2) * ratio
        k1 = (kc + 2) * ratio
        if k0 < 0:
            k0 = 0
        if k1 > ngrid - 1:
            k1 = ngrid - 1
        # The fine minimum may lie outside the ±2 coarse cells: over a nearly conformal (worn)
        # contact the gap is flat to the coarse chord error over several mm, so the coarse
        # minimum is displaced. Then the window is widened downhill (over the whole profiles)
        # until the minimum is interior or the grid ends; dropping the candidate instead left
        # shifts without any contact point (a worn LMA on 60E1 at y = -9.2 mm, issue 8).
        nloc = 0
        yloc = y0
        kl = -1
        for _widen in range(ngrid):
            nloc = k1 - k0 + 1
            yloc = y0 + k0 * dyg
            _rasterize(ry, rz, cand_rlo[c], cand_rhi[c], yloc, dyg, nloc, 1, env_r, seg_r, frac_r, 1)
            _rasterize(wy, wz, cand_wlo[c], cand_whi[c], yloc, dyg, nloc, 0, env_w, seg_w, frac_w, 1)
            gl, kl = _gap_on_grid(env_w, env_r, seg_w, seg_r, nloc, gap, big)
            if kl == 0 and k0 > 0:
                k0 = max(0, k0 - 2 * ratio)
            elif kl == nloc - 1 and kl >= 0 and k1 < ngrid - 1:
                k1 = min(ngrid - 1, k1 + 2 * ratio)
            else:
                break
            cand_rlo[c] = 0
            cand_rhi[c] = nr - 1
            cand_wlo[c] = i_lo
            cand_whi[c] = i_hi
        if kl < 1 or kl > nloc - 2 or gap[kl - 1] >= big or gap[kl + 1] >= big:
            continue
        gm = gap[kl - 1]
        g0 = gap[kl]
        gp = gap[kl + 1]
        den = gm - 2.0 * g0 + gp
        off = 0.0
        if den > 0.0:
            off = 0.5 * (gm - gp) / den
            if off > 0.5:
                off = 0.5
            if off < -0.5:
                off = -0.5
        ystar = yloc + (kl + off) * dyg
        gstar = g0 - 0.25 * (gm - gp) * off
        # duplicate of an earlier candidate?
        dup = -1
        for q in range(nfound):
            if abs(cand[q * NFIELD + F_Y_TRACK] - ystar) < 2.5 * dyg:
                dup = q
                break
        if dup >= 0:
            if gstar >= cand[dup * NFIELD + F_GAP]:
                continue
            o = dup * NFIELD
        else:
            if nfound >= 64:
                continue
            o = nfound * NFIELD
            nfound += 1
        iw, tw = _locate(wy, seg_w[kl], ystar, cand_wlo[c], cand_whi[c])
        ir, tr = _locate(ry, seg_r[kl], ystar, cand_rlo[c], cand_rhi[c])
        s_w = _interp_seg(w_lat, iw, tw)
        h_w = _interp_seg(w_h, iw, tw)
        u_r = _interp_seg(r_lat, ir, tr)
        alpha = _interp_seg(r_ang, ir, tr)
        kap_r = -_interp_seg(r_kap, ir, tr)
        kap_w = -_interp_seg(w_kap, iw, tw)
        delta = theta - alpha - rho_local
        radius = r0 + h_w
        # rolling-direction curvature with R_wx,eff = r / cos(delta - wheel roll) (Vollebregt 2018)
        cd = math.cos(delta + phi_local)
        b_sum = 0.5 * (kap_w + kap_r)
        if b_sum < B_MIN:
            b_sum = B_MIN
        cand[o + F_VALID] = 1.0
        cand[o + F_GAP] = gstar
        cand[o + F_RADIUS] = radius
        cand[o + F_ANGLE] = delta
        cand[o + F_LAT_WHEEL] = s_w
        cand[o + F_LAT_RAIL] = u_r
        cand[o + F_A] = 0.5 * abs(cd) / radius
        cand[o + F_B] = b_sum
        cand[o + F_Y_TRACK] = ystar
        cand[o + F_Z_TRACK] = _interp_seg(rz, ir, tr)
        cand[o + F_X_TRACK] = _interp_seg(wx, iw, tw)
        # the lead: longitudinal position ahead of the wheel's axle plane (fb/2 + s along the
        # yawed axle sits at x = −(fb/2 + s) sin ψ); ≈ r tan δ tan ψ
        cand[o + F_LEAD] = cand[o + F_X_TRACK] + (fb_half + s_w) * math.sin(psi_local)
    if nfound == 0:
        return 0, big, 1
    gmin = big
    for q in range(nfound):
        if cand[q * NFIELD + F_GAP] < gmin:
            gmin = cand[q * NFIELD + F_GAP]
    # keep the kmax lowest within the window, ordered by Y descending (rail lateral ascending)
    used = np.zeros(nfound, dtype=np.bool_)
    sel = np.empty(kmax, dtype=np.int64)
    nsel = 0
    for _ in range(kmax):
        best = -1
        bg = big
        for q in range(nfound):
            gq = cand[q * NFIELD + F_GAP]
            if not used[q] and gq < bg and gq <= gmin + window:
                bg = gq
                best = q
        if best < 0:
            break
        used[best] = True
        sel[nsel] = best
        nsel += 1
    for a in range(nsel):
        for b in range(a + 1, nsel):
            if cand[sel[b] * NFIELD + F_Y_TRACK] > cand[sel[a] * NFIELD + F_Y_TRACK]:
                tmp = sel[a]
                sel[a] = sel[b]
                sel[b] = tmp
    for p in range(nsel):
        for f in range(NFIELD):
            out[p * NFIELD + f] = cand[sel[p] * NFIELD + f]
    return nsel, gmin, edge



def reference_work(nw, nr, ngrid):
    """The reference's work arrays (``_alloc_work`` of commit 9ce131b: fourteen separate arrays)."""
    return (np.empty(nw), np.empty(nw), np.empty(nw), np.empty(nr), np.empty(nr), np.empty(ngrid), np.empty(ngrid),
            np.empty(ngrid, dtype=np.int64), np.empty(ngrid, dtype=np.int64), np.empty(ngrid), np.empty(ngrid),
            np.empty(ngrid), np.empty(ngrid), np.empty(64 * NFIELD))


def reference_search(side, y, z, roll, yaw, rail_lateral, rail_vertical, rail_roll, w_lat, w_h, w_kap, r_lat, r_h,
                     r_ang, r_kap, geo, kmax, window, prominence):
    """``contact_search_kernel`` of commit 9ce131b: (n_points, min_gap, out) with fresh work arrays."""
    work = reference_work(w_lat.size, r_lat.size, int(geo[8]))
    out = np.zeros(kmax * NFIELD)
    s = 1.0 if side > 0 else -1.0
    n, gmin, edge = _side_contacts(s * y, geo[9] - z, s * roll, s * yaw, s * rail_lateral, -rail_vertical,
                                   s * rail_roll, w_lat, w_h, w_kap, r_lat, r_h, r_ang, r_kap, geo, kmax, window,
                                   prominence, out, *work)
    if s < 0:
        for p in range(n):
            out[p * NFIELD + F_Y_TRACK] = -out[p * NFIELD + F_Y_TRACK]
    for p in range(n):
        if p == 0 or out[p * NFIELD + F_GAP] < gmin:
            gmin = out[p * NFIELD + F_GAP]
    return n, gmin, out
