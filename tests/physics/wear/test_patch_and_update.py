"""Patch distribution, accumulation onto profiles, smoothing, profile update, volume balance."""

import numpy as np
import pytest

from backend.physics.wear import curves
from backend.physics.wear.laws import WEAR_LAW_NAMES, pearce_sherratt_rate
from backend.physics.wear.loadcase import ContactSeries, ContactSeriesError, compute_load_case_wear
from backend.physics.wear.patch import energy_patch_elements, fastsim_patch_elements, node_widths, wear_number
from backend.physics.wear.update import apply_depth, depth_area, smooth_depth, volume_balance

N_SAMPLES = 20


def _channels(n=N_SAMPLES, creep=1.0):
    """Tread contact of a 60 kN wheel, Tγ = 5 kN·1e-3 + 12 kN·3e-3 = 41 N when creep = 1."""
    c = np.full(n, 1.0)
    return {
        "lateral_wheel": 0.070 * c, "lateral_rail": 0.0 * c, "normal_force": 60e3 * c,
        "semi_axis_a": 6e-3 * c, "semi_axis_b": 4e-3 * c,
        "creepage_longitudinal": 1e-3 * creep * c, "creepage_lateral": 3e-3 * creep * c, "spin": 0.1 * creep * c,
        "force_longitudinal": -5e3 * creep * c, "force_lateral": -12e3 * creep * c,
    }


def _series(creep=1.0, side="left"):
    return ContactSeries.from_channels(_channels(creep=creep), axle=1, side=side, speed=np.full(N_SAMPLES, 10.0),
                                       distance_step=np.full(N_SAMPLES, 0.5))


def test_energy_flow_density_integrates_to_wear_number():
    """Ding2022 eq. (5): Σ Ė_d/V dA over the patch equals Tγ; Ė_d ∝ p (Hertz)."""
    y, dy, dx, shape, dens, _ = energy_patch_elements(6e-3, 4e-3, 41.0, 1e-3, 3e-3, 0.1, 10.0, 12, 16)
    area = np.repeat(dx, 12) * dy
    assert np.sum(dens * area) == pytest.approx(41.0, rel=1e-12)
    ratio = dens[shape > 0] / shape[shape > 0]
    assert np.ptp(ratio) / ratio.mean() < 1e-12


def test_strip_profile_is_hertzian_parabola():
    """Hertz strip load ∝ (1 − y²/b²): the Pearce–Sherratt wear across the patch follows it
    (Ding2022 eq. 5-6 with a k_Z uniform over the patch) within 3 % of the peak."""
    from backend.physics.wear.laws import get_wear_law
    from backend.physics.wear.patch import strip_depths

    law = get_wear_law("pearce_sherratt")
    nx, ny = 40, 20
    y, dy, dx, shape, dens, slide = energy_patch_elements(6e-3, 4e-3, 41.0, 1e-3, 3e-3, 0.1, 10.0, nx, ny)
    depth, mass = strip_depths(law.kernel_id, law.with_rolling_speed(10.0), shape * 1e9, dens, slide, dx, dy, nx, ny, 7800.0)
    assert mass == pytest.approx(pearce_sherratt_rate(41.0) * np.pi * 1e-12 * 7800.0, rel=1e-12, abs=0)
    shape_y = 1 - (y / 4e-3) ** 2
    np.testing.assert_allclose(depth / depth.max(), shape_y / shape_y.max(), atol=0.03)


@pytest.mark.parametrize("law", WEAR_LAW_NAMES)
def test_zero_creepage_zero_wear(s1002, rail60, law):
    """Zero creepage (and hence zero creep force) → zero wear on wheel and rail, every law."""
    lc = compute_load_case_wear([_series(creep=0.0)], {(1, "left"): s1002}, {"left": rail60}, law)
    assert np.all(lc.wheel_depth_per_m[(1, "left")] == 0.0)
    assert np.all(lc.rail_depth_per_passage["left"] == 0.0)
    lc = compute_load_case_wear([_series(creep=1.0)], {(1, "left"): s1002}, {"left": rail60}, law)
    assert lc.wheel_depth_per_m[(1, "left")].max() > 0.0


def test_wheel_volume_from_law_and_circumference(s1002, rail60):
    """Pearce & Sherratt at Tγ = 41 N: f = 10.25 → π · 10.25e-12 m³/m; the deposited depth
    spread round 2π r (r = 0.365 m) integrates back to that volume within 1e-9 (relative)."""
    lc = compute_load_case_wear([_series()], {(1, "left"): s1002}, {"left": rail60}, "pearce_sherratt")
    assert wear_number(-5e3, -12e3, 1e-3, 3e-3) == pytest.approx(41.0)
    vol = lc.wheel_volume_per_m[(1, "left")]
    assert vol == pytest.approx(np.pi * 10.25e-12, rel=1e-12, abs=0)
    s = curves.arc_length(s1002.lateral, s1002.height)
    assert depth_area(s, lc.wheel_depth_per_m[(1, "left")]) * 2 * np.pi * 0.365 == pytest.approx(vol, rel=1e-9, abs=0)
    assert lc.undeposited_fraction == 0.0
    # the rail gets the same mass per passage: area per passage = mass / ρ (per metre)
    sr = curves.arc_length(rail60.lateral, rail60.height)
    assert depth_area(sr, lc.rail_depth_per_passage["left"]) == pytest.approx(lc.rail_area_per_passage["left"], rel=1e-9, abs=0)


def test_smoothing_preserves_area():
    """Area-preserving smoothing: ∫ depth ds unchanged to 1e-12, peak lowered, non-uniform grid."""
    rng = np.random.default_rng(1)
    s = np.cumsum(rng.uniform(0.1e-3, 0.5e-3, 400))
    d = np.zeros_like(s)
    d[150:160] = 1e-4
    d[300] = 5e-4
    sm = smooth_depth(s, d, 1e-3)
    assert depth_area(s, sm) == pytest.approx(depth_area(s, d), rel=1e-12)
    assert sm.max() < d.max()
    assert np.all(sm >= 0)
    # an edge peak is kept inside the profile too
    d2 = np.zeros_like(s)
    d2[0] = 1e-4
    assert depth_area(s, smooth_depth(s, d2, 2e-3)) == pytest.approx(depth_area(s, d2), rel=1e-12)


def test_removed_volume_equals_depth_integral(s1002, rail60):
    """Volume balance: the worn volume of the law equals the profile change (area
    between old and new profile × 2π r) within 1 % for a 0.1 mm maximum depth update."""
    lc = compute_load_case_wear([_series()], {(1, "left"): s1002}, {"left": rail60}, "pearce_sherratt")
    d = lc.wheel_depth_per_m[(1, "left")]
    dist = 1e-4 / d.max()  # metres run for a 0.1 mm peak
    upd = apply_depth(s1002, d * dist, smoothing_length=1e-3)
    err = volume_balance(lc.wheel_volume_per_m[(1, "left")] * dist, upd, 2 * np.pi * 0.365)
    assert err < 0.01
    assert upd.geometric_error < 0.01


def test_apply_depth_on_a_straight_line_is_exact():
    lat = np.linspace(0, 0.1, 201)
    hei = np.zeros_like(lat)
    d = np.where((lat > 0.04) & (lat < 0.06), 1e-4, 0.0)
    upd = apply_depth((lat, hei), d, smoothing_length=0.0)
    np.testing.assert_allclose(upd.profile.height, -d, atol=1e-15)
    assert upd.geometric_area == pytest.approx(depth_area(lat, d), rel=1e-12)


def _walled_wheel():
    """A wheel-like polyline [m] whose flange face is a vertical wall from 24.8 to 10 mm above the
    tread (lateral 8 mm, nodes 10 nm apart laterally, 0.2 mm in height): what repeated wear of a
    steep face leaves once its nodes have been made single-valued."""
    mm = 1e-3
    x = np.linspace(0.0, 5.0, 26)
    lat = list(x * mm)
    hei = list(np.sqrt(1.0 - ((x - 5.0) / 5.0) ** 2) * 28.0 * mm)
    for t in np.linspace(0.0, 1.0, 16)[1:]:
        lat.append((5.0 + 3.0 * t) * mm)
        hei.append((28.0 - 3.0 * t) * mm)
    for k, h in enumerate(np.arange(24.8, 9.99, -0.2)):
        lat.append(8.0 * mm + (k + 1) * 1e-8)
        hei.append(h * mm)
    for t in np.linspace(0.0, 1.0, 21)[1:]:
        lat.append((8.0 + 4.0 * t) * mm + 1e-6)
        hei.append((10.0 - 10.0 * t) * mm)
    for xx in np.arange(12.2, 40.01, 0.2):
        lat.append(xx * mm)
        hei.append(0.0)
    return np.array(lat), np.array(hei)


def test_wear_of_a_vertical_wall_moves_no_node_further_than_its_depth():
    """A worn vertical flange face (the wear deeper at 15 mm than at the wall's top, as a rail's
    gauge corner wears it) moves no node by more than the largest applied depth, keeps the worn
    area (within the 1e-3 of the pooled wall's 10 nm node spread) and stays single-valued. The
    update used to make the wall single-valued first and then rescale the depth to the worn area:
    the nodes that could still move took it all, 107 µm for a 18 µm depth (rescale ×155)."""
    lat, hei = _walled_wheel()
    assert curves.is_single_valued(lat)
    wall = (lat > 7.9e-3) & (lat < 8.1e-3)
    depth = np.where(wall, 20e-6 * np.exp(-0.5 * ((hei - 15e-3) / 2e-3) ** 2), 0.0)
    upd = apply_depth((lat, hei), depth, smoothing_length=1e-3)
    new_lat, new_hei = curves.as_arrays(upd.profile)
    move = np.hypot(new_lat - lat, new_hei - hei)
    assert curves.is_single_valued(new_lat)
    assert move.max() <= 1.001 * upd.depth.max(), (move.max(), upd.depth.max())
    assert upd.curvature_rescale == pytest.approx(1.0, abs=0.01)
    assert upd.geometric_error < 1e-3


def test_monotone_lateral_pools_an_overhang_by_height():
    """Isotonic regression of an overhanging run (Barlow et al. 1972): strictly increasing, the
    already increasing nodes untouched, and Σ lateral × height extent of the run kept (its area
    on a vertical face)."""
    hei = np.array([5.0, 4.0, 3.0, 2.0, 1.0, 0.0]) * 1e-3
    lat = np.array([0.0, 1.0, 0.6, 0.2, 2.0, 3.0]) * 1e-3  # nodes 2, 3 moved behind node 1
    out = curves.monotone_lateral(lat, hei, epsilon=1e-9)
    assert curves.is_single_valued(out)
    np.testing.assert_allclose(out[[0, 4, 5]], lat[[0, 4, 5]], atol=0.0)
    np.testing.assert_allclose(out[1:4], 0.6e-3, atol=2e-9)  # the run's mean (equal height extents)
    np.testing.assert_array_equal(curves.monotone_lateral(np.sort(lat), hei), np.sort(lat))


def test_node_widths_sum_to_length():
    s = np.array([0.0, 0.1, 0.3, 0.6, 1.0])
    assert node_widths(s).sum() == pytest.approx(1.0)


def test_contact_series_errors():
    ch = _channels()
    with pytest.raises(ContactSeriesError, match="side"):
        ContactSeries.from_channels(ch, axle=1, side="centre", speed=np.full(N_SAMPLES, 1.0), distance_step=0.1)
    bad = dict(ch)
    del bad["spin"]
    with pytest.raises(ContactSeriesError, match="'spin'"):
        ContactSeries.from_channels(bad, axle=1, side="left", speed=np.full(N_SAMPLES, 1.0), distance_step=0.1)
    bad = dict(ch, normal_force=np.ones(3))
    with pytest.raises(ContactSeriesError, match="normal_force"):
        ContactSeries.from_channels(bad, axle=1, side="left", speed=np.full(N_SAMPLES, 1.0), distance_step=0.1)
    with pytest.raises(ContactSeriesError, match="time_step"):
        ContactSeries.from_channels(ch, axle=1, side="left", speed=np.full(N_SAMPLES, 1.0))
    # aliases map the recorder's channel names onto ours
    renamed = {("N" if k == "normal_force" else k): v for k, v in ch.items()}
    s = ContactSeries.from_channels(renamed, axle=1, side="left", speed=np.full(N_SAMPLES, 2.0), time_step=0.01,
                                    aliases={"normal_force": "N"})
    assert s.distance_step[0] == pytest.approx(0.02)


def test_a_loaded_sample_beyond_the_creepage_bound_is_refused():
    """|ξ| ≤ 1 for a wheel that is neither driven nor braked (creepage = slip velocity over rolling speed;
    Johnson 1985, "Contact Mechanics", §8.1): the quasi-static spin excursion of model version 3 recorded
    a loaded yard sample at ξ = −2.3e5 with 3.1 kN of saturated creep force, whose Tγ of 1.7e9 N wore a
    wheel 29 mm in one pass. Such a sample (and a NaN) is refused with the wheel, the sample, its distance
    into the run and the value; the same value on an unloaded point (no force, no wear) is accepted."""
    ch = _channels()
    ch["creepage_longitudinal"] = ch["creepage_longitudinal"].copy()
    ch["creepage_longitudinal"][7] = -2.3e5
    with pytest.raises(ContactSeriesError, match=r"axle 1 left, sample 7 \(3\.5 m into the run\), contact 0 at "
                       r"60\.0 kN: longitudinal creepage -2\.3e\+05 is not physical"):
        ContactSeries.from_channels(ch, axle=1, side="left", speed=np.full(N_SAMPLES, 10.0), distance_step=0.5)
    ch = _channels()
    ch["creepage_lateral"] = ch["creepage_lateral"].copy()
    ch["creepage_lateral"][3] = np.nan
    with pytest.raises(ContactSeriesError, match="sample 3 .*lateral creepage nan"):
        ContactSeries.from_channels(ch, axle=2, side="right", speed=np.full(N_SAMPLES, 10.0), distance_step=0.5)
    ch["normal_force"] = ch["normal_force"].copy()
    ch["normal_force"][3] = 0.0
    ch["creepage_lateral"][5] = -1.0  # a locked wheel: on the bound
    s = ContactSeries.from_channels(ch, axle=2, side="right", speed=np.full(N_SAMPLES, 10.0), distance_step=0.5)
    assert s.n_contacts == 1
    # a loaded sample in the settling left out at the start (no distance, no wear) is not judged
    ch["creepage_lateral"][0] = 3.0
    steps = np.full(N_SAMPLES, 0.5)
    steps[0] = 0.0
    assert ContactSeries.from_channels(ch, axle=2, side="right", speed=np.full(N_SAMPLES, 10.0),
                                       distance_step=steps).n_contacts == 1


class _FakeFastsim:
    """Object shaped like the contact helper's FASTSIM result (1-D centres, 2-D fields)."""

    def __init__(self, nx=4, ny=3):
        self.x = np.linspace(-3e-3, 3e-3, nx)
        self.y = np.linspace(-2e-3, 2e-3, ny)
        self.pressure = np.full((ny, nx), 1e9)
        self.traction_x = np.full((ny, nx), 2e8)
        self.traction_y = np.full((ny, nx), 1e8)
        self.slip_x = np.full((ny, nx), 0.01)
        self.slip_y = np.full((ny, nx), 0.02)


def test_fastsim_adapter_frictional_power():
    """Ė_d/V = |τ·s|/V element by element (FASTSIM field, Kalker 1982)."""
    y, dy, dx, p, dens, slide = fastsim_patch_elements(_FakeFastsim(), rolling_speed=10.0)
    assert y.size == 3 and dx.size == 3
    np.testing.assert_allclose(dens, (2e8 * 0.01 + 1e8 * 0.02) / 10.0)
    np.testing.assert_allclose(slide, np.hypot(0.01, 0.02))
    assert dy == pytest.approx(2e-3)


def test_fastsim_distribution_through_callable(s1002, rail60):
    """distribution='fastsim' calls the given fastsim(...) with the documented signature."""
    calls = []

    def fake(a, b, n, xx, xy, sp, mu, g, nu, grid):
        calls.append((a, b, n, grid))
        return _FakeFastsim()

    lc = compute_load_case_wear([_series()], {(1, "left"): s1002}, {"left": rail60}, "usfd",
                                distribution="fastsim", fastsim=fake)
    assert len(calls) == N_SAMPLES and calls[0][3] == (12, 16)
    assert lc.wheel_depth_per_m[(1, "left")].max() > 0


def test_real_fastsim_frictional_power_in_full_slip():
    """With the contact package's FASTSIM (Kalker 1982) near full sliding (ξ = 2e-2, CONTACT's
    a = 8, b = 4 mm, N = 82 kN, μ = 0.3), Σ|τ·s| dA equals the creep power per unit speed
    |F_x ξ| within 3 % (the small adhesion zone at the leading edge dissipates nothing);
    zero creepage gives zero frictional power (and zero wear)."""
    from backend.physics.contact import fastsim

    r = fastsim(8e-3, 4e-3, 82e3, 2e-2, 0.0, 0.0, 0.3, 82e9, 0.28, grid=(30, 30))
    y, dy, dx, p, dens, slide = fastsim_patch_elements(r, rolling_speed=10.0)
    total = float(np.sum(dens * np.repeat(dx, 30) * dy))
    assert total == pytest.approx(abs(r.force_longitudinal * 2e-2), rel=0.03)
    assert np.max(p) == pytest.approx(1.5 * 82e3 / (np.pi * 8e-3 * 4e-3), rel=0.02)
    r0 = fastsim(8e-3, 4e-3, 82e3, 0.0, 0.0, 0.0, 0.3, 82e9, 0.28, grid=(30, 30))
    assert np.all(fastsim_patch_elements(r0, 10.0)[4] == 0.0)


@pytest.mark.parametrize("law", WEAR_LAW_NAMES)
def test_fastsim_distribution_zero_creepage_zero_wear(s1002, rail60, law):
    """distribution='fastsim' with the real FASTSIM: zero creepage → zero wear, every law."""
    for creep, positive in ((0.0, False), (1.0, True)):
        lc = compute_load_case_wear([_series(creep=creep)], {(1, "left"): s1002}, {"left": rail60}, law,
                                    distribution="fastsim", grid=(10, 10))
        assert (lc.wheel_depth_per_m[(1, "left")].max() > 0) == positive
