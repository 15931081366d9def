"""The mileage loop: load-case wear rates × operating mix → profiles over mileage.

``MileageLoop(initial_state, mix, LoopOptions(...))`` advances one mileage step at a time and
can be stored and resumed between steps (``dump`` / ``load``); ``predict_wear(initial_state,
load_case_wear, mix, ...)`` runs it to the end. Each step, until ``to_km``:

1. ``load_case_wear(state)`` — a callable that simulates every load case of the mix with
   the current profiles (later: the dynamics engine; in tests: a synthetic function) and
   returns ``{load_case_name: LoadCaseWear}``;
2. scales the load-case rates by the operating mix to a wheel depth rate per vehicle km
   and a rail depth rate per axle passage of each site;
3. picks the mileage step: the largest of ``step_km`` that keeps the maximum depth of any
   profile within ``depth_step`` (default 0.1 mm; ``None`` = fixed steps), not below
   ``min_step_km``, and lands exactly on the report mileages;
4. smooths and applies the depth (wheel: spread round the circumference already in the
   load-case rate; rail: per axle passage × passages in the step), checks the volume
   balance (law volume vs profile change, within 1 %), records the measures.

Predicted profiles whose contact geometry the dynamics refuse end the loop with the outcome
``out_of_service`` at the mileage reached, not with an error.

Operating mix: ``LoadCase`` = one simulated (section × speed × direction) case and the track
length it stands for per traversal; ``Route`` = a trip of the vehicle, its share of the
trips and how many times it traverses each load case; ``trains_per_day`` ×
``axles_per_train`` give the axle passages over each rail site; ``vehicle_km_per_day``
converts vehicle km into days of traffic for the rails (``None``: the rails are not updated
in the loop, their per-passage rates are still reported).

Wheels are keyed ``(axle, side)`` (all wheels the load cases return are tracked — both
wheels of every axle); rails ``(site, side)``.
"""

from __future__ import annotations

import inspect
import pickle
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields

import numpy as np

from backend.physics.friction import FRICTION_STATES

from . import curves
from .loadcase import NOMINAL_WHEEL_RADIUS, LoadCaseWear
from .measures import MeasureError, rail_measures, wheel_measures
from .update import BALANCE_TOLERANCE, DEFAULT_SMOOTHING_LENGTH, apply_depth, smooth_depth, volume_balance

DEFAULT_REPORT_KM = (30000.0, 60000.0, 90000.0)

# Version of the wear model's results, stored with every prediction (``to_dict``) so that a
# forecast kept for years says which model made it. Raise it when a change moves results.
WEAR_MODEL_VERSION = 4
WEAR_MODEL_HISTORY = {
    1: "Ding2022 eq. 7 read as micrograms per metre "
       "rolled, about 24.5 times less wear than the current reading; in reverse runs each wheel's rail wear was "
       "put on the opposite rail. Its wear depths, mileages to limit and rail wear are not comparable with "
       "version 2: re-run the forecast.",
    2: "eq. 7 as worn profile area per km rolled (mm^2/km, D in mm; pi f mm^3 of wheel per km), "
       "each wheel on its own side's rail in both directions, step control on the smoothed depth; but every load "
       "case that starts mid-line began on full track irregularity (its fade-in sat at the line's start), and the "
       "start transient added flange wear (main-line example: 1.06 instead of 0.68 mm of flange-face wear at "
       "90 000 km on the leading outer wheels). Re-run the forecast.",
    3: "as version 2, with the irregularity fading in over the 10 m ahead of each "
       "load case's own start; but where every creep force of a wheelset saturated the same way, the quasi-static "
       "spin could be solved to ~1e6 rad/s, giving one recorded sample a creepage of ~1e5 and a wear number of "
       "~1e9 N (on the LIM metro line single 200 km steps wore flange faces 2.84 mm back, or 10 mm into a tread, "
       "from one yard run); and where a steep flange face wore deeper below than above, its nodes were clamped "
       "forward to a vertical wall before the depth was rescaled to the worn area, which can give the clamped "
       "nodes' area to the nodes still free to move. Re-run the forecast.",
    4: "as version 3, with the quasi-static spin kept between the spins that zero the points' creepages, and an "
       "overhanging face made single-valued after the rescale by pooling its run of nodes to their mean lateral "
       "(the run keeps its worn area).",
}
INTEGRATORS = ("euler", "heun")
#: Arc length [m] by which a load case's contact band is widened on either side when its rates
#: are kept (``LoopOptions.reuse_tolerance``): a re-run of the case on slightly worn profiles
#: moves its contact by less than this.
REUSE_MARGIN = 2.0e-3


#: A wheel worn deeper than this has no rim left to wear (the reprofiling limits of EN 15313
#: come within a few mm): the prediction has left the model's range [m].
MAX_WHEEL_DEPTH = 0.040


class WearRangeError(ValueError):
    """A predicted wheel left the range of the model (worn deeper than ``max_wheel_depth``)."""


class LoadCaseError(ValueError):
    """A load case could not be computed on the state the prediction had reached (its message
    says at which mileage, and the driver's which load case and why)."""


class LoadCaseProfileError(ValueError):
    """A load case whose dynamics refused the wheel/rail profiles for their contact geometry (no
    contact, flange contact of the centred wheelset, holes in the contact table): on predicted
    profiles, the pair no longer fits the track."""


#: ``WearPrediction.outcome`` of a loop that reached its horizon / ended where the predicted
#: profiles no longer fit the track
COMPLETED = "completed"
OUT_OF_SERVICE = "out_of_service"
#: ``out_of_service_measure`` of predicted profiles the dynamics refuse: their contact geometry
#: (a load-case run that stops on them gives its outcome status instead)
CONTACT_GEOMETRY = "contact_geometry"


class OperatingMixError(ValueError):
    """An operating mix that is inconsistent (unknown load case, negative share...)."""


@dataclass(frozen=True)
class LoadCase:
    """One simulated case: a line section at a speed and direction.

    ``length_m`` is the track length one traversal of this case stands for [m]; the
    simulated distance may be shorter (rates are per metre)."""

    name: str
    site: str
    length_m: float
    speed_kmh: float = 0.0
    direction: str = "forward"
    curve_radius_m: float | None = None  # None = straight (used by the synthetic load cases)
    curve_side: str | None = None  # 'left' | 'right' curve (synthetic load cases)
    start_chainage_m: float | None = None  # simulated range (simulation-driven load cases)
    end_chainage_m: float | None = None
    friction_state: str | None = None  # named friction state on both rails (default: the scenario's)

    def __post_init__(self):
        if not self.length_m > 0:
            raise OperatingMixError(f"load case {self.name!r}: length_m must be > 0, got {self.length_m}")
        if self.friction_state is not None and self.friction_state not in FRICTION_STATES:
            raise OperatingMixError(f"load case {self.name!r}: friction_state must be one of "
                                    f"{', '.join(FRICTION_STATES)}, got {self.friction_state!r}")
        if self.direction not in ("forward", "reverse"):
            raise OperatingMixError(f"load case {self.name!r}: direction must be 'forward' or 'reverse', "
                                    f"got {self.direction!r}")


@dataclass(frozen=True)
class Route:
    """A trip: share of the vehicle's trips and traversals of each load case per trip."""

    name: str
    share: float
    passes: Mapping[str, float]
    length_km: float | None = None  # default: Σ passes × load case length


@dataclass(frozen=True)
class OperatingMix:
    """Load cases, routes and traffic of a line (see module docstring)."""

    load_cases: Sequence[LoadCase]
    routes: Sequence[Route]
    trains_per_day: float = 0.0
    axles_per_train: int = 4
    vehicle_km_per_day: float | None = None
    #: Train runs over the line in one trip of a route: 2 for a round trip (``both_directions``).
    #: ``trains_per_day`` counts runs, so a rail site passed once each way per round trip sees
    #: ``trains_per_day × axles_per_train`` axle passages a day, as in one direction.
    runs_per_trip: int = 1

    def __post_init__(self):
        names = [c.name for c in self.load_cases]
        if len(set(names)) != len(names):
            raise OperatingMixError(f"duplicate load case names in {names}")
        if not self.routes:
            raise OperatingMixError("operating mix needs at least one route")
        for r in self.routes:
            if r.share < 0:
                raise OperatingMixError(f"route {r.name!r}: share must be >= 0")
            for c, n in r.passes.items():
                if c not in names:
                    raise OperatingMixError(f"route {r.name!r}: unknown load case {c!r}; known: {names}")
                if n < 0:
                    raise OperatingMixError(f"route {r.name!r}: passes of {c!r} must be >= 0")
        if sum(r.share for r in self.routes) <= 0:
            raise OperatingMixError("route shares sum to zero")
        if self.runs_per_trip < 1:
            raise OperatingMixError(f"runs_per_trip must be >= 1, got {self.runs_per_trip}")

    @property
    def cases(self) -> dict[str, LoadCase]:
        return {c.name: c for c in self.load_cases}

    def route_length_km(self, route: Route) -> float:
        own = sum(n * self.cases[c].length_m for c, n in route.passes.items()) / 1000.0
        if route.length_km is None:
            return own
        if route.length_km + 1e-9 < own:
            raise OperatingMixError(f"route {route.name!r}: length_km {route.length_km} < its load cases' {own:.3f} km")
        return route.length_km

    def traversals_per_km(self) -> dict[str, float]:
        """Traversals of each load case per vehicle km [1/km]."""
        shares = np.array([r.share for r in self.routes], dtype=float)
        shares = shares / shares.sum()
        mean_trip = float(sum(s * self.route_length_km(r) for s, r in zip(shares, self.routes, strict=True)))
        if mean_trip <= 0:
            raise OperatingMixError("mean trip length is zero")
        out = dict.fromkeys(self.cases, 0.0)
        for s, r in zip(shares, self.routes, strict=True):
            for c, n in r.passes.items():
                out[c] += s * n / mean_trip
        return out

    def axle_passages_per_day(self) -> dict[str, float]:
        """Axle passages over the rails of each load case per day (all trains) [1/day]."""
        shares = np.array([r.share for r in self.routes], dtype=float)
        shares = shares / shares.sum()
        out = dict.fromkeys(self.cases, 0.0)
        for s, r in zip(shares, self.routes, strict=True):
            for c, n in r.passes.items():
                out[c] += self.trains_per_day / self.runs_per_trip * self.axles_per_train * s * n
        return out


@dataclass
class WearState:
    """Current profiles: wheels keyed (axle, side), rails keyed (site, side)."""

    wheels: dict
    rails: dict = field(default_factory=dict)

    def copy(self) -> WearState:
        return WearState(dict(self.wheels), dict(self.rails))


#: (field of :class:`WheelLimits`, boundary measure, bound, measure series of a prediction)
#: of every bound a forecast checks: the minimum and maximum of each wheel measure.
LIMIT_BOUNDS = (
    ("flange_thickness_min", "flange_thickness_mm", "min", "flange_thickness"),
    ("flange_thickness_max", "flange_thickness_mm", "max", "flange_thickness"),
    ("flange_height_min", "flange_height_mm", "min", "flange_height"),
    ("flange_height_max", "flange_height_mm", "max", "flange_height"),
    ("qr_min", "qr_mm", "min", "qr"),
    ("qr_max", "qr_mm", "max", "qr"),
    ("diameter_min", "diameter_mm", "min", "diameter"),
    ("diameter_max", "diameter_mm", "max", "diameter"),
    ("lim_air_gap_min", "lim_air_gap_mm", "min", "lim_air_gap"),
    ("lim_air_gap_max", "lim_air_gap_mm", "max", "lim_air_gap"),
)
#: the bound a wearing wheel crosses, per measure (the ``limit`` of a forecast row none of
#: whose bounds is reached within the horizon)
WEARING_BOUND = {"flange_thickness_mm": "min", "flange_height_mm": "max", "qr_mm": "min", "diameter_mm": "min",
                 "lim_air_gap_mm": "min"}


@dataclass
class WheelLimits:
    """Limits of the reprofiling forecast [m] (EN 15313 in-service, 330 <= D < 760 mm, and the
    operator's LIM air gap band of 8-12 mm). ``None``: that bound is not forecast.

    Every bound of the fleet's limit set is forecast, the maxima as well as the minima, so a
    forecast and an alarm raised from the same set agree: a wheel whose Sd is above the set's
    maximum has reached that limit at 0 km. Note on Sd maxima: the datum-referenced Sd grows
    with tread wear, and EN 15313's 33 mm sits 0.1 mm above the new LMA's 32.9 mm, so an LMA
    fleet on the default set reaches it after a few thousand km; an operator's own table (a
    fleet's limit set) has to say what its Sd maximum means."""

    flange_thickness_min: float | None = 0.0275
    flange_thickness_max: float | None = 0.033
    flange_height_max: float | None = 0.036
    qr_min: float | None = 0.0065
    diameter_min: float | None = None
    lim_air_gap_min: float | None = 0.008
    lim_air_gap_max: float | None = 0.012
    flange_height_min: float | None = None
    qr_max: float | None = None
    diameter_max: float | None = None

    @classmethod
    def from_limit_set(cls, limit_set) -> WheelLimits:
        """The forecast's limits from a profile limit set (``backend.physics.profiles.limits.
        LimitSet``, values in mm): the minimum and maximum of Sd, Sh, qR, the diameter and the
        LIM air gap, each None where the set has none."""
        def bound(measure, which):
            lim = limit_set.limits.get(measure)
            v = None if lim is None else getattr(lim, which)
            return None if v is None else float(v) / 1000.0

        return cls(**{name: bound(measure, "minimum" if which == "min" else "maximum")
                      for name, measure, which, _ in LIMIT_BOUNDS})

    def to_mm(self) -> dict:
        """Every limit in mm (None: not forecast): the snapshot a service forecast keeps of the
        limits it was requested under (:meth:`from_mm` reads it back)."""
        return {f.name: (None if getattr(self, f.name) is None else getattr(self, f.name) * 1000.0)
                for f in fields(self)}

    @classmethod
    def from_mm(cls, values: Mapping, *, strict: bool = True) -> WheelLimits:
        """The limits of a :meth:`to_mm` snapshot (mm); a key it lacks keeps its default. A key it
        does not know raises, or with ``strict=False`` is left out (a snapshot stored by another
        version of the model)."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown and strict:
            raise ValueError(f"limits_mm: unknown limit(s) {unknown}; known: {sorted(known)}")
        return cls(**{k: (None if v is None else float(v) / 1000.0) for k, v in values.items() if k in known})

    def forecast_mm(self) -> dict:
        """The limit of each forecast measure [mm]: the bound a wearing wheel crosses, else the
        measure's other bound (:meth:`bounds_mm` has both)."""
        out = {}
        for measure, b in self.bounds_mm().items():
            first = WEARING_BOUND.get(measure, "min")
            out[measure] = b[first] if b[first] is not None else b["max" if first == "min" else "min"]
        return out

    def bounds_mm(self) -> dict:
        """``{measure: {"min": mm | None, "max": mm | None}}`` of every measure with a bound."""
        out: dict = {}
        for name, measure, which, _ in LIMIT_BOUNDS:
            v = getattr(self, name)
            if v is not None:
                out.setdefault(measure, {"min": None, "max": None})[which] = v * 1000.0
        return out


@dataclass
class WearPrediction:
    """Results of ``predict_wear`` (SI inside; ``to_dict`` gives the boundary units)."""

    km: list = field(default_factory=list)
    wheel_measures: dict = field(default_factory=dict)  # key -> list of dicts per record
    wheel_worn_area: dict = field(default_factory=dict)  # key -> list [m²] vs initial
    wheel_max_depth: dict = field(default_factory=dict)  # key -> list [m] vs initial
    lim_gap: dict = field(default_factory=dict)  # axle -> list [m]
    rail_passes: dict = field(default_factory=dict)  # (site, side) -> list of passages
    rail_measures: dict = field(default_factory=dict)  # (site, side) -> list of dicts
    rail_worn_area: dict = field(default_factory=dict)
    reports: dict = field(default_factory=dict)  # km -> WearState
    report_depth: dict = field(default_factory=dict)  # km -> {key: depth vs initial [m]}
    forecast: dict = field(default_factory=dict)  # key -> {measure: km | None}
    forecast_bounds: dict = field(default_factory=dict)  # key -> {measure: (bound "min"/"max", limit [mm])}
    balance_errors: list = field(default_factory=list)
    steps_km: list = field(default_factory=list)
    load_case_calls: int = 0
    load_case_runs: int = 0  # load cases computed (the others' rates kept: LoopOptions.reuse_tolerance)
    limits: WheelLimits | None = None  # of the forecast
    budgets: dict = field(default_factory=dict)  # km -> load_case_budget(...) of the state at km
    outcome: str = COMPLETED  # or OUT_OF_SERVICE (MileageLoop)
    out_of_service_km: float | None = None
    out_of_service_reason: str | None = None
    out_of_service_measure: str | None = None  # CONTACT_GEOMETRY: what ended the forecast
    out_of_service_limits: list = field(default_factory=list)  # every wheel limit crossed by then

    def measure_series(self, key, name: str) -> np.ndarray:
        return np.array([m[name] for m in self.wheel_measures[key]])

    def to_dict(self) -> dict:
        """JSON-ready summary: per report km per wheel the measures in mm, the forecast, and the
        ``outcome`` (``completed``, or ``out_of_service`` with ``out_of_service_km``, ``_reason``,
        ``_measure`` and ``_limits``: the wheel limits crossed by then)."""
        reports = []
        for km in sorted(self.reports):
            i = int(np.argmin(np.abs(np.asarray(self.km) - km)))
            wheels = {}
            for key in self.wheel_measures:
                m = self.wheel_measures[key][i]
                wheels[wheel_name(key)] = {
                    "flange_height_mm": _mm(m.get("flange_height")),
                    "flange_thickness_mm": _mm(m.get("flange_thickness")),
                    "qr_mm": _mm(m.get("qr")),
                    "diameter_mm": _mm(m.get("diameter")),
                    "flange_face_wear_mm": _mm(m.get("flange_face_wear")),
                    "worn_area_mm2": self.wheel_worn_area[key][i] * 1e6,
                    "max_depth_mm": self.wheel_max_depth[key][i] * 1e3,
                    "lim_air_gap_mm": _mm(self.lim_gap[key[0]][i]) if key[0] in self.lim_gap else None,
                }
            reports.append({"mileage_km": km, "wheels": wheels})
        forecast = {
            wheel_name(k): {"limit_reached_km": dict(v)} for k, v in self.forecast.items()
        }
        return {"reports": reports, "forecast": forecast, "max_balance_error": max(self.balance_errors, default=0.0),
                "wear_model_version": WEAR_MODEL_VERSION,
                "limits_mm": (self.limits or WheelLimits()).forecast_mm(),
                "limit_bounds_mm": (self.limits or WheelLimits()).bounds_mm(),
                "load_case_evaluations": self.load_case_calls, "load_case_runs": self.load_case_runs,
                "load_case_budget": [{"mileage_km": km, "load_cases": b} for km, b in sorted(self.budgets.items())],
                "outcome": self.outcome, "out_of_service_km": self.out_of_service_km,
                "out_of_service_reason": self.out_of_service_reason,
                "out_of_service_measure": self.out_of_service_measure,
                "out_of_service_limits": list(self.out_of_service_limits)}


def wear_model_status(result: Mapping | None) -> dict:
    """``wear_model_version`` of a stored prediction (``to_dict`` output; 1 when it carries
    none: stored before versions were recorded), whether it is the current model's, and the
    history note of its version. All None without a stored result (not a mapping)."""
    if not isinstance(result, Mapping):
        return {"wear_model_version": None, "wear_model_current": None, "wear_model_note": None}
    version = int(result.get("wear_model_version", 1))
    return {"wear_model_version": version, "wear_model_current": version == WEAR_MODEL_VERSION,
            "wear_model_note": WEAR_MODEL_HISTORY.get(version)}


def wheel_name(key) -> str:
    axle, side = key
    return f"axle{axle}_{side}"


def _mm(v):
    return None if v is None or not np.isfinite(v) else float(v) * 1e3


def _safe_wheel_measures(profile, reference, nominal_radius):
    try:
        return wheel_measures(profile, reference, nominal_radius)
    except MeasureError:
        return {"flange_height": np.nan, "flange_thickness": np.nan, "qr": np.nan, "diameter": np.nan,
                "flange_face_wear": np.nan}


def _max_depth(reference, profile) -> float:
    d = _normal_wear(reference, profile)
    return float(np.nanmax(d)) if np.any(np.isfinite(d)) else 0.0


def _worn_area(reference, profile) -> float:
    rl, rh = curves.as_arrays(reference)
    pl, ph = curves.as_arrays(profile)
    return curves.area_between(rl, rh, pl, ph)


@dataclass(frozen=True)
class LoopOptions:
    """Step control, horizon and limits of a mileage loop (SI; mileages in km).

    Parameters
    ----------
    to_km : float
        Target vehicle mileage [km].
    report_km : sequence of float
        Mileages at which the profiles are kept [km] (``to_km`` is always one).
    step_km : float
        Largest mileage step [km] (fixed step when ``depth_step`` is None).
    depth_step : float or None
        Largest wear depth of any profile per step [m] (~0.1 mm), after the smoothing the update
        applies.
    min_step_km : float
        Smallest step under depth control [km].
    smoothing_length : float
        σ of the area-preserving smoothing [m].
    nominal_radius : float
        New-wheel taperline radius [m] (the LIM gap's reference).
    nominal_gap : float or None
        LIM air gap with new wheels [m]; gap = nominal − (r_new − r_now), mean of the axle's
        two wheels. None: the gap is not tracked nor forecast (a start profile whose diameter
        is unknown).
    start_radius : float or None
        Taperline radius of the start profiles [m]: a measured wheel's diameter / 2, from which
        its diameter and gap go on. None: the start profiles are new wheels (``nominal_radius``).
    limits : WheelLimits
        Reprofiling limits for the forecast.
    update_rails : bool
        Advance the rails too (needs the mix's ``vehicle_km_per_day``).
    balance_tolerance, strict_balance : float, bool
        Volume balance tolerance; raise when exceeded if strict.
    integrator : {'euler', 'heun'}
        ``euler``: the rates at the start of each step (one evaluation per step). ``heun``: the
        mean of the rates at the start and at the Euler-predicted end of the step (two
        evaluations per step) — where the contact flips between two places on the profile from
        one state to the next (a worn flange root), Euler wears them in alternate steps and
        the measures zig-zag; the trapezoidal rule wears both in each step.
    max_wheel_depth : float
        Stop with :class:`WearRangeError` when a wheel is worn deeper than this [m] (the
        prediction has left the model's range: a wrong scale, or a horizon far past the limits).
    reuse_tolerance : float or None
        Keep a load case's rates from its last evaluation while no profile it ran on has moved
        by more than this [m] inside its contact band (the nodes its wear reached, widened by
        :data:`REUSE_MARGIN`): only the load cases whose contact changed are evaluated again.
        Wear only removes material, so a part of a profile outside the band comes closer to the
        other profile by at most the band's own movement (the wheel sinks with its worn band),
        within the tolerance too. None: every load case at every evaluation. What it saves
        depends on the line: on the LIM metro line the tread, which every load case runs on,
        moves 0.04-0.07 mm in a 0.1 mm step, and at 0.05 mm 660 of 700 load cases still ran to
        30 000 km (docs/studies/lim-metro-line.md). A load-case budget at a report mileage holds
        the kept rates of the cases not evaluated there.
    """

    to_km: float = 90000.0
    report_km: tuple[float, ...] = DEFAULT_REPORT_KM
    step_km: float = 5000.0
    depth_step: float | None = 1.0e-4
    min_step_km: float = 100.0
    smoothing_length: float = DEFAULT_SMOOTHING_LENGTH
    nominal_radius: float = NOMINAL_WHEEL_RADIUS
    nominal_gap: float | None = 0.010
    start_radius: float | None = None
    limits: WheelLimits = field(default_factory=WheelLimits)
    update_rails: bool = True
    balance_tolerance: float = BALANCE_TOLERANCE
    strict_balance: bool = False
    integrator: str = "euler"
    max_wheel_depth: float = MAX_WHEEL_DEPTH
    reuse_tolerance: float | None = None

    def __post_init__(self) -> None:
        if self.reuse_tolerance is not None and not self.reuse_tolerance >= 0:
            raise ValueError(f"reuse_tolerance must be >= 0 or None, got {self.reuse_tolerance}")
        if self.integrator not in INTEGRATORS:
            raise ValueError(f"integrator must be one of {INTEGRATORS}, got {self.integrator!r}")
        if not self.to_km > 0:
            raise ValueError(f"to_km must be > 0, got {self.to_km}")
        if not self.step_km > 0:
            raise ValueError(f"step_km must be > 0, got {self.step_km}")
        if not self.start_radius_or_nominal > 0:
            raise ValueError(f"start_radius must be > 0, got {self.start_radius}")
        object.__setattr__(self, "report_km", tuple(float(k) for k in self.report_km))

    @property
    def reports(self) -> list[float]:
        """The report mileages inside the horizon, ``to_km`` included, ascending [km]."""
        return sorted({float(k) for k in self.report_km if 0 < k <= self.to_km} | {float(self.to_km)})

    @property
    def start_radius_or_nominal(self) -> float:
        return self.nominal_radius if self.start_radius is None else float(self.start_radius)


#: Version of :class:`LoopState`'s layout; a stored state of another version is refused.
LOOP_STATE_VERSION = 1


@dataclass
class LoopState:
    """Where a mileage loop stands: everything a resumed loop needs (:meth:`MileageLoop.dump`).

    ``pending``: with the Heun integrator, the rates at the step's start and the step's length
    [km], waiting for the rates of the trial state at the step's end. ``kept``: with
    ``LoopOptions.reuse_tolerance``, every load case's last rates and the profiles they were
    computed on (:class:`KeptRates`)."""

    options: LoopOptions
    case_names: tuple[str, ...]
    km: float
    state: WearState
    reference: WearState
    passes_so_far: dict
    prediction: WearPrediction
    steps: int = 0
    evaluations: int = 0
    pending: tuple[_Rates, float] | None = None
    version: int = LOOP_STATE_VERSION
    kept: dict[str, KeptRates] | None = None


@dataclass
class KeptRates:
    """A load case's rates (``wear``) and what they were computed on: the profiles of every wheel
    and of the site's rails at that evaluation, each with its contact band (a node mask: the nodes
    the case's wear reached, widened by :data:`REUSE_MARGIN`)."""

    wear: LoadCaseWear
    wheels: dict
    rails: dict
    wheel_bands: dict
    rail_bands: dict
    evaluation: int

    @classmethod
    def of(cls, wear: LoadCaseWear, state: WearState, site: str, evaluation: int) -> KeptRates:
        wheels = {key: state.wheels[key] for key in wear.wheel_depth_per_m if key in state.wheels}
        rails = {side: state.rails[(site, side)] for side in wear.rail_depth_per_passage if (site, side) in state.rails}
        return cls(wear, wheels, rails,
                   {key: contact_band(wear.wheel_depth_per_m[key], prof) for key, prof in wheels.items()},
                   {side: contact_band(wear.rail_depth_per_passage[side], prof) for side, prof in rails.items()},
                   evaluation)

    def moved(self, state: WearState, site: str) -> float:
        """Largest displacement [m] of a node inside the contact bands from these profiles to
        ``state``'s (inf when a profile's nodes differ in number or a profile is missing)."""
        worst = 0.0
        for key, then in self.wheels.items():
            worst = max(worst, band_displacement(then, state.wheels.get(key), self.wheel_bands[key]))
        for side, then in self.rails.items():
            worst = max(worst, band_displacement(then, state.rails.get((site, side)), self.rail_bands[side]))
        return worst


def contact_band(depth, profile, margin: float | None = None) -> np.ndarray:
    """Mask of the profile's nodes within ``margin`` of arc length (default :data:`REUSE_MARGIN`)
    of a node with wear depth > 0."""
    margin = REUSE_MARGIN if margin is None else margin
    hit = np.asarray(depth, dtype=float) > 0
    if not hit.any():
        return hit
    s = curves.arc_length(*curves.as_arrays(profile))
    sh = s[hit]
    if sh.size == 1:
        return np.abs(s - sh[0]) <= margin
    i = np.clip(np.searchsorted(sh, s), 1, sh.size - 1)  # the worn nodes either side of each node
    return np.minimum(np.abs(s - sh[i - 1]), np.abs(s - sh[i])) <= margin


def band_displacement(then, now, band: np.ndarray) -> float:
    """Largest distance [m] a node inside ``band`` moved from profile ``then`` to ``now``."""
    if now is None:
        return float("inf")
    if now is then:
        return 0.0
    lt, ht = curves.as_arrays(then)
    ln, hn = curves.as_arrays(now)
    if lt.shape != ln.shape or band.shape != lt.shape:
        return float("inf")
    if not band.any():
        return 0.0
    return float(np.max(np.hypot(ln - lt, hn - ht)[band]))


@dataclass(frozen=True)
class Evaluation:
    """The load-case evaluation a loop waits for: ``state`` (the profiles to run the load cases
    on), ``km`` (the mileage those profiles stand for), ``trial`` (Heun's trial state at the
    step's end), ``index`` (evaluations supplied before this one: 0, 1, ...) and ``cases`` (the
    load cases to evaluate, in the mix's order: all of them, or with
    ``LoopOptions.reuse_tolerance`` those whose contact changed since their kept rates)."""

    state: WearState
    km: float
    trial: bool
    index: int
    cases: tuple[str, ...] = ()


class MileageLoop:
    """The mileage loop one step at a time, resumable from its stored state.

    ``MileageLoop(initial_state, mix, options)`` starts at 0 km. Each mileage step needs one
    load-case evaluation (two with Heun): :meth:`request` names the profiles to evaluate every
    load case on, :meth:`supply` takes ``{load case name: LoadCaseWear}`` computed on them (or
    :meth:`refuse` the error a load case raised) and advances. :meth:`step` does one mileage
    step with a ``load_case_wear(state)`` callable, :meth:`run` all of them, :meth:`result`
    returns the :class:`WearPrediction` so far. :meth:`dump` / :meth:`load` store and resume the
    loop between steps (a service chain continues from its last state instead of replaying the
    steps before it), so each step costs the same however far the loop has gone.

    A load case refused on predicted profiles for their contact geometry
    (:class:`LoadCaseProfileError`: the pair no longer fits the track) ends the loop with the
    outcome ``out_of_service`` at the mileage the profiles stand for; on the initial profiles
    it is an input error (:class:`LoadCaseError`).
    """

    def __init__(self, initial_state: WearState, mix: OperatingMix, options: LoopOptions | None = None) -> None:
        options = options or LoopOptions()
        self.mix = mix
        self._derived(options)
        state = initial_state.copy()
        self._s = LoopState(options=options, case_names=tuple(c.name for c in mix.load_cases), km=0.0, state=state,
                            reference=initial_state.copy(), passes_so_far=dict.fromkeys(state.rails, 0.0),
                            prediction=WearPrediction(limits=options.limits))
        self._trial: WearState | None = None
        self._record(0.0)

    def _derived(self, options: LoopOptions) -> None:
        mix = self.mix
        self._per_km = mix.traversals_per_km()
        self._passes_day = mix.axle_passages_per_day()
        self._cases = mix.cases
        self._rails_move = bool(options.update_rails and mix.vehicle_km_per_day is not None
                                and mix.vehicle_km_per_day > 0)
        self._budget_km = {0.0, *options.reports}

    @classmethod
    def load(cls, data: bytes | LoopState, mix: OperatingMix) -> MileageLoop:
        """The loop of a stored state (:meth:`dump`) on its operating mix (the same load cases)."""
        st = pickle.loads(data) if isinstance(data, (bytes, bytearray, memoryview)) else data
        if not isinstance(st, LoopState) or st.version != LOOP_STATE_VERSION:
            raise ValueError(f"not a mileage loop state of version {LOOP_STATE_VERSION}: {type(st).__name__}")
        names = tuple(c.name for c in mix.load_cases)
        if names != st.case_names:
            raise ValueError(f"the stored loop state is of load cases {list(st.case_names)}, the mix has {list(names)}")
        loop = cls.__new__(cls)
        loop.mix = mix
        loop._derived(st.options)
        loop._s = st
        loop._trial = None
        return loop

    def dump(self) -> bytes:
        """The loop's state as bytes (:meth:`load` resumes it)."""
        return pickle.dumps(self._s, protocol=pickle.HIGHEST_PROTOCOL)

    @property
    def options(self) -> LoopOptions:
        return self._s.options

    @property
    def km(self) -> float:
        """Mileage reached [km]."""
        return self._s.km

    @property
    def steps(self) -> int:
        """Mileage steps done."""
        return self._s.steps

    @property
    def evaluations(self) -> int:
        """Load-case evaluations supplied."""
        return self._s.evaluations

    @property
    def state(self) -> WearState:
        """The profiles at :attr:`km`."""
        return self._s.state

    @property
    def progress(self) -> float:
        """Mileage reached over the mileage asked (1 when done, also when ended early)."""
        return 1.0 if self.done else min(1.0, self._s.km / self._s.options.to_km)

    @property
    def out_of_service(self) -> bool:
        return self._s.prediction.outcome == OUT_OF_SERVICE

    @property
    def done(self) -> bool:
        return self.out_of_service or self._s.km >= self._s.options.to_km - 1e-6

    def request(self) -> Evaluation:
        """The evaluation the loop needs next (raises when it is done)."""
        if self.done:
            raise RuntimeError("the mileage loop is done: nothing to evaluate")
        s = self._s
        if s.pending is None:
            return Evaluation(s.state, s.km, False, s.evaluations, self._to_evaluate(s.state))
        if self._trial is None:
            rates, dkm = s.pending
            trial = s.state.copy()
            for key, rate in rates.wheel.items():
                trial.wheels[key] = apply_depth(s.state.wheels[key], rate * dkm, s.options.smoothing_length,
                                                "wheel").profile
            for rk, rate in rates.rail.items():
                trial.rails[rk] = apply_depth(s.state.rails[rk], rate * dkm, s.options.smoothing_length, "rail").profile
            self._trial = trial
        return Evaluation(self._trial, s.km + s.pending[1], True, s.evaluations, self._to_evaluate(self._trial))

    def _to_evaluate(self, state: WearState) -> tuple[str, ...]:
        """The load cases an evaluation on ``state`` needs: all, or with ``reuse_tolerance`` those
        without kept rates or whose contact bands moved by more than the tolerance."""
        s, tol = self._s, self._s.options.reuse_tolerance
        if tol is None or not s.kept:
            return s.case_names
        return tuple(name for name in s.case_names
                     if name not in s.kept or s.kept[name].moved(state, self._cases[name].site) > tol)

    def supply(self, rates: Mapping[str, LoadCaseWear]) -> bool:
        """Take the load-case wear of the requested evaluation (at least its ``cases``; kept rates
        fill in the others); True when a mileage step is done."""
        ev = self.request()
        missing = set(ev.cases) - set(rates)
        if missing:
            raise OperatingMixError(f"load_case_wear returned no result for load cases {sorted(missing)}")
        s, o = self._s, self._s.options
        fresh = {name: lc for name, lc in rates.items() if name in self._cases}
        kept_before = s.kept or {}
        rates = {name: fresh[name] if name in fresh else kept_before[name].wear for name in s.case_names}
        if o.reuse_tolerance is not None:
            kept = dict(s.kept or {})
            for name, lc in fresh.items():
                kept[name] = KeptRates.of(lc, ev.state, self._cases[name].site, s.evaluations)
            s.kept = kept
        s.prediction.load_case_calls += 1
        s.prediction.load_case_runs += len(fresh)
        s.evaluations += 1
        if not ev.trial and any(abs(s.km - b) < 1e-6 for b in self._budget_km):
            s.prediction.budgets[s.km] = load_case_budget(rates, self._cases, self._per_km, ev.state,
                                                          o.smoothing_length)
        r = _mileage_rates(rates, self._cases, self._per_km, self._passes_day, self.mix, ev.state, self._rails_move)
        if ev.trial:
            assert s.pending is not None
            start, dkm = s.pending
            s.pending, self._trial = None, None
            self._apply(start.mean_with(r), dkm)
            return True
        dkm = self._step_length(r)
        if o.integrator == "heun":
            s.pending = (r, dkm)
            return False
        self._apply(r, dkm)
        return True

    def refuse(self, exc: ValueError) -> None:
        """A load case could not be computed on the requested profiles (``exc`` says why).

        Predicted profiles whose contact geometry the dynamics refuse (:class:`LoadCaseProfileError`)
        end the loop ``out_of_service`` at :attr:`km`; anything else raises :class:`LoadCaseError`
        saying at which mileage the prediction stopped."""
        ev = self.request()
        km = self._s.km
        if isinstance(exc, LoadCaseProfileError) and (km > 0 or ev.trial):
            self._end_out_of_service(exc, ev)
            return
        if ev.trial:
            where = f"the profiles predicted (trial of the step) for {ev.km:.0f} km"
        else:
            where = "the initial profiles" if km == 0 else f"the profiles predicted for {km:.0f} km"
        raise LoadCaseError(f"wear prediction stopped at {km:.0f} km: a load case failed on {where}: {exc}") from exc

    def evaluate(self, load_case_wear: Callable[[WearState], Mapping[str, LoadCaseWear]]) -> bool:
        """One evaluation with ``load_case_wear``; True when a mileage step is done or the loop ended."""
        ev = self.request()
        try:
            rates = _call(load_case_wear, ev)
        except (WearRangeError, OperatingMixError, LoadCaseError):
            raise
        except ValueError as exc:  # e.g. a worn pair the dynamics refuse (ScenarioError)
            self.refuse(exc)
            return True
        return self.supply(rates)

    def step(self, load_case_wear: Callable[[WearState], Mapping[str, LoadCaseWear]]) -> None:
        """One mileage step (one or two evaluations of ``load_case_wear``)."""
        while not self.done and not self.evaluate(load_case_wear):
            pass

    def run(self, load_case_wear: Callable[[WearState], Mapping[str, LoadCaseWear]]) -> WearPrediction:
        """All the steps to the horizon (or to the end of service); the prediction."""
        while not self.done:
            self.step(load_case_wear)
        return self.result()

    def result(self) -> WearPrediction:
        """The prediction so far, with the km at which each measure reaches its limits."""
        pred, limits = self._s.prediction, self._s.options.limits
        pred.limits = limits
        crossings = limit_crossings(pred, limits)
        pred.forecast = {key: {m: c[0] for m, c in f.items()} for key, f in crossings.items()}
        pred.forecast_bounds = {key: {m: (c[1], c[2]) for m, c in f.items()} for key, f in crossings.items()}
        return pred

    def _step_length(self, r: _Rates) -> float:
        s, o = self._s, self._s.options
        km = s.km
        next_report = min(x for x in o.reports if x > km + 1e-6)
        dkm = min(o.step_km, next_report - km)
        if o.depth_step is not None:
            peak = _applied_peak(r, s.state, o.smoothing_length)
            if peak > 0:
                dkm = min(dkm, max(o.depth_step / peak, o.min_step_km))
        if next_report - km - dkm < 1e-6 * max(1.0, next_report):
            dkm = next_report - km
        return dkm

    def _apply(self, r: _Rates, dkm: float) -> None:
        s, o = self._s, self._s.options
        state, pred, km = s.state, s.prediction, s.km
        for key, rate in r.wheel.items():
            upd = apply_depth(state.wheels[key], rate * dkm, o.smoothing_length, "wheel")
            # worn profile area from the law (volume / 2π r at each contact) vs the profile change
            err = volume_balance(r.wheel_volume[key] * dkm, upd, None)
            _check_balance(pred, err, o.balance_tolerance, o.strict_balance,
                           f"wheel {wheel_name(key)} at {km + dkm:.0f} km")
            state.wheels[key] = upd.profile
        for rk, rate in r.rail.items():
            upd = apply_depth(state.rails[rk], rate * dkm, o.smoothing_length, "rail")
            err = volume_balance(r.rail_area[rk] * dkm, upd, None)
            _check_balance(pred, err, o.balance_tolerance, o.strict_balance, f"rail {rk} at {km + dkm:.0f} km")
            state.rails[rk] = upd.profile
            s.passes_so_far[rk] += r.rail_passes[rk] * dkm
        km += dkm
        s.km = km
        s.steps += 1
        pred.steps_km.append(dkm)
        self._record(km)
        if any(abs(km - x) < 1e-6 for x in o.reports):
            self._keep_report(min(o.reports, key=lambda x: abs(x - km)))

    def _keep_report(self, km: float) -> None:
        s = self._s
        s.prediction.reports[km] = s.state.copy()
        s.prediction.report_depth[km] = {key: _normal_wear(s.reference.wheels[key], prof)
                                         for key, prof in s.state.wheels.items()}

    def _record(self, km: float) -> None:
        s, o = self._s, self._s.options
        state, reference, pred = s.state, s.reference, s.prediction
        radius0 = o.start_radius_or_nominal
        pred.km.append(km)
        for key, prof in state.wheels.items():
            pred.wheel_measures.setdefault(key, []).append(_safe_wheel_measures(prof, reference.wheels[key], radius0))
            pred.wheel_worn_area.setdefault(key, []).append(_worn_area(reference.wheels[key], prof))
            depth = _max_depth(reference.wheels[key], prof)
            pred.wheel_max_depth.setdefault(key, []).append(depth)
            if depth > o.max_wheel_depth:
                raise WearRangeError(
                    f"wheel {wheel_name(key)} is worn {depth * 1e3:.1f} mm deep at {km:.0f} km, more than "
                    f"{o.max_wheel_depth * 1e3:.0f} mm: no rim is left to wear, the prediction is outside the model's "
                    "range; predict to a shorter mileage or check the wear scale")
        if o.nominal_gap is not None:
            for ax in sorted({k[0] for k in state.wheels}):
                ds = [pred.wheel_measures[k][-1]["diameter"] for k in state.wheels if k[0] == ax]
                r_now = 0.5 * float(np.nanmean(ds))
                pred.lim_gap.setdefault(ax, []).append(o.nominal_gap - (o.nominal_radius - r_now))
        for rk, prof in state.rails.items():
            pred.rail_passes.setdefault(rk, []).append(s.passes_so_far[rk])
            try:
                pred.rail_measures.setdefault(rk, []).append(rail_measures(prof, reference.rails[rk]))
            except (ValueError, IndexError):
                pred.rail_measures.setdefault(rk, []).append({"w1": np.nan, "w2": np.nan, "w3": np.nan})
            pred.rail_worn_area.setdefault(rk, []).append(_worn_area(reference.rails[rk], prof))

    def _end_out_of_service(self, exc: ValueError, ev: Evaluation) -> None:
        """End the loop: the profiles of ``ev`` no longer fit the track (``exc``). The outcome is
        at the mileage reached, with the profiles kept there as a report; the measure is the
        contact geometry, and the reason lists the wheel limits crossed by then."""
        s = self._s
        pred, km = s.prediction, s.km
        which = f"the trial profiles of the step to {ev.km:.0f} km" if ev.trial else f"the profiles at {km:.0f} km"
        beyond = self._limits_crossed()
        reason = f"profile out of service at {km:.0f} km: {which} no longer fit the track ({exc})"
        groups: dict[tuple[str, str, float], list[dict]] = {}
        for b in beyond:
            groups.setdefault((b["measure"], b["bound"], b["limit_mm"]), []).append(b)
        if groups:
            reason += "; limits crossed by then: " + ", ".join(
                f"{m} {bound} {lim:g} mm on {len(bs)} wheel(s) from {min(b['km'] for b in bs):.0f} km"
                for (m, bound, lim), bs in groups.items())
        pred.outcome = OUT_OF_SERVICE
        pred.out_of_service_km = km
        pred.out_of_service_reason = reason
        pred.out_of_service_measure = str(getattr(exc, "measure", CONTACT_GEOMETRY))
        pred.out_of_service_limits = beyond
        s.pending, self._trial = None, None
        if km not in pred.reports:
            self._keep_report(km)

    def _limits_crossed(self) -> list[dict]:
        out = []
        for key, f in limit_crossings(self._s.prediction, self._s.options.limits).items():
            for measure, (km, bound, limit) in f.items():
                if km is not None:
                    out.append({"wheel": wheel_name(key), "measure": measure, "bound": bound, "limit_mm": limit,
                                "km": float(km)})
        return sorted(out, key=lambda b: (b["km"], b["wheel"], b["measure"]))


def predict_wear(
    initial_state: WearState,
    load_case_wear: Callable[[WearState], Mapping[str, LoadCaseWear]],
    mix: OperatingMix,
    *,
    to_km: float = 90000.0,
    report_km: Sequence[float] = DEFAULT_REPORT_KM,
    step_km: float = 5000.0,
    depth_step: float | None = 1.0e-4,
    min_step_km: float = 100.0,
    smoothing_length: float = DEFAULT_SMOOTHING_LENGTH,
    nominal_radius: float = NOMINAL_WHEEL_RADIUS,
    nominal_gap: float | None = 0.010,
    start_radius: float | None = None,
    limits: WheelLimits | None = None,
    update_rails: bool = True,
    balance_tolerance: float = BALANCE_TOLERANCE,
    strict_balance: bool = False,
    integrator: str = "euler",
    max_wheel_depth: float = MAX_WHEEL_DEPTH,
    reuse_tolerance: float | None = None,
) -> WearPrediction:
    """Predict wheel and rail profiles over mileage: :class:`MileageLoop` run to the end.

    Parameters
    ----------
    initial_state : WearState
        Profiles at 0 km (canonical frames [m]).
    load_case_wear : callable
        ``load_case_wear(state) -> {load_case_name: LoadCaseWear}`` computed on ``state``.
    mix : OperatingMix
        Load cases, routes and traffic.
    to_km, report_km, step_km, depth_step, min_step_km, smoothing_length, nominal_radius, nominal_gap, \
start_radius, limits, update_rails, balance_tolerance, strict_balance, integrator, max_wheel_depth, \
reuse_tolerance
        As :class:`LoopOptions` (``limits`` None: EN 15313's defaults, :class:`WheelLimits`).

    Returns
    -------
    WearPrediction
        ``outcome`` ``completed``, or ``out_of_service`` with the mileage and reason where the
        predicted profiles no longer fit the track.

    Notes
    -----
    Ding2022 §3 (step control, smoothing, volume balance); forecast: the km at which each measure
    first crosses its limit, linearly interpolated between records, None when beyond the last
    mileage reached.
    """
    options = LoopOptions(to_km=to_km, report_km=tuple(report_km), step_km=step_km, depth_step=depth_step,
                          min_step_km=min_step_km, smoothing_length=smoothing_length, nominal_radius=nominal_radius,
                          nominal_gap=nominal_gap, start_radius=start_radius, limits=limits or WheelLimits(),
                          update_rails=update_rails, balance_tolerance=balance_tolerance,
                          strict_balance=strict_balance, integrator=integrator, max_wheel_depth=max_wheel_depth,
                          reuse_tolerance=reuse_tolerance)
    return MileageLoop(initial_state, mix, options).run(load_case_wear)


def _call(load_case_wear: Callable[..., Mapping[str, LoadCaseWear]], ev: Evaluation) -> Mapping[str, LoadCaseWear]:
    """``load_case_wear`` on the evaluation's profiles: for its ``cases`` when the callable takes
    them (a ``cases`` keyword), else all of its load cases (the loop keeps what it did not ask for
    as fresh rates too)."""
    try:
        takes_cases = "cases" in inspect.signature(load_case_wear).parameters
    except (TypeError, ValueError):
        takes_cases = False
    return load_case_wear(ev.state, cases=ev.cases) if takes_cases else load_case_wear(ev.state)


@dataclass
class _Rates:
    """Depth rates of one evaluation, per vehicle km: wheels [m/km] and rails [m/km], with the
    law's worn areas [m²/km] (volume balance) and the rail passages per km."""

    wheel: dict
    wheel_volume: dict
    rail: dict
    rail_area: dict
    rail_passes: dict

    def mean_with(self, other: _Rates) -> _Rates:
        def avg(a, b):
            return {k: 0.5 * (a.get(k, 0.0) + b.get(k, 0.0)) for k in set(a) | set(b)}
        return _Rates(avg(self.wheel, other.wheel), avg(self.wheel_volume, other.wheel_volume),
                      avg(self.rail, other.rail), avg(self.rail_area, other.rail_area), self.rail_passes)


def _applied_peak(r: _Rates, state: WearState, smoothing_length: float) -> float:
    """Largest depth rate [m/km] that reaches a profile: the rates after the same smoothing the
    update applies (Ding2022 §3 step control on the accumulated depth, not on the raw deposit,
    whose single-contact peaks the smoothing spreads)."""
    peak = 0.0
    for rates, profiles in ((r.wheel, state.wheels), (r.rail, state.rails)):
        for key, rate in rates.items():
            rate = np.maximum(np.asarray(rate, dtype=float), 0.0)
            if not np.any(rate > 0):
                continue
            lat, hei = curves.as_arrays(profiles[key])
            sm = smooth_depth(curves.arc_length(lat, hei), rate, smoothing_length)
            peak = max(peak, float(np.max(sm)))
    return peak


def load_case_budget(rates: Mapping[str, LoadCaseWear], cases: Mapping[str, LoadCase], per_km: Mapping[str, float],
                     state: WearState, smoothing_length: float = DEFAULT_SMOOTHING_LENGTH) -> dict:
    """Which load case wears each wheel, and where, on the profiles of ``state`` (JSON-ready, mm).

    Per load case: ``share_of_mileage`` (the fraction of the vehicle's km run in it) and per wheel
    ``worn_area_mm2_per_10000km`` (the law's worn profile area), ``tread_datum_wear_mm_per_10000km``
    (depth at the node nearest the tread datum, 70 mm from the inner face) and
    ``sd_point_wear_mm_per_10000km`` (at the node nearest the current Sd point, 10 mm above the
    datum: with the datum's, what moves EN 15313's Sd), after the smoothing the update applies
    (``smoothing_length``; a raw deposit is spiky from node to node). The datum wear lowers the
    datum; Sd rises by about its ratio to the flange face slope, and falls by the Sd point's wear."""
    points = {key: _budget_nodes(prof) for key, prof in state.wheels.items()}
    arcs = {key: curves.arc_length(*curves.as_arrays(prof)) for key, prof in state.wheels.items()}
    out: dict = {}
    for name, lc in rates.items():
        if name not in cases:
            continue
        weight = per_km[name] * cases[name].length_m  # metres of this case per vehicle km
        wheels = {}
        for key, depth in sorted(lc.wheel_depth_per_m.items()):
            if key not in state.wheels:
                continue
            depth = smooth_depth(arcs[key], np.maximum(np.asarray(depth, dtype=float), 0.0), smoothing_length)
            i_datum, i_sd = points[key]
            per_10k = weight * 1.0e4  # metres run in the case per 10 000 vehicle km
            wheels[wheel_name(key)] = {
                "worn_area_mm2_per_10000km": float(lc.wheel_area_per_m.get(key, 0.0) * per_10k * 1e6),
                "tread_datum_wear_mm_per_10000km": float(depth[i_datum] * per_10k * 1e3),
                "sd_point_wear_mm_per_10000km": float(depth[i_sd] * per_10k * 1e3) if i_sd is not None else None,
            }
        out[name] = {"share_of_mileage": float(weight / 1000.0), "wheels": wheels}
    return out


def _budget_nodes(profile) -> tuple[int, int | None]:
    """Indices of the profile's nodes nearest the tread datum and the Sd point (None: no Sd point)."""
    from backend.physics.profiles.wheel_measures import DEFAULT_L2, DEFAULT_L3, measure_wheel

    lat, hei = curves.as_arrays(profile)
    i_datum = int(np.argmin(np.abs(lat - DEFAULT_L2)))
    try:
        m = measure_wheel(curves.to_profile(profile, "wheel"))
    except ValueError:
        return i_datum, None
    z = m.tread_datum_height + DEFAULT_L3
    return i_datum, int(np.argmin((lat - m.sd_point_lateral) ** 2 + (hei - z) ** 2))


def _mileage_rates(rates, cases, per_km, passes_day, mix, state, rails_move) -> _Rates:
    """Scale the load-case rates by the operating mix to rates per vehicle km."""
    out = _Rates({}, {}, {}, {}, {})
    for name, lc in rates.items():
        if name not in cases:
            continue
        weight = per_km[name] * cases[name].length_m  # metres of this case per vehicle km
        for key, depth in lc.wheel_depth_per_m.items():
            if key not in state.wheels:
                continue
            out.wheel[key] = out.wheel.get(key, 0.0) + weight * depth
            out.wheel_volume[key] = out.wheel_volume.get(key, 0.0) + weight * lc.wheel_area_per_m.get(key, 0.0)
        if rails_move:
            pk = passes_day[name] / mix.vehicle_km_per_day  # axle passages per vehicle km
            for side, depth in lc.rail_depth_per_passage.items():
                rk = (cases[name].site, side)
                if rk not in state.rails:
                    continue
                out.rail[rk] = out.rail.get(rk, 0.0) + pk * depth
                out.rail_area[rk] = out.rail_area.get(rk, 0.0) + pk * lc.rail_area_per_passage.get(side, 0.0)
                out.rail_passes[rk] = out.rail_passes.get(rk, 0.0) + pk
    return out


def _normal_wear(reference, profile) -> np.ndarray:
    """Wear depth along the reference's inward normal at each reference node [m]."""
    rl, rh = curves.as_arrays(reference)
    pl, ph = curves.as_arrays(profile)
    if rl.shape == pl.shape and np.array_equal(rl, pl) and np.array_equal(rh, ph):
        return np.zeros(rl.size)
    return np.nan_to_num(curves.signed_normal_distance(rl, rh, pl, ph), nan=0.0)


def _check_balance(pred, err, tol, strict, where):
    if np.isfinite(err):
        pred.balance_errors.append(float(err))
    if strict and not err <= tol:
        raise ArithmeticError(f"volume balance off by {err:.3%} (> {tol:.1%}) for {where}")


def _crossing_km(km: np.ndarray, values: np.ndarray, limit: float, falling: bool) -> float | None:
    v = values if falling else -values
    lim = limit if falling else -limit
    below = np.nonzero(v <= lim)[0]
    if below.size == 0:
        return None
    j = int(below[0])
    if j == 0:
        return float(km[0])
    v0, v1 = v[j - 1], v[j]
    t = (v0 - lim) / (v0 - v1) if v0 != v1 else 1.0
    return float(km[j - 1] + t * (km[j] - km[j - 1]))


def limit_crossings(pred: WearPrediction, limits: WheelLimits) -> dict:
    """Per wheel and measure ``(km, bound, limit [mm])``: the km at which the measure first
    reaches one of its bounds (None beyond the horizon; 0 when it starts beyond one), which bound
    ("min" or "max") and its value. Every bound of ``limits`` is checked: Sd, Sh, qR, the
    diameter and the LIM air gap of the wheel's axle (mean of its two wheels), each
    against its minimum and its maximum. A measure none of whose bounds is reached reports the
    bound a wearing wheel crosses (:data:`WEARING_BOUND`). A measure without bounds is absent."""
    km = np.asarray(pred.km, dtype=float)
    out = {}
    for key in pred.wheel_measures:
        f: dict = {}
        for name, measure, which, series in LIMIT_BOUNDS:
            limit = getattr(limits, name)
            if limit is None:
                continue
            if series == "lim_air_gap":
                if key[0] not in pred.lim_gap:
                    continue
                values = np.asarray(pred.lim_gap[key[0]], dtype=float)
            else:
                values = pred.measure_series(key, series)
            f.setdefault(measure, []).append((_crossing_km(km, values, limit, which == "min"), which, limit * 1000.0))
        out[key] = {measure: _first_crossing(measure, cands) for measure, cands in f.items()}
    return out


def _first_crossing(measure: str, candidates: list) -> tuple:
    """The earliest reached of a measure's bounds, else its wearing bound (else its only one)."""
    reached = [c for c in candidates if c[0] is not None]
    if reached:
        return min(reached, key=lambda c: c[0])
    return next((c for c in candidates if c[1] == WEARING_BOUND.get(measure, "min")), candidates[0])


def forecast_limits(pred: WearPrediction, limits: WheelLimits) -> dict:
    """Km at which each wheel measure first reaches one of its limits (None beyond the horizon):
    :func:`limit_crossings` without the bound."""
    return {key: {m: c[0] for m, c in f.items()} for key, f in limit_crossings(pred, limits).items()}
