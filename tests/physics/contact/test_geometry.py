"""Wheelset–track contact geometry (Zhou2023 §2.3.1) on S1002 / 60E1 at 1:40, 1435 / 1360 mm."""

from __future__ import annotations

import math

import numpy as np
import pytest

from backend.physics.contact import ContactInputError, NoContactError
from backend.physics.contact.geometry import (
    F_GAP,
    F_LAT_RAIL,
    F_RADIUS,
    F_VALID,
    FIELD_NAMES,
    NFIELD,
    WheelsetTrack,
    _shift_grid,
    contact_search_kernel,
    parse_inclination,
    rigid_contact_table,
    wheel_rail_table,
    wheel_rail_table_interpolate,
)
from backend.physics.profiles import Profile

from .conftest import GRID_SPACING, SHIFT_STEP


def test_default_table_grid_has_at_least_300_shifts():
    """Issue contract: y over −15…+15 mm at ≤ 0.1 mm (≥ 300 shifts), exactly symmetric grid."""
    ys = _shift_grid(0.015, 1e-4)
    assert ys.size >= 300 and np.max(np.diff(ys)) <= 1e-4 + 1e-15
    assert np.array_equal(ys, -ys[::-1])


def test_mirror_symmetry_exact(rigid_table):
    """Symmetric pair: Δr(−y) = −Δr(y), left/right contact angles swap (mirror symmetry); exact to 1e-15 m."""
    t = rigid_table
    assert np.max(np.abs(t.delta_r + t.delta_r[::-1])) <= 1e-15
    assert np.array_equal(t.contact_angle_left, t.contact_angle_right[::-1])
    assert np.array_equal(t.roll, -t.roll[::-1])
    assert t.delta_r[t.y.size // 2] == 0.0


def test_delta_r_restoring_and_radius_near_nominal(rigid_table):
    """Δr > 0 for y > 0 (restoring; docs/nomenclature.md) and r(0) within 1 mm of r0 = 460 mm (tread datum)."""
    t = rigid_table
    pos = t.y > 0
    assert np.all(t.delta_r[pos] > 0)
    i0 = t.y.size // 2
    assert abs(t.rolling_radius_right[i0] - 0.46) < 1e-3


def test_contact_point_jump_near_centre(rigid_table):
    """S1002 / 60E1 at 1:40 (1435/1360): the contact point jumps on the rail head near y = 0 — a change
    of the rail contact position by more than 5 mm within |y| <= 2 mm (known S1002/UIC60 behaviour)."""
    t = rigid_table
    sel = np.abs(t.y) <= 2e-3 + 1e-12
    u = t.contact_lateral_rail_right[sel]
    assert np.max(np.abs(np.diff(u))) > 5e-3


def test_flange_contact_before_10_mm(rigid_table):
    """Flange contact (contact angle > 1 rad) is reached on the right wheel well before y = 10 mm
    (flangeway clearance ≈ (1435 − 1360 − 2·32.5)/2 = 5 mm plus the flange root), between 5 and 9 mm."""
    t = rigid_table
    over = np.nonzero(t.contact_angle_right > 1.0)[0]
    assert over.size > 0
    y_first = t.y[over[0]]
    assert 5e-3 < y_first < 9e-3
    # at the flange the rolling radius jumps by more than 10 mm
    assert t.rolling_radius_right[over[0]] - 0.46 > 0.01


def test_equivalent_conicity_in_known_range(rigid_table):
    """EN 15302 conicity of S1002/60E1 1:40 at 1435 mm, 3 mm amplitude: ≈ 0.15–0.2 (UIC 518 / EN 15302
    annex example range for new S1002 on UIC60 1:40); asserted within [0.1, 0.3]."""
    from backend.physics.contact import equivalent_conicity

    tg = equivalent_conicity(rigid_table.y, rigid_table.delta_r, 3e-3)
    assert 0.1 < tg < 0.3


def test_gauge_point_placed_at_half_gauge(track_s1002_60e1):
    """The right rail's gauge face at 14 mm below its top lies at Y = 717.5 mm (gauge 1435 mm); 1e-9 m."""
    lat, h, _, r_lat, r_h, _, _, geo = track_s1002_60e1.side_arrays("right")
    cos_t, sin_t = geo[3], geo[4]
    u = r_lat * cos_t + r_h * sin_t
    hh = -r_lat * sin_t + r_h * cos_t
    yy = geo[2] - u
    level = hh.max() - 0.014
    gauge_side = np.argmax(u)  # lowest gauge-side point
    # crossing of the level on the gauge side
    idx = np.nonzero(hh >= level)[0]
    j = idx[np.argmax(u[idx])]
    t = (level - hh[j]) / (hh[j + 1] - hh[j])
    y_gauge = yy[j] + t * (yy[j + 1] - yy[j])
    assert y_gauge == pytest.approx(0.7175, abs=1e-9)
    assert gauge_side >= 0


def test_wheel_rail_table_reference_and_interpolation(track_s1002_60e1):
    """docs/nomenclature.md: min gap(0) = 0 at the reference height; the compiled interpolation returns the
    node values at nodes (1e-12 rel) and is linear between nodes for continuing slots (1e-12); NaN y → none."""
    wt = wheel_rail_table(track_s1002_60e1, "right", y_max=0.012, step=SHIFT_STEP)
    header, data = wt.arrays
    i0 = wt.y.size // 2
    gaps0 = wt.points[i0, :, F_GAP][wt.points[i0, :, F_VALID] > 0.5]
    assert abs(gaps0.min()) < 1e-12
    out = np.zeros(wt.points.shape[1] * NFIELD)
    for i in (0, i0, wt.y.size - 1):
        n = wheel_rail_table_interpolate(header, data, wt.y[i], out)
        assert n == int(np.sum(wt.points[i, :, F_VALID] > 0.5))
        assert np.allclose(out.reshape(-1, NFIELD), wt.points[i], atol=1e-15, rtol=1e-12)
    # linear between two nodes where slot 0 is valid on both
    for i in range(wt.y.size - 1):
        if wt.points[i, 0, F_VALID] > 0.5 and wt.points[i + 1, 0, F_VALID] > 0.5:
            ym = 0.5 * (wt.y[i] + wt.y[i + 1])
            wheel_rail_table_interpolate(header, data, ym, out)
            expect = 0.5 * (wt.points[i, 0] + wt.points[i + 1, 0])
            assert np.allclose(out[:NFIELD], expect, rtol=1e-12, atol=1e-15)
            break
    assert wheel_rail_table_interpolate(header, data, math.nan, out) == 0
    assert len(FIELD_NAMES) == NFIELD == int(header[4])


def test_wheel_rail_table_mirror(track_s1002_60e1):
    """Symmetric pair: the left table at −y equals the right table at y (gap, radius, angle); exact."""
    r = wheel_rail_table(track_s1002_60e1, "right", y_max=0.01, step=SHIFT_STEP)
    lft = wheel_rail_table(track_s1002_60e1, "left", y_max=0.01, step=SHIFT_STEP)
    for f in (F_GAP, F_RADIUS, F_LAT_RAIL):
        assert np.array_equal(np.sort(r.points[:, :, f], axis=1), np.sort(lft.points[::-1, :, f], axis=1))


def test_online_search_consistency(track_s1002_60e1):
    """Online search (compiled): at the reference pose min gap = 0; lowering the wheel by z lowers the gap
    by z; moving the rail by d equals moving the wheelset by −d (relative kinematics); 1e-9 m."""
    tr = track_s1002_60e1
    r0 = tr.search("right")
    assert abs(r0["gap"].min()) < 1e-12
    r1 = tr.search("right", z=1e-4)
    assert r1["gap"].min() == pytest.approx(-1e-4, abs=1e-9)
    a = tr.search("right", y=2e-3)
    b = tr.search("right", rail_lateral=-2e-3)
    assert a["gap"].min() == pytest.approx(b["gap"].min(), abs=1e-9)
    assert a["rolling_radius"][np.argmin(a["gap"])] == pytest.approx(b["rolling_radius"][np.argmin(b["gap"])],
                                                                      abs=1e-9)
    left = tr.search("left", y=-2e-3)
    assert left["gap"].min() == pytest.approx(a["gap"].min(), abs=1e-15)
    # kernel-level call with flat arrays
    out = np.zeros(3 * NFIELD)
    n, gmin = contact_search_kernel(1.0, 2e-3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, *tr.side_arrays("right"), 3, 1e-3, 1e-7, out)
    assert n >= 1 and gmin == pytest.approx(a["gap"].min(), abs=1e-15)


def test_asymmetric_pair_runs(s1002, rail_60e1):
    """Left and right may differ: a worn-like right rail (crown lowered 0.5 mm by a cut) gives Δr(0) ≠ 0."""
    cut = rail_60e1.with_points(rail_60e1.lateral, np.minimum(rail_60e1.height, -0.0005))
    tr = WheelsetTrack(s1002, s1002, rail_60e1, cut, grid_spacing=GRID_SPACING)
    t = rigid_contact_table(tr, y_max=0.004, step=1e-3)
    assert np.all(np.isfinite(t.delta_r))
    assert t.delta_r[t.y.size // 2] != 0.0


@pytest.mark.parametrize("kwargs, err", [
    (dict(gauge=1.9), ContactInputError),
    (dict(gauge=float("nan")), ContactInputError),
    (dict(flange_back=1.44), ContactInputError),
    (dict(wheel_radius=-0.46), ContactInputError),
    (dict(inclination="1:abc"), ContactInputError),
    (dict(measuring_depth=0.1), ContactInputError),
])
def test_bad_assembly_raises(s1002, rail_60e1, kwargs, err):
    """Non-physical gauge, flange-back ≥ gauge, negative radius, unparsable inclination raise clear errors."""
    with pytest.raises(err):
        WheelsetTrack(s1002, s1002, rail_60e1, rail_60e1, grid_spacing=GRID_SPACING, **kwargs)


def test_profiles_that_do_not_touch(s1002, rail_60e1):
    """A wheel reduced to its flange (no tread over the rail head) does not touch the rail: NoContactError."""
    keep = s1002.lateral < 0.03
    flange_only = Profile("wheel", s1002.lateral[keep], s1002.height[keep], {"source": "flange-only"})
    with pytest.raises(NoContactError, match="do not touch|contact angle"):
        WheelsetTrack(flange_only, flange_only, rail_60e1, rail_60e1, grid_spacing=GRID_SPACING)
    with pytest.raises(ContactInputError):
        WheelsetTrack(rail_60e1, s1002, rail_60e1, rail_60e1)


def _ding2022_track(wheel, rail, flange_back=1.353):
    """The Ding2022 main-line assembly (examples/ding2022-line.toml): 1435 mm gauge measured 16 mm
    below the top, rails at 1:40."""
    return WheelsetTrack(wheel, wheel, rail, rail, gauge=1.435, measuring_depth=0.016, inclination="1:40",
                         flange_back=flange_back, grid_spacing=GRID_SPACING)


def test_a_hollow_worn_predicted_wheel_resting_on_its_flange_root_is_accepted(rail_60e1):
    """The LMA the mileage loop predicted at 71 714 km (tests/data/predicted/lma_71714km_axle4_left.whl:
    tread worn 4 mm deep, flange root unworn; Sh 31.95 mm, inside EN 15313's 36 mm) rests, centred
    on 60E1, on its flange root at 0.51 rad, 4.3 mm above its worn datum: a hollow-worn wheel's
    contact, accepted. The flange starts at EN 15313's Sd measuring height, 10 mm above the datum."""
    from pathlib import Path

    from backend.physics.contact.geometry import FLANGE_CONTACT_RISE, centred_contact_rise
    from backend.physics.profiles import read_profile

    path = Path(__file__).resolve().parents[2] / "data" / "predicted" / "lma_71714km_axle4_left.whl"
    worn = read_profile(path, kind="wheel")
    track = _ding2022_track(worn, rail_60e1)
    pt = track.search("left", y=0.0, max_points=3)
    i = int(np.argmin(pt["gap"]))
    assert pt["contact_angle"][i] == pytest.approx(0.51, abs=0.02)
    assert pt["lateral_wheel"][i] == pytest.approx(0.0477, abs=1e-3)  # the flange root, 22 mm inside the datum
    rise = centred_contact_rise(track._sides["left"].wheel, float(pt["lateral_wheel"][i]))
    assert rise == pytest.approx(4.3e-3, abs=0.2e-3) and rise < FLANGE_CONTACT_RISE == 0.010


@pytest.mark.parametrize(("flange_back", "angle", "rise_mm"), [
    (1.380, 1.09, 19.9),  # the flange face against the gauge face: no flangeway clearance
    (1.420, 0.23, 27.6),  # the flange tip on the rail head, at a shallow contact angle
])
def test_a_centred_wheelset_on_its_flange_is_refused_whatever_the_contact_angle(rail_60e1, flange_back, angle, rise_mm):
    """New LMA on 60E1 (1435 mm gauge) with a flange-back too wide for the gauge: the centred
    wheelset rests on its flange, 19.9 mm (face, 1.09 rad) or 27.6 mm (tip, 0.23 rad) above the
    datum, beyond EN 15313's Sd height of 10 mm: refused, with the height and the angle in the
    message. The Ding2022 assembly's 1353 mm rests it on the tread (0.025 rad)."""
    from backend.physics.profiles import standard_profile

    lma = standard_profile("LMA")
    with pytest.raises(NoContactError, match=rf"touches on its flange, {rise_mm:.1f} mm above the tread datum "
                                             rf"\(contact angle {angle:.2f} rad"):
        _ding2022_track(lma, rail_60e1, flange_back)
    pt = _ding2022_track(lma, rail_60e1).search("left", y=0.0, max_points=3)
    assert float(pt["contact_angle"][int(np.argmin(pt["gap"]))]) == pytest.approx(0.025, abs=0.005)


def test_search_rejects_nan(track_s1002_60e1):
    """NaN wheelset position in the Python search raises ContactInputError."""
    with pytest.raises(ContactInputError):
        track_s1002_60e1.search("right", y=math.nan)


def test_parse_inclination():
    """Rail inclination strings: 1:40 → 0.025, 1:20 → 0.05, none → 0."""
    assert parse_inclination("1:40") == 0.025
    assert parse_inclination("1:20") == 0.05
    assert parse_inclination("none") == 0.0


def test_yaw_zero_equals_y_only_table(track_s1002_60e1):
    """The yaw table at ψ = 0 holds the points of the y-only WheelRailTable (same search; slots may
    differ since the yaw table labels branches over (y, ψ)); exact."""
    from backend.physics.contact.geometry import wheel_rail_yaw_table

    yt = wheel_rail_yaw_table(track_s1002_60e1, "right", y_max=0.008, step=SHIFT_STEP, yaw_max=0.01,
                              yaw_step=0.005)
    wt = wheel_rail_table(track_s1002_60e1, "right", y_max=0.008, step=SHIFT_STEP)
    a = yt.points[yt.yaw.size // 2]
    for i in range(yt.y.size):
        pa = a[i][a[i, :, F_VALID] > 0.5]
        pb = wt.points[i][wt.points[i, :, F_VALID] > 0.5]
        assert np.array_equal(pa[np.argsort(pa[:, F_LAT_RAIL])], pb[np.argsort(pb[:, F_LAT_RAIL])])


def test_yaw_contact_lead(track_s1002_60e1):
    """Yawed wheelset (lowest-point method): the contact moves longitudinally by x ≈ r tan δ tan ψ relative
    to the wheel centre plane (classic contact-point lead, e.g. Iwnicki, Handbook of Railway Vehicle
    Dynamics, ch. 4); tread (y = 0) within 5 %, flange (δ > 1 rad) within 10 %; odd in ψ."""
    tr = track_s1002_60e1
    psi = 0.01
    for y, tol in ((0.0, 0.05), (7e-3, 0.10)):
        a = tr.search("right", y=y, yaw=psi)
        k = int(np.argmin(a["gap"]))
        x_rel = a["longitudinal_track"][k] + (0.68 + a["lateral_wheel"][k]) * math.sin(psi)
        pred = a["rolling_radius"][k] * math.tan(a["contact_angle"][k]) * math.tan(psi)
        assert x_rel == pytest.approx(pred, rel=tol)
        b = tr.search("right", y=y, yaw=-psi)
        kb = int(np.argmin(b["gap"]))
        assert b["longitudinal_track"][kb] == pytest.approx(-a["longitudinal_track"][k], abs=1e-12)
    # flange contact leads (x > 0 relative to the wheel) when the nose is yawed towards the right rail
    a = tr.search("right", y=7e-3, yaw=psi)
    assert a["longitudinal_track"][int(np.argmin(a["gap"]))] + (0.68 + a["lateral_wheel"][0]) * psi > 5e-3


def test_yaw_table_interpolation_and_mirror(track_s1002_60e1):
    """Compiled bilinear interpolation returns node values at nodes (1e-12 rel); the left wheel at (−y, −ψ)
    has the gaps of the right wheel at (y, ψ) (mirror symmetry, exact)."""
    from backend.physics.contact.geometry import wheel_rail_table_interpolate_yaw, wheel_rail_yaw_table

    yt = wheel_rail_yaw_table(track_s1002_60e1, "right", y_max=0.006, step=SHIFT_STEP * 2, yaw_max=0.01,
                              yaw_step=0.005)
    header, data = yt.arrays
    out = np.zeros(yt.points.shape[2] * NFIELD)
    for j in (0, 2, 4):
        for i in (0, yt.y.size // 2, yt.y.size - 1):
            n = wheel_rail_table_interpolate_yaw(header, data, yt.y[i], yt.yaw[j], out)
            assert n == int(np.sum(yt.points[j, i, :, F_VALID] > 0.5))
            assert np.allclose(out.reshape(-1, NFIELD), yt.points[j, i], rtol=1e-12, atol=1e-15)
    assert wheel_rail_table_interpolate_yaw(header, data, 0.0, math.nan, out) == 0
    r = track_s1002_60e1.search("right", y=3e-3, yaw=0.008)
    lft = track_s1002_60e1.search("left", y=-3e-3, yaw=-0.008)
    assert np.array_equal(np.sort(r["gap"]), np.sort(lft["gap"]))


def test_lift_off_chain_gives_zero_force(track_s1002_60e1):
    """Table → penetration → Hertz → creep force: a wheel above the rail (approach < gap) gets N = 0
    and zero creep forces from every law, not NaN (docs/nomenclature.md penetration rule)."""
    from backend.physics.contact import creep_forces_kernel, default_law_parameters, law_id
    from backend.physics.contact.hertz import (
        effective_modulus,
        hertz_ellipse_kernel,
        hertz_normal_force_kernel,
    )

    wt = wheel_rail_table(track_s1002_60e1, "right", y_max=0.004, step=SHIFT_STEP)
    header, data = wt.arrays
    out = np.zeros(wt.points.shape[1] * NFIELD)
    n = wheel_rail_table_interpolate(header, data, 1e-3, out)
    assert n >= 1
    e_star = effective_modulus(2.1e11, 0.28)
    for k in range(n):
        gap, a_sum, b_sum = out[k * NFIELD + F_GAP], out[k * NFIELD + 6], out[k * NFIELD + 7]
        penetration = -1e-4 - gap  # approach 0.1 mm upwards: lifted
        force = hertz_normal_force_kernel(penetration, a_sum, b_sum, e_star)
        assert force == 0.0
        a, b, _, _ = hertz_ellipse_kernel(force, a_sum, b_sum, e_star)
        for name in ("kalker_she", "fastsim", "polach"):
            f = creep_forces_kernel(law_id(name), force, a, b, 1e-3, 1e-3, 0.1, 0.3, 8e10, 0.28, 10.0,
                                    default_law_parameters(name))
            assert f == (0.0, 0.0, 0.0)


def test_wheel_running_off_the_rail_head_marks_rows_invalid(s1002, rail_60e1):
    """A narrow wheel (S1002 cut at 90 mm from the flange back) runs off the rail head at large |y|:
    those shifts are flagged invalid with NaN values (not an exception, not garbage); the central
    contiguous range stays valid and mirror-symmetric."""
    keep = s1002.lateral < 0.09
    narrow = Profile("wheel", s1002.lateral[keep], s1002.height[keep], {"source": "narrow"})
    t = rigid_contact_table(WheelsetTrack(narrow, narrow, rail_60e1, rail_60e1, grid_spacing=GRID_SPACING),
                            step=5e-4)
    assert t.valid[t.y.size // 2] and not t.valid.all()
    assert np.all(np.isnan(t.delta_r[~t.valid])) and np.all(np.isfinite(t.delta_r[t.valid]))
    assert np.array_equal(t.valid, t.valid[::-1])


def test_cli_null_rows_for_run_off(tmp_path, capsys):
    """CLI: rows where a wheel finds no contact print null values and n_contact 0."""
    import json

    from backend.cli import main
    from backend.physics.profiles import standard_profile

    w = standard_profile("S1002")
    keep = w.lateral < 0.09
    path = tmp_path / "narrow.txt"
    # plain two-column text in the S1002 file frame (mm; 0 at the datum, negative towards the flange)
    rows = "\n".join(f"{(x - 0.07) * 1e3:.6f} {h * 1e3:.6f}" for x, h in zip(w.lateral[keep], w.height[keep],
                                                                           strict=True))
    path.write_text(rows + "\n")
    rc = main(["contact", "--wheel", str(path), "--json", "--step", "1"])
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    nulls = [r for r in d["rows"] if r["delta_r_mm"] is None]
    assert nulls and all(r["n_contact_left"] == 0 and r["r_right_mm"] is None for r in nulls)
    assert d["rows"][15]["delta_r_mm"] == 0.0  # y = 0 still valid


def test_equilibrium_roll_both_wheels_touch(rigid_table):
    """Rigid wheelset on rigid rails: at the solved roll both wheels touch (lowest gap 0 on each side,
    within 0.1 µm — the sub-grid refinement's resolution at tread/flange switching), and the roll obeys
    the rigid-body relation φ ≈ −[(r_R + Z_R) − (r_L + Z_L)]/(Y_R − Y_L) (axle height above each contact
    point, Z = rail height at the contact; first order in φ) within 2 %."""
    t = rigid_table
    for arr in (t.left, t.right):
        gaps = np.where(arr[:, :, F_VALID] > 0.5, arr[:, :, F_GAP], np.inf).min(axis=1)
        assert np.all(np.abs(gaps[t.valid]) < 1e-7)
    from backend.physics.contact.geometry import F_Y_TRACK, F_Z_TRACK

    sel = (np.abs(t.y) > 1e-3) & (np.abs(t.y) < 4e-3)
    k_r = np.argmin(np.where(t.right[:, :, F_VALID] > 0.5, t.right[:, :, F_GAP], np.inf), axis=1)
    k_l = np.argmin(np.where(t.left[:, :, F_VALID] > 0.5, t.left[:, :, F_GAP], np.inf), axis=1)
    idx = np.arange(t.y.size)
    lever = t.right[idx, k_r, F_Y_TRACK] - t.left[idx, k_l, F_Y_TRACK]
    lift = (t.right[idx, k_r, F_RADIUS] + t.right[idx, k_r, F_Z_TRACK]) - (
        t.left[idx, k_l, F_RADIUS] + t.left[idx, k_l, F_Z_TRACK])
    assert np.allclose(t.roll[sel], -lift[sel] / lever[sel], rtol=0.02)
    assert np.all(t.roll[t.y > 1e-3] < 0)


def test_a_kept_raw_table_is_the_mirrored_search_to_the_bit(track_s1002_60e1):
    """The raw per-wheel tables are kept by (wheel, rail, local frame, grid, ψ) and the left side
    at (y, ψ) is served from the right side's search at (−y, −ψ): the same wheel on the same rail
    in the other direction of travel. Each node is searched on its own, so the kept table equals
    a fresh search of that side exactly, and the mirrored call adds no entry."""
    from backend.physics.contact import geometry as G

    tr = track_s1002_60e1
    ys = _shift_grid(0.015, SHIFT_STEP)
    fresh = {}
    for side in ("left", "right"):
        for psi in (0.0, 0.012):
            G._RAW_TABLES.clear()
            fresh[side, psi] = G._raw_wheel_table(tr, side, ys, psi, 3, 2e-3, 1e-7)
    G._RAW_TABLES.clear()
    G._raw_wheel_table(tr, "right", ys, -0.012, 3, 2e-3, 1e-7)
    assert len(G._RAW_TABLES) == 1
    raw, n = G._raw_wheel_table(tr, "left", ys, 0.012, 3, 2e-3, 1e-7)
    assert len(G._RAW_TABLES) == 1  # served from the right side's search at −ψ
    np.testing.assert_array_equal(raw, fresh["left", 0.012][0])
    np.testing.assert_array_equal(n, fresh["left", 0.012][1])
    assert n.sum() > ys.size  # more than one point per node somewhere: not a trivial table
    for side in ("left", "right"):
        raw, n = G._raw_wheel_table(tr, side, ys, 0.0, 3, 2e-3, 1e-7)
        np.testing.assert_array_equal(raw, fresh[side, 0.0][0])
        raw[...] = np.nan  # the caller's copy: the kept table is not changed through it
    np.testing.assert_array_equal(G._raw_wheel_table(tr, "left", ys, 0.0, 3, 2e-3, 1e-7)[0], fresh["left", 0.0][0])
