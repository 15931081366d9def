"""The wear laws are one registry by name: the kernel-free names the API and the CLI use are its
keys, each entry builds the law it always built, and the default is spelled once."""

from __future__ import annotations

import argparse
import typing

import numpy as np
import pytest

from backend.physics import names
from backend.physics.wear import Jendel2002, LewisDwyerJoyce2004, PearceSherratt1991, laws


def test_the_registry_keys_are_the_literal_names_and_the_default_is_one_of_them() -> None:
    assert tuple(laws.WEAR_LAWS) == typing.get_args(names.WearLawName) == laws.WEAR_LAW_NAMES == names.WEAR_LAW_NAMES
    assert laws.DEFAULT_WEAR_LAW == names.DEFAULT_WEAR_LAW in laws.WEAR_LAWS


@pytest.mark.parametrize(("name", "kernel", "module", "extra"), [
    ("pearce_sherratt", laws.pearce_sherratt_kernel, PearceSherratt1991, ()),
    ("usfd", laws.usfd_kernel, LewisDwyerJoyce2004, (1.0,)),
    ("archard_jendel", laws.archard_jendel_kernel, Jendel2002, ()),
])
def test_each_entry_builds_its_kernel_with_its_modules_parameters(name, kernel, module, extra) -> None:
    entry = laws.WEAR_LAWS[name]
    assert entry.parameters is module and entry.citation and entry.units
    law = laws.get_wear_law(name, density=7000.0)
    assert law.name == name and law.kernel is kernel and law.reference == entry.citation
    expected = [*module.PARAMETERS.values(), *extra, 7000.0, 0.0]
    np.testing.assert_array_equal(law.params, expected)
    assert law.parameter_names[:len(module.PARAMETERS)] == tuple(module.PARAMETERS)
    assert law.patch_total is (name == "pearce_sherratt") and law.needs_sliding_speed is (name == "archard_jendel")


def test_an_unknown_name_lists_the_registered_ones() -> None:
    with pytest.raises(laws.UnknownWearLaw) as info:
        laws.get_wear_law("archard")
    assert all(name in str(info.value) for name in laws.WEAR_LAWS)


def test_the_cli_offers_the_registered_laws_and_names_the_default() -> None:
    from backend.commands import wear

    parser = argparse.ArgumentParser()
    wear.register(parser.add_subparsers())
    sub = parser._subparsers._group_actions[0].choices["wear"]  # type: ignore[union-attr]
    action = next(a for a in sub._actions if a.dest == "law")
    assert tuple(action.choices) == laws.WEAR_LAW_NAMES
    assert laws.DEFAULT_WEAR_LAW in action.help


@pytest.mark.parametrize("name", laws.WEAR_LAW_NAMES)
def test_the_compiled_loops_dispatch_on_the_kernel_number_and_keep_their_cache(name) -> None:
    """The accumulation loops take a law's kernel by number (``WearLaw.kernel_id``), so numba caches them
    on disk like every other kernel: with the kernel as a function argument they compiled again in every
    process (≈ 7 s each). ``law_kernel(kernel_id, …)`` is the law's own kernel, element for element."""
    from numba.core.caching import NullCache

    from backend.physics.wear import loadcase, patch, slipfield

    law = laws.get_wear_law(name)
    assert laws.LAW_KERNELS[law.kernel_id] is law.kernel
    rng = np.random.default_rng(7)
    p, dens, slide, area = (rng.uniform(0.0, 1e9, 12), rng.uniform(0.0, 1e6, 12), rng.uniform(0.0, 0.5, 12),
                            np.full(12, 1e-7))
    params = law.with_rolling_speed(10.0)
    assert np.array_equal(laws.law_kernel(law.kernel_id, p, dens, slide, area, params),
                          law.kernel(p, dens, slide, area, params))
    if law.patch_total:
        assert laws.law_patch_rate(law.kernel_id, 250.0, params) == law.patch_rate(250.0, params) > 0.0
    for f in (patch.strip_depths, slipfield.accumulate_slip_field, loadcase._accumulate_energy):
        if getattr(f, "_cache", None) is not None:  # None under NUMBA_DISABLE_JIT (plain functions)
            assert not isinstance(f._cache, NullCache), f.py_func.__name__


def test_a_law_with_a_kernel_the_loops_do_not_know_is_refused() -> None:
    law = laws.get_wear_law("usfd")
    foreign = laws.WearLaw("mine", laws.pearce_sherratt_patch_rate, law.params, "nowhere")
    with pytest.raises(ValueError, match="'mine': its kernel .* must be one of the compiled law kernels"):
        _ = foreign.kernel_id
    # an element law given the Pearce–Sherratt patch rate would lose its patch wear in the loops
    mixed = laws.WearLaw("mixed", laws.usfd_kernel, law.params, "nowhere", patch_rate=laws.pearce_sherratt_patch_rate)
    with pytest.raises(ValueError, match="'mixed'"):
        _ = mixed.kernel_id
