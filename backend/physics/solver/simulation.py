"""``simulate(scenario) -> SimulationResult``: the one entry point of the dynamics core.

Converts a validated :class:`backend.physics.scenario.Scenario` to SI once, assembles the
train (:mod:`backend.physics.vehicle.consist`), the contact (profile tables through the
contact module, or the conical reduced model), the line samples (track module) and the
irregularity, chooses / checks the time step against the stability bound and runs the
compiled loop (:func:`.engine.run`).
"""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import replace
from functools import lru_cache
from typing import Any

import numpy as np

from backend.physics.names import TRACK_MODEL_NAMES
from backend.physics.scenario import MAX_SIMULATED_TIME_S, MIN_TIME_STEP_S, Scenario, ScenarioError
from backend.physics.track.flexible.coupling import flexible_arrays
from backend.physics.track.flexible.parameters import FASTENERS, RAIL_SECTIONS, track_parameters
from backend.physics.vehicle import parameter_set, with_overrides
from backend.physics.vehicle.consist import build_train
from backend.physics.vehicle.parameters import RailParameters, VehicleParameterError

from . import layout as L
from .conical import ConicalContact
from .engine import (
    CHUNK_STEPS,
    ContactSetup,
    SimulationResult,
    TimeStepError,
    run,
    static_state,
    time_step_bound,
)
from .line_samples import LineSamples, from_track
from .profile_contact import TrackAssembly, profile_contact, with_contact_options
from .validity import FLEXIBLE_IMPLICIT_MAX_STEP, track_warnings

#: Version of the dynamics' results: a change that moves them (not a speed-up) raises it, and
#: a stored speed decision made by another version is recomputed by the nightly check
#: (``decisions.service.inputs_digest`` includes it).
DYNAMICS_MODEL_VERSION = 7
DYNAMICS_MODEL_HISTORY = {
    1: "a run starting mid-line began on full track irregularity (its fade-in sat at the line's start)",
    2: "the irregularity fades in over the 10 m ahead of each run's own start",
    3: "a generated gauge component is held within the sections' gauge tolerance (track.tolerance)",
    4: "contact points of one wheel whose Hertz ellipses overlap share their force (multi-point tables)",
    5: "a spectrum irregularity's realisation depends on the line and the seed only, not on the train's length; "
       "it fades out over 10 m beyond the line's end and its gauge is held within tolerance on the line only "
       "(no wheel meets it outside); 'auto' creep damping stays explicit where the implicit bound is no longer "
       "(the flexible track)",
    6: "the flexible track takes the rails' velocities in the creepages unless the scenario leaves them out, "
       "with their creep damping treated implicitly together with the rails' modes (kernel.flexible_creep_filter) "
       "at the flexible track's own step (stored scenarios: migration 0013 turns their written-out false into unset)",
    7: "the flexible track's implicit step takes the contacts' normal stiffness and the rails' modal damping "
       "implicitly too, stable up to the rails' own modes' bound, and steps at 1.4e-4 s (was 7.1e-5 s); the "
       "stability bounds use Zhai's one-step map as the time loop takes it (the position's 1.5 Δt² a term "
       "was 1.0 Δt² a in the loop, so every damped bound moved)",
}
_CONTACT_CACHE: OrderedDict[str, tuple[ContactSetup, np.ndarray]] = OrderedDict()
_PROFILE_CACHE: dict[str, Any] = {}
_LINE_CACHE: OrderedDict[tuple, tuple[LineSamples, Any]] = OrderedDict()
#: line samples kept (one per load case start and direction: the 16 cases of the main line
#: both ways; ~6 MB each for a 4.5 km line)
LINE_CACHE_SIZE = 24
#: and at most this many bytes of them (a long line's samples are ~1.3 MB per km)
LINE_CACHE_BYTES = 256 * 2**20
DEFAULT_MAX_STEP = 2.0e-4
#: the default step's cap with the implicit creep damping (used below ≈ 17 km/h, where the
#: excitation is slow): 5 and 10 km/h on the yard line give the criteria within 2 % of the explicit
#: run at its own step (docs/dynamics.md)
IMPLICIT_MAX_STEP = 3.0e-4
#: the implicit creep treatment costs ≈ 30 % more per step: with ``creep_damping = "auto"`` it is
#: used only when it lengthens the step by more than this factor
IMPLICIT_MIN_GAIN = 1.4
RAMP_LENGTH = 10.0  # [m] fade-in of the irregularity ahead of the start
#: A spectrum irregularity is synthesised over the line plus this margin at each end [m], whatever
#: the train: the FFT's random phases belong to the sample's length, so a margin that followed the
#: train would give a 1-car and a 6-car run with the same seed two different tracks. 150 m holds
#: six cars of up to 22 m pitch with the 15 m run-in; a longer train takes the next multiple.
IRREGULARITY_MARGIN_M = 150.0
#: Smallest step the engine chooses itself (a scenario may not ask below MIN_TIME_STEP_S): the
#: flexible rails' velocities in the creepages bound the explicit step at ≈ 1e-6 s at 10 km/h
#: (the creep damping f/v on the rail head's ≈ 5 kg effective mass, engine._rail_creep_bound)
MIN_AUTO_TIME_STEP_S = 1e-7


class ProfileContactError(ScenarioError):
    """The wheel/rail profiles give no contact geometry the dynamics can run on (no contact at the
    centred position, flange contact of the centred wheelset, holes in the contact table)."""


def scenario_profile(ref, scenario: Scenario, field: str, kind: str):
    """A profile from a standard name, a file, or a Profile object."""
    if not isinstance(ref, str):
        return ref
    key = f"{kind}:{ref}:{scenario.base_dir}"
    if key in _PROFILE_CACHE:
        return _PROFILE_CACHE[key]
    from backend.physics.profiles import read_profile, standard_profile

    try:
        prof = standard_profile(ref)
    except Exception:
        path = scenario.resolve(ref)
        try:
            prof = read_profile(path, kind=kind)
        except FileNotFoundError:
            raise ScenarioError(f"{field}: {ref!r} is neither a standard profile (S1002, LMA, 60E1, 60E2, 60N) "
                                "nor a readable file") from None
        except Exception as exc:
            raise ScenarioError(f"{field}: cannot read profile {ref!r}: {exc}") from None
    if getattr(prof, "kind", kind) != kind:
        raise ScenarioError(f"{field}: {ref!r} is a {prof.kind} profile, expected a {kind} profile")
    _PROFILE_CACHE[key] = prof
    return prof


def _digest(*objs) -> str:
    h = hashlib.sha1()
    for o in objs:
        if hasattr(o, "lateral"):
            h.update(np.ascontiguousarray(o.lateral, float).tobytes())
            h.update(np.ascontiguousarray(o.height, float).tobytes())
        else:
            h.update(repr(o).encode())
    return h.hexdigest()


def _contact(scenario: Scenario, n_wheelsets: int, wheel_profiles, rail_profiles, params):
    """The contact setup and the table index per wheelset and side."""
    sol = scenario.solver
    if sol.contact == "conical":
        cc = ConicalContact(conicity=sol.conicity, contact_angle=float(np.arctan(sol.conicity)), creep=sol.creep,
                            quasi_static_spin=sol.spin == "quasi_static",
                            rail_velocity_in_creepage=bool(sol.rail_velocity_in_creepage))
        return ContactSetup(cc.parameter_vector(params.wheel_radius)), np.zeros((n_wheelsets, 2))
    pr = scenario.profiles
    # wheel profile per wheelset/side
    if wheel_profiles is None:
        default = scenario_profile(pr.wheel, scenario, "profiles.wheel", "wheel")
        pairs = [[default, default] for _ in range(n_wheelsets)]
        for i, ov in enumerate(pr.wheels):
            if ov.car > scenario.cars:
                continue
            prof = scenario_profile(ov.profile, scenario, f"profiles.wheels[{i}].profile", "wheel")
            w = 4 * (ov.car - 1) + (ov.axle - 1)
            if ov.side in ("left", "both"):
                pairs[w][0] = prof
            if ov.side in ("right", "both"):
                pairs[w][1] = prof
    elif hasattr(wheel_profiles, "lateral"):
        pairs = [[wheel_profiles, wheel_profiles] for _ in range(n_wheelsets)]
    else:
        pairs = [list(p) if isinstance(p, (list, tuple)) else [p, p] for p in wheel_profiles]
        if len(pairs) != n_wheelsets:
            raise ScenarioError(f"wheel_profiles: expected {n_wheelsets} wheelsets, got {len(pairs)}")
    if rail_profiles is None:
        rl = scenario_profile(pr.rail_left, scenario, "profiles.rail_left", "rail")
        rr = scenario_profile(pr.rail_right, scenario, "profiles.rail_right", "rail")
    else:
        rl, rr = rail_profiles
    # each rail of a widened section stands half the widening further out: the tables reach that
    # much further to the field side
    widening = max((sec.gauge_widening for sec in scenario_line(scenario).sections), default=0.0)
    assembly = TrackAssembly(gauge=pr.gauge_mm / 1e3, measuring_depth=pr.measuring_depth_mm / 1e3,
                             inclination=pr.inclination, flange_back=pr.flange_back_mm / 1e3,
                             wheel_radius=params.wheel_radius, step=sol.table_step_mm / 1e3,
                             y_max=TrackAssembly.y_max + 0.5 * widening, points=sol.contact_points,
                             overlaps=sol.overlapping_points)
    # share tables between identical profile pairs; cache across calls (speed sweeps)
    uniq: dict[str, tuple] = {}
    for wl, wr in pairs:
        uniq.setdefault(_digest(wl, wr), (wl, wr))
    spin_qs = sol.spin == "quasi_static"
    # the key holds what the tables depend on; the run-time options go on a copy of the cached setup
    key = _digest(rl, rr, replace(assembly, overlaps=""), *[k for k in uniq], tuple(_digest(a, b) for a, b in pairs))
    try:
        if key in _CONTACT_CACHE:
            _CONTACT_CACHE.move_to_end(key)
            setup, index = _CONTACT_CACHE[key]
            return with_contact_options(setup, creep=sol.creep, quasi_static_spin=spin_qs,
                                        rail_velocity_in_creepage=bool(sol.rail_velocity_in_creepage),
                                        overlaps=sol.overlapping_points), index
        canon = [uniq[_digest(a, b)] for a, b in pairs]
        setup, index = profile_contact(canon, rl, rr, assembly, creep=sol.creep, quasi_static_spin=spin_qs,
                                       rail_velocity_in_creepage=bool(sol.rail_velocity_in_creepage))
    except ValueError as exc:
        raise ProfileContactError(f"profiles: {exc}") from None
    _CONTACT_CACHE[key] = (setup, index)
    while len(_CONTACT_CACHE) > 8:
        _CONTACT_CACHE.popitem(last=False)
    return setup, index


def contact_jumps_of(scenario: Scenario, *, cars: int = 1, wheel_profiles=None, rail_profiles=None) -> list[dict]:
    """Contact points jumping across a wheel in the tables ``simulate`` would build for these
    profiles (:func:`backend.physics.solver.profile_contact.contact_jumps`; [] for conical
    contact). The same contact tables, without running the dynamics."""
    try:
        params = with_overrides(parameter_set(scenario.vehicle.parameter_set), scenario.vehicle.overrides)
    except VehicleParameterError as exc:
        raise ScenarioError(str(exc)) from None
    n_wheelsets = build_train(params, int(cars)).ws.shape[0]
    setup, _ = _contact(scenario, n_wheelsets, wheel_profiles, rail_profiles, params)
    return list(getattr(setup, "jumps", ()))


@lru_cache(maxsize=8)
def _shipped_line(name: str):
    """A shipped line by name (package data: read once; a ``Line`` is frozen)."""
    from backend.physics.track import line_by_name

    return line_by_name(name)


def scenario_line(scenario: Scenario):
    """The scenario's line (a shipped one by name, or its file), as a ``track.Line``."""
    from backend.physics.track import LineFormatError, read_line

    ls = scenario.line
    try:
        if ls.name is not None:
            return _shipped_line(ls.name)
        assert ls.file is not None  # LineSpec: exactly one of name and file
        return read_line(scenario.resolve(ls.file))
    except (LineFormatError, KeyError, ValueError, FileNotFoundError, OSError) as exc:
        field = "line.name" if ls.name is not None else "line.file"
        raise ScenarioError(f"{field}: {exc}") from None


def _line(scenario: Scenario, train_length: float, mirror: bool, irregularity_kind: str, spectrum: str | None,
          seed: int, start: float | None = None, line=None) -> tuple[LineSamples, Any]:
    from backend.physics.track import synthesize_rails

    if line is None:
        line = scenario_line(scenario)
    before = train_length + 15.0
    after = train_length + 15.0
    line_start = line.sections[0].start_chainage
    end = line.sections[-1].end_chainage
    irr = None
    ir = scenario.irregularity
    from backend.physics.track.tolerance import (
        GaugeTolerance,
        default_gauge_tolerance,
        gauge_findings,
        hold_gauge,
        section_tolerance_bands,
    )

    if scenario.line.gauge_tolerance_mm is not None:
        lo_mm, hi_mm = scenario.line.gauge_tolerance_mm
        tolerance = GaugeTolerance(lo_mm * 1e-3, hi_mm * 1e-3, "the scenario's line.gauge_tolerance_mm")
    else:
        tolerance = default_gauge_tolerance(spectrum if irregularity_kind == "spectrum" else None)
    track: dict[str, Any] = {}
    if irregularity_kind == "spectrum":
        from backend.physics.track.spectra import use_band

        assert spectrum is not None  # IrregularitySpec and simulate() check it for this kind
        lo, hi = use_band(spectrum, ir.band)
        band = (ir.min_wavelength_m or lo, ir.max_wavelength_m or hi)
        margin = irregularity_margin(before)
        irr = synthesize_rails(spectrum, length=end - line_start + 2.0 * margin, spacing=0.25, seed=seed,
                               start_chainage=line_start - margin, band_m=band)
        if ir.scale != 1.0:
            irr = replace(irr, table=irr.table * ir.scale)
        # the generated gauge stays within the sections' maintenance tolerance (track.tolerance) on
        # the line: before it every run's fade-in, beyond it the fade-out, keep the irregularity zero,
        # so a peak there must not scale the track the wheels run on
        g_lo, g_hi = section_tolerance_bands(line, irr.chainage, tolerance)
        unused = (irr.chainage < line_start) | (irr.chainage > end + RAMP_LENGTH)
        irr, k = hold_gauge(irr, np.where(unused, -np.inf, g_lo), np.where(unused, np.inf, g_hi))
        track = {"gauge_tolerance": tolerance.to_dict(), "gauge_scale": k, "band_m": list(band)}
    elif irregularity_kind == "measured":
        from backend.physics.track import parse_irregularity_csv

        assert ir.file is not None  # IrregularitySpec and simulate() check it for this kind
        path = scenario.resolve(ir.file)
        try:
            with open(path, "rb") as fh:
                irr = parse_irregularity_csv(fh.read(), source=path)
        except (OSError, ValueError) as exc:
            raise ScenarioError(f"irregularity.file: {exc}") from None
        if ir.scale != 1.0:
            irr = replace(irr, table=irr.table * ir.scale)
        # a measured record is the track as it is: a gauge outside the tolerance is a finding, not changed
        track = {"gauge_tolerance": tolerance.to_dict(),
                 "findings": gauge_findings(irr, *section_tolerance_bands(line, irr.chainage, tolerance),
                                            sources=tolerance.source)}
    s_on = start if start is not None else line_start
    # the train starts on smooth rails: the irregularity fades in over the 10 m ahead of the leading
    # wheelset's start (trailing wheelsets meet it faded where they pass the same chainages); beyond
    # the line's end, where the leading wheels run out until the last one leaves it, the tangent the
    # samples add is not the line's track: the irregularity fades out over 10 m there
    samples = from_track(line, irr, ds=0.1, before=before, after=after, mirror=mirror,
                         ramp=(s_on, s_on + RAMP_LENGTH), ramp_out=(end, end + RAMP_LENGTH))
    samples.track = track
    samples.data.flags.writeable = False  # shared through _LINE_CACHE
    return samples, line


def _rail_contact(stab: dict) -> tuple[float, float] | None:
    """The flexible rails' contact bound and frequency of an earlier ``time_step_bound`` (reused:
    it is an eigenvalue problem on the window's modes), None on the lumped track."""
    if "rail_contact_bound_s" not in stab:
        return None
    return stab["rail_contact_bound_s"], stab["rail_contact_omega_rad_s"]


def irregularity_margin(run_in_m: float) -> float:
    """Margin [m] beyond each end of the line over which a spectrum irregularity is synthesised:
    ``IRREGULARITY_MARGIN_M``, or its next multiple that holds the train's run-in ``run_in_m``."""
    return IRREGULARITY_MARGIN_M * max(1, math.ceil(run_in_m / IRREGULARITY_MARGIN_M - 1e-12))


def _file_digest(path) -> str | None:
    """SHA-1 of an input file's bytes (None when it cannot be read: ``_line`` reports that)."""
    try:
        with open(path, "rb") as fh:
            return hashlib.sha1(fh.read()).hexdigest()
    except OSError:
        return None


def _line_cached(scenario: Scenario, train_length: float, mirror: bool, irregularity_kind: str,
                 spectrum: str | None, seed: int, start: float | None = None) -> tuple[LineSamples, Any]:
    """:func:`_line`, kept for the runs that follow: every load case of a wear prediction samples
    the same line and irregularity again at every mileage step (~20 ms and ~6 MB for a 4.5 km
    line). The key holds everything the samples depend on: the line itself (a ``Line`` compares
    by value, so an edited line file is a new key), the irregularity's settings and, for a
    measured irregularity, its file's digest."""
    line = scenario_line(scenario)
    ir = scenario.irregularity
    key = (line, round(float(train_length), 9), bool(mirror), irregularity_kind, spectrum, int(seed), start,
           ir.band, ir.min_wavelength_m, ir.max_wavelength_m, ir.scale, scenario.line.gauge_tolerance_mm,
           _file_digest(scenario.resolve(ir.file)) if irregularity_kind == "measured" and ir.file else None)
    if key in _LINE_CACHE:
        _LINE_CACHE.move_to_end(key)
        return _LINE_CACHE[key]
    out = _line(scenario, train_length, mirror, irregularity_kind, spectrum, seed, start, line=line)
    _LINE_CACHE[key] = out
    while len(_LINE_CACHE) > 1 and (len(_LINE_CACHE) > LINE_CACHE_SIZE or sum(
            v[0].data.nbytes for v in _LINE_CACHE.values()) > LINE_CACHE_BYTES):
        _LINE_CACHE.popitem(last=False)
    return out


def _stiffest(stab: dict) -> str:
    """What sets a stability bound, for messages."""
    if stab.get("rail_creep_bound_s") == stab["linear_bound_s"]:
        return f"the rails' creep damping, λ = {stab['rail_creep_lambda_per_s']:.3g} 1/s"
    return f"stiffest mode ω = {stab['omega_max_rad_s']:.4g} rad/s"


def _couple_track(model, scenario: Scenario, track: str | None, s_ref_start: float) -> str:
    """Put the scenario's track model under ``model`` (the flexible rails' window placed at the
    start); returns the model's name."""
    name = track if track is not None else scenario.track.model
    if name not in TRACK_MODEL_NAMES:
        raise ScenarioError(f"track: unknown track model {name!r}; accepted: {', '.join(TRACK_MODEL_NAMES)}")
    if name == "lumped":
        return name
    if scenario.solver.rail == "rigid":
        raise ScenarioError("track: the flexible track and solver.rail 'rigid' exclude each other")
    params = track_parameters("flexible").with_(rail=RAIL_SECTIONS[scenario.track.rail_section],
                                                fastener=FASTENERS[scenario.track.fastener])
    offs = model.body[model.ws[:, L.W_BODY].astype(int), L.B_OFFSET]
    cars = model.ws[:, L.W_CAR].astype(int)
    per_car = [(float(offs[cars == k].max()), float(offs[cars == k].min())) for k in range(int(cars.max()) + 1)]
    model.rail[:, L.R_RIGID] = 1.0
    model.track = flexible_arrays(params, car_wheelsets=per_car, dof_offset=6 * model.n_bodies + 2 * model.n_wheels)
    model.track.place(s_ref_start, [tail for _lead, tail in per_car])
    # the motors' nominal air gap is the standing train's: the axles stand lower by the rails'
    # static deflection under them
    eta = model.track.static_state(s_ref_start, offs, cars, model.static_wheel_load)
    sink = model.track.deflection_under(eta, s_ref_start, offs, cars)
    for il in range(model.lim.shape[0]):
        w1, w2 = int(model.lim[il, L.M_W1]), int(model.lim[il, L.M_W2])
        model.lim[il, L.M_Z_REF] = 0.25 * (sink[2 * w1] + sink[2 * w1 + 1] + sink[2 * w2] + sink[2 * w2 + 1])
    model.notes.extend(model.track.notes)
    return name


def simulate(
    scenario: Scenario,
    *,
    speed_kmh: float | None = None,
    cars: int | None = None,
    irregularity: str | None = None,
    seed: int | None = None,
    mirror: bool | None = None,
    wheel_profiles=None,
    rail_profiles=None,
    time_step_s: float | None = None,
    max_simulated_time_s: float | None = None,
    max_time_step_s: float | None = None,
    on_chunk: Callable[[float], None] | None = None,
    chunk_steps: int = CHUNK_STEPS,
    track: str | None = None,
) -> SimulationResult:
    """Run one scenario; keyword arguments override the scenario (CLI flags, speed sweeps).

    Parameters
    ----------
    scenario : Scenario
    speed_kmh : float, optional  constant speed [km/h] instead of ``scenario.speed``
    cars : int, optional  1–6
    irregularity : 'none' | a spectrum name ('fra5', 'tbt3352', …) | 'measured', optional
    seed : int, optional  irregularity seed
    mirror : bool, optional  mirror the line left/right
    wheel_profiles : Profile | list of Profile or (left, right) per wheelset, optional
        profile objects (e.g. a predicted wear state) instead of ``scenario.profiles``
    rail_profiles : (left, right) Profile, optional
    time_step_s : float, optional
    max_time_step_s : float, optional
        Cap of the default step (0.9 × the stability bound) with explicit creep damping [s]
        instead of ``DEFAULT_MAX_STEP`` (the implicit treatment keeps ``IMPLICIT_MAX_STEP``, on the
        flexible track with the rails' rates ``FLEXIBLE_IMPLICIT_MAX_STEP``, and which of the two
        ``auto`` picks does not change): the wear loop's load cases, whose
        time-integrated wear converges at the stability-bounded step (docs/studies/ding2022.md),
        use ``backend.physics.wear.simulation.WEAR_MAX_TIME_STEP``. A given ``time_step_s`` (or the
        scenario's) wins.
    track : 'lumped' | 'flexible', optional  track model instead of ``scenario.track.model``
    on_chunk : callable, optional
        Called with the fraction of the time loop done after every ``chunk_steps`` steps
        (:func:`.engine.run`): a job reports progress there, and its exception (a cancelled job)
        ends the run.

    Returns
    -------
    SimulationResult  channels (SI arrays), summary (JSON-ready, CLI contract) and outcome
    """
    # the rails' rates in the creepages as the track model takes them (unset: on the flexible track)
    track_name = track if track is not None else scenario.track.model
    if scenario.solver.rail_velocity_in_creepage is None:
        scenario = scenario.model_copy(update={"solver": scenario.solver.model_copy(
            update={"rail_velocity_in_creepage": scenario.solver.rail_rates(track_name)})})
    n_cars = int(cars) if cars is not None else scenario.cars
    if not 1 <= n_cars <= 6:
        raise ScenarioError(f"cars: must be 1-6, got {n_cars}")
    try:
        params = with_overrides(parameter_set(scenario.vehicle.parameter_set), scenario.vehicle.overrides)
    except VehicleParameterError as exc:
        raise ScenarioError(str(exc)) from None
    if scenario.solver.rail == "rigid":
        params = replace(params, rail=RailParameters(rigid=True))
    # irregularity
    ir = scenario.irregularity
    kind, spectrum = ir.kind, ir.spectrum
    if irregularity is not None:
        if irregularity == "none":
            kind = "none"
        elif irregularity == "measured":
            if not ir.file:
                raise ScenarioError("irregularity: 'measured' needs irregularity.file in the scenario")
            kind = "measured"
        else:
            from backend.physics.scenario import SPECTRA

            if irregularity not in SPECTRA:
                raise ScenarioError(f"irregularity: unknown {irregularity!r}; accepted: none, measured, "
                                    f"{', '.join(SPECTRA)}")
            kind, spectrum = "spectrum", irregularity
    seed_v = int(seed) if seed is not None else ir.seed
    mirror_v = bool(mirror) if mirror is not None else scenario.line.mirror
    zones = scenario.friction.zones()  # ((tread, flange) left, (tread, flange) right)
    if mirror_v:
        zones = zones[::-1]
    friction = (zones[0][0], zones[1][0])
    flange_friction = (zones[0][1], zones[1][1])
    model = build_train(params, n_cars, friction=friction, flange_friction=flange_friction)
    contact, index = _contact(scenario, model.ws.shape[0], wheel_profiles, rail_profiles, params)
    model = build_train(params, n_cars, friction=friction, table_index=index, flange_friction=flange_friction)
    lead = model.lead_wheelset_offset()
    tail = model.tail_wheelset_offset()
    samples, line = _line_cached(scenario, lead - tail, mirror_v, kind, spectrum, seed_v,
                                 scenario.line.start_chainage_m)
    start = scenario.line.start_chainage_m if scenario.line.start_chainage_m is not None else samples.start
    end = scenario.line.end_chainage_m if scenario.line.end_chainage_m is not None else samples.end
    if start < samples.start or end > samples.end:
        raise ScenarioError(f"line.start_chainage_m/end_chainage_m: [{start}, {end}] m is outside the line "
                            f"[{samples.start}, {samples.end}] m")
    s_ref_start = start - lead
    s_ref_stop = end - tail
    # speed (chainage of the leading wheelset -> reference chainage)
    if speed_kmh is not None:
        if not 0 < speed_kmh <= 200:
            raise ScenarioError(f"speed_kmh: must be in (0, 200], got {speed_kmh}")
        sp = np.array([[s_ref_start, speed_kmh / 3.6]])
    elif scenario.speed.constant_kmh is not None:
        sp = np.array([[s_ref_start, scenario.speed.constant_kmh / 3.6]])
    else:
        assert scenario.speed.profile is not None  # SpeedSpec: exactly one of constant_kmh and profile
        sp = np.array([[s - lead, v / 3.6] for s, v in scenario.speed.profile])
    v0 = float(np.interp(s_ref_start, sp[:, 0], sp[:, 1]))
    track_model = _couple_track(model, scenario, track, s_ref_start)
    q0 = static_state(model, contact, samples, s_ref_start, v0)
    dt = time_step_s if time_step_s is not None else scenario.solver.time_step_s
    dt_given = dt is not None
    field = "solver.time_step_s"
    creep_damping = scenario.solver.creep_damping
    v_min = float(sp[:, 1].min())
    stab: dict = {}
    if creep_damping == "auto":
        # explicit while it allows the step (cheaper per step); implicit where the creep damping
        # f/v would force a smaller one (low speed)
        stab = time_step_bound(model, contact, samples, s_ref_start, v_min, q0=q0, creep_damping="explicit")
        # the choice is on the bounds (against the default cap): a caller's max_time_step_s caps the
        # step taken, not which treatment takes it
        explicit_dt = min(DEFAULT_MAX_STEP, 0.9 * stab["time_step_bound_s"])
        # a given step beyond the explicit bound needs the filter; a chosen one wants it only where
        # its own bound lengthens the step by IMPLICIT_MIN_GAIN: on the flexible track without the
        # rails' rates the rails' contact modes bound both alike (7.9e-5 s on the yard), and there the
        # explicit step is the cheaper one (the filter costs ≈ 13 % of a flexible step); with them the
        # explicit step is bounded by their creep damping (≈ 1e-6 s), and the implicit one is taken
        if dt is not None and dt > stab["time_step_bound_s"] or (
                dt is None and explicit_dt * IMPLICIT_MIN_GAIN < DEFAULT_MAX_STEP):
            implicit = time_step_bound(model, contact, samples, s_ref_start, v_min, q0=q0, creep_damping="implicit",
                                       rail_contact=_rail_contact(stab))
            if dt is not None or min(IMPLICIT_MAX_STEP, 0.9 * implicit["time_step_bound_s"]) > \
                    IMPLICIT_MIN_GAIN * explicit_dt:
                creep_damping, stab = "implicit", implicit
            else:
                creep_damping = "explicit"
        else:
            creep_damping = "explicit"
    else:
        stab = time_step_bound(model, contact, samples, s_ref_start, v_min, q0=q0, creep_damping=creep_damping)
    if dt is None:
        # the implicit treatments keep their validated caps; max_time_step_s lifts the explicit one
        if creep_damping == "implicit":
            flexible_rates = model.track.on and contact.cp[L.CP_RAIL_VELOCITY] > 0.5
            cap = FLEXIBLE_IMPLICIT_MAX_STEP if flexible_rates else IMPLICIT_MAX_STEP
        else:
            cap = DEFAULT_MAX_STEP if max_time_step_s is None else max_time_step_s
        dt = min(cap, 0.9 * stab["time_step_bound_s"])
    elif dt > stab["time_step_bound_s"]:
        raise TimeStepError(f"{field}: {dt:.3g} s exceeds the stability bound {stab['time_step_bound_s']:.3g} s "
                            f"({_stiffest(stab)}, {creep_damping} creep damping at {v_min * 3.6:.1f} km/h); "
                            "use a smaller step")
    floor = MIN_TIME_STEP_S if dt_given else MIN_AUTO_TIME_STEP_S
    if dt < floor:
        raise TimeStepError(f"{field}: the step {dt:.3g} s is below the {floor:g} s minimum (the stability "
                            f"bound with {creep_damping} creep damping at {v_min * 3.6:.1f} km/h is "
                            f"{stab['time_step_bound_s']:.3g} s: {_stiffest(stab)}); use solver.creep_damping = "
                            "'auto' or 'implicit'" + (", or set solver.rail_velocity_in_creepage = false"
                                                      if scenario.solver.rail_velocity_in_creepage else ""))
    t_max = max_simulated_time_s or scenario.solver.max_simulated_time_s
    duration = (s_ref_stop - s_ref_start) / float(sp[:, 1].min()) * 1.02 + 0.01
    if t_max is not None:
        duration = min(duration, t_max)
    if duration > MAX_SIMULATED_TIME_S:
        raise ScenarioError(f"solver.max_simulated_time_s: the run would simulate {duration:.4g} s (its length over its "
                            f"lowest speed), over the {MAX_SIMULATED_TIME_S:g} s limit; shorten it "
                            "(line.start_chainage_m / end_chainage_m), raise the speed or set "
                            "solver.max_simulated_time_s")
    res = run(model, contact, samples, sp, start=s_ref_start, stop=s_ref_stop, duration=duration, dt=dt,
              record_rate=scenario.solver.record_rate_hz, record_state="state" in scenario.channels, q0=q0,
              check_step=False, stability=stab, creep_damping=creep_damping,
              record_points="contact_points" in scenario.channels, on_chunk=on_chunk, chunk_steps=chunk_steps)
    res.summary["scenario"] = scenario.name
    res.summary["cars_count"] = n_cars
    res.summary["speed_kmh"] = float(sp[0, 1] * 3.6) if sp.shape[0] == 1 else None
    res.summary["line"] = {"name": samples.name, "mirrored": mirror_v, "start_chainage_m": start,
                           "end_chainage_m": end}
    res.summary["irregularity"] = {"kind": kind, "spectrum": spectrum if kind == "spectrum" else None,
                                   "seed": seed_v,
                                   **{k: v for k, v in samples.track.items() if k != "findings"}}
    # "track out of tolerance" findings of a measured record on the run's stretch (not a decision input)
    res.summary["track_findings"] = [f for f in samples.track.get("findings", ())
                                     if f["end_chainage_m"] >= start and f["start_chainage_m"] <= end]
    res.summary["vehicle"] = {"parameter_set": params.name, "static_axle_load_kN": params.static_axle_load / 1e3}
    res.summary["track_model"] = track_model
    res.summary["contact"] = scenario.solver.contact
    # what the tables hold (slots, ranges, and the pairs that got branch tables with "auto")
    res.summary["contact_tables"] = getattr(contact, "description", "")
    res.summary["friction"] = {"left": {"tread": zones[0][0], "flange": zones[0][1]},
                               "right": {"tread": zones[1][0], "flange": zones[1][1]}}
    res.summary["contact_jumps"] = list(getattr(contact, "jumps", ()))
    res.summary["rail_velocity_in_creepage"] = bool(scenario.solver.rail_velocity_in_creepage)
    res.summary["track_warnings"] = track_warnings(track_model, bool(scenario.solver.rail_velocity_in_creepage),
                                                   time_step_s=dt, creep_damping=creep_damping)
    res.channels = _select(res.channels, scenario.channels)
    res.channels["static_axle_load"] = np.array(params.static_axle_load)
    # the flange coefficient per rail (what Nadal's limit takes); the tread's beside it
    res.channels["friction"] = np.array(flange_friction)
    res.channels["friction_tread"] = np.array(friction)
    return res


_GROUPS = {
    "wheels": ("wheel_lateral_force_Q", "wheel_vertical_force_P", "wheel_lateral_force_track",
               "wheel_lateral_displacement_rel_rail", "wheel_max_contact_angle", "wheel_active_points",
               "wheel_labels", "rail_lateral_displacement", "rail_vertical_displacement", "rail_roll",
               "gauge_spreading"),
    "contact_points": ("contact_normal_force", "contact_angle", "creepage_longitudinal", "creepage_lateral", "spin",
                       "force_longitudinal", "force_lateral", "spin_moment", "contact_lateral_wheel",
                       "contact_lateral_rail", "semi_axis_a", "semi_axis_b", "rolling_radius", "penetration",
                       "contact_lead"),
    "wheelsets": ("wheelset_chainage", "wheelset_lateral_displacement", "wheelset_yaw", "attack_angle",
                  "wheelset_vertical_displacement", "wheelset_roll"),
    "bodies": ("body_acceleration_lateral", "body_acceleration_vertical"),
    "lim": ("lim_air_gap", "lim_vertical_force", "lim_lateral_force", "lim_thrust", "lim_slip",
            "lim_supply_frequency"),
    "couplers": ("coupler_force",),
    "state": ("state",),
}


def _select(ch: dict, groups: list[str]) -> dict:
    keep = {"time", "reference_chainage", "speed"}
    for g in groups:
        keep.update(_GROUPS[g])
    return {k: v for k, v in ch.items() if k in keep}
