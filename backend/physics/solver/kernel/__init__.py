"""Compiled right-hand side and time loop of the coupled LIM train–track model.

Everything here is ``@njit(cache=True)`` and works on the flat arrays described in
:mod:`backend.physics.solver.layout`. Python enters once per chunk of steps (:func:`run_loop`,
``engine.CHUNK_STEPS``). One module per concept, each with its compiled kernel and, in
:mod:`.checked`, a Python entry that checks its inputs:

* :mod:`.frames` — the bodies' line frames and the loads of the moving frames;
* :mod:`.suspension` — spring–damper connections; :mod:`.couplers` — vehicle-end couplers;
* :mod:`.motor` — the linear induction motors and the running resistance;
* :mod:`.track` — lumped rail masses, or the flexible rails' modes on moving windows;
* :mod:`.contact` — wheel–rail contact points, normal and creep forces;
* :mod:`.rhs` — their sum over the masses; :mod:`.integrator` — the time loop;
* :mod:`.energy` — the mechanical energy (verification).

Model (Zhou2023 §2.1, Zhai 1996):

* every rigid body has 6 DOF ``(x, y, z, φ, β, ψ)`` in its own track-following frame at
  chainage ``s_ref + offset``; the frame is the line's centreline frame (heading h, cant c),
  so each body carries the curve terms of Zhou2023 §2.1.1: centripetal ``−m v²κ cos c``,
  gravity ``m g sin c`` laterally, ``m g cos c + m v²κ sin c`` vertically, the yaw term
  ``−I_z (v² dκ/ds + v̇ κ)`` and ``−m v̇`` longitudinally;
* spring–dampers connect attachment points of two bodies; the deflection is taken in
  world coordinates and expressed in the frame of end a, so the geometric offsets of a
  curve (car body on the chord, bogie yaw against the body) enter exactly;
* wheelsets carry the spin ``Ω = v/r0`` with the pitch DOF as its perturbation, the
  gyroscopic moments ``I_y ω_y ω_z`` (roll) and ``−I_y ω_y ω_x`` (yaw);
* every wheel has up to K contact points: normal force from the penetration (Hertz),
  creepages from the wheel and rail velocities at the point (Zhou2023 eq. 28), creep
  forces from Kalker's linear law, optionally saturated by Shen–Hedrick–Elkins
  (Zhou2023 eqs. 29–33);
* a lumped rail mass per wheel moves laterally and vertically on a spring–damper
  (the interface a flexible track replaces later), on top of the irregularity.
"""

from .common import CD_ROWS, FASTMATH, NCB, NCD, NFRAME, borrowed
from .contact import _table_at, contact_forces
from .couplers import coupler_force, coupler_forces
from .energy import mechanical_energy
from .frames import inertial_loads
from .integrator import creep_filter, run_loop, speed_at
from .motor import lim_attraction, motor_forces, running_resistance
from .rhs import divide_by_masses, rhs
from .suspension import suspension_forces
from .track import flexible_rail_accelerations, lumped_rail_forces

__all__ = [
    "CD_ROWS",
    "FASTMATH",
    "NCB",
    "NCD",
    "NFRAME",
    "_table_at",
    "borrowed",
    "contact_forces",
    "coupler_force",
    "coupler_forces",
    "creep_filter",
    "divide_by_masses",
    "flexible_rail_accelerations",
    "inertial_loads",
    "lim_attraction",
    "lumped_rail_forces",
    "mechanical_energy",
    "motor_forces",
    "rhs",
    "run_loop",
    "running_resistance",
    "speed_at",
    "suspension_forces",
]
