"""Contact geometry with yaw and several points per wheel: the flange lead, tables against the
online search, one physical point per table slot (S1002 / 60E1 at 1:40, 1435 / 1360 mm)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from backend.physics.contact.geometry import F_LAT_RAIL, F_VALID, NFIELD, wheel_rail_yaw_table
from backend.physics.contact.points import ContactGeometry

from .conftest import JIT_DISABLED, SHIFT_STEP

#: lateral range and yaw grid of the tables in these tests [m], [rad]
Y_MAX = 0.008
YAW_MAX = 0.02
YAW_STEP = 0.0025


@pytest.fixture(scope="module")
def geometry_pair(track_s1002_60e1):
    table = ContactGeometry(track_s1002_60e1, method="table", y_max=Y_MAX, step=SHIFT_STEP, yaw_max=YAW_MAX,
                            yaw_step=YAW_STEP)
    online = ContactGeometry(track_s1002_60e1, method="online", y_max=Y_MAX, yaw_max=YAW_MAX)
    return table, online


@pytest.mark.parametrize("psi", [0.005, 0.01, 0.02])
def test_flange_lead_small_angle_estimate(track_s1002_60e1, psi):
    """Flange contact (δ > 1.1 rad at y = 7 mm) of a yawed wheelset leads the axle plane by
    x ≈ r tan δ ψ (Wickens, Fundamentals of Rail Vehicle Dynamics; Shabana, Zaazaa & Sugiyama,
    Railroad Vehicle Dynamics): 6.5 / 13 / 26 mm at 5 / 10 / 20 mrad. Tolerance 1.5 %: the exact
    lowest-point relation x = r tan δ sin ψ cos ψ cos θ (sin θ = x / r) differs from the estimate
    by < 0.2 % here, the rest allows the mismatch of the wheel slope (finite differences) and the
    smoothed rail tangent at the located point (≤ 0.8 % observed). Odd in ψ; the left wheel at
    (−y, −ψ) mirrors the right (exact)."""
    geo = ContactGeometry(track_s1002_60e1, method="online", y_max=0.01, yaw_max=0.02)
    for y, min_angle in ((7e-3, 1.1), (0.0, 0.0)):
        d = geo.touching("right", y, psi)
        k = int(np.argmax(d["contact_angle"]))
        assert d["contact_angle"][k] > min_angle
        est = d["rolling_radius"][k] * math.tan(d["contact_angle"][k]) * psi
        assert d["lead"][k] == pytest.approx(est, rel=0.015)
        back = geo.touching("right", y, -psi)
        assert back["lead"][int(np.argmax(back["contact_angle"]))] == pytest.approx(-d["lead"][k], abs=1e-12)
        mirror = geo.touching("left", -y, -psi)
        assert mirror["lead"][int(np.argmax(mirror["contact_angle"]))] == pytest.approx(d["lead"][k], abs=1e-12)
    # the flange point leads when the nose is yawed towards the flanging rail
    assert geo.touching("right", 7e-3, psi)["lead"].max() > 0.9 * 0.47 * math.tan(1.2) * psi


def test_table_nodes_equal_online_search(geometry_pair):
    """At the table nodes the table returns the online search's points exactly (same search)."""
    table, online = geometry_pair
    t = table.tables["right"]
    for j in (0, t.yaw.size // 3, t.yaw.size - 1):
        for i in range(0, t.y.size, max(1, t.y.size // 9)):
            a = table.points("right", t.y[i], t.yaw[j])
            b = online.points("right", t.y[i], t.yaw[j])
            for name in ("gap", "rolling_radius", "contact_angle", "lateral_rail", "lead"):
                assert np.allclose(a[name], b[name], rtol=1e-12, atol=1e-15), (name, t.y[i], t.yaw[j])


@pytest.mark.skipif(JIT_DISABLED, reason="hundreds of interpreted searches")
def test_table_agrees_with_online_search_between_nodes(geometry_pair):
    """Bilinear (y, ψ) tables against the online search at 600 random (y, ψ) per wheel, for every
    point within 50 µm of the lowest (the points that can carry load): ≥ 98 % are in the table
    (the rest appear or vanish inside a cell: a gap minimum is born or merges between nodes).
    99 % of the matched points agree within gap 5 µm, rolling radius 0.1 mm, contact angle 10 mrad
    and lead 0.2 mm (the fully valid cells: observed at 0.1 mm × 2.5 mrad 1.3 µm, 0.03 mm, 4.3 mrad,
    0.06 mm; the gap's yaw dependence is quadratic at the flange, so its error scales with the yaw
    step²); all within 50 µm, 0.5 mm, 50 mrad and 0.5 mm (cells where the point exists at only some
    corners, whose values are blended over those corners)."""
    table, online = geometry_pair
    rng = np.random.default_rng(20)
    total = 0
    names = ("gap", "rolling_radius", "contact_angle", "lead")
    errors: list[list[float]] = []
    for side in ("right", "left"):
        for _ in range(600):
            y = rng.uniform(-Y_MAX, Y_MAX)
            psi = rng.uniform(-YAW_MAX, YAW_MAX)
            a = table.points(side, y, psi)
            b = online.points(side, y, psi)
            for j in np.nonzero(b["gap"] <= b["gap"].min() + 5e-5)[0]:
                total += 1
                d = np.abs(a["lateral_rail"] - b["lateral_rail"][j])
                if d.size == 0 or d.min() > 5e-4:
                    continue
                k = int(np.argmin(d))
                errors.append([abs(a[name][k] - b[name][j]) for name in names])
    err = np.array(errors)
    assert len(err) >= 0.98 * total
    tight = np.array([5e-6, 1e-4, 0.01, 2e-4])
    loose = np.array([5e-5, 5e-4, 0.05, 5e-4])
    assert np.all(np.percentile(err, 99, axis=0) <= tight), dict(zip(names, np.percentile(err, 99, axis=0), strict=True))
    assert np.all(err.max(axis=0) <= loose), dict(zip(names, err.max(axis=0), strict=True))


def test_each_slot_is_one_physical_point(track_s1002_60e1):
    """Distinct contact points never share a slot within a grid cell: where a slot is valid at the
    four corners of a cell its rail position moves by at most max_jump between neighbouring corners,
    so the bilinear interpolation cannot blend the tread point with the flange point."""
    max_jump = 1e-3
    t = wheel_rail_yaw_table(track_s1002_60e1, "right", y_max=Y_MAX, step=SHIFT_STEP * 2, yaw_max=0.01,
                             yaw_step=0.005, max_jump=max_jump)
    v = t.points[..., F_VALID] > 0.5
    u = t.points[..., F_LAT_RAIL]
    both_y = v[:, 1:] & v[:, :-1]
    both_psi = v[1:] & v[:-1]
    assert np.all(np.abs(np.diff(u, axis=1))[both_y] <= max_jump + 1e-12)
    assert np.all(np.abs(np.diff(u, axis=0))[both_psi] <= max_jump + 1e-12)
    # two-point contact (tread + flange root) exists in the range and holds two slots
    assert np.max(np.sum(v, axis=2)) >= 2
    assert t.points.shape[3] == NFIELD


def test_profiles_that_never_touch_name_wheel_rail_side_and_range(s1002, rail_60e1):
    """A narrow wheel (S1002 cut at 90 mm from the flange back) leaves the rail head at y <= -14 mm:
    the yaw table refuses with a NoContactError (a ContactInputError) naming the side, wheel, rail,
    the yaw and the y range without contact; the online interface says the same for one (y, ψ)."""
    from backend.physics.contact import ContactInputError, NoContactError
    from backend.physics.contact.geometry import WheelsetTrack
    from backend.physics.profiles import Profile

    from .conftest import GRID_SPACING

    keep = s1002.lateral < 0.09
    narrow = Profile("wheel", s1002.lateral[keep], s1002.height[keep], {"source": "narrow"})
    track = WheelsetTrack(narrow, narrow, rail_60e1, rail_60e1, grid_spacing=GRID_SPACING)
    with pytest.raises(NoContactError) as err:
        wheel_rail_yaw_table(track, "right", y_max=0.02, step=1e-3, yaw_max=0.01, yaw_step=0.01)
    msg = str(err.value)
    assert "right wheel 'narrow' on rail" in msg and "do not touch" in msg and "yaw" in msg
    assert "for y in [-20.00, -14.00] mm" in msg
    assert isinstance(err.value, ContactInputError)
    online = ContactGeometry(track, method="online", y_max=0.02, yaw_max=0.01)
    with pytest.raises(NoContactError, match=r"right wheel 'narrow' .* do not touch at y = -20\.000 mm"):
        online.points("right", -0.02, 0.0)


def test_nan_profile_names_the_side(s1002, rail_60e1):
    """A profile with NaN points (Profile itself refuses them; any profile-like object reaches the
    contact code): ContactInputError naming the side, both profiles and the first bad index."""
    from types import SimpleNamespace

    from backend.physics.contact import ContactInputError
    from backend.physics.contact.geometry import WheelsetTrack

    h = s1002.height.copy()
    h[5] = np.nan
    bad = SimpleNamespace(kind="wheel", lateral=s1002.lateral, height=h, source="nan-wheel")
    with pytest.raises(ContactInputError, match=r"left side \(wheel 'nan-wheel'.*1 non-finite .*index 5"):
        WheelsetTrack(bad, s1002, rail_60e1, rail_60e1)


def test_yaw_and_shift_beyond_the_table_are_refused(geometry_pair):
    """Yaw or y outside the table (and NaN) give a ContactInputError naming wheel, rail, side and the
    range, for both methods (one interface, one range); the compiled kernel itself clamps."""
    from backend.physics.contact import ContactInputError

    for geo in geometry_pair:
        with pytest.raises(ContactInputError, match=r"left wheel .* on rail .*yaw = 30\.000 mrad is outside the "
                                                    r"range \[-20\.000, 20\.000\] mrad"):
            geo.points("left", 0.0, 0.03)
        with pytest.raises(ContactInputError, match=r"right wheel .*y = 9\.000 mm is outside"):
            geo.points("right", 0.009, 0.0)
        with pytest.raises(ContactInputError, match="must be finite"):
            geo.points("right", math.nan, 0.0)
    table = geometry_pair[0].tables["right"]
    with pytest.raises(ContactInputError, match=r"yaw = -25\.000 mrad is outside the table's range"):
        table.interpolate(0.0, -0.025)
    with pytest.raises(ContactInputError, match="roll and rail motion need method='online'"):
        geometry_pair[0].points("right", 0.0, 0.0, roll=0.001)


@pytest.mark.skipif(JIT_DISABLED, reason="the interpreted fixture table steps 0.5 mm in y")
def test_two_point_ranges_s1002_uic60(rigid_table):
    """Manchester benchmark configuration (Shackleton & Iwnicki, VSD 46 (2008): S1002 on UIC60 at 1:40,
    gauge 1435, flange back 1360, r0 460 mm; the generated S1002 and 60E1 equal the benchmark's profile
    files, backend/physics/profiles/data/README.md). The shifts where one wheel touches at two points at
    once (both gaps <= 10 µm) on this model: |y| <= 0.45 mm (two tread points on the rail crown, at rail
    lateral ≈ −0.3 and +10.4 mm) and y ≈ 4.95–5.0 mm (tread δ ≈ 0.13 with the flange root δ ≈ 0.30, just
    before the contact runs up the root); beyond, single-point flange contact (δ ≈ 1.2 from ≈ 6.3 mm on
    the reference-height table). The paper's own two-point figure could not be checked here; these bands
    are asserted to ±0.1 mm as a regression of the geometry."""
    from backend.physics.contact.geometry import F_ANGLE, F_GAP

    t = rigid_table
    two = []
    for i, y in enumerate(t.y):
        p = t.right[i][(t.right[i, :, F_VALID] > 0.5) & (t.right[i, :, F_GAP] <= 1e-5)]
        if t.valid[i] and p.shape[0] >= 2:
            two.append((float(y), float(p[:, F_ANGLE].min()), float(p[:, F_ANGLE].max())))
    ys = np.array([v[0] for v in two])
    centre = ys[np.abs(ys) < 2e-3]
    root = ys[ys > 2e-3]
    assert centre.size and np.max(np.abs(centre)) == pytest.approx(4.5e-4, abs=1e-4)
    assert root.size and root.min() == pytest.approx(4.95e-3, abs=1e-4) and root.max() <= 5.1e-3
    for y, dmin, dmax in two:
        if y > 2e-3:
            assert dmin < 0.2 and 0.25 < dmax < 0.35


def test_search_and_tables_name_wheel_rail_side_and_range_for_bad_yaw_or_nan(track_s1002_60e1):
    """NaN and yaw beyond the lowest-point search's ±100 mrad (geometry.YAW_LIMIT) at every entry of the
    contact geometry: a ContactInputError naming the side, wheel and rail profiles and the accepted range."""
    from backend.physics.contact import ContactInputError
    from backend.physics.contact.geometry import rigid_contact_table, wheel_rail_table

    track = track_s1002_60e1
    with pytest.raises(ContactInputError, match=r"y \(WheelsetTrack\.search, right wheel 'S1002' on rail '60E1'\) "
                                                r"must be finite; got nan"):
        track.search("right", y=math.nan)
    with pytest.raises(ContactInputError, match=r"left wheel 'S1002' on rail '60E1': yaw = 200\.000 mrad is outside "
                                                r"the range \[-100\.0, 100\.0\] mrad"):
        track.search("left", yaw=0.2)
    with pytest.raises(ContactInputError, match=r"right wheel 'S1002' on rail '60E1': yaw = -150\.000 mrad is outside"):
        wheel_rail_table(track, "right", y_max=0.002, step=1e-3, yaw=-0.15)
    with pytest.raises(ContactInputError, match=r"left wheel 'S1002' on rail '60E1' and right wheel 'S1002' on rail "
                                                r"'60E1': yaw must be finite; got nan"):
        rigid_contact_table(track, y_max=0.002, step=1e-3, yaw=math.nan)
    with pytest.raises(ContactInputError, match=r"left wheel 'S1002' on rail '60E1': yaw_max must be in \(0, 100\]"):
        wheel_rail_yaw_table(track, "left", y_max=0.002, step=1e-3, yaw_max=0.2, yaw_step=0.1)


def _kernel_rows(track, side, ys, psi):
    """The lowest-point kernel itself at the side's local ψ (no table cache, no mirror)."""
    from backend.physics.contact import geometry as G

    sd = track._sides[side]
    s = 1.0 if side == "right" else -1.0
    grid = np.ascontiguousarray(s * ys[::-1] if s < 0 else ys) + 0.0
    res = np.zeros((grid.size, 3 * NFIELD))
    nres = np.zeros(grid.size, dtype=np.int64)
    G._wheel_table_kernel(grid, s * psi, sd.wheel.lateral, sd.wheel.height, sd.wheel.curvature, sd.rail.lateral,
                          sd.rail.height, sd.rail.angle, sd.rail.curvature, sd.geo, 3, 2e-3, 5e-5, res, nres)
    raw = res.reshape(grid.size, 3, NFIELD)
    if s < 0:
        raw, nres = raw[::-1].copy(), nres[::-1]
        raw[:, :, G.F_Y_TRACK] *= -1.0
    return raw, nres


@pytest.mark.parametrize("wheel", ["S1002", "heavy-haul worn"])
def test_negative_yaw_rows_are_the_mirrored_search(s1002, rail_60e1, wheel):
    """The tables search only |ψ|: at zero roll and the reference axle height the wheelset at −ψ is the
    mirror image of the one at +ψ in the longitudinal direction (a surface of revolution on a prismatic
    rail), so every point is the same but for the sign of its longitudinal position and lead. The
    mirrored rows must equal the kernel's own search at −ψ exactly, on both sides, for the standard wheel
    and for the measured worn heavy-haul wheel (tests/data/README.md), whose flange touches at the
    larger yaws."""
    from pathlib import Path

    from backend.physics.contact import geometry as G
    from backend.physics.profiles import read_profile

    w = s1002 if wheel == "S1002" else read_profile(Path(__file__).resolve().parents[2] / "data" / "measured"
                                                    / "worn_high_mileage.prw")
    track = G.WheelsetTrack(w, w, rail_60e1, rail_60e1, gauge=1.435, measuring_depth=0.014, inclination="1:40",
                            flange_back=1.360, wheel_radius=0.365)
    ys = G._shift_grid(0.012 if JIT_DISABLED else 0.02, 1e-3 if JIT_DISABLED else 2e-4)
    for side in ("left", "right"):
        for psi in (0.005, 0.04):
            for signed in (psi, -psi):
                raw, nres = G._raw_wheel_table(track, side, ys, signed, 3, 2e-3, 5e-5)
                ref, nref = _kernel_rows(track, side, ys, signed)
                assert np.array_equal(nres, nref), (side, signed)
                assert np.array_equal(raw, ref), (side, signed, np.abs(raw - ref).max(axis=(0, 1)))
                if signed < 0:  # the flange leads the other way
                    k = nres > 0
                    assert np.abs(raw[k, 0, G.F_LEAD]).max() > 0.0


def test_yaw_table_searches_each_absolute_yaw_once(s1002, rail_60e1, monkeypatch):
    """A (y, ψ) table over ±ψ_max runs the lowest-point kernel once per |ψ| row: 5 of the 9 rows of
    ±20 mrad at 5 mrad (the others are the mirrored searches of the test above)."""
    from backend.physics.contact import geometry as G

    track = G.WheelsetTrack(s1002, s1002, rail_60e1, rail_60e1, gauge=1.435, measuring_depth=0.014,
                            inclination="1:40", flange_back=1.360, wheel_radius=0.365)
    calls: list[float] = []
    kernel = G._wheel_table_kernel

    def counted(grid, psi_local, *args):
        calls.append(psi_local)
        return kernel(grid, psi_local, *args)

    monkeypatch.setattr(G, "_wheel_table_kernel", counted)
    G._RAW_TABLES.clear()
    wheel_rail_yaw_table(track, "right", y_max=Y_MAX, step=SHIFT_STEP, yaw_max=0.02, yaw_step=0.005)
    assert sorted(calls) == pytest.approx([0.0, 0.005, 0.01, 0.015, 0.02], abs=1e-15)


def test_augmented_mirror_rows_equal_their_own_augmentation(s1002, rail_60e1):
    """The solver's augmented fields (Hertz constants, Kalker coefficients, the lever arm √(r² − lead²))
    of a −ψ row are copied from its +ψ partner with the lead negated (profile_contact.augment_table).
    They must equal the row's own augmentation exactly, with the lead of the −ψ row, on the one-slot
    table (mirrored rows) and on the branch table (whose slots need not mirror: computed)."""
    from backend.physics.solver import layout as L
    from backend.physics.solver import profile_contact as PC

    a = PC.TrackAssembly(y_max=0.012 if JIT_DISABLED else 0.03, step=1e-3 if JIT_DISABLED else 2e-4)
    from backend.physics.contact import geometry as G

    track = G.WheelsetTrack(s1002, s1002, rail_60e1, rail_60e1, gauge=a.gauge, measuring_depth=a.measuring_depth,
                            inclination=a.inclination, flange_back=a.flange_back, wheel_radius=a.wheel_radius)
    t = PC.yaw_table(track, "right", a, s1002, rail_60e1)
    for pts in (PC.lowest_point(t.points), PC.branch_points(t, track, a.max_jump)):
        mirrored = PC.augment_table(t, 2.1e11, 0.28, pts)
        own = PC.augment_table(None, 2.1e11, 0.28, pts)  # no yaw grid: every row computed
        assert np.array_equal(mirrored, own)
        j = int(np.argmin(t.yaw))
        assert t.yaw[j] < 0 and np.abs(mirrored[j, ..., L.T_LEAD]).max() > 0.0
