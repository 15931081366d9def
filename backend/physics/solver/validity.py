"""Where the dynamics model cannot support a result, in words a run summary and a speed
decision carry (a light module: the sweep and the service read it without the compiled solver).
"""

from __future__ import annotations

#: A flexible-track run without the rails' rates in the creepages (measured on the yard example,
#: 1 car, docs/track.md and docs/studies/zhou2023.md)
FLEXIBLE_WITHOUT_RAIL_VELOCITY = (
    "flexible track without the rails' velocities in the creepages: the creep forces do not damp the rail head "
    "against the wheel; on the yard example the wheel loads chatter at 5-20 km/h (at 10 km/h over 90-150 m P 0-207 kN "
    "and H 117 kN against 45-82 kN and 35 kN with them); set solver.rail_velocity_in_creepage = true or leave it unset (the "
    "flexible track's default, docs/track.md)")


#: The default step's cap on the flexible track with the rails' rates in and the implicit treatment
#: (kernel.flexible_creep_filter with the contact stiffness and the modal damping): stable up to the
#: rails' own modes' bound (2.64e-4 s on the yard), faithful to the explicit step up to here. 1 car,
#: yard, 25 km/h, max Q/P against 7.07e-5 s: S1002/60E1 0.6298 against 0.6309 (explicit 0.6306);
#: the measured worn wheel on the worn rail (car7422 on site_b_hr, both rails) 0.6528 against 0.6505,
#: where 2.1e-4 s gives 0.904 and 2.38e-4 s 0.993 (a conformal flange contact whose stiffness grows
#: within a step beyond the filter's margin; docs/track.md)
FLEXIBLE_IMPLICIT_MAX_STEP = 1.4e-4


def flexible_step_warning(time_step_s: float) -> str:
    """A flexible-track run with the rails' rates in, implicit, at a step above the validated cap."""
    return (f"flexible track at a time step of {time_step_s:.3g} s, above the {FLEXIBLE_IMPLICIT_MAX_STEP:g} s up to "
            "which its implicit step was checked against the explicit one: stable, but on a conformal worn pair "
            "(car7422 on site_b_hr) 2.1e-4 s gave max Q/P 0.90 and 2.38e-4 s 0.99 where the small step gives 0.65 "
            "(docs/track.md); leave solver.time_step_s unset or at most the cap")


def track_warnings(track_model: str, rail_velocity_in_creepage: bool, time_step_s: float | None = None,
                   creep_damping: str = "auto") -> list[str]:
    """What the track model leaves out that moves the wheel–rail forces (empty: nothing known).
    ``time_step_s`` (the run's, or the scenario's when it sets one) and ``creep_damping``: a
    flexible-track step above :data:`FLEXIBLE_IMPLICIT_MAX_STEP` with the implicit treatment is one."""
    if track_model == "flexible" and not rail_velocity_in_creepage:
        return [FLEXIBLE_WITHOUT_RAIL_VELOCITY]
    if (track_model == "flexible" and creep_damping != "explicit" and time_step_s is not None
            and time_step_s > FLEXIBLE_IMPLICIT_MAX_STEP * (1.0 + 1e-9)):
        return [flexible_step_warning(time_step_s)]
    return []
