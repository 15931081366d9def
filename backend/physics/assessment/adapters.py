"""Adapters from the dynamics engine's recorded arrays to :class:`RunChannels`.

The compiled loop (:func:`backend.physics.solver.kernel.run_loop`) records, per record
row r (layout constants in :mod:`backend.physics.solver.layout`):

- ``out_t[r]`` time [s], ``out_s[r]`` reference chainage [m], ``out_v[r]`` speed [m/s];
- ``out_wheel[r, 2 w + side, RW_*]`` per wheel (side 0 left, 1 right): ``RW_FY`` lateral
  force of the rail on the wheel (track frame, y right) [N], ``RW_P`` vertical force
  (compression positive) [N], ``RW_Q`` = the same lateral force signed towards the
  field side (= our flange-side Q), ``RW_MAX_ANGLE`` contact angle of the most steeply
  loaded active point [rad];
- ``out_car[r, c, j, 0|1]`` car-body floor acceleration lateral / vertical [m/s²] at
  floor point j = 0 front, 1 centre, 2 rear.

:func:`channels_from_arrays` turns those arrays (plus the wheelset labels, chainage
offsets, static axle loads and friction of the assembled consist) into RunChannels.
:func:`simulate_case` runs one sweep case through the engine's Python entry point once it
exists (see the note in that function).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .channels import RunChannels
from .errors import AssessmentError, SweepRequestError
from .profiles import AssessmentProfile
from .run import RunAssessment, assess_run

if TYPE_CHECKING:  # pragma: no cover
    from .sweep import SweepCase

#: Column indices of the per-wheel record (mirrors backend.physics.solver.layout; checked on import there).
RW_FY = 2
RW_P = 1
RW_MAX_ANGLE = 5
FLOOR_POINTS = ("front", "centre", "rear")


def channels_from_arrays(
    *,
    time: np.ndarray,
    chainage: np.ndarray,
    wheel: np.ndarray,
    wheelsets: Sequence[tuple[int, int]],
    wheelset_offsets: Sequence[float],
    static_axle_load: float | Sequence[float],
    friction: float | np.ndarray,
    car: np.ndarray | None = None,
    cars: Sequence[int] | None = None,
    floor_point: int | None = None,
    speed: np.ndarray | None = None,
    metadata: dict[str, Any] | None = None,
) -> RunChannels:
    """Build RunChannels from the solver's recorded arrays.

    Parameters
    ----------
    time : (n,) [s]
    chainage : (n,) reference chainage [m] (``out_s``)
    wheel : (n, 2 m, NRW) per-wheel record (``out_wheel``)
    wheelsets : m × (car, axle) labels, car and axle 1-based
    wheelset_offsets : (m,) chainage of each wheelset relative to the reference [m]
        (``B_OFFSET`` of the wheelset body: negative behind the reference)
    static_axle_load : P0 [N], scalar or per wheelset
    friction : μ, scalar or (m, 2)
    car : (n, c, 3, 2), optional car-floor accelerations (``out_car``)
    cars : c car labels (default 1..c)
    floor_point : int, optional
        Use only this floor point (0 front, 1 centre, 2 rear); default all three, each a
        row of the body channels (the Sperling criterion reports the worst).
    speed : (n,), optional speed [m/s]; its mean is stored as ``RunChannels.speed``.
    """
    t = np.asarray(time, dtype=float)
    s = np.asarray(chainage, dtype=float)
    w = np.asarray(wheel, dtype=float)
    m = len(wheelsets)
    if w.ndim != 3 or w.shape[0] != t.size or w.shape[1] != 2 * m:
        raise AssessmentError(
            f"channels_from_arrays: wheel record shape {w.shape} does not match {t.size} samples × {2 * m} wheels"
        )
    offsets = np.asarray(wheelset_offsets, dtype=float)
    if offsets.shape != (m,):
        raise AssessmentError(f"channels_from_arrays: wheelset_offsets must have shape ({m},), got {offsets.shape}")
    per_wheel = w.transpose(1, 2, 0).reshape(m, 2, w.shape[2], t.size)  # (m, side, field, n)
    fields: dict[str, Any] = dict(
        time=t,
        wheelsets=tuple(wheelsets),
        wheelset_chainage=s[None, :] + offsets[:, None],
        wheel_lateral_force=per_wheel[:, :, RW_FY, :],
        wheel_vertical_force=per_wheel[:, :, RW_P, :],
        contact_angle=per_wheel[:, :, RW_MAX_ANGLE, :],
        static_axle_load=static_axle_load,
        friction=friction,
        metadata=metadata or {},
    )
    if speed is not None:
        fields["speed"] = float(np.mean(speed))
    if car is not None:
        a = np.asarray(car, dtype=float)
        if a.ndim != 4 or a.shape[0] != t.size or a.shape[3] != 2:
            raise AssessmentError(f"channels_from_arrays: car record shape {a.shape} is not (n, cars, points, 2)")
        labels = list(cars) if cars is not None else list(range(1, a.shape[1] + 1))
        points = range(a.shape[2]) if floor_point is None else [floor_point]
        rows_lat, rows_ver, body_cars, body_points = [], [], [], []
        for c, label in enumerate(labels):
            for j in points:
                rows_lat.append(a[:, c, j, 0])
                rows_ver.append(a[:, c, j, 1])
                body_cars.append(label)
                body_points.append(FLOOR_POINTS[j] if a.shape[2] == 3 else str(j))
        fields["body_cars"] = tuple(body_cars)
        fields["body_points"] = tuple(body_points)
        fields["body_acceleration_lateral"] = np.array(rows_lat)
        fields["body_acceleration_vertical"] = np.array(rows_ver)
    return RunChannels(**fields)


#: Channels of ``backend.physics.solver.engine.SimulationResult.channels`` the assessment reads.
ENGINE_CHANNELS = (
    "time",
    "wheelset_chainage",
    "wheel_lateral_force_track",
    "wheel_vertical_force_P",
    "wheel_max_contact_angle",
    "body_acceleration_lateral",
    "body_acceleration_vertical",
)


def channels_from_engine(result: Any, *, friction: float | np.ndarray | None = None) -> RunChannels:
    """RunChannels from a dynamics-engine result (``backend.physics.solver.engine.run``).

    Parameters
    ----------
    result : SimulationResult-like
        ``.channels`` (dict of arrays: ``time`` (n,), ``wheelset_chainage`` (m, n),
        ``wheel_lateral_force_track`` / ``wheel_vertical_force_P`` / ``wheel_max_contact_angle``
        (2m, n) with wheel index 2w + side (0 left, 1 right), ``body_acceleration_lateral``
        / ``_vertical`` (cars, 3 floor points, n), optional ``speed`` (n,)); ``.model`` with
        ``wheelset_labels`` [(car, axle)], ``static_axle_load`` P0 [N] (the axle weight
        without LIM attraction; else the sum of ``static_wheel_load``) and ``ws``
        (friction columns ``W_MU_L``/``W_MU_R`` of the solver layout); ``.outcome`` with
        ``status`` / ``message`` / ``wheel``.
    friction : optional
        Override of μ (scalar or (m, 2)); default the model's per-rail friction.

    Returns
    -------
    RunChannels
        ``metadata['outcome']`` carries the engine's outcome; :func:`assess_run` turns a
        run that did not complete (derailed, diverged) into a failing decisive criterion.
    """
    ch = getattr(result, "channels", None)
    model = getattr(result, "model", None)
    if not isinstance(ch, dict) or model is None:
        raise AssessmentError("channels_from_engine: expected a SimulationResult with .channels and .model")
    missing = [k for k in ENGINE_CHANNELS if k not in ch]
    if missing:
        raise AssessmentError(f"channels_from_engine: the engine result lacks channel(s) {missing}")
    labels = [(int(c), int(a)) for c, a in model.wheelset_labels]
    m = len(labels)
    t = np.asarray(ch["time"], dtype=float)
    n = t.size

    def per_wheel(name: str) -> np.ndarray:
        arr = np.asarray(ch[name], dtype=float)
        if arr.shape != (2 * m, n):
            raise AssessmentError(f"channels_from_engine: {name} has shape {arr.shape}, expected {(2 * m, n)}")
        return arr.reshape(m, 2, n)

    p0 = getattr(model, "static_axle_load", None)
    if p0 is not None:
        # P0 is the static axle weight (Zhou2023 ≈ 120 kN), without the LIM attraction.
        loads = np.full(m, float(p0))
    else:
        loads = np.asarray(model.static_wheel_load, dtype=float).reshape(m, 2).sum(axis=1)
    if friction is None:
        from backend.physics.solver import layout as _layout

        ws = np.asarray(model.ws, dtype=float)
        friction = np.stack([ws[:, _layout.W_MU_L], ws[:, _layout.W_MU_R]], axis=1)
    lat = np.asarray(ch["body_acceleration_lateral"], dtype=float)
    ver = np.asarray(ch["body_acceleration_vertical"], dtype=float)
    n_cars, n_points = lat.shape[:2] if lat.ndim == 3 else (0, 0)
    body_cars = tuple(c + 1 for c in range(n_cars) for _ in range(n_points))
    body_points = tuple(
        (FLOOR_POINTS[j] if n_points == 3 else str(j)) for _ in range(n_cars) for j in range(n_points)
    )
    outcome = getattr(result, "outcome", None)
    metadata: dict[str, Any] = {}
    if outcome is not None:
        metadata["outcome"] = {
            "status": getattr(outcome, "status", "completed"),
            "message": getattr(outcome, "message", ""),
            "wheel": getattr(outcome, "wheel", None),
            "time_s": getattr(outcome, "time_s", None),
            "chainage_m": getattr(outcome, "chainage_m", None),
        }
    speed = ch.get("speed")
    return RunChannels(
        time=t,
        wheelsets=tuple(labels),
        wheelset_chainage=np.asarray(ch["wheelset_chainage"], dtype=float),
        wheel_lateral_force=per_wheel("wheel_lateral_force_track"),
        wheel_vertical_force=per_wheel("wheel_vertical_force_P"),
        contact_angle=per_wheel("wheel_max_contact_angle"),
        static_axle_load=loads,
        friction=friction,
        body_cars=body_cars if n_cars else (),
        body_points=body_points if n_cars else (),
        body_acceleration_lateral=lat.reshape(n_cars * n_points, n) if n_cars else None,
        body_acceleration_vertical=ver.reshape(n_cars * n_points, n) if n_cars else None,
        speed=None if speed is None or not np.size(speed) else float(np.mean(speed)),
        metadata=metadata,
    )


#: channel groups a sweep case records unless its scenario names its own ``channels``: what the
#: assessment reads (:data:`ENGINE_CHANNELS`) and the run page shows, without the per-contact-point
#: record (≈ 1.9 GB for 6 cars at 5 km/h on the yard line, and the main memory traffic of the run)
SWEEP_CHANNEL_GROUPS = ("wheels", "wheelsets", "bodies", "lim", "couplers")


def sweep_scenario(scenario: Any) -> Any:
    """The scenario a sweep case simulates: ``channels`` = :data:`SWEEP_CHANNEL_GROUPS` unless set."""
    if "channels" in scenario.model_fields_set:
        return scenario
    return scenario.model_copy(update={"channels": list(SWEEP_CHANNEL_GROUPS)})


def case_scenario(case: SweepCase) -> Any:
    """The scenario one sweep case simulates: :func:`sweep_scenario` of its scenario, on the case's
    named friction state (both rails) when it names one."""
    from backend.physics.scenario import FrictionSpec

    scenario = sweep_scenario(_load_scenario(case.scenario))
    if case.friction is not None:
        scenario = scenario.model_copy(update={"friction": FrictionSpec(state=case.friction)})
    return scenario


def _load_scenario(scenario: Any) -> Any:
    from backend.physics.scenario import Scenario, load_scenario, scenario_from_dict

    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, dict):
        return scenario_from_dict(scenario)
    return load_scenario(scenario)


def simulate_kwargs(case: SweepCase) -> dict[str, Any]:
    """Keyword overrides of ``simulate(scenario, **kwargs)`` for one sweep case.

    ``speed_kmh`` (the case speed), ``cars`` (if the case sets it), ``seed`` (irregularity
    seed) and, for a worn state, ``wheel_profiles`` (the worn wheel on every wheel, or for a
    predicted state each car's axle/side its predicted wheel) and ``rail_profiles`` = (worn, worn).

    Notes
    -----
    Zhou2023 §4.2 puts the worn profile on the outer rail of the curve and keeps the inner
    rail new. ``simulate`` takes one profile per rail side for the whole run, and on the
    S-curve each side is the outer rail of one of the two curves, so both sides get the worn
    rail here (the inner rail is then worn too — a deviation to remove once rail profiles can
    be given per section).
    """
    from backend.physics.profiles import read_profile

    from .sweep import wear_state

    state = wear_state(case.state)
    kwargs: dict[str, Any] = {"speed_kmh": case.speed * 3.6, "seed": case.seed}
    if case.cars is not None:
        kwargs["cars"] = case.cars
    if state.wheels:
        cars = case.cars if case.cars is not None else _load_scenario(case.scenario).cars
        per_axle = [(_cached_profile(state.wheels[(a, "left")], "wheel", read_profile),
                     _cached_profile(state.wheels[(a, "right")], "wheel", read_profile)) for a in (1, 2, 3, 4)]
        kwargs["wheel_profiles"] = per_axle * int(cars)
    elif state.wheel is not None:
        kwargs["wheel_profiles"] = _cached_profile(state.wheel, "wheel", read_profile)
    if state.rail is not None:
        rail = _cached_profile(state.rail, "rail", read_profile)
        kwargs["rail_profiles"] = (rail, rail)
    return kwargs


_PROFILES: dict[tuple[str, str], Any] = {}


def _cached_profile(path: Any, kind: str, reader: Any) -> Any:
    key = (str(path), kind)
    if key not in _PROFILES:
        _PROFILES[key] = reader(path, kind=kind)
    return _PROFILES[key]


def simulate_case(case: SweepCase, profile: AssessmentProfile) -> RunAssessment:
    """Simulate one sweep case with the dynamics engine and assess it.

    Loads the scenario (path, mapping or Scenario), runs
    ``backend.physics.solver.simulation.simulate(scenario, **simulate_kwargs(case))`` and
    assesses its result through :func:`channels_from_engine`.
    """
    try:
        from backend.physics.solver.simulation import simulate
    except ImportError:
        raise SweepRequestError(
            "the dynamics engine (backend.physics.solver.simulation.simulate) is not available; "
            "run the sweep with an explicit evaluator"
        ) from None
    try:
        scenario = case_scenario(case)
    except ValueError as exc:  # ScenarioError is a ValueError naming the field / file
        raise SweepRequestError(str(exc)) from None
    result = simulate(scenario, **simulate_kwargs(case))
    return assess_run(channels_from_engine(result), profile)
