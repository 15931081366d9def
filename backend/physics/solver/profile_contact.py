"""Table-based wheel–rail contact from real profiles, through the contact module.

For every distinct wheel/rail profile pair the contact module's
:func:`~backend.physics.contact.geometry.wheel_rail_table` gives the per-wheel table over
the lateral shift y (up to K contact points: tread and flange, docs/nomenclature.md).
Each table node is augmented here with what depends only on the local geometry, so the
time loop needs no iteration: the exact Hertz coefficient ``C_h`` (δ = C_h N^{2/3}),
the semi-axis coefficients (a, b = c N^{1/3}) from the Hertz solution at N = 1 N, and
Kalker's coefficients C11, C22, C23, C33 for the ellipse ratio (contact module kernels;
SPEC §4.2–4.3). The kernel interpolates the augmented table with the contact module's
compiled :func:`~backend.physics.contact.geometry.wheel_rail_table_interpolate`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from backend.physics.contact import geometry as G
from backend.physics.contact.hertz import effective_modulus, hertz_ellipse_kernel, hertz_stiffness_coefficient
from backend.physics.contact.kalker import (
    KALKER_TABLE_A_GT_B,
    KALKER_TABLE_A_LT_B,
    kalker_coefficients_kernel,
)

from . import layout as L
from .conical import CREEP_LAWS
from .engine import ContactSetup


@dataclass(frozen=True)
class TrackAssembly:
    """Assembly parameters of wheelset and track (SI)."""

    gauge: float = 1.435
    measuring_depth: float = 0.014
    inclination: str = "1:40"
    flange_back: float = 1.360
    wheel_radius: float = 0.365
    y_max: float = 0.03  # table range ±y_max [m] (field side: gauge widening, irregularity)
    climb_limit: float = 0.02  # [m] wheelset shift towards this wheel's flange judged as derailed
    step: float = 2e-4
    max_points: int = 3
    # local minima of the gap separated by a hump lower than this are one contact [m]: with the
    # contact module's default (1e-7 m) S1002/60E1 at 1:40 splits the tread contact into two
    # near-identical points appearing at one table node (doubling the normal force in one step)
    prominence: float = 5e-5


def bridge_point_jumps(points: np.ndarray) -> np.ndarray:
    """Relabel table slots so that a contact point jumping across the profile stays in one slot.

    Parameters
    ----------
    points : (ny, K, NFIELD) float array
        Per-wheel table points (:class:`backend.physics.contact.geometry.WheelRailTable`).

    Returns
    -------
    (ny, K, NFIELD) float array
        The same points with the slot columns swapped from a node on, wherever between two
        nodes slots disappear and as many slots appear (the lowest point jumps, e.g. over the
        hollow of a worn tread, 51 → 42.5 mm on the wheel for the measured heavy-haul wheel
        at |y| = 4.1 mm): the disappearing and the appearing point then share a slot and the
        table interpolation is linear between them over that grid interval.

    Notes
    -----
    Without it the interpolation's nearest-node rule holds each point's gap constant over
    half an interval on either side of the jump, so the penetration ``approach − gap(y)``
    steps at mid-interval by the gap change over one grid step (59 µm of a ≈ 100 µm static
    penetration there: a normal-force step of ≈ 60 %), and the wheel chatters on the step
    (P 0 … 207 kN at 25 km/h). The lower envelope min_k gap_k(y) of the profiles is continuous
    in y; the linear bridge keeps it continuous (error ≤ the gap curvature over one step). A
    point that appears while the others persist (flange contact beside the tread) is left
    as it is: it starts with a positive gap relative to the envelope.
    Pairing: disappearing and appearing slots in order of their rail lateral position.
    """
    pts = np.array(points, dtype=float, copy=True)
    _bridge(pts)
    return pts


@njit(cache=True)
def _bridge(pts):
    ny, kk, _ = pts.shape
    tmp = np.empty_like(pts[0])
    for i in range(ny - 1):
        gone = []
        new = []
        for k in range(kk):
            v0 = pts[i, k, G.F_VALID] > 0.5
            v1 = pts[i + 1, k, G.F_VALID] > 0.5
            if v0 and not v1:
                gone.append(k)
            elif v1 and not v0:
                new.append(k)
        if len(gone) == 0 or len(gone) != len(new):
            continue
        g = np.array(gone)
        nw = np.array(new)
        lat_g = np.empty(g.size)
        lat_n = np.empty(nw.size)
        for j in range(g.size):
            lat_g[j] = pts[i, g[j], G.F_LAT_RAIL]
            lat_n[j] = pts[i + 1, nw[j], G.F_LAT_RAIL]
        g = g[np.argsort(lat_g)]
        nw = nw[np.argsort(lat_n)]
        perm = np.arange(kk)
        for j in range(g.size):
            perm[g[j]] = nw[j]
            perm[nw[j]] = g[j]
        for r in range(i + 1, ny):
            tmp[:, :] = pts[r]
            for k in range(kk):
                pts[r, k, :] = tmp[perm[k], :]


#: A contact point that jumps farther than this across the wheel between two table nodes [m]
#: while its contact angle turns by more than CONFORMAL_ANGLE [rad] is reported
#: (:func:`contact_jumps`): the pair is conformal from tread to flange there. New S1002 on 60E1
#: at 1:40 jumps 10-11.5 mm at |Δδ| <= 0.18 rad (the classic tread jump, not reported); the
#: predicted 90 000 km LMA wheels on their worn R 100 m rail jump 24-28 mm, δ 0.06 -> 0.86-1.47.
CONFORMAL_JUMP = 0.010
CONFORMAL_ANGLE = 0.5


def contact_jumps(points: np.ndarray, y: np.ndarray, climb_limit: float, min_jump: float = CONFORMAL_JUMP,
                  min_angle: float = CONFORMAL_ANGLE) -> list[dict]:
    """Where the contact point of a per-wheel table jumps across the wheel (before bridging).

    A jump is a node interval, within |y| <= ``climb_limit``, across which a slot's point (or a
    disappearing point and the one :func:`bridge_point_jumps` joins it with) moves more than
    ``min_jump`` along the wheel profile while its contact angle turns by more than
    ``min_angle``; either way the table interpolates one contact between two places of the
    wheel, and here between tread and flange. Between two gap minima separated by a hump lower than the
    table's prominence (50 µm, below a static penetration of ~100 µm) the surfaces are
    conformal: the load spreads over one wide patch, which the single-point Hertz contact of the
    tables does not describe. Bridged over one table interval, such a jump makes the contact
    angle and position swing over the whole width in a fraction of a mm of y, and the dynamics
    of that wheel then depend on the table step (docs/studies/zhou2023.md, predicted state).

    Returns
    -------
    list of dict
        ``y_mm`` (the node before the jump), ``from_mm``/``to_mm`` (lateral position on the
        wheel profile from the flange back), ``jump_mm``; largest jump first.
    """
    out: list[dict] = []
    if len(y) < 2:
        return out
    valid = points[:, :, G.F_VALID] > 0.5
    inside = np.abs(np.asarray(y)) <= climb_limit + 1e-12
    # candidate intervals (a vectorised pre-check; the loop below decides): a slot valid at both
    # nodes that moves and turns enough, or a change of which slots are valid
    moves = (valid[:-1] & valid[1:]
             & (np.abs(np.diff(points[:, :, G.F_LAT_WHEEL], axis=0)) > min_jump)
             & (np.abs(np.diff(points[:, :, G.F_ANGLE], axis=0)) > min_angle))
    candidates = np.flatnonzero((moves.any(axis=1) | (valid[:-1] != valid[1:]).any(axis=1)) & inside[:-1] & inside[1:])
    for i in candidates:
        v0 = points[i, :, G.F_VALID] > 0.5
        v1 = points[i + 1, :, G.F_VALID] > 0.5
        pairs = [(k, k) for k in np.flatnonzero(v0 & v1)]  # a slot that carries on (or was reused)
        gone = np.flatnonzero(v0 & ~v1)
        new = np.flatnonzero(~v0 & v1)
        if gone.size and gone.size == new.size:
            gone = gone[np.argsort(points[i, gone, G.F_LAT_RAIL])]
            new = new[np.argsort(points[i + 1, new, G.F_LAT_RAIL])]
            pairs += list(zip(gone, new, strict=True))
        for a, b in pairs:
            w0, w1 = points[i, a, G.F_LAT_WHEEL], points[i + 1, b, G.F_LAT_WHEEL]
            turn = abs(points[i + 1, b, G.F_ANGLE] - points[i, a, G.F_ANGLE])
            if abs(w1 - w0) > min_jump and turn > min_angle:
                out.append({"y_mm": float(y[i] * 1e3), "from_mm": float(w0 * 1e3), "to_mm": float(w1 * 1e3),
                            "jump_mm": float(abs(w1 - w0) * 1e3),
                            "angle_from_rad": float(points[i, a, G.F_ANGLE]),
                            "angle_to_rad": float(points[i + 1, b, G.F_ANGLE])})
    return sorted(out, key=lambda j: -j["jump_mm"])


class ProfilePairError(ValueError):
    """A wheel/rail profile pair whose contact table cannot carry the dynamics."""


def _profile_name(profile) -> str:
    meta = getattr(profile, "metadata", None) or {}
    return str(meta.get("source") or meta.get("standard") or "profile")


def check_table_continuity(table, wheel, rail, climb_limit: float) -> None:
    """Refuse a per-wheel table with no contact point at shifts bracketed by contact.

    Raises :class:`ProfilePairError` naming the wheel and rail profiles, the side and the
    y range without contact, if inside |y| <= ``climb_limit`` some grid nodes have no valid
    point while nodes on both sides of them have one (a hole: the contact search found no
    interior minimum of the gap, e.g. the measured heavy-haul wheel ``worn_high_mileage.prw``
    on the measured rail ``site_b_hr.prr`` at |y| = 10.4–11.4 mm in flange contact). In a
    hole the wheel force drops to 0 and past it the penetration returns at several mm
    (normal forces of MN): wheel lift and H of 0.1–2.3 MN in the yard runs. A wheel leaving
    the rail head at the outer end of the range (no contact beyond some y) is not a hole.
    """
    valid = np.any(table.points[:, :, G.F_VALID] > 0.5, axis=1)
    inside = np.abs(table.y) <= climb_limit + 1e-12
    idx = np.flatnonzero(valid & inside)
    if idx.size == 0:
        raise ProfilePairError(f"wheel {_profile_name(wheel)!r} on rail {_profile_name(rail)!r} ({table.side}): "
                               f"no contact point anywhere within |y| <= {climb_limit * 1e3:.0f} mm")
    lo, hi = idx[0], idx[-1]
    holes = np.flatnonzero(~valid[lo:hi + 1]) + lo
    if holes.size:
        ys = table.y[holes] * 1e3
        raise ProfilePairError(
            f"wheel {_profile_name(wheel)!r} on rail {_profile_name(rail)!r} ({table.side} wheel): the contact "
            f"table has no contact point at y = {ys.min():.1f} … {ys.max():.1f} mm ({holes.size} nodes) between "
            f"shifts with contact; the pair is not usable (the wheel would lose and regain contact there with a "
            f"step of the penetration); accepted: pairs with contact at every y within ±{climb_limit * 1e3:.0f} mm")


def augment_table(table, young_modulus: float, poisson_ratio: float, points: np.ndarray | None = None) -> np.ndarray:
    """(ny, K, NTF) augmented fields for one :class:`WheelRailTable` (or its relabelled ``points``)."""
    pts = np.ascontiguousarray(table.points if points is None else points, dtype=np.float64)
    angle = pts[:, :, G.F_ANGLE]
    return _augment(pts, np.cos(angle), np.sin(angle), effective_modulus(young_modulus, poisson_ratio),
                    float(poisson_ratio), KALKER_TABLE_A_LT_B, KALKER_TABLE_A_GT_B)


@njit(cache=True)
def _augment(pts, cos_angle, sin_angle, e_star, poisson_ratio, table_lt, table_gt):
    ny, kk, _ = pts.shape
    out = np.zeros((ny, kk, L.NTF))
    for i in range(ny):
        for k in range(kk):
            if pts[i, k, G.F_VALID] < 0.5:
                continue
            a_c = pts[i, k, G.F_A]
            b_c = pts[i, k, G.F_B]
            out[i, k, L.T_VALID] = 1.0
            out[i, k, L.T_GAP] = pts[i, k, G.F_GAP]
            out[i, k, L.T_RADIUS] = pts[i, k, G.F_RADIUS]
            out[i, k, L.T_ANGLE] = pts[i, k, G.F_ANGLE]
            out[i, k, L.T_COS_ANGLE] = cos_angle[i, k]
            out[i, k, L.T_SIN_ANGLE] = sin_angle[i, k]
            out[i, k, L.T_LAT_WHEEL] = pts[i, k, G.F_LAT_WHEEL]
            out[i, k, L.T_LAT_RAIL] = pts[i, k, G.F_LAT_RAIL]
            out[i, k, L.T_CURV_A] = a_c
            out[i, k, L.T_CURV_B] = b_c
            out[i, k, L.T_HERTZ_C] = hertz_stiffness_coefficient(a_c, b_c, e_star)
            sa, sb, _, _ = hertz_ellipse_kernel(1.0, a_c, b_c, e_star)
            out[i, k, L.T_SEMI_A] = sa
            out[i, k, L.T_SEMI_B] = sb
            c = kalker_coefficients_kernel(sa / sb, poisson_ratio, table_lt, table_gt)
            for j in range(4):
                out[i, k, L.T_C11 + j] = c[j]
    return out


def profile_contact(
    wheel_pairs: list[tuple[object, object]],
    rail_left,
    rail_right,
    assembly: TrackAssembly = TrackAssembly(),
    creep: str = "kalker_she",
    young_modulus: float = 2.1e11,
    poisson_ratio: float = 0.28,
    quasi_static_spin: bool = True,
    rail_velocity_in_creepage: bool = False,
) -> tuple[ContactSetup, np.ndarray]:
    """Contact setup for wheelsets with the given (left, right) wheel profiles.

    Returns the setup and the table index per wheelset and side, shape (n_wheelsets, 2).
    Identical profile pairs share their tables. ``quasi_static_spin`` (default) replaces the
    wheelset pitch (spin perturbation) DOF by the spin that zeroes the linear pitch moment
    Σ r Fx — the limit of a small spin inertia; it removes the stiff longitudinal creep mode
    (time constant I_y v / (2 f11 r²) ≈ 0.2 ms at 25 km/h) from the step-size bound.
    ``rail_velocity_in_creepage`` (default off): the lumped rail masses enter the contact
    geometry with their displacements, but the creepages use the irregularity rate only,
    not the rail masses' own velocities (quasi-static rail in the creepage). With them the
    creep damping f22/v ≈ 1 MN s/m acts on a 300 kg rail mass and bounds the step at
    ≈ 0.1 ms; the error is the rail's elastic lateral/vertical velocity against the wheel's.
    """
    if creep not in CREEP_LAWS:
        raise ValueError(f"contact.creep: unknown {creep!r}; accepted: {sorted(CREEP_LAWS)}")
    cache: dict[tuple[int, int], tuple[int, int]] = {}
    tables = []
    jumps: list[dict] = []
    index = np.zeros((len(wheel_pairs), 2))
    for w, (wl, wr) in enumerate(wheel_pairs):
        key = (id(wl), id(wr))
        if key not in cache:
            track = G.WheelsetTrack(wl, wr, rail_left, rail_right, gauge=assembly.gauge,
                                    measuring_depth=assembly.measuring_depth, inclination=assembly.inclination,
                                    flange_back=assembly.flange_back, wheel_radius=assembly.wheel_radius)
            ids = []
            for side in ("left", "right"):
                t = G.wheel_rail_table(track, side, y_max=assembly.y_max, step=assembly.step,
                                       max_points=assembly.max_points, prominence=assembly.prominence)
                check_table_continuity(t, wl if side == "left" else wr,
                                       rail_left if side == "left" else rail_right, assembly.climb_limit)
                for j in contact_jumps(t.points, t.y, assembly.climb_limit):
                    jumps.append({"pair": w + 1, "side": side,
                                  "wheel": _profile_name(wl if side == "left" else wr), **j})
                tables.append((t, augment_table(t, young_modulus, poisson_ratio, bridge_point_jumps(t.points))))
                ids.append(len(tables) - 1)
            cache[key] = (ids[0], ids[1])
        index[w] = cache[key]
    # keep only the slots that are ever valid (new S1002/60E1 needs one; worn pairs may need more):
    # the compiled interpolation costs in proportion to the slots
    used = np.zeros(tables[0][1].shape[1], bool)
    for _t, aug in tables:
        used |= np.any(aug[:, :, L.T_VALID] > 0.5, axis=0)
    if not used.any():
        used[0] = True
    ny = tables[0][1].shape[0]
    kk = int(used.sum())
    header = np.zeros((len(tables), 5))
    data = np.zeros((len(tables), ny * kk * L.NTF))
    for i, (t, aug) in enumerate(tables):
        header[i] = (t.y[0], t.y[1] - t.y[0], float(ny), float(kk), float(L.NTF))
        data[i] = np.ascontiguousarray(aug[:, used, :]).reshape(-1)
    cp = np.zeros(L.NCP)
    cp[L.CP_MODEL] = 1
    cp[L.CP_CREEP] = CREEP_LAWS[creep]
    cp[L.CP_SHEAR_MODULUS] = young_modulus / (2.0 * (1.0 + poisson_ratio))
    cp[L.CP_POISSON] = poisson_ratio
    cp[L.CP_Y_LIMIT] = assembly.climb_limit
    cp[L.CP_K_POINTS] = kk
    cp[L.CP_SPIN_QS] = 1.0 if quasi_static_spin else 0.0
    cp[L.CP_RAIL_VELOCITY] = 1.0 if rail_velocity_in_creepage else 0.0
    desc = (f"profile tables: {len(tables)} wheels, K = {kk}, y in ±{assembly.y_max * 1e3:.0f} mm, "
            f"climb limit {assembly.climb_limit * 1e3:.0f} mm")
    return ContactSetup(cp, header, data, desc, tuple(sorted(jumps, key=lambda j: -j["jump_mm"]))), index
