"""The line samples of ``simulate`` are built once per line, irregularity and start, and rebuilt
when the line changes (a wear prediction runs the same load cases at every mileage step)."""

from pathlib import Path

import numpy as np
import pytest

from backend.physics.scenario import load_scenario
from backend.physics.solver import layout as L
from backend.physics.solver import simulation as sim
from backend.physics.track import line_by_name
from backend.physics.track.formats import write_line_csv

EXAMPLE = Path(__file__).resolve().parents[3] / "examples" / "zhou2023-yard.toml"


def _scenario(tmp_path, csv_text):
    (tmp_path / "line.csv").write_text(csv_text)
    toml = EXAMPLE.read_text().replace('name = "zhou2023-yard"\n\n[profiles]', 'file = "line.csv"\n\n[profiles]', 1)
    assert 'file = "line.csv"' in toml
    (tmp_path / "scenario.toml").write_text(toml)
    return load_scenario(tmp_path / "scenario.toml")


def test_samples_are_reused_and_an_edited_line_file_is_sampled_again(tmp_path):
    csv = write_line_csv(line_by_name("zhou2023-yard"))
    sc = _scenario(tmp_path, csv)
    args = (20.0, False, "spectrum", "fra5", 3, 0.0)
    first, _ = sim._line_cached(sc, *args)
    again, _ = sim._line_cached(sc, *args)
    assert again is first
    assert not first.data.flags.writeable  # shared: nobody may write into it
    mirrored, _ = sim._line_cached(sc, 20.0, True, "spectrum", "fra5", 3, 0.0)
    other_seed, _ = sim._line_cached(sc, 20.0, False, "spectrum", "fra5", 4, 0.0)
    assert mirrored is not first and other_seed is not first
    assert not np.array_equal(other_seed.data, first.data)

    # the first curve's radius 65 -> 80 m: a new line, new samples with its curvature
    edited = csv.replace("30,70,curve,65,right", "30,70,curve,80,right")
    assert edited != csv
    sc2 = _scenario(tmp_path, edited)
    after, _ = sim._line_cached(sc2, *args)
    assert after is not first
    k = after.data[:, L.L_CURV]
    assert np.max(np.abs(k)) == pytest.approx(1 / 65.0, rel=1e-9)  # the left R 65 m is unchanged
    i = int(np.argmin(np.abs(after.s - 50.0)))
    assert abs(first.data[i, L.L_CURV]) == pytest.approx(1 / 65.0, rel=1e-9)
    assert abs(k[i]) == pytest.approx(1 / 80.0, rel=1e-9)


def test_the_irregularity_fades_in_at_the_runs_own_start(tmp_path):
    """The train starts from its static state on smooth rails: the irregularity fades in over the
    10 m ahead of the leading wheelset's start (``RAMP_LENGTH``), also for a run that starts
    mid-line (every wear load case). Zero before the start, half way at 5 m, full from 10 m."""
    sc = _scenario(tmp_path, write_line_csv(line_by_name("zhou2023-yard")))
    full, _ = sim._line_cached(sc, 20.0, False, "spectrum", "fra5", 3, None)
    mid, _ = sim._line_cached(sc, 20.0, False, "spectrum", "fra5", 3, 50.0)
    cols = [L.L_Y_LEFT, L.L_Z_LEFT, L.L_Y_RIGHT, L.L_Z_RIGHT]
    s = full.s
    assert np.max(np.abs(full.data[(s > 12.0) & (s < 48.0)][:, cols])) > 0  # the line start's run: full here
    assert np.all(mid.data[s < 50.0][:, cols] == 0.0)
    i = int(np.argmin(np.abs(s - 55.0)))
    assert mid.data[i, cols] == pytest.approx(0.5 * full.data[i, cols], rel=1e-9, abs=1e-15)
    after = s >= 60.0
    assert np.array_equal(mid.data[after][:, cols], full.data[after][:, cols])


def test_the_irregularity_is_the_tracks_not_the_trains(tmp_path):
    """One seed is one track: a 1-car train (wheelset span 14 m) and a 6-car one (99 m) see the same
    irregularity at every chainage of the line. The FFT synthesis draws one random phase per
    wavenumber of its sample, so a sample whose length followed the train would give the two trains
    two different tracks; the sample spans the line plus a fixed margin (``IRREGULARITY_MARGIN_M``). A train whose run-in exceeds the margin takes its next
    multiple, and so another realisation."""
    sc = _scenario(tmp_path, write_line_csv(line_by_name("zhou2023-yard")))
    one, _ = sim._line_cached(sc, 14.0, False, "spectrum", "fra5", 3, None)
    six, _ = sim._line_cached(sc, 99.0, False, "spectrum", "fra5", 3, None)
    cols = [L.L_Y_LEFT, L.L_Z_LEFT, L.L_Y_RIGHT, L.L_Z_RIGHT]
    on_line = (six.s >= one.s[0] - 1e-9) & (six.s <= one.s[-1] + 1e-9)
    i0 = int(np.argmin(np.abs(one.s - six.s[on_line][0])))
    a = one.data[i0:i0 + int(on_line.sum())][:, cols]
    b = six.data[on_line][:, cols]
    assert np.max(np.abs(a)) > 1e-4  # a real irregularity (FRA 5: millimetres)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-15)
    assert sim.irregularity_margin(14.0 + 15.0) == sim.IRREGULARITY_MARGIN_M
    assert sim.irregularity_margin(sim.IRREGULARITY_MARGIN_M + 1.0) == 2 * sim.IRREGULARITY_MARGIN_M


def test_a_gauge_peak_before_the_line_does_not_scale_the_track():
    """The generated gauge is held within its tolerance by one factor over the sample (track.tolerance);
    before the line's start no wheel runs on the irregularity (every run fades it in from its own
    start), so a peak there must not scale the track. FRA 5 seed 1 on the yard: the sample's worst
    gauge lies in the 150 m before the line (the whole-sample factor is 0.887); the run's factor is 1,
    and the sample from the line's start on is the unscaled synthesis."""
    from backend.physics.track import synthesize_rails
    from backend.physics.track.spectra import use_band
    from backend.physics.track.tolerance import default_gauge_tolerance, hold_gauge, section_tolerance_bands

    sc = load_scenario(EXAMPLE)
    line = sim.scenario_line(sc)
    a, b = line.sections[0].start_chainage, line.sections[-1].end_chainage
    m = sim.IRREGULARITY_MARGIN_M
    raw = synthesize_rails("fra5", length=b - a + 2 * m, spacing=0.25, seed=1, start_chainage=a - m,
                           band_m=use_band("fra5", sc.irregularity.band))
    _, whole = hold_gauge(raw, *section_tolerance_bands(line, raw.chainage, default_gauge_tolerance("fra5")))
    assert whole < 0.95
    samples, _ = sim._line_cached(sc, 14.0, False, "spectrum", "fra5", 1, None)
    assert samples.track["gauge_scale"] == 1.0
    s = np.arange(a + 20.0, b, 0.5)  # beyond the 10 m fade-in
    on = samples.data[np.searchsorted(samples.s, s - 1e-9)]
    c = raw.chainage
    t = raw.table  # vertical_left, vertical_right, lateral_left, lateral_right
    np.testing.assert_allclose(on[:, L.L_Y_LEFT], np.interp(s, c, t[2]), rtol=0, atol=1e-12)
    np.testing.assert_allclose(on[:, L.L_Y_RIGHT], np.interp(s, c, t[3]), rtol=0, atol=1e-12)


def test_the_irregularity_fades_out_beyond_the_line():
    """Beyond the line's end the samples add tangent track for the leading wheels to run out on
    until the last wheelset leaves the line; it is not the line's track, so the irregularity fades
    out over ``RAMP_LENGTH`` there (zero from 10 m on), as it fades in at a run's start, and the gauge
    hold counts the line only."""
    sc = load_scenario(EXAMPLE)
    line = sim.scenario_line(sc)
    end = line.sections[-1].end_chainage
    six, _ = sim._line_cached(sc, 99.0, False, "spectrum", "fra5", 4, None)
    cols = [L.L_Y_LEFT, L.L_Z_LEFT, L.L_Y_RIGHT, L.L_Z_RIGHT]
    s = six.s
    assert s[-1] > end + 90.0  # the 6-car train's run-out
    assert np.max(np.abs(six.data[(s > end - 20.0) & (s < end)][:, cols])) > 1e-4
    assert np.all(six.data[s >= end + sim.RAMP_LENGTH][:, cols] == 0.0)
    # seed 4's worst gauge lies beyond the line's end: the line's own track is not scaled for it
    assert six.track["gauge_scale"] == 1.0
