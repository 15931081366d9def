"""Line geometry and irregularity resampled on a uniform chainage grid for the kernel.

The track module describes a line; the solver only needs samples: the centreline
(X, Y, heading) integrated from the curvature, curvature and its derivative, cant and its
derivative, half gauge widening and the four rail irregularities. Beyond the line's ends
the grid continues as straight tangent track (documented extension so a whole train can
start before and finish after the described sections).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from . import layout as L


@dataclass
class LineSamples:
    s0: float
    ds: float
    data: np.ndarray  # (n, NLINE)
    name: str = ""
    start: float = 0.0  # chainage range of the described line [m]
    end: float = 0.0
    #: The track state behind the irregularity: ``gauge_tolerance`` (the default band, ``min_mm``,
    #: ``max_mm``, ``source``), ``gauge_scale`` (the factor the generated gauge component was held
    #: with) and ``findings`` (a measured record's "track out of tolerance" stretches).
    track: dict = field(default_factory=dict, compare=False)

    @property
    def s(self) -> np.ndarray:
        return self.s0 + self.ds * np.arange(self.data.shape[0])

    def mirrored(self) -> LineSamples:
        """Left/right mirror image: curvature, heading, Y, cant and lateral irregularities change sign,
        left and right rail irregularities swap."""
        d = self.data.copy()
        for col in (L.L_Y, L.L_HEADING, L.L_CURV, L.L_DCURV, L.L_CANT, L.L_DCANT):
            d[:, col] = -d[:, col]
        yl, zl, yr, zr = (self.data[:, c].copy() for c in (L.L_Y_LEFT, L.L_Z_LEFT, L.L_Y_RIGHT, L.L_Z_RIGHT))
        d[:, L.L_Y_LEFT] = -yr
        d[:, L.L_Y_RIGHT] = -yl
        d[:, L.L_Z_LEFT] = zr
        d[:, L.L_Z_RIGHT] = zl
        _trig(d)
        return LineSamples(self.s0, self.ds, d, self.name + " (mirrored)", self.start, self.end, self.track)


def _trig(d: np.ndarray) -> None:
    d[:, L.L_COS_H] = np.cos(d[:, L.L_HEADING])
    d[:, L.L_SIN_H] = np.sin(d[:, L.L_HEADING])
    d[:, L.L_COS_C] = np.cos(d[:, L.L_CANT])
    d[:, L.L_SIN_C] = np.sin(d[:, L.L_CANT])


def grid(s0: float, s1: float, ds: float) -> np.ndarray:
    """The chainages [m] of :func:`sample_line`'s grid on [s0, s1] with step ds (one beyond s1)."""
    n = int(np.floor((s1 - s0) / ds)) + 2
    return s0 + ds * np.arange(n)


def _on_grid(values, s: np.ndarray) -> np.ndarray:
    if callable(values):
        return np.asarray(values(s), float) * np.ones(s.size)
    v = np.asarray(values, float)
    if v.shape != s.shape:
        raise ValueError(f"grid values have shape {v.shape}, the grid {s.shape}")
    return v


def sample_line(
    s0: float,
    s1: float,
    ds: float,
    curvature,
    cant=None,
    gauge_widening=None,
    irregularity=None,
    name: str = "",
    described: tuple[float, float] | None = None,
) -> LineSamples:
    """Sample callables of chainage on [s0, s1] with step ds.

    Parameters
    ----------
    curvature : callable s[m] -> κ [1/m] (vectorised), positive for a curve to the right
    cant : callable s -> cant angle [rad], positive when the left rail is higher (the track
        plane rolled about +x)
    gauge_widening : callable s -> total gauge widening [m]
    irregularity : callable s -> (y_left, z_left, y_right, z_right) [m], y right, z down

    ``curvature``, ``cant`` and ``gauge_widening`` may instead be arrays of their values on
    the grid (:func:`grid`).
    """
    s = grid(s0, s1, ds)
    n = s.size
    d = np.zeros((n, L.NLINE))
    k = _on_grid(curvature, s)
    d[:, L.L_CURV] = k
    d[:, L.L_DCURV] = np.gradient(k, ds)
    h = np.concatenate([[0.0], np.cumsum(0.5 * (k[1:] + k[:-1]) * ds)])
    d[:, L.L_HEADING] = h
    # integrate the centreline with the midpoint heading (second order)
    hm = 0.5 * (h[1:] + h[:-1])
    d[:, L.L_X] = np.concatenate([[0.0], np.cumsum(np.cos(hm) * ds)])
    d[:, L.L_Y] = np.concatenate([[0.0], np.cumsum(np.sin(hm) * ds)])
    if cant is not None:
        c = _on_grid(cant, s)
        d[:, L.L_CANT] = c
        d[:, L.L_DCANT] = np.gradient(c, ds)
    if gauge_widening is not None:
        d[:, L.L_GAUGE_HALF] = 0.5 * _on_grid(gauge_widening, s)
    if irregularity is not None:
        yl, zl, yr, zr = irregularity(s)
        d[:, L.L_Y_LEFT] = yl
        d[:, L.L_Z_LEFT] = zl
        d[:, L.L_Y_RIGHT] = yr
        d[:, L.L_Z_RIGHT] = zr
    _trig(d)
    if not np.all(np.isfinite(d)):
        raise ValueError(f"line {name!r}: non-finite geometry samples")
    a, b = described if described is not None else (s0, s1)
    return LineSamples(float(s0), float(ds), d, name, float(a), float(b))


def straight_line(length: float = 1000.0, ds: float = 0.1, s0: float = -100.0) -> LineSamples:
    """Straight level track without irregularity."""
    return sample_line(s0, s0 + length, ds, lambda s: np.zeros_like(s), name="straight")


def constant_curve(radius: float, length: float = 1000.0, ds: float = 0.1, s0: float = -100.0,
                   cant: float = 0.0) -> LineSamples:
    """Circular curve of signed radius (positive: to the right) over the whole grid."""
    return sample_line(s0, s0 + length, ds, lambda s: np.full_like(s, 1.0 / radius),
                       cant=lambda s: np.full_like(s, cant), name=f"R{radius:g}")


def from_track(line, irregularity=None, ds: float = 0.1, before: float = 0.0, after: float = 0.0,
               mirror: bool = False, ramp: tuple[float, float] | None = None,
               ramp_out: tuple[float, float] | None = None) -> LineSamples:
    """Resample a :class:`backend.physics.track.Line` (and optional ``RailIrregularity``).

    Curvature, cant angle and gauge come from the track module's compiled geometry; the
    grid extends ``before`` / ``after`` [m] beyond the line's ends as straight tangent track
    (zero curvature and cant, nominal gauge) so a whole train fits. The irregularity is zero
    outside its sampled range. ``ramp = (s0, s1)`` fades the irregularity in linearly between
    the two chainages (zero before s0), so a train starts from its static state on smooth rails;
    ``ramp_out = (e0, e1)`` fades it out between them (zero beyond e1).
    """
    curvature, cant, widening, (a, b) = _track_grid(line, float(before), float(after), float(ds))

    irr = None
    if irregularity is not None:
        def irr(s):
            s = np.asarray(s, float)
            c = irregularity.chainage
            t = irregularity.table
            out = []
            fade = np.ones_like(s) if ramp is None else np.clip((s - ramp[0]) / max(ramp[1] - ramp[0], 1e-9), 0, 1)
            if ramp_out is not None:
                fade = fade * np.clip((ramp_out[1] - s) / max(ramp_out[1] - ramp_out[0], 1e-9), 0, 1)
            for name in ("lateral_left", "vertical_left", "lateral_right", "vertical_right"):
                row = t[("vertical_left", "vertical_right", "lateral_left", "lateral_right").index(name)]
                out.append(fade * np.interp(s, c, row, left=0.0, right=0.0))
            return tuple(out)

    samples = sample_line(a - before, b + after, ds, curvature, cant=cant, gauge_widening=widening,
                          irregularity=irr, name=getattr(line, "name", ""), described=(a, b))
    return samples.mirrored() if mirror else samples


@lru_cache(maxsize=8)
def _track_grid(line, before: float, after: float, ds: float):
    """Curvature, cant angle and gauge widening of ``line`` on the grid of :func:`from_track`.

    The same line is sampled for every load case of a wear prediction and every run of a
    speed sweep; its compiled geometry does not change between them (``Line`` is frozen and
    hashable), so the arrays are computed once (read-only, ~1 MB per 4.5 km).
    """
    from backend.physics.track import compile_line

    geo = compile_line(line)
    a, b = geo.start_chainage, geo.end_chainage
    s = grid(a - before, b + after, ds)
    inside = (s >= a) & (s <= b)
    ch = geo.at(np.clip(s, a, b))
    out = (np.where(inside, ch["curvature"], 0.0), np.where(inside, ch["cant_angle"], 0.0),
           np.where(inside, ch["gauge"] - geo.nominal_gauge, 0.0))
    for arr in out:
        arr.flags.writeable = False
    return (*out, (a, b))
