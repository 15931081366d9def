"""Wheelset–track contact geometry from real profiles.

Assembly of a wheelset (two wheel profiles, flange-back distance, nominal rolling
radius) on a track (two rail profiles, gauge at its measuring depth, rail
inclination); contact search by minimum vertical distance between the wheel and
rail surfaces, found by lateral scanning (Zhou2023 §2.3.1); every
local minimum of the gap is reported (tread and flange contact can coexist).

Products
--------
- :func:`rigid_contact_table` — rigid wheelset on rigid rails over y, with the
  equilibrium roll solved: per wheel rolling radius, contact angle, contact
  lateral positions, number of contact points; Δr = r_right − r_left.
- :func:`wheel_rail_table` — the per-wheel :class:`WheelRailTable` of
  docs/nomenclature.md (K local minima per wheel, gap at the reference axle
  height, zero roll) with the compiled interpolation kernel
  :func:`wheel_rail_table_interpolate`.
- :func:`contact_search_kernel` — compiled online search for one wheel when the
  rail moves (flexible track).

Frames (internal)
-----------------
Track cross-section: Y lateral positive to the right (towards the right rail),
Z **up**, origin on the track centreline at the rail-top level. Each side is
computed in its own *local* frame (the right side's frame; the left side is its
mirror image Y → −Y, y → −y, roll → −roll), which makes a symmetric pair exactly
mirror-symmetric in floating point.

Roll ``roll`` follows the wheelset frame of docs/nomenclature.md (x forward,
z down): positive roll lowers the right wheel. Rail motion for the online search:
``rail_lateral`` positive to the right, ``rail_vertical`` positive down (z down),
``rail_roll`` positive lowering the right side, about the rail-top centre.

Yaw enters by the lowest-point method (each yawed wheel circle contributes the point
of its cross-section projection on the lower envelope): online search and
:func:`wheel_rail_yaw_table`. The rigid-wheelset table is at zero yaw.
"""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np
from numba import njit
from scipy.signal import savgol_filter

from backend.physics.bisect import search_left

from .errors import ContactInputError, NoContactError, check_finite

__all__ = [
    "NFIELD",
    "FIELD_NAMES",
    "PreparedProfile",
    "prepare_profile",
    "WheelsetTrack",
    "RigidContactTable",
    "WheelRailTable",
    "rigid_contact_table",
    "wheel_rail_table",
    "wheel_rail_table_interpolate",
    "WheelRailYawTable",
    "wheel_rail_yaw_table",
    "wheel_rail_table_interpolate_yaw",
    "contact_search_kernel",
    "parse_inclination",
    "YAW_LIMIT",
]

# per-point fields of every contact output (first 8 as in docs/nomenclature.md)
F_VALID = 0
F_GAP = 1
F_RADIUS = 2
F_ANGLE = 3
F_LAT_WHEEL = 4
F_LAT_RAIL = 5
F_A = 6
F_B = 7
F_Y_TRACK = 8
F_Z_TRACK = 9
F_X_TRACK = 10
F_LEAD = 11
NFIELD = 12
FIELD_NAMES = (
    "valid",
    "gap",
    "rolling_radius",
    "contact_angle",
    "lateral_wheel",
    "lateral_rail",
    "curvature_sum_a",
    "curvature_sum_b",
    "lateral_track",
    "height_track",
    "longitudinal_track",
    "lead",
)

#: largest wheelset yaw the contact search and tables accept [rad] (beyond it the lowest-point
#: method's small-slope clamp of the yawed wheel envelope would act on the flange)
YAW_LIMIT = 0.1

#: smallest transverse curvature sum B accepted for Hertz [1/m]; conformal or
#: concave-dominated points are clamped to it (flagged by B == B_MIN).
B_MIN = 0.5


# ----------------------------------------------------------------------------------------
# profile preparation
# ----------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PreparedProfile:
    """A canonical profile resampled at uniform arc length with tangent angle and curvature.

    Attributes
    ----------
    lateral, height : ndarray  canonical frame [m]
    angle : ndarray  tangent angle atan2(dh, dlateral) [rad]
    curvature : ndarray  signed curvature of h(lateral), h''/(1+h'²)^{3/2} [1/m]
    """

    kind: str
    lateral: np.ndarray
    height: np.ndarray
    angle: np.ndarray
    curvature: np.ndarray
    source: str = ""


def prepare_profile(profile, spacing: float = 1e-4, smoothing_window: float = 2e-3) -> PreparedProfile:
    """Resample a canonical profile at uniform arc length; tangent angle and curvature.

    Parameters
    ----------
    profile : Profile
        Canonical wheel or rail profile (``backend.physics.profiles.Profile``).
    spacing : float
        Arc-length spacing [m].
    smoothing_window : float
        Savitzky–Golay window for the derivatives [m] (cubic).
    """
    kind = getattr(profile, "kind", None)
    if kind not in ("wheel", "rail"):
        raise ContactInputError(f"profile must be a wheel or rail Profile; got {profile!r}")
    lat = np.asarray(profile.lateral, dtype=float)
    hgt = np.asarray(profile.height, dtype=float)
    if lat.size < 10 or not np.all(np.isfinite(lat)) or not np.all(np.isfinite(hgt)):
        bad = np.nonzero(~(np.isfinite(lat) & np.isfinite(hgt)))[0] if lat.size == hgt.size else np.arange(0)
        what = f"{bad.size} non-finite (NaN/inf) points, the first at index {bad[0]}" if bad.size else \
            f"{lat.size} points"
        raise ContactInputError(f"{kind} profile {getattr(profile, 'source', '')!r}: needs >= 10 finite points; "
                                f"has {what}")
    if np.any(np.diff(lat) <= 0):
        raise ContactInputError(f"{kind} profile {getattr(profile, 'source', '')!r}: lateral must increase")
    key = (kind, float(spacing), float(smoothing_window), str(getattr(profile, "source", "")),
           hashlib.blake2b(lat.tobytes() + b"|" + hgt.tobytes(), digest_size=16).digest())
    hit = _PREPARED.get(key)
    if hit is not None:
        _PREPARED.move_to_end(key)
        return hit
    prepared = _prepare(kind, lat, hgt, spacing, smoothing_window, str(getattr(profile, "source", "")))
    _PREPARED[key] = prepared
    while len(_PREPARED) > _PREPARED_MAX:
        _PREPARED.popitem(last=False)
    return prepared


# the same wheel meets every site's rail in a wear step, and the same rail every wheel: a
# prepared profile is reused by content (~100 kB each)
_PREPARED: OrderedDict = OrderedDict()
_PREPARED_MAX = 64


def _prepare(kind, lat, hgt, spacing, smoothing_window, source) -> PreparedProfile:
    seg = np.hypot(np.diff(lat), np.diff(hgt))
    sigma = np.concatenate(([0.0], np.cumsum(seg)))
    n = max(int(math.ceil(sigma[-1] / spacing)) + 1, 10)
    s_new = np.linspace(0.0, sigma[-1], n)
    x = np.interp(s_new, sigma, lat)
    z = np.interp(s_new, sigma, hgt)
    ds = s_new[1] - s_new[0]
    win = int(round(smoothing_window / ds)) | 1
    win = max(5, min(win, n if n % 2 == 1 else n - 1))
    x1 = savgol_filter(x, win, 3, deriv=1, delta=ds, mode="interp")
    z1 = savgol_filter(z, win, 3, deriv=1, delta=ds, mode="interp")
    x2 = savgol_filter(x, win, 3, deriv=2, delta=ds, mode="interp")
    z2 = savgol_filter(z, win, 3, deriv=2, delta=ds, mode="interp")
    angle = np.arctan2(z1, x1)
    curv = (x1 * z2 - z1 * x2) / np.maximum((x1 * x1 + z1 * z1) ** 1.5, 1e-30)
    # keep strictly increasing lateral (arc-length resampling of a function stays monotone)
    keep = np.concatenate(([True], np.diff(x) > 1e-12))
    # shared through the cache: nothing writes into these arrays (left writeable, since the
    # compiled kernels would need read-only specialisations)
    return PreparedProfile(kind, x[keep], z[keep], angle[keep], curv[keep], source)


def parse_inclination(value) -> float:
    """Rail inclination as a slope tan θ: '1:40' → 0.025, 'none'/0 → 0.0, float slope as is."""
    if value is None:
        return 0.0
    if isinstance(value, str):
        v = value.strip().lower()
        if v in ("none", "0", "upright", "vertical", ""):
            return 0.0
        if ":" in v:
            try:
                num, den = v.split(":")
                slope = float(num) / float(den)
            except (ValueError, ZeroDivisionError) as exc:
                raise ContactInputError(
                    f"inclination {value!r} not understood; accepted: '1:40', '1:20', 'none' or a slope"
                ) from exc
        else:
            try:
                slope = float(v)
            except ValueError as exc:
                raise ContactInputError(
                    f"inclination {value!r} not understood; accepted: '1:40', '1:20', 'none' or a slope"
                ) from exc
    else:
        slope = float(value)
    if not math.isfinite(slope) or not (0.0 <= slope <= 0.1):
        raise ContactInputError(f"inclination slope must be within [0, 0.1] (e.g. 1:40); got {value!r}")
    return slope


# ----------------------------------------------------------------------------------------
# compiled core (local frame of one side = right-side convention)
# ----------------------------------------------------------------------------------------
@njit(cache=True)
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


@njit(cache=True)
def _place_wheel_local(w_lat, w_h, fb_half, r0, y_local, zc_up, phi_local, psi_local, out_y, out_z, out_x,
                       i_start, i_end):
    """Wheel points i_start..i_end-1 in the local track frame: axle at (y, zc_up + r0), roll lowers +Y.

    With yaw ψ each wheel circle (radius r(s)) is replaced by the point of its projection
    onto the track cross-section that lies on the lower envelope: sin θ = −r'(s) tan ψ,
    (Y, Z) = ((fb/2 + s) cos ψ + r sin θ sin ψ, −r cos θ), longitudinal position
    x = −(fb/2 + s) sin ψ + r sin θ cos ψ (lowest-point method for a yawed surface of
    revolution on a prismatic rail).
    """
    _place_wheel_points(w_lat, w_h, fb_half, r0, y_local, zc_up, math.cos(phi_local), math.sin(phi_local),
                        math.cos(psi_local), math.sin(psi_local), math.tan(psi_local), psi_local != 0.0,
                        out_y, out_z, out_x, i_start, i_end, 1)


@njit(cache=True)
def _place_wheel_points(w_lat, w_h, fb_half, r0, y_local, zc_up, c, s, cp, sp, tp, yawed, out_y, out_z, out_x,
                        i_start, i_end, step):
    """:func:`_place_wheel_local` for the points i_start, i_start + step, … below i_end, with the
    roll's (c, s) and the yaw's (cp, sp, tp) cosine, sine and tangent given: the search places
    only the points it rasterises, in several calls per wheel, and takes the trig once."""
    n = w_lat.size
    for i in range(i_start, i_end, step):
        r = r0 + w_h[i]
        if yawed:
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


@njit(cache=True)
def _place_wheel_pose(w_lat, w_h, wpose, wy, wz, wx, i_start, i_end, step):
    """:func:`_place_wheel_points` with the pose as one tuple wpose = (fb_half, r0, y_local, zc_up,
    cos φ, sin φ, cos ψ, sin ψ, tan ψ, yawed)."""
    fb_half, r0, y_local, zc_up, c, s, cp, sp, tp, yawed = wpose
    _place_wheel_points(w_lat, w_h, fb_half, r0, y_local, zc_up, c, s, cp, sp, tp, yawed, wy, wz, wx,
                        i_start, i_end, step)


# One explicit signature: the callers pass literal flags and bounds (0, 1), for which numba would
# otherwise compile a specialisation per combination of literals (four, ~0.5 s of compile each).
@njit("void(float64[::1], float64[::1], int64, int64, float64, float64, int64, int64, float64[::1], int64[::1], "
      "int64)", cache=True)
def _rasterize(py, pz, i_start, i_end, y0, dy, ngrid, upper, env, seg, stride):
    """Lower (upper=0) or upper (upper=1) envelope on a uniform grid of the polyline through
    points i_start, i_start+stride, …, i_end (segments of ``stride`` points)."""
    for k in range(ngrid):
        env[k] = -1e300 if upper == 1 else 1e300
        seg[k] = -1
    inv = 1.0 / dy
    gmax = float(ngrid - 1)
    # Per segment: its grid nodes klo..khi (none when it lies off the grid, where the clamps give
    # khi < klo). The clamps are min/max, not branches: most coarse segments cover zero or one
    # node, and branches on those cases would be mispredicted; lo <= gmax + 1 and hi >= -1 keep
    # far-off points from overflowing the integer conversion.
    i = i_start
    ya = (py[i] - y0) * inv
    while i < i_end:
        j = i + stride
        if j > i_end:
            j = i_end
        yb = (py[j] - y0) * inv
        lo = min(max(min(ya, yb), 0.0), gmax + 1.0)
        hi = max(min(max(ya, yb), gmax), -1.0)
        klo = int(math.ceil(lo))
        khi = int(math.floor(hi))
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
            else:
                for k in range(klo, khi + 1):
                    t = (k - ya) * inv_span
                    zk = za + t * dz
                    if zk < env[k]:
                        env[k] = zk
                        seg[k] = i
        ya = yb
        i = j


@njit(cache=True)
def _interp_seg(arr, i, t):
    return arr[i] + t * (arr[i + 1] - arr[i])


@njit(cache=True)
def _locate(py, seg_k, ystar, i_min, i_max):
    """Segment index (in [i_min, i_max - 1]) and fraction of a polyline at lateral ystar, from seg_k."""
    i = seg_k
    for _ in range(i_max - i_min + 1):
        ya = py[i]
        yb = py[i + 1]
        lo = min(ya, yb)
        hi = max(ya, yb)
        if lo <= ystar <= hi:
            break
        # move towards ystar along the polyline
        if (ystar > hi and yb > ya) or (ystar < lo and yb < ya):
            if i < i_max - 1:
                i += 1
            else:
                break
        else:
            if i > i_min:
                i -= 1
            else:
                break
    span = py[i + 1] - py[i]
    t = 0.0 if span == 0.0 else (ystar - py[i]) / span
    if t < 0.0:
        t = 0.0
    if t > 1.0:
        t = 1.0
    return i, t


@njit(cache=True)
def _gap_on_grid(env_w, env_r, seg_w, seg_r, n, gap, big):
    """Vertical gap wheel − rail on the first n grid cells (``big`` where either envelope is
    empty) into ``gap``; returns (min gap, its cell or −1)."""
    gmin = big
    kmin = -1
    for k in range(n):
        if seg_r[k] >= 0 and seg_w[k] >= 0:
            gap[k] = env_w[k] - env_r[k]
            if gap[k] < gmin:
                gmin = gap[k]
                kmin = k
        else:
            gap[k] = big
    return gmin, kmin


@njit(cache=True)
def _side_contacts(y_local, zc_up, phi_local, psi_local, rail_dy_local, rail_dz_up, rho_local,
                   w_lat, w_h, w_kap, r_lat, r_h, r_ang, r_kap, geo, kmax, window, prominence, out,
                   wy, wz, wx, ry, rz, env_w, env_r, seg_w, seg_r, gap, gapc, cand, iwork):
    """Contact points of one wheel on its rail in the local frame.

    geo = [r0, fb_half, half_gauge_plus_ug, cos_t, sin_t, theta, y0_grid, dy_grid, ngrid,
           zc_ref, coarse_stride, coarse_ratio]
    Two stages: a coarse scan (every ``coarse_stride``-th profile point on a grid
    ``coarse_ratio`` times coarser) finds the candidate minima; each candidate is
    rescanned at full resolution over ±2 coarse cells and refined by a parabola.
    Writes up to ``kmax`` points into out[k*NFIELD + f] (sorted by rail lateral,
    field side first); returns (number of points, min gap, edge flag). The work arrays: wy … rz
    the placed wheel and rail points, env_* / seg_* / gap one grid's envelopes, segments and gap,
    gapc the coarse gap, cand 64 points' fields, iwork 7 × 64 integers (candidate bookkeeping).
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
    # Wheel points are placed only where they are rasterised (their yawed placement, a division
    # and a square root each, is most of the cost of placing them all): here the coarse scan's
    # (every stride-th and the last), before each rescan the candidate's segment range, all of
    # them once a rescan widens to the whole profile. A point's placement does not depend on the
    # others, so this gives the same numbers as placing every point first. The rail's points are
    # all placed above: its loop vectorises, which costs less than placing every stride-th.
    wpose = (fb_half, r0, y_local, zc_up, math.cos(phi_local), math.sin(phi_local), math.cos(psi_local),
             math.sin(psi_local), math.tan(psi_local), psi_local != 0.0)
    _place_wheel_pose(w_lat, w_h, wpose, wy, wz, wx, i_lo, i_hi + 1, stride)
    _place_wheel_pose(w_lat, w_h, wpose, wy, wz, wx, i_hi, i_hi + 1, 1)
    all_placed = False
    for j in range(kmax * NFIELD):
        out[j] = 0.0
    big = 1e300
    # ---- coarse scan
    dyc = ratio * dyg
    ngc = (ngrid - 1) // ratio + 1
    _rasterize(ry, rz, 0, nr - 1, y0, dyc, ngc, 1, env_r, seg_r, stride)
    _rasterize(wy, wz, i_lo, i_hi, y0, dyc, ngc, 0, env_w, seg_w, stride)
    gminc, kminc = _gap_on_grid(env_w, env_r, seg_w, seg_r, ngc, gapc, big)
    if kminc < 0:
        return 0, big, 1
    edge = 0
    if kminc == 0 or kminc == ngc - 1 or gapc[kminc - 1] >= big or gapc[kminc + 1] >= big:
        edge = 1
    # coarse segment index ranges per coarse cell (to limit the fine rescans)
    slack = 2e-5  # coarse chord error allowance [m]
    cand_k = iwork[0:64]
    cand_rlo = iwork[64:128]
    cand_rhi = iwork[128:192]
    cand_wlo = iwork[192:256]
    cand_whi = iwork[256:320]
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
        if not all_placed:
            _place_wheel_pose(w_lat, w_h, wpose, wy, wz, wx, cand_wlo[c], cand_whi[c] + 1, 1)
        for _widen in range(ngrid):
            nloc = k1 - k0 + 1
            yloc = y0 + k0 * dyg
            _rasterize(ry, rz, cand_rlo[c], cand_rhi[c], yloc, dyg, nloc, 1, env_r, seg_r, 1)
            _rasterize(wy, wz, cand_wlo[c], cand_whi[c], yloc, dyg, nloc, 0, env_w, seg_w, 1)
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
            if not all_placed:
                _place_wheel_pose(w_lat, w_h, wpose, wy, wz, wx, i_lo, i_hi + 1, 1)
                all_placed = True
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
    # (at most nfound <= 64 are selected)
    sel = iwork[320:384]
    used = iwork[384:448]
    for q in range(nfound):
        used[q] = 0
    nsel = 0
    for _ in range(kmax):
        best = -1
        bg = big
        for q in range(nfound):
            gq = cand[q * NFIELD + F_GAP]
            if used[q] == 0 and gq < bg and gq <= gmin + window:
                bg = gq
                best = q
        if best < 0:
            break
        used[best] = 1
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


@njit(cache=True)
def _alloc_work(nw, nr, ngrid):
    """Work arrays of :func:`_side_contacts` for nw wheel and nr rail points and ngrid grid cells:
    views of one float and one integer buffer, two allocations per search (an allocation costs
    about 30 ns, a fifth of placing every rail point)."""
    f = np.empty(3 * nw + 2 * nr + 4 * ngrid + 64 * NFIELD)
    n = np.empty(2 * ngrid + 7 * 64, dtype=np.int64)
    a = 3 * nw + 2 * nr
    b = a + 4 * ngrid
    return (f[0:nw], f[nw:2 * nw], f[2 * nw:3 * nw], f[3 * nw:3 * nw + nr], f[3 * nw + nr:a], f[a:a + ngrid],
            f[a + ngrid:a + 2 * ngrid], n[0:ngrid], n[ngrid:2 * ngrid], f[a + 2 * ngrid:a + 3 * ngrid],
            f[a + 3 * ngrid:b], f[b:b + 64 * NFIELD], n[2 * ngrid:2 * ngrid + 7 * 64])


# inlined into its compiled callers: no library of its own to build (and optimise once more)
@njit(cache=True, inline="always")
def _side_eval(y_local, zc_up, phi_local, psi_local, rdy, rdz, rho, w_lat, w_h, w_kap, r_lat, r_h, r_ang, r_kap,
               geo, kmax, window, prominence, out, work):
    wy, wz, wx, ry, rz, env_w, env_r, seg_w, seg_r, gap, gapc, cand, iwork = work
    return _side_contacts(y_local, zc_up, phi_local, psi_local, rdy, rdz, rho, w_lat, w_h, w_kap, r_lat, r_h, r_ang,
                          r_kap, geo, kmax, window, prominence, out, wy, wz, wx, ry, rz, env_w, env_r, seg_w, seg_r,
                          gap, gapc, cand, iwork)


@njit(cache=True)
def contact_search_kernel(side, y, z, roll, yaw, rail_lateral, rail_vertical, rail_roll,
                          w_lat, w_h, w_kap, r_lat, r_h, r_ang, r_kap, geo, kmax, window, prominence, out):
    """Online contact search for one wheel (compiled; flexible-track use).

    Parameters
    ----------
    side : float  +1 right wheel, −1 left wheel
    y : float  wheelset lateral displacement [m], positive to the right
    z : float  wheelset vertical displacement [m], positive DOWN, relative to the
        reference axle height (at y = 0, zero roll, unmoved rails the wheel of
        this side just touches: min gap = 0)
    roll : float  wheelset roll [rad], positive lowers the right wheel
    yaw : float  wheelset yaw [rad] (about z down, right-handed: positive turns the
        wheelset nose towards the right), lowest-point method
    rail_lateral, rail_vertical, rail_roll : float  rail displacement [m] (right),
        [m] (down), [rad] (lowering the right side), about the rail-top centre
    w_lat ... r_kap, geo : the side's arrays from ``WheelsetTrack.side_arrays(side)``
    kmax : int  maximum number of points;  window : float  [m] keep minima with
        gap <= min gap + window;  prominence : float  [m] merge shallower minima
    out : float64 array (kmax * NFIELD), per-point fields FIELD_NAMES

    Returns
    -------
    (n_points, min_gap) : (int, float)
        Points written to ``out`` and the smallest of their (refined) gaps; their ``gap`` is the actual vertical separation
        (negative = penetration, so penetration = −gap).

    Notes
    -----
    Minimum vertical distance by lateral scanning (Zhou2023 §2.3.1); sub-grid
    parabolic refinement of each minimum.
    """
    s = 1.0 if side > 0 else -1.0
    work = _alloc_work(w_lat.size, r_lat.size, int(geo[8]))
    zc_up = geo[9] - z
    n, gmin, edge = _side_eval(s * y, zc_up, s * roll, s * yaw, s * rail_lateral, -rail_vertical, s * rail_roll, w_lat, w_h,
                               w_kap, r_lat, r_h, r_ang, r_kap, geo, kmax, window, prominence, out, work)
    if s < 0:
        for p in range(n):
            out[p * NFIELD + F_Y_TRACK] = -out[p * NFIELD + F_Y_TRACK]
    for p in range(n):
        if p == 0 or out[p * NFIELD + F_GAP] < gmin:
            gmin = out[p * NFIELD + F_GAP]
    return n, gmin


@njit(cache=True)
def _rigid_solve(y_local_r, psi, w_lat_r, w_h_r, w_kap_r, r_lat_r, r_h_r, r_ang_r, r_kap_r, geo_r,
                 w_lat_l, w_h_l, w_kap_l, r_lat_l, r_h_l, r_ang_l, r_kap_l, geo_l,
                 kmax, window, prominence, out_r, out_l, work_r, work_l, tol, maxit):
    """Equilibrium roll of a rigid wheelset at lateral shift y and yaw psi (both wheels touch).

    Returns (roll, zc_up, n_right, n_left, gmin_right, gmin_left, edge_right, edge_left, iterations).
    """
    phi = 0.0
    nr = 0
    nl = 0
    gr = 0.0
    gl = 0.0
    er = 0
    el = 0
    it = 0
    ph_lo = -1.0
    ph_hi = 1.0
    have_lo = False
    have_hi = False
    while it < maxit:
        it += 1
        nr, gr, er = _side_eval(y_local_r, 0.0, phi, psi, 0.0, 0.0, 0.0, w_lat_r, w_h_r, w_kap_r, r_lat_r, r_h_r,
                                r_ang_r, r_kap_r, geo_r, kmax, window, prominence, out_r, work_r)
        nl, gl, el = _side_eval(-y_local_r, 0.0, -phi, -psi, 0.0, 0.0, 0.0, w_lat_l, w_h_l, w_kap_l, r_lat_l, r_h_l,
                                r_ang_l, r_kap_l, geo_l, kmax, window, prominence, out_l, work_l)
        if nr == 0 or nl == 0:
            break
        f = gr - gl
        if abs(f) < tol:
            break
        # F(phi) = gR - gL decreases monotonically with phi: keep a bracket
        if f > 0.0:
            if phi > ph_lo:
                ph_lo = phi
            have_lo = True
        else:
            if phi < ph_hi:
                ph_hi = phi
            have_hi = True
        # lever arms of the lowest points (envelope theorem): d(gR - gL)/dphi = -(YR + YL_local)
        yr = 0.0
        bg = 1e300
        for p in range(nr):
            if out_r[p * NFIELD + F_GAP] < bg:
                bg = out_r[p * NFIELD + F_GAP]
                yr = out_r[p * NFIELD + F_Y_TRACK]
        yl = 0.0
        bg = 1e300
        for p in range(nl):
            if out_l[p * NFIELD + F_GAP] < bg:
                bg = out_l[p * NFIELD + F_GAP]
                yl = out_l[p * NFIELD + F_Y_TRACK]
        lever = (yr - y_local_r) + (yl + y_local_r)
        step = f / lever if lever > 0.1 else f / 1.4
        trial = phi + step
        if have_lo and have_hi and (it > 8 or not (ph_lo < trial < ph_hi)):
            trial = 0.5 * (ph_lo + ph_hi)
        phi = trial
    # gaps relative to the common touch height
    g0 = gr if gr < gl else gl
    for p in range(nr):
        out_r[p * NFIELD + F_GAP] -= g0
    for p in range(nl):
        out_l[p * NFIELD + F_GAP] -= g0
    return phi, -g0, nr, nl, gr - g0, gl - g0, er, el, it


@njit(cache=True)
def _rigid_table_kernel(ys, psi, w_lat_r, w_h_r, w_kap_r, r_lat_r, r_h_r, r_ang_r, r_kap_r, geo_r,
                        w_lat_l, w_h_l, w_kap_l, r_lat_l, r_h_l, r_ang_l, r_kap_l, geo_l,
                        kmax, window, prominence, tol, maxit, res_r, res_l, scal):
    work_r = _alloc_work(w_lat_r.size, r_lat_r.size, int(geo_r[8]))
    work_l = _alloc_work(w_lat_l.size, r_lat_l.size, int(geo_l[8]))
    out_r = np.empty(kmax * NFIELD)
    out_l = np.empty(kmax * NFIELD)
    for i in range(ys.size):
        phi, zc, nr, nl, gr, gl, er, el, it = _rigid_solve(
            ys[i], psi, w_lat_r, w_h_r, w_kap_r, r_lat_r, r_h_r, r_ang_r, r_kap_r, geo_r,
            w_lat_l, w_h_l, w_kap_l, r_lat_l, r_h_l, r_ang_l, r_kap_l, geo_l,
            kmax, window, prominence, out_r, out_l, work_r, work_l, tol, maxit)
        for j in range(kmax * NFIELD):
            res_r[i, j] = out_r[j]
            res_l[i, j] = out_l[j]
        for p in range(nl):
            res_l[i, p * NFIELD + F_Y_TRACK] = -out_l[p * NFIELD + F_Y_TRACK]
        scal[i, 0] = phi
        scal[i, 1] = zc
        scal[i, 2] = nr
        scal[i, 3] = nl
        scal[i, 4] = er
        scal[i, 5] = el
        scal[i, 6] = it


@njit(cache=True)
def _wheel_table_kernel(ys, psi_local, w_lat, w_h, w_kap, r_lat, r_h, r_ang, r_kap, geo, kmax, window, prominence,
                        res, nres):
    """Per-wheel contacts at zero roll and the reference axle height, local y = ys."""
    work = _alloc_work(w_lat.size, r_lat.size, int(geo[8]))
    out = np.empty(kmax * NFIELD)
    zc_up = geo[9]
    for i in range(ys.size):
        n, gmin, edge = _side_eval(ys[i], zc_up, 0.0, psi_local, 0.0, 0.0, 0.0, w_lat, w_h, w_kap, r_lat, r_h, r_ang, r_kap,
                                   geo, kmax, window, prominence, out, work)
        for j in range(kmax * NFIELD):
            res[i, j] = out[j]
        nres[i] = n


@njit(cache=True)
def _gap_at_kernel(ys, psis, yr, w_lat, w_h, r_lat, r_h, geo, out):
    """Vertical gap wheel − rail at local lateral positions yr[q] with the wheel at local shift ys[q]
    and yaw psis[q] (zero roll, the reference axle height of :func:`_wheel_table_kernel`, unmoved rail);
    1e300 where either profile does not cover yr[q]."""
    nw = w_lat.size
    nr = r_lat.size
    wy = np.empty(nw)
    wz = np.empty(nw)
    wx = np.empty(nw)
    ry = np.empty(nr)
    rz = np.empty(nr)
    env_w = np.empty(1)
    env_r = np.empty(1)
    seg_w = np.empty(1, dtype=np.int64)
    seg_r = np.empty(1, dtype=np.int64)
    _place_rail_local(r_lat, r_h, geo[3], geo[4], geo[2], 0.0, 0.0, 0.0, ry, rz)
    for q in range(ys.size):
        _place_wheel_local(w_lat, w_h, geo[1], geo[0], ys[q], geo[9], 0.0, psis[q], wy, wz, wx, 0, nw)
        _rasterize(ry, rz, 0, nr - 1, yr[q], 1e-4, 1, 1, env_r, seg_r, 1)
        _rasterize(wy, wz, 0, nw - 1, yr[q], 1e-4, 1, 0, env_w, seg_w, 1)
        out[q] = env_w[0] - env_r[0] if seg_r[0] >= 0 and seg_w[0] >= 0 else 1e300


def gap_at_rail_points(track: WheelsetTrack, side: str, y: np.ndarray, yaw: np.ndarray,
                       y_track: np.ndarray) -> np.ndarray:
    """Vertical gap [m] between wheel and rail at track lateral positions ``y_track`` (the ``y_track``
    field of a table point) for the wheelset at lateral shift ``y`` and yaw ``yaw`` (arrays of one
    shape; zero roll, the axle height of the tables' nodes); inf where a profile does not cover the
    position. At a table point's own node and position this is the point's gap."""
    sd = track._sides[side]
    s = 1.0 if side == "right" else -1.0
    y = np.ascontiguousarray(np.asarray(y, dtype=float).ravel())
    out = np.empty(y.size)
    _gap_at_kernel(s * y, s * np.ascontiguousarray(np.asarray(yaw, dtype=float).ravel()),
                   s * np.ascontiguousarray(np.asarray(y_track, dtype=float).ravel()),
                   sd.wheel.lateral, sd.wheel.height, sd.rail.lateral, sd.rail.height, sd.geo, out)
    return np.where(out >= 1e299, np.inf, out)


# ----------------------------------------------------------------------------------------
# table interpolation (compiled; the dynamics time loop calls this)
# ----------------------------------------------------------------------------------------
@njit(cache=True)
def table_node(y, y0, dy, ny):
    """Interval index i and fraction t of y on the grid y0 + k·dy (k < ny), clamped to the grid."""
    pos = (y - y0) / dy
    if not (pos > 0.0):  # also NaN
        pos = 0.0
    if pos > ny - 1:
        pos = float(ny - 1)
    i = int(pos)
    if i > ny - 2:
        i = ny - 2
    return i, pos - i


@njit(cache=True)
def wheel_rail_table_interpolate(header, data, y, out):
    """Interpolate a :class:`WheelRailTable` at lateral shift y (compiled).

    Parameters
    ----------
    header : float64[5]  [y0, dy, ny, K, nfield] of the table (``table.arrays[0]``)
    data : float64[ny*K*nfield]  per-y, per-slot, per-field values (``table.arrays[1]``),
        index ((i*K) + k)*nfield + f, fields FIELD_NAMES (valid, gap, rolling_radius,
        contact_angle, lateral_wheel, lateral_rail, curvature_sum_a, curvature_sum_b,
        lateral_track, height_track)
    y : float  wheelset lateral displacement [m] (positive to the right); clamped to
        the table range
    out : float64[K*nfield]  filled with the per-slot values at y (valid = 1.0 or 0.0)

    Returns
    -------
    int  number of valid slots

    Notes
    -----
    Linear in y between grid nodes for slots valid at both nodes; a slot valid at
    only one node takes that node's values (no interpolation across the
    appearance/disappearance of a contact point); NaN y gives no valid slot.
    """
    y0 = header[0]
    dy = header[1]
    ny = int(header[2])
    kk = int(header[3])
    nf = int(header[4])
    for j in range(kk * nf):
        out[j] = 0.0
    if not (y == y):  # NaN
        return 0
    i, t = table_node(y, y0, dy, ny)
    nvalid = 0
    for k in range(kk):
        o0 = (i * kk + k) * nf
        o1 = ((i + 1) * kk + k) * nf
        v0 = data[o0] > 0.5
        v1 = data[o1] > 0.5
        ob = k * nf
        if v0 and v1:
            for f in range(nf):
                out[ob + f] = (1.0 - t) * data[o0 + f] + t * data[o1 + f]
            nvalid += 1
        elif v0 and t < 0.5:
            for f in range(nf):
                out[ob + f] = data[o0 + f]
            nvalid += 1
        elif v1 and t >= 0.5:
            for f in range(nf):
                out[ob + f] = data[o1 + f]
            nvalid += 1
    return nvalid


# ----------------------------------------------------------------------------------------
# Python assembly
# ----------------------------------------------------------------------------------------
def _gauge_point(prep: PreparedProfile, cos_t: float, sin_t: float, depth: float) -> float:
    """Inclined-rail lateral u' (gauge positive) of the gauge point at ``depth`` below the top."""
    u = prep.lateral * cos_t + prep.height * sin_t
    h = -prep.lateral * sin_t + prep.height * cos_t
    top = h.max()
    level = top - depth
    above = np.nonzero(h >= level)[0]
    if above.size == 0:
        raise ContactInputError("rail profile has no point at the gauge measuring depth")
    j = above[np.argmax(u[above])]
    if j + 1 >= u.size:
        raise ContactInputError(
            f"rail profile {prep.source!r} does not reach {depth * 1e3:.1f} mm below the top on the gauge side"
        )
    # crossing between j (above) and j+1 (below)
    h0, h1 = h[j], h[j + 1]
    t = 0.0 if h1 == h0 else (level - h0) / (h1 - h0)
    return float(u[j] + t * (u[j + 1] - u[j]))


#: Height above the tread datum [m] from which a wheel profile point is on its flange: the
#: flange thickness measuring height of EN 15313 (Sd, 10 mm above the datum 70 mm from the
#: inner face). A centred wheelset must rest below it (see :func:`centred_contact_rise`).
FLANGE_CONTACT_RISE = 0.010
#: Lateral position of the tread datum from the wheel's inner face [m] (EN 15313).
TREAD_DATUM_LATERAL = 0.070


def centred_contact_rise(wheel: PreparedProfile, lateral_wheel: float) -> float:
    """Height of a wheel point above the wheel's tread datum [m] (canonical frame: lateral from the
    inner face, height towards the flange tip; the datum is the profile at 70 mm, EN 15313).

    The assembly check of :class:`WheelsetTrack` puts the lowest point of a centred wheelset
    (y = 0, no roll) through it. On a pair in service that point is on the tread, or, on a
    hollow-worn wheel, on the flange root: tread wear lowers the running band below the unworn
    flange root and the centred wheel comes to rest on the rail's gauge corner at a steep angle
    (0.51 rad, 4.3 mm above the worn datum, on an LMA worn 4 mm deep by the mileage loop: Sh 32 mm,
    within EN 15313's 36 mm). The flange root of a wheel in service stays below the flange
    thickness measuring height, 10 mm above the datum (:data:`FLANGE_CONTACT_RISE`): EN 15313's Sh
    limit allows 8 mm of tread wear on a 28 mm flange. Contact above it is the flange itself: its
    face against the gauge face (no flangeway clearance; LMA on 60E1 with a 1380 mm flange back:
    19.9 mm, 1.10 rad) or its tip on the rail head (1400-1430 mm: 25.7-27.8 mm, at 0.18-0.56 rad,
    so the contact angle alone does not tell it from a flange-root contact)."""
    lat, hgt = wheel.lateral, wheel.height
    datum = float(np.interp(TREAD_DATUM_LATERAL, lat, hgt))
    return float(np.interp(lateral_wheel, lat, hgt)) - datum


@dataclass
class _Side:
    wheel: PreparedProfile
    rail: PreparedProfile
    geo: np.ndarray


@dataclass
class WheelsetTrack:
    """A wheelset on a track: profiles per side and the assembly parameters (SI).

    Parameters
    ----------
    wheel_left, wheel_right, rail_left, rail_right : Profile
        Canonical profiles (docs/nomenclature.md); each side may differ.
    gauge : float
        Track gauge [m] between the gauge faces at ``measuring_depth`` below the top.
    measuring_depth : float
        Gauge measuring depth [m] (0.014 Europe, 0.016 China).
    inclination : float or str
        Rail inclination, slope ('1:40' → 0.025, '1:20', 'none').
    flange_back : float
        Flange-back (back-to-back) distance [m].
    wheel_radius : float
        Nominal rolling radius r0 at the tread datum [m].
    grid_spacing : float
        Lateral scanning step of the contact search [m] (fine stage).
    profile_spacing : float
        Arc-length resampling step of the profiles [m].
    coarse_spacing : float
        Step of the coarse candidate scan [m] (profiles and grid subsampled to it).
    """

    wheel_left: object
    wheel_right: object
    rail_left: object
    rail_right: object
    gauge: float = 1.435
    measuring_depth: float = 0.014
    inclination: object = "1:40"
    flange_back: float = 1.360
    wheel_radius: float = 0.46
    grid_spacing: float = 5e-5
    profile_spacing: float = 1e-4
    coarse_spacing: float = 5e-4
    _sides: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("gauge", "measuring_depth", "flange_back", "wheel_radius", "grid_spacing"):
            check_finite(name, getattr(self, name), "WheelsetTrack")
        if not (1.0 <= self.gauge <= 1.7):
            raise ContactInputError(f"gauge must be within [1000, 1700] mm; got {self.gauge * 1e3:.1f} mm")
        if not (0.005 <= self.measuring_depth <= 0.025):
            raise ContactInputError(
                f"measuring_depth must be within [5, 25] mm (14 or 16 usual); got {self.measuring_depth * 1e3:.1f} mm"
            )
        if not (0.9 * self.gauge <= self.flange_back < self.gauge):
            raise ContactInputError(
                f"flange_back must be below the gauge and above 0.9 x gauge; got {self.flange_back * 1e3:.1f} mm "
                f"for gauge {self.gauge * 1e3:.1f} mm"
            )
        if not (0.1 <= self.wheel_radius <= 1.0):
            raise ContactInputError(f"wheel_radius must be within [0.1, 1.0] m; got {self.wheel_radius!r} m")
        if not (1e-6 <= self.grid_spacing <= 5e-4):
            raise ContactInputError(f"grid_spacing must be within [0.001, 0.5] mm; got {self.grid_spacing!r} m")
        slope = parse_inclination(self.inclination)
        self.inclination_slope = slope
        theta = math.atan(slope)
        cos_t, sin_t = math.cos(theta), math.sin(theta)
        for side, wp, rp in (("left", self.wheel_left, self.rail_left), ("right", self.wheel_right, self.rail_right)):
            if getattr(wp, "kind", None) != "wheel":
                raise ContactInputError(f"wheel_{side} must be a wheel Profile; got {wp!r}")
            if getattr(rp, "kind", None) != "rail":
                raise ContactInputError(f"rail_{side} must be a rail Profile; got {rp!r}")
            try:
                w = prepare_profile(wp, self.profile_spacing)
                r = prepare_profile(rp, self.profile_spacing)
            except ContactInputError as exc:
                raise ContactInputError(f"{side} side (wheel {getattr(wp, 'source', '')!r}, rail "
                                        f"{getattr(rp, 'source', '')!r}): {exc}") from exc
            u_g = _gauge_point(r, cos_t, sin_t, self.measuring_depth)
            hgu = 0.5 * self.gauge + u_g
            # local rail Y extent: Y = hgu - u'
            u_all = r.lateral * cos_t + r.height * sin_t
            y_lo = hgu - u_all.max()
            y_hi = hgu - u_all.min()
            ngrid = int(math.floor((y_hi - y_lo) / self.grid_spacing)) + 1
            h_top = float(np.max(-r.lateral * sin_t + r.height * cos_t))
            stride = max(1, int(round(self.coarse_spacing / self.profile_spacing)))
            ratio = max(1, int(round(self.coarse_spacing / self.grid_spacing)))
            geo = np.array([self.wheel_radius, 0.5 * self.flange_back, hgu, cos_t, sin_t, theta, y_lo,
                            self.grid_spacing, float(ngrid), 0.0, float(stride), float(ratio)])
            self._sides[side] = _Side(w, r, geo)
            self._h_top = h_top
        # reference axle heights (per side): the wheel just touches at y = 0, zero roll
        for side in ("left", "right"):
            sd = self._sides[side]
            out = np.zeros(4 * NFIELD)
            work = _alloc_work(sd.wheel.lateral.size, sd.rail.lateral.size, int(sd.geo[8]))
            # _side_eval's body (_side_eval itself is inlined into compiled callers only)
            n, gmin, edge = _side_contacts(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, sd.wheel.lateral, sd.wheel.height,
                                           sd.wheel.curvature, sd.rail.lateral, sd.rail.height, sd.rail.angle,
                                           sd.rail.curvature, sd.geo, 4, 1e-3, 1e-7, out, *work)
            if n == 0 or edge:
                raise NoContactError(
                    f"{side} wheel ({sd.wheel.source!r}) and rail ({sd.rail.source!r}) do not touch on the rail head "
                    f"at y = 0 (gauge {self.gauge * 1e3:.1f} mm, flange back {self.flange_back * 1e3:.1f} mm); "
                    "check the profiles, gauge and flange-back distance"
                )
            i0 = int(np.argmin(out[F_GAP::NFIELD][:n]))
            rise = centred_contact_rise(sd.wheel, float(out[i0 * NFIELD + F_LAT_WHEEL]))
            if rise > FLANGE_CONTACT_RISE:
                raise NoContactError(
                    f"{side} wheel: the centred wheelset touches on its flange, {rise * 1e3:.1f} mm above the tread "
                    f"datum (contact angle {out[i0 * NFIELD + F_ANGLE]:.2f} rad; a tread or flange-root contact "
                    f"stands less than {FLANGE_CONTACT_RISE * 1e3:.0f} mm above it): the flange is on the rail "
                    "head or against the gauge face, a non-physical gauge / flange-back / profile combination"
                )
            sd.geo[9] = -float(out[i0 * NFIELD + F_GAP])  # refined minimum -> min gap(0) = 0

    def where(self, side: str) -> str:
        """'<side> wheel <wheel source> on rail <rail source>' for messages (both sides for 'both')."""
        if side == "both":
            return f"{self.where('left')} and {self.where('right')}"
        sd = self._sides[side]
        return f"{side} wheel {sd.wheel.source!r} on rail {sd.rail.source!r}"

    def check_yaw(self, side: str, yaw: float, limit: float = YAW_LIMIT) -> None:
        """ContactInputError naming wheel, rail and side unless yaw is finite and |yaw| <= limit [rad]."""
        if not math.isfinite(yaw):
            raise ContactInputError(f"{self.where(side)}: yaw must be finite; got {yaw!r}")
        if abs(yaw) > limit:
            raise ContactInputError(f"{self.where(side)}: yaw = {yaw * 1e3:.3f} mrad is outside the range "
                                    f"[{-limit * 1e3:.1f}, {limit * 1e3:.1f}] mrad of the lowest-point search")

    def side_arrays(self, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                              np.ndarray, np.ndarray, np.ndarray]:
        """Flat arrays of one side for :func:`contact_search_kernel`:
        (w_lat, w_h, w_kap, r_lat, r_h, r_ang, r_kap, geo)."""
        sd = self._sides[side]
        return (sd.wheel.lateral, sd.wheel.height, sd.wheel.curvature, sd.rail.lateral, sd.rail.height,
                sd.rail.angle, sd.rail.curvature, sd.geo)

    def search(self, side: str, y: float = 0.0, z: float = 0.0, roll: float = 0.0, yaw: float = 0.0,
               rail_lateral: float = 0.0,
               rail_vertical: float = 0.0, rail_roll: float = 0.0, max_points: int = 3, window: float = 1e-3,
               prominence: float = 1e-7) -> dict:
        """Online contact search for one wheel (Python convenience around the kernel); dict of arrays."""
        if side not in ("left", "right"):
            raise ContactInputError(f"side must be 'left' or 'right'; got {side!r}")
        for name, v in (("y", y), ("z", z), ("roll", roll), ("yaw", yaw), ("rail_lateral", rail_lateral),
                        ("rail_vertical", rail_vertical), ("rail_roll", rail_roll)):
            check_finite(name, v, f"WheelsetTrack.search, {self.where(side)}")
        out = np.zeros(max_points * NFIELD)
        self.check_yaw(side, float(yaw))
        n, gmin = contact_search_kernel(1.0 if side == "right" else -1.0, float(y), float(z), float(roll), float(yaw),
                                        float(rail_lateral), float(rail_vertical), float(rail_roll),
                                        *self.side_arrays(side), int(max_points), float(window), float(prominence),
                                        out)
        pts = out.reshape(max_points, NFIELD)[:n]
        return {name: pts[:, j].copy() for j, name in enumerate(FIELD_NAMES)}


@dataclass(frozen=True)
class RigidContactTable:
    """Rigid wheelset on rigid rails over y with the equilibrium roll solved (SI).

    Attributes
    ----------
    y : (n,)  lateral shifts [m] (positive to the right)
    roll : (n,)  equilibrium roll [rad] (positive lowers the right wheel)
    vertical : (n,)  axle rise above the right wheel's reference height [m] (Z up)
    left, right : (n, K, NFIELD)  contact points per wheel (FIELD_NAMES; gap relative
        to touching, so the lowest point of each wheel has gap 0)
    n_points_left, n_points_right : (n,)  points with gap <= contact_tolerance
    rolling_radius_left/right, contact_angle_left/right, contact_lateral_rail_left/right,
    contact_lateral_wheel_left/right : (n,)  of the lowest point of each wheel
    delta_r : (n,)  r_right − r_left [m]
    valid : (n,) bool  shifts inside the contiguous range around y = 0 where both wheels
        touch (outside it, e.g. a narrow worn wheel running off the rail head, the
        per-wheel values are NaN and the point arrays zero)
    """

    y: np.ndarray
    roll: np.ndarray
    vertical: np.ndarray
    left: np.ndarray
    right: np.ndarray
    n_points_left: np.ndarray
    n_points_right: np.ndarray
    contact_tolerance: float
    valid: np.ndarray
    yaw: float = 0.0

    def _primary(self, arr, f):
        gaps = np.where(arr[:, :, F_VALID] > 0.5, arr[:, :, F_GAP], np.inf)
        k = np.argmin(gaps, axis=1)
        vals = arr[np.arange(arr.shape[0]), k, f].copy()
        vals[~self.valid] = np.nan
        return vals

    @property
    def rolling_radius_left(self):
        return self._primary(self.left, F_RADIUS)

    @property
    def rolling_radius_right(self):
        return self._primary(self.right, F_RADIUS)

    @property
    def contact_angle_left(self):
        return self._primary(self.left, F_ANGLE)

    @property
    def contact_angle_right(self):
        return self._primary(self.right, F_ANGLE)

    @property
    def contact_lateral_rail_left(self):
        return self._primary(self.left, F_LAT_RAIL)

    @property
    def contact_lateral_rail_right(self):
        return self._primary(self.right, F_LAT_RAIL)

    @property
    def contact_lateral_wheel_left(self):
        return self._primary(self.left, F_LAT_WHEEL)

    @property
    def contact_lateral_wheel_right(self):
        return self._primary(self.right, F_LAT_WHEEL)

    @property
    def delta_r(self):
        return self.rolling_radius_right - self.rolling_radius_left

    def contact_points(self, side: str, i: int) -> np.ndarray:
        """(n, NFIELD) points of one wheel at row i that touch (gap <= contact_tolerance), by rail lateral."""
        arr = (self.right if side == "right" else self.left)[i]
        keep = (arr[:, F_VALID] > 0.5) & (arr[:, F_GAP] <= self.contact_tolerance)
        return arr[keep] if self.valid[i] else arr[:0]


def _shift_grid(y_max: float, step: float) -> np.ndarray:
    n = int(round(y_max / step))
    return np.arange(-n, n + 1, dtype=np.float64) * step


def rigid_contact_table(track: WheelsetTrack, y_max: float = 0.015, step: float = 1e-4, max_points: int = 3,
                        contact_tolerance: float = 1e-5, window: float = 1e-3, prominence: float = 1e-7,
                        yaw: float = 0.0) -> RigidContactTable:
    """Rigid-wheelset contact table over y ∈ [−y_max, y_max] at yaw ``yaw`` with the equilibrium roll.

    Parameters
    ----------
    track : WheelsetTrack
    y_max : float  half range of the lateral shift [m]
    step : float  lateral shift step [m]
    max_points : int  K, contact points kept per wheel
    contact_tolerance : float  a point counts as in contact when its gap <= this [m]
    window, prominence : float  candidate window above the min gap, merge depth [m]

    Returns
    -------
    RigidContactTable

    Notes
    -----
    For each y the roll φ is found by Newton iteration on g_R(φ) − g_L(φ) = 0 (min
    vertical gaps of both wheels equal), with the slope −(Y_R − Y_L) from the
    contact lever arms (envelope theorem); the wheelset is then lowered until both
    touch. Grid y = i·step is exactly symmetric, and each side is computed in its own
    mirrored frame, so a symmetric pair gives Δr(−y) = −Δr(y) exactly.
    """
    check_finite("y_max", y_max, "rigid_contact_table")
    track.check_yaw("both", float(yaw))
    if not (0 < y_max <= 0.03) or not (1e-6 <= step <= y_max):
        raise ContactInputError(f"y_max must be in (0, 30] mm and step in [0.001 mm, y_max]; got {y_max}, {step}")
    ys = _shift_grid(y_max, step)
    r = track._sides["right"]
    lft = track._sides["left"]
    res_r = np.zeros((ys.size, max_points * NFIELD))
    res_l = np.zeros((ys.size, max_points * NFIELD))
    scal = np.zeros((ys.size, 7))
    _rigid_table_kernel(ys, float(yaw), r.wheel.lateral, r.wheel.height, r.wheel.curvature, r.rail.lateral, r.rail.height,
                        r.rail.angle, r.rail.curvature, r.geo,
                        lft.wheel.lateral, lft.wheel.height, lft.wheel.curvature, lft.rail.lateral, lft.rail.height,
                        lft.rail.angle, lft.rail.curvature, lft.geo,
                        max_points, window, prominence, 1e-11, 80, res_r, res_l, scal)
    found = (scal[:, 2] > 0) & (scal[:, 3] > 0)
    i0 = ys.size // 2
    if not found[i0]:
        raise NoContactError("no wheel-rail contact found at y = 0; check the profiles, gauge and flange back")
    # valid: the contiguous range of shifts around y = 0 where both wheels have a contact
    valid = np.zeros(ys.size, dtype=bool)
    lo = i0
    while lo > 0 and found[lo - 1]:
        lo -= 1
    hi = i0
    while hi < ys.size - 1 and found[hi + 1]:
        hi += 1
    valid[lo:hi + 1] = True
    res_r[~valid] = 0.0
    res_l[~valid] = 0.0
    scal[~valid, 0:2] = np.nan
    left = res_l.reshape(ys.size, max_points, NFIELD)
    right = res_r.reshape(ys.size, max_points, NFIELD)
    nl = np.sum((left[:, :, F_VALID] > 0.5) & (left[:, :, F_GAP] <= contact_tolerance), axis=1)
    nr = np.sum((right[:, :, F_VALID] > 0.5) & (right[:, :, F_GAP] <= contact_tolerance), axis=1)
    vertical = scal[:, 1] - r.geo[9]
    return RigidContactTable(ys, scal[:, 0].copy(), vertical, left, right, nl, nr, contact_tolerance, valid,
                             float(yaw))


@dataclass(frozen=True)
class WheelRailTable:
    """Per-wheel contact table of docs/nomenclature.md (zero roll, reference axle height).

    Attributes
    ----------
    side : 'left' | 'right'
    y : (ny,)  wheelset lateral shift grid [m] (positive to the right)
    points : (ny, K, NFIELD)  per slot: FIELD_NAMES (valid, gap [m], rolling_radius [m],
        contact_angle [rad], lateral_wheel [m], lateral_rail [m], curvature_sum_a,
        curvature_sum_b [1/m], lateral_track [m], height_track [m])
    arrays : (header, data)  flat float64 arrays for :func:`wheel_rail_table_interpolate`
    """

    side: str
    y: np.ndarray
    points: np.ndarray

    @property
    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        ny, kk, nf = self.points.shape
        header = np.array([self.y[0], self.y[1] - self.y[0], float(ny), float(kk), float(nf)])
        return header, np.ascontiguousarray(self.points.reshape(-1))

    def interpolate(self, y: float) -> dict:
        """Per-slot values at y (Python convenience around the compiled kernel)."""
        header, data = self.arrays
        out = np.zeros(self.points.shape[1] * NFIELD)
        wheel_rail_table_interpolate(header, data, float(y), out)
        pts = out.reshape(-1, NFIELD)
        return {name: pts[:, j].copy() for j, name in enumerate(FIELD_NAMES)}


def _assign_slots(pts: np.ndarray, last: np.ndarray, kslots: int, max_jump: float) -> dict:
    """Map point index → slot: nearest previous slot by lateral_rail within max_jump, else a free slot."""
    n = pts.shape[0]
    free = list(range(kslots))
    assigned: dict[int, int] = {}
    pairs = []
    for p in range(n):
        for sl in range(kslots):
            if np.isfinite(last[sl]):
                pairs.append((abs(pts[p, F_LAT_RAIL] - last[sl]), p, sl))
    pairs.sort()
    for d, p, sl in pairs:
        if d > max_jump or p in assigned or sl not in free:
            continue
        assigned[p] = sl
        free.remove(sl)
    for p in range(n):
        if p in assigned or not free:
            continue
        assigned[p] = free.pop(0)
    return assigned


def _track_slots(raw: np.ndarray, nres: np.ndarray, kslots: int, max_jump: float,
                 first_last: np.ndarray | None = None) -> np.ndarray:
    """Assign the contact points at successive y to slots by continuity of lateral_rail
    (:func:`_assign_slots` at every y, compiled)."""
    last = np.full(kslots, np.nan) if first_last is None else np.array(first_last, dtype=float)
    return _track_slots_kernel(np.ascontiguousarray(raw, dtype=np.float64), np.asarray(nres, dtype=np.int64),
                               int(kslots), float(max_jump), last)


@njit(cache=True)
def _track_slots_kernel(raw, nres, kslots, max_jump, last):
    # Element loops and a hand-written stable sort rather than slice copies and
    # np.argsort(kind="mergesort"): a slice assignment compiles numba's shape-mismatch error
    # formatting (str, f-strings) and the argsort its merge sort, ~3 s of first compile together.
    ny, _, nf = raw.shape
    out = np.zeros((ny, kslots, nf))
    for i in range(ny):
        n = nres[i]
        # candidate (point, slot) pairs by rail-position distance; a stable sort keeps equal
        # distances in (point, slot) order, as _assign_slots's sort of (d, p, sl) tuples
        d = np.empty(n * kslots)
        pp = np.empty(n * kslots, np.int64)
        ss = np.empty(n * kslots, np.int64)
        m = 0
        for p in range(n):
            for sl in range(kslots):
                if np.isfinite(last[sl]):
                    d[m] = abs(raw[i, p, F_LAT_RAIL] - last[sl])
                    pp[m] = p
                    ss[m] = sl
                    m += 1
        order = _stable_argsort(d, m)
        assigned = np.empty(n, np.int64)
        for p in range(n):
            assigned[p] = -1
        free = np.empty(kslots, np.bool_)
        for sl in range(kslots):
            free[sl] = True
        for q in order:
            if d[q] > max_jump or assigned[pp[q]] >= 0 or not free[ss[q]]:
                continue
            assigned[pp[q]] = ss[q]
            free[ss[q]] = False
        for p in range(n):
            if assigned[p] >= 0:
                continue
            for sl in range(kslots):
                if free[sl]:
                    assigned[p] = sl
                    free[sl] = False
                    break
        for sl in range(kslots):
            last[sl] = np.nan
        for p in range(n):
            sl = assigned[p]
            if sl >= 0:
                for f in range(nf):
                    out[i, sl, f] = raw[i, p, f]
                last[sl] = raw[i, p, F_LAT_RAIL]
    return out


# inlined: no library of its own (type inference meets the call first with a literal count, m = 0,
# and would compile that specialisation too)
@njit(cache=True, inline="always")
def _stable_argsort(d, m):
    """Indices that sort d[:m] ascending, equal values in index order, NaN last: the order of
    np.argsort(d[:m], kind="mergesort") (insertion sort; m is a few dozen pairs)."""
    order = np.empty(m, np.int64)
    for k in range(m):
        key = d[k]
        j = k
        # move k before every earlier element it is strictly less than (NaN is greater than all)
        while j > 0 and (key < d[order[j - 1]] or (np.isnan(d[order[j - 1]]) and not np.isnan(key))):
            order[j] = order[j - 1]
            j -= 1
        order[j] = k
    return order


# The kernel works in the side's local frame (y and ψ times +1 on the right, −1 on the left) and
# each node of a table is searched on its own, so a wheel on a rail gives the same raw table on
# either side of a wheelset, mirrored in y and ψ: a wheel running a section one way is on the
# left rail and the other way on the right. Raw tables are kept by (prepared wheel, prepared
# rail, local frame, local grid, |ψ|), on the local grid in ascending order, for the other side and
# the other direction to reuse, the oldest dropped first: 720 tables of the default grid (301
# shifts, 3 points) are about 64 MB a process, 80 worn wheel–rail pairs of 9 |ψ| rows.
# At zero roll and the reference axle height a yaw of −ψ is the mirror image of +ψ in the
# longitudinal direction (the wheel is a surface of revolution about its axle, the rail is
# prismatic): every point is the same but for the sign of its longitudinal position and lead.
# So only |ψ| is searched (the kernel's −ψ results equal the mirrored +ψ ones bit for bit:
# tests/physics/contact/test_yaw_points.py).
_RAW_TABLES: OrderedDict = OrderedDict()
_RAW_TABLES_MAX = 720


def _raw_wheel_table(track, side, ys, psi, max_points, window, prominence):
    sd = track._sides[side]
    s = 1.0 if side == "right" else -1.0
    local = s * np.asarray(ys, dtype=np.float64)
    flip = local.size > 1 and local[0] > local[-1]
    grid = np.ascontiguousarray(local[::-1] if flip else local) + 0.0  # −0.0 → 0.0: one key per grid
    psi_local = float(s * psi)
    key = (id(sd.wheel), id(sd.rail), sd.geo.tobytes(), grid.tobytes(), abs(psi_local), int(max_points),
           float(window), float(prominence))
    hit = _RAW_TABLES.get(key)
    # the entry holds its prepared profiles, so their ids stay theirs while it is kept
    if hit is not None and hit[0] is sd.wheel and hit[1] is sd.rail:
        _RAW_TABLES.move_to_end(key)
        res, nres = hit[2], hit[3]
    else:
        res = np.zeros((grid.size, max_points * NFIELD))
        nres = np.zeros(grid.size, dtype=np.int64)
        _wheel_table_kernel(grid, abs(psi_local), sd.wheel.lateral, sd.wheel.height, sd.wheel.curvature, sd.rail.lateral,
                            sd.rail.height, sd.rail.angle, sd.rail.curvature, sd.geo, max_points, window, prominence,
                            res, nres)
        _RAW_TABLES[key] = (sd.wheel, sd.rail, res, nres)
        while len(_RAW_TABLES) > _RAW_TABLES_MAX:
            _RAW_TABLES.popitem(last=False)
    if flip:
        res, nres = res[::-1], nres[::-1]
    raw = res.reshape(grid.size, max_points, NFIELD).copy()  # the caller's: the kept table stays
    nres = nres.copy()
    if psi_local < 0.0:  # the mirror image of the |ψ| search (+ 0.0: no −0.0 from empty slots)
        raw[:, :, F_X_TRACK] = -raw[:, :, F_X_TRACK] + 0.0
        raw[:, :, F_LEAD] = -raw[:, :, F_LEAD] + 0.0
    if s < 0:
        raw[:, :, F_Y_TRACK] *= -1.0
    return raw, nres


def wheel_rail_table(track: WheelsetTrack, side: str, y_max: float = 0.015, step: float = 1e-4,
                     max_points: int = 3, window: float = 2e-3, prominence: float = 1e-7,
                     max_jump: float = 1e-3, yaw: float = 0.0) -> WheelRailTable:
    """Per-wheel :class:`WheelRailTable` over y (zero roll, reference axle height, fixed yaw).

    Parameters
    ----------
    track : WheelsetTrack
    side : 'left' | 'right'
    y_max, step : float  grid y = i·step, |y| <= y_max [m]
    max_points : int  K slots per y
    window : float  keep minima with gap <= min gap + window [m]
    prominence : float  merge minima separated by less than this [m]
    max_jump : float  a point continues a slot if its rail position moved < this [m]
    yaw : float  wheelset yaw [rad] (lowest-point method), default 0

    Notes
    -----
    The gap of each point is the vertical separation at the reference axle height of
    this wheel (at y = 0, zero yaw, the wheel just touches: min gap = 0). Points are
    assigned to slots by continuity of their rail lateral position between successive
    y, so the compiled interpolation never blends two different contact points.
    """
    if side not in ("left", "right"):
        raise ContactInputError(f"side must be 'left' or 'right'; got {side!r}")
    track.check_yaw(side, float(yaw))
    ys = _shift_grid(y_max, step)
    raw, nres = _raw_wheel_table(track, side, ys, float(yaw), max_points, window, prominence)
    pts = _track_slots(raw, nres, max_points, max_jump)
    return WheelRailTable(side, ys, pts)


@dataclass(frozen=True)
class WheelRailYawTable:
    """Per-wheel contact table over lateral shift y and yaw ψ (zero roll, reference axle height).

    Attributes
    ----------
    side : 'left' | 'right'
    y : (ny,) [m];  yaw : (npsi,) [rad] (uniform grids)
    points : (npsi, ny, K, NFIELD)  fields FIELD_NAMES. Each slot holds one physical contact
        point (a branch followed by continuity of its rail position along y and ψ), and two
        branches that occur in one grid cell never share a slot, so the bilinear
        interpolation never blends two different points. K may exceed the points per node.
    wheel, rail : str  profile sources (for messages)
    arrays : (header, data) for :func:`wheel_rail_table_interpolate_yaw`
    """

    side: str
    y: np.ndarray
    yaw: np.ndarray
    points: np.ndarray
    wheel: str = ""
    rail: str = ""

    @property
    def arrays(self) -> tuple[np.ndarray, np.ndarray]:
        npsi, ny, kk, nf = self.points.shape
        dpsi = self.yaw[1] - self.yaw[0] if npsi > 1 else 1.0
        header = np.array([self.y[0], self.y[1] - self.y[0], float(ny), float(kk), float(nf),
                           self.yaw[0], dpsi, float(npsi)])
        return header, np.ascontiguousarray(self.points.reshape(-1))

    def check_range(self, y: float, yaw: float) -> None:
        """ContactInputError unless (y, yaw) is finite and inside the table."""
        where = f"{self.side} wheel {self.wheel!r} on rail {self.rail!r}"
        if not (math.isfinite(y) and math.isfinite(yaw)):
            raise ContactInputError(f"{where}: y and yaw must be finite; got y={y!r}, yaw={yaw!r}")
        tol = 1e-12
        if not (self.y[0] - tol <= y <= self.y[-1] + tol):
            raise ContactInputError(f"{where}: y = {y * 1e3:.3f} mm is outside the table's range "
                                    f"[{self.y[0] * 1e3:.3f}, {self.y[-1] * 1e3:.3f}] mm")
        if not (self.yaw[0] - tol <= yaw <= self.yaw[-1] + tol):
            raise ContactInputError(f"{where}: yaw = {yaw * 1e3:.3f} mrad is outside the table's range "
                                    f"[{self.yaw[0] * 1e3:.3f}, {self.yaw[-1] * 1e3:.3f}] mrad")

    def interpolate(self, y: float, yaw: float) -> dict:
        """Per-slot values at (y, yaw) (checked Python entry around the compiled kernel)."""
        self.check_range(float(y), float(yaw))
        header, data = self.arrays
        out = np.zeros(self.points.shape[2] * NFIELD)
        wheel_rail_table_interpolate_yaw(header, data, float(y), float(yaw), out)
        pts = out.reshape(-1, NFIELD)
        return {name: pts[:, j].copy() for j, name in enumerate(FIELD_NAMES)}

    def points_at(self, y: float, yaw: float, z: float = 0.0) -> np.ndarray:
        """(n, NFIELD) valid points at (y, yaw), axle lowered by z [m] (gap − z), by rail lateral."""
        d = self.interpolate(y, yaw)
        arr = np.stack([d[name] for name in FIELD_NAMES], axis=1)
        arr = arr[arr[:, F_VALID] > 0.5]
        arr[:, F_GAP] -= z
        return arr[np.argsort(arr[:, F_LAT_RAIL], kind="stable")]


def _label_branches(raw: np.ndarray, nres: np.ndarray, max_jump: float, separation: int = 1) -> np.ndarray:
    """Slots for the contact points of a (ψ, y) grid: one branch per slot, no blending.

    raw : (npsi, ny, K, NFIELD) points per node (the first nres[j, i] valid);  nres : (npsi, ny)

    Points of neighbouring nodes (along y or ψ) are joined into branches (:func:`_join_branches`).
    Branches meeting in one grid cell (nodes at most one step apart in y and ψ; ``separation``
    steps, to keep extended branches apart) then get different slots (:func:`_colour_branches`),
    so slot k at the four corners of a cell is either the same physical point or invalid at some
    corner.
    """
    node_of, branch = _join_branches(raw, nres, max_jump)
    footprint: dict[int, set[tuple[int, int]]] = {}
    for k, (j, i, _p) in enumerate(node_of):
        footprint.setdefault(int(branch[k]), set()).add((j, i))
    slot = _colour_branches(footprint, separation)
    kslots = max(slot.values()) + 1 if slot else 1
    npsi, ny, _kraw, nf = raw.shape
    pts = np.zeros((npsi, ny, kslots, nf))
    for k, (j, i, p) in enumerate(node_of):
        pts[j, i, slot[int(branch[k])]] = raw[j, i, p]
    return pts


def _join_branches(raw: np.ndarray, nres: np.ndarray, max_jump: float) -> tuple[list[tuple[int, int, int]], np.ndarray]:
    """The points (j, i, p) of a (ψ, y) grid and their branch ids.

    Points of neighbouring nodes (along y or ψ) are joined, closest rail positions first, when
    their rail lateral positions differ by at most ``max_jump`` and the join does not put two
    points of one node into one branch.
    """
    npsi, ny, kraw, _nf = raw.shape
    ids = -np.ones((npsi, ny, kraw), dtype=np.int64)
    node_of: list[tuple[int, int, int]] = []
    for j in range(npsi):
        for i in range(ny):
            for p in range(int(nres[j, i])):
                ids[j, i, p] = len(node_of)
                node_of.append((j, i, p))
    links = []
    for j in range(npsi):
        for i in range(ny):
            for jj, ii in ((j, i + 1), (j + 1, i)):
                if jj >= npsi or ii >= ny:
                    continue
                for p in range(int(nres[j, i])):
                    for q in range(int(nres[jj, ii])):
                        d = abs(raw[j, i, p, F_LAT_RAIL] - raw[jj, ii, q, F_LAT_RAIL])
                        if d <= max_jump:
                            links.append((d, int(ids[j, i, p]), int(ids[jj, ii, q])))
    links.sort()
    parent = list(range(len(node_of)))
    members = {k: {node_of[k][:2]} for k in range(len(node_of))}

    def find(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for _d, a, b in links:
        ra, rb = find(a), find(b)
        if ra == rb or not members[ra].isdisjoint(members[rb]):
            continue
        if len(members[ra]) < len(members[rb]):
            ra, rb = rb, ra
        parent[rb] = ra
        members[ra] |= members.pop(rb)
    return node_of, np.array([find(k) for k in range(len(node_of))], dtype=np.int64)


def _colour_branches(footprint: dict[int, set[tuple[int, int]]], separation: int = 1,
                     mirror: tuple[int, int] | None = None) -> dict[int, int]:
    """A slot per branch such that branches with nodes at most ``separation`` grid steps apart (in y
    and ψ) differ (greedy colouring, largest footprint first, then by first node). footprint: branch ->
    its (j, i) nodes. ``mirror`` = (npsi, ny): nodes counted from the grid's far corner (the left
    wheel's table, so that it gets the slots of the mirrored right wheel's)."""
    at_node: dict[tuple[int, int], list[int]] = {}
    for b, nodes in footprint.items():
        for n in nodes:
            at_node.setdefault(n, []).append(b)
    conflicts: dict[int, set[int]] = {b: set() for b in footprint}
    span = range(-separation, separation + 1)
    for (j, i), here in at_node.items():
        near = [b for dj in span for di in span for b in at_node.get((j + dj, i + di), ())]
        for a in here:
            conflicts[a].update(b for b in near if b != a)
    def first(b: int) -> tuple[int, int]:
        if mirror is None:
            return min(footprint[b])
        return min((mirror[0] - 1 - j, mirror[1] - 1 - i) for j, i in footprint[b])

    order = sorted(conflicts, key=lambda b: (-len(footprint[b]), first(b)))
    slot: dict[int, int] = {}
    for b in order:
        taken = {slot[c] for c in conflicts[b] if c in slot}
        k = 0
        while k in taken:
            k += 1
        slot[b] = k
    return slot


def _no_contact_message(track: WheelsetTrack, side: str, ys: np.ndarray, psis: np.ndarray,
                        missing: np.ndarray) -> str:
    sd = track._sides[side]
    jj, ii = np.nonzero(missing)
    j = int(jj[0])
    bad = ys[ii[jj == j]]
    return (f"{side} wheel {sd.wheel.source!r} on rail {sd.rail.source!r}: the profiles do not touch at yaw "
            f"{psis[j] * 1e3:.2f} mrad for y in [{bad.min() * 1e3:.2f}, {bad.max() * 1e3:.2f}] mm "
            f"({int(missing.sum())} of {missing.size} table nodes without contact, table y range "
            f"[{ys[0] * 1e3:.2f}, {ys[-1] * 1e3:.2f}] mm, yaw range [{psis[0] * 1e3:.2f}, {psis[-1] * 1e3:.2f}] "
            "mrad); reduce y_max or check the profiles, gauge and flange-back distance")


def wheel_rail_yaw_table(track: WheelsetTrack, side: str, y_max: float = 0.015, step: float = 1e-4,
                         yaw_max: float = 0.02, yaw_step: float = 0.005, max_points: int = 3,
                         window: float = 2e-3, prominence: float = 1e-7, max_jump: float = 1e-3
                         ) -> WheelRailYawTable:
    """Per-wheel contact table over y and yaw ψ ∈ [−yaw_max, yaw_max] (lowest-point method).

    Parameters
    ----------
    track : WheelsetTrack;  side : 'left' | 'right'
    y_max, step : float  grid y = i·step, |y| <= y_max [m]
    yaw_max, yaw_step : float  grid ψ = j·yaw_step, |ψ| <= yaw_max [rad]
    max_points : int  contact points searched per node (tread, flange root, flange)
    window, prominence : float  as :func:`contact_search_kernel` [m]
    max_jump : float  a point continues a branch if its rail position moves <= this [m]

    Raises
    ------
    NoContactError  (a ContactInputError) naming wheel, rail, side and the (y, ψ) range where
        the profiles do not touch.

    Notes
    -----
    Each node is the online search (:func:`contact_search_kernel`) at zero roll and the
    reference axle height, so at the nodes table and search agree exactly. Yaw enters through
    the lowest-point envelope of the yawed wheel (``_place_wheel_local``): the contact moves
    longitudinally (``longitudinal_track``; ahead of the axle plane: ``lead``). Slots follow physical
    points (:func:`_label_branches`).
    """
    if side not in ("left", "right"):
        raise ContactInputError(f"side must be 'left' or 'right'; got {side!r}")
    check_finite("yaw_max", yaw_max, "wheel_rail_yaw_table")
    check_finite("yaw_step", yaw_step, "wheel_rail_yaw_table")
    if not (0 < yaw_max <= YAW_LIMIT) or not (0 < yaw_step <= yaw_max):
        raise ContactInputError(f"{track.where(side)}: yaw_max must be in (0, {YAW_LIMIT * 1e3:.0f}] mrad and yaw_step "
                                "in (0, yaw_max]; "
                                f"got {yaw_max * 1e3:.3f}, {yaw_step * 1e3:.3f} mrad")
    check_finite("y_max", y_max, "wheel_rail_yaw_table")
    if not (0 < y_max <= 0.03) or not (1e-6 <= step <= y_max):
        raise ContactInputError(f"y_max must be in (0, 30] mm and step in [0.001 mm, y_max]; got "
                                f"{y_max * 1e3:.3f}, {step * 1e3:.3f} mm")
    ys = _shift_grid(y_max, step)
    psis = _shift_grid(yaw_max, yaw_step)
    raw = np.zeros((psis.size, ys.size, max_points, NFIELD))
    nres = np.zeros((psis.size, ys.size), dtype=np.int64)
    for j, p in enumerate(psis):
        raw[j], nres[j] = _raw_wheel_table(track, side, ys, float(p), max_points, window, prominence)
    if np.any(nres == 0):
        raise NoContactError(_no_contact_message(track, side, ys, psis, nres == 0))
    pts = _label_branches(raw, nres, max_jump)
    sd = track._sides[side]
    return WheelRailYawTable(side, ys, psis, pts, sd.wheel.source, sd.rail.source)


@njit(cache=True)
def wheel_rail_table_interpolate_yaw(header, data, y, yaw, out):
    """Bilinear interpolation of a :class:`WheelRailYawTable` at (y, yaw) (compiled).

    Parameters
    ----------
    header : float64[8]  [y0, dy, ny, K, nfield, yaw0, dyaw, nyaw]
    data : float64[nyaw*ny*K*nfield], index (((j*ny + i)*K) + k)*nfield + f
    y : float [m];  yaw : float [rad]  (both clamped to the table range; NaN → none valid)
    out : float64[K*nfield]

    Returns
    -------
    int  number of valid slots

    Notes
    -----
    Bilinear where the slot is valid at all four corners. Otherwise the point exists if its
    slot is valid at the nearest corner, with the bilinear weights renormalised over the
    corners where it is valid; else the slot is invalid. A slot holds one physical point
    (:func:`_label_branches`), so two different points are never blended.
    """
    y0 = header[0]
    dy = header[1]
    ny = int(header[2])
    kk = int(header[3])
    nf = int(header[4])
    p0 = header[5]
    dp = header[6]
    npsi = int(header[7])
    for j in range(kk * nf):
        out[j] = 0.0
    if not (y == y) or not (yaw == yaw):
        return 0
    i, t = table_node(y, y0, dy, ny)
    if npsi > 1:
        jj, u = table_node(yaw, p0, dp, npsi)
        j1 = jj + 1
    else:
        jj = 0
        j1 = 0
        u = 0.0
    nvalid = 0
    for k in range(kk):
        o00 = ((jj * ny + i) * kk + k) * nf
        o01 = ((jj * ny + i + 1) * kk + k) * nf
        o10 = ((j1 * ny + i) * kk + k) * nf
        o11 = ((j1 * ny + i + 1) * kk + k) * nf
        v00 = data[o00] > 0.5
        v01 = data[o01] > 0.5
        v10 = data[o10] > 0.5
        v11 = data[o11] > 0.5
        ob = k * nf
        if v00 and v01 and v10 and v11:
            w00 = (1.0 - u) * (1.0 - t)
            w01 = (1.0 - u) * t
            w10 = u * (1.0 - t)
            w11 = u * t
            for f in range(nf):
                out[ob + f] = w00 * data[o00 + f] + w01 * data[o01 + f] + w10 * data[o10 + f] + w11 * data[o11 + f]
            nvalid += 1
            continue
        # the point exists when the slot is valid at the nearest corner; its values then blend
        # the corners where it is valid (bilinear weights renormalised over them)
        oc = o00
        if t >= 0.5 and u < 0.5:
            oc = o01
        elif t < 0.5 and u >= 0.5:
            oc = o10
        elif t >= 0.5 and u >= 0.5:
            oc = o11
        if data[oc] > 0.5:
            w00 = (1.0 - u) * (1.0 - t) if v00 else 0.0
            w01 = (1.0 - u) * t if v01 else 0.0
            w10 = u * (1.0 - t) if v10 else 0.0
            w11 = u * t if v11 else 0.0
            wsum = w00 + w01 + w10 + w11
            if wsum <= 0.0:  # at the nearest corner itself with zero weight (t or u exactly 0/1)
                for f in range(nf):
                    out[ob + f] = data[oc + f]
            else:
                inv = 1.0 / wsum
                for f in range(nf):
                    acc = 0.0
                    if v00:
                        acc += w00 * data[o00 + f]
                    if v01:
                        acc += w01 * data[o01 + f]
                    if v10:
                        acc += w10 * data[o10 + f]
                    if v11:
                        acc += w11 * data[o11 + f]
                    out[ob + f] = acc * inv
            out[ob] = 1.0
            nvalid += 1
    return nvalid
