"""Profile curves as the wear model sees them: ordered (lateral, height) polylines [m].

Canonical frames (docs/nomenclature.md): a wheel profile runs from the flange back towards
the field side, height radial and positive towards the flange tip — the wheel material lies
*below* the curve; a rail profile has lateral positive towards the gauge side, height up —
the rail material lies below the curve too. Walking along the curve in its stored order
(increasing lateral overall), the material is on the right, so the inward unit normal is
``n_in = (t_y, −t_x)`` with ``t`` the unit tangent.

Any object with ``lateral`` and ``height`` attributes (the profiles helper's ``Profile``)
or a ``(lateral, height)`` pair is accepted; updated curves are returned in the input's
type when it is a dataclass (``dataclasses.replace``), else as :class:`Curve`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit


class ProfileInputError(ValueError):
    """A profile the wear model cannot use (too few points, NaNs, wrong shape)."""


@dataclass(frozen=True)
class Curve:
    """Minimal profile curve: ``lateral``, ``height`` [m], ``kind`` 'wheel' | 'rail'."""

    lateral: np.ndarray
    height: np.ndarray
    kind: str = "wheel"


def as_arrays(profile) -> tuple[np.ndarray, np.ndarray]:
    """(lateral, height) float arrays of a profile-like object [m]."""
    if hasattr(profile, "lateral") and hasattr(profile, "height"):
        lat, hei = profile.lateral, profile.height
    else:
        try:
            lat, hei = profile
        except (TypeError, ValueError) as exc:
            raise ProfileInputError("profile must have .lateral/.height or be a (lateral, height) pair") from exc
    lat = np.asarray(lat, dtype=float).ravel()
    hei = np.asarray(hei, dtype=float).ravel()
    if lat.shape != hei.shape or lat.size < 3:
        raise ProfileInputError(f"profile needs matching lateral/height arrays of >= 3 points, got {lat.shape}, {hei.shape}")
    if not (np.all(np.isfinite(lat)) and np.all(np.isfinite(hei))):
        raise ProfileInputError("profile contains NaN or infinite coordinates")
    return lat, hei


def with_arrays(profile, lateral: np.ndarray, height: np.ndarray, kind: str = "wheel"):
    """A copy of ``profile`` carrying new coordinates (same type when possible).

    For the profiles package's ``Profile`` the raw measured points kept in its metadata
    (``raw_lateral``/``raw_height``) no longer describe the curve and are dropped."""
    if dataclasses.is_dataclass(profile) and not isinstance(profile, type):
        changes: dict[str, Any] = {"lateral": np.asarray(lateral), "height": np.asarray(height)}
        meta = getattr(profile, "metadata", None)
        if isinstance(meta, dict):
            changes["metadata"] = {k: v for k, v in meta.items() if k not in ("raw_lateral", "raw_height")}
        try:
            return dataclasses.replace(profile, **changes)
        except (TypeError, ValueError):
            pass
    return Curve(np.asarray(lateral, dtype=float), np.asarray(height, dtype=float), getattr(profile, "kind", kind))


def to_profile(profile, kind: str):
    """The profiles package's ``Profile`` for a profile-like object (strictly increasing
    lateral required there)."""
    from backend.physics.profiles import Profile

    if isinstance(profile, Profile):
        return profile
    lat, hei = as_arrays(profile)
    return Profile(kind, lat, hei)


def is_single_valued(lateral: np.ndarray) -> bool:
    """True when ``lateral`` is strictly increasing (a height(lateral) curve)."""
    return bool(np.all(np.diff(lateral) > 0))


def arc_length(lateral: np.ndarray, height: np.ndarray) -> np.ndarray:
    """Cumulative arc length of the polyline [m], 0 at the first point."""
    seg = np.hypot(np.diff(lateral), np.diff(height))
    return np.concatenate(([0.0], np.cumsum(seg)))


def inward_normals(lateral: np.ndarray, height: np.ndarray) -> np.ndarray:
    """(n, 2) inward unit normals (into the material) at the nodes."""
    t = np.stack([np.gradient(lateral), np.gradient(height)], axis=1)
    norm = np.linalg.norm(t, axis=1)
    norm[norm == 0.0] = 1.0
    t /= norm[:, None]
    return np.stack([t[:, 1], -t[:, 0]], axis=1)


def contact_branch(lateral: np.ndarray, height: np.ndarray, kind: str) -> slice:
    """Node range on which contacts lie and lateral is monotone.

    Wheel: from the flange tip (highest point) towards the field side. Rail: from the field
    side up to the most gauge-side point."""
    if kind == "wheel":
        return slice(int(np.argmax(height)), lateral.size)
    if kind == "rail":
        return slice(0, int(np.argmax(lateral)) + 1)
    raise ProfileInputError(f"profile kind {kind!r} not accepted; use 'wheel' or 'rail'")


def lateral_to_arclength(lateral: np.ndarray, height: np.ndarray, kind: str, positions) -> np.ndarray:
    """Arc length [m] of the points at the given lateral positions on the contact branch."""
    s = arc_length(lateral, height)
    br = contact_branch(lateral, height, kind)
    lat_b = np.maximum.accumulate(lateral[br])
    return np.interp(np.asarray(positions, dtype=float), lat_b, s[br], left=np.nan, right=np.nan)


def offset_by_depth(lateral: np.ndarray, height: np.ndarray, depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Move every node inwards along its normal by ``depth`` [m] (wear removes material)."""
    n = inward_normals(lateral, height)
    return lateral + depth * n[:, 0], height + depth * n[:, 1]


def area_between(lat0, hei0, lat1, hei1) -> float:
    """Area enclosed between two profiles of the same ends [m²] (shoelace, absolute).

    The polygon runs along curve 0 and back along curve 1; where the curves' ends differ the
    closing segments are straight lines."""
    x = np.concatenate([lat0, lat1[::-1]])
    y = np.concatenate([hei0, hei1[::-1]])
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def monotone_lateral(lateral, height, epsilon: float = 1e-8) -> np.ndarray:
    """The nearest strictly increasing lateral to ``lateral`` [m], heights unchanged.

    An offset profile whose nodes moved behind their neighbours (a face worn deeper below than
    above it: an undercut, which a height(lateral) profile cannot hold) is made single-valued by
    pooling adjacent violators (isotonic regression, ``scipy.optimize.isotonic_regression``;
    Barlow, Bartholomew, Bremner & Brunk 1972, "Statistical Inference under Order
    Restrictions"): each run of nodes that would overhang takes
    the mean of its laterals weighted by the nodes' height extents. On a steep face the enclosed
    area is Σ lateral × height extent, so the pooled wall carries the area the offset removed: the
    face retreats by the mean wear of the run, not by the wear of its least worn node. Nodes of
    one run are then spread ``epsilon`` [m] apart."""
    from scipy.optimize import isotonic_regression  # only where a face overhangs: not at import

    lat = np.asarray(lateral, dtype=float)
    ext = np.abs(np.gradient(np.asarray(height, dtype=float))) + 1e-12  # height extent [m] (>0: flat runs pool evenly)
    fit = isotonic_regression(lat, weights=ext, increasing=True)
    out = np.array(fit.x, dtype=float)
    for start, stop in zip(fit.blocks[:-1], fit.blocks[1:], strict=True):
        out[start:stop] += (np.arange(stop - start) - 0.5 * (stop - start - 1)) * epsilon
    for i in range(1, out.size):  # runs whose means lie within their own spread
        if out[i] <= out[i - 1]:
            out[i] = out[i - 1] + epsilon
    return out


def fill_gaps(lateral, height, max_spacing: float):
    """Insert nodes on the straight segments longer than ``max_spacing`` [m] (the polyline
    and its enclosed areas are unchanged; resolution is restored for the next wear step)."""
    lat = np.asarray(lateral, dtype=float)
    hei = np.asarray(height, dtype=float)
    seg = np.hypot(np.diff(lat), np.diff(hei))
    extra = np.maximum(np.ceil(seg / max_spacing).astype(int) - 1, 0)
    if not np.any(extra):
        return lat, hei
    out_l, out_h = [lat[:1]], [hei[:1]]
    for i, k in enumerate(extra):
        t = np.arange(1, k + 2) / (k + 1)
        out_l.append(lat[i] + t * (lat[i + 1] - lat[i]))
        out_h.append(hei[i] + t * (hei[i + 1] - hei[i]))
    return np.concatenate(out_l), np.concatenate(out_h)


def resample_uniform(lateral, height, n: int, single_valued: bool = False):
    """Resample a polyline with ``n`` nodes uniformly in arc length (same end points).

    With ``single_valued`` nodes whose lateral does not increase are dropped first, so the
    result is a strictly increasing height(lateral) curve."""
    lat = np.asarray(lateral, dtype=float)
    hei = np.asarray(height, dtype=float)
    if single_valued and not is_single_valued(lat):
        keep = np.concatenate(([True], np.diff(np.maximum.accumulate(lat)) > 0)) & (lat >= np.maximum.accumulate(lat))
        lat, hei = lat[keep], hei[keep]
    s = arc_length(lat, hei)
    t = np.linspace(0.0, s[-1], n)
    return np.interp(t, s, lat), np.interp(t, s, hei)


def signed_normal_distance(lat_ref, hei_ref, lat, hei) -> np.ndarray:
    """Depth of each node of the reference curve to the other curve along the inward normal [m].

    Positive when the other curve lies inside the material (worn); the nearest crossing of
    the normal line is taken. NaN where the normal line misses the other polyline."""
    n = inward_normals(lat_ref, hei_ref)
    return _normal_crossings(np.ascontiguousarray(lat_ref, dtype=np.float64),
                             np.ascontiguousarray(hei_ref, dtype=np.float64),
                             np.ascontiguousarray(n[:, 0]), np.ascontiguousarray(n[:, 1]),
                             np.ascontiguousarray(lat, dtype=np.float64), np.ascontiguousarray(hei, dtype=np.float64))


@njit(cache=True)
def _normal_crossings(ox, oy, nx, ny, px, py):
    # the line o + t n against each segment p_k + u (p_k+1 - p_k), u in [0, 1]: the hit of
    # smallest |t| (the first of equals), NaN without a hit
    out = np.full(ox.size, np.nan)
    for j in range(ox.size):
        best = np.inf
        for k in range(px.size - 1):
            ex = px[k + 1] - px[k]
            ey = py[k + 1] - py[k]
            den = nx[j] * ey - ny[j] * ex
            if not abs(den) > 1e-18:
                continue
            wx = px[k] - ox[j]
            wy = py[k] - oy[j]
            u = (wx * ny[j] - wy * nx[j]) / den
            if u < -1e-9 or u > 1 + 1e-9:
                continue
            t = (wx * ey - wy * ex) / den
            if abs(t) < abs(best):
                best = t
        if np.isfinite(best):
            out[j] = best
    return out
