"""V1 patch test, V3 lumped mass and rigid motion, and the fast path against the dolfinx oracle,
with every kinematics (linear, Green-Lagrange and the rate forms Jaumann and Green-Naghdi)."""

from types import SimpleNamespace

import numpy as np
import pytest
from dolfinx import mesh
from mpi4py import MPI

from fenics_barring import kernels, kinematics
from fenics_barring.forms import StrainOperator, lumped_mass
from fenics_barring.solver import FastForce, MaterialState, ReferenceForce
from tests.blocks import cover_of

RHO = 9000.0


@pytest.fixture(scope="module")
def block():
    """A 7 mm × 3 mm block of distorted triangles, with its operators."""
    msh = mesh.create_rectangle(MPI.COMM_WORLD, [np.array([0.0, 0.0]), np.array([7e-3, 3e-3])], [9, 5],
                                diagonal=mesh.DiagonalType.crossed)
    x = msh.geometry.x
    inner = (x[:, 0] > 1e-9) & (x[:, 0] < 7e-3 - 1e-9) & (x[:, 1] > 1e-9) & (x[:, 1] < 3e-3 - 1e-9)
    rng = np.random.default_rng(1)
    x[inner, :2] += rng.uniform(-1.5e-4, 1.5e-4, (inner.sum(), 2))
    covers = {kind: cover_of(msh, kind) for kind in kinematics.KINDS}
    sp, prony = covers["linear"].spaces, covers["linear"].prony
    X = sp.node_coordinates()
    boundary = ~((X[:, 0] > 1e-9) & (X[:, 0] < 7e-3 - 1e-9) & (X[:, 1] > 1e-9) & (X[:, 1] < 3e-3 - 1e-9))
    return SimpleNamespace(sp=sp, covers=covers, cover=covers["linear"], X=X, boundary=boundary, prony=prony)


def test_lumped_mass_sums_to_density_times_area(block):
    m = lumped_mass(block.sp, RHO)
    total = MPI.COMM_WORLD.allreduce(m[: block.sp.n_owned].sum(), op=MPI.SUM)
    assert total == pytest.approx(RHO * 7e-3 * 3e-3, rel=1e-13)
    assert block.cover.area.sum() == pytest.approx(7e-3 * 3e-3, rel=1e-13)


@pytest.mark.parametrize("kind", kinematics.KINDS)
def test_patch_linear_field_gives_exact_strain_and_zero_interior_force(block, kind):
    """A linear field: the exact constant strain of the kinematics in every cell, no interior force."""
    A = np.array([[2e-3, -1e-3], [3e-3, -4e-4]])
    u = block.X @ A.T + np.array([1e-5, -2e-5])
    B = StrainOperator(block.sp)
    Bu = np.zeros(3 * block.sp.n_cells)
    for r in range(Bu.size):
        sl = slice(B.indptr[r], B.indptr[r + 1])
        Bu[r] = B.data[sl] @ u.ravel()[B.indices[sl]]
    strain = Bu.reshape(-1, 3) / block.cover.area[:, None]
    exact = np.array([A[0, 0], A[1, 1], A[0, 1] + A[1, 0]])
    np.testing.assert_allclose(strain, np.broadcast_to(exact, strain.shape), rtol=0, atol=1e-15)
    if kinematics.is_rate(kind):  # one step of the path from H = 0 (its formula: test_rate_kinematics.py)
        de = kinematics.rate_increment(np.zeros((1, 2, 2)), A[None], np.array([[1.0, 0.0]]), kind)[0][0]
        E = np.array([[de[0], de[2]], [de[2], de[1]]])
    else:
        E = 0.5 * (A + A.T) + (0.5 * A.T @ A if kind == "green-lagrange" else 0.0)
    for Force in (FastForce, ReferenceForce):
        state = MaterialState.zeros(block.sp.n_cells, block.prony)
        f, _ = Force(block.covers[kind])(u.ravel(), state, 0.0)
        f = f.reshape(-1, 2)
        fscale = np.abs(f).max()
        assert fscale > 0
        assert np.abs(f[~block.boundary]).max() < 1e-11 * fscale
        np.testing.assert_allclose(state.eps, np.broadcast_to([E[0, 0], E[1, 1], E[0, 1]], state.eps.shape),
                                   rtol=0, atol=1e-15)


def test_rigid_motion_gives_zero_internal_force(block):
    """A rigid rotation by θ and translation of the lab positions leaves no body-frame strain."""
    theta = 1234.5678
    c, s = np.cos(theta), np.sin(theta)
    x = block.X @ np.array([[c, -s], [s, c]]).T
    u = np.zeros_like(x)
    kernels.body_displacement(x, block.X, c, s, u)
    assert np.abs(u).max() < 1e-17
    # an infinitesimal rotation plus a translation is in the null space of B
    du = 1e-6 * np.column_stack([-block.X[:, 1], block.X[:, 0]]) + np.array([3e-6, -1e-6])
    state = MaterialState.zeros(block.sp.n_cells, block.prony)
    f, _ = FastForce(block.cover)(du.ravel(), state, 0.0)
    # compared with a stretch of the same displacement magnitude (strain 3e-6 / 7e-3)
    stretch = (3e-6 / 7e-3) * block.X
    ref = FastForce(block.cover)(stretch.ravel(), MaterialState.zeros(block.sp.n_cells, block.prony), 0.0)[0]
    assert np.abs(f).max() < 1e-12 * np.abs(ref).max()


def test_finite_rigid_rotation_leaves_no_green_lagrange_strain(block):
    """u = (R(α) - I) X for α = 0.3 rad: Green-Lagrange strain and forces vanish to round-off,
    while the linear strain sees -(1 - cos α) ≈ 4.5 % of spurious compression."""
    a = 0.3
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    u = block.X @ (R - np.eye(2)).T
    for kind, expected in (("green-lagrange", 0.0), ("linear", np.cos(a) - 1.0)):
        state = MaterialState.zeros(block.sp.n_cells, block.prony)
        f, _ = FastForce(block.covers[kind])(u.ravel(), state, 0.0)
        np.testing.assert_allclose(state.eps[:, :2], expected, rtol=0, atol=1e-14)  # |H| ≈ 0.3
        if kind == "green-lagrange":
            stretch = FastForce(block.cover)((1e-3 * block.X).ravel(),
                                             MaterialState.zeros(block.sp.n_cells, block.prony), 0.0)[0]
            assert np.abs(f).max() < 1e-11 * np.abs(stretch).max()


@pytest.mark.parametrize("kind", kinematics.KINDS)
def test_fast_path_equals_reference_with_prony_history(block, kind):
    """Same forces and dissipation over 30 steps of a random strain history with all 10 terms."""
    rng = np.random.default_rng(7)
    fast, ref = FastForce(block.covers[kind]), ReferenceForce(block.covers[kind])
    s_fast = MaterialState.zeros(block.sp.n_cells, block.prony)
    s_ref = MaterialState.zeros(block.sp.n_cells, block.prony)
    dt = 5e-7
    u = np.zeros_like(block.X)
    for n in range(30):
        u += rng.normal(0, 2e-7, u.shape)
        f1, d1 = fast(u.ravel(), s_fast, dt if n else 0.0)
        f2, d2 = ref(u.ravel(), s_ref, dt if n else 0.0)
        assert np.abs(f1 - f2).max() <= 1e-12 * np.abs(f2).max()
        if n:
            assert d1 == pytest.approx(d2, rel=1e-12)
    np.testing.assert_allclose(s_fast.h, s_ref.h, rtol=0, atol=1e-12 * np.abs(s_ref.h).max())
