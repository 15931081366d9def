"""Line geometry along the chainage, compiled for the time loop.

``compile_line(line)`` turns a validated :class:`~backend.physics.track.line.Line` into
flat float64 arrays; ``track_geometry_at`` (numba) evaluates curvature, its chainage
derivative, cant, cant angle, gauge, heading, plan coordinates and posted speed at a
chainage from those arrays.

Conventions: curvature ``kappa`` [1/m] positive for a right-hand curve (turning to
+y); heading ``psi`` [rad] measured in the plan frame (X along the first section's
tangent, Y to its right, seen from above with z down) with ``d psi/ds = kappa``; plan
coordinates ``x, y`` [m] with ``dx/ds = cos psi``, ``dy/ds = sin psi``; signed cant
[m] is the left rail's height above the right rail; cant angle ``phi_se =
asin(cant / rail_base)`` [rad] (positive: right side down, i.e. normal cant in a right
curve); gauge [m] = nominal gauge + widening.

Within a section curvature, cant and widening are linear in the local coordinate
``t = s - s_start``: ``kappa = kappa0 + kappa' t`` (clothoid; kappa' = 0 on straights
and circular curves), so the heading is exactly ``psi0 + kappa0 t + kappa' t^2 / 2``.
The plan coordinates are the Fresnel-type integrals ``x = int cos psi dt``, ``y = int
sin psi dt``: exact (closed form) on straights and arcs, and on transitions evaluated
by 16-point Gauss-Legendre quadrature on sub-intervals of at most ``plan_step`` (the
phase changes by < 0.05 rad per sub-interval, so the rule is exact to rounding). The
time loop interpolates x, y between table nodes by cubic Hermite polynomials with
the exact tangents (error ~ h^4 kappa^3 / 384, below 1e-8 m for h = 1 m, R = 65 m).

Outside the line (s before the start or after the end) every quantity is held at
its end value, ``kappa'`` is 0, and x, y continue along the end tangent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from backend.physics.bisect import search_right

from .line import Line, LineValidationError, section_end_values, validate_line

#: Column layout of ``TrackGeometry.sections`` (one row per section).
SEC_START, SEC_LENGTH, SEC_KAPPA0, SEC_DKAPPA, SEC_CANT0, SEC_DCANT, SEC_WIDEN0, SEC_DWIDEN, SEC_PSI0, SEC_SPEED = range(10)
N_SEC_COLS = 10

#: Order of the values written by :func:`track_geometry_at`.
GEOMETRY_CHANNELS = (
    "curvature",  # [1/m], right positive
    "curvature_derivative",  # d kappa / ds [1/m^2]
    "cant",  # signed cant, left rail above right [m]
    "cant_angle",  # [rad], positive = right side down
    "gauge",  # [m]
    "heading",  # [rad]
    "x",  # plan [m]
    "y",  # plan [m], to the right of the start direction
    "posted_speed",  # [m/s]
)
N_GEOMETRY_CHANNELS = len(GEOMETRY_CHANNELS)

_GL_X, _GL_W = np.polynomial.legendre.leggauss(16)

#: Plan table nodes aimed at: the node spacing grows above ``plan_step`` on lines longer than
#: this many of them (never on a line within ``MAX_LINE_LENGTH`` at the default 1 m step).
PLAN_POINTS_TARGET = 200_000
#: Most plan table nodes :func:`compile_line` builds (transitions add nodes to bound the phase
#: change per sub-interval); a line that needs more is refused before anything is allocated.
MAX_PLAN_POINTS = 400_000
#: Largest heading change [rad] over one plan sub-interval of a transition.
_MAX_DPSI = 0.05


@njit(cache=True)
def track_geometry_at(s, sections, plan_s, plan_x, plan_y, plan_psi, rail_base, nominal_gauge, out):
    """Evaluate the compiled line geometry at chainage ``s``.

    Parameters
    ----------
    s : float
        Chainage [m].
    sections : ndarray, shape (n, 10)
        Per-section coefficients (columns ``SEC_*``): start [m], length [m], kappa0
        [1/m], kappa' [1/m^2], cant0 [m], cant' [-], widening0 [m], widening' [-],
        heading0 [rad], posted speed [m/s].
    plan_s, plan_x, plan_y, plan_psi : ndarray, shape (m,)
        Plan table: chainage [m], x [m], y [m], heading [rad] at the nodes.
    rail_base, nominal_gauge : float
        [m].
    out : ndarray, shape (9,)
        Receives the channels of ``GEOMETRY_CHANNELS``.

    Notes
    -----
    ``kappa = kappa0 + kappa' t``, ``psi = psi0 + kappa0 t + kappa' t^2/2``,
    ``cant = cant0 + cant' t``, ``phi_se = asin(cant / rail_base)``, ``gauge =
    nominal + widening0 + widening' t`` with ``t = s - start`` clamped to the
    section; x, y by cubic Hermite interpolation of the plan table.
    """
    if s != s:
        for k in range(out.shape[0]):
            out[k] = np.nan
        return
    n = sections.shape[0]
    i = search_right(sections[:, SEC_START], s) - 1
    if i < 0:
        i = 0
    if i > n - 1:
        i = n - 1
    length = sections[i, SEC_LENGTH]
    t = s - sections[i, SEC_START]
    dk = sections[i, SEC_DKAPPA]
    if t < 0.0:
        t = 0.0
        dk_out = 0.0
    elif t > length:
        t = length
        dk_out = 0.0
    else:
        dk_out = dk
    k0 = sections[i, SEC_KAPPA0]
    cant = sections[i, SEC_CANT0] + sections[i, SEC_DCANT] * t
    ratio = cant / rail_base
    if ratio > 1.0:
        ratio = 1.0
    elif ratio < -1.0:
        ratio = -1.0
    out[0] = k0 + dk * t
    out[1] = dk_out
    out[2] = cant
    out[3] = math.asin(ratio)
    out[4] = nominal_gauge + sections[i, SEC_WIDEN0] + sections[i, SEC_DWIDEN] * t
    out[5] = sections[i, SEC_PSI0] + k0 * t + 0.5 * dk * t * t
    out[8] = sections[i, SEC_SPEED]
    m = plan_s.shape[0]
    if s <= plan_s[0]:
        d = s - plan_s[0]
        out[6] = plan_x[0] + d * math.cos(plan_psi[0])
        out[7] = plan_y[0] + d * math.sin(plan_psi[0])
        return
    if s >= plan_s[m - 1]:
        d = s - plan_s[m - 1]
        out[6] = plan_x[m - 1] + d * math.cos(plan_psi[m - 1])
        out[7] = plan_y[m - 1] + d * math.sin(plan_psi[m - 1])
        return
    j = search_right(plan_s, s) - 1
    if j < 0:
        j = 0
    if j > m - 2:
        j = m - 2
    h = plan_s[j + 1] - plan_s[j]
    if h <= 0.0:
        out[6] = plan_x[j + 1]
        out[7] = plan_y[j + 1]
        return
    u = (s - plan_s[j]) / h
    h00 = (1.0 + 2.0 * u) * (1.0 - u) * (1.0 - u)
    h10 = u * (1.0 - u) * (1.0 - u)
    h01 = u * u * (3.0 - 2.0 * u)
    h11 = u * u * (u - 1.0)
    out[6] = h00 * plan_x[j] + h10 * h * math.cos(plan_psi[j]) + h01 * plan_x[j + 1] + h11 * h * math.cos(plan_psi[j + 1])
    out[7] = h00 * plan_y[j] + h10 * h * math.sin(plan_psi[j]) + h01 * plan_y[j + 1] + h11 * h * math.sin(plan_psi[j + 1])


@njit(cache=True)
def track_geometry_many(s_values, sections, plan_s, plan_x, plan_y, plan_psi, rail_base, nominal_gauge):
    """Vectorised :func:`track_geometry_at`; returns an array of shape (len(s), 9)."""
    res = np.empty((s_values.shape[0], 9))
    buf = np.empty(9)
    for k in range(s_values.shape[0]):
        track_geometry_at(s_values[k], sections, plan_s, plan_x, plan_y, plan_psi, rail_base, nominal_gauge, buf)
        for c in range(9):
            res[k, c] = buf[c]
    return res


def _segment_displacement(psi0: float, k0: float, dk: float, t0: float, t1: float) -> tuple[float, float]:
    """Exact-to-rounding integral of (cos psi, sin psi) over t in [t0, t1].

    Closed form for dk == 0 (straight, arc); 16-point Gauss-Legendre otherwise.
    """
    h = t1 - t0
    if dk == 0.0:
        a0 = psi0 + k0 * t0
        if k0 == 0.0:
            return h * math.cos(a0), h * math.sin(a0)
        a1 = psi0 + k0 * t1
        # Arc: int cos = (sin a1 - sin a0)/k, written stably via half angles.
        half = 0.5 * (a1 - a0)
        mid = 0.5 * (a0 + a1)
        chord = 2.0 * math.sin(half) / k0
        return chord * math.cos(mid), chord * math.sin(mid)
    tm = 0.5 * (t0 + t1)
    t = tm + 0.5 * h * _GL_X
    psi = psi0 + k0 * t + 0.5 * dk * t * t
    return 0.5 * h * float(np.dot(_GL_W, np.cos(psi))), 0.5 * h * float(np.dot(_GL_W, np.sin(psi)))


@dataclass(frozen=True)
class TrackGeometry:
    """Compiled geometry of a line (flat float64 arrays for numba kernels).

    Attributes
    ----------
    sections : ndarray (n, 10)
        See ``SEC_*`` column constants.
    plan_s, plan_x, plan_y, plan_psi : ndarray (m,)
        Plan table nodes (every section end and at most ``plan_step`` apart).
    rail_base, nominal_gauge : float
        [m].
    """

    name: str
    sections: np.ndarray
    plan_s: np.ndarray
    plan_x: np.ndarray
    plan_y: np.ndarray
    plan_psi: np.ndarray
    rail_base: float
    nominal_gauge: float

    @property
    def start_chainage(self) -> float:
        return float(self.sections[0, SEC_START])

    @property
    def end_chainage(self) -> float:
        return float(self.sections[-1, SEC_START] + self.sections[-1, SEC_LENGTH])

    def kernel_args(self) -> tuple:
        """Arguments after ``s`` for :func:`track_geometry_at` (before ``out``)."""
        return (self.sections, self.plan_s, self.plan_x, self.plan_y, self.plan_psi, self.rail_base, self.nominal_gauge)

    def at(self, s) -> dict[str, np.ndarray]:
        """Geometry channels at the chainage(s) ``s`` [m] as a dict of arrays."""
        s_arr = np.atleast_1d(np.asarray(s, dtype=np.float64))
        res = track_geometry_many(s_arr, *self.kernel_args())
        return {name: res[:, k] for k, name in enumerate(GEOMETRY_CHANNELS)}

    def sample(self, step: float = 1.0) -> dict[str, np.ndarray]:
        """Channels on a grid of spacing ``step`` [m] plus every section boundary."""
        s = np.arange(self.start_chainage, self.end_chainage, step)
        s = np.unique(np.concatenate([s, self.sections[:, SEC_START], [self.end_chainage]]))
        out = self.at(s)
        out["chainage"] = s
        return out


def compile_line(line: Line, *, plan_step: float = 1.0) -> TrackGeometry:
    """Compile a line into :class:`TrackGeometry` (validates it first).

    Parameters
    ----------
    line : Line
    plan_step : float
        Largest spacing of the plan table nodes [m]; coarser on a line longer than
        ``PLAN_POINTS_TARGET`` steps, so the table holds at most ``MAX_PLAN_POINTS`` nodes.

    Notes
    -----
    Heading at section starts: ``psi0_{i+1} = psi0_i + kappa0_i L_i + kappa'_i
    L_i^2/2`` (exact). Positions: see the module docstring.
    """
    validate_line(line)
    ends = section_end_values(line)
    n = len(line.sections)
    sec = np.zeros((n, N_SEC_COLS))
    # the node spacing: plan_step, or coarser so the table holds about PLAN_POINTS_TARGET nodes
    step = max(float(plan_step), line.length / PLAN_POINTS_TARGET)
    counts = []
    for i, (s_obj, (k0, k1, *_)) in enumerate(zip(line.sections, ends, strict=True)):
        n_sub = max(1, math.ceil(s_obj.length / step - 1e-9))
        # transitions: also bound the phase change per sub-interval (a count, not yet a table)
        turn = max(abs(k0), abs(k1)) * s_obj.length
        if k1 != k0:
            max_dpsi = turn / n_sub
            while max_dpsi > _MAX_DPSI and n_sub <= MAX_PLAN_POINTS:
                n_sub *= 2
                max_dpsi /= 2.0
        counts.append(n_sub)
        if sum(counts) > MAX_PLAN_POINTS:
            raise LineValidationError(
                i, "length",
                f"the plan table of this line would need more than {MAX_PLAN_POINTS} nodes by this section "
                f"(a transition turning {turn:.3g} rad needs one node per {_MAX_DPSI} rad); "
                "use larger radii or fewer, shorter transitions",
            )
    psi = 0.0
    ps, px, py, ppsi = [], [], [], []
    x = y = 0.0
    for i, (s_obj, (k0, k1, c0, c1, g0, g1)) in enumerate(zip(line.sections, ends, strict=True)):
        length = s_obj.length
        dk = (k1 - k0) / length
        sec[i] = (s_obj.start_chainage, length, k0, dk, c0, (c1 - c0) / length, g0, (g1 - g0) / length, psi, s_obj.posted_speed)
        n_sub = counts[i]
        ts = np.linspace(0.0, length, n_sub + 1)
        if i == 0:
            ps.append(s_obj.start_chainage)
            px.append(x)
            py.append(y)
            ppsi.append(psi)
        for a, b in zip(ts[:-1], ts[1:], strict=True):
            dx, dy = _segment_displacement(psi, k0, dk, float(a), float(b))
            x += dx
            y += dy
            ps.append(s_obj.start_chainage + float(b))
            px.append(x)
            py.append(y)
            ppsi.append(psi + k0 * b + 0.5 * dk * b * b)
        psi = psi + k0 * length + 0.5 * dk * length * length
    plan_s = np.asarray(ps)
    # Joints: the node at a section end and the next start coincide within rounding.
    return TrackGeometry(
        name=line.name,
        sections=np.ascontiguousarray(sec),
        plan_s=plan_s,
        plan_x=np.asarray(px),
        plan_y=np.asarray(py),
        plan_psi=np.asarray(ppsi),
        rail_base=float(line.rail_base),
        nominal_gauge=float(line.nominal_gauge),
    )


def line_summary(line: Line, geometry: TrackGeometry | None = None) -> dict:
    """Derived figures of a line, with boundary units in the key names.

    Keys: ``length_m``, ``start_chainage_m``, ``end_chainage_m``, ``n_sections``,
    ``n_straights``/``n_transitions``/``n_curves``, ``curve_length_m``,
    ``transition_length_m``, ``min_radius_m`` (None without curves),
    ``max_cant_mm``, ``max_gauge_widening_mm``, ``heading_change_rad`` /
    ``heading_change_deg`` (net, end minus start, right positive),
    ``total_turning_deg`` (sum of |turning|), ``end_x_m``, ``end_y_m`` (plan, y to
    the right of the start direction), ``chord_m``, ``min_posted_speed_kmh``,
    ``max_posted_speed_kmh``, ``max_curvature_rate_per_m2``, ``max_cant_rate``
    (mm of cant per m, i.e. the ramp gradient in per mille).
    """
    geo = geometry if geometry is not None else compile_line(line)
    secs = line.sections
    curves = [s for s in secs if s.type == "curve"]
    sec = geo.sections
    turning = sec[:, SEC_KAPPA0] * sec[:, SEC_LENGTH] + 0.5 * sec[:, SEC_DKAPPA] * sec[:, SEC_LENGTH] ** 2
    total_turn = 0.0
    for row, turn in zip(sec, turning, strict=True):
        k0, dk, length = row[SEC_KAPPA0], row[SEC_DKAPPA], row[SEC_LENGTH]
        k1 = k0 + dk * length
        if k0 * k1 < 0.0:  # reverse transition: curvature passes through zero
            t0 = -k0 / dk
            total_turn += abs(0.5 * k0 * t0) + abs(0.5 * k1 * (length - t0))
        else:
            total_turn += abs(turn)
    end_psi = float(geo.plan_psi[-1])
    return {
        "name": line.name,
        "length_m": line.length,
        "start_chainage_m": line.start_chainage,
        "end_chainage_m": line.end_chainage,
        "n_sections": len(secs),
        "n_straights": sum(s.type == "straight" for s in secs),
        "n_transitions": sum(s.type == "transition" for s in secs),
        "n_curves": len(curves),
        "curve_length_m": sum(s.length for s in curves),
        "transition_length_m": sum(s.length for s in secs if s.type == "transition"),
        "min_radius_m": min((s.radius for s in curves), default=None),
        "max_cant_mm": max((abs(s.cant) for s in secs), default=0.0) * 1e3,
        "max_gauge_widening_mm": max((s.gauge_widening for s in secs), default=0.0) * 1e3,
        "heading_change_rad": end_psi,
        "heading_change_deg": math.degrees(end_psi),
        "total_turning_deg": math.degrees(total_turn),
        "end_x_m": float(geo.plan_x[-1]),
        "end_y_m": float(geo.plan_y[-1]),
        "chord_m": float(math.hypot(geo.plan_x[-1], geo.plan_y[-1])),
        "min_posted_speed_kmh": min(s.posted_speed for s in secs) * 3.6,
        "max_posted_speed_kmh": max(s.posted_speed for s in secs) * 3.6,
        "max_curvature_rate_per_m2": float(np.max(np.abs(sec[:, SEC_DKAPPA]))),
        "max_cant_rate": float(np.max(np.abs(sec[:, SEC_DCANT]))) * 1e3,
    }
