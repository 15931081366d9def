"""Python entries to the compiled sections of the right-hand side, with their inputs checked.

The time loop calls the sections inside one compiled :func:`.rhs.rhs`; these entries call one
section at a time from Python (tests, diagnostics, benchmarks), each on a fresh workspace:

* :func:`section_loads` — every section's generalised forces for one state, by name; their sum
  over the masses is :func:`backend.physics.solver.engine.accelerations`;
* :func:`suspension_loads`, :func:`coupler_loads`, :func:`motor_loads`, :func:`contact_loads` —
  one concept each, with what it records (coupler forces, air gaps, contact points).

Every entry checks the state against the model (length, finite values) and names the offending
array and degree of freedom; a wrong state never reaches the compiled code, which does not check.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .. import layout as L
from .common import CD_ROWS, NCB, NCD, NFRAME
from .contact import contact_forces
from .couplers import coupler_forces
from .frames import inertial_loads
from .motor import motor_forces, running_resistance
from .rhs import divide_by_masses
from .suspension import suspension_forces
from .track import flexible_rail_accelerations, lumped_rail_forces

if TYPE_CHECKING:
    from backend.physics.vehicle.consist import TrainModel

    from ..engine import ContactSetup
    from ..line_samples import LineSamples

_BODY_KIND = {0: "car body", 1: "bogie", 2: "wheelset"}
_BODY_DOF = ("x", "y", "z", "roll", "pitch", "yaw")

#: the sections of :func:`section_loads`, in the order :func:`.rhs.rhs` adds them
SECTIONS = ("inertial", "suspension", "couplers", "motors", "resistance", "rails", "contact", "flexible")


def dof_label(model: TrainModel, i: int) -> str:
    """Person-readable name of state entry ``i`` (body and component, rail or track mode)."""
    nb = model.n_bodies
    if i < 6 * nb:
        b = i // 6
        kind = _BODY_KIND.get(int(model.body[b, L.B_KIND]), "body")
        return f"body {b} ({kind}) {_BODY_DOF[i % 6]}"
    j = i - 6 * nb
    nrail = 2 * model.n_wheels
    if j < nrail:
        car, axle, side = model.wheel_labels[j // 2]
        return f"rail under car {car} axle {axle} {side} wheel, {'lateral' if j % 2 == 0 else 'vertical'}"
    return f"track modal coordinate {j - nrail}"


def check_state(model: TrainModel, q, qd) -> tuple[np.ndarray, np.ndarray]:
    """``q``, ``qd`` as float arrays of the model's length with finite entries, or ValueError."""
    out = []
    for name, a in (("q", q), ("qd", qd)):
        arr = np.ascontiguousarray(a, dtype=float)
        if arr.ndim != 1 or arr.shape[0] != model.n_dof:
            raise ValueError(f"{name} has shape {arr.shape}; the model has {model.n_dof} degrees of freedom "
                             f"(6 per body × {model.n_bodies} bodies, 2 per rail under {model.n_wheels} wheels, "
                             f"{model.track.n_modal} track modal coordinates)")
        bad = np.flatnonzero(~np.isfinite(arr))
        if bad.size:
            raise ValueError(f"{name}[{bad[0]}] ({dof_label(model, int(bad[0]))}) is {arr[bad[0]]}"
                             + (f", and {bad.size - 1} more entries are not finite" if bad.size > 1 else ""))
        out.append(arr)
    return out[0], out[1]


def _check_speed(v: float, vdot: float) -> tuple[float, float]:
    v, vdot = float(v), float(vdot)
    if not np.isfinite(v) or v < 0.0:
        raise ValueError(f"running speed v = {v} m/s: must be finite and ≥ 0")
    if not np.isfinite(vdot):
        raise ValueError(f"running acceleration vdot = {vdot} m/s²: must be finite")
    return v, vdot


@dataclass
class Workspace:
    """The work and recording arrays of one right-hand-side evaluation (allocated once)."""

    frames: np.ndarray
    work: np.ndarray
    cbuf: np.ndarray
    tp_all: np.ndarray
    cdamp: np.ndarray
    cwork: np.ndarray
    trk_work: np.ndarray
    rec_wheel: np.ndarray
    rec_pts: np.ndarray
    rec_lim: np.ndarray
    rec_cpl: np.ndarray
    status: np.ndarray

    @classmethod
    def for_model(cls, model: TrainModel, contact: ContactSetup | None = None) -> Workspace:
        """Sized for ``model`` and ``contact``'s tables (no contact: empty contact buffers, for the
        sections that do not touch the tables)."""
        nwh = model.n_wheels
        k_rec = int(contact.cp[L.CP_K_POINTS]) if contact is not None else 0
        k_tab = int(contact.table_header[0, 3]) if contact is not None else 0
        n_fields = int(contact.table_header[0, 4]) if contact is not None else 0
        return cls(
            frames=np.zeros((model.n_bodies, NFRAME)),
            work=np.zeros((22, 3)),
            cbuf=np.zeros((model.ws.shape[0], 2 * k_tab + 2 if contact is not None else 0, NCB)),
            tp_all=np.zeros(k_tab * n_fields),
            cdamp=np.zeros((model.ws.shape[0], NCD, NCD)),
            cwork=np.zeros((CD_ROWS, NCD)),
            trk_work=np.zeros((nwh, L.NTW)),
            rec_wheel=np.zeros((nwh, L.NRW)),
            rec_pts=np.zeros((nwh, k_rec, L.NRP)),
            rec_lim=np.zeros((model.lim.shape[0], L.NRL)),
            rec_cpl=np.zeros(model.cpl.shape[0]),
            status=np.zeros(4, np.int64),
        )


def _prepare(model: TrainModel, contact: ContactSetup | None, line: LineSamples, q, qd, s_ref: float, v: float,
             vdot: float):
    """The checked state and speed, a workspace with its frames filled (every section needs them)
    and the inertial loads: ``(q, qd, v, vdot, ws, inertial)``."""
    q, qd = check_state(model, q, qd)
    v, vdot = _check_speed(v, vdot)
    ws = Workspace.for_model(model, contact)
    f = np.zeros(model.n_dof)
    inertial_loads(line.data, line.s0, line.ds, float(s_ref), v, vdot, qd, model.body, model.gp[L.G_GRAVITY],
                   ws.frames, f)
    return q, qd, v, vdot, ws, f


def section_loads(model: TrainModel, contact: ContactSetup, line: LineSamples, q, qd, s_ref: float, v: float,
                  vdot: float = 0.0) -> dict[str, np.ndarray]:
    """Generalised forces of every section of the right-hand side at one state, by name.

    Keys :data:`SECTIONS`; each value is a float array of the model's length (forces [N] and
    moments [N m] before the division by the masses). ``"flexible"`` is the flexible track's
    modal accelerations with the modal loads of the wheels (zeros on a lumped track). The
    state's accelerations are ``divide_by_masses`` of the sum (:func:`accelerations_from`).
    """
    q, qd, v, vdot, ws, inertial = _prepare(model, contact, line, q, qd, s_ref, v, vdot)
    n = model.n_dof
    out = {"inertial": inertial}
    for name in SECTIONS[1:]:
        out[name] = np.zeros(n)
    suspension_forces(q, qd, v, model.body, model.conn, ws.frames, ws.work, out["suspension"])
    coupler_forces(q, qd, v, model.body, model.cpl, ws.frames, False, ws.rec_cpl, out["couplers"])
    motor_forces(q, qd, v, vdot, model.body, model.ws, model.lim, model.lim_tab, model.gp, ws.frames, False,
                 ws.rec_lim, ws.status, out["motors"])
    running_resistance(v, model.body, model.gp, out["resistance"])
    lumped_rail_forces(q, qd, model.rail, 6 * model.n_bodies, out["rails"])
    trk, trk_tab, trk_modal = model.track.args()
    contact_forces(q, qd, float(s_ref), v, model.body, model.ws, model.rail, contact.cp, contact.table_header,
                   contact.table_data, trk, trk_tab, ws.trk_work, ws.frames, out["contact"], False, ws.rec_wheel,
                   ws.rec_pts, ws.status, ws.cbuf, ws.tp_all, ws.cdamp, ws.cwork)
    if trk[0, L.TK_ON] > 0.5:
        # the modal loads of the wheels come from the contact pass (trk_work)
        flexible_rail_accelerations(q, qd, model.ws, trk, trk_tab, trk_modal, ws.trk_work, out["flexible"])
    return out


def accelerations_from(model: TrainModel, contact: ContactSetup, loads: dict[str, np.ndarray]) -> np.ndarray:
    """The accelerations of :func:`section_loads`' sections: their sum over the masses."""
    acc = np.zeros(model.n_dof)
    for name in SECTIONS:
        acc += loads[name]
    divide_by_masses(model.body, model.rail, contact.cp, acc)
    return acc


def suspension_loads(model: TrainModel, line: LineSamples, q, qd, s_ref: float, v: float) -> np.ndarray:
    """Generalised forces of the primary and secondary suspension at one state."""
    q, qd, v, _, ws, _ = _prepare(model, None, line, q, qd, s_ref, v, 0.0)
    f = np.zeros(model.n_dof)
    suspension_forces(q, qd, v, model.body, model.conn, ws.frames, ws.work, f)
    return f


def coupler_loads(model: TrainModel, line: LineSamples, q, qd, s_ref: float, v: float) -> tuple[np.ndarray, np.ndarray]:
    """Generalised forces of the vehicle-end couplers, and each coupler's force [N] (tension +)."""
    q, qd, v, _, ws, _ = _prepare(model, None, line, q, qd, s_ref, v, 0.0)
    f = np.zeros(model.n_dof)
    coupler_forces(q, qd, v, model.body, model.cpl, ws.frames, True, ws.rec_cpl, f)
    return f, ws.rec_cpl.copy()


def motor_loads(model: TrainModel, line: LineSamples, q, qd, s_ref: float, v: float,
                vdot: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Generalised forces of the linear induction motors, and per motor ``rec_lim`` (layout ``RL_*``:
    air gap [m], vertical attraction, lateral and longitudinal force [N])."""
    q, qd, v, vdot, ws, _ = _prepare(model, None, line, q, qd, s_ref, v, vdot)
    f = np.zeros(model.n_dof)
    motor_forces(q, qd, v, vdot, model.body, model.ws, model.lim, model.lim_tab, model.gp, ws.frames, True,
                 ws.rec_lim, ws.status, f)
    return f, ws.rec_lim.copy()


def contact_loads(model: TrainModel, contact: ContactSetup, line: LineSamples, q, qd, s_ref: float,
                  v: float) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Generalised wheel–rail contact forces, and what the contact pass records per wheel
    (``"wheel"``: layout ``RW_*``, ``"points"``: ``RP_*`` per contact point, ``"status"``)."""
    q, qd, v, _, ws, _ = _prepare(model, contact, line, q, qd, s_ref, v, 0.0)
    f = np.zeros(model.n_dof)
    trk, trk_tab, _ = model.track.args()
    contact_forces(q, qd, float(s_ref), v, model.body, model.ws, model.rail, contact.cp, contact.table_header,
                   contact.table_data, trk, trk_tab, ws.trk_work, ws.frames, f, True, ws.rec_wheel, ws.rec_pts,
                   ws.status, ws.cbuf, ws.tp_all, ws.cdamp, ws.cwork)
    return f, {"wheel": ws.rec_wheel.copy(), "points": ws.rec_pts.copy(), "status": ws.status.copy()}

