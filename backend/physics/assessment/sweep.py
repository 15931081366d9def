"""Speed sweep: scenario × speeds × wear states × irregularity seeds, and the decision per state.

The core exposes one function that evaluates one (scenario, speed, state, seed) —
:func:`evaluate_case` — and :func:`run_sweep`, which runs the cases in parallel on the
local cores (``concurrent.futures.ProcessPoolExecutor``). The service fans the same
:class:`SweepCase` objects out over Celery workers instead and then calls
:func:`collect` on the results.

The evaluator is a parameter (any picklable callable ``evaluator(case, profile) ->
RunAssessment``), so the runner is tested with a fake evaluator; the default,
:func:`evaluate_case`, calls the dynamics engine (``backend.physics.solver``).

Units: speeds are SI [m/s] inside; the CLI converts from km/h at the boundary.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from dataclasses import replace as _replace
from pathlib import Path
from typing import Any

from backend.physics.names import BUILTIN_WEAR_STATES, DEFAULT_ASSESSMENT_PROFILE, DEFAULT_WEAR_STATE
from backend.physics.scenario import MAX_SPEED_KMH

from .decision import Decision, combine_seeds_statistic, decide, wear_effect
from .errors import ProfileError, SweepRequestError
from .profiles import AssessmentProfile, get_profile, profile_names
from .run import SUMMARY_KEYS, RunAssessment
from .statistics import DEFAULT_BOOTSTRAP, SeedStatistic, seed_statistic

DATA_DIR = Path(__file__).resolve().parent / "data"


@dataclass(frozen=True)
class WearState:
    """A wheel/rail profile pair of the sweep.

    ``wheel`` / ``rail``: None keeps the scenario's (new) profile; a path replaces it — the
    wheel profile on every wheel, the rail profile on the *outer* rail of each curve (the
    inner rail stays new, Zhou2023 §4.2). Files in ``data/`` (README there: provenance).
    """

    name: str
    wheel: Path | None
    rail: Path | None
    description: str
    #: Per-wheel profiles of one car, ``{(axle 1-4, "left"|"right"): path}`` (a predicted wear
    #: state); repeated on every car of the train. Overrides ``wheel`` when given.
    wheels: Mapping[tuple[int, str], Path] | None = None


#: Worn wheel / rail used by the default worn states until the wear model predicts them.
#: The wheel is a measured worn wheel (MiniProf, Sh 28.5 / Sd 29.8 / qR 8.2 mm: wheelset gauge
#: 1360 + 2 x 29.8 = 1419.6 mm fits the 1435 mm track). The measured North-American heavy-haul
#: wheel ``worn_high_mileage.prw`` (Sh 35.4 mm) is not used: on ``site_b_hr.prr`` its contact
#: table has no contact at |y| = 10.4-11.4 mm in flange contact, and the engine refuses the
#: pair (``solver.profile_contact.ProfilePairError``; docs/studies/zhou2023.md, "Fixed").
WORN_WHEEL = DATA_DIR / "worn_car7422.whl"
WORN_RAIL = DATA_DIR / "site_b_hr.prr"

#: Wear states known to every scenario (Zhou2023 §4.1–4.2), and those registered in this process.
WEAR_STATES: dict[str, WearState] = {
    "new-new": WearState("new-new", None, None, "new wheel on new rail (the scenario's profiles)"),
    "new-worn": WearState("new-worn", None, WORN_RAIL, "new wheel on the measured worn outer rail"),
    "worn-worn": WearState("worn-worn", WORN_WHEEL, WORN_RAIL, "measured worn wheel (Car7422) on the measured worn outer rail"),
}
if tuple(WEAR_STATES) != BUILTIN_WEAR_STATES:  # the names the API and the CLI accept without importing this
    raise ImportError(f"WearStateName {BUILTIN_WEAR_STATES} differs from WEAR_STATES {tuple(WEAR_STATES)}")


def register_wear_state(state: WearState) -> WearState:
    """Make ``state`` known to :func:`wear_state` / :func:`make_request` in this process.

    Worker processes of :func:`run_sweep` inherit it (fork start method, the Linux default);
    elsewhere register the state in the worker too. Re-registering a name replaces it; the
    built-in states cannot be replaced.
    """
    if state.name in BUILTIN_WEAR_STATES:
        raise SweepRequestError(f"wear state {state.name!r} is built in and cannot be replaced")
    WEAR_STATES[state.name] = state
    return state


#: Name of the state made from a wear prediction (``railwear wear --out DIR``).
PREDICTED_STATE = "worn-worn-predicted"


def predicted_wear_state(directory: str | Path, name: str = PREDICTED_STATE, rail_site: str | None = None,
                         register: bool = True) -> WearState:
    """A wear state from the profiles a wear prediction wrote (issue 8: predicted worn/worn).

    Parameters
    ----------
    directory : path
        One report mileage of ``railwear wear --out DIR``, e.g. ``DIR/90000km``: the wheels
        ``wheel_axle<N>_<side>.whl`` (N = 1-4) and the rails ``rail_<site>_<side>.ban``.
    name : str
        State name (default ``worn-worn-predicted``).
    rail_site : str, optional
        Rail site whose outer rail is used. Default: the curve site of the smallest radius
        (site names ``R<radius>_<direction>_<chainage>``); without curve rails the rail stays new.
    register : bool
        Register the state (:func:`register_wear_state`).

    Returns
    -------
    WearState
        Every car gets the predicted wheels of its axle/side; the outer rail of the chosen
        site is used on both rails (the same both-rails deviation as the measured states, see
        :func:`backend.physics.assessment.adapters.simulate_kwargs`).

    Raises
    ------
    SweepRequestError
        If the directory or a wheel file is missing, or the rail site is unknown.
    """
    d = Path(directory)
    if not d.is_dir():
        raise SweepRequestError(f"wear state directory {str(d)!r} not found (expected railwear wear --out DIR/<km>km)")
    wheels: dict[tuple[int, str], Path] = {}
    for axle in (1, 2, 3, 4):
        for side in ("left", "right"):
            f = d / f"wheel_axle{axle}_{side}.whl"
            if not f.is_file():
                raise SweepRequestError(f"wear state directory {str(d)!r}: missing wheel file {f.name!r}")
            wheels[(axle, side)] = f
    sites: dict[str, dict[str, Path]] = {}
    for f in sorted(d.glob("rail_*_*.ban")):
        stem = f.stem[len("rail_"):]
        site, _, side = stem.rpartition("_")
        if side in ("left", "right") and site:
            sites.setdefault(site, {})[side] = f
    rail = None
    if rail_site is not None and rail_site not in sites:
        raise SweepRequestError(f"wear state directory {str(d)!r}: no rail site {rail_site!r}; "
                                f"accepted: {', '.join(sites) or 'none'}")
    if rail_site is None:
        curves = []
        for site in sites:
            parts = site.split("_")
            try:
                if parts[0].startswith("R") and parts[1] in ("left", "right"):
                    curves.append((float(parts[0][1:]), site))
            except (IndexError, ValueError):
                continue
        if curves:
            rail_site = min(curves)[1]
    if rail_site is not None:
        parts = rail_site.split("_")
        direction = parts[1] if len(parts) > 1 and parts[1] in ("left", "right") else None
        outer = "right" if direction == "left" else "left"  # a right curve, or no side named: the left rail
        rail = sites[rail_site].get(outer) or next(iter(sites[rail_site].values()))
    desc = (f"predicted wheels (per axle/side) from {d}" +
            (f" on the predicted outer rail of site {rail_site} ({rail.name})" if rail is not None else " on new rail"))
    state = WearState(name, None, rail, desc, wheels)
    return register_wear_state(state) if register else state


def state_contact_jumps(scenario, state: str, cars: int = 1) -> list[dict]:
    """Contact points that jump from tread to flange (``profile_contact.contact_jumps``) in
    the contact tables of a wear state's wheel/rail pairs on ``scenario``'s track. Such a pair is
    conformal there: the single-point Hertz tables do not describe it and a run's criteria on
    that wheel depend on the table step; the sweep reports them with the decision."""
    from backend.physics.solver.simulation import contact_jumps_of

    from .adapters import _load_scenario, simulate_kwargs

    sc = _load_scenario(scenario)
    kw = simulate_kwargs(SweepCase(sc, 1.0, state, 0, cars))
    return contact_jumps_of(sc, cars=cars, wheel_profiles=kw.get("wheel_profiles"), rail_profiles=kw.get("rail_profiles"))


def wear_state(name: str) -> WearState:
    """The :class:`WearState` of a name (:data:`WEAR_STATES`)."""
    try:
        return WEAR_STATES[name]
    except KeyError:
        raise SweepRequestError(f"unknown wear state {name!r}; accepted: {', '.join(WEAR_STATES)}") from None


#: Largest speed accepted [m/s]: the scenario's bound (:data:`backend.physics.scenario.MAX_SPEED_KMH`).
MAX_SPEED = MAX_SPEED_KMH / 3.6

Evaluator = Callable[["SweepCase", AssessmentProfile], RunAssessment]


@dataclass(frozen=True)
class SweepCase:
    """One simulation of a sweep.

    Attributes
    ----------
    scenario : Any
        Picklable scenario description handed to the dynamics engine (path, mapping or
        scenario object).
    speed : float
        Running speed [m/s].
    state : str
        Wear state name (:data:`WEAR_STATES` or one the scenario defines).
    seed : int
        Irregularity seed.
    cars : int or None
        Number of cars (None: the scenario's).
    friction : str or None
        Named friction state (``backend.physics.friction.FRICTION_STATES``) this case runs on both
        rails, replacing the scenario's ``[friction]``; None keeps the scenario's. A sweep over a
        :class:`FrictionMix` sets it from the seed (:meth:`FrictionMix.state_of`).
    """

    scenario: Any
    speed: float
    state: str
    seed: int
    cars: int | None = None
    friction: str | None = None

    def label(self) -> str:
        tail = "" if self.friction is None else f", friction {self.friction!r}"
        return f"state {self.state!r}, {self.speed * 3.6:g} km/h, seed {self.seed}{tail}"

    def to_dict(self) -> dict[str, Any]:
        """JSON form for a task queue (``scenario`` must itself be JSON-able, e.g. a path or id)."""
        return {"scenario": self.scenario, "speed": self.speed, "state": self.state, "seed": self.seed,
                "cars": self.cars, "friction": self.friction}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> SweepCase:
        try:
            cars = data.get("cars")
            friction = data.get("friction")
            return cls(data["scenario"], float(data["speed"]), str(data["state"]), int(data["seed"]),
                       None if cars is None else int(cars), None if friction is None else str(friction))
        except (KeyError, TypeError, ValueError) as exc:
            raise SweepRequestError(f"SweepCase.from_dict: bad or missing field ({exc!r})") from None


#: 2^64 / golden ratio, rounded to an odd integer: the increment of the Weyl sequence that
#: :meth:`FrictionMix.state_of` draws from (Knuth, TAOCP vol. 3, §6.4, Fibonacci hashing).
_WEYL_INCREMENT = 0x9E3779B97F4A7C15


@dataclass(frozen=True)
class FrictionMix:
    """Named friction states with their shares of the running, the friction dimension of a sweep.

    Each irregularity seed is one realisation of the uncertain inputs: its irregularity and its
    friction state. Seed ``k`` runs on the state whose share of [0, 1) holds
    ``u_k = frac(k / φ)`` (φ the golden ratio; exact in 64-bit integers). That Kronecker sequence
    is equidistributed with discrepancy O(log N / N) (Kuipers & Niederreiter, *Uniform
    Distribution of Sequences*, 1974, ch. 1 §3 and ch. 2 §3), so any N consecutive seeds run each
    state on about its share of them, the same seed always runs the same state, and a statistic
    over the seeds (maximum, percentile) is a statistic over the share-weighted mixture.
    """

    states: tuple[str, ...]
    shares: tuple[float, ...]

    def state_of(self, seed: int) -> str:
        """The friction state of irregularity seed ``seed`` (≥ 0)."""
        u = ((int(seed) * _WEYL_INCREMENT) % (1 << 64)) / float(1 << 64)
        edge = 0.0
        for name, share in zip(self.states, self.shares, strict=True):
            edge += share
            if u < edge:
                return name
        return self.states[-1]

    def counts(self, seeds: Iterable[int]) -> dict[str, int]:
        """How many of ``seeds`` run on each state."""
        out = {name: 0 for name in self.states}
        for sd in seeds:
            out[self.state_of(sd)] += 1
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"states": list(self.states), "shares": list(self.shares)}


@dataclass(frozen=True)
class SweepRequest:
    """A validated speed sweep (see :func:`make_request`)."""

    scenario: Any
    speeds: tuple[float, ...]
    states: tuple[str, ...]
    seeds: tuple[int, ...]
    profile: AssessmentProfile
    cars: int | None = None
    #: The friction dimension (:class:`FrictionMix`); None: every case on the scenario's ``[friction]``.
    friction: FrictionMix | None = None

    def case(self, state: str, speed: float, seed: int) -> SweepCase:
        """The case of (state, speed [m/s], seed), on the seed's friction state when the request has a mix."""
        return SweepCase(self.scenario, speed, state, seed, self.cars,
                         None if self.friction is None else self.friction.state_of(seed))

    def cases(self) -> list[SweepCase]:
        """All cases, state-major then speed then seed."""
        return [self.case(s, v, seed) for s in self.states for v in self.speeds for seed in self.seeds]


def make_request(
    scenario: Any,
    speeds: Iterable[float],
    *,
    states: Iterable[str] = (DEFAULT_WEAR_STATE,),
    seeds: int | Iterable[int] = 1,
    profile: str | AssessmentProfile = DEFAULT_ASSESSMENT_PROFILE,
    overrides: Mapping[str, Any] | None = None,
    cars: int | None = None,
    extra_states: Iterable[str] = (),
    friction: FrictionMix | None = None,
) -> SweepRequest:
    """Validate a sweep request.

    Parameters
    ----------
    scenario : Any
        Scenario description (not inspected here).
    speeds : iterable of float
        Candidate speeds [m/s]; each finite, > 0 and ≤ :data:`MAX_SPEED`; no duplicates.
        Sorted ascending.
    states : iterable of str
        Wear states: :data:`WEAR_STATES` plus ``extra_states`` (e.g. measured states the
        scenario defines).
    seeds : int or iterable of int
        Number of irregularity seeds (→ 0..n−1) or the explicit seeds (≥ 0).
    profile, overrides
        Assessment profile name and validated overrides (:func:`get_profile`).
    cars : int, optional
        Number of cars, ≥ 1.
    friction : FrictionMix, optional
        The friction dimension (from :func:`sweep_friction_mix`); default the scenario's ``[friction]``.

    Returns
    -------
    SweepRequest

    Raises
    ------
    SweepRequestError
        With what was wrong and what is accepted.
    """
    speeds = list(speeds)
    if not speeds:
        raise SweepRequestError("sweep: no speeds given; give at least one speed, e.g. --speeds 5,10,15")
    checked = []
    for i, v in enumerate(speeds):
        try:
            v = float(v)
        except (TypeError, ValueError):
            raise SweepRequestError(f"sweep: speed #{i + 1} {speeds[i]!r} is not a number") from None
        if not math.isfinite(v) or v <= 0:
            raise SweepRequestError(
                f"sweep: speed #{i + 1} is {v:g} m/s ({v * 3.6:g} km/h); speeds must be finite and > 0"
            )
        if v > MAX_SPEED:
            raise SweepRequestError(
                f"sweep: speed #{i + 1} is {v * 3.6:g} km/h; the largest accepted is {MAX_SPEED * 3.6:g} km/h"
            )
        checked.append(v)
    if len(set(checked)) != len(checked):
        dup = sorted({v * 3.6 for v in checked if checked.count(v) > 1})
        raise SweepRequestError(f"sweep: duplicate speeds {dup} km/h")
    states = tuple(states)
    known = tuple(WEAR_STATES) + tuple(extra_states)
    if not states:
        raise SweepRequestError(f"sweep: no wear state given; accepted: {', '.join(known)}")
    for s in states:
        if s not in known:
            raise SweepRequestError(f"sweep: unknown wear state {s!r}; accepted: {', '.join(known)}")
    if len(set(states)) != len(states):
        raise SweepRequestError(f"sweep: duplicate wear states in {list(states)}")
    if isinstance(seeds, bool):
        raise SweepRequestError("sweep: seeds must be a count or a list of integers")
    if isinstance(seeds, int):
        if seeds < 1:
            raise SweepRequestError(f"sweep: the number of seeds must be >= 1, got {seeds}")
        seed_tuple = tuple(range(seeds))
    else:
        seed_tuple = tuple(seeds)
        if not seed_tuple or any(not isinstance(s, int) or isinstance(s, bool) or s < 0 for s in seed_tuple):
            raise SweepRequestError(f"sweep: seeds must be integers >= 0, got {list(seed_tuple)}")
        if len(set(seed_tuple)) != len(seed_tuple):
            raise SweepRequestError(f"sweep: duplicate seeds in {list(seed_tuple)}")
    if cars is not None and (isinstance(cars, bool) or not isinstance(cars, int) or cars < 1):
        raise SweepRequestError(f"sweep: cars must be an integer >= 1, got {cars!r}")
    try:
        prof = get_profile(profile, overrides)
    except ProfileError as exc:
        raise SweepRequestError(f"sweep: {exc}") from None
    return SweepRequest(scenario, tuple(sorted(checked)), states, seed_tuple, prof, cars, friction)


def sweep_friction_mix(friction_states: Sequence[str] | None, friction_shares: Sequence[float] | None = None,
                       where: str = "friction_states") -> FrictionMix | None:
    """The friction dimension of a sweep, or None (every case on the scenario's ``[friction]``).

    ``friction_states`` names the states (``backend.physics.friction.FRICTION_STATES``);
    ``friction_shares`` their shares of the running, in the same order, each > 0 and summing to 1.
    Without shares the states share equally. One state runs every case on it.

    Raises
    ------
    SweepRequestError
        Naming ``where`` (or its ``shares`` field): an unknown or repeated name (with the accepted
        ones), an empty list, shares without states, or shares that are not one positive number per
        state summing to 1.
    """
    from backend.physics.names import FRICTION_STATE_NAMES

    shares_where = where.replace("states", "shares") if "states" in where else f"{where} shares"
    if friction_states is None:
        if friction_shares is not None:
            raise SweepRequestError(f"{shares_where}: give the friction states the shares are of ({where})")
        return None
    names = list(friction_states)
    if not names:
        raise SweepRequestError(f"{where}: give at least one friction state ({', '.join(FRICTION_STATE_NAMES)}) "
                                "or leave it out")
    for n in names:
        if n not in FRICTION_STATE_NAMES:
            raise SweepRequestError(f"{where}: unknown friction state {n!r}; accepted: {', '.join(FRICTION_STATE_NAMES)}")
    if len(set(names)) != len(names):
        raise SweepRequestError(f"{where}: repeated friction state in {names}")
    if friction_shares is None:
        shares = [1.0 / len(names)] * len(names)
    else:
        try:
            shares = [float(x) for x in friction_shares]
        except (TypeError, ValueError):
            raise SweepRequestError(f"{shares_where}: shares must be numbers, got {list(friction_shares)!r}") from None
        if len(shares) != len(names):
            raise SweepRequestError(f"{shares_where}: {len(shares)} share(s) for {len(names)} friction state(s) {names}")
        if any(not math.isfinite(x) or x <= 0 for x in shares):
            raise SweepRequestError(f"{shares_where}: every share must be > 0, got {shares}")
        if abs(sum(shares) - 1.0) > 1e-6:
            raise SweepRequestError(f"{shares_where}: the shares must sum to 1, got {sum(shares):.6g}")
    return FrictionMix(tuple(names), tuple(shares))


def with_friction_state(scenario_doc: Mapping[str, Any], state: str | None) -> dict[str, Any]:
    """A copy of a scenario mapping whose ``[friction]`` is the named state on both rails (``state``
    None: unchanged)."""
    doc = dict(scenario_doc)
    if state is not None:
        doc["friction"] = {"state": state}
    return doc


def service_sweep_options(
    *,
    seeds: Sequence[int],
    seeds_given: bool,
    seed_count: int | None,
    seed_start: int,
    percentile: float | None,
    resolve_kmh: float | None,
    overrides: Mapping[str, Any],
    sequential: bool = False,
    max_seeds: int | None = None,
) -> tuple[list[int], dict[str, Any]]:
    """The statistical options of a service sweep request as its seed list and profile overrides.

    ``seed_count`` N (with ``seed_start`` K) stands for the seeds K .. K+N−1 instead of an
    explicit ``seeds`` list (not both); ``percentile`` P sets the profile's decision rule to
    the P-th percentile over the seeds (``decision_statistic``/``decision_percentile``), so the
    worker's :func:`collect` applies it. ``sequential`` (the sequential seed rule, with its cap
    ``max_seeds``) and ``resolve_kmh`` (the boundary bisection) make the worker run the sweep in
    stages (:func:`plan_staged`).

    Raises
    ------
    SweepRequestError
        Naming the field.
    """
    if seed_count is not None and seeds_given:
        raise SweepRequestError("seed_count: give either seeds (a list) or seed_count with seed_start, not both")
    out_seeds = list(range(seed_start, seed_start + seed_count)) if seed_count is not None else list(seeds)
    if max_seeds is not None and not sequential:
        raise SweepRequestError("max_seeds: it caps the sequential seed rule; give sequential: true too")
    if max_seeds is not None and max_seeds < len(out_seeds):
        raise SweepRequestError(f"max_seeds: {max_seeds} is below the number of seeds ({len(out_seeds)})")
    out_overrides = dict(overrides)
    if percentile is not None:
        out_overrides.update({"decision_statistic": "percentile", "decision_percentile": float(percentile)})
    return out_seeds, out_overrides


# --------------------------------------------------------------------------- evaluation


def evaluate_case(case: SweepCase, profile: AssessmentProfile) -> RunAssessment:
    """Simulate one (scenario, speed, state, seed) and assess the run.

    Calls the dynamics engine (``backend.physics.solver``) and adapts its recorded
    channels with :func:`backend.physics.assessment.adapters.channels_from_record`.

    Raises
    ------
    SweepRequestError
        If the dynamics engine is not available in this installation.
    """
    from .adapters import simulate_case  # deferred: the solver is heavy and optional here

    return simulate_case(case, profile)


def _timed(evaluator: Evaluator, case: SweepCase, profile: AssessmentProfile) -> tuple[RunAssessment, float]:
    start = time.perf_counter()
    result = evaluator(case, profile)
    return result, time.perf_counter() - start


@dataclass
class SweepResult:
    """Per-case assessments, the seed-combined tables, decisions and the wear effect."""

    request: SweepRequest
    runs: dict[tuple[str, float, int], RunAssessment]
    tables: dict[str, dict[float, dict[str, Any]]]
    summaries: dict[str, dict[float, dict[str, float | None]]]
    decisions: dict[str, Decision]
    wear: dict[str, dict[str, Any]]
    wall_time: float = 0.0
    case_time: float = 0.0
    workers: int = 1
    errors: list[str] = field(default_factory=list)
    #: Per state and speed, per decisive criterion: maximum, percentile and its bootstrap
    #: interval of the values over the decision's seeds (filled by the statistical rule).
    statistics: dict[str, dict[float, dict[str, SeedStatistic]]] = field(default_factory=dict)
    #: Seeds behind each state's decision (the sequential rule's union; default the request's).
    seeds_of: dict[str, tuple[int, ...]] = field(default_factory=dict)

    def state_seeds(self, state: str) -> tuple[int, ...]:
        return tuple(self.seeds_of.get(state) or self.request.seeds)

    def seed_values(self, state: str, speed: float) -> dict[str, list[float | None]]:
        """Per decisive criterion its value in each seed of the decision (:meth:`state_seeds` order; None
        where a seed has no value) — the sample the decision statistic is taken over."""
        out: dict[str, list[float | None]] = {}
        seeds = self.state_seeds(state)
        per_seed = [self.runs.get((state, speed, sd)) for sd in seeds]
        for key, r in self.tables[state][speed].items():
            if not r.decisive:
                continue
            vals: list[float | None] = []
            for run in per_seed:
                c = None if run is None else run.criteria.get(key)
                vals.append(None if c is None or c.value is None else _finite(float(c.value)))
            out[key] = vals
        return out

    @property
    def parallel_efficiency(self) -> float:
        """Σ case times / (wall time × workers) [–]."""
        if self.wall_time <= 0:
            return float("nan")
        return self.case_time / (self.wall_time * self.workers)

    def to_dict(self) -> dict[str, Any]:
        """JSON shape of ``railwear sweep --json`` (speeds in km/h, forces in kN)."""
        states: dict[str, Any] = {}
        for state in self.request.states:
            rows = []
            for v in sorted(self.tables[state]):
                summary = self.summaries[state][v]
                row: dict[str, Any] = {"speed_kmh": round(v * 3.6, 9)}
                row.update(_summary_to_boundary(summary))
                table = self.tables[state][v]
                row["passed"] = all(r.passed for r in table.values() if r.decisive)
                row["criteria"] = {k: r.to_dict() for k, r in table.items()}
                if state in self.statistics and v in self.statistics[state]:
                    row["statistics"] = {k: st.to_dict() for k, st in self.statistics[state][v].items()}
                row["seeds"] = list(self.state_seeds(state))
                if self.request.friction is not None:
                    row["seed_friction"] = [self.request.friction.state_of(sd) for sd in row["seeds"]]
                row["seed_values"] = self.seed_values(state, v)
                rows.append(row)
            block: dict[str, Any] = {"speeds": rows, "decision": self.decisions[state].to_dict("kmh")}
            if self.request.friction is not None:
                block["friction_counts"] = self.request.friction.counts(self.state_seeds(state))
            states[state] = block
        return {
            "profile": self.request.profile.name,
            "seeds": list(self.request.seeds),
            "friction": None if self.request.friction is None else self.request.friction.to_dict(),
            "states": states,
            "wear_effect": _wear_to_boundary(self.wear),
            "timing": {
                "wall_time_s": self.wall_time,
                "case_time_s": self.case_time,
                "workers": self.workers,
                "parallel_efficiency": _finite(self.parallel_efficiency),
            },
        }


def _finite(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _summary_to_boundary(summary: Mapping[str, float | None]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key in SUMMARY_KEYS:
        value = summary.get(key)
        if key == "max_axle_lateral_force":
            out["max_axle_lateral_force_kN"] = None if value is None else _finite(value / 1e3)
        elif key == "axle_lateral_force_limit":
            out["axle_lateral_force_limit_kN"] = None if value is None else _finite(value / 1e3)
        else:
            out[key] = _finite(value)
    return out


def _wear_to_boundary(wear: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    out = {}
    for state, eff in wear.items():
        kmh = {k: (None if eff[k] is None else eff[k] * 3.6) for k in ("safe_speed", "reference_safe_speed", "safe_speed_change")}
        criteria = {
            key: {
                "mean_value_change": _finite(c["mean_value_change"]),
                "verdict_flips": [{"speed_kmh": f["speed"] * 3.6, "passed": f["passed"]} for f in c["verdict_flips"]],
            }
            for key, c in eff["criteria"].items()
        }
        out[state] = {
            "reference": eff["reference"],
            "safe_speed_kmh": kmh["safe_speed"],
            "reference_safe_speed_kmh": kmh["reference_safe_speed"],
            "safe_speed_change_kmh": kmh["safe_speed_change"],
            "governing_criterion": eff["governing_criterion"],
            "governing_changed": eff["governing_changed"],
            "criteria": criteria,
        }
    return out


def collect(
    request: SweepRequest,
    runs: Mapping[tuple[str, float, int], RunAssessment],
) -> SweepResult:
    """Combine per-case assessments into tables, decisions and the wear effect.

    Parameters
    ----------
    request : SweepRequest
    runs : mapping
        (state, speed [m/s], seed) → RunAssessment, for every case of the request.

    Returns
    -------
    SweepResult
        Per state and speed: criteria combined over seeds by the profile's decision rule (the
        worst seed, :func:`combine_seeds`, or the stated percentile,
        :func:`combine_seeds_statistic`, then also the per-speed ``statistics`` with the
        bootstrap interval), summary figures (worst over seeds: max of each figure),
        the decision per state (:func:`decide`) and the wear effect against the first
        state (:func:`wear_effect`).
    """
    missing = [c.label() for c in request.cases() if (c.state, c.speed, c.seed) not in runs]
    if missing:
        raise SweepRequestError(f"collect: no result for {len(missing)} case(s): {', '.join(missing[:5])}")
    tables: dict[str, dict[float, dict[str, Any]]] = {}
    summaries: dict[str, dict[float, dict[str, float | None]]] = {}
    decisions: dict[str, Decision] = {}
    stats: dict[str, dict[float, dict[str, SeedStatistic]]] = {}
    for state in request.states:
        tables[state], summaries[state], decisions[state] = _decide_state(
            request.profile, runs, state, request.speeds, request.seeds)
        if request.profile.decision_statistic == "percentile" or len(request.seeds) > 1:
            stats[state] = _seed_statistics(runs, state, request.speeds, request.seeds,
                                            request.profile.decision_percentile, DEFAULT_BOOTSTRAP)
    decisions = _unsupported(request, decisions)
    resolved = {st: d for st, d in decisions.items() if d.resolved is not False}
    wear = wear_effect(resolved, tables) if len(resolved) > 1 else {}
    return SweepResult(request, dict(runs), tables, summaries, decisions, wear, statistics=stats)


def model_limitations(scenario: Any) -> list[str]:
    """What the dynamics model of ``scenario`` leaves out that moves the decisive forces
    (``backend.physics.solver.validity``); empty when nothing is known, or when ``scenario`` is
    not a scenario (a test's or the dashboard's stand-in evaluator reads its own inputs)."""
    from backend.physics.scenario import Scenario, ScenarioError, scenario_from_dict
    from backend.physics.solver.validity import track_warnings

    if isinstance(scenario, Mapping):
        try:
            scenario = scenario_from_dict(dict(scenario))
        except ScenarioError:
            return []
    if not isinstance(scenario, Scenario):
        return []
    return track_warnings(scenario.track.model, scenario.solver.rail_rates(scenario.track.model),
                          time_step_s=scenario.solver.time_step_s, creep_damping=scenario.solver.creep_damping)


def _unsupported(request: SweepRequest, decisions: Mapping[str, Decision]) -> dict[str, Decision]:
    """Each state's decision, not resolved and without a safe speed when the model cannot support
    one (:func:`model_limitations`): the tables keep their values, the decision names the reason."""
    reasons = model_limitations(request.scenario)
    if not reasons:
        return dict(decisions)
    reason = "the model cannot support a speed decision here: " + "; ".join(reasons)
    return {st: _replace(d, safe_speed=None, resolved=False, unresolved_reason=reason) for st, d in decisions.items()}


def _decide_state(
    profile: AssessmentProfile,
    runs: Mapping[tuple[str, float, int], RunAssessment],
    state: str,
    speeds: Iterable[float],
    seeds: Sequence[int],
) -> tuple[dict[float, dict[str, Any]], dict[float, dict[str, float | None]], Decision]:
    """Tables (the profile's decision statistic over ``seeds``), worst summaries and the decision of one state."""
    q = profile.decision_percentile
    table: dict[float, dict[str, Any]] = {}
    summary: dict[float, dict[str, float | None]] = {}
    for v in sorted(speeds):
        per_seed = [runs[(state, v, s)] for s in seeds]
        table[v] = combine_seeds_statistic(per_seed, profile.decision_statistic, q)
        summary[v] = _worst_summary(per_seed)
    decision = _replace(
        decide(table),
        statistic=profile.decision_statistic,
        percentile=q if profile.decision_statistic == "percentile" else None,
        seeds=len(seeds),
        rule=profile.decision_rule_text(len(seeds)),
    )
    return table, summary, decision


def _seed_statistics(
    runs: Mapping[tuple[str, float, int], RunAssessment],
    state: str,
    speeds: Iterable[float],
    seeds: Sequence[int],
    q: float,
    resamples: int,
) -> dict[float, dict[str, SeedStatistic]]:
    out: dict[float, dict[str, SeedStatistic]] = {}
    for v in sorted(speeds):
        per_seed = [runs[(state, v, s)].criteria for s in seeds]
        keys = [k for k, r in per_seed[0].items() if r.decisive]
        out[v] = {}
        for key in keys:
            values = [float(v) for v in (t[key].value for t in per_seed if key in t) if v is not None]
            if values:
                out[v][key] = seed_statistic(values, q, resamples=resamples)
    return out


def _worst_summary(runs: Sequence[RunAssessment]) -> dict[str, float | None]:
    out: dict[str, float | None] = {}
    for key in SUMMARY_KEYS:
        values = [v for v in (r.summary.get(key) for r in runs) if v is not None]
        if key == "axle_lateral_force_limit":
            out[key] = min(values) if values else None
        else:
            out[key] = max(values) if values else None
    return out


def default_workers(n_cases: int) -> int:
    """Worker processes: the local cores (``backend.physics.available_cpus``), at most one per case."""
    from backend.physics import available_cpus

    return max(1, min(available_cpus(), n_cases))


def _run_cases(
    cases: Sequence[SweepCase],
    evaluator: Evaluator,
    profile: AssessmentProfile,
    workers: int,
    runs: dict[tuple[str, float, int], RunAssessment],
) -> float:
    """Evaluate ``cases`` (serially or on a process pool) into ``runs``; returns the summed case time [s]."""
    case_time = 0.0
    if workers == 1 or len(cases) <= 1:
        for case in cases:
            try:
                result, elapsed = _timed(evaluator, case, profile)
            except Exception as exc:
                raise SweepRequestError(f"sweep case {case.label()} failed: {exc}") from exc
            runs[(case.state, case.speed, case.seed)] = result
            case_time += elapsed
        return case_time
    with ProcessPoolExecutor(max_workers=min(workers, len(cases))) as pool:
        futures = [(case, pool.submit(_timed, evaluator, case, profile)) for case in cases]
        for case, future in futures:
            try:
                result, elapsed = future.result()
            except Exception as exc:
                for _, other in futures:
                    other.cancel()
                raise SweepRequestError(f"sweep case {case.label()} failed: {exc}") from exc
            runs[(case.state, case.speed, case.seed)] = result
            case_time += elapsed
    return case_time


def _next_seeds(after: Iterable[int], n: int) -> tuple[int, ...]:
    start = max(after) + 1
    return tuple(range(start, start + n))


def _seed_range(seeds: Sequence[int]) -> str:
    s = sorted(seeds)
    if s == list(range(s[0], s[0] + len(s))):
        return f"seeds {s[0]}-{s[-1]}" if len(s) > 1 else f"seed {s[0]}"
    return f"seeds {s}"


def _kmh(v: float | None) -> str:
    return "none" if v is None else f"{v * 3.6:g} km/h"


def bisection_speed(safe: float, failing: float, resolution: float) -> float | None:
    """The next speed [m/s] to test between the last safe and the first failing speed, or None when done.

    The boundary is searched on the grid ``safe + k·resolution`` (k ≥ 1 integer, computed in
    km/h so that e.g. 1 km/h steps give whole km/h): the middle grid point, rounded down;
    None once ``failing − safe ≤ resolution`` (the boundary is known to the resolution).
    """
    if resolution <= 0 or not math.isfinite(resolution):
        raise SweepRequestError(f"bisection: the resolution must be finite and > 0 m/s, got {resolution!r}")
    safe_kmh, fail_kmh, res_kmh = safe * 3.6, failing * 3.6, resolution * 3.6
    steps = (fail_kmh - safe_kmh) / res_kmh
    if steps <= 1 + 1e-9:
        return None
    mid_kmh = round(safe_kmh + res_kmh * max(1, math.floor(steps / 2)), 9)
    if mid_kmh >= fail_kmh - 1e-9:
        return None
    return mid_kmh / 3.6


def run_sweep(
    request: SweepRequest,
    evaluator: Evaluator = evaluate_case,
    *,
    max_workers: int | None = None,
    sequential: bool = False,
    max_seeds: int | None = None,
    resolve: float | None = None,
    bootstrap_resamples: int = DEFAULT_BOOTSTRAP,
) -> SweepResult:
    """Run every case of a sweep, in parallel on the local cores, and decide per state.

    Parameters
    ----------
    request : SweepRequest
        From :func:`make_request`. Its profile's decision rule (``decision_statistic``,
        ``decision_percentile``) says which statistic over the seeds must hold at a speed.
    evaluator : callable
        ``evaluator(case, profile) -> RunAssessment``; must be picklable (a module-level
        function) when ``max_workers > 1``. Default :func:`evaluate_case` (the dynamics).
    max_workers : int, optional
        Worker processes; default :func:`default_workers`. 1 runs in this process.
    sequential : bool
        The sequential seed rule. The request's N seeds are set A; set B is the N seeds after
        the largest of A. Both sets and their union are decided; when all three give the same
        safe speed the decision (on the union, 2N seeds) is resolved. Otherwise the union
        becomes set A and the next 2N seeds set B (N doubles), until they agree or a set would
        exceed ``max_seeds``: then the decision is ``resolved = False`` with the safe speeds
        per set as the reason, and no safe speed. Default off: one decision on the request's seeds.
    max_seeds : int, optional
        Cap on the seeds of one set (default 4·N: two doublings).
    resolve : float, optional
        Boundary resolution [m/s]: after the coarse grid, each state with a last safe and a
        first failing speed is bisected (:func:`bisection_speed`) until they are at most
        ``resolve`` apart; every bisection speed runs the decision's seeds. Default None.
    bootstrap_resamples : int
        Bootstrap resamples of the per-speed percentile interval (statistical rule only).

    Returns
    -------
    SweepResult
        With ``wall_time`` [s], the summed ``case_time`` [s], ``workers`` and
        ``parallel_efficiency``.

    Raises
    ------
    SweepRequestError
        If a case fails; the message names the case (state, speed, seed) and the cause.
    """
    cases = request.cases()
    workers = default_workers(len(cases)) if max_workers is None else int(max_workers)
    if workers < 1:
        raise SweepRequestError(f"run_sweep: max_workers must be >= 1, got {max_workers!r}")
    if resolve is not None and (not math.isfinite(resolve) or resolve <= 0):
        raise SweepRequestError(f"run_sweep: the boundary resolution must be > 0, got {resolve!r} m/s")
    n = len(request.seeds)
    cap = 4 * n if max_seeds is None else int(max_seeds)
    if sequential and cap < n:
        raise SweepRequestError(f"run_sweep: max_seeds ({cap}) is below the number of seeds ({n})")
    runs: dict[tuple[str, float, int], RunAssessment] = {}
    start = time.perf_counter()
    profile = request.profile
    if not sequential and resolve is None:
        case_time = _run_cases(cases, evaluator, profile, workers, runs)
        result = collect(request, runs)
    else:
        case_time, result = _run_staged(request, evaluator, workers, runs, sequential, cap, resolve,
                                        bootstrap_resamples)
    result.wall_time = time.perf_counter() - start
    result.case_time = case_time
    result.workers = workers
    return result


def _run_staged(
    request: SweepRequest,
    evaluator: Evaluator,
    workers: int,
    runs: dict[tuple[str, float, int], RunAssessment],
    sequential: bool,
    cap: int,
    resolve: float | None,
    resamples: int,
) -> tuple[float, SweepResult]:
    """The sequential seed rule and the boundary bisection (see :func:`run_sweep`), run here."""
    case_time = 0.0

    def run(needed: Iterable[tuple[str, float, int]]) -> None:
        nonlocal case_time
        todo = _missing(request, runs, needed)
        case_time += _run_cases(todo, evaluator, request.profile, workers, runs)

    result = _staged(request, runs, sequential, cap, resolve, resamples, run)
    return case_time, result


def _missing(request: SweepRequest, runs: Mapping[tuple[str, float, int], RunAssessment],
             needed: Iterable[tuple[str, float, int]]) -> list[SweepCase]:
    return [request.case(st, v, sd) for st, v, sd in dict.fromkeys(needed) if (st, v, sd) not in runs]


class _Pending(Exception):
    def __init__(self, cases: list[SweepCase]) -> None:
        super().__init__(f"{len(cases)} cases to run")
        self.cases = cases


def staged_cap(request: SweepRequest, max_seeds: int | None) -> int:
    """The sequential rule's seed cap per set: ``max_seeds`` (>= the request's seeds), default 4 N."""
    n = len(request.seeds)
    cap = 4 * n if max_seeds is None else int(max_seeds)
    if cap < n:
        raise SweepRequestError(f"max_seeds ({cap}) is below the number of seeds ({n})")
    return cap


def plan_staged(
    request: SweepRequest,
    runs: Mapping[tuple[str, float, int], RunAssessment],
    *,
    sequential: bool,
    max_seeds: int | None = None,
    resolve: float | None = None,
    bootstrap_resamples: int = DEFAULT_BOOTSTRAP,
) -> list[SweepCase] | SweepResult:
    """The staged rules of :func:`run_sweep` (sequential seeds, bisection) for a runner elsewhere:
    the cases the next stage needs, given the ``runs`` done so far, or the result once none is missing.

    The rules are deterministic in the runs, so a service calls this after every stage (its cases on
    its workers) until it returns a :class:`SweepResult`, which equals ``run_sweep``'s on the same runs.
    """
    if resolve is not None and (not math.isfinite(resolve) or resolve <= 0):
        raise SweepRequestError(f"plan_staged: the boundary resolution must be > 0, got {resolve!r} m/s")
    cap = staged_cap(request, max_seeds)
    done = dict(runs)

    def run(needed: Iterable[tuple[str, float, int]]) -> None:
        todo = _missing(request, done, needed)
        if todo:
            raise _Pending(todo)

    try:
        return _staged(request, done, sequential, cap, resolve, bootstrap_resamples, run)
    except _Pending as pending:
        return pending.cases


def staged_worst_case(speeds_kmh: Sequence[float], seeds: Sequence[int], *, sequential: bool,
                      max_seeds: int | None, resolve_kmh: float | None) -> tuple[list[float], list[int]]:
    """Speeds [km/h] and seeds whose cross product bounds the cases of a staged sweep (for its cost
    check before it is accepted): the sequential rule runs fewer than 2 × the cap seeds per state, and the
    bisection at most ceil(log2(widest grid gap / resolution)) more speeds per state, each at most the
    fastest speed's cost."""
    n = len(seeds)
    out_seeds = list(seeds)
    if sequential:
        cap = 4 * n if max_seeds is None else int(max_seeds)
        total = n
        while total <= cap:
            total *= 2
        out_seeds = list(range(max(total, n)))
    out_speeds = sorted(float(v) for v in speeds_kmh)
    if resolve_kmh is not None and len(out_speeds) > 1:
        gap = max(b - a for a, b in zip(out_speeds, out_speeds[1:], strict=False))
        extra = max(0, math.ceil(math.log2(max(gap / resolve_kmh, 1.0))))
        out_speeds += [out_speeds[-1]] * extra
    return out_speeds, out_seeds


def _staged(
    request: SweepRequest,
    runs: dict[tuple[str, float, int], RunAssessment],
    sequential: bool,
    cap: int,
    resolve: float | None,
    resamples: int,
    run: Callable[[Iterable[tuple[str, float, int]]], None],
) -> SweepResult:
    profile = request.profile
    if model_limitations(request.scenario):
        # no decision to refine: more seeds and bisection speeds would be spent on one not resolved
        sequential, resolve = False, None
    set_a = {st: tuple(request.seeds) for st in request.states}
    set_b = {st: _next_seeds(request.seeds, len(request.seeds)) if sequential else () for st in request.states}
    final: dict[str, Decision] = {}
    seeds_of: dict[str, tuple[int, ...]] = {}
    pending = list(request.states)
    while pending:
        run((st, v, sd) for st in pending for v in request.speeds for sd in set_a[st] + set_b[st])
        still = []
        for st in pending:
            union = set_a[st] + set_b[st]
            dec = _decide_state(profile, runs, st, request.speeds, union)[2]
            if not sequential:
                final[st], seeds_of[st] = dec, union
                continue
            dec_a = _decide_state(profile, runs, st, request.speeds, set_a[st])[2]
            dec_b = _decide_state(profile, runs, st, request.speeds, set_b[st])[2]
            sets = ({"seeds": set_a[st], "safe_speed": dec_a.safe_speed},
                    {"seeds": set_b[st], "safe_speed": dec_b.safe_speed})
            if dec_a.safe_speed == dec_b.safe_speed == dec.safe_speed:
                final[st], seeds_of[st] = _replace(dec, resolved=True, seed_sets=sets), union
            elif len(union) > cap:
                reason = (f"the sequential seed rule did not settle: {_seed_range(set_a[st])} give "
                          f"{_kmh(dec_a.safe_speed)}, {_seed_range(set_b[st])} give {_kmh(dec_b.safe_speed)}, "
                          f"together {_kmh(dec.safe_speed)}; a further doubling would exceed {cap} seeds per set "
                          f"(max_seeds)")
                final[st] = _replace(dec, safe_speed=None, resolved=False, unresolved_reason=reason, seed_sets=sets)
                seeds_of[st] = union
            else:
                set_a[st], set_b[st] = union, _next_seeds(union, len(union))
                still.append(st)
        pending = still
    speeds_of = {st: list(request.speeds) for st in request.states}
    if resolve is not None:
        bounds = {st: (d.safe_speed, d.first_failing_speed) for st, d in final.items() if d.resolved is not False}
        while True:
            probes = {}
            for st, (safe, fail) in bounds.items():
                if safe is not None and fail is not None:
                    mid = bisection_speed(safe, fail, resolve)
                    if mid is not None:
                        probes[st] = mid
            if not probes:
                break
            run((st, v, sd) for st, v in probes.items() for sd in seeds_of[st])
            for st, v in probes.items():
                speeds_of[st].append(v)
                table, _, _ = _decide_state(profile, runs, st, [v], seeds_of[st])
                holds = all(r.passed for r in table[v].values() if r.decisive)
                safe, fail = bounds[st]
                bounds[st] = (v, fail) if holds else (safe, v)
        for st in bounds:
            dec = _decide_state(profile, runs, st, speeds_of[st], seeds_of[st])[2]
            final[st] = _replace(dec, resolved=final[st].resolved, seed_sets=final[st].seed_sets, resolution=resolve)
    tables: dict[str, dict[float, dict[str, Any]]] = {}
    summaries: dict[str, dict[float, dict[str, float | None]]] = {}
    stats: dict[str, dict[float, dict[str, SeedStatistic]]] = {}
    for st in request.states:
        tables[st], summaries[st], _ = _decide_state(profile, runs, st, speeds_of[st], seeds_of[st])
        if profile.decision_statistic == "percentile" or len(seeds_of[st]) > 1:
            stats[st] = _seed_statistics(runs, st, speeds_of[st], seeds_of[st], profile.decision_percentile,
                                         resamples)
    final = _unsupported(request, final)
    resolved = {st: d for st, d in final.items() if d.resolved is not False}
    wear = wear_effect(resolved, tables) if len(resolved) > 1 else {}
    return SweepResult(request, dict(runs), tables, summaries, final, wear, statistics=stats,
                       seeds_of={st: tuple(seeds_of[st]) for st in request.states})


__all__ = [
    "PREDICTED_STATE",
    "WEAR_STATES",
    "predicted_wear_state",
    "register_wear_state",
    "WearState",
    "bisection_speed",
    "wear_state",
    "SweepCase",
    "SweepRequest",
    "SweepResult",
    "collect",
    "default_workers",
    "evaluate_case",
    "make_request",
    "plan_staged",
    "profile_names",
    "staged_worst_case",
    "run_sweep",
    "service_sweep_options",
    "FrictionMix",
    "sweep_friction_mix",
    "with_friction_state",
]
