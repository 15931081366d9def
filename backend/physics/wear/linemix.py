"""Operating mix of a line: load cases derived from its section table, or given explicitly.

``mix_from_line(line)`` makes one load case per circular curve (with its transitions, run at
the curve's posted speed; its rail site is that curve) and one for the straights (the
longest straight is simulated — at most ``max_straight_m`` — and its rate per metre stands
for every straight metre of the line; one rail site ``straight``). The route is the whole
line once per trip; with ``both_directions`` every case is also run ``reverse`` and the trip
is a round trip — for explicit ``[[wear.load_cases]]`` too (each route's passes are
repeated for the ``_rev`` cases and its ``length_km`` doubled). ``trains_per_day`` counts
train runs over the line, so a round trip is two of them: a rail site still sees
``trains_per_day × axles_per_train`` axle passages a day, half of them each way.

``mix_from_config(table, line)`` reads the optional ``[wear]`` table of a scenario file::

    [wear]
    law = "pearce_sherratt"        # or usfd, archard_jendel
    trains_per_day = 150
    axles_per_train = 24
    vehicle_km_per_day = 400
    both_directions = false
    [[wear.load_cases]]            # optional; default: derived from the line
    name = "R300"; site = "R300"; start_chainage_m = 2750; end_chainage_m = 3060
    speed_kmh = 65; length_m = 310; direction = "forward"
    friction_state = "dry"         # optional: a named friction state on both rails (dry, wet, lubricated)
    [[wear.routes]]                # optional; default: every load case once per trip
    name = "main"; share = 1.0; length_km = 4.43; passes = { R300 = 1 }
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TypedDict

from .mileage import LoadCase, OperatingMix, OperatingMixError, Route

DEFAULT_SETTLE_M = 20.0
DEFAULT_MAX_STRAIGHT_M = 200.0
_OPPOSITE_SIDE: dict[str | None, str] = {"left": "right", "right": "left"}


class _Traffic(TypedDict):
    """The traffic keys of a ``[wear]`` table, as OperatingMix takes them."""

    trains_per_day: float
    axles_per_train: int
    vehicle_km_per_day: float | None


def mix_from_line(line, *, both_directions: bool = False, trains_per_day: float = 0.0, axles_per_train: int = 4,
                  vehicle_km_per_day: float | None = None, settle_m: float = DEFAULT_SETTLE_M,
                  max_straight_m: float = DEFAULT_MAX_STRAIGHT_M, min_radius_m: float = 0.0) -> OperatingMix:
    """Load cases and a route from a line's sections (``backend.physics.track.Line``).

    Parameters
    ----------
    line : Line
        Sections with ``type``, ``start_chainage``, ``end_chainage`` [m], ``posted_speed``
        [m/s], ``radius`` [m], ``direction``.
    both_directions : bool
        Add the reverse runs (round trips).
    trains_per_day, axles_per_train, vehicle_km_per_day
        Traffic for the rails (see ``OperatingMix``).
    settle_m : float
        Run-in before each simulated range [m] (left out of the wear by the simulation driver).
    max_straight_m : float
        Longest straight stretch simulated [m].
    min_radius_m : float
        Curves with a larger radius than this are lumped with the straights when > 0.
    """
    secs = list(line.sections)
    if not secs:
        raise OperatingMixError("line has no sections")
    start0, end0 = secs[0].start_chainage, secs[-1].end_chainage
    cases: list[LoadCase] = []
    straight_total = 0.0
    best = None
    for i, s in enumerate(secs):
        if s.type == "curve" and (min_radius_m <= 0 or s.radius <= min_radius_m):
            lo = secs[i - 1].start_chainage if i > 0 and secs[i - 1].type == "transition" else s.start_chainage
            hi = secs[i + 1].end_chainage if i + 1 < len(secs) and secs[i + 1].type == "transition" else s.end_chainage
            name = f"R{s.radius:.0f}_{s.direction}_{s.start_chainage:.0f}"
            cases.append(LoadCase(name, name, hi - lo, s.posted_speed * 3.6, curve_radius_m=s.radius,
                                  curve_side=s.direction, start_chainage_m=max(start0, lo - settle_m),
                                  end_chainage_m=hi))
        elif s.type == "straight" or s.type == "curve":
            length = s.end_chainage - s.start_chainage
            straight_total += length
            if best is None or length > best.end_chainage - best.start_chainage:
                best = s
    if best is not None and straight_total > 0:
        hi = min(best.end_chainage, best.start_chainage + settle_m + max_straight_m)
        cases.append(LoadCase("straight", "straight", straight_total, best.posted_speed * 3.6,
                              start_chainage_m=best.start_chainage, end_chainage_m=hi))
    if both_directions:
        cases += _reversed(cases)
    trip_km = (end0 - start0) / 1000.0 * (2 if both_directions else 1)
    routes = [Route("line", 1.0, {c.name: 1.0 for c in cases}, length_km=trip_km)]
    return OperatingMix(cases, routes, trains_per_day=trains_per_day, axles_per_train=axles_per_train,
                        vehicle_km_per_day=vehicle_km_per_day, runs_per_trip=2 if both_directions else 1)


def _reversed(cases: list[LoadCase]) -> list[LoadCase]:
    """The same load cases run in the opposite direction (names suffixed ``_rev``)."""
    return [LoadCase(c.name + "_rev", c.site, c.length_m, c.speed_kmh,
                     "forward" if c.direction == "reverse" else "reverse", c.curve_radius_m,
                     _OPPOSITE_SIDE.get(c.curve_side), c.start_chainage_m, c.end_chainage_m,
                     c.friction_state)
            for c in cases]


def mix_from_config(table: Mapping | None, line, *, both_directions: bool | None = None) -> OperatingMix:
    """OperatingMix from a scenario's ``[wear]`` table (see module docstring)."""
    t = dict(table or {})
    bd = bool(t.get("both_directions", False)) if both_directions is None else both_directions
    traffic: _Traffic = {"trains_per_day": float(t.get("trains_per_day", 0.0)),
                         "axles_per_train": int(t.get("axles_per_train", 4)),
                         "vehicle_km_per_day": t.get("vehicle_km_per_day")}
    if not t.get("load_cases"):
        return mix_from_line(line, both_directions=bd, **traffic)
    cases = []
    for i, c in enumerate(t["load_cases"]):
        try:
            cases.append(LoadCase(name=str(c["name"]), site=str(c.get("site", c["name"])), length_m=float(c["length_m"]),
                                  speed_kmh=float(c.get("speed_kmh", 0.0)), direction=str(c.get("direction", "forward")),
                                  start_chainage_m=c.get("start_chainage_m"), end_chainage_m=c.get("end_chainage_m"),
                                  friction_state=c.get("friction_state")))
        except KeyError as exc:
            raise OperatingMixError(f"wear.load_cases[{i}]: missing field {exc.args[0]!r} "
                                    "(name and length_m are required)") from None
    routes = []
    for i, r in enumerate(t.get("routes") or [{"name": "main", "share": 1.0, "passes": {c.name: 1.0 for c in cases}}]):
        try:
            routes.append(Route(str(r["name"]), float(r.get("share", 1.0)), dict(r["passes"]), r.get("length_km")))
        except KeyError as exc:
            raise OperatingMixError(f"wear.routes[{i}]: missing field {exc.args[0]!r}") from None
    if bd:
        # every trip becomes a round trip: each case is also run the other way, as often
        known = {c.name for c in cases}
        cases += _reversed(cases)
        routes = [Route(r.name, r.share, {**r.passes, **{c + "_rev": n for c, n in r.passes.items() if c in known}},
                        None if r.length_km is None else 2.0 * float(r.length_km)) for r in routes]
    return OperatingMix(cases, routes, **traffic, runs_per_trip=2 if bd else 1)
