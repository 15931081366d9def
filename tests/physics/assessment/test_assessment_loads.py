"""Wheel unloading rate and axle lateral force on constructed loads (Zhou2023 §3.2–3.3, EN 14363)."""

import numpy as np
import pytest

from backend.physics.assessment import (
    AssessmentError,
    axle_lateral_force,
    axle_lateral_force_limit,
    lowpass,
    sliding_mean_over_distance,
    track_shift_force_2m,
    track_shift_force_limit,
    wheel_unloading_rate,
)


def test_unloading_rate_definition():
    """ΔP/P̄ with P̄ the mean wheel load of the axle and ΔP = P̄ − P_min (Zhou2023 §3.2, GB 5599-1985).

    P_L = 36 kN, P_R = 84 kN: P̄ = 60 kN, ΔP = 24 kN → 0.4 (either side unloaded).
    """
    rate = wheel_unloading_rate([36e3, 84e3, 60e3, 0.0], [84e3, 36e3, 60e3, 120e3])
    np.testing.assert_allclose(rate, [0.4, 0.4, 0.0, 1.0], atol=1e-12)


def test_unloading_rate_at_zhou_limit():
    """Unloading 0.6 (Zhou2023 limit) corresponds to P_min/P_max = 0.4/1.6 = 0.25."""
    assert wheel_unloading_rate([15e3], [60e3])[0] == pytest.approx(0.6, abs=1e-12)


def test_unloading_rate_static_reference_variant():
    """Static variant: ΔP = P_st − P_min, P̄ = P_st."""
    rate = wheel_unloading_rate([30e3], [90e3], static_wheel_load=60e3)
    assert rate[0] == pytest.approx(0.5, abs=1e-12)


def test_unloading_shape_errors():
    with pytest.raises(AssessmentError, match="shape"):
        wheel_unloading_rate([1.0, 2.0], [1.0])
    with pytest.raises(AssessmentError, match="static_wheel_load"):
        wheel_unloading_rate([1.0], [1.0], static_wheel_load=0.0)


def test_axle_lateral_force_limit_gb5599():
    """GB/T 5599-2019 (Zhou2023 §3.3): H ≤ 15 + P0/3 kN; P0 = 120 kN → 55 kN.

    Zhou2023 Table 2 car: P0 = (42.8 + 2·1.1 + 4·1.0) t · g / 4 = 120.17 kN → 55.06 kN.
    """
    assert axle_lateral_force_limit(120e3) == pytest.approx(55e3, rel=1e-12)
    p0 = (42.8 + 2 * 1.1 + 4 * 1.0) * 1e3 * 9.81 / 4
    assert axle_lateral_force_limit(p0) == pytest.approx(55.06e3, abs=5.0)


def test_prudhomme_limit():
    """EN 14363: (ΣY)_2m ≤ α(10 + P0/3) kN; P0 = 120 kN → 50 kN (α = 1, passenger), 42.5 kN (α = 0.85, freight)."""
    assert track_shift_force_limit(120e3) == pytest.approx(50e3, rel=1e-12)
    assert track_shift_force_limit(120e3, 0.85) == pytest.approx(42.5e3, rel=1e-12)
    with pytest.raises(AssessmentError, match="alpha"):
        track_shift_force_limit(120e3, 1.5)


def test_axle_load_in_wrong_unit_is_rejected():
    """P0 must be newtons: 120 (kN by mistake) is refused with a hint."""
    with pytest.raises(AssessmentError, match="newtons"):
        axle_lateral_force_limit(120.0)


def test_axle_lateral_force_sum():
    """H = Y_L + Y_R (track frame): flange force 60 kN on the left, tread force −15 kN on the right → 45 kN."""
    np.testing.assert_allclose(axle_lateral_force([60e3], [-15e3]), [45e3])


def test_sliding_mean_of_linear_signal_is_exact():
    """Centred trapezoidal mean of a linear y(s) equals y(s) (non-uniform spacing)."""
    rng = np.random.default_rng(3)
    s = np.cumsum(rng.uniform(0.01, 0.05, 600))
    y = 3.0 * s + 2.0
    m = sliding_mean_over_distance(y, s, 2.0)
    ok = ~np.isnan(m)
    assert ok.sum() > 400
    np.testing.assert_allclose(m[ok], y[ok], rtol=1e-12)
    assert np.isnan(m[0]) and np.isnan(m[-1])  # incomplete windows


def test_track_shift_2m_mean_of_short_and_long_pulses():
    """EN 14363 2 m mean: a 1 m pulse of 60 kN averages to 30 kN; a 4 m pulse keeps its 60 kN."""
    s = np.arange(0.0, 20.0, 0.01)
    short = np.where((s >= 8.0) & (s < 9.0), 60e3, 0.0)
    long_ = np.where((s >= 8.0) & (s < 12.0), 60e3, 0.0)
    assert np.nanmax(track_shift_force_2m(short, s)) == pytest.approx(30e3, rel=0.01)
    assert np.nanmax(track_shift_force_2m(long_, s)) == pytest.approx(60e3, rel=1e-9)


def test_sliding_mean_needs_motion():
    with pytest.raises(AssessmentError, match="increasing"):
        sliding_mean_over_distance([1.0, 2.0, 3.0], [0.0, 0.0, 1.0])


def test_lowpass_attenuates_a_spike_in_the_last_sample_as_one_inside():
    """EN 14363:2016 filters wheel-rail forces at 20 Hz so that single-sample spikes do not decide a
    criterion. A one-sample drop of 60 kN from 63.8 kN (as a contact-point jump gives) at the record's
    last sample is attenuated like the same drop in the middle, within 25 %; an odd extension of
    the record (scipy's default) would keep the raw 3.8 kN at the end."""
    fs = 476.19
    p = np.full(4000, 63.8e3)
    mid, end = p.copy(), p.copy()
    mid[2000] -= 60e3
    end[-1] -= 60e3
    drop_mid = 63.8e3 - lowpass(mid, fs, 20.0)[2000]
    drop_end = 63.8e3 - lowpass(end, fs, 20.0)[-1]
    assert drop_mid < 10e3  # the filter removes most of a one-sample spike
    assert drop_end == pytest.approx(drop_mid, rel=0.25)


def test_lowpass_passes_below_and_blocks_above_cutoff():
    """20 Hz zero-phase Butterworth: 2 Hz kept within 0.1 %, 200 Hz attenuated by > 99.9 %, no phase shift."""
    fs = 2000.0
    t = np.arange(8000) / fs
    low = np.sin(2 * np.pi * 2.0 * t)
    high = np.sin(2 * np.pi * 200.0 * t)
    out = lowpass(low + high, fs, 20.0)
    inner = slice(1000, -1000)
    assert np.max(np.abs(out - low)[inner]) < 1e-3
    with pytest.raises(AssessmentError, match="sample_rate"):
        lowpass(low, 0.0)
