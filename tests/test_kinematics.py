"""Objectivity of the Green-Lagrange kinematics (docs/model.md, "Objective strain") and its small-strain limit (the rate
forms: test_rate_kinematics.py).

* a deformed state turned rigidly by θ = 10⁴ rad has the same E, S and free energy to 1e-12;
* the internal forces of an arbitrary deformed state carry no net torque Σ (X + u) × f about
  the origin (to round-off), where the linear strain's carry a second-order one;
* for displacement gradients of 1e-8 both kinematics give the same forces to 1e-7;
* the readable formulas (kinematics.py) agree with the compiled kernel's.
"""

import numpy as np
import pytest
from dolfinx import mesh
from mpi4py import MPI

from fenics_barring import kinematics, material
from fenics_barring.solver import FastForce, MaterialState
from tests.blocks import cover_of


@pytest.fixture(scope="module")
def covers():
    """An irregular 7 mm × 3 mm block of triangles 0.2 m from the origin (serial)."""
    msh = mesh.create_rectangle(MPI.COMM_SELF, [np.array([-3.5e-3, 0.203]), np.array([3.5e-3, 0.210])], [9, 5],
                                diagonal=mesh.DiagonalType.crossed)
    x = msh.geometry.x
    x[:, :2] += np.random.default_rng(3).uniform(-1e-4, 1e-4, (x.shape[0], 2)) * np.sin(
        np.pi * (x[:, :1] + 3.5e-3) / 7e-3)  # interior and top/bottom nodes jiggle, the ends stay straight
    return {kind: cover_of(msh, kind) for kind in kinematics.KINDS}


def deformed(X, amplitude=2e-4, seed=5):
    """A smooth large deformation (gradients of a few %) plus a rotation of 0.2 rad about the block's centre."""
    rng = np.random.default_rng(seed)
    k = rng.uniform(200, 900, (2, 2))
    u = amplitude * np.column_stack([np.sin(k[0, 0] * X[:, 0]) * np.cos(k[0, 1] * X[:, 1]),
                                     np.cos(k[1, 0] * X[:, 0] + k[1, 1] * X[:, 1])])
    a = 0.2
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    centre = X.mean(axis=0)
    return (X + u - centre) @ R.T + centre - X


def evaluate(cover, u):
    """Forces (n, 2), state and free energy (J/m) of the displacement u (no Prony history)."""
    state = MaterialState.zeros(cover.spaces.n_cells, cover.prony)
    f, _ = FastForce(cover)(u.ravel(), state, 0.0)
    return f.reshape(-1, 2).copy(), state, state.free_energy(cover.prony, cover.area)


def test_a_rigid_rotation_of_a_deformed_state_changes_nothing(covers):
    cover = covers["green-lagrange"]
    X = cover.X
    u = deformed(X)
    th = 1.0e4
    Q = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    centre = X.mean(axis=0)  # about the block's centre: the displacements stay of the block's size
    u_rot = (X + u - centre) @ Q.T + centre - X
    f, s, psi = evaluate(cover, u)
    f_r, s_r, psi_r = evaluate(cover, u_rot)
    assert np.abs(s.eps).max() > 1e-2
    np.testing.assert_allclose(s_r.eps, s.eps, rtol=0, atol=1e-12 * np.abs(s.eps).max())
    S = material.stress(*material.split(s.eps), s.h, s.v, cover.prony)
    S_r = material.stress(*material.split(s_r.eps), s_r.h, s_r.v, cover.prony)
    np.testing.assert_allclose(S_r, S, rtol=0, atol=1e-12 * np.abs(S).max())
    assert psi_r == pytest.approx(psi, rel=1e-12)
    # the nodal forces turn with the body (P → Q P)
    np.testing.assert_allclose(f_r, f @ Q.T, rtol=0, atol=1e-11 * np.abs(f).max())
    # the linear strain is not invariant: the same rotation changes it at first order in |H|
    lin, lin_r = evaluate(covers["linear"], u)[1], evaluate(covers["linear"], u_rot)[1]
    assert np.abs(lin_r.eps - lin.eps).max() > 1e-3 * np.abs(lin.eps).max()


def torque(X, u, f):
    """Σ (X + u) × f about the origin (N m/m) and the scale Σ |X + u| |f|."""
    x = X + u
    return float(np.sum(x[:, 0] * f[:, 1] - x[:, 1] * f[:, 0])), float(np.sum(np.linalg.norm(x, axis=1)
                                                                             * np.linalg.norm(f, axis=1)))


def test_internal_forces_carry_no_net_torque(covers):
    X = covers["linear"].X
    u = deformed(X, amplitude=5e-5)
    tq, scale = torque(X, u, evaluate(covers["green-lagrange"], u)[0])
    assert abs(tq) < 1e-13 * scale
    tq_lin, scale_lin = torque(X, u, evaluate(covers["linear"], u)[0])
    assert abs(tq_lin) > 1e-5 * scale_lin  # second order in |H| ≈ 1e-2, not round-off


def test_both_kinematics_agree_for_small_gradients(covers):
    X = covers["linear"].X
    u = np.column_stack([np.sin(900 * X[:, 0]) * np.cos(700 * X[:, 1]), np.cos(400 * X[:, 0] + 800 * X[:, 1])])
    u *= 1e-8 / 900  # gradients ≈ 1e-8
    H = kinematics.cell_gradients(covers["linear"].cell_nodes, covers["linear"].cell_geo, u)
    assert 3e-9 < np.abs(H).max() < 3e-8
    f_gl, f_lin = evaluate(covers["green-lagrange"], u)[0], evaluate(covers["linear"], u)[0]
    assert np.abs(f_gl - f_lin).max() < 1e-7 * np.abs(f_lin).max()


@pytest.mark.parametrize("kind", kinematics.KINDS)
def test_readable_formulas_match_the_kernel(covers, kind):
    """kinematics.strain (a rate form: rate_increment from H = 0) / first_piola / cell_gradients against the
    compiled kernel's strain, frame and forces."""
    cover = covers[kind]
    u = deformed(cover.X, amplitude=5e-5)
    f, state, _ = evaluate(cover, u)
    H = kinematics.cell_gradients(cover.cell_nodes, cover.cell_geo, u)
    frame = None
    if kinematics.is_rate(kind):
        start = np.zeros_like(state.frame)
        start[:, 0] = 1.0
        E, frame = kinematics.rate_increment(np.zeros_like(H), H, start, kind)
        np.testing.assert_allclose(state.frame, frame, rtol=0, atol=1e-15)
        np.testing.assert_allclose(state.Hp, H, rtol=0, atol=1e-15)
    else:
        E = kinematics.strain(H, kind)
    np.testing.assert_allclose(state.eps, E, rtol=0, atol=1e-14 * np.abs(E).max())
    S = material.stress(*material.split(E), state.h, state.v, cover.prony)[:, [0, 1, 3]]
    P = kinematics.first_piola(H, S, kind, frame)
    grad = np.stack([cover.cell_geo[:, 0:3], cover.cell_geo[:, 3:6]], axis=2)  # A ∇N_a
    f_ref = np.zeros_like(f)
    np.add.at(f_ref, cover.cell_nodes.astype(np.int64), np.einsum("cij,caj->cai", P, grad))
    np.testing.assert_allclose(f, f_ref, rtol=0, atol=1e-12 * np.abs(f).max())


def test_cauchy_stress_of_a_rotated_stretch():
    """F = Q U with U = diag(1.01, 0.99): σ = Q (U S U / J) Qᵀ; linear kinematics returns S itself."""
    a = 0.4
    Q = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    U = np.diag([1.01, 0.99])
    H = (Q @ U - np.eye(2))[None]
    S4 = np.array([[3e6, -1e6, 5e5, 0.0]])
    sig = kinematics.cauchy(H, S4, "green-lagrange")[0]
    expected = Q @ (U @ np.diag([3e6, -1e6]) @ U) @ Q.T / np.linalg.det(U)
    np.testing.assert_allclose([sig[0], sig[1], sig[3]], [expected[0, 0], expected[1, 1], expected[0, 1]],
                               rtol=1e-14, atol=1e-8)
    assert sig[2] == pytest.approx(5e5 / np.linalg.det(U), rel=1e-14)
    np.testing.assert_array_equal(kinematics.cauchy(H, S4, "linear"), S4)
    # a rate form: S4 is the corotated Kirchhoff stress, σ = Q_b τ̂ Q_bᵀ / J with Q_b the frame's rotation
    b = 0.7
    Qb = np.array([[np.cos(b), -np.sin(b)], [np.sin(b), np.cos(b)]])
    expected = Qb @ np.array([[3e6, 0.0], [0.0, -1e6]]) @ Qb.T / np.linalg.det(U)
    for kind in kinematics.RATE_KINDS:
        sig = kinematics.cauchy(H, S4, kind, np.array([[np.cos(b), np.sin(b)]]))[0]
        np.testing.assert_allclose([sig[0], sig[1], sig[3]], [expected[0, 0], expected[1, 1], expected[0, 1]],
                                   rtol=1e-14, atol=1e-8)
        assert sig[2] == pytest.approx(5e5 / np.linalg.det(U), rel=1e-14)


def test_the_polar_frame_is_the_rotation_of_the_polar_decomposition():
    """F = Q U (U symmetric positive definite): the polar frame is Q's (cos a, sin a), whatever U."""
    a = 0.4
    U = np.array([[1.03, 0.02], [0.02, 0.97]])
    F = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]) @ U
    np.testing.assert_allclose(kinematics.polar_frame((F - np.eye(2))[None])[0], [np.cos(a), np.sin(a)],
                               rtol=0, atol=1e-15)
