"""LIM metro vehicle: parameter sets, LIM, running resistance, couplers, consist assembly."""

from __future__ import annotations

from .parameters import (
    CouplerParameters,
    LimParameters,
    RailParameters,
    ResistanceParameters,
    VehicleParameterError,
    VehicleParameters,
    with_overrides,
)

PARAMETER_SETS = ("Zhou2023", "Ding2022")


def parameter_set(name: str) -> VehicleParameters:
    """Vehicle parameter set by source name (``'Zhou2023'`` | ``'Ding2022'``)."""
    if name == "Zhou2023":
        from . import Zhou2023

        return Zhou2023.parameters()
    if name == "Ding2022":
        from . import Ding2022

        return Ding2022.parameters()
    raise VehicleParameterError(f"vehicle.parameter_set: unknown {name!r}; accepted: {list(PARAMETER_SETS)}")


def scenario_vehicle(scenario) -> VehicleParameters:
    """The vehicle parameters of a scenario: its parameter set with its ``vehicle.overrides``."""
    return with_overrides(parameter_set(scenario.vehicle.parameter_set), scenario.vehicle.overrides)


__all__ = [
    "CouplerParameters",
    "LimParameters",
    "PARAMETER_SETS",
    "RailParameters",
    "ResistanceParameters",
    "VehicleParameterError",
    "VehicleParameters",
    "parameter_set",
    "scenario_vehicle",
    "with_overrides",
]
