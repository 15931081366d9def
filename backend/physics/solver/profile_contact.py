"""Table-based wheel–rail contact from real profiles over lateral shift and yaw, through the contact module.

For every distinct wheel/rail profile pair the contact module's
:func:`~backend.physics.contact.geometry.wheel_rail_yaw_table` gives the per-wheel table over
the lateral shift y and the wheelset yaw ψ (lowest-point method for the yawed wheel): every
contact point of the wheel (tread, flange root, flange) with its lateral and longitudinal
position (the flange lead), rolling radius, contact angle and curvature sums. By default
(``TrackAssembly.points = "lowest"``) the solver takes the lowest point of every node in one slot
(:func:`lowest_point`), which blends tread and flange where they cross inside a cell and makes the
conformal pairs chatter (docs/contact.md). ``"branches"`` takes every contact point of a node in a
slot of its own (:func:`branch_points`): points joined into branches along y and ψ, each branch
continued past its ends by the exact gap at its rail point until that gap has opened, so a point
appears and ends without a step of the normal force; it stays opt-in while a main-line load case
of the Ding2022 example derails on it (docs/contact.md). Each table node is
augmented here with what depends only on the local geometry, so the time loop needs no
iteration: the exact Hertz coefficient ``C_h`` (δ = C_h N^{2/3}), the semi-axis coefficients
(a, b = c N^{1/3}) from the Hertz solution at N = 1 N, and Kalker's coefficients C11, C22, C23,
C33 for the ellipse ratio (contact module kernels). The kernel interpolates the augmented table
bilinearly in (y, ψ) with the rule of
:func:`~backend.physics.contact.geometry.wheel_rail_table_interpolate_yaw`.

With ``TrackAssembly.yaw_max = 0`` the tables are the zero-yaw per-wheel tables of
:func:`~backend.physics.contact.geometry.wheel_rail_table` with their points in separate slots,
a point jumping across the profile joined into one slot (:func:`bridge_point_jumps`).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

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
    # yaw range ±yaw_max and step of the tables [rad] (0: one row at zero yaw, no lead, the
    # points of :func:`bridge_point_jumps`; the conical and zero-yaw comparisons). The kinematic attack angle of a bogie's
    # leading wheelset in a curve of radius R is about a/R (a the semi-wheelbase; Wickens 2003,
    # "Fundamentals of Rail Vehicle Dynamics", §6): 1.1 m / 65 m ≈ 17 mrad in the R 65 m yard
    # curve, and the 1-car yard runs reach 28 mrad; ±40 mrad holds that with a margin, below the
    # yaw where the lowest-point flange of the measured heavy-haul wheel (tests/data/measured)
    # on 60E1 loses its gap minimum (table holes from |ψ| = 50 mrad). A pair with such holes at
    # some |ψ| keeps the rows below it (:func:`yaw_table`). A wheelset beyond its table's
    # range stops the run with an error naming wheel, rail, side and range (no clamping: the
    # lead and the flange gap grow with ψ, a clamp would hide the very contact that guides).
    yaw_max: float = 0.04
    yaw_step: float = 0.005
    # a point continues a table branch (slot) if its rail position moves by at most this [m]
    max_jump: float = 1e-3
    # points per yaw-table node the solver interpolates: "lowest" (one slot, the lowest point of
    # every node, :func:`lowest_point`; the default) or "branches" (every point in its own slot,
    # continued until its gap opens, :func:`branch_points`: continuous on conformal pairs, ≈ 1.4
    # times the step's cost; they derail main-line load cases of the Ding2022 example at
    # 65–80 km/h) or "auto" (branches only for a pair whose one-slot table jumps; the yard
    # examples' [solver] contact_points)
    points: str = "lowest"
    # points of one wheel whose Hertz patches overlap: "share" their force (the kernel's
    # share_overlaps: one conformal region counted once, however many table points lie in it) or
    # "sum" each point's own Hertz force
    overlaps: str = "share"


def bridge_point_jumps(points: np.ndarray) -> np.ndarray:
    """Relabel table slots so that a contact point jumping across the profile stays in one slot.

    Parameters
    ----------
    points : (ny, K, NFIELD) or (npsi, ny, K, NFIELD) float array
        Per-wheel table points over y (:class:`backend.physics.contact.geometry.WheelRailTable`)
        or over (ψ, y) (:class:`~backend.physics.contact.geometry.WheelRailYawTable`: each yaw
        row is bridged along y).

    Returns
    -------
    float array of the same shape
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
    if pts.ndim == 4:
        for j in range(pts.shape[0]):
            row = np.ascontiguousarray(pts[j])
            _bridge(row)
            pts[j] = row
    else:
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


#: Approach within which a point counts as loaded [m]: the static Hertz approach of a wheel
#: load of ≈ 60 kN on S1002/60E1 is ≈ 0.1 mm (Hertz, e.g. Johnson 1985, "Contact Mechanics", §4.2).
LOADED_GAP = 1e-4

#: A loaded contact point that vanishes between two table nodes while the lowest point at the
#: next node lies farther than this across the wheel [m], with the contact angle turned by more
#: than CONFORMAL_ANGLE [rad], is reported (:func:`contact_jumps`): the pair is conformal from tread
#: to flange there (the predicted 90 000 km LMA wheels on their worn R 100 m rail: 24-28 mm,
#: δ 0.06 -> 0.86-1.47), and the normal force of the vanishing point drops within one table step.
CONFORMAL_JUMP = 0.010
CONFORMAL_ANGLE = 0.5


def contact_jumps(points: np.ndarray, y: np.ndarray, climb_limit: float, min_jump: float = CONFORMAL_JUMP,
                  min_angle: float = CONFORMAL_ANGLE, loaded_gap: float = LOADED_GAP) -> list[dict]:
    """Where the load of a per-wheel table jumps across the wheel between two nodes.

    Every slot is its own contact point with its own normal force, so the load moves from tread
    to flange continuously where the two points coexist. It jumps, within |y| <= ``climb_limit``,
    across a node interval where (a) a slot valid at both nodes moves more than ``min_jump`` along
    the wheel while its contact angle turns by more than ``min_angle``, or (b) a loaded point (gap
    within ``loaded_gap`` of the node's lowest) vanishes or appears and the lowest point at the
    other node is that far away and turned that much: the surfaces are conformal there (two gap
    minima separated by a hump lower than the static approach), a wide patch that the Hertz
    points of the tables do not describe, and the dynamics of that wheel depend on the table step.

    Returns
    -------
    list of dict
        ``y_mm`` (the node before the jump), ``from_mm``/``to_mm`` (lateral position on the
        wheel profile from the flange back), ``jump_mm``, ``angle_from_rad``, ``angle_to_rad``;
        largest jump first.
    """
    out: list[dict] = []
    if len(y) < 2:
        return out
    valid = points[:, :, G.F_VALID] > 0.5
    inside = np.abs(np.asarray(y)) <= climb_limit + 1e-12
    gap = np.where(valid, points[:, :, G.F_GAP], np.inf)
    gmin = gap.min(axis=1)
    loaded = valid & (gap <= gmin[:, None] + loaded_gap)
    moves = (valid[:-1] & valid[1:]
             & (np.abs(np.diff(points[:, :, G.F_LAT_WHEEL], axis=0)) > min_jump)
             & (np.abs(np.diff(points[:, :, G.F_ANGLE], axis=0)) > min_angle))
    vanish = (loaded[:-1] & ~valid[1:]) | (loaded[1:] & ~valid[:-1])
    candidates = np.flatnonzero((moves.any(axis=1) | vanish.any(axis=1)) & inside[:-1] & inside[1:])
    for i in candidates:
        pairs = {(int(k), int(k)) for k in np.flatnonzero(moves[i])}
        lo1 = int(np.argmin(gap[i + 1]))
        lo0 = int(np.argmin(gap[i]))
        pairs |= {(int(k), lo1) for k in np.flatnonzero(loaded[i] & ~valid[i + 1]) if np.isfinite(gap[i + 1, lo1])}
        pairs |= {(lo0, int(k)) for k in np.flatnonzero(loaded[i + 1] & ~valid[i]) if np.isfinite(gap[i, lo0])}
        for a, b in sorted(pairs):
            w0, w1 = points[i, a, G.F_LAT_WHEEL], points[i + 1, b, G.F_LAT_WHEEL]
            turn = abs(points[i + 1, b, G.F_ANGLE] - points[i, a, G.F_ANGLE])
            if abs(w1 - w0) > min_jump and turn > min_angle:
                out.append({"y_mm": float(y[i] * 1e3), "from_mm": float(w0 * 1e3), "to_mm": float(w1 * 1e3),
                            "jump_mm": float(abs(w1 - w0) * 1e3),
                            "angle_from_rad": float(points[i, a, G.F_ANGLE]),
                            "angle_to_rad": float(points[i + 1, b, G.F_ANGLE])})
    return sorted(out, key=lambda j: -j["jump_mm"])


def table_jumps(points: np.ndarray, table, zero, assembly: TrackAssembly) -> list[dict]:
    """:func:`contact_jumps` of the points the solver interpolates.

    Branch tables (``TrackAssembly.points = "branches"``, a yaw range): every slot holds one branch,
    so a jump is a slot's own discontinuity (its point moving across the wheel between two nodes, or
    ending while loaded), checked in every yaw row (``yaw_mrad`` added). Otherwise the zero-yaw
    per-wheel table ``zero`` (slots reused per y, whose shared points the one-slot tables blend).
    """
    if assembly.points == "branches" and assembly.yaw_max > 0.0:
        out = []
        for j, psi in enumerate(table.yaw):
            out += [{**x, "yaw_mrad": float(psi * 1e3)}
                    for x in contact_jumps(points[j], table.y, assembly.climb_limit)]
        return sorted(out, key=lambda x: -x["jump_mm"])
    return contact_jumps(zero.points, zero.y, assembly.climb_limit)


class ProfilePairError(ValueError):
    """A wheel/rail profile pair whose contact table cannot carry the dynamics."""


def _profile_name(profile) -> str:
    meta = getattr(profile, "metadata", None) or {}
    return str(meta.get("source") or meta.get("standard") or "profile")


def check_table_continuity(table, wheel, rail, climb_limit: float, yaw: float | None = None) -> None:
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
    at = "" if yaw is None else f" at yaw {yaw * 1e3:.1f} mrad"
    idx = np.flatnonzero(valid & inside)
    if idx.size == 0:
        raise ProfilePairError(f"wheel {_profile_name(wheel)!r} on rail {_profile_name(rail)!r} ({table.side}): "
                               f"no contact point anywhere within |y| <= {climb_limit * 1e3:.0f} mm{at}")
    lo, hi = idx[0], idx[-1]
    holes = np.flatnonzero(~valid[lo:hi + 1]) + lo
    if holes.size:
        ys = table.y[holes] * 1e3
        raise ProfilePairError(
            f"wheel {_profile_name(wheel)!r} on rail {_profile_name(rail)!r} ({table.side} wheel): the contact "
            f"table has no contact point at y = {ys.min():.1f} … {ys.max():.1f} mm{at} ({holes.size} nodes) between "
            f"shifts with contact; the pair is not usable (the wheel would lose and regain contact there with a "
            f"step of the penetration); accepted: pairs with contact at every y within ±{climb_limit * 1e3:.0f} mm")


def augment_table(table, young_modulus: float, poisson_ratio: float, points: np.ndarray | None = None) -> np.ndarray:
    """(..., K, NTF) augmented fields of a table's points (..., K, NFIELD) (or of ``points``).

    ``T_RADIUS`` is the point's height below the axle, sqrt(r² − lead²) for a point at the lead
    on a wheel circle of radius r (the lever arm of the wheel's spin in the creepages); ``T_LEAD``
    the lead itself.
    """
    src = np.asarray(table.points if points is None else points, dtype=np.float64)
    shape = src.shape
    mirrors = _mirrored_rows(table, src)
    kept = [j for j in range(shape[0]) if j not in mirrors]
    rows = src[kept] if mirrors else src
    pts = np.ascontiguousarray(rows.reshape(-1, shape[-2], shape[-1]))
    angle = pts[:, :, G.F_ANGLE]
    aug = _augment(pts, np.cos(angle), np.sin(angle), effective_modulus(young_modulus, poisson_ratio),
                   float(poisson_ratio), KALKER_TABLE_A_LT_B, KALKER_TABLE_A_GT_B)
    aug = aug.reshape(*rows.shape[:-1], L.NTF)
    if not mirrors:
        return aug
    full = np.empty((*shape[:-1], L.NTF))
    full[kept] = aug
    for j, partner in mirrors.items():
        full[j] = full[partner]
        full[j, ..., L.T_LEAD] = -full[partner, ..., L.T_LEAD] + 0.0
    return full


def _mirrored_rows(table, src: np.ndarray) -> dict[int, int]:
    """Rows j of a (ψ, y, K, NFIELD) table at ψ < 0 that are the mirror image of the row at −ψ (every
    field equal but the longitudinal position and lead, negated: the yaw tables' −ψ rows,
    ``contact.geometry._raw_wheel_table``), each with that row: their augmented fields are the
    partner's with the lead negated (``_augment`` depends on the lead only through lead²)."""
    yaw = getattr(table, "yaw", None)
    if yaw is None or src.ndim != 4 or src.shape[0] != len(yaw) or len(yaw) < 2:
        return {}
    out = {}
    flip = np.ones(src.shape[-1])
    flip[[G.F_X_TRACK, G.F_LEAD]] = -1.0
    for j, psi in enumerate(yaw):
        partner = len(yaw) - 1 - j
        if psi < 0.0 and yaw[partner] == -psi and np.array_equal(src[j], src[partner] * flip):
            out[j] = partner
    return out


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
            r = pts[i, k, G.F_RADIUS]
            lead = pts[i, k, G.F_LEAD]
            out[i, k, L.T_RADIUS] = np.sqrt(r * r - lead * lead) if abs(lead) < r else r
            out[i, k, L.T_LEAD] = lead
            out[i, k, L.T_ANGLE] = pts[i, k, G.F_ANGLE]
            out[i, k, L.T_COS_ANGLE] = cos_angle[i, k]
            out[i, k, L.T_SIN_ANGLE] = sin_angle[i, k]
            out[i, k, L.T_LAT_WHEEL] = pts[i, k, G.F_LAT_WHEEL]
            out[i, k, L.T_LAT_RAIL] = pts[i, k, G.F_LAT_RAIL]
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
    _check_options(creep, assembly.overlaps)
    if assembly.points not in TABLE_POINTS:
        raise ValueError(f"TrackAssembly.points: unknown {assembly.points!r}; accepted: {list(TABLE_POINTS)}")
    cache: dict[tuple[int, int], tuple[int, int]] = {}
    tables = []
    labels = []
    jumps: list[dict] = []
    branched: list[str] = []
    one_slot = replace(assembly, points="lowest")
    branches = replace(assembly, points="branches")
    index = np.zeros((len(wheel_pairs), 2))
    for w, (wl, wr) in enumerate(wheel_pairs):
        key = (id(wl), id(wr))
        if key not in cache:
            track = G.WheelsetTrack(wl, wr, rail_left, rail_right, gauge=assembly.gauge,
                                    measuring_depth=assembly.measuring_depth, inclination=assembly.inclination,
                                    flange_back=assembly.flange_back, wheel_radius=assembly.wheel_radius)
            sides = []
            for side in ("left", "right"):
                wheel = wl if side == "left" else wr
                rail = rail_left if side == "left" else rail_right
                zero = G.wheel_rail_table(track, side, y_max=assembly.y_max, step=assembly.step,
                                          max_points=assembly.max_points, prominence=assembly.prominence)
                check_table_continuity(zero, wheel, rail, assembly.climb_limit)
                t = yaw_table(track, side, assembly, wheel, rail) if assembly.yaw_max > 0.0 else \
                    _zero_yaw_table(zero, track, side)
                if assembly.yaw_max <= 0.0:
                    pts = bridge_point_jumps(t.points)
                elif assembly.points == "branches":
                    pts = branch_points(t, track, assembly.max_jump)
                else:
                    pts = lowest_point(t.points)
                sides.append((side, wheel, rail, zero, t, pts))
            mode = assembly if assembly.points != "auto" else one_slot
            side_jumps = [table_jumps(pts, t, zero, mode) for _s, _w, _r, zero, t, pts in sides]
            if assembly.points == "auto" and assembly.yaw_max > 0.0 and any(side_jumps):
                # the one slot jumps across a wheel of the pair (conformal): every point in its own slot,
                # on both wheels (the left table stays the mirror image of the right's)
                sides = [(side, wheel, rail, zero, t, branch_points(t, track, assembly.max_jump))
                         for side, wheel, rail, zero, t, _pts in sides]
                side_jumps = [table_jumps(pts, t, zero, branches) for _s, _w, _r, zero, t, pts in sides]
                branched.append(f"{_profile_name(wl)} / {_profile_name(wr)} on {_profile_name(rail_left)} / "
                                f"{_profile_name(rail_right)}")
            ids = []
            for (side, wheel, rail, _zero, t, pts), found in zip(sides, side_jumps, strict=True):
                for j in found:
                    jumps.append({"pair": w + 1, "side": side, "wheel": _profile_name(wheel), **j})
                tables.append((t, augment_table(t, young_modulus, poisson_ratio, pts)))
                labels.append((_profile_name(wheel), _profile_name(rail), side))
                ids.append(len(tables) - 1)
            cache[key] = (ids[0], ids[1])
        index[w] = cache[key]
    # keep only the slots that are ever valid: the compiled interpolation costs in proportion to the slots
    kmax = max(aug.shape[2] for _t, aug in tables)
    used = np.zeros(kmax, bool)
    for _t, aug in tables:
        used[:aug.shape[2]] |= np.any(aug[..., L.T_VALID] > 0.5, axis=(0, 1))
    if not used.any():
        used[0] = True
    # a table's yaw range can be shorter than the assembly's (yaw_table): each row of ``data`` holds
    # its table's own (npsi, ny, kk, NTF) block, zero-padded to the longest
    kk = int(used.sum())
    header = np.zeros((len(tables), L.NTH))
    data = np.zeros((len(tables), max(aug.shape[0] * aug.shape[1] for _t, aug in tables) * kk * L.NTF))
    for i, (t, aug) in enumerate(tables):
        npsi, ny = aug.shape[:2]
        full = np.zeros((npsi, ny, kmax, L.NTF))
        full[:, :, :aug.shape[2]] = aug
        header[i] = (t.y[0], t.y[1] - t.y[0], float(ny), float(kk), float(L.NTF), t.yaw[0],
                     t.yaw[1] - t.yaw[0] if npsi > 1 else 1.0, float(npsi))
        block = np.ascontiguousarray(full[:, :, used, :]).reshape(-1)
        data[i, :block.size] = block
    cp = np.zeros(L.NCP)
    cp[L.CP_MODEL] = 1
    cp[L.CP_SHEAR_MODULUS] = young_modulus / (2.0 * (1.0 + poisson_ratio))
    cp[L.CP_POISSON] = poisson_ratio
    cp[L.CP_Y_LIMIT] = assembly.climb_limit
    cp[L.CP_K_POINTS] = kk
    desc = (f"profile tables: {len(tables)} wheels, K = {kk}, y in ±{assembly.y_max * 1e3:.0f} mm "
            f"(step {assembly.step * 1e3:g} mm), yaw in ±{assembly.yaw_max * 1e3:.0f} mrad "
            f"(step {assembly.yaw_step * 1e3:g} mrad, bilinear), climb limit {assembly.climb_limit * 1e3:.0f} mm")
    if branched:
        desc += f"; branch tables (the one-slot table jumped) for {', '.join(branched)}"
    setup = ContactSetup(cp, header, data, desc, tuple(sorted(jumps, key=lambda j: -j["jump_mm"])),
                         tuple(labels))
    return with_contact_options(setup, creep=creep, quasi_static_spin=quasi_static_spin,
                                rail_velocity_in_creepage=rail_velocity_in_creepage,
                                overlaps=assembly.overlaps), index


def _check_options(creep: str, overlaps: str) -> None:
    if creep not in CREEP_LAWS:
        raise ValueError(f"contact.creep: unknown {creep!r}; accepted: {sorted(CREEP_LAWS)}")
    if overlaps not in OVERLAPS:
        raise ValueError(f"TrackAssembly.overlaps: unknown {overlaps!r}; accepted: {list(OVERLAPS)}")


def with_contact_options(setup: ContactSetup, *, creep: str, quasi_static_spin: bool,
                         rail_velocity_in_creepage: bool, overlaps: str) -> ContactSetup:
    """``setup`` with the kernel's contact options set on a copy of its parameter vector.

    The creep law, the spin model, the rail velocity in the creepage and the overlap rule are
    read by the kernel at run time; the tables do not depend on them, so a cached setup serves
    every combination (``simulation._contact``)."""
    _check_options(creep, overlaps)
    cp = setup.cp.copy()
    cp[L.CP_CREEP] = CREEP_LAWS[creep]
    cp[L.CP_SPIN_QS] = 1.0 if quasi_static_spin else 0.0
    cp[L.CP_RAIL_VELOCITY] = 1.0 if rail_velocity_in_creepage else 0.0
    cp[L.CP_SHARE_OVERLAPS] = 1.0 if overlaps == "share" else 0.0
    return replace(setup, cp=cp)


def lowest_point(points: np.ndarray) -> np.ndarray:
    """(npsi, ny, 1, NFIELD): the lowest-gap contact point of every (ψ, y) node of a yaw table.

    The lowest-point search (merge depth 50 µm) mostly finds one point per node and moves it from
    tread to flange root to flange in jumps: one point vanishes at the node where the next
    appears, at a different y in every yaw row. Interpolated per physical point (the branch
    slots of :func:`~backend.physics.contact.geometry.wheel_rail_yaw_table`), a point then
    appears or vanishes under load (the nearest-node rule holds its gap over half a step; in
    the yard curve a flange-root point appeared with 164 kN in one step). The lowest point of every node in one slot is valid at
    every node, so the bilinear interpolation is continuous in (y, ψ) and blends the two points
    of a jump linearly over one grid cell, as :func:`bridge_point_jumps` does along y.
    """
    pts = np.asarray(points, dtype=float)
    gap = np.where(pts[..., G.F_VALID] > 0.5, pts[..., G.F_GAP], np.inf)
    k = np.argmin(gap, axis=-1)
    return np.ascontiguousarray(np.take_along_axis(pts, k[..., None, None], axis=-2))


#: what the solver's yaw tables hold per node (:attr:`TrackAssembly.points`); "auto": "lowest",
#: and "branches" for a wheel whose one-slot table jumps across the wheel (:func:`table_jumps`)
TABLE_POINTS = ("auto", "lowest", "branches")
#: what points of one wheel with overlapping Hertz patches carry (:attr:`TrackAssembly.overlaps`)
OVERLAPS = ("share", "sum")
#: Vertical approach above a node's lowest gap beyond which a table point carries no load [m]: a
#: branch's continuation past its end (:func:`branch_points`) stops once its gap is this far above the
#: lowest. The wheel's vertical approach is the normal Hertz approach δ = C_h N^(2/3) (Johnson 1985,
#: "Contact Mechanics", §4.2) over cos δ of the loaded point; for the table points of
#: tests/physics/contact/test_solver_tables.py at N = 300 kN (≈ 5 × the yard car's static wheel load,
#: above the flange forces of the yard runs) δ is 0.18–0.38 mm and the vertical approach up to
#: 0.76 mm (S1002/60E1, LMA/60N) … 1.37 mm (the iter288 pair's flange at δ ≈ 1.35 rad).
OPEN_GAP = 1.5e-3
#: the continuation of a branch stops after this many grid steps (8 mm of y) even if its gap has not opened:
#: on the tread the gap at a fixed rail point opens slowly (wheel and rail slopes differ little), and such
#: ends stay 0.28 mm (S1002/60E1) and 0.16 mm (LMA/60N) above the lowest point. With 150 steps (the whole
#: y range) the measured car7422 wheel on site_b_hr (the widened yard, worn-worn) lost its load for a sample
#: where a continuation ran off the wheel profile and opened at once. An end still loaded (within
#: LOADED_GAP) is reported by :func:`contact_jumps` of the branch table.
MAX_CONTINUATION = 40


def branch_points(table: G.WheelRailYawTable, track: G.WheelsetTrack, max_jump: float = 1e-3,
                  open_gap: float = OPEN_GAP, max_steps: int = MAX_CONTINUATION) -> np.ndarray:
    """(npsi, ny, K', NFIELD): every contact point of a yaw table's nodes in a slot of its own.

    Parameters
    ----------
    table : the side's (y, ψ) table (:func:`yaw_table`), its nodes' points in their first slots
    track : the WheelsetTrack it was built on (for the gap of a branch's continuation)
    max_jump : float  a point continues a branch if its rail position moves by at most this [m]
    open_gap : float  a continuation ends once its gap is this far above its node's lowest [m]
    max_steps : int  at most this many grid steps of continuation

    Returns
    -------
    float array
        Points joined into branches along y and ψ by continuity of their rail position
        (:func:`~backend.physics.contact.geometry._join_branches`), each branch continued past
        its ends by the geometry's own gap: at a node next to the branch (y, ψ and diagonal
        neighbours) where it is no gap minimum any more, the point keeps its rail point and the
        last fields of the node it came from, and its gap is the exact vertical separation of the
        wheel and that rail point at the node's (y, ψ)
        (:func:`~backend.physics.contact.geometry.gap_at_rail_points`); the continuation grows
        node by node until the gap exceeds the node's lowest by ``open_gap``. Branches whose
        nodes (continuations included) lie in one grid cell never share a slot.

    Notes
    -----
    A gap minimum ends where it merges with a neighbouring maximum (a fold of the gap function)
    or where the search merges it with a neighbour separated by a hump lower than its merge depth;
    there the gap at its rail point is continuous in y and ψ, so the continuation takes over the
    point's load without a step and releases it as the surfaces separate at the rate the profiles
    give, not at a fixed lift per cell. The kernel's interpolation drops a slot where its nearest
    node is invalid (:func:`~backend.physics.contact.geometry.wheel_rail_table_interpolate_yaw`):
    with every node next to an invalid one open, a point ends only where its gap has opened. Where
    the surfaces are conformal a node holds several minima and continuations within one contact
    patch (on worn pairs up to 13 of them, some at the same rail point). Summed, their Hertz forces
    would count that region several times; the kernel lets points of one wheel whose Hertz
    ellipses overlap share their force (``kernel.contact.share_overlaps``, the default
    ``TrackAssembly.overlaps = "share"``). The patch stays a set of Hertz ellipses, not one
    non-Hertzian patch (Piotrowski & Chollet 2005, Vehicle System Dynamics 43:455–483).
    """
    raw = np.asarray(table.points, dtype=float)
    npsi, ny, _kraw, nf = raw.shape
    valid = raw[..., G.F_VALID] > 0.5
    nres = valid.sum(axis=-1)
    lowest = np.where(valid, raw[..., G.F_GAP], np.inf).min(axis=-1)
    side = 1.0 if table.side == "right" else -1.0
    node_of, branch = G._join_branches(raw, nres, max_jump)
    entries: dict[int, dict[tuple[int, int], np.ndarray]] = {}
    for k, (j, i, p) in enumerate(node_of):
        entries.setdefault(int(branch[k]), {})[(j, i)] = raw[j, i, p]

    def loaded(b: int, n: tuple[int, int]) -> bool:
        return bool(entries[b][n][G.F_GAP] < lowest[n] + open_gap)

    front = {b: [n for n in e if loaded(b, n)] for b, e in entries.items()}
    for _step in range(max_steps):
        # each new node continues from its most loaded neighbour in the branch (y and ψ neighbours
        # before diagonal ones): a choice that does not depend on the grid's direction, so the
        # tables of the left and the right wheel stay mirror images
        best: dict[tuple[int, tuple[int, int]], tuple[float, int, float, tuple[int, int]]] = {}
        for b, nodes in front.items():
            for (j, i) in nodes:
                rank = round(float(entries[b][(j, i)][G.F_GAP] - lowest[j, i]), 9)
                y_local = round(side * float(entries[b][(j, i)][G.F_Y_TRACK]), 9)
                for dj in (-1, 0, 1):
                    for di in (-1, 0, 1):
                        m = (j + dj, i + di)
                        if 0 <= m[0] < npsi and 0 <= m[1] < ny and m not in entries[b]:
                            key = (rank, abs(dj) + abs(di), y_local, (j, i))
                            if (b, m) not in best or key[:3] < best[(b, m)][:3]:
                                best[(b, m)] = key
        if not best:
            break
        new = [(b, m, entries[b][key[3]]) for (b, m), key in best.items()]
        gaps = G.gap_at_rail_points(track, table.side, np.array([table.y[m[1]] for _b, m, _s in new]),
                                    np.array([table.yaw[m[0]] for _b, m, _s in new]),
                                    np.array([src[G.F_Y_TRACK] for _b, _m, src in new]))
        front = {}
        for (b, m, src), g in zip(new, gaps, strict=True):
            pt = src.copy()
            pt[G.F_GAP] = g if np.isfinite(g) else lowest[m] + open_gap
            entries[b][m] = pt
            if loaded(b, m):
                front.setdefault(b, []).append(m)
    slot = G._colour_branches({b: set(e) for b, e in entries.items()}, separation=1,
                              mirror=(npsi, ny) if side < 0 else None)
    kslots = max(slot.values()) + 1 if slot else 1
    out = np.zeros((npsi, ny, kslots, nf))
    for b, e in entries.items():
        for (j, i), pt in e.items():
            out[j, i, slot[b]] = pt
    return out


def _zero_yaw_table(t, track, side: str) -> G.WheelRailYawTable:
    """A per-wheel table over y at zero yaw as a one-row (y, ψ) table (no lead)."""
    sd = track._sides[side]
    return G.WheelRailYawTable(side, t.y, np.zeros(1), t.points[None], sd.wheel.source, sd.rail.source)


@dataclass(frozen=True)
class _ZeroYaw:
    """The ψ = 0 slice of a yaw table, shaped like a per-wheel table over y (checks, reports)."""

    side: str
    y: np.ndarray
    points: np.ndarray


def yaw_table(track, side: str, assembly: TrackAssembly, wheel, rail) -> G.WheelRailYawTable:
    """The per-wheel (y, ψ) table of :func:`profile_contact` for one side (TrackAssembly's grids).

    Each node is the contact module's lowest-point search at zero roll and the reference axle
    height (the nodes of :func:`~backend.physics.contact.geometry.wheel_rail_yaw_table`), up to
    ``max_points`` points per node in the first slots. A yaw row where, inside the climb limit,
    nodes without contact lie between nodes with contact (:func:`check_table_continuity`) ends
    the table's yaw range: the table keeps the rows with |ψ| below that row's (symmetric about ψ = 0),
    and a wheelset yawing beyond them stops its run as ``yaw_out_of_range`` naming that range
    (e.g. a very high worn flange whose lowest point at the ±40 mrad rows jumps from the hollow's
    field-side edge to the flange with no interior gap minimum in between, while its runs yaw by
    a few mrad). Raises :class:`ProfilePairError` naming wheel, rail, side, yaw and y range when
    the zero-yaw row itself has a hole. Nodes without contact towards the ends of the y range
    (the wheel off the rail head) take the nearest node's points of their yaw row (the kernel
    stops the run as derailed before it reads them).
    """
    if side not in ("left", "right"):
        raise ValueError(f"side must be 'left' or 'right'; got {side!r}")
    ys = G._shift_grid(assembly.y_max, assembly.step)
    psis = G._shift_grid(assembly.yaw_max, assembly.yaw_step)
    pts = np.zeros((psis.size, ys.size, assembly.max_points, G.NFIELD))
    holed: dict[int, ProfilePairError] = {}
    for j, psi in enumerate(psis):
        raw, nres = G._raw_wheel_table(track, side, ys, float(psi), assembly.max_points, 2e-3, assembly.prominence)
        pts[j] = raw
        try:
            check_table_continuity(_ZeroYaw(side, ys, raw), wheel, rail, assembly.climb_limit, yaw=float(psi))
        except ProfilePairError as exc:
            holed[j] = exc
            continue
        have = np.flatnonzero(nres > 0)
        for i in np.flatnonzero(nres == 0):
            pts[j, i] = raw[have[np.argmin(np.abs(have - i))]]
    centre = int(np.argmin(np.abs(psis)))
    if centre in holed:
        raise holed[centre]
    # symmetric about ψ = 0, as the grid (the branch colouring mirrors the left wheel's nodes)
    m = 0
    while centre - m - 1 >= 0 and centre + m + 1 < psis.size and not {centre - m - 1, centre + m + 1} & holed.keys():
        m += 1
    lo, hi = centre - m, centre + m
    sd = track._sides[side]
    return G.WheelRailYawTable(side, ys, psis[lo:hi + 1].copy(), pts[lo:hi + 1].copy(), sd.wheel.source,
                               sd.rail.source)
