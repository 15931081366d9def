"""One wear forecast: its setup and its mileage loop, for the CLI and the service alike.

``forecast_setup(scenario, wear, ...)`` resolves everything a forecast needs from a scenario and
its ``[wear]`` table (:mod:`backend.physics.wear.linemix`):

* the line's load collective (the operating mix: load cases, routes, traffic), optionally split
  over friction states by mileage share;
* the start profiles: the scenario's wheel (a standard name or a file, or a measured wheel given
  by the caller) on every wheel of the car, the scenario's rails on every rail site;
* the start diameter (a standard profile is a new wheel of the vehicle's diameter; a file gives
  it in its header; a measured wheel brings its own; None: unknown, so the diameter and the LIM
  air gap are neither tracked nor forecast);
* the wear law by registry name and its scale;
* the mileage loop's options (:class:`~backend.physics.wear.mileage.LoopOptions`: step,
  horizon, report mileages, limits, integrator).

The returned :class:`ForecastSetup` starts (:meth:`ForecastSetup.loop`) or resumes
(:meth:`ForecastSetup.resume`) the step API (:class:`~backend.physics.wear.mileage.MileageLoop`)
and gives the load-case function that evaluates a step (all load cases, or some of them for a
service that fans them out).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any

from backend.physics.friction import FRICTION_STATES
from backend.physics.profiles import Profile
from backend.physics.profiles.standard import standard_profile_key
from backend.physics.scenario import Scenario

from .laws import DEFAULT_WEAR_LAW, get_wear_law
from .linemix import mix_from_config
from .loadcase import DEFAULT_DISTRIBUTION, DISTRIBUTIONS, LoadCaseWear
from .mileage import (
    DEFAULT_REPORT_KM,
    LoadCase,
    LoopOptions,
    MileageLoop,
    OperatingMix,
    OperatingMixError,
    Route,
    WearState,
    WheelLimits,
)

#: Axles of the car a forecast follows (one car of 4 axles: the wheels are keyed (1..4, side)).
N_AXLES = 4
#: Keys of the ``[wear]`` table a forecast request may override (traffic over the rails).
TRAFFIC_KEYS = ("trains_per_day", "axles_per_train", "vehicle_km_per_day")

LoadCaseFunction = Callable[[WearState], Mapping[str, LoadCaseWear]]


@dataclass(frozen=True)
class ForecastSetup:
    """Everything a forecast runs on (see the module docstring); SI inside.

    Attributes
    ----------
    scenario : Scenario
        The dynamics scenario (vehicle, track assembly, friction, irregularity, solver).
    mix : OperatingMix
        The load collective.
    initial : WearState
        Profiles at 0 km.
    law : str
        Wear-law name (``backend.physics.wear.laws.WEAR_LAWS``).
    scale : float
        Wear-rate factor (calibration) [-].
    options : LoopOptions
        The mileage loop's step control, horizon and limits.
    start_diameter : float or None
        Taperline diameter of the start wheels [m] (None: unknown).
    distribution, patch, irregularity : str, str, str or None
        Patch distribution, lateral spread and irregularity override of the simulated load cases.
    synthetic : bool
        Synthetic load cases instead of the dynamics (quick looks, tests).
    """

    scenario: Scenario
    mix: OperatingMix
    initial: WearState
    law: str
    scale: float
    options: LoopOptions
    start_diameter: float | None
    distribution: str = DEFAULT_DISTRIBUTION
    patch: str = "kik_piotrowski"
    irregularity: str | None = None
    synthetic: bool = False

    def loop(self) -> MileageLoop:
        """A mileage loop at 0 km."""
        return MileageLoop(self.initial, self.mix, self.options)

    def resume(self, data: bytes) -> MileageLoop:
        """The mileage loop of a stored state (``MileageLoop.dump``) of this forecast."""
        return MileageLoop.load(data, self.mix)

    def load_case_function(self, *, cases: Sequence[str] | None = None, workers: int = 1,
                           on_run: Callable[[LoadCase, Any], None] | None = None) -> LoadCaseFunction:
        """``load_case_wear(state) -> {load case: LoadCaseWear}`` of the forecast's load cases, or
        of ``cases`` only (a service evaluating the cases of a step as separate tasks);
        ``workers`` processes for the cases of one evaluation; ``on_run(case, result)`` after each
        simulation. Call its ``close()`` (when it has one) to end the worker processes."""
        from .simulation import simulation_load_case_function
        from .synthetic import synthetic_load_case_function

        mix = self.mix if cases is None else sub_mix(self.mix, cases)
        if self.synthetic:
            return synthetic_load_case_function(mix, law=self.law, scale=self.scale,
                                                axles=tuple(range(1, N_AXLES + 1)))
        return simulation_load_case_function(self.scenario, mix, law=self.law, distribution=self.distribution,
                                             patch=self.patch, scale=self.scale, irregularity=self.irregularity,
                                             on_run=on_run, workers=workers)


def forecast_setup(
    scenario: Scenario,
    wear: Mapping[str, Any] | None = None,
    *,
    law: str | None = None,
    scale: float | None = None,
    traffic: Mapping[str, Any] | None = None,
    both_directions: bool | None = None,
    friction_shares: Mapping[str, float] | None = None,
    wheel: Profile | None = None,
    wheel_diameter: float | None = None,
    limits: WheelLimits | None = None,
    to_km: float = 90000.0,
    report_km: Sequence[float] | None = None,
    step_km: float = 10000.0,
    depth_step_mm: float | None = 0.1,
    integrator: str = "euler",
    reuse_tolerance_mm: float | None = None,
    distribution: str | None = None,
    patch: str = "kik_piotrowski",
    irregularity: str | None = None,
    synthetic: bool = False,
) -> ForecastSetup:
    """The setup of one forecast.

    Parameters
    ----------
    scenario : Scenario
        Dynamics scenario; its ``profiles.wheel``/``rail_left``/``rail_right`` (standard names
        or files, relative to its ``base_dir``) are the start profiles.
    wear : mapping, optional
        The scenario's ``[wear]`` table (law, scale, traffic, load cases, routes,
        ``friction_shares``).
    law : str, optional
        Wear-law name; default: the table's ``law``, else ``DEFAULT_WEAR_LAW``.
    scale : float, optional
        Wear-rate factor; default: the table's ``scale``, else 1.
    traffic : mapping, optional
        ``trains_per_day``, ``axles_per_train``, ``vehicle_km_per_day`` overriding the table's
        (None values are ignored).
    both_directions : bool, optional
        Run every load case both ways (default: the table's ``both_directions``).
    friction_shares : mapping, optional
        ``{friction state: share of the mileage}`` (``backend.physics.friction.FRICTION_STATES``;
        shares normalised to 1): each load case without its own state is run in each state and
        counted by its share. Default: the table's ``friction_shares``, else the scenario's
        friction everywhere.
    wheel : Profile, optional
        Start wheel profile (a measured wheel) instead of the scenario's.
    wheel_diameter : float, optional
        Taperline diameter of ``wheel`` [m] (None with ``wheel``: unknown).
    limits : WheelLimits, optional
        Reprofiling limits (default EN 15313, :class:`WheelLimits`). Without a start diameter
        the diameter and LIM air gap limits are left out.
    to_km, report_km, step_km : float, sequence of float, float
        Horizon, report mileages (default 30 000 / 60 000 / 90 000 within the horizon) and
        largest mileage step [km].
    depth_step_mm : float or None
        Largest wear depth per step [mm]; None or 0: fixed steps of ``step_km``.
    integrator : {'euler', 'heun'}
        Mileage integrator (:class:`LoopOptions`).
    reuse_tolerance_mm : float or None
        Evaluate again only the load cases whose contact bands moved by more than this [mm] since
        their last evaluation (``LoopOptions.reuse_tolerance``); None: every load case every time.
    distribution : str, optional
        Where over each patch a contact wears (``loadcase.DISTRIBUTIONS``); default: the table's
        ``distribution``, else ``slip_field``.
    patch, irregularity, synthetic
        How the load cases are evaluated (:meth:`ForecastSetup.load_case_function`).

    Raises
    ------
    ScenarioError, OperatingMixError, UnknownWearLaw, ValueError
        A profile, line, load case, law or option that is not accepted (the message says which).
    """
    from backend.physics.solver.simulation import scenario_line, scenario_profile
    from backend.physics.vehicle import scenario_vehicle

    if reuse_tolerance_mm is not None and not reuse_tolerance_mm >= 0:
        raise ValueError(f"reuse_tolerance_mm must be >= 0 mm (or none: every load case every step), "
                         f"got {reuse_tolerance_mm} mm")
    table = dict(wear or {})
    for key in TRAFFIC_KEYS:
        if traffic is not None and traffic.get(key) is not None:
            table[key] = traffic[key]
    law = law or str(table.get("law", DEFAULT_WEAR_LAW))
    get_wear_law(law)
    distribution = distribution or str(table.get("distribution", DEFAULT_DISTRIBUTION))
    if distribution not in DISTRIBUTIONS:
        raise ValueError(f"wear.distribution: {distribution!r} not accepted; use one of {', '.join(DISTRIBUTIONS)}")
    scale = float(table.get("scale", 1.0)) if scale is None else float(scale)
    mix = mix_from_config(table, scenario_line(scenario), both_directions=both_directions)
    shares = friction_shares if friction_shares is not None else table.get("friction_shares")
    if shares:
        mix = split_by_friction(mix, shares)
    vehicle = scenario_vehicle(scenario)
    nominal_radius = float(vehicle.wheel_radius)
    if wheel is None:
        ref = scenario.profiles.wheel
        wheel = scenario_profile(ref, scenario, "profiles.wheel", "wheel")
        wheel_diameter = start_diameter(ref, wheel, 2.0 * nominal_radius)
    rails = (scenario_profile(scenario.profiles.rail_left, scenario, "profiles.rail_left", "rail"),
             scenario_profile(scenario.profiles.rail_right, scenario, "profiles.rail_right", "rail"))
    initial = WearState({(a, s): wheel for a in range(1, N_AXLES + 1) for s in ("left", "right")},
                        {(c.site, s): r for c in mix.load_cases for s, r in zip(("left", "right"), rails, strict=True)})
    limits = limits or WheelLimits()
    if wheel_diameter is None:  # its diameter and LIM air gap are neither tracked nor forecast
        limits = replace(limits, diameter_min=None, diameter_max=None, lim_air_gap_min=None, lim_air_gap_max=None)
    options = LoopOptions(
        to_km=float(to_km), report_km=tuple(DEFAULT_REPORT_KM if report_km is None else report_km),
        step_km=float(step_km), depth_step=None if not depth_step_mm or depth_step_mm <= 0 else depth_step_mm * 1e-3,
        nominal_radius=nominal_radius,
        nominal_gap=None if wheel_diameter is None else float(vehicle.lim.nominal_gap),
        start_radius=None if wheel_diameter is None else 0.5 * float(wheel_diameter),
        limits=limits, integrator=integrator,
        reuse_tolerance=None if reuse_tolerance_mm is None else float(reuse_tolerance_mm) * 1e-3)
    return ForecastSetup(scenario=scenario, mix=mix, initial=initial, law=law, scale=scale, options=options,
                         start_diameter=wheel_diameter, distribution=distribution, patch=patch,
                         irregularity=irregularity, synthetic=synthetic)


def start_diameter(ref: str, profile: Profile, new_diameter: float) -> float | None:
    """Diameter [m] of a start wheel given by a scenario's profile reference: a standard profile is
    a new wheel (``new_diameter``); a file gives it in its header (MiniProf ``DiameterTaperline``,
    ``metadata['diameter']``); None when it does not."""
    if standard_profile_key(ref) is not None:
        return float(new_diameter)
    d = (getattr(profile, "metadata", None) or {}).get("diameter")
    return float(d) if d else None


def split_by_friction(mix: OperatingMix, shares: Mapping[str, float]) -> OperatingMix:
    """The mix with each load case that has no friction state of its own run in every state of
    ``shares`` (named ``<case>@<state>``, same rail site and length), its passes per trip
    multiplied by the state's share of the mileage (shares normalised to sum to 1)."""
    unknown = sorted(set(shares) - set(FRICTION_STATES))
    if unknown:
        raise OperatingMixError(f"friction_shares: unknown friction state(s) {unknown}; "
                                f"accepted: {', '.join(FRICTION_STATES)}")
    if any(not float(v) >= 0 for v in shares.values()) or sum(float(v) for v in shares.values()) <= 0:
        raise OperatingMixError(f"friction_shares: shares must be >= 0 and not all 0, got {dict(shares)}")
    total = sum(float(v) for v in shares.values())
    weights = {state: float(v) / total for state, v in shares.items() if float(v) > 0}
    cases: list[LoadCase] = []
    split: dict[str, list[tuple[str, float]]] = {}
    for c in mix.load_cases:
        if c.friction_state is not None:
            cases.append(c)
            continue
        split[c.name] = []
        for state, w in weights.items():
            cases.append(replace(c, name=f"{c.name}@{state}", friction_state=state))
            split[c.name].append((f"{c.name}@{state}", w))
    routes = []
    for r in mix.routes:
        passes: dict[str, float] = {}
        for name, n in r.passes.items():
            for new, w in split.get(name, [(name, 1.0)]):
                passes[new] = passes.get(new, 0.0) + n * w
        # the trip's length stays that of the unsplit cases
        routes.append(Route(r.name, r.share, passes, mix.route_length_km(r)))
    return OperatingMix(cases, routes, mix.trains_per_day, mix.axles_per_train, mix.vehicle_km_per_day, mix.runs_per_trip)


def sub_mix(mix: OperatingMix, names: Sequence[str]) -> OperatingMix:
    """The load cases ``names`` of ``mix`` alone, each run once per trip (a load-case function
    for part of a step: its rates per metre do not depend on the routes)."""
    cases = mix.cases
    missing = [n for n in names if n not in cases]
    if missing:
        raise OperatingMixError(f"unknown load case(s) {missing}; known: {list(cases)}")
    chosen = [cases[n] for n in names]
    return OperatingMix(chosen, [Route("one", 1.0, {c.name: 1.0 for c in chosen})], mix.trains_per_day,
                        mix.axles_per_train, mix.vehicle_km_per_day, mix.runs_per_trip)


__all__ = ["N_AXLES", "TRAFFIC_KEYS", "ForecastSetup", "forecast_setup", "split_by_friction", "start_diameter",
           "sub_mix"]
