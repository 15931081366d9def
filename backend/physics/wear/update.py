"""Profile update: smoothing of the wear depth, normal offset of the profile, volume balance.

The wear depth distribution on the profile nodes (depth along the inward normal, [m],
function of the arc length s) is

1. smoothed by a conservative Gaussian of standard deviation ``smoothing_length``
   (default 1 mm; each node's worn area ``depth_i · w_i`` is redistributed over its
   neighbours with weights that sum to one, so ∫ depth ds is preserved to round-off);
2. applied by moving each node along its inward normal by its depth (the nodes follow the
   surface, so a worn flange face that grows steep stays resolved); a single-valued
   profile (strictly increasing lateral, as the profiles package's ``Profile``) stays
   single-valued — where nodes would move behind their neighbours (a steep face worn deeper
   below than above: an undercut) the run takes its mean lateral (``curves.monotone_lateral``),
   so the face becomes vertical there and keeps the run's worn area;
3. the area enclosed between the old polyline and its offset (before step 2 makes it
   single-valued) is brought onto ∫ depth ds (the normal offset of a curved profile removes
   ∫ d ds − ½ ∫ κ d² ds: the applied depth is rescaled, at most 4 times, until the two agree
   within 1e-4);
4. checked: the area enclosed between the old and the new polyline must equal ∫ depth ds,
   and that area times the circumference (wheel) or per passage (rail) must equal the worn
   volume the wear law produced (``volume_balance``) — within 1 %.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from . import curves
from .patch import node_widths

DEFAULT_SMOOTHING_LENGTH = 1.0e-3  # m
BALANCE_TOLERANCE = 0.01  # relative


def smooth_depth(nodes_s: np.ndarray, depth: np.ndarray, smoothing_length: float = DEFAULT_SMOOTHING_LENGTH) -> np.ndarray:
    """Area-preserving Gaussian smoothing of a depth distribution on an arc-length grid.

    Parameters
    ----------
    nodes_s : (n,) array
        Arc length of the nodes [m], increasing.
    depth : (n,) array
        Wear depth at the nodes [m].
    smoothing_length : float
        Standard deviation σ of the Gaussian kernel [m]; 0 disables smoothing.

    Returns
    -------
    (n,) array
        Smoothed depth [m], with Σ depth_i w_i unchanged (w the node control widths).

    Notes
    -----
    new_j = Σ_i (depth_i w_i) K_ij / w_j with K_ij = G(s_j − s_i) w_j / Σ_k G(s_k − s_i) w_k,
    G(u) = exp(−u²/(2σ²)), truncated at 4σ.
    """
    s = np.asarray(nodes_s, dtype=float)
    d = np.asarray(depth, dtype=float)
    if smoothing_length <= 0 or not np.any(d):
        return d.copy()
    w = node_widths(s)
    return _smooth(np.ascontiguousarray(s), np.ascontiguousarray(d * w), np.ascontiguousarray(w),
                   float(smoothing_length)) / w


@njit(cache=True)
def _smooth(s, amount, w, sigma):
    n = s.size
    out = np.zeros(n)
    g = np.empty(n)
    lo = 0
    hi = 0
    for i in range(n):
        if amount[i] == 0.0:
            continue
        # the nodes within 4 sigma of node i: [lo, hi) (s increasing, so both only move on)
        while lo < n and s[lo] < s[i] - 4.0 * sigma:
            lo += 1
        if hi < lo:
            hi = lo
        while hi < n and s[hi] <= s[i] + 4.0 * sigma:
            hi += 1
        tot = 0.0
        for j in range(lo, hi):
            u = (s[j] - s[i]) / sigma
            g[j] = np.exp(-0.5 * u * u) * w[j]
            tot += g[j]
        if tot <= 0.0:
            out[i] += amount[i]
            continue
        for j in range(lo, hi):
            out[j] += amount[i] * g[j] / tot
    return out


def depth_area(nodes_s: np.ndarray, depth: np.ndarray) -> float:
    """∫ depth ds over the profile [m²] (node control widths)."""
    return float(np.sum(np.asarray(depth) * node_widths(np.asarray(nodes_s))))


@dataclass
class ProfileUpdate:
    """Result of applying one depth distribution to one profile."""

    profile: object
    depth: np.ndarray  # smoothed depth applied at the nodes [m]
    depth_area: float  # ∫ depth ds [m²]
    geometric_area: float  # area between old and new polylines [m²]
    curvature_rescale: float = 1.0  # applied depth / smoothed depth (curvature correction)

    @property
    def geometric_error(self) -> float:
        """Relative difference between the enclosed area and ∫ depth ds."""
        if self.depth_area == 0:
            return 0.0 if self.geometric_area == 0 else np.inf
        return abs(self.geometric_area - self.depth_area) / self.depth_area


def apply_depth(profile, depth: np.ndarray, smoothing_length: float = DEFAULT_SMOOTHING_LENGTH,
                kind: str = "wheel") -> ProfileUpdate:
    """Smooth ``depth`` [m] along the profile and move the profile inwards by it.

    Parameters
    ----------
    profile : profile-like
        Canonical wheel or rail profile [m].
    depth : (n,) array
        Wear depth along the inward normal at each node [m] (>= 0).
    smoothing_length : float
        σ of the area-preserving Gaussian [m].
    kind : {'wheel', 'rail'}
        Profile kind (for the returned curve type).
    """
    lat, hei = curves.as_arrays(profile)
    depth = np.asarray(depth, dtype=float)
    if depth.shape != lat.shape:
        raise ValueError(f"depth has {depth.shape} values, the profile {lat.size} nodes")
    if np.any(~np.isfinite(depth)):
        raise ValueError("wear depth contains NaN or infinite values")
    s = curves.arc_length(lat, hei)
    sm = np.maximum(smooth_depth(s, np.maximum(depth, 0.0), smoothing_length), 0.0)
    target = depth_area(s, sm)
    applied = sm
    for _ in range(4):
        new_lat, new_hei = curves.offset_by_depth(lat, hei, applied)
        # the offset itself, before it is made single-valued: the rescale corrects the curvature,
        # and only that (on the made single-valued curve, a steep face's pooled nodes would make
        # it multiply the depth of the nodes that can still move, up to ~150x on a vertical wall)
        area_geom = curves.area_between(lat, hei, new_lat, new_hei)
        if target <= 0 or area_geom <= 0 or abs(area_geom - target) <= 1e-4 * target:
            break
        # curvature makes a normal offset remove more (concave) or less (convex) than ∫ d ds:
        # rescale the applied depth so the profile change carries the worn area exactly
        applied = applied * (target / area_geom)
    if curves.is_single_valued(lat) and not curves.is_single_valued(new_lat):
        new_lat = curves.monotone_lateral(new_lat, new_hei)
        area_geom = curves.area_between(lat, hei, new_lat, new_hei)
    ratio = float(np.max(applied) / np.max(sm)) if np.max(sm) > 0 else 1.0
    return ProfileUpdate(curves.with_arrays(profile, new_lat, new_hei, kind), sm, target, area_geom, ratio)


def volume_balance(removed_volume: float, update: ProfileUpdate, circumference: float | None = None) -> float:
    """Relative error between the worn volume of the law and the profile change.

    Parameters
    ----------
    removed_volume : float
        Volume the wear law removed [m³] (wheel), or worn cross-section area [m²] (rail,
        ``circumference=None``).
    update : ProfileUpdate
        The applied update.
    circumference : float, optional
        2π r of the wheel [m]; the profile's worn area times it is the worn volume.

    Returns
    -------
    float
        |V_profile − V_law| / V_law (0 when both are 0).
    """
    geom = update.geometric_area * (circumference if circumference is not None else 1.0)
    if removed_volume == 0:
        return 0.0 if geom == 0 else np.inf
    return abs(geom - removed_volume) / abs(removed_volume)
