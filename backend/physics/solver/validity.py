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


def track_warnings(track_model: str, rail_velocity_in_creepage: bool) -> list[str]:
    """What the track model leaves out that moves the wheel–rail forces (empty: nothing known)."""
    if track_model == "flexible" and not rail_velocity_in_creepage:
        return [FLEXIBLE_WITHOUT_RAIL_VELOCITY]
    return []
