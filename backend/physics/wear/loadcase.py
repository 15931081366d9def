"""Wear of one simulated load case: contact time series in, wear depth per profile node out.

Input — one :class:`ContactSeries` per wheel (axle, side), the channels the dynamics
records, each shaped (n_samples,) or (n_samples, n_contacts) for wheels with several
simultaneous contacts (tread + flange); a contact with zero normal force is inactive:

==========================  ========  ===============================================
field                       unit      meaning
==========================  ========  ===============================================
speed                       m/s       running speed V (n,)
distance_step               m         distance run during each sample (n,) — or give
                                      ``time_step`` [s] and it is V·dt
lateral_wheel               m         contact position on the wheel profile (canonical)
lateral_rail                m         contact position on the rail profile (canonical)
normal_force                N         N
semi_axis_a, semi_axis_b    m         contact ellipse, a along the rolling direction
creepage_longitudinal       –         ξ_x
creepage_lateral            –         ξ_y
spin                        1/m       φ
force_longitudinal          N         F_x (creep force)
force_lateral               N         F_y
spin_moment (optional)      N·m       M_z, 0 when absent
rolling_radius (optional)   m         wheel radius at the contact, default ``wheel_radius``
penetration (optional)      m         normal penetration δ of the point (``patch=
                                      'kik_piotrowski'``; Hertz spread where absent or 0)
friction (optional)         –         μ at the point (``distribution='slip_field'``;
                                      ``fastsim_options['friction']`` where absent)
==========================  ========  ===============================================

``ContactSeries.orientation`` (optional, +1/−1) is the direction of the contact frame's
lateral axis along the wheel profile's arc length for that wheel (the rail's is the opposite);
where None, ``orientation_wheel`` / ``orientation_rail`` of :func:`compute_load_case_wear`.

Output — :class:`LoadCaseWear`: per wheel the wear depth per metre run [m/m] on the nodes
of the wheel profile passed in; per rail side the depth per axle passage [m] on the nodes
of the rail profile (mean over the axles in the series), plus the worn volumes computed
from the law, for the volume balance.

Wheel: the strip depth of one passage is the depth removed in one revolution, so per metre
run the depth is ``strip_depth / (2π r)`` — the worn volume spread round the circumference:
Δz = ΔV / (2π r · Δs_profile). Rail: each rail point crosses the patch once per wheel
passage; averaging the strip depths over the simulated distance gives the mean depth per
passage along the load case's site.

Distribution over the patch (``distribution``): ``'slip_field'`` (default, ``slipfield``)
runs Kalker's FASTSIM strip by strip over the patch (Hertz ellipse or Kik–Piotrowski band)
and deposits each strip's wear from its elements' frictional power and slip, at the strip's
own place on either profile; ``'energy'`` spreads the contact's Tγ in proportion to the
pressure (Ding2022 eq. 5) and ``'fastsim'`` takes the contact package's FASTSIM grid on the
Hertz ellipse; with ``patch='kik_piotrowski'`` both re-spread the point's total over the
band's load shares.

Lateral spread (``patch``): ``'hertz'`` deposits the strips over the Hertz ellipse's
lateral half-width b; ``'kik_piotrowski'`` (``kik_piotrowski``: Kik & Piotrowski 1996,
Piotrowski & Kik 2008) spreads the same amount over the band where the undeformed gap of
the current profiles stays below 0.55·δ — about b on a tread, much wider on a conformal
(worn) flange root.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from . import curves
from .kik_piotrowski import VIRTUAL_PENETRATION_FACTOR, band_work, deposit_band, deposit_point
from .laws import DEFAULT_WEAR_LAW, WearLaw, get_wear_law, law_patch_rate
from .patch import (
    energy_patch_elements,
    fastsim_patch_elements,
    node_widths,
    strip_depths,
    wear_number,
)
from .slipfield import DEFAULT_FRICTION, POISSON_RATIO, SHEAR_MODULUS, accumulate_slip_field, slip_field_work

REQUIRED_CHANNELS = (
    "lateral_wheel",
    "lateral_rail",
    "normal_force",
    "semi_axis_a",
    "semi_axis_b",
    "creepage_longitudinal",
    "creepage_lateral",
    "spin",
    "force_longitudinal",
    "force_lateral",
)
OPTIONAL_CHANNELS = ("spin_moment", "rolling_radius", "penetration", "friction")
SIDES = ("left", "right")
DISTRIBUTIONS = ("slip_field", "energy", "fastsim")
DEFAULT_DISTRIBUTION = "slip_field"
PATCHES = ("hertz", "kik_piotrowski")
NOMINAL_WHEEL_RADIUS = 0.365  # m, 730 mm LIM metro wheel


class ContactSeriesError(ValueError):
    """A contact time series that is malformed (shape, NaN, unknown side)."""


@dataclass
class ContactSeries:
    """Recorded contact channels of one wheel over one load case (see module table)."""

    axle: int
    side: str
    speed: np.ndarray
    distance_step: np.ndarray
    channels: dict[str, np.ndarray]
    orientation: float | None = None

    @classmethod
    def from_channels(cls, channels: Mapping[str, np.ndarray], *, axle: int, side: str, speed=None,
                      distance_step=None, time_step=None, aliases: Mapping[str, str] | None = None,
                      source: str = "series", orientation: float | None = None) -> ContactSeries:
        """Build from a mapping of channel name → array; ``aliases`` maps our names to the
        recorder's (e.g. ``{'normal_force': 'N'}``)."""
        aliases = dict(aliases or {})
        if side not in SIDES:
            raise ContactSeriesError(f"{source}: side {side!r} not accepted; use 'left' or 'right'")

        def get(name, required=True):
            key = aliases.get(name, name)
            if key in channels:
                return np.asarray(channels[key], dtype=float)
            if required:
                raise ContactSeriesError(f"{source}: channel {key!r} ({name}) missing for axle {axle} {side}")
            return None

        if speed is None:
            speed = get("speed")
        speed = np.atleast_1d(np.asarray(speed, dtype=float))
        n = speed.size
        data = {}
        for name in REQUIRED_CHANNELS + OPTIONAL_CHANNELS:
            arr = get(name, required=name in REQUIRED_CHANNELS)
            if arr is None:
                continue
            if arr.ndim == 1:
                arr = arr[:, None]
            if arr.ndim != 2 or arr.shape[0] != n:
                raise ContactSeriesError(
                    f"{source}: channel {name!r} has shape {arr.shape}, expected ({n},) or ({n}, n_contacts)"
                )
            data[name] = arr
        k = data["normal_force"].shape[1]
        for name, arr in data.items():
            if arr.shape[1] != k:
                raise ContactSeriesError(f"{source}: channel {name!r} has {arr.shape[1]} contacts, normal_force has {k}")
        if distance_step is None:
            if time_step is None:
                time_step = get("time_step", required=False)
            if time_step is None:
                raise ContactSeriesError(f"{source}: give distance_step [m] or time_step [s]")
            distance_step = np.broadcast_to(np.asarray(time_step, dtype=float), (n,)) * np.abs(speed)
        distance_step = np.broadcast_to(np.asarray(distance_step, dtype=float), (n,)).copy()
        if np.any(~np.isfinite(speed)) or np.any(~np.isfinite(distance_step)) or np.any(distance_step < 0):
            raise ContactSeriesError(f"{source}: speed/distance_step must be finite and distance_step >= 0")
        if orientation is not None and orientation not in (1.0, -1.0):
            raise ContactSeriesError(f"{source}: orientation must be +1 or -1, got {orientation!r}")
        _check_creepages(data, distance_step, axle, side, source)
        return cls(int(axle), side, speed, distance_step, data, None if orientation is None else float(orientation))

    @property
    def n_contacts(self) -> int:
        return self.channels["normal_force"].shape[1]

    def channel(self, name: str) -> np.ndarray:
        if name in self.channels:
            return self.channels[name]
        if name in ("spin_moment", "penetration"):
            return np.zeros_like(self.channels["normal_force"])
        raise KeyError(name)


#: largest translational creepage a loaded contact may carry [–]. Creepage is the slip velocity over
#: the rolling speed (Kalker 1967; Johnson 1985, "Contact Mechanics", §8.1): a braked wheel that locks
#: reaches |ξ| = 1, and a wheel that is neither driven nor braked (the LIM car's wheels carry no
#: traction) stays far below it (this model's saturated contacts in the R 65 m yard curves: 0.11–0.12).
#: Beyond it a recording is wrong (from the dynamics: a solver fault), and its frictional work would be
#: deposited as wear.
MAX_CREEPAGE = 1.0


def _check_creepages(data: Mapping[str, np.ndarray], distance_step: np.ndarray, axle: int, side: str,
                     source: str) -> None:
    """Refuse loaded samples whose creepages are not finite or beyond :data:`MAX_CREEPAGE`, naming the
    wheel, the sample, its distance into the run and the value (the samples that wear: distance step
    > 0; the settling left out at the start of a run is not deposited)."""
    loaded = (np.nan_to_num(data["normal_force"], nan=0.0) > 0.0) & (distance_step > 0.0)[:, None]
    for name, label in (("creepage_longitudinal", "longitudinal"), ("creepage_lateral", "lateral")):
        value = data[name]
        bad = loaded & ~(np.abs(value) <= MAX_CREEPAGE)
        if bad.any():
            i, c = (int(v) for v in np.argwhere(bad)[0])
            at = float(np.sum(distance_step[:i]))
            raise ContactSeriesError(
                f"{source}: axle {axle} {side}, sample {i} ({at:.1f} m into the run), contact {c} at "
                f"{data['normal_force'][i, c] / 1e3:.1f} kN: {label} creepage {value[i, c]:.4g} is not physical "
                f"(|ξ| ≤ {MAX_CREEPAGE:g}: no wheel slides faster than it rolls); {int(bad.sum())} loaded "
                f"sample(s) of this wheel are beyond it. The recording is wrong there; no wear is computed "
                f"from it")


@dataclass
class LoadCaseWear:
    """Wear produced by one load case on the current profiles.

    Attributes
    ----------
    distance : float
        Distance simulated [m].
    wheel_depth_per_m : dict[(axle, side), ndarray]
        Wear depth per metre run on each wheel profile's nodes [m/m].
    rail_depth_per_passage : dict[side, ndarray]
        Mean wear depth per axle passage on the rail profile's nodes [m].
    wheel_volume_per_m : dict[(axle, side), float]
        Worn volume per metre run from the wear law [m³/m].
    wheel_area_per_m : dict[(axle, side), float]
        Worn profile area per metre run: Σ volume / (2π r_contact) [m²/m] (volume balance).
    rail_area_per_passage : dict[side, float]
        Worn rail cross-section area per axle passage from the law [m²].
    undeposited_fraction : float
        Share of the worn volume whose strips fell outside the profile's ends.
    """

    distance: float
    wheel_depth_per_m: dict = field(default_factory=dict)
    rail_depth_per_passage: dict = field(default_factory=dict)
    wheel_volume_per_m: dict = field(default_factory=dict)
    wheel_area_per_m: dict = field(default_factory=dict)
    rail_area_per_passage: dict = field(default_factory=dict)
    undeposited_fraction: float = 0.0

    def scaled_wheels(self, factor: float) -> LoadCaseWear:
        """This wear with the wheel law's ``scale`` multiplied by ``factor``: the wheel depths,
        volumes and areas are linear in it (each contact's wear rate is multiplied by ``scale``
        before it is deposited, :func:`compute_load_case_wear`); the rails' have their own
        ``rail_scale`` and stay."""
        f = float(factor)
        return LoadCaseWear(self.distance, {k: v * f for k, v in self.wheel_depth_per_m.items()},
                            dict(self.rail_depth_per_passage), {k: v * f for k, v in self.wheel_volume_per_m.items()},
                            {k: v * f for k, v in self.wheel_area_per_m.items()}, dict(self.rail_area_per_passage),
                            self.undeposited_fraction)


def strip_fractions(nx: int, ny: int) -> np.ndarray:
    """Share of a Hertz patch's load (and of its energy-weighted wear) in each of its ``ny``
    strips on the ``nx × ny`` element grid of :func:`energy_patch_elements` [–], Σ = 1.

    The element grid scales with the semi-axes, so the shares do not depend on them."""
    _y, dy, dx, shape, _d, _s = energy_patch_elements(1.0, 1.0, 1.0, 0.0, 0.0, 0.0, 0.0, nx, ny)
    per_strip = shape.reshape(ny, nx).sum(axis=1) * dx * dy
    return per_strip / per_strip.sum()


@njit(cache=True)
def _accumulate_energy(kernel_id, params, rail_kernel_id, rail_params, density, rail_density,
                       s_w, s_r, a, b, n_force, tg, xix, xiy, phi, speed, ds, radius,
                       nodes_w, nodes_r, nx, ny, orient_w, orient_r, scale, rail_scale,
                       kp, lat_w, hei_w, lat_r, hei_r, pen, epsilon, patch_total, fractions, work):
    amount_w = np.zeros(nodes_w.shape[0])
    amount_r = np.zeros(nodes_r.shape[0])
    mass_w = 0.0
    ring_w = 0.0
    mass_r = 0.0
    lost_w = 0.0
    lost_r = 0.0
    # patch-total laws (both): the patch's mass from its Tγ, shared by the strips' fixed load
    # fractions; the buffers below are reused from point to point
    y_fast = np.zeros(ny)
    depth_w_fast = np.zeros(ny)
    depth_r_fast = np.zeros(ny)
    n, k = a.shape
    for i in range(n):
        if ds[i] <= 0.0:
            continue
        params[params.shape[0] - 1] = abs(speed[i])
        rail_params[rail_params.shape[0] - 1] = abs(speed[i])
        for c in range(k):
            if not (n_force[i, c] > 0.0) or not (a[i, c] > 0.0) or not (b[i, c] > 0.0):
                continue
            r = radius[i, c]
            fw = scale * ds[i] / (2.0 * np.pi * r)
            fr = rail_scale * ds[i]
            if patch_total:
                m_w = law_patch_rate(kernel_id, tg[i, c], params)  # Σ over the patch [kg/m]
                m_r = law_patch_rate(rail_kernel_id, tg[i, c], rail_params)
                if not (m_w > 0.0) and not (m_r > 0.0):
                    continue
                mass_w += scale * m_w * ds[i]
                ring_w += scale * m_w * ds[i] / (2.0 * np.pi * r)
                mass_r += rail_scale * m_r * ds[i]
                dy = 2.0 * b[i, c] / ny
                done = False
                if kp:
                    done, lw, lr = deposit_band(amount_w, nodes_w, amount_r, nodes_r, m_w / density * fw,
                                                m_r / rail_density * fr, 2.0 * np.pi * r, s_w[i, c], s_r[i, c],
                                                orient_w, orient_r, lat_w, hei_w, lat_r, hei_r, pen[i, c], epsilon,
                                                a[i, c], dy, work)
                if not done:  # Hertz strips, with the fixed load fractions of the element grid
                    for j in range(ny):
                        y_fast[j] = -b[i, c] + (j + 0.5) * dy
                        depth_w_fast[j] = m_w / density * fractions[j] / dy
                        depth_r_fast[j] = m_r / rail_density * fractions[j] / dy
                    lw, lr = deposit_point(amount_w, nodes_w, amount_r, nodes_r, depth_w_fast, depth_r_fast, y_fast,
                                           dy, fw, fr, 2.0 * np.pi * r, s_w[i, c], s_r[i, c], orient_w, orient_r,
                                           False, lat_w, hei_w, lat_r, hei_r, pen[i, c], epsilon, a[i, c], work)
            else:
                y_strip, dy, dx, shape, dens, slide = energy_patch_elements(
                    a[i, c], b[i, c], tg[i, c], xix[i, c], xiy[i, c], phi[i, c], speed[i], nx, ny)
                p0 = 3.0 * n_force[i, c] / (2.0 * np.pi * a[i, c] * b[i, c])
                pressure = shape * p0
                depth_w, m_w = strip_depths(kernel_id, params, pressure, dens, slide, dx, dy, nx, ny, density)
                depth_r, m_r = strip_depths(rail_kernel_id, rail_params, pressure, dens, slide, dx, dy, nx, ny,
                                            rail_density)
                mass_w += scale * m_w * ds[i]
                ring_w += scale * m_w * ds[i] / (2.0 * np.pi * r)
                mass_r += rail_scale * m_r * ds[i]
                lw, lr = deposit_point(amount_w, nodes_w, amount_r, nodes_r, depth_w, depth_r, y_strip, dy, fw, fr,
                                       2.0 * np.pi * r, s_w[i, c], s_r[i, c], orient_w, orient_r, kp, lat_w, hei_w,
                                       lat_r, hei_r, pen[i, c], epsilon, a[i, c], work)
            lost_w += lw
            lost_r += lr
    return amount_w, amount_r, mass_w, ring_w, mass_r, lost_w, lost_r


def _wheel_key(series: ContactSeries):
    return (series.axle, series.side)


def compute_load_case_wear(
    series: Sequence[ContactSeries],
    wheel_profiles: Mapping,
    rail_profiles: Mapping,
    law: str | WearLaw = DEFAULT_WEAR_LAW,
    *,
    rail_law: str | WearLaw | None = None,
    distribution: str = DEFAULT_DISTRIBUTION,
    patch: str = "kik_piotrowski",
    scale: float = 1.0,
    rail_scale: float = 1.0,
    grid: tuple[int, int] = (12, 16),
    wheel_radius: float = NOMINAL_WHEEL_RADIUS,
    orientation_wheel: float = 1.0,
    orientation_rail: float = -1.0,
    fastsim=None,
    fastsim_options: Mapping | None = None,
) -> LoadCaseWear:
    """Accumulate the wear of one load case onto the wheel and rail profiles.

    Parameters
    ----------
    series : sequence of ContactSeries
        One per wheel; all of one load case (same distance run).
    wheel_profiles : mapping (axle, side) -> profile
        Current wheel profiles (canonical wheel frame, [m]).
    rail_profiles : mapping side -> profile
        Current rail profiles at the load case's site (canonical rail frame, [m]).
    law, rail_law : str or WearLaw
        Wear law of the wheel and of the rail (default: the same law).
    distribution : {'slip_field', 'energy', 'fastsim'}
        ``slip_field``: Kalker's FASTSIM strip by strip over the patch (Hertz ellipse or KP
        band), each strip's wear from its own frictional power and slip, scaled to the
        contact's Tγ (``slipfield``); ``energy``: Ding2022 eq. 5, Tγ spread in proportion to
        the pressure; ``fastsim``: the contact package's FASTSIM grid on the Hertz ellipse.
    patch : {'hertz', 'kik_piotrowski'}
        Lateral spread of each point's wear along the profiles: the Hertz ellipse's
        half-width, or Kik–Piotrowski's band of the undeformed gap (ε = 0.55, needs the
        ``penetration`` channel; points without it keep the Hertz spread). Same amount.
    scale, rail_scale : float
        Multipliers of the wear rates (calibration factors) [–].
    grid : (nx, ny)
        Elements per strip along the rolling direction, strips across the patch.
    wheel_radius : float
        Radius used when the series has no ``rolling_radius`` channel [m].
    orientation_wheel, orientation_rail : float
        +1/−1: direction of the patch lateral axis along the profile arc length.
    fastsim : callable, optional
        ``fastsim(semi_axis_a, semi_axis_b, normal_force, creepage_longitudinal,
        creepage_lateral, spin, friction, shear_modulus, poisson_ratio, grid=(nx, ny))``;
        default ``backend.physics.contact.fastsim`` when ``distribution == 'fastsim'``.
    fastsim_options : mapping
        friction [–] (where the series has no ``friction`` channel), shear_modulus [Pa],
        poisson_ratio [–] for FASTSIM.

    Returns
    -------
    LoadCaseWear

    Notes
    -----
    Energy flow density Ding2022 eq. (5), mass flow density eq. (6) with the law's k_Z,
    wear function eq. (7) (or USFD / Archard–Jendel).
    """
    if distribution not in DISTRIBUTIONS:
        raise ValueError(f"distribution {distribution!r} not accepted; use one of {DISTRIBUTIONS}")
    if patch not in PATCHES:
        raise ValueError(f"patch {patch!r} not accepted; use one of {PATCHES}")
    law_w = law if isinstance(law, WearLaw) else get_wear_law(law)
    law_r = law_w if rail_law is None else (rail_law if isinstance(rail_law, WearLaw) else get_wear_law(rail_law))
    nx, ny = int(grid[0]), int(grid[1])
    if nx < 1 or ny < 1:
        raise ValueError(f"grid must be two positive integers, got {grid}")
    if not series:
        raise ContactSeriesError("no contact series given for the load case")
    distance = float(np.sum(series[0].distance_step))
    if distance <= 0:
        raise ContactSeriesError("load case distance is zero")

    rail_nodes = {}
    for side, prof in rail_profiles.items():
        lat, hei = curves.as_arrays(prof)
        rail_nodes[side] = (lat, hei, curves.arc_length(lat, hei))
    rail_amount = {side: np.zeros(v[0].size) for side, v in rail_nodes.items()}
    rail_mass = dict.fromkeys(rail_nodes, 0.0)
    rail_axles: dict[str, set] = {side: set() for side in rail_nodes}

    out = LoadCaseWear(distance=distance)
    fractions = strip_fractions(nx, ny)
    work = band_work()
    slip_work = slip_field_work(nx, max(work[0].shape[0], ny)) if distribution == "slip_field" else ()
    mass_total = 0.0
    lost_total = 0.0
    for ser in series:
        key = _wheel_key(ser)
        if key not in wheel_profiles:
            raise ContactSeriesError(f"no wheel profile for axle {ser.axle} {ser.side}")
        lat_w, hei_w = curves.as_arrays(wheel_profiles[key])
        nodes_w = curves.arc_length(lat_w, hei_w)
        have_rail = ser.side in rail_nodes
        if have_rail:
            lat_r, hei_r, nodes_r = rail_nodes[ser.side]
        else:
            lat_r, hei_r = np.array([0.0, 1.0, 2.0]), np.zeros(3)
            nodes_r = np.array([0.0, 1.0, 2.0])
        ch = ser.channel
        s_w = curves.lateral_to_arclength(lat_w, hei_w, "wheel", ch("lateral_wheel"))
        s_r = curves.lateral_to_arclength(lat_r, hei_r, "rail", ch("lateral_rail")) if have_rail else np.zeros_like(s_w)
        radius = ch("rolling_radius") if "rolling_radius" in ser.channels else np.full_like(s_w, wheel_radius)
        kp = patch == "kik_piotrowski" and have_rail
        pen = np.ascontiguousarray(ch("penetration"))
        tg = wear_number(ch("force_longitudinal"), ch("force_lateral"), ch("creepage_longitudinal"),
                         ch("creepage_lateral"), ch("spin"), ch("spin_moment"))
        if ser.orientation is None:
            o_w, o_r = float(orientation_wheel), float(orientation_rail)
        else:
            o_w, o_r = ser.orientation, -ser.orientation
        if distribution == "slip_field":
            opts = fastsim_options or {}
            mu = ch("friction") if "friction" in ser.channels else np.full_like(
                tg, float(opts.get("friction", DEFAULT_FRICTION)))
            aw, ar, mw, rw, mr, lw, lr = accumulate_slip_field(
                law_w.kernel_id, law_w.params.copy(), law_r.kernel_id, law_r.params.copy(), law_w.density,
                law_r.density, np.ascontiguousarray(s_w), np.ascontiguousarray(s_r), ch("semi_axis_a"),
                ch("semi_axis_b"), ch("normal_force"), tg, ch("creepage_longitudinal"), ch("creepage_lateral"), ch("spin"),
                np.ascontiguousarray(mu), ser.speed, ser.distance_step, np.ascontiguousarray(radius), nodes_w,
                nodes_r, nx, ny, o_w, o_r, float(scale), float(rail_scale), kp, lat_w, hei_w, lat_r, hei_r, pen,
                VIRTUAL_PENETRATION_FACTOR, float(opts.get("poisson_ratio", POISSON_RATIO)),
                float(opts.get("shear_modulus", SHEAR_MODULUS)), law_w.patch_total and law_r.patch_total, work,
                slip_work)
        elif distribution == "energy":
            aw, ar, mw, rw, mr, lw, lr = _accumulate_energy(
                law_w.kernel_id, law_w.params.copy(), law_r.kernel_id, law_r.params.copy(), law_w.density,
                law_r.density, np.ascontiguousarray(s_w), np.ascontiguousarray(s_r), ch("semi_axis_a"),
                ch("semi_axis_b"), ch("normal_force"), tg, ch("creepage_longitudinal"), ch("creepage_lateral"), ch("spin"),
                ser.speed, ser.distance_step, np.ascontiguousarray(radius), nodes_w, nodes_r, nx, ny,
                o_w, o_r, float(scale), float(rail_scale),
                kp, lat_w, hei_w, lat_r, hei_r, pen, VIRTUAL_PENETRATION_FACTOR,
                law_w.patch_total and law_r.patch_total, fractions, work)
        else:
            aw, ar, mw, rw, mr, lw, lr = _accumulate_fastsim(
                ser, law_w, law_r, s_w, s_r, radius, nodes_w, nodes_r, nx, ny, o_w,
                o_r, scale, rail_scale, fastsim, fastsim_options or {},
                (kp, lat_w, hei_w, lat_r, hei_r, pen), work)
        widths_w = node_widths(nodes_w)
        out.wheel_depth_per_m[key] = aw / widths_w / distance
        out.wheel_volume_per_m[key] = mw / law_w.density / distance
        out.wheel_area_per_m[key] = rw / law_w.density / distance
        mass_total += mw
        lost_total += lw
        if have_rail:
            rail_amount[ser.side] += ar
            rail_mass[ser.side] += mr
            rail_axles[ser.side].add(ser.axle)
    for side, (_lat, _hei, nodes_r) in rail_nodes.items():
        n_ax = max(1, len(rail_axles[side]))
        out.rail_depth_per_passage[side] = rail_amount[side] / node_widths(nodes_r) / distance / n_ax
        out.rail_area_per_passage[side] = rail_mass[side] / law_r.density / distance / n_ax
    # lost_total is a volume [m³], mass_total a mass [kg]
    out.undeposited_fraction = lost_total * law_w.density / mass_total if mass_total > 0 else 0.0
    return out


def _accumulate_fastsim(ser, law_w, law_r, s_w, s_r, radius, nodes_w, nodes_r, nx, ny, orient_w, orient_r,
                        scale, rail_scale, fastsim, options, kp_args, work):
    if fastsim is None:
        try:
            from backend.physics.contact import fastsim as fastsim  # noqa: PLC0415
        except ImportError as exc:  # contact helper's FASTSIM not available
            raise ImportError("distribution='fastsim' needs backend.physics.contact.fastsim") from exc
    friction = float(options.get("friction", 0.3))
    shear_modulus = float(options.get("shear_modulus", 82e9))
    poisson_ratio = float(options.get("poisson_ratio", 0.28))
    kp, lat_w, hei_w, lat_r, hei_r, pen = kp_args
    ch = ser.channel
    a, b, nf = ch("semi_axis_a"), ch("semi_axis_b"), ch("normal_force")
    xix, xiy, phi = ch("creepage_longitudinal"), ch("creepage_lateral"), ch("spin")
    amount_w = np.zeros(nodes_w.size)
    amount_r = np.zeros(nodes_r.size)
    mass_w = ring_w = mass_r = lost_w = lost_r = 0.0
    pw, pr = law_w.params.copy(), law_r.params.copy()
    for i in range(ser.speed.size):
        ds = ser.distance_step[i]
        if ds <= 0:
            continue
        v = abs(ser.speed[i])
        pw[-1] = v
        pr[-1] = v
        for c in range(a.shape[1]):
            if not (nf[i, c] > 0 and a[i, c] > 0 and b[i, c] > 0):
                continue
            res = fastsim(a[i, c], b[i, c], nf[i, c], xix[i, c], xiy[i, c], phi[i, c], friction, shear_modulus,
                          poisson_ratio, grid=(nx, ny))
            y_strip, dy, dx, p, dens, slide = fastsim_patch_elements(res, v)
            nyy = y_strip.size
            nxx = p.size // max(nyy, 1)
            dw, mw = strip_depths(law_w.kernel_id, pw, p, dens, slide, dx, dy, nxx, nyy, law_w.density)
            dr, mr = strip_depths(law_r.kernel_id, pr, p, dens, slide, dx, dy, nxx, nyy, law_r.density)
            fw = scale * ds / (2 * np.pi * radius[i, c])
            fr = rail_scale * ds
            mass_w += scale * mw * ds
            ring_w += scale * mw * ds / (2 * np.pi * radius[i, c])
            mass_r += rail_scale * mr * ds
            lw, lr = deposit_point(amount_w, nodes_w, amount_r, nodes_r, dw, dr, y_strip, dy, fw, fr,
                                   2 * np.pi * radius[i, c], s_w[i, c], s_r[i, c], float(orient_w), float(orient_r),
                                   kp, lat_w, hei_w, lat_r, hei_r, pen[i, c], VIRTUAL_PENETRATION_FACTOR, a[i, c], work)
            lost_w += lw
            lost_r += lr
    return amount_w, amount_r, mass_w, ring_w, mass_r, lost_w, lost_r
