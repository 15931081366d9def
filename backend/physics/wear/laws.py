"""Wear laws behind one interface, chosen by name.

Every law is reduced to the same element-level kernel, evaluated over a discretised contact
patch::

    kernel(pressure, wear_density, sliding_speed, element_area, params) -> mass_rate

=============  ==========  ===================================================================
argument       unit        meaning
=============  ==========  ===================================================================
pressure       Pa          normal pressure p of each element
wear_density   N/m² (Pa)   frictional power per unit area and unit rolling speed, Ė_d / V —
                           the local Tγ/A (Ding2022 eq. 5 divided by the rolling speed)
sliding_speed  m/s         magnitude of the local slip velocity
element_area   m²          area of each element
params         –           flat float64 parameter vector of the law (see ``WearLaw.params``)
mass_rate      kg/m³       mass removed per unit element area per metre rolled
=============  ==========  ===================================================================

The mass rate per metre *rolled* is what accumulates onto the profiles (see
``backend.physics.wear.patch``): integrated along the rolling direction it is the mass per
unit area removed at one passage of the material through the patch.

Laws:

``pearce_sherratt``
    Ding2022 eq. (7), Pearce & Sherratt (1991): a patch law in the total wear number
    Tγ = Σ wear_density · element_area [N]; Ding's δ_p = f(Tγ)/D in mm² of profile per km
    rolled (D in mm), i.e. π f × 10⁻¹² m³ of wheel per metre rolled; the patch's mass
    is distributed over its elements in proportion to the energy flow density (Ding2022
    eqs. 5-6 with a k_Z that is uniform over one patch, k_Z = rate(Tγ)/Tγ).
``usfd``
    Lewis & Dwyer-Joyce (2004), applied element by element on Tγ/A (Braghin et al. 2006).
    Expressed as Ding's eq. (6), this is a wear coefficient that depends on the energy flow
    density: k_Z(Ė_d) = K(Ė_d/V) / (Ė_d/V) — 5.3 μg/(N·m) in the mild band, falling as
    55/(Tγ/A) over the severe plateau and rising again in the catastrophic band. That is the
    shape adopted for Ding2022 Fig. 6 (which the seed does not tabulate).
``archard_jendel``
    Archard's law with Jendel's (2002) coefficient map: depth rate Δz = k p Δs / H, with
    Δs = sliding_speed · dt, here per metre rolled: mass_rate = ρ k p v_s / (H V).
    Needs the rolling speed V: it is the last entry of ``params`` and is filled per sample
    by the patch code (``set_rolling_speed``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from types import ModuleType
from typing import cast

import numpy as np
from numba import njit

from backend.physics.names import DEFAULT_WEAR_LAW as DEFAULT_WEAR_LAW
from backend.physics.names import WEAR_LAW_NAMES, WearLawName

from . import Jendel2002, LewisDwyerJoyce2004, PearceSherratt1991

STEEL_DENSITY = 7800.0  # kg/m³
MICROGRAM = 1e-9  # kg
SQUARE_MILLIMETRE = 1e-6  # m²
PS_VOLUME_PER_UNIT = PearceSherratt1991.VOLUME_PER_UNIT  # m³/m per unit of f (π f mm³/km)


class UnknownWearLaw(ValueError):
    """Raised for a wear-law name or parameter that is not accepted."""


# --------------------------------------------------------------------------- scalar laws


@njit(cache=True)
def _pearce_sherratt_scalar(wear_number, s1, u1, r2, u2, s3, c3):
    t = abs(wear_number)
    if t < u1:
        return s1 * t
    if t <= u2:
        return r2
    return s3 * t + c3


def pearce_sherratt_rate(wear_number, parameters=None):
    """Pearce & Sherratt (1991) Tγ wear rate (Ding2022 eq. 7).

    Parameters
    ----------
    wear_number : float or array_like
        Tγ, creep forces times creepages (spin included) [N]; the sign is ignored.
    parameters : dict, optional
        Overrides of ``PearceSherratt1991.PARAMETERS``.

    Returns
    -------
    numpy.ndarray
        f(Tγ): Ding's δ_p · D, the worn profile area per km rolled [mm²/km] times the wheel
        diameter [mm]; the worn volume is π f mm³ per km rolled (``pearce_sherratt_volume_rate``).

    Notes
    -----
    I: 0.25 Tγ (Tγ < 100 N); II: 25 (100 <= Tγ <= 200 N); III: 1.19 Tγ − 154 (Tγ > 200 N).
    The jump at 200 N (25 → 84) is in the original law. Ding2022 divides by the wheel
    diameter D to obtain the worn profile area per distance rolled; that division is done by
    the circumference spreading of the profile update here (see ``PearceSherratt1991`` for the
    units and the magnitude check against USFD).

    References
    ----------
    Pearce & Sherratt (1991), Wear 144, 343-351; Ding et al. (2022) eq. (7).
    """
    p = dict(PearceSherratt1991.PARAMETERS)
    p.update(parameters or {})
    t = np.abs(np.asarray(wear_number, dtype=float))
    out = np.where(
        t < p["region_i_upper"],
        p["region_i_slope"] * t,
        np.where(t <= p["region_ii_upper"], p["region_ii_rate"], p["region_iii_slope"] * t + p["region_iii_intercept"]),
    )
    return out


def pearce_sherratt_volume_rate(wear_number, parameters=None):
    """Worn wheel volume per metre rolled [m³/m] of the Pearce & Sherratt law: π f(Tγ) × 10⁻¹².

    References
    ----------
    Ding2022 eq. (7) read as δ_p = f/D [mm²/km, D in mm] (``PearceSherratt1991``).
    """
    return pearce_sherratt_rate(wear_number, parameters) * PearceSherratt1991.VOLUME_PER_UNIT


def pearce_sherratt_region(wear_number):
    """Region label ('I', 'II', 'III') of the Pearce & Sherratt law for each Tγ [N]."""
    t = np.abs(np.asarray(wear_number, dtype=float))
    lab = np.where(t < PearceSherratt1991.REGION_I_UPPER, "I", np.where(t <= PearceSherratt1991.REGION_II_UPPER, "II", "III"))
    return lab


@njit(cache=True)
def _usfd_scalar(x, s1, u1, r2, u2, s3, c3, continuous):
    x = abs(x)
    if x < u1:
        return s1 * x
    if x <= u2:
        return r2
    k = s3 * x + c3
    if continuous and k < r2:
        return r2
    return k


def usfd_rate(wear_number_per_area, convention="continuous", parameters=None):
    """USFD wear rate of Lewis & Dwyer-Joyce (2004).

    Parameters
    ----------
    wear_number_per_area : float or array_like
        Local Tγ/A [N/mm²] (frictional power per unit area per unit rolling speed).
    convention : {'continuous', 'published'}
        Treatment of the discontinuous third branch (see ``LewisDwyerJoyce2004``):
        'continuous' keeps the 55.0 plateau until 61.9 Tγ/A − 4778 exceeds it
        (Tγ/A ≈ 78.08 N/mm²); 'published' evaluates the branches literally.
    parameters : dict, optional
        Overrides of ``LewisDwyerJoyce2004.PARAMETERS``.

    Returns
    -------
    numpy.ndarray
        Wear rate K [μg/(m·mm²)]: micrograms per metre rolled per mm² of contact.

    Notes
    -----
    K = 5.3 Tγ/A (Tγ/A < 10.4); 55.0 (10.4 <= Tγ/A <= 77.2); 61.9 Tγ/A − 4778 (> 77.2).

    References
    ----------
    Lewis & Dwyer-Joyce (2004), Proc. IMechE J 218, 467-478; Braghin et al. (2006),
    Wear 261, 1253-1264.
    """
    if convention not in LewisDwyerJoyce2004.CONVENTIONS:
        raise UnknownWearLaw(f"usfd convention {convention!r} not accepted; use one of {LewisDwyerJoyce2004.CONVENTIONS}")
    p = dict(LewisDwyerJoyce2004.PARAMETERS)
    p.update(parameters or {})
    x = np.abs(np.asarray(wear_number_per_area, dtype=float))
    third = p["catastrophic_slope"] * x + p["catastrophic_intercept"]
    if convention == "continuous":
        third = np.maximum(third, p["severe_rate"])
    return np.where(x < p["mild_upper"], p["mild_slope"] * x, np.where(x <= p["severe_upper"], p["severe_rate"], third))


@njit(cache=True)
def _jendel_scalar(pressure, sliding_speed, k1, k2, k3, k4, ratio, v_low, v_high, hardness):
    if pressure >= ratio * hardness:
        return k1
    v = abs(sliding_speed)
    if v < v_low:
        return k2
    if v <= v_high:
        return k3
    return k4


def archard_jendel_coefficient(pressure, sliding_speed, parameters=None):
    """Dimensionless Archard wear coefficient k from Jendel's (2002) map.

    Parameters
    ----------
    pressure : float or array_like
        Contact pressure p [Pa].
    sliding_speed : float or array_like
        Local sliding velocity magnitude [m/s].
    parameters : dict, optional
        Overrides of ``Jendel2002.PARAMETERS`` (k1..k4, pressure_ratio, velocity_low,
        velocity_high, hardness [Pa]).

    Returns
    -------
    numpy.ndarray
        k [–]: k1 where p >= 0.8 H; else k2 (v < 0.2 m/s), k3 (0.2–0.7 m/s), k4 (> 0.7 m/s).

    References
    ----------
    Jendel (2002), Wear 253, 89-99 (wear map).
    """
    p = dict(Jendel2002.PARAMETERS)
    p.update(parameters or {})
    pr = np.asarray(pressure, dtype=float)
    v = np.abs(np.asarray(sliding_speed, dtype=float))
    k = np.where(v < p["velocity_low"], p["k2"], np.where(v <= p["velocity_high"], p["k3"], p["k4"]))
    return np.where(pr >= p["pressure_ratio"] * p["hardness"], p["k1"], k)


def archard_depth(pressure, sliding_distance, coefficient, hardness=Jendel2002.HARDNESS):
    """Archard wear depth Δz = k p Δs / H [m].

    Parameters
    ----------
    pressure : array_like
        Contact pressure p [Pa].
    sliding_distance : array_like
        Sliding distance Δs [m].
    coefficient : array_like
        Dimensionless wear coefficient k [–].
    hardness : float
        Hardness H [Pa].

    References
    ----------
    Archard (1953); Jendel (2002) eq. (1).
    """
    return np.asarray(coefficient) * np.asarray(pressure) * np.asarray(sliding_distance) / hardness


# --------------------------------------------------------------------------- kernels


@njit(cache=True)
def pearce_sherratt_kernel(pressure, wear_density, sliding_speed, element_area, params):
    """Element mass rate [kg/m³] of the Pearce & Sherratt law; see module docstring.

    params = (s1, u1, r2, u2, s3, c3, density, rolling_speed)."""
    n = pressure.shape[0]
    out = np.zeros(n)
    density = params[6]
    total = 0.0
    for i in range(n):
        total += wear_density[i] * element_area[i]
    if total <= 0.0:
        return out
    rate = _pearce_sherratt_scalar(total, params[0], params[1], params[2], params[3], params[4], params[5])
    if rate <= 0.0:
        return out
    k_z = rate * PS_VOLUME_PER_UNIT * density / total  # kg per metre rolled per N
    for i in range(n):
        out[i] = k_z * wear_density[i]
    return out


@njit(cache=True)
def pearce_sherratt_patch_rate(wear_number, params):
    """Patch mass rate [kg/m] of the Pearce & Sherratt law: ``pearce_sherratt_kernel`` summed over
    a patch whose Σ wear_density · area is ``wear_number`` (Tγ [N]); params as the kernel's."""
    if not (wear_number > 0.0):
        return 0.0
    rate = _pearce_sherratt_scalar(wear_number, params[0], params[1], params[2], params[3], params[4], params[5])
    if rate <= 0.0:
        return 0.0
    return rate * PS_VOLUME_PER_UNIT * params[6]


@njit(cache=True)
def usfd_kernel(pressure, wear_density, sliding_speed, element_area, params):
    """Element mass rate [kg/m³] of the USFD law on the local Tγ/A.

    params = (s1, u1, r2, u2, s3, c3, continuous(1/0), density, rolling_speed)."""
    n = pressure.shape[0]
    out = np.zeros(n)
    continuous = params[6] > 0.5
    for i in range(n):
        x = wear_density[i] * SQUARE_MILLIMETRE  # N/m² -> N/mm²
        if x > 0.0:
            k = _usfd_scalar(x, params[0], params[1], params[2], params[3], params[4], params[5], continuous)
            out[i] = k * MICROGRAM / SQUARE_MILLIMETRE  # μg/(m·mm²) -> kg/(m·m²)
    return out


@njit(cache=True)
def archard_jendel_kernel(pressure, wear_density, sliding_speed, element_area, params):
    """Element mass rate [kg/m³] of Archard–Jendel: ρ k p v_s / (H V).

    params = (k1, k2, k3, k4, ratio, v_low, v_high, hardness, density, rolling_speed)."""
    n = pressure.shape[0]
    out = np.zeros(n)
    hardness = params[7]
    density = params[8]
    speed = params[9]
    if speed <= 0.0:
        return out
    for i in range(n):
        v = sliding_speed[i]
        if v > 0.0 and pressure[i] > 0.0:
            k = _jendel_scalar(pressure[i], v, params[0], params[1], params[2], params[3], params[4], params[5], params[6], hardness)
            out[i] = density * k * pressure[i] * v / (hardness * speed)
    return out


#: the compiled element kernels by number (:attr:`WearLaw.kernel_id`). The accumulation loops call
#: :func:`law_kernel` with the number, not the kernel as a function argument: numba types a function
#: argument by its dispatcher object, which its on-disk cache cannot keep across processes, so those
#: loops would compile again in every process (≈ 7 s).
LAW_KERNELS = (pearce_sherratt_kernel, usfd_kernel, archard_jendel_kernel)
#: the patch rate each kernel may come with (:attr:`WearLaw.patch_rate`; None: element by element)
LAW_PATCH_RATES = (pearce_sherratt_patch_rate, None, None)


@njit(cache=True)
def law_kernel(kernel_id, pressure, wear_density, sliding_speed, element_area, params):
    """Element mass rate [kg/m³] of the law kernel ``LAW_KERNELS[kernel_id]``."""
    if kernel_id == 0:
        return pearce_sherratt_kernel(pressure, wear_density, sliding_speed, element_area, params)
    if kernel_id == 1:
        return usfd_kernel(pressure, wear_density, sliding_speed, element_area, params)
    return archard_jendel_kernel(pressure, wear_density, sliding_speed, element_area, params)


@njit(cache=True)
def law_patch_rate(kernel_id, wear_number, params):
    """Patch mass rate [kg/m] of a law of the patch's total Tγ (:attr:`WearLaw.patch_total`): the
    Pearce–Sherratt kernel's; 0 for the element laws (never called for them)."""
    if kernel_id == 0:
        return pearce_sherratt_patch_rate(wear_number, params)
    return 0.0


# --------------------------------------------------------------------------- registry


@dataclass(frozen=True)
class WearLaw:
    """A wear law: name, element kernel and its flat parameter vector.

    ``params[-1]`` is always the rolling speed [m/s] (filled per sample) and ``params[-2]``
    the material density [kg/m³]."""

    name: str
    kernel: Callable
    params: np.ndarray
    reference: str
    needs_sliding_speed: bool = False
    parameter_names: tuple[str, ...] = field(default=())
    #: the kernel is a law of the patch's total Tγ = Σ wear_density · area and shares its mass in
    #: proportion to wear_density (Pearce–Sherratt); the energy distribution then needs only
    #: ``patch_rate(Tγ, params)``, the patch's mass per metre rolled [kg/m], instead of the
    #: element grid (a law made with another kernel must set its own patch_rate, or None)
    patch_rate: Callable | None = None

    @property
    def patch_total(self) -> bool:
        return self.patch_rate is not None

    @property
    def kernel_id(self) -> int:
        """The kernel's number in :data:`LAW_KERNELS` (what the compiled accumulation loops take)."""
        for i, k in enumerate(LAW_KERNELS):
            if self.kernel is k and (self.patch_rate is None or self.patch_rate is LAW_PATCH_RATES[i]):
                return i
        known = [str(getattr(getattr(k, "py_func", k), "__name__", k)) for k in LAW_KERNELS]
        raise ValueError(f"wear law {self.name!r}: its kernel (and patch rate) must be one of the compiled law "
                         f"kernels {known} (law_kernel dispatches on their number)")

    @property
    def density(self) -> float:
        return float(self.params[-2])

    def with_rolling_speed(self, speed: float) -> np.ndarray:
        p = self.params.copy()
        p[-1] = speed
        return p


def _params_dict(defaults: dict, overrides: dict | None, law: str) -> dict:
    p = dict(defaults)
    for key, value in (overrides or {}).items():
        if key not in p:
            raise UnknownWearLaw(f"wear law {law!r}: unknown parameter {key!r}; accepted: {sorted(p)}")
        p[key] = float(value)
    return p


def _build_pearce_sherratt(name: str, parameters: dict | None, density: float) -> WearLaw:
    p = _params_dict(PearceSherratt1991.PARAMETERS, parameters, name)
    names = tuple(PearceSherratt1991.PARAMETERS) + ("density", "rolling_speed")
    vec = np.array([p[k] for k in PearceSherratt1991.PARAMETERS] + [density, 0.0])
    return WearLaw(name, pearce_sherratt_kernel, vec, WEAR_LAWS["pearce_sherratt"].citation, False, names,
                   patch_rate=pearce_sherratt_patch_rate)


def _build_usfd(name: str, parameters: dict | None, density: float) -> WearLaw:
    overrides = dict(parameters or {})
    convention = overrides.pop("convention", "continuous")
    if convention not in LewisDwyerJoyce2004.CONVENTIONS:
        raise UnknownWearLaw(f"usfd convention {convention!r} not accepted; use one of {LewisDwyerJoyce2004.CONVENTIONS}")
    p = _params_dict(LewisDwyerJoyce2004.PARAMETERS, overrides, name)
    names = tuple(LewisDwyerJoyce2004.PARAMETERS) + ("continuous", "density", "rolling_speed")
    vec = np.array([p[k] for k in LewisDwyerJoyce2004.PARAMETERS] + [1.0 if convention == "continuous" else 0.0, density, 0.0])
    return WearLaw(name, usfd_kernel, vec, WEAR_LAWS["usfd"].citation, False, names)


def _build_archard_jendel(name: str, parameters: dict | None, density: float) -> WearLaw:
    p = _params_dict(Jendel2002.PARAMETERS, parameters, name)
    names = tuple(Jendel2002.PARAMETERS) + ("density", "rolling_speed")
    vec = np.array([p[k] for k in Jendel2002.PARAMETERS] + [density, 0.0])
    return WearLaw(name, archard_jendel_kernel, vec, WEAR_LAWS["archard_jendel"].citation, True, names)


@dataclass(frozen=True)
class WearLawEntry:
    """One wear law of :data:`WEAR_LAWS`.

    ``build(name, parameters, density)`` makes the :class:`WearLaw`; ``citation`` names the
    primary sources; ``units`` is the unit of the law's own rate (the kernel always returns
    kg/m³, see the module docstring); ``parameters`` is the AuthorYear module holding the
    default parameter set (its ``PARAMETERS`` are the accepted override keys)."""

    build: Callable[[str, dict | None, float], WearLaw]
    citation: str
    units: str
    parameters: ModuleType


#: Wear laws by name (pvlib ``iam`` / PyBaMM ``parameter_sets`` style): add a law here.
WEAR_LAWS: dict[WearLawName, WearLawEntry] = {
    "pearce_sherratt": WearLawEntry(_build_pearce_sherratt, "Pearce & Sherratt 1991; Ding2022 eq. 7",
                                    "f(Tγ) = δ_p·D [mm²/km · mm] of the patch's Tγ [N]", PearceSherratt1991),
    "usfd": WearLawEntry(_build_usfd, "Lewis & Dwyer-Joyce 2004; Braghin et al. 2006",
                         "K [μg/(m·mm²)] of the local Tγ/A [N/mm²]", LewisDwyerJoyce2004),
    "archard_jendel": WearLawEntry(_build_archard_jendel, "Archard 1953; Jendel 2002 wear map",
                                   "k [–] of the local pressure and sliding speed", Jendel2002),
}
# the API and the CLI take the names from backend.physics.names (no numba there): the same names
if tuple(WEAR_LAWS) != WEAR_LAW_NAMES:
    raise ImportError(f"backend.physics.names.WEAR_LAW_NAMES {WEAR_LAW_NAMES} differs from WEAR_LAWS {tuple(WEAR_LAWS)}")


def get_wear_law(name: str, parameters: dict | None = None, density: float = STEEL_DENSITY) -> WearLaw:
    """Return the wear law called ``name`` (one of :data:`WEAR_LAW_NAMES`).

    ``parameters`` overrides the parameter set of the law's AuthorYear module
    (``WEAR_LAWS[name].parameters``); for 'usfd' the key ``convention`` ('continuous' |
    'published') is accepted as well.
    """
    if name not in WEAR_LAWS:
        raise UnknownWearLaw(f"unknown wear law {name!r}; accepted: {list(WEAR_LAW_NAMES)}")
    return WEAR_LAWS[cast(WearLawName, name)].build(name, parameters, density)
