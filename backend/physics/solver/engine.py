"""Run the compiled model: static initial state, stability bound, time loop, channels.

This is the plain-Python layer around :mod:`.kernel`: it prepares the arrays, finds the
static equilibrium (wheelset settlement into the Hertz contact), checks the time step
against the stability bound, calls :func:`.kernel.run_loop` in chunks of
:data:`CHUNK_STEPS` steps (Python runs between chunks: progress, cancellation), and turns
the records into named channels and an outcome.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from backend.physics.vehicle.consist import TrainModel

from . import kernel
from . import layout as L
from .kernel.checked import Workspace, check_state
from .kernel.common import RAIL_CONTACT_BETA
from .kernel.track import _contact_stiffness
from .kernel.track import _shape_index as shape_index
from .line_samples import LineSamples
from .zhai import stability_bound


class TimeStepError(ValueError):
    """The requested time step exceeds the stability bound (names the field)."""


class RunSizeError(ValueError):
    """The run's records would exceed :data:`MAX_RECORD_BYTES` (names the fields to change)."""


#: Steps per compiled call of the time loop. Between calls Python reports progress and checks
#: for cancellation (``run(on_chunk=...)``); a 6-car step costs ~0.3 ms, so a chunk is about a
#: second of a 6-car run and the call overhead (~0.1 ms) is below 0.1 % of a 1-car chunk.
CHUNK_STEPS = 4096
#: Largest record arrays a run allocates [bytes] (the channels copied out of them double it at
#: the end): refused before allocating, naming the fields that set the size.
MAX_RECORD_BYTES = 2 * 2**30


def record_floats(n_wheels: int, k_points: int, n_lim: int, n_couplers: int, n_wheelsets: int, n_cars: int,
                  n_dof: int, *, record_points: bool, record_state: bool) -> int:
    """Float64 values per record of :func:`run` (the arrays it hands to the loop)."""
    return (3 + n_wheels * L.NRW + (n_wheels * k_points * L.NRP if record_points else 0) + n_lim * L.NRL
            + n_couplers + 4 * n_wheelsets + 6 * n_cars + (2 * n_dof if record_state else 0))


@dataclass
class ContactSetup:
    """Contact parameters for the kernel: conical (``tables`` empty) or table-based."""

    cp: np.ndarray
    table_header: np.ndarray = field(
        default_factory=lambda: np.array([[-0.05, 0.1, 2.0, 1.0, float(L.NTF), 0.0, 1.0, 1.0]]))
    table_data: np.ndarray = field(default_factory=lambda: np.zeros((1, 2 * L.NTF)))
    description: str = ""
    # contact points jumping across a wheel in the tables (profile_contact.contact_jumps): the
    # distinct profile pairs, numbered from 1; largest jump first
    jumps: tuple = ()
    # per table row: (wheel profile, rail profile, side), for messages
    labels: tuple = ()


@dataclass
class Outcome:
    status: str
    message: str
    time_s: float
    chainage_m: float
    wheel: dict[str, Any] | None = None
    motor: dict[str, Any] | None = None  # the motor of an air_gap_closed outcome: {car, motor}

    def to_dict(self) -> dict[str, Any]:
        out = {"status": self.status, "message": self.message, "time_s": self.time_s,
               "chainage_m": self.chainage_m, "wheel": self.wheel}
        if self.motor is not None:
            out["motor"] = self.motor
        return out


@dataclass
class SimulationResult:
    channels: dict[str, np.ndarray]
    summary: dict[str, Any]
    outcome: Outcome
    model: TrainModel | None = None

    def save(self, out_dir) -> None:
        """Write ``channels.npz`` and ``summary.json`` into ``out_dir``."""
        import json
        from pathlib import Path

        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        np.savez_compressed(out / "channels.npz", allow_pickle=True, **self.channels)
        (out / "summary.json").write_text(json.dumps(self.summary, indent=2))


# The model, contact and line arrays in the order the kernels take them (between the state and the outputs).
_KernelArgs = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                    np.ndarray, float, float, np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                    np.ndarray, np.ndarray, np.ndarray]


def _args(model: TrainModel, contact: ContactSetup, line: LineSamples) -> _KernelArgs:
    return (model.body, model.conn, model.ws, model.rail, contact.cp, contact.table_header, contact.table_data,
            line.data, line.s0, line.ds, model.lim, model.lim_tab, model.gp, model.cpl, *model.track.args())


def accelerations(model: TrainModel, contact: ContactSetup, line: LineSamples, q, qd, s_ref, v, vdot=0.0,
                  record: bool = False):
    """One right-hand-side evaluation (Python entry; used for tests, linearisation, statics)."""
    q, qd = check_state(model, q, qd)
    acc = np.zeros(model.n_dof)
    w = Workspace.for_model(model, contact)
    kernel.rhs(q, qd, float(s_ref), float(v), float(vdot), *_args(model, contact, line), w.trk_work, w.frames, acc,
               record, w.rec_wheel, w.rec_pts, w.rec_lim, w.rec_cpl, w.status, w.work, w.cbuf, w.tp_all, w.cdamp,
               w.cwork)
    if record:
        return acc, {"wheel": w.rec_wheel, "points": w.rec_pts, "lim": w.rec_lim, "coupler": w.rec_cpl,
                     "status": w.status, "creep_damping": w.cdamp, "contact_points": w.cbuf}
    return acc


#: κ of the implicit creep-damping treatment (:func:`kernel.creep_filter`); 0 = explicit
CREEP_KAPPA = {"implicit": 1.0, "explicit": 0.0}


def creep_dof_map(model: TrainModel) -> tuple[np.ndarray, np.ndarray]:
    """Global DOF index and mass of each local DOF of the wheelset creep blocks.

    Local order (:data:`kernel.NCD`): wheelset x, y, z, roll, yaw, left rail y, z, right rail
    y, z; −1 (mass 1) where there is no DOF (a rigid rail).
    """
    nws = model.ws.shape[0]
    nbd = 6 * model.n_bodies
    cidx = np.full((nws, kernel.NCD), -1, np.int64)
    cmass = np.ones((nws, kernel.NCD))
    for w in range(nws):
        ib = int(model.ws[w, L.W_BODY])
        o = 6 * ib
        b = model.body[ib]
        for j, (dof, mass) in enumerate(((0, b[L.B_MASS]), (1, b[L.B_MASS]), (2, b[L.B_MASS]), (3, b[L.B_IX]),
                                         (5, b[L.B_IZ]))):
            cidx[w, j] = o + dof
            cmass[w, j] = mass
        for side in range(2):
            iw = 2 * w + side
            if model.rail[iw, L.R_RIGID] < 0.5:
                for k in range(2):
                    cidx[w, 5 + 2 * side + k] = nbd + 2 * iw + k
                    cmass[w, 5 + 2 * side + k] = model.rail[iw, L.R_MASS]
    return cidx, cmass


def creep_damping_matrix(model: TrainModel, contact: ContactSetup, line: LineSamples, q, qd, s_ref, v,
                         dofs: np.ndarray, w: int) -> np.ndarray:
    """M⁻¹C of wheelset ``w``'s creep block at (q, q̇), over the global DOFs ``dofs``."""
    _, rec = accelerations(model, contact, line, q, qd, s_ref, v, record=True)
    cidx, cmass = creep_dof_map(model)
    pos = {int(d): i for i, d in enumerate(dofs)}
    out = np.zeros((len(dofs), len(dofs)))
    c = rec["creep_damping"][w]
    for i in range(kernel.NCD):
        for j in range(kernel.NCD):
            gi, gj = int(cidx[w, i]), int(cidx[w, j])
            if gi in pos and gj in pos:
                out[pos[gi], pos[gj]] = c[i, j] / cmass[w, i]
    return out


def static_state(model: TrainModel, contact: ContactSetup, line: LineSamples, s_ref: float,
                 v: float = 0.0) -> np.ndarray:
    """State with every wheelset settled into its contact (vertical force balance).

    Bisection per wheelset on its vertical acceleration (monotone in the settlement), then
    the bogies and car body of each car follow by the mean settlement so the suspension
    keeps its preload. Lumped rails start at zero deflection (their preload is the static load),
    flexible rails in their static deflection under the static wheel loads.
    """
    n = model.n_dof
    q = np.zeros(n)
    qd = np.zeros(n)
    # every body starts on the local track centre of the irregular rails
    sb = s_ref + model.body[:, L.B_OFFSET]
    grid = line.s
    yl = np.interp(sb, grid, line.data[:, L.L_Y_LEFT])
    yr = np.interp(sb, grid, line.data[:, L.L_Y_RIGHT])
    zl = np.interp(sb, grid, line.data[:, L.L_Z_LEFT])
    zr = np.interp(sb, grid, line.data[:, L.L_Z_RIGHT])
    base_y = 0.5 * (yl + yr)
    base_z = 0.5 * (zl + zr)
    q[6 * np.arange(model.n_bodies) + 1] = base_y
    q[6 * np.arange(model.n_bodies) + 2] = base_z
    wsb = model.ws[:, L.W_BODY].astype(int)
    if model.track.on:
        # the flexible rails start in their static deflection under the standing train
        offs = model.body[model.ws[:, L.W_BODY].astype(int), L.B_OFFSET]
        off = model.track.offset
        q[off:off + model.track.n_modal] = model.track.static_state(s_ref, offs, model.ws[:, L.W_CAR],
                                                                    model.static_wheel_load)
    lo = np.full(len(wsb), -0.01)
    hi = np.full(len(wsb), 0.01)
    cars = model.body[:, L.B_CAR].astype(int)
    kinds = model.body[:, L.B_KIND].astype(int)
    for _ in range(3):
        for _it in range(60):
            mid = 0.5 * (lo + hi)
            q[6 * wsb + 2] = base_z[wsb] + mid
            acc = accelerations(model, contact, line, q, qd, s_ref, v)
            az = acc[6 * wsb + 2]
            # az > 0: still falling -> settle deeper
            lo = np.where(az > 0, mid, lo)
            hi = np.where(az > 0, hi, mid)
        zset = 0.5 * (lo + hi)
        q[6 * wsb + 2] = base_z[wsb] + zset
        # bodies follow the mean settlement of their car
        for c in np.unique(cars):
            sel = np.nonzero((cars == c) & (kinds != 2))[0]
            wsel = model.ws[:, L.W_CAR].astype(int) == c
            if np.any(wsel) and sel.size:
                q[6 * sel + 2] = base_z[sel] + zset[wsel].mean()
        lo = zset - 2e-4
        hi = zset + 2e-4
    return q


def linearise(model: TrainModel, contact: ContactSetup, line: LineSamples, q0, qd0, s_ref, v, eps_q=1e-7,
              eps_v=1e-5, dofs: np.ndarray | None = None):
    """Jacobians J_q = ∂q̈/∂q, J_v = ∂q̈/∂q̇ by central differences at (q0, qd0), restricted to
    ``dofs`` (default all movable DOFs; rigid rails are dropped)."""
    n = model.n_dof
    if dofs is None:
        keep = np.ones(n, bool)
        nbd = 6 * model.n_bodies
        for iw in range(model.n_wheels):
            if model.rail[iw, L.R_RIGID] > 0.5:
                keep[nbd + 2 * iw: nbd + 2 * iw + 2] = False
        dofs = np.nonzero(keep)[0]
    m = len(dofs)
    jq = np.zeros((m, m))
    jv = np.zeros((m, m))
    for col, i in enumerate(dofs):
        qp = q0.copy()
        qm = q0.copy()
        qp[i] += eps_q
        qm[i] -= eps_q
        jq[:, col] = (accelerations(model, contact, line, qp, qd0, s_ref, v)
                      - accelerations(model, contact, line, qm, qd0, s_ref, v))[dofs] / (2 * eps_q)
        vp = qd0.copy()
        vm = qd0.copy()
        vp[i] += eps_v
        vm[i] -= eps_v
        jv[:, col] = (accelerations(model, contact, line, q0, vp, s_ref, v)
                      - accelerations(model, contact, line, q0, vm, s_ref, v))[dofs] / (2 * eps_v)
    return jq, jv


def _wheelset_dofs(model: TrainModel, w: int) -> np.ndarray:
    ob = 6 * int(model.ws[w, L.W_BODY])
    dofs = list(range(ob, ob + 6))
    nbd = 6 * model.n_bodies
    for side in range(2):
        iw = 2 * w + side
        if model.rail[iw, L.R_RIGID] < 0.5:
            dofs += [nbd + 2 * iw, nbd + 2 * iw + 1]
    return np.asarray(dofs)


def _wheel_shape_row(model: TrainModel, w: int, s_ref: float) -> np.ndarray:
    """Wheelset ``w``'s row of its window's mode shapes (both wheels of a wheelset share it), on the
    kernel's cell of the mode-shape grid."""
    trk, tab = model.track.trk, model.track.tab
    x = s_ref + model.body[int(model.ws[w, L.W_BODY]), L.B_OFFSET] - trk[int(model.ws[w, L.W_CAR]), L.TK_X0]
    i, f = shape_index(trk, x)
    return tab[i] * (1.0 - f) + tab[i + 1] * f


def contact_stiffness_matrix(model: TrainModel, contact: ContactSetup, line: LineSamples, q: np.ndarray,
                             s_ref: float, v: float, dofs: np.ndarray) -> np.ndarray:
    """M⁻¹ Jᵀ S J over the global DOFs ``dofs`` (the leading wheelset and its car's window modes) at
    state q: S the tangent normal contact stiffness of every wheelset on that window
    (:func:`kernel.track._contact_stiffness`, as ``flexible_creep_filter`` takes it), J its local
    coordinates (the wheelset's DOFs where they are in ``dofs``; the rail heads' lateral
    y + h φ and vertical z from the mode shapes at the wheel)."""
    _, rec = accelerations(model, contact, line, q, np.zeros_like(q), s_ref, v, record=True)
    cbuf = rec["contact_points"]
    cidx, cmass = creep_dof_map(model)
    trk = model.track.trk
    head = trk[0, L.TK_HEAD]
    r = model.track.modes
    b = [int(trk[0, L.TK_BLOCK + d]) for d in range(4)]
    pos = {int(d): i for i, d in enumerate(dofs)}
    mass = np.ones(len(dofs))
    out = np.zeros((len(dofs), len(dofs)))
    for w in range(model.ws.shape[0]):
        win = int(model.ws[w, L.W_CAR])
        base = int(trk[win, L.TK_OFFSET])
        if base not in pos:
            continue
        jac = np.zeros((kernel.NCD, len(dofs)))
        for i in range(5):
            if int(cidx[w, i]) in pos:
                jac[i, pos[int(cidx[w, i])]] = 1.0
                mass[pos[int(cidx[w, i])]] = cmass[w, i]
        sh = _wheel_shape_row(model, w, s_ref)
        for side in range(2):
            o = base + side * r
            cols = [pos[o + m] for m in range(r)]
            ry = 5 + 2 * side
            jac[ry, cols[b[0]:b[1]]] = sh[b[0]:b[1]]
            jac[ry, cols[b[2]:b[3]]] = head * sh[b[2]:b[3]]
            jac[ry + 1, cols[b[1]:b[2]]] = sh[b[1]:b[2]]
        s_loc = np.zeros((kernel.NCD, kernel.NCD))
        _contact_stiffness(s_loc, cbuf, w, 1.0)
        out += jac.T @ s_loc @ jac
    return out / mass[:, None]


def rail_modes_bound(model: TrainModel) -> float:
    """The explicit step's bound on the flexible rails' own modes with their modal damping: each a
    damped 1-DOF oscillator (ω_m², c_m of ``model.track.modal``), bounded below 2/ω_m by its damping (the top
    vertical mode of the yard's window, 1179 Hz with ζ 0.11: 2.17 × 10⁻⁴ s against 2/ω 2.70 × 10⁻⁴ s).
    The implicit treatment takes that damping implicitly (``flexible_creep_filter``'s W) and is
    bounded by the undamped 2/ω_m instead."""
    omega2, damp = model.track.modal[0], model.track.modal[1]
    return min(stability_bound(np.array([[-w2]]), np.array([[-c]]))["time_step_bound_s"]
               for w2, c in zip(omega2, damp, strict=True) if w2 > 0.0)


def _flexible_contact_bound(model: TrainModel, contact: ContactSetup, line: LineSamples, q0: np.ndarray,
                            s_ref: float, v: float, beta: float = 0.0, load_factor: float = 2.0) -> tuple[float, float]:
    """(Δt bound, ω_max) of the leading wheelset on the flexible rails' kept modes (undamped): the
    wheel-on-rail contact mode, stiffer than the rails' own modes or the wheelset's alone.

    ``beta`` = 0: the explicit step, 2/ω_max (Zhai's ω Δt < 2), at the states' loads (the caller
    scales it for higher loads). ``beta`` > 0: the step of ``kernel.flexible_creep_filter`` with the
    contacts' normal stiffness S treated implicitly, whose modes step at the eigenvalues ω_eff² of
    (I + β Δt² M⁻¹ S̃)⁻¹ (−J_q): the largest Δt with ω_eff(Δt) Δt ≤ 2 (ω_eff Δt grows with Δt;
    bisection to 1 %), over both states, with the contact stiffness in J_q and in S̃ raised by
    ``load_factor``^(1/3) (Hertz: k ∝ N^(1/3)) to cover wheel loads up to that multiple of the
    states'. That bound is the step's own: the filtered contact modes stay below ω_eff Δt = 1/√β at
    any load, and what bounds it is the rails' own modes (fastener stiffness, the modes' cut-off)."""
    off = model.track.offset  # the leading car's window
    dofs = np.concatenate([_wheelset_dofs(model, 0), np.arange(off, off + 2 * model.track.modes)])
    omega = 0.0
    filtered_omega = 0.0
    bound = float("inf")
    eye = np.eye(len(dofs))
    for q in (q0, _flange_state(model, contact, line, q0, s_ref, v)):
        jq, _ = linearise(model, contact, line, q, np.zeros_like(q), s_ref, v, dofs=dofs)
        om = float(np.sqrt(max(float(np.linalg.eigvals(-jq).real.max()), 0.0)))
        omega = max(omega, om)
        if om <= 0.0:
            continue
        if beta <= 0.0:
            bound = min(bound, 2.0 / om)
            continue
        stiff = contact_stiffness_matrix(model, contact, line, q, s_ref, v, dofs)
        c = load_factor ** (1.0 / 3.0)
        kq = -jq + (c - 1.0) * stiff
        kf = c * beta * stiff

        def omega_eff2(dt: float) -> float:
            return float(np.linalg.eigvals(np.linalg.solve(eye + dt * dt * kf, kq)).real.max())  # noqa: B023

        def stable(dt: float) -> bool:
            return omega_eff2(dt) * dt * dt <= 4.0

        lo, hi = 2.0 / om, 1e-2  # the explicit bound holds: the filter only lowers the frequencies
        assert stable(lo), "the filtered contact modes at the explicit bound"
        if stable(hi):
            lo = hi
        while hi / lo > 1.01:
            mid = float(np.sqrt(lo * hi))
            if stable(mid):
                lo = mid
            else:
                hi = mid
        if lo < bound:
            bound = lo
            filtered_omega = float(np.sqrt(max(omega_eff2(lo), 0.0)))
    if beta > 0.0 and math.isfinite(bound):
        # the filtered bound's governing frequency (the rails' own top mode on the yard), not the
        # unfiltered contact mode's
        omega = filtered_omega
    if beta <= 0.0:
        bound = min(bound, rail_modes_bound(model))
    return bound, omega


def rail_point_mobility(model: TrainModel, s_ref: float) -> np.ndarray:
    """(n_wheels, 2): the inverse effective mass [1/kg] of each wheel's contact point on its
    flexible rail, head lateral (y + h φ) and vertical. The window's modes are mass-normalised, so
    a force F at the point accelerates it by Σ φ_m(x)² F (h² Σ φ_m(x)² for the roll modes, loaded
    by the moment h F)."""
    trk = model.track.trk
    head = trk[0, L.TK_HEAD]
    blocks = [int(trk[0, L.TK_BLOCK + d]) for d in range(4)]
    out = np.zeros((model.n_wheels, 2))
    for iw in range(model.n_wheels):
        sh = _wheel_shape_row(model, iw // 2, s_ref)
        g = [float(np.sum(sh[blocks[d]:blocks[d + 1]] ** 2)) for d in range(3)]
        out[iw] = (g[0] + head * head * g[2], g[1])
    return out


def rail_creep_rate(model: TrainModel, contact: ContactSetup, line: LineSamples, q: np.ndarray, s_ref: float,
                    v: float) -> float:
    """λ = max c G [1/s] over the leading car's wheels at state q: the creep damping c of the rail's
    own rate in the creepage (f/v, Kalker; the diagonal of the creep block, on this track the
    saturated law's secant: at most 2 % above its tangent on the yard) on the effective mass 1/G of
    the wheel's contact point on its flexible rail (:func:`rail_point_mobility`)."""
    mob = rail_point_mobility(model, s_ref)
    _, rec = accelerations(model, contact, line, q, np.zeros_like(q), s_ref, v, record=True)
    lam = 0.0
    for w in range(min(4, model.ws.shape[0])):
        c = rec["creep_damping"][w]
        for side in range(2):
            for k in range(2):
                j = 5 + 2 * side + k
                lam = max(lam, float(c[j, j]) * mob[2 * w + side, k])
    return lam


def _rail_creep_bound(model: TrainModel, contact: ContactSetup, line: LineSamples, q0: np.ndarray,
                      s_ref: float, v: float) -> tuple[float, float]:
    """(Δt bound, λ_max) of the creep damping on the flexible rails' contact points, explicit.

    Zhai's velocity update is the two-step Adams–Bashforth rule, stable on ẋ = −λ x for λΔt ≤ 1
    (:func:`rail_creep_rate` gives λ). Taken at the static state and in flange contact (the flange
    point's creep coefficients are the largest)."""
    if v <= 1e-3 or int(contact.cp[L.CP_CREEP]) == 0:
        return float("inf"), 0.0
    lam = max(rail_creep_rate(model, contact, line, q, s_ref, v)
              for q in (q0, _flange_state(model, contact, line, q0, s_ref, v)))
    return (1.0 / lam if lam > 0 else float("inf")), lam


def _flange_state(model: TrainModel, contact: ContactSetup, line: LineSamples, q0: np.ndarray, s_ref: float,
                  v: float, angle: float = 0.9) -> np.ndarray:
    """``q0`` with the leading wheelset shifted right 0.3 mm beyond where its right wheel's steepest
    loaded contact angle reaches ``angle`` [rad] (flange contact: the lateral contact stiffness there,
    on the rail's light roll and lateral modes, is the stiffest coupling), or by 12.3 mm if it never
    does."""
    o = 6 * int(model.ws[0, L.W_BODY])
    lo, hi = 0.0, 0.012
    q = q0.copy()
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        q[o + 1] = q0[o + 1] + mid
        _, rec = accelerations(model, contact, line, q, np.zeros_like(q), s_ref, v, record=True)
        if rec["wheel"][1, L.RW_MAX_ANGLE] >= angle:
            hi = mid
        else:
            lo = mid
    # into the flange contact, clear of the point of its onset (where a finite difference straddles
    # a contact point that appears)
    q[o + 1] = q0[o + 1] + hi + 3e-4
    return q


def time_step_bound(model: TrainModel, contact: ContactSetup, line: LineSamples, s_ref: float, v: float,
                    q0: np.ndarray | None = None, load_factor: float = 2.0,
                    creep_damping: str = "explicit", rail_contact: tuple[float, float] | None = None) -> dict:
    """Stability bound of Zhai's method for this model at speed v.

    The stiffest modes of the model are local to a wheelset: its contact with the lumped
    rail masses (Hertz stiffness) and the creep damping f/v on the wheelset and rail DOFs.
    The bound is the smallest over the wheelsets of the leading car of the bound of the
    subsystem (wheelset + its rails, the rest held), linearised at the static state
    (:func:`.zhai.stability_bound`). Contact stiffness grows as N^{1/3} and creep damping as
    N^{2/3}, so the bound is scaled by ``load_factor^{-1/3}`` to cover wheel loads up to
    ``load_factor`` times static. With ``creep_damping="implicit"`` the bound is that of the
    step the kernel takes: accelerations filtered by (I + κΔt M⁻¹C)⁻¹ (:func:`kernel.creep_filter`).
    On a flexible track the contact-on-rail-modes bound (:func:`_flexible_contact_bound`) of the
    explicit step does not depend on the creep damping: ``rail_contact`` = (``rail_contact_bound_s``,
    ``rail_contact_omega_rad_s``) of an earlier call at the same state reuses it. With the rails'
    rates in and the implicit treatment the filter takes the contact stiffness too, and the bound is
    computed afresh.
    """
    if q0 is None:
        q0 = static_state(model, contact, line, s_ref, v)
    kappa = CREEP_KAPPA[creep_damping]
    best: dict | None = None
    n_ws = min(4, model.ws.shape[0])
    for w in range(n_ws):
        dofs = _wheelset_dofs(model, w)
        jq, jv = linearise(model, contact, line, q0, np.zeros_like(q0), s_ref, v, dofs=dofs)
        filt = None
        if kappa > 0 and v > 1e-3:
            filt = creep_damping_matrix(model, contact, line, q0, np.zeros_like(q0), s_ref, v, dofs, w)
        out = stability_bound(jq, jv, filter_matrix=filt, kappa=kappa)
        if best is None or out["time_step_bound_s"] < best["time_step_bound_s"]:
            best = out
    assert best is not None, "the model has no wheelset"
    best = dict(best)
    filtered_bound = float("inf")
    if model.track.on:
        # the damped bound above holds the flexible rails (the creep damping acts on the wheelset);
        # the contact mode on the rails' modes bounds the step too (ω Δt < 2, Zhai 1996)
        # with the rails' rates in and the implicit treatment, the filter takes the contacts' normal
        # stiffness too (kernel.flexible_creep_filter): its bound is the filtered modes'
        beta = RAIL_CONTACT_BETA if contact.cp[L.CP_RAIL_VELOCITY] > 0.5 and kappa > 0.0 else 0.0
        und, omega = rail_contact if rail_contact is not None and beta == 0.0 else \
            _flexible_contact_bound(model, contact, line, q0, s_ref, v, beta, load_factor)
        best["rail_contact_bound_s"] = und
        best["rail_contact_omega_rad_s"] = omega
        if beta > 0.0:
            filtered_bound = und  # it covers the load factor itself (below)
        if beta == 0.0 and und < best["time_step_bound_s"]:
            best["time_step_bound_s"] = und
            best["omega_max_rad_s"] = omega
        if contact.cp[L.CP_RAIL_VELOCITY] > 0.5 and kappa == 0.0:
            # the rails' rates in the creepages: the creep damping on the rails' contact points bounds
            # the explicit step; the implicit one (kernel.flexible_creep_filter solves the wheelsets and
            # the rails' modes together) takes the damped rates at λΔt / (1 + κλΔt) < 1 at any step
            creep_bound, lam = _rail_creep_bound(model, contact, line, q0, s_ref, v)
            # creep damping grows as N^(2/3): the load factor once more on top of the N^(1/3) below
            creep_bound *= load_factor ** (-1.0 / 3.0)
            best["rail_creep_bound_s"] = creep_bound
            best["rail_creep_lambda_per_s"] = lam
            if creep_bound < best["time_step_bound_s"]:
                best["time_step_bound_s"] = creep_bound
    best["load_factor"] = load_factor
    best["linear_bound_s"] = best["time_step_bound_s"]
    best["time_step_bound_s"] = best["time_step_bound_s"] * load_factor ** (-1.0 / 3.0)
    if filtered_bound < best["time_step_bound_s"]:
        best["time_step_bound_s"] = filtered_bound
        best["linear_bound_s"] = filtered_bound
        best["omega_max_rad_s"] = best["rail_contact_omega_rad_s"]
    best["creep_damping"] = creep_damping
    return best


def run(
    model: TrainModel,
    contact: ContactSetup,
    line: LineSamples,
    speed_profile: np.ndarray,
    *,
    start: float,
    stop: float | None = None,
    duration: float | None = None,
    dt: float = 1e-4,
    record_rate: float = 200.0,
    record_state: bool = False,
    q0: np.ndarray | None = None,
    qd0: np.ndarray | None = None,
    check_step: bool = True,
    stability: dict | None = None,
    creep_damping: str = "explicit",
    record_points: bool = True,
    on_chunk: Callable[[float], None] | None = None,
    chunk_steps: int = CHUNK_STEPS,
) -> SimulationResult:
    """Integrate the model from reference chainage ``start`` until ``stop`` or ``duration``.

    Parameters
    ----------
    speed_profile : (n, 2) array of (chainage [m], speed [m/s]); one row = constant speed
    start, stop : reference chainage (leading car centre) [m]
    duration : maximum simulated time [s]
    dt : time step [s]; refused above the stability bound when ``check_step``
    record_rate : [Hz]
    creep_damping : "explicit" (default) or "implicit" (:func:`kernel.creep_filter`)
    record_points : record the per-contact-point channels (the largest record: wheels × points ×
        14 fields per sample; a 6-car run at 5 km/h on the yard line holds ≈ 1.9 GB of them)
    on_chunk : called with the fraction of the steps done after each chunk of ``chunk_steps``
        steps (not after the last); an exception it raises (a cancelled job) ends the run
    chunk_steps : steps per compiled call; the results do not depend on it
    """
    sp = np.atleast_2d(np.asarray(speed_profile, float))
    v0, _ = kernel.speed_at(sp, float(start))
    if q0 is None:
        q0 = static_state(model, contact, line, start, v0)
    q = np.array(q0, float)
    qd = np.zeros_like(q) if qd0 is None else np.array(qd0, float)
    if stability is None and check_step:
        stability = time_step_bound(model, contact, line, start, v0, q0=q, creep_damping=creep_damping)
    if check_step and stability is not None and dt > stability["time_step_bound_s"]:
        raise TimeStepError(
            f"solver.time_step_s: {dt:.3g} s exceeds the stability bound {stability['time_step_bound_s']:.3g} s "
            f"(stiffest mode ω = {stability['omega_max_rad_s']:.4g} rad/s); use a smaller step"
        )
    if duration is None:
        if stop is None:
            raise ValueError("run: give stop chainage or duration")
        vmin = max(float(np.min(sp[:, 1])), 1e-3)
        duration = (stop - start) / vmin * 1.05 + 10 * dt
    s_stop = float(stop) if stop is not None else np.inf
    n_steps = int(np.ceil(duration / dt))
    rec_every = max(1, int(round(1.0 / (record_rate * dt))))
    nrec = n_steps // rec_every + 2
    nwh = model.n_wheels
    kp = int(contact.cp[L.CP_K_POINTS])
    ncar = model.car_body_index.shape[0]
    size = 8 * nrec * record_floats(nwh, kp, model.lim.shape[0], model.cpl.shape[0], model.ws.shape[0], ncar,
                                    model.n_dof, record_points=record_points, record_state=record_state)
    if size > MAX_RECORD_BYTES:
        raise RunSizeError(
            f"solver.record_rate_hz, channels: {nrec} records of {size / nrec / 1e3:.1f} kB would take "
            f"{size / 2**30:.1f} GiB, over the {MAX_RECORD_BYTES / 2**30:g} GiB limit; lower the record rate, "
            "shorten the run (line.start_chainage_m / end_chainage_m, solver.max_simulated_time_s) or drop the "
            "'contact_points' / 'state' channels")
    out_t = np.zeros(nrec)
    out_s = np.zeros(nrec)
    out_v = np.zeros(nrec)
    out_wheel = np.zeros((nrec, nwh, L.NRW))
    out_pts = np.zeros((nrec, nwh, kp if record_points else 0, L.NRP))
    out_lim = np.zeros((nrec, model.lim.shape[0], L.NRL))
    out_cpl = np.zeros((nrec, model.cpl.shape[0]))
    out_ws = np.zeros((nrec, model.ws.shape[0], 4))
    out_car = np.zeros((nrec, ncar, 3, 2))
    out_state = np.zeros((nrec if record_state else 0, 2, model.n_dof))
    status = np.zeros(4, np.int64)
    a_prev = np.zeros_like(q)  # the previous step's accelerations, carried from chunk to chunk
    clock = np.array([float(start), 0.0])  # (reference chainage, time) at the next chunk's start
    cidx, cmass = creep_dof_map(model)
    chunk = max(1, int(chunk_steps))
    wall0 = time.perf_counter()
    step0 = nr = 0
    while True:
        nr = kernel.run_loop(q, qd, float(clock[0]), float(clock[1]), float(dt), n_steps, rec_every, sp,
                             *_args(model, contact, line), model.track.shift, model.car_body_index, out_t, out_s, out_v, out_wheel,
                             out_pts, out_lim, out_cpl, out_ws, out_car, out_state, s_stop, status,
                             CREEP_KAPPA[creep_damping], cidx, cmass, a_prev, step0, step0 + chunk, nr, clock)
        if status[3] == 1:
            break
        step0 += chunk
        if on_chunk is not None:
            on_chunk(step0 / (n_steps + 1))
    wall = time.perf_counter() - wall0
    steps = int(status[2])
    code = int(status[0])
    t_end = steps * dt
    ch = _channels(model, nr, out_t, out_s, out_v, out_wheel, out_pts, out_lim, out_cpl, out_ws, out_car,
                   out_state if record_state else None)
    s_end = float(out_s[nr - 1]) if nr else float(start)
    wheel = None
    if code != L.OK:
        iw = int(status[1])
        if 0 <= iw < nwh:
            car, axle, side = model.wheel_labels[iw]
            wheel = {"car": car, "axle": axle, "side": side}
        msg = {
            L.DERAILED: "a wheel left its rail (lateral displacement beyond the contact range)",
            L.DIVERGED: "the solution diverged (non-finite or runaway state)",
        }.get(code, "stopped")
        if code == L.YAW_RANGE:
            msg = _yaw_range_message(model, contact, iw)
        motor = None
        if code == L.AIR_GAP_CLOSED:
            wheel = None
            if 0 <= iw < model.lim.shape[0]:
                car = int(model.lim[iw, L.M_CAR]) + 1
                first = [i for i in range(model.lim.shape[0]) if int(model.lim[i, L.M_CAR]) == car - 1][0]
                motor = {"car": car, "motor": iw - first + 1}
            msg = "a linear motor touched its reaction plate (air gap <= 0)"
        where = f" at t = {t_end:.4f} s, reference chainage {s_end:.2f} m"
        if motor:
            where += f", car {motor['car']} motor {motor['motor']}"
        if wheel:
            where += f", car {wheel['car']} axle {wheel['axle']} {wheel['side']} wheel"
        outcome = Outcome(L.STATUS_NAMES.get(code, "stopped"), msg + where, t_end, s_end, wheel, motor)
    else:
        outcome = Outcome("completed", "run completed", t_end, s_end, None)
    summary = summarise(model, ch, wall, steps, dt, outcome, stability)
    return SimulationResult(ch, summary, outcome, model)


def _yaw_range_message(model: TrainModel, contact: ContactSetup, iw: int) -> str:
    """The wheel, rail, side and yaw range of a wheel whose wheelset yawed beyond its contact table."""
    if not (0 <= iw < model.n_wheels):
        return "a wheelset's yaw left the contact tables' yaw range"
    w, side = divmod(iw, 2)
    itab = int(model.ws[w, L.W_TAB_R if side else L.W_TAB_L])
    h = contact.table_header[itab]
    lo = h[L.TH_YAW0]
    hi = lo + h[L.TH_DYAW] * (h[L.TH_NYAW] - 1.0)
    wheel, rail, sd = contact.labels[itab] if itab < len(contact.labels) else ("?", "?", ("left", "right")[side])
    return (f"the wheelset yaw left the contact table's range [{lo * 1e3:.1f}, {hi * 1e3:.1f}] mrad "
            f"({sd} wheel {wheel!r} on rail {rail!r}); the run stops there rather than extrapolating the contact")


def _channels(model, nr, out_t, out_s, out_v, out_wheel, out_pts, out_lim, out_cpl, out_ws, out_car, out_state):
    offs = model.body[model.ws[:, L.W_BODY].astype(int), L.B_OFFSET]
    w = out_wheel[:nr]
    p = out_pts[:nr]
    ch = {
        "time": out_t[:nr].copy(),
        "reference_chainage": out_s[:nr].copy(),
        "speed": out_v[:nr].copy(),
        "wheelset_chainage": (out_s[:nr][None, :] + offs[:, None]),
        "wheel_lateral_force_Q": w[:, :, L.RW_Q].T.copy(),
        "wheel_vertical_force_P": w[:, :, L.RW_P].T.copy(),
        "wheel_lateral_force_track": w[:, :, L.RW_FY].T.copy(),
        "wheel_lateral_displacement_rel_rail": w[:, :, L.RW_YREL].T.copy(),
        "wheel_max_contact_angle": w[:, :, L.RW_MAX_ANGLE].T.copy(),
        "wheel_active_points": w[:, :, L.RW_NACTIVE].T.copy(),
        "rail_lateral_displacement": w[:, :, L.RW_RAIL_Y].T.copy(),
        "rail_vertical_displacement": w[:, :, L.RW_RAIL_Z].T.copy(),
        "rail_roll": w[:, :, L.RW_RAIL_ROLL].T.copy(),
        # the rail heads' lateral displacements apart under each wheelset (gauge widening +)
        "gauge_spreading": (w[:, 1::2, L.RW_RAIL_Y] - w[:, 0::2, L.RW_RAIL_Y]).T.copy(),
        "wheelset_lateral_displacement": out_ws[:nr, :, 0].T.copy(),
        "wheelset_yaw": out_ws[:nr, :, 1].T.copy(),
        "attack_angle": out_ws[:nr, :, 1].T.copy(),
        "wheelset_vertical_displacement": out_ws[:nr, :, 2].T.copy(),
        "wheelset_roll": out_ws[:nr, :, 3].T.copy(),
        "lim_air_gap": out_lim[:nr, :, L.RL_GAP].T.copy(),
        "lim_vertical_force": out_lim[:nr, :, L.RL_FZ].T.copy(),
        "lim_lateral_force": out_lim[:nr, :, L.RL_FY].T.copy(),
        "lim_thrust": out_lim[:nr, :, L.RL_FX].T.copy(),
        "coupler_force": out_cpl[:nr].T.copy(),
        "body_acceleration_lateral": np.transpose(out_car[:nr, :, :, 0], (1, 2, 0)).copy(),
        "body_acceleration_vertical": np.transpose(out_car[:nr, :, :, 1], (1, 2, 0)).copy(),
    }
    names = {
        "contact_normal_force": L.RP_NORMAL, "contact_angle": L.RP_ANGLE,
        "creepage_longitudinal": L.RP_CX, "creepage_lateral": L.RP_CY, "spin": L.RP_SPIN,
        "force_longitudinal": L.RP_FX, "force_lateral": L.RP_FY, "spin_moment": L.RP_MZ,
        "contact_lateral_wheel": L.RP_LAT_WHEEL, "contact_lateral_rail": L.RP_LAT_RAIL,
        "semi_axis_a": L.RP_SEMI_A, "semi_axis_b": L.RP_SEMI_B, "rolling_radius": L.RP_RADIUS,
        "penetration": L.RP_PENETRATION, "contact_lead": L.RP_LEAD,
    }
    for name, col in names.items():
        ch[name] = np.transpose(p[:, :, :, col], (1, 2, 0)).copy()  # (wheel, point, time)
    ch["wheel_labels"] = np.array([f"{c}-{a}-{s}" for c, a, s in model.wheel_labels])
    if model.params is not None and model.lim.shape[0]:
        from backend.physics.vehicle.lim import slip_for_thrust, supply_frequency

        lp = model.params.lim
        slip = slip_for_thrust(ch["lim_thrust"], lp.max_thrust, lp.slip_at_max_thrust)
        ch["lim_slip"] = slip
        ch["lim_supply_frequency"] = supply_frequency(ch["speed"][None, :], slip, lp.pole_pitch)
    if out_state is not None:
        ch["state"] = out_state[:nr].copy()
    return ch


def summarise(model: TrainModel, ch: dict, wall: float, steps: int, dt: float, outcome: Outcome,
              stability: dict | None) -> dict[str, Any]:
    """JSON summary (the CLI contract of issue 6)."""
    t = ch["time"]
    n = t.size
    # skip the first 0.2 s (settling of the static state) for the static load estimate
    i0 = min(n - 1, int(np.searchsorted(t, t[0] + 0.2))) if n else 0
    P = ch["wheel_vertical_force_P"]
    Q = ch["wheel_lateral_force_Q"]
    fy = ch["wheel_lateral_force_track"]
    ang = ch["wheel_max_contact_angle"]
    wheels = []
    for iw, (car, axle, side) in enumerate(model.wheel_labels):
        p = P[iw]
        q = Q[iw]
        with np.errstate(divide="ignore", invalid="ignore"):
            qp = np.where(p > 1.0, q / np.maximum(p, 1.0), 0.0)
        wheels.append({
            "car": int(car), "axle": int(axle), "side": side,
            "static_vertical_force_kN": float(model.static_wheel_load[iw] / 1e3),
            "mean_vertical_force_kN": float(p[i0:].mean() / 1e3) if n else 0.0,
            "max_vertical_force_kN": float(p.max() / 1e3) if n else 0.0,
            "min_vertical_force_kN": float(p.min() / 1e3) if n else 0.0,
            "max_lateral_force_kN": float(q.max() / 1e3) if n else 0.0,
            "max_q_over_p": float(qp.max()) if n else 0.0,
            "max_contact_angle_rad": float(ang[iw].max()) if n else 0.0,
        })
    axles = []
    for w, (car, axle) in enumerate(model.wheelset_labels):
        h = fy[2 * w] + fy[2 * w + 1]
        axles.append({"car": int(car), "axle": int(axle),
                      "max_axle_lateral_force_kN": float(np.abs(h).max() / 1e3) if n else 0.0,
                      "max_lateral_displacement_mm": float(np.abs(ch["wheelset_lateral_displacement"][w]).max() * 1e3)
                      if n else 0.0,
                      "max_attack_angle_mrad": float(np.abs(ch["attack_angle"][w]).max() * 1e3) if n else 0.0})
    cars = []
    for c in range(model.car_body_index.shape[0]):
        al = ch["body_acceleration_lateral"][c]
        av = ch["body_acceleration_vertical"][c]
        cars.append({"car": c + 1,
                     "max_lateral_acceleration_m_s2": float(np.abs(al).max()) if n else 0.0,
                     "max_vertical_acceleration_m_s2": float(np.abs(av).max()) if n else 0.0,
                     "points": ["front (above bogie 1)", "centre", "rear (above bogie 2)"]})
    sim_t = float(steps * dt)
    out = {
        "outcome": outcome.to_dict(),
        "simulated_time_s": sim_t,
        "wall_time_s": float(wall),
        "real_time_factor": float(wall / sim_t) if sim_t > 0 else None,
        "steps": int(steps),
        "time_step_s": float(dt),
        "stability": stability,
        "wheels": wheels,
        "axles": axles,
        "cars": cars,
    }
    out["track_model"] = model.track.name
    out["max_rail_roll_mrad"] = float(np.abs(ch["rail_roll"]).max() * 1e3) if n else 0.0
    out["max_gauge_spreading_mm"] = float(ch["gauge_spreading"].max() * 1e3) if n else 0.0
    out["min_air_gap_mm"] = float(ch["lim_air_gap"].min() * 1e3) if (model.lim.shape[0] and n) else None
    if model.lim.shape[0] and n:
        out["lim"] = {"min_air_gap_mm": float(ch["lim_air_gap"].min() * 1e3),
                      "max_air_gap_mm": float(ch["lim_air_gap"].max() * 1e3),
                      "max_attraction_kN": float(ch["lim_vertical_force"].max() / 1e3)}
    if model.cpl.shape[0] and n:
        out["max_coupler_force_kN"] = float(np.abs(ch["coupler_force"]).max() / 1e3)
    return out
