"""Line description: an ordered list of sections along the chainage.

Conventions (see ``docs/nomenclature.md``)
------------------------------------------
Track frame: x forward (increasing chainage), y lateral positive to the right, z down.

* **Curvature** ``kappa = 1/R`` [1/m] is signed: a **right-hand** curve turns towards
  +y and has ``kappa > 0``; a **left-hand** curve has ``kappa < 0``. The heading
  ``psi`` [rad] of the track tangent in the plan frame (X along the initial
  direction, Y to its right, the plan frame seen from above with z down) obeys
  ``d psi / ds = kappa``, so a right curve increases the heading.
* **Cant** (superelevation) ``cant`` [m] of a section is the height of the outer rail
  above the inner rail, as operators publish it (positive = normal cant; negative =
  adverse cant). The *signed* cant ``cant_signed`` [m] is the height of the left rail
  above the right rail; for a right curve the outer rail is the left rail, so
  ``cant_signed = cant`` for a right curve and ``-cant`` for a left curve. The cant
  angle ``phi_se = asin(cant_signed / rail_base)`` is then a positive roll about x
  (right side down) in a right curve: normal cant has the sign of the curvature.
* **Gauge widening** [m] is added to the nominal gauge (1.435 m) in the section.
* A **transition** (clothoid) takes its curvature, cant and gauge widening from its
  neighbours: each varies linearly in chainage from the previous section's end value
  to the next section's start value. A transition at the start (end) of the line
  starts (ends) at zero curvature, zero cant and zero widening.

Everything here is SI; the file formats (``formats.py``) carry ``_mm`` / ``_kmh``
fields at the boundary.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

SECTION_TYPES = ("straight", "transition", "curve")
DIRECTIONS = ("left", "right")

#: Default limits used by :func:`validate_line` (override per call).
DEFAULT_MAX_CANT = 0.180  # [m]; EN 13803 / TB 10623 ballastless upper values (150-180 mm)
DEFAULT_MAX_GAUGE_WIDENING = 0.035  # [m]
DEFAULT_RAIL_BASE = 1.5  # [m]; distance between rail centres used to turn cant into an angle
DEFAULT_NOMINAL_GAUGE = 1.435  # [m]
CHAINAGE_TOLERANCE = 1e-6  # [m]; gaps / overlaps below this are accepted
#: Longest line accepted [m]: a metro network's longest line is a few tens of km; the bound keeps
#: every per-metre table built from a line (plan table, line samples, irregularity) bounded.
MAX_LINE_LENGTH = 200_000.0
#: Most sections a line may have (a 10 000-section curve table is about 0.6 MB of CSV).
MAX_SECTIONS = 10_000


class LineValidationError(ValueError):
    """A line that violates a geometric rule; names the offending section.

    Attributes
    ----------
    section : int
        0-based index of the offending section in ``Line.sections``.
    field : str
        Name of the offending field (``start_chainage``, ``radius``, ``cant``...).
    reason : str
        What is wrong and what is accepted.
    """

    def __init__(self, section: int, field: str, reason: str):
        self.section = section
        self.field = field
        self.reason = reason
        super().__init__(f"section {section} ({field}): {reason}")

    def __reduce__(self):  # keep the fields through pickling (sweep worker processes, Celery)
        return (type(self), (self.section, self.field, self.reason))


@dataclass(frozen=True)
class Section:
    """One section of a line (SI units).

    Parameters
    ----------
    type : {'straight', 'transition', 'curve'}
    start_chainage, end_chainage : float
        Chainage of the section's start and end [m].
    posted_speed : float
        Posted (permitted) speed [m/s].
    radius : float
        Radius of a circular curve [m]; ``inf`` for straights and transitions.
    direction : {'left', 'right'} or None
        Hand of a circular curve (``None`` otherwise).
    cant : float
        Cant of a curve [m], outer rail above inner (0 on straights; transitions
        interpolate between neighbours and ignore it).
    gauge_widening : float
        Gauge widening [m] (transitions interpolate).
    gauge_tolerance_min, gauge_tolerance_max : float or None
        The section's gauge tolerance: the deviations [m] of the gauge from its design gauge
        (nominal + widening) that its maintenance keeps, min <= 0 <= max (None: the run's default,
        :mod:`.tolerance`).
    """

    type: str
    start_chainage: float
    end_chainage: float
    posted_speed: float
    radius: float = math.inf
    direction: str | None = None
    cant: float = 0.0
    gauge_widening: float = 0.0
    gauge_tolerance_min: float | None = None
    gauge_tolerance_max: float | None = None

    @property
    def length(self) -> float:
        """Section length [m]."""
        return self.end_chainage - self.start_chainage

    @property
    def curvature(self) -> float:
        """Signed curvature of a straight or curve [1/m] (right positive)."""
        if self.type != "curve":
            return 0.0
        return (1.0 if self.direction == "right" else -1.0) / self.radius

    @property
    def cant_signed(self) -> float:
        """Cant as the height of the left rail above the right rail [m]."""
        if self.type != "curve":
            return 0.0
        return self.cant if self.direction == "right" else -self.cant


@dataclass(frozen=True)
class Line:
    """An ordered, contiguous list of sections.

    Parameters
    ----------
    name : str
        Short identifier (``zhou2023-yard``).
    sections : tuple of Section
    description, source : str
        Free text; ``source`` cites where the geometry comes from.
    rail_base : float
        Lateral distance between the rail centres used for the cant angle [m].
    nominal_gauge : float
        Nominal track gauge [m].
    """

    name: str
    sections: tuple[Section, ...]
    description: str = ""
    source: str = ""
    rail_base: float = DEFAULT_RAIL_BASE
    nominal_gauge: float = DEFAULT_NOMINAL_GAUGE
    metadata: dict = field(default_factory=dict, compare=False)

    @property
    def start_chainage(self) -> float:
        return self.sections[0].start_chainage

    @property
    def end_chainage(self) -> float:
        return self.sections[-1].end_chainage

    @property
    def length(self) -> float:
        """Total length [m]."""
        return self.end_chainage - self.start_chainage

    def with_sections(self, sections) -> Line:
        return replace(self, sections=tuple(sections))


def section_end_values(line: Line) -> list[tuple[float, float, float, float, float, float]]:
    """Curvature, cant and widening at the start and end of every section.

    Returns
    -------
    list of tuple
        ``(kappa0, kappa1, cant0, cant1, widening0, widening1)`` per section with
        ``kappa`` [1/m] signed (right positive), ``cant`` [m] signed (left rail
        above right) and ``widening`` [m].

    Notes
    -----
    Straights and curves are constant. A transition runs linearly from the end
    value of the previous non-transition neighbour to the start value of the next
    (a transition next to a transition is rejected by :func:`validate_line`).
    """
    secs = line.sections
    out = []
    for i, sec in enumerate(secs):
        if sec.type != "transition":
            k, c, g = sec.curvature, sec.cant_signed, sec.gauge_widening
            out.append((k, k, c, c, g, g))
            continue
        prev = secs[i - 1] if i > 0 else None
        nxt = secs[i + 1] if i + 1 < len(secs) else None
        k0 = prev.curvature if prev is not None and prev.type != "transition" else 0.0
        c0 = prev.cant_signed if prev is not None and prev.type != "transition" else 0.0
        g0 = prev.gauge_widening if prev is not None and prev.type != "transition" else 0.0
        k1 = nxt.curvature if nxt is not None and nxt.type != "transition" else 0.0
        c1 = nxt.cant_signed if nxt is not None and nxt.type != "transition" else 0.0
        g1 = nxt.gauge_widening if nxt is not None and nxt.type != "transition" else 0.0
        out.append((k0, k1, c0, c1, g0, g1))
    return out


def validate_line(
    line: Line,
    *,
    max_cant: float = DEFAULT_MAX_CANT,
    max_gauge_widening: float = DEFAULT_MAX_GAUGE_WIDENING,
) -> Line:
    """Check the geometric rules; return the line unchanged or raise.

    Rules: at least one and at most :data:`MAX_SECTIONS` sections; at most
    :data:`MAX_LINE_LENGTH` from the first start to the last end; known type; ``end > start``; contiguous chainage
    (gap or overlap below 1e-6 m); curves with ``0 < radius < inf`` and a direction;
    straights and transitions without radius, direction or cant; ``|cant| <=
    max_cant``; ``0 <= gauge_widening <= max_gauge_widening``; posted speed > 0; no
    two transitions in a row; cant continuous at every joint that is not a
    transition (a step in cant needs a transition; a step in curvature is allowed,
    as on yard-line S-curves without transitions).

    Raises
    ------
    LineValidationError
        Naming the section (0-based) and the field.
    """
    secs = line.sections
    if not secs:
        raise LineValidationError(0, "sections", "a line needs at least one section")
    if len(secs) > MAX_SECTIONS:
        raise LineValidationError(MAX_SECTIONS, "sections", f"{len(secs)} sections; at most {MAX_SECTIONS} are accepted")
    for i, s in enumerate(secs):
        if s.type not in SECTION_TYPES:
            raise LineValidationError(i, "type", f"unknown section type {s.type!r}; accepted: {', '.join(SECTION_TYPES)}")
        for name in ("start_chainage", "end_chainage", "posted_speed", "cant", "gauge_widening"):
            if not math.isfinite(getattr(s, name)):
                raise LineValidationError(i, name, "must be a finite number")
        if not s.end_chainage > s.start_chainage:
            raise LineValidationError(
                i, "end_chainage",
                f"end chainage {s.end_chainage:g} m must exceed start chainage {s.start_chainage:g} m",
            )
        if s.end_chainage - secs[0].start_chainage > MAX_LINE_LENGTH:
            raise LineValidationError(
                i, "end_chainage",
                f"the line would be {(s.end_chainage - secs[0].start_chainage) / 1e3:g} km long at this section's end; "
                f"at most {MAX_LINE_LENGTH / 1e3:g} km is accepted",
            )
        if i > 0:
            gap = s.start_chainage - secs[i - 1].end_chainage
            if gap > CHAINAGE_TOLERANCE:
                raise LineValidationError(
                    i, "start_chainage",
                    f"gap of {gap:g} m after the previous section (which ends at {secs[i - 1].end_chainage:g} m); "
                    "sections must be contiguous",
                )
            if gap < -CHAINAGE_TOLERANCE:
                raise LineValidationError(
                    i, "start_chainage",
                    f"overlaps the previous section by {-gap:g} m (previous ends at {secs[i - 1].end_chainage:g} m); "
                    "sections must be contiguous",
                )
        if s.type == "curve":
            if not (s.radius > 0.0) or math.isnan(s.radius):
                raise LineValidationError(i, "radius", f"a curve needs a radius > 0 m, got {s.radius:g}")
            if not math.isfinite(s.radius):
                raise LineValidationError(i, "radius", "a curve needs a finite radius; use a straight for R = inf")
            if s.direction not in DIRECTIONS:
                raise LineValidationError(i, "direction", f"a curve needs direction 'left' or 'right', got {s.direction!r}")
        else:
            if math.isfinite(s.radius):
                raise LineValidationError(i, "radius", f"a {s.type} has no radius (leave it blank), got {s.radius:g}")
            if s.direction is not None:
                raise LineValidationError(i, "direction", f"a {s.type} has no direction (leave it blank)")
            if s.cant != 0.0:
                what = "takes its cant from its neighbours" if s.type == "transition" else "carries no cant"
                raise LineValidationError(i, "cant", f"a {s.type} {what}; leave it blank")
            if s.type == "transition" and s.gauge_widening != 0.0:
                raise LineValidationError(i, "gauge_widening", "a transition takes its gauge widening from its neighbours; leave it blank")
        if abs(s.cant) > max_cant + 1e-12:
            raise LineValidationError(i, "cant", f"|cant| {abs(s.cant) * 1e3:g} mm exceeds the limit {max_cant * 1e3:g} mm")
        if not (0.0 <= s.gauge_widening <= max_gauge_widening + 1e-12):
            raise LineValidationError(
                i, "gauge_widening",
                f"gauge widening {s.gauge_widening * 1e3:g} mm outside 0..{max_gauge_widening * 1e3:g} mm",
            )
        if s.gauge_tolerance_min is not None and not (math.isfinite(s.gauge_tolerance_min) and s.gauge_tolerance_min < 0.0):
            raise LineValidationError(i, "gauge_tolerance_min", f"the gauge tolerance's narrow bound must be < 0 mm "
                                                                f"(a deviation from the design gauge), got {s.gauge_tolerance_min * 1e3:g} mm")
        if s.gauge_tolerance_max is not None and not (math.isfinite(s.gauge_tolerance_max) and s.gauge_tolerance_max > 0.0):
            raise LineValidationError(i, "gauge_tolerance_max", f"the gauge tolerance's wide bound must be > 0 mm "
                                                                f"(a deviation from the design gauge), got {s.gauge_tolerance_max * 1e3:g} mm")
        if not s.posted_speed > 0.0:
            raise LineValidationError(i, "posted_speed", f"posted speed must be > 0, got {s.posted_speed:g} m/s")
        if s.type == "transition" and i > 0 and secs[i - 1].type == "transition":
            raise LineValidationError(i, "type", "two transitions in a row; a transition joins two non-transition sections")
    # Cant and gauge continuity at joints without a transition.
    for i in range(1, len(secs)):
        a, b = secs[i - 1], secs[i]
        if a.type == "transition" or b.type == "transition":
            continue
        if abs(a.cant_signed - b.cant_signed) > 1e-9:
            raise LineValidationError(
                i, "cant",
                f"cant steps from {a.cant_signed * 1e3:g} mm to {b.cant_signed * 1e3:g} mm (left rail above right) "
                f"at chainage {b.start_chainage:g} m; insert a transition",
            )
    if secs[0].type != "transition" and secs[0].cant != 0.0:
        pass  # a line may start inside a canted curve
    return line


def s_curve(
    *,
    radius: float,
    arc_length: float,
    straight_between: float = 0.0,
    lead_in: float = 30.0,
    lead_out: float = 30.0,
    transition_length: float = 0.0,
    cant: float = 0.0,
    gauge_widening: float = 0.0,
    first_direction: str = "right",
    posted_speed: float = 25.0 / 3.6,
    radius_second: float | None = None,
    start_chainage: float = 0.0,
    name: str = "s-curve",
    description: str = "",
    source: str = "",
) -> Line:
    """Build an S-curve: two opposite circular curves, optionally separated by a straight.

    Layout: ``lead_in`` straight, [transition], curve 1 (``first_direction``),
    [transition], ``straight_between`` (omitted when 0), [transition], curve 2 (the
    other hand), [transition], ``lead_out`` straight. Transitions (clothoids) are
    inserted when ``transition_length > 0``; without transitions ``cant`` must be 0
    (a cant step needs a transition). Without a straight between and with
    transitions, the two inner transitions are merged into one reverse transition
    of length ``2 * transition_length`` whose curvature passes linearly through 0.

    Parameters
    ----------
    radius, arc_length : float
        Radius [m] and arc length [m] of each circular curve (``radius_second``
        overrides the second curve's radius).
    straight_between, lead_in, lead_out, transition_length : float
        Lengths [m].
    cant, gauge_widening : float
        Per curve [m].
    first_direction : {'right', 'left'}
    posted_speed : float
        [m/s], applied to every section.

    Returns
    -------
    Line
        Validated line. With equal radii and arc lengths the heading returns to its
        start value (sum of kappa * length is zero).
    """
    if first_direction not in DIRECTIONS:
        raise ValueError(f"first_direction must be 'left' or 'right', got {first_direction!r}")
    second = "left" if first_direction == "right" else "right"
    r2 = radius if radius_second is None else radius_second
    pieces: list[tuple] = []

    def add(kind, length, **kw):
        if length > 0.0:
            pieces.append((kind, length, kw))

    add("straight", lead_in)
    add("transition", transition_length)
    add("curve", arc_length, radius=radius, direction=first_direction, cant=cant, gauge_widening=gauge_widening)
    if straight_between > 0.0:
        add("transition", transition_length)
        add("straight", straight_between)
        add("transition", transition_length)
    else:
        add("transition", 2.0 * transition_length)
    add("curve", arc_length, radius=r2, direction=second, cant=cant, gauge_widening=gauge_widening)
    add("transition", transition_length)
    add("straight", lead_out)
    sections = []
    s0 = start_chainage
    for kind, length, kw in pieces:
        sections.append(Section(type=kind, start_chainage=s0, end_chainage=s0 + length, posted_speed=posted_speed, **kw))
        s0 += length
    line = Line(name=name, sections=tuple(sections), description=description, source=source)
    return validate_line(line)
