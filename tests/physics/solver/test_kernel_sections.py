"""The right-hand side by concept (:mod:`backend.physics.solver.kernel`): each section on its own,
through its checked entry, against the whole right-hand side and against the laws it applies."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from backend.physics.profiles import standard_profile
from backend.physics.scenario import load_scenario
from backend.physics.solver import kernel
from backend.physics.solver import layout as L
from backend.physics.solver import simulation as S
from backend.physics.solver.engine import accelerations, static_state
from backend.physics.solver.kernel import checked
from backend.physics.solver.line_samples import straight_line
from backend.physics.solver.profile_contact import TrackAssembly, profile_contact
from backend.physics.vehicle import parameter_set
from backend.physics.vehicle.consist import build_train

ROOT = Path(__file__).resolve().parents[3]
SCENARIO = ROOT / "examples" / "zhou2023-yard.toml"
V = 6.94  # m/s (25 km/h)


def _one(p):
    return p[0] if isinstance(p, (list, tuple)) else p


def _model(n_cars):
    p = parameter_set("Zhou2023")
    w = _one(standard_profile("S1002"))
    r = _one(standard_profile("60E1"))
    contact, index = profile_contact([(w, w)] * (4 * n_cars), r, r, TrackAssembly(wheel_radius=p.wheel_radius))
    return build_train(p, n_cars, table_index=index), contact


@pytest.fixture(scope="module")
def yard():
    model, contact = _model(1)
    line, _ = S._line(load_scenario(SCENARIO), 14.0, False, "none", None, 0)
    return model, contact, line


@pytest.fixture(scope="module")
def two_cars():
    model, contact = _model(2)
    return model, contact, straight_line(400.0, ds=0.1)


def _perturbed(model, q, seed):
    """A state near ``q`` with every body displaced and moving (all springs and dampers loaded)."""
    rng = np.random.default_rng(seed)
    q = q.copy()
    qd = np.zeros_like(q)
    nbd = 6 * model.n_bodies
    q[:nbd] += rng.normal(0.0, 1e-3, nbd) * np.tile([1, 1, 0.5, 1, 1, 1], model.n_bodies)
    qd[:nbd] += rng.normal(0.0, 0.02, nbd)
    return q, qd


def test_sections_sum_to_the_right_hand_side_in_the_yard_curve(yard):
    """The sections, each called alone, add up over the masses to the compiled right-hand side
    (one car on the R 65 m S-curve of the yard example, 40 m in, every body displaced and moving):
    equal to 1e-9 of the largest acceleration (only the order of the floating-point sums differs)."""
    model, contact, line = yard
    q0 = static_state(model, contact, line, 40.0, V)
    q, qd = _perturbed(model, q0, 1)
    loads = checked.section_loads(model, contact, line, q, qd, 40.0, V, 0.1)
    whole = accelerations(model, contact, line, q, qd, 40.0, V, 0.1)
    parts = checked.accelerations_from(model, contact, loads)
    assert np.abs(whole).max() > 1.0
    np.testing.assert_allclose(parts, whole, rtol=0.0, atol=1e-9 * np.abs(whole).max())
    # the contact section carries the wheel loads: on each wheelset it holds up the body above it
    for name in ("suspension", "contact", "inertial"):
        assert np.abs(loads[name]).max() > 1e3, name


def test_suspension_forces_are_internal_on_straight_track(two_cars):
    """Newton's third law: on straight, level track all frames are parallel, so the suspension's
    forces on all bodies sum to zero in x, y and z (the build has no ground connections), to 1e-9
    of the largest force, for any state."""
    model, contact, line = two_cars
    assert np.all(model.conn[:, L.C_A] >= 0)
    q0 = static_state(model, contact, line, 100.0, V)
    q, qd = _perturbed(model, q0, 2)
    f = checked.suspension_loads(model, line, q, qd, 100.0, V)
    nb = model.n_bodies
    forces = f[: 6 * nb].reshape(nb, 6)[:, :3]
    scale = np.abs(forces).max()
    assert scale > 1e3
    np.testing.assert_allclose(forces.sum(axis=0), 0.0, atol=1e-9 * scale)


@pytest.mark.parametrize("pull_mm", [-15.0, 5.0, 30.0])
def test_coupler_force_follows_its_characteristic(two_cars, pull_mm):
    """The coupler between two cars on straight track, the rear car moved back by ``pull_mm``:
    the recorded force is Zhou2023 eq. 24 at the elongation of the point-to-point distance (tension
    +, 1e-9 relative), pulling the rear car forward and the front car back by the same force."""
    model, _contact, line = two_cars
    assert model.cpl.shape[0] == 1
    q = np.zeros(model.n_dof)
    rear = int(model.car_body_index[1])
    q[6 * rear] = -pull_mm * 1e-3
    f, rec = checked.coupler_loads(model, line, q, np.zeros_like(q), 100.0, V)
    c = model.cpl[0]
    a, b = int(c[L.K_A]), int(c[L.K_B])
    xa = model.body[a, L.B_OFFSET] + c[L.K_PA] + q[6 * a]
    xb = model.body[b, L.B_OFFSET] + c[L.K_PB] + q[6 * b]
    assert abs(c[L.K_PA + 1] - c[L.K_PB + 1]) < 1e-12 and abs(c[L.K_PA + 2] - c[L.K_PB + 2]) < 1e-12
    expected = kernel.coupler_force(abs(xa - xb) - c[L.K_L0], c[L.K_DX0], c[L.K_X0], c[L.K_K1], c[L.K_K2])
    assert rec[0] == pytest.approx(expected, rel=1e-9, abs=1e-9)
    assert (rec[0] > 0.0) == (pull_mm > 0.0) or expected == 0.0
    assert f[6 * b] == pytest.approx(rec[0], rel=1e-9, abs=1e-9)
    assert f[6 * a] == pytest.approx(-rec[0], rel=1e-9, abs=1e-9)


def test_motor_attraction_and_lateral_restoring_force(yard):
    """Each motor at rest over straight level track: the air gap is the nominal gap, the vertical
    force on its two axles is the attraction characteristic at that gap, shared half and half; the
    axles shifted 2 mm sideways get −k_y · 2 mm in total (1e-9 relative)."""
    model, _contact, _ = yard
    line = straight_line(200.0, ds=0.1)
    q = np.zeros(model.n_dof)
    f, rec = checked.motor_loads(model, line, q, np.zeros_like(q), 50.0, V)
    shift = np.zeros_like(q)
    for w in range(model.ws.shape[0]):
        shift[6 * int(model.ws[w, L.W_BODY]) + 1] = 0.002
    f_shift, _ = checked.motor_loads(model, line, q + shift, np.zeros_like(q), 50.0, V)
    assert model.lim.shape[0] >= 1
    for il, row in enumerate(model.lim):
        gap = row[L.M_GAP0] + row[L.M_Z_REF]
        assert rec[il, L.RL_GAP] == pytest.approx(gap, rel=1e-12)
        fz = kernel.lim_attraction(gap, row, model.lim_tab[il])
        assert abs(fz) > 1e3
        assert rec[il, L.RL_FZ] == pytest.approx(fz, rel=1e-9)
        o1 = 6 * int(model.ws[int(row[L.M_W1]), L.W_BODY])
        o2 = 6 * int(model.ws[int(row[L.M_W2]), L.W_BODY])
        assert f[o1 + 2] == pytest.approx(0.5 * fz, rel=1e-9)
        assert f[o2 + 2] == pytest.approx(0.5 * fz, rel=1e-9)
        assert f_shift[o1 + 1] + f_shift[o2 + 1] == pytest.approx(-row[L.M_KY] * 0.002, rel=1e-9)


def test_contact_loads_balance_on_the_rails(two_cars):
    """Wheel–rail contact, action and reaction: at the static state on straight track the lateral
    and vertical contact forces on each wheelset equal, with opposite sign, the sum of those on its
    two lumped rail masses (1e-6 of the wheel load), and each wheel carries its static load (5 %)."""
    model, contact, line = two_cars
    q = static_state(model, contact, line, 100.0, V)
    f, rec = checked.contact_loads(model, contact, line, q, np.zeros_like(q), 100.0, V)
    assert rec["status"][0] == 0
    nbd = 6 * model.n_bodies
    p = float(np.mean(model.static_wheel_load))
    for w in range(model.ws.shape[0]):
        o = 6 * int(model.ws[w, L.W_BODY])
        rails = [nbd + 2 * (2 * w + side) for side in (0, 1)]
        assert f[o + 1] + sum(f[r] for r in rails) == pytest.approx(0.0, abs=1e-6 * p)
        assert f[o + 2] + sum(f[r + 1] for r in rails) == pytest.approx(0.0, abs=1e-6 * p)
    np.testing.assert_allclose(rec["wheel"][:, L.RW_P], model.static_wheel_load, rtol=0.05)


def test_checked_entries_name_a_bad_state(yard):
    """A state of the wrong length or with a non-finite entry is refused before the compiled code,
    naming the array and the degree of freedom."""
    model, contact, line = yard
    q = np.zeros(model.n_dof)
    with pytest.raises(ValueError, match=rf"q has shape \({model.n_dof - 1},\); the model has {model.n_dof}"):
        checked.suspension_loads(model, line, q[:-1], q, 40.0, V)
    bad = q.copy()
    o = 6 * int(model.ws[1, L.W_BODY])
    bad[o + 5] = np.nan
    with pytest.raises(ValueError, match=rf"qd\[{o + 5}\] \(body {o // 6} \(wheelset\) yaw\) is nan"):
        checked.contact_loads(model, contact, line, q, bad, 40.0, V)
    rail = 6 * model.n_bodies + 3
    bad = q.copy()
    bad[rail] = np.inf
    with pytest.raises(ValueError, match=r"rail under car 1 axle 1 right wheel, vertical\) is inf"):
        accelerations(model, contact, line, bad, q, 40.0, V)
    with pytest.raises(ValueError, match="running speed v = -1.0"):
        checked.motor_loads(model, line, q, q, 40.0, -1.0)
