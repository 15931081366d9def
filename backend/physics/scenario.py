"""One validated description of a dynamics run (the boundary object, also the REST body).

A :class:`Scenario` is read from TOML (:func:`load_scenario`, stdlib ``tomllib``) or JSON
and validated by pydantic; any error names the field (``speed.constant_kmh: ...``) and,
when read from a file, the file. Units: fields with a unit suffix (``_kmh``, ``_mm``,
``_m``, ``_s``, ``_hz``) carry that unit; they are converted to SI once, in
:func:`backend.physics.solver.simulation.simulate`.

Example (TOML)::

    name = "zhou2023-yard"
    cars = 6
    [vehicle]
    parameter_set = "Zhou2023"
    [line]
    name = "zhou2023-yard"
    [profiles]
    wheel = "S1002"
    rail_left = "60E1"
    rail_right = "60E1"
    inclination = "1:40"
    [friction]
    left = 0.3           # both zones of each rail; or state = "dry" | "wet" | "lubricated",
    right = 0.3          # left_state / right_state, tread = ..., flange = ... (FrictionSpec)
    [irregularity]
    kind = "spectrum"
    spectrum = "fra5"
    seed = 1
    [speed]
    constant_kmh = 25
"""

from __future__ import annotations

import json
import re
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal, overload

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from backend.physics.friction import FRICTION_STATES, friction_state
from backend.physics.names import DEFAULT_PARAMETER_SET, PARAMETER_SET_NAMES, ParameterSetName, TrackModelName

SPECTRA = ("fra1", "fra2", "fra3", "fra4", "fra5", "fra6", "tbt3352", "german_low", "german_high")
CHANNEL_GROUPS = ("wheels", "contact_points", "wheelsets", "bodies", "lim", "couplers", "state")
#: Smallest time step [s] a scenario may ask for. Zhai's explicit method is stable below the bound
#: of the model's stiffest mode (the Hertz contact on the rail mass: ≈ 2.5–4e-4 s; explicit creep
#: damping at 5 km/h: ≈ 5e-5 s, at 1 km/h ≈ 1e-5 s); a step below that buys no accuracy the
#: default (0.9 × the bound, at most 2e-4 s) lacks and multiplies the cost.
MIN_TIME_STEP_S = 1e-5
#: Largest running speed [km/h] accepted anywhere: a scenario's speed, a simulation's and every
#: speed of a sweep (far beyond a LIM metro's; it catches m/s given where km/h is asked).
MAX_SPEED_KMH = 200.0
#: Longest simulated time of one run [s] (a 200 km line at MAX_SPEED_KMH is 3600 s).
MAX_SIMULATED_TIME_S = 3600.0


class ScenarioError(ValueError):
    """A scenario is invalid: the message names the field (and file) and what is accepted."""


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=False)


class VehicleSpec(_Strict):
    parameter_set: ParameterSetName = Field(
        DEFAULT_PARAMETER_SET, description="vehicle parameter set by source: " + ", ".join(PARAMETER_SET_NAMES))
    overrides: dict[str, Any] = Field(default_factory=dict, description="VehicleParameters fields (SI)")


class LineSpec(_Strict):
    name: str | None = Field(None, description="name of a shipped line (backend/physics/track/data, e.g. zhou2023-yard)")
    file: str | None = Field(None, description="line file (CSV curve table or JSON), relative to the scenario")
    start_chainage_m: float | None = Field(None, description="leading wheelset starts here (default: line start)")
    end_chainage_m: float | None = Field(None, description="run ends when the last wheelset passes (default: end)")
    mirror: bool = False
    gauge_tolerance_mm: tuple[float, float] | None = Field(
        None, description="[narrowest, widest] gauge deviation [mm] from the design gauge that maintenance keeps, "
                          "e.g. [-12.7, 25.4] (49 CFR 213.53 class 4-5), for every section without its own "
                          "(default: the irregularity spectrum's FRA class, backend.physics.track.tolerance)")

    @model_validator(mode="after")
    def _one_source(self):
        if (self.name is None) == (self.file is None):
            raise ValueError("give exactly one of line.name or line.file")
        if self.gauge_tolerance_mm is not None:
            lo, hi = self.gauge_tolerance_mm
            if not (-100.0 <= lo < 0.0 < hi <= 100.0):
                raise ValueError(f"line.gauge_tolerance_mm: give [narrowest < 0, widest > 0] mm within ±100 mm, "
                                 f"got [{lo:g}, {hi:g}]")
        if (self.start_chainage_m is not None and self.end_chainage_m is not None
                and self.end_chainage_m <= self.start_chainage_m):
            raise ValueError("line.end_chainage_m must be greater than line.start_chainage_m")
        return self


class WheelOverride(_Strict):
    car: int = Field(ge=1, le=6)
    axle: int = Field(ge=1, le=4)
    side: Literal["left", "right", "both"] = "both"
    profile: str


class ProfilesSpec(_Strict):
    wheel: str = Field("S1002", description="standard profile name or file for every wheel")
    # Sequence: the API model narrows the item type (ApiWheelOverride); a JSON array validates to a list
    wheels: Sequence[WheelOverride] = Field(default_factory=list, description="per car/axle/side wheel profiles")
    rail_left: str = "60E1"
    rail_right: str = "60E1"
    gauge_mm: float = Field(1435.0, ge=1000.0, le=1700.0)
    measuring_depth_mm: float = Field(14.0, ge=5.0, le=25.0)
    inclination: str = "1:40"
    flange_back_mm: float = Field(1360.0, ge=1300.0, le=1400.0)


_STATE_DOC = f"named friction state, one of {', '.join(FRICTION_STATES)} (tread and flange coefficients)"


class FrictionSpec(_Strict):
    """Wheel–rail friction per rail and zone (tread / flange, :mod:`backend.physics.friction`).

    ``left`` / ``right`` give one coefficient for both zones of that rail; a named ``state`` sets
    both rails, ``left_state`` / ``right_state`` one rail, and replaces that rail's ``left`` /
    ``right``; ``tread`` / ``flange`` then replace the coefficient of that zone on both rails.
    """

    left: float = Field(0.3, ge=0.0, le=1.0, description="both zones of the left rail [-]")
    right: float = Field(0.3, ge=0.0, le=1.0, description="both zones of the right rail [-]")
    state: str | None = Field(None, description=_STATE_DOC + ", both rails")
    left_state: str | None = Field(None, description=_STATE_DOC + ", left rail")
    right_state: str | None = Field(None, description=_STATE_DOC + ", right rail")
    tread: float | None = Field(None, ge=0.0, le=1.0, description="tread coefficient on both rails [-]")
    flange: float | None = Field(None, ge=0.0, le=1.0, description="flange coefficient on both rails [-]")

    @field_validator("state", "left_state", "right_state")
    @classmethod
    def _known_state(cls, v: str | None) -> str | None:
        if v is not None:
            friction_state(v)
        return v

    @model_validator(mode="after")
    def _one_state_per_rail(self) -> FrictionSpec:
        for side in ("left", "right"):
            if self.state is not None and getattr(self, f"{side}_state") is not None:
                raise ValueError(f"friction.{side}_state: give either state (both rails) or {side}_state, not both")
        return self

    def zones(self) -> tuple[tuple[float, float], tuple[float, float]]:
        """``((tread, flange) left, (tread, flange) right)`` coefficients [-]."""
        out = []
        for side, coeff in (("left", self.left), ("right", self.right)):
            name = getattr(self, f"{side}_state") or self.state
            tread, flange = (coeff, coeff) if name is None else (FRICTION_STATES[name].tread,
                                                                 FRICTION_STATES[name].flange)
            out.append((tread if self.tread is None else self.tread,
                        flange if self.flange is None else self.flange))
        return out[0], out[1]


class IrregularitySpec(_Strict):
    kind: Literal["none", "spectrum", "measured"] = "none"
    spectrum: str | None = Field(None, description=f"one of {', '.join(SPECTRA)}")
    seed: int = Field(0, ge=0)
    file: str | None = Field(None, description="measured irregularity CSV (chainage, mm per rail)")
    scale: float = Field(1.0, ge=0.0, le=10.0)
    band: Literal["spectrum", "low_speed_curving"] = Field(
        "spectrum", description="wavelength band: the spectrum's validity band, or low_speed_curving "
                                "(up to 25 m, EN 13848-1 range D1; backend.physics.track.spectra.USE_BANDS_M)")
    min_wavelength_m: float | None = Field(None, gt=0.0, description="overrides the band's lower end")
    max_wavelength_m: float | None = Field(None, gt=0.0, description="overrides the band's upper end")

    @model_validator(mode="after")
    def _consistent(self):
        if self.kind == "spectrum":
            if self.spectrum not in SPECTRA:
                raise ValueError(f"irregularity.spectrum must be one of {list(SPECTRA)} when kind = 'spectrum', "
                                 f"got {self.spectrum!r}")
        if self.kind == "measured" and not self.file:
            raise ValueError("irregularity.file is required when kind = 'measured'")
        return self


class SpeedSpec(_Strict):
    constant_kmh: float | None = Field(None, gt=0.0, le=MAX_SPEED_KMH)
    profile: list[tuple[float, float]] | None = Field(
        None, description="[[chainage_m, speed_kmh], ...] of the leading wheelset, increasing chainage")

    @model_validator(mode="after")
    def _one(self):
        if (self.constant_kmh is None) == (self.profile is None):
            raise ValueError("give exactly one of speed.constant_kmh or speed.profile")
        if self.profile is not None:
            if len(self.profile) < 1:
                raise ValueError("speed.profile needs at least one [chainage_m, speed_kmh] row")
            for i, (s, v) in enumerate(self.profile):
                if not 0 < v <= MAX_SPEED_KMH:
                    raise ValueError(f"speed.profile[{i}]: speed_kmh must be > 0 and <= {MAX_SPEED_KMH:g}, got {v}")
                if i and s <= self.profile[i - 1][0]:
                    raise ValueError(f"speed.profile[{i}]: chainage_m must increase")
        return self


class SolverSpec(_Strict):
    time_step_s: float | None = Field(None, ge=MIN_TIME_STEP_S, le=1e-3,
                                      description="default: 0.9 × stability bound, ≤ 2e-4")
    record_rate_hz: float = Field(200.0, gt=0.0, le=20000.0)
    contact: Literal["profile", "conical"] = "profile"
    conicity: float = Field(0.05, gt=0.0, le=1.0, description="conical contact only")
    creep: Literal["kalker_she", "linear", "off"] = "kalker_she"
    rail: Literal["lumped", "rigid"] = "lumped"
    max_simulated_time_s: float | None = Field(None, gt=0.0, le=MAX_SIMULATED_TIME_S)
    table_step_mm: float = Field(0.2, gt=0.0, le=1.0)
    contact_points: Literal["auto", "lowest", "branches"] = Field(
        "lowest", description="what the contact tables hold per (y, yaw) node: the lowest point (one slot, "
                            "fast), every contact point in its own slot (branches: continuous on "
                            "conformal pairs) or auto (branches only for a wheel whose one-slot table "
                            "jumps across the wheel)")
    overlapping_points: Literal["share", "sum"] = Field(
        "share", description="contact points of one wheel whose Hertz patches overlap: share their force "
                           "(one conformal region counted once) or sum each point's own Hertz force")
    spin: Literal["quasi_static", "dynamic"] = Field(
        "quasi_static", description="wheelset spin perturbation: quasi-static (Σ r Fx = 0) or the pitch DOF")
    rail_velocity_in_creepage: bool | None = Field(
        None, description="the rails' velocities in the creepages: the lumped rail masses' (stiff; needs a "
                          "~0.1 ms step) or the flexible rail heads' (with the implicit creep treatment, which "
                          "'auto' takes, at the flexible track's own step; ~1e-6 s at 10 km/h explicit); "
                          "unset: on for the flexible track, off for the lumped")
    creep_damping: Literal["auto", "implicit", "explicit"] = Field(
        "auto", description="creep forces' f/v damping of the wheelset rates: explicit (the stable step "
                            "shrinks as the speed falls), implicit (a linearly implicit correction: "
                            "steps up to 2e-4 s at any speed, ~30 % more work per step) or auto "
                            "(explicit where it allows the step, else implicit)")

    def rail_rates(self, track_model: str) -> bool:
        """Whether the rails' velocities enter the creepages on ``track_model``: as set, else on the
        flexible track (without them its rail heads chatter at 5–20 km/h, docs/track.md) and off on the
        lumped one."""
        if self.rail_velocity_in_creepage is not None:
            return bool(self.rail_velocity_in_creepage)
        return track_model == "flexible"


class TrackSpec(_Strict):
    """The track under the wheels: ``lumped`` (a rail mass per wheel on springs; fast screening) or
    ``flexible`` (Timoshenko rails on discrete fasteners by modal superposition, docs/track.md)."""

    model: TrackModelName = Field("lumped", description="track model: lumped | flexible")
    rail_section: str = Field("CHN60", description="flexible: rail section (CHN60 | 60E1)")
    fastener: str = Field("metro-slab", description="flexible: fastener set (metro-slab | crts2-slab)")

    @field_validator("rail_section", "fastener")
    @classmethod
    def _registered(cls, v: str, info: ValidationInfo) -> str:
        from backend.physics.track.flexible.parameters import FASTENERS, RAIL_SECTIONS

        registry, what = (RAIL_SECTIONS, "rail section") if info.field_name == "rail_section" else (
            FASTENERS, "fastener set")
        if v not in registry:
            raise ValueError(f"unknown {what} {v!r}; accepted: {', '.join(registry)}")
        return v


class Scenario(_Strict):
    """A dynamics run: vehicle, consist, line section, profiles, friction, irregularity, speed, solver."""

    name: str = "scenario"
    cars: int = Field(1, ge=1, le=6)
    vehicle: VehicleSpec = Field(default_factory=VehicleSpec)
    line: LineSpec
    profiles: ProfilesSpec = Field(default_factory=ProfilesSpec)
    friction: FrictionSpec = Field(default_factory=FrictionSpec)
    irregularity: IrregularitySpec = Field(default_factory=IrregularitySpec)
    speed: SpeedSpec
    solver: SolverSpec = Field(default_factory=SolverSpec)
    track: TrackSpec = Field(default_factory=TrackSpec)
    channels: list[str] = Field(default_factory=lambda: list(CHANNEL_GROUPS[:-1]),
                                description=f"channel groups to store: {', '.join(CHANNEL_GROUPS)}")
    base_dir: str | None = Field(None, description="directory that relative file paths refer to")

    @model_validator(mode="after")
    def _one_rail_model(self) -> Scenario:
        if self.track.model == "flexible" and self.solver.rail == "rigid":
            raise ValueError("track.model 'flexible' and solver.rail 'rigid' exclude each other; give one")
        return self

    @field_validator("channels")
    @classmethod
    def _channels(cls, v):
        for c in v:
            if c not in CHANNEL_GROUPS:
                raise ValueError(f"unknown channel group {c!r}; accepted: {list(CHANNEL_GROUPS)}")
        return v

    @overload
    def resolve(self, path: str) -> str: ...
    @overload
    def resolve(self, path: None) -> None: ...
    def resolve(self, path: str | None) -> str | None:
        """A file path relative to the scenario's directory."""
        if path is None:
            return None
        p = Path(path)
        if not p.is_absolute() and self.base_dir:
            p = Path(self.base_dir) / p
        return str(p)


def _format_error(exc: ValidationError, source: str | None) -> str:
    lines = []
    for err in exc.errors():
        loc = ".".join(str(x) for x in err["loc"]) or "(scenario)"
        msg = err["msg"].removeprefix("Value error, ")
        lines.append(f"{loc}: {msg}")
    where = f"{source}: " if source else ""
    return where + "invalid scenario: " + "; ".join(lines)


def scenario_from_dict(data: dict[str, Any], source: str | None = None) -> Scenario:
    """Validate a mapping (parsed TOML/JSON) into a :class:`Scenario`; errors name the field."""
    if not isinstance(data, dict):
        raise ScenarioError(f"{source or 'scenario'}: expected a table/object at the top level")
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ScenarioError(_format_error(exc, source)) from None


def load_scenario(path: str | Path) -> Scenario:
    """Read a scenario from a ``.toml`` or ``.json`` file (relative paths resolve beside it).

    A ``[wear]`` table (the load collective of ``railwear wear``, :func:`read_scenario_file`) is
    not part of the dynamics scenario and is left out."""
    return read_scenario_file(path)[0]


def read_scenario_file(path: str | Path) -> tuple[Scenario, dict[str, Any]]:
    """A scenario file's scenario and its ``[wear]`` table (empty when it has none)."""
    p = Path(path)
    if not p.is_file():
        raise ScenarioError(f"{p}: scenario file not found")
    text = p.read_bytes()
    try:
        if p.suffix.lower() == ".json":
            data = json.loads(text)
        else:
            data = tomllib.loads(text.decode("utf-8"))
    except (tomllib.TOMLDecodeError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ScenarioError(f"{p}: cannot parse: {exc}") from None
    except RecursionError:
        raise ScenarioError(f"{p}: cannot parse: nested deeper than the parser allows") from None
    wear: Any = {}
    if isinstance(data, dict):
        wear = data.pop("wear", None) or {}
        if not isinstance(wear, dict):
            raise ScenarioError(f"{p}: [wear] must be a table, got {type(wear).__name__}")
        data.setdefault("base_dir", str(p.parent.resolve()))
    return scenario_from_dict(data, str(p)), wear


# ---------------------------------------------------------------- the REST variant
#: a stored profile measurement named in a profile field (``measurement:42``)
MEASUREMENT_REF = re.compile(r"measurement:([1-9][0-9]{0,9})")
#: the profile fields of ``[profiles]`` and the kind each one takes
PROFILE_FIELDS = (("wheel", "wheel"), ("rail_left", "rail"), ("rail_right", "rail"))
_NO_FILES = "file paths are accepted by the command line only"


def measurement_ref(value: Any) -> int | None:
    """The measurement id of a ``measurement:<id>`` profile reference, else None."""
    m = MEASUREMENT_REF.fullmatch(value) if isinstance(value, str) else None
    return int(m.group(1)) if m else None


def profile_refs(profiles: Any) -> list[tuple[str, Any, str]]:
    """``(field, value, kind)`` of every profile field of a ``[profiles]`` mapping (per-wheel
    overrides included), e.g. ``("profiles.wheels[0].profile", "LMA", "wheel")``."""
    if not isinstance(profiles, dict):
        return []
    out = [(f"profiles.{name}", profiles[name], kind) for name, kind in PROFILE_FIELDS if name in profiles]
    for i, ov in enumerate(profiles.get("wheels") or []):
        if isinstance(ov, dict) and "profile" in ov:
            out.append((f"profiles.wheels[{i}].profile", ov["profile"], "wheel"))
    return out


def _standard_or_stored(value: str) -> str:
    """``value`` when it names a standard profile or a stored measurement; else why not."""
    from backend.physics.profiles.standard import standard_profile_key, standard_profile_names

    if measurement_ref(value) is not None:
        return value
    if standard_profile_key(value) is None:
        raise ValueError(f"give a standard profile ({', '.join(standard_profile_names())}) or a stored profile "
                         f"measurement as 'measurement:<id>' ({_NO_FILES})")
    return value


def api_path_fields(doc: Any) -> list[str]:
    """The fields of a scenario mapping that name a file (what :class:`ApiScenario` refuses)."""
    if not isinstance(doc, dict):
        return []
    found = ["base_dir"] if doc.get("base_dir") is not None else []
    for table in ("line", "irregularity"):
        if isinstance(doc.get(table), dict) and doc[table].get("file") is not None:
            found.append(f"{table}.file")
    for field, value, _ in profile_refs(doc.get("profiles")):
        try:
            _standard_or_stored(value)
        except (ValueError, TypeError):
            found.append(field)
    return found


def _refuse_file(value: Any, hint: str) -> Any:
    if value is not None:
        raise ValueError(f"{_NO_FILES}; {hint}")
    return value


class ApiLineSpec(LineSpec):
    @field_validator("file")
    @classmethod
    def _no_file(cls, v: str | None) -> str | None:
        return _refuse_file(v, "give a shipped line as line.name, or a stored line by line_id")


class ApiWheelOverride(WheelOverride):
    @field_validator("profile")
    @classmethod
    def _profile(cls, v: str) -> str:
        return _standard_or_stored(v)


class ApiProfilesSpec(ProfilesSpec):
    wheels: Sequence[ApiWheelOverride] = Field(default_factory=list, description="per car/axle/side wheel profiles")

    @field_validator("wheel", "rail_left", "rail_right")
    @classmethod
    def _profile(cls, v: str) -> str:
        return _standard_or_stored(v)


class ApiIrregularitySpec(IrregularitySpec):
    @field_validator("file")
    @classmethod
    def _no_file(cls, v: str | None) -> str | None:
        return _refuse_file(v, "a measured irregularity runs through the CLI (railwear simulate); "
                               "over the API give kind 'none' or 'spectrum'")


class ApiScenario(Scenario):
    """A :class:`Scenario` as submitted over the API: it names standard profiles, shipped lines and
    stored rows only (``measurement:<id>`` profiles; ``line_id`` and ``wheel_measurement_id`` beside
    it), never a file on the server: ``base_dir``, ``line.file``, ``irregularity.file`` and file
    profiles are refused naming the field."""

    line: ApiLineSpec
    profiles: ApiProfilesSpec = Field(default_factory=ApiProfilesSpec)
    irregularity: ApiIrregularitySpec = Field(default_factory=ApiIrregularitySpec)

    @field_validator("base_dir")
    @classmethod
    def _no_base_dir(cls, v: str | None) -> str | None:
        return _refuse_file(v, "a scenario over the API has no directory")
