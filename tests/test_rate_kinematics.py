"""The rate forms (Jaumann, Green-Naghdi) against analytic and independent solutions.

* simple shear F = [[1, γ], [0, 1]] to γ = 2 in N steps, elastic: Jaumann τ_xy = μ sin γ,
  τ_xx = -τ_yy = μ(1 - cos γ); Green-Naghdi Dienes' (1979) solution (β = atan(γ/2)); both also
  checked against a fine ODE integration of the continuous rate law (scipy). The midpoint update
  converges at second order: the error is below 0.5/N² (in units of μ) at N = 200 and 800;
* a rigid rotation of a deformed state, in steps of 0.3 rad and to 60 rad, leaves ê (and so τ̂)
  unchanged to round-off and turns τ with the body; the internal forces carry no net torque;
* a closed deformation cycle (an idealised nip passage back to F = I): the total forms (Green-Lagrange,
  linear) return to zero stress, the rate forms keep a residual shear of order 1e-4 of the peak that
  converges, as the step count grows, to the continuous law's (ODE) nonzero value, and is of third
  order in the cycle's amplitude (measured; asserted: above second);
* for gradients of 1e-8 a step from zero gives the linear kinematics' forces to 1e-7;
* the fast kernel equals the reference path with the multi-rate update too (test_operators.py:
  without it), and a dt = 0 call is a step of the strain path;
* a checkpoint restart (same rank count) repeats the run bit for bit on both paths.
"""

import numpy as np
import pytest
from dolfinx import mesh
from mpi4py import MPI
from scipy.integrate import solve_ivp

from fenics_barring import checkpoint, config, kinematics, material
from fenics_barring.solver import FastForce, MaterialState, ReferenceForce, Solver
from tests.blocks import E0, NU, cover_of
from tests.test_kinematics import deformed, torque

RATE = kinematics.RATE_KINDS
EMPTY = np.zeros(0)
ELASTIC = material.Prony(G0=E0 / (2 * (1 + NU)), K0=E0 / (3 * (1 - 2 * NU)), g=EMPTY, tau_g=EMPTY, k=EMPTY,
                         tau_k=EMPTY)


def rotation(a):
    return np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])


def walk(path, kind, prony=ELASTIC):
    """Drive one point along the gradients path (N, 2, 2) from H = 0 with the readable twin; elastic.

    Returns the lab Kirchhoff stresses τ (N, 3) (xx, yy, xy) and the corotated strains ê (N, 3).
    """
    e, frame, H0 = np.zeros((1, 3)), np.array([[1.0, 0.0]]), np.zeros((1, 2, 2))
    taus, eps = [], []
    for H1 in path:
        de, frame = kinematics.rate_increment(H0, H1[None], frame, kind)
        e, H0 = e + de, H1[None]
        S = material.stress(*material.split(e), np.zeros((1, 0, 3)), np.zeros((1, 0)), prony)[:, [0, 1, 3]]
        taus.append(kinematics.rotate(S, frame)[0])
        eps.append(e[0])
    return np.array(taus), np.array(eps)


def lab_rate_ode(H_of, dH_of, kind, prony=ELASTIC):
    """τ(s = 1) (xx, yy, xy) of the continuous rate law along H(s), s ∈ [0, 1] (scipy, tight tolerances).

    Objective rate of τ = plane-strain Hooke's law of D: τ̇ = C:D + Ωτ - τΩ with L = Ḟ F⁻¹,
    D = sym L, Ω = skew L (Jaumann) or Ṙ Rᵀ (Green-Naghdi, R the polar rotation: Ω = β̇ J).
    """
    lam = prony.K0 - 2.0 * prony.G0 / 3.0

    def rhs(s, y):
        F, dF = np.eye(2) + H_of(s), dH_of(s)
        L = dF @ np.linalg.inv(F)
        D = 0.5 * (L + L.T)
        if kind == "jaumann":
            w = 0.5 * (L[1, 0] - L[0, 1])
        else:  # β = atan2(F_yx - F_xy, F_xx + F_yy)
            a, b = F[0, 0] + F[1, 1], F[1, 0] - F[0, 1]
            da, db = dF[0, 0] + dF[1, 1], dF[1, 0] - dF[0, 1]
            w = (a * db - b * da) / (a * a + b * b)
        Om = np.array([[0.0, -w], [w, 0.0]])
        tau = np.array([[y[0], y[2]], [y[2], y[1]]])
        rate = 2.0 * prony.G0 * D + lam * np.trace(D) * np.eye(2) + Om @ tau - tau @ Om
        return [rate[0, 0], rate[1, 1], rate[0, 1]]

    return solve_ivp(rhs, [0.0, 1.0], [0.0, 0.0, 0.0], method="DOP853", rtol=1e-12, atol=1e-6).y[:, -1]


# ----------------------------------------------------------------------------------------- simple shear
def shear_analytic(g, kind, mu):
    """(τ_xx, τ_yy, τ_xy) of simple shear γ under the hypoelastic law τ̊ = 2μ D (Dienes 1979)."""
    if kind == "jaumann":
        return np.stack([mu * (1 - np.cos(g)), -mu * (1 - np.cos(g)), mu * np.sin(g)], axis=-1)
    b = np.arctan(g / 2)
    txx = 4 * mu * (np.cos(2 * b) * np.log(np.cos(b)) + b * np.sin(2 * b) - np.sin(b) ** 2)
    txy = 2 * mu * np.cos(2 * b) * (2 * b - 2 * np.tan(2 * b) * np.log(np.cos(b)) - np.tan(b))
    return np.stack([txx, -txx, txy], axis=-1)


def shear_path(n, gmax=2.0):
    g = gmax * np.arange(1, n + 1) / n
    H = np.zeros((n, 2, 2))
    H[:, 0, 1] = g
    return g, H


@pytest.mark.parametrize("kind", RATE)
def test_simple_shear_has_the_analytic_solution(kind):
    mu = ELASTIC.G0
    # the analytic formulas are the continuous law's (an independent integration, γ = 2)
    exact = lab_rate_ode(lambda s: np.array([[0.0, 2.0 * s], [0.0, 0.0]]), lambda s: np.array([[0.0, 2.0], [0, 0]]),
                         kind)
    np.testing.assert_allclose(shear_analytic(2.0, kind, mu), exact, rtol=0, atol=1e-9 * mu)
    errors = {}
    for n in (200, 800):
        g, H = shear_path(n)
        tau, eps = walk(H, kind)
        errors[n] = np.abs(tau - shear_analytic(g, kind, mu)).max() / mu
        assert errors[n] < 0.5 / n**2, (n, errors[n])
        np.testing.assert_allclose(eps[:, 0] + eps[:, 1], 0.0, atol=1e-15)  # isochoric: ê has no trace
    assert errors[800] < errors[200] / 10  # second order
    if kind == "jaumann":  # the oscillation: τ_xy passes its maximum μ at γ = π/2 and falls again
        g, H = shear_path(800)
        assert walk(H, kind)[0][:, 2].max() > 0.9999 * mu and walk(H, kind)[0][-1, 2] < 0.91 * mu


@pytest.fixture(scope="module")
def block():
    """An irregular block of triangles 0.2 m from the origin (serial), with the elastic law per kind."""
    msh = mesh.create_rectangle(MPI.COMM_SELF, [np.array([-3.5e-3, 0.203]), np.array([3.5e-3, 0.210])], [9, 5],
                                diagonal=mesh.DiagonalType.crossed)
    x = msh.geometry.x
    x[:, :2] += np.random.default_rng(3).uniform(-1e-4, 1e-4, (x.shape[0], 2)) * np.sin(
        np.pi * (x[:, :1] + 3.5e-3) / 7e-3)
    covers = {kind: cover_of(msh, kind) for kind in kinematics.KINDS}
    for cv in covers.values():
        cv.elastic = cover_of(msh, cv.kinematics)
        cv.elastic.prony = ELASTIC
    return covers


@pytest.mark.parametrize("kind", RATE)
def test_the_kernel_shears_like_the_formulas(block, kind):
    """Homogeneous simple shear of the block through the compiled kernel, 200 dt = 0 calls: the analytic τ."""
    cv = block[kind].elastic
    force, state = FastForce(cv), MaterialState.zeros(cv.spaces.n_cells, cv.prony)
    g, H = shear_path(200)
    for A in H:
        force((cv.X @ A.T).ravel(), state, 0.0)
    S = material.stress(*material.split(state.eps), state.h, state.v, cv.prony)[:, [0, 1, 3]]
    tau = kinematics.rotate(S, state.frame)
    assert np.abs(tau - shear_analytic(2.0, kind, cv.prony.G0)).max() < 0.5 / 200**2 * cv.prony.G0
    np.testing.assert_allclose(state.Hp, np.broadcast_to(H[-1], state.Hp.shape), rtol=0, atol=1e-12)


# --------------------------------------------------------------------------------------- rigid rotation
def about_centre(X, u, a):
    """The displacement of the deformed state u turned rigidly by a about the block's centre."""
    centre = X.mean(axis=0)
    return (X + u - centre) @ rotation(a).T + centre - X


@pytest.mark.parametrize("kind", RATE)
def test_a_rigid_rotation_leaves_the_corotated_state_and_turns_the_stress(block, kind):
    cv = block[kind]
    X = cv.X
    u = deformed(X, amplitude=5e-5)
    force, state = FastForce(cv.elastic), MaterialState.zeros(cv.spaces.n_cells, ELASTIC)
    for k in range(1, 21):  # deform along a path (20 steps), then turn in steps of 0.3 rad to 60 rad
        force((u * k / 20).ravel(), state, 0.0)
    e0 = state.eps.copy()
    S0 = material.stress(*material.split(e0), state.h, state.v, ELASTIC)[:, [0, 1, 3]]
    tau0 = kinematics.rotate(S0, state.frame)
    assert np.abs(e0).max() > 5e-3
    for k in range(1, 201):
        a = 0.3 * k
        f = force(about_centre(X, u, a).ravel(), state, 0.0)[0].reshape(-1, 2)
        if k in (1, 200):  # round-off: that of H (|u| ≈ 1 mm, |H| ≈ 0.3) per step
            np.testing.assert_allclose(state.eps, e0, rtol=0, atol=5e-12 * k * np.abs(e0).max())
            S = material.stress(*material.split(state.eps), state.h, state.v, ELASTIC)[:, [0, 1, 3]]
            tau = kinematics.rotate(S, state.frame)
            expected = kinematics.rotate(tau0, np.broadcast_to([np.cos(a), np.sin(a)], state.frame.shape))
            np.testing.assert_allclose(tau, expected, rtol=0, atol=5e-12 * k * np.abs(tau0).max())
            tq, scale = torque(X, about_centre(X, u, a), f)
            assert abs(tq) < 1e-13 * scale


# -------------------------------------------------------------------------------------- a closed cycle
def cycle(s):
    """An idealised nip passage, s ∈ [0, 1]: radial compression to 1.6 %, surface slope ±2 %, shear
    ±0.5 % a quarter period apart, back to F = I at s = 1."""
    w = 2 * np.pi * s
    return np.array([[0.0, 0.005 * np.cos(w) - 0.005], [0.02 * np.sin(w), -0.008 * (1 - np.cos(w))]])


def cycle_rate(s):
    w = 2 * np.pi * s
    return 2 * np.pi * np.array([[0.0, -0.005 * np.sin(w)], [0.02 * np.cos(w), -0.008 * np.sin(w)]])


def cycle_path(n):
    H = np.array([cycle(i / n) for i in range(1, n + 1)])
    H[-1] = 0.0  # exactly back to F = I
    return H


def largest_shear(tau):
    """The largest in-plane shear stress of τ = (xx, yy, xy)."""
    return np.hypot(0.5 * (tau[0] - tau[1]), tau[2])


@pytest.mark.parametrize("kind", ["green-lagrange", "linear"])
def test_a_total_form_closes_a_cycle(kind):
    S = [material.stress(*material.split(kinematics.strain(H[None], kind)), np.zeros((1, 0, 3)),
                         np.zeros((1, 0)), ELASTIC)[0] for H in cycle_path(400)]
    peak = np.abs(S).max()
    assert peak > 7e7
    assert np.abs(S[-1]).max() < 1e-12 * peak


@pytest.mark.parametrize("kind", RATE)
def test_a_rate_form_does_not_close_a_cycle(kind):
    limit = lab_rate_ode(cycle, cycle_rate, kind)  # the continuous law's residual stress after the cycle
    residual = {}
    for n in (400, 1600):
        tau, _ = walk(cycle_path(n), kind)
        peak = np.abs(tau).max()
        residual[n] = tau[-1]
        shear = largest_shear(tau[-1])
        assert 1e-5 * peak < shear < 1e-3 * peak, (n, tau[-1], peak)  # of order 1e-4 of the peak
        assert abs(tau[-1][0] + tau[-1][1]) < 1e-3 * shear  # deviatoric: ∫ tr D dt = ln J = 0 over the cycle
    # converges (second order) to the continuous law's nonzero residual, it does not vanish
    assert np.abs(residual[1600] - limit).max() < 0.3 * np.abs(residual[400] - limit).max()
    assert np.abs(residual[1600] - limit).max() < 1e-3 * np.abs(limit).max()


@pytest.mark.parametrize("kind", RATE)
def test_a_rate_forms_cycle_residual_is_of_higher_than_first_order_in_the_amplitude(kind):
    """Halving the cycle's amplitude divides the residual by more than 4 (measured: 8.0, a cubic residual;
    a first-order residual, such as a drift of the stress with the strain, would halve)."""
    r = [largest_shear(walk(a * cycle_path(1600), kind)[0][-1]) for a in (1.0, 0.5, 0.25)]
    for big, small in zip(r, r[1:]):
        assert big / small > 4.0, r


# ------------------------------------------------------------------------------------- small gradients
@pytest.mark.parametrize("kind", RATE)
def test_small_gradients_give_the_linear_forces(block, kind):
    X = block[kind].X
    u = np.column_stack([np.sin(900 * X[:, 0]) * np.cos(700 * X[:, 1]), np.cos(400 * X[:, 0] + 800 * X[:, 1])])
    u *= 1e-8 / 900
    f = {}
    for k in (kind, "linear"):
        f[k] = FastForce(block[k])(u.ravel(), MaterialState.zeros(block[k].spaces.n_cells, block[k].prony), 0.0)[0]
    assert np.abs(f[kind] - f["linear"]).max() < 1e-7 * np.abs(f["linear"]).max()


# ------------------------------------------------------------------------------- fast path = reference
@pytest.mark.parametrize("kind", RATE)
def test_fast_path_with_multirate_has_the_reference_kinematics(block, kind):
    """Multi-rate on: the rate state (ê, Hⁿ, frame) is the reference's to round-off (the kinematics does
    not depend on the Prony update), forces within the multi-rate update's error."""
    cv = block[kind]
    rng = np.random.default_rng(7)
    fast, ref = FastForce(cv, multirate=True), ReferenceForce(cv)
    s_fast, s_ref = (MaterialState.zeros(cv.spaces.n_cells, cv.prony) for _ in range(2))
    u = np.zeros_like(cv.X)
    for n in range(40):
        u += rng.normal(0, 2e-7, u.shape)
        f1, _ = fast(u.ravel(), s_fast, 5.486e-7 if n else 0.0)
        f2, _ = ref(u.ravel(), s_ref, 5.486e-7 if n else 0.0)
    for name in ("eps", "Hp", "frame"):
        a, b = getattr(s_fast, name), getattr(s_ref, name)
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.abs(b).max())
    assert np.abs(f1 - f2).max() < 1e-2 * np.abs(f2).max()


@pytest.mark.parametrize("kind", RATE)
def test_the_first_call_starts_from_the_undeformed_state(block, kind):
    """Zero displacement: ê = 0, Hⁿ = 0, α = 0 and no force; a repeated dt = 0 call at the same u changes
    nothing."""
    cv = block[kind]
    force, state = FastForce(cv), MaterialState.zeros(cv.spaces.n_cells, cv.prony)
    f, _ = force(np.zeros(cv.X.size), state, 0.0)
    assert not f.any() and not state.eps.any() and not state.Hp.any()
    np.testing.assert_array_equal(state.frame, np.broadcast_to([1.0, 0.0], state.frame.shape))
    u = deformed(cv.X, amplitude=5e-5).ravel()
    f1 = force(u, state, 0.0)[0].copy()
    e1 = state.eps.copy()
    f2 = force(u, state, 0.0)[0]
    np.testing.assert_allclose(state.eps, e1, rtol=0, atol=1e-16)
    np.testing.assert_allclose(f2, f1, rtol=0, atol=1e-13 * np.abs(f1).max())


# ---------------------------------------------------------------------------------------- checkpoint
@pytest.mark.skipif(MPI.COMM_WORLD.size > 1, reason="serial")
@pytest.mark.parametrize("path", ["reference", "fast"])
def test_a_checkpoint_restart_of_a_rate_form_is_bit_for_bit(tmp_path, path):
    """Jaumann, coarse mesh: 30 steps, checkpoint at 20; a solver restored from it repeats steps 21-30 bit for bit
    (the reference path's checkpoint carries Hp and frame, the fast path's Z its rate rows)."""
    case = config.load_case("default", ["mesh.preset=coarse", "solver.kinematics=jaumann", f"solver.path={path}",
                                        "load.ramp_time=0.0"])
    solver = Solver(case, MPI.COMM_SELF)
    for _ in range(20):
        solver.step()
    checkpoint.save(tmp_path / checkpoint.NAME, solver, {}, {})
    for _ in range(10):
        solver.step()
    again = Solver(case, MPI.COMM_SELF, cover=solver.cover)
    checkpoint.load(tmp_path / checkpoint.NAME, again, checkpoint.read_meta(tmp_path / checkpoint.NAME))
    for _ in range(10):
        again.step()
    assert np.abs(solver.material.frame[:, 1]).max() > 0  # the frame has turned
    for name in ("eps", "Hp", "frame", "h"):
        np.testing.assert_array_equal(getattr(again.material, name), getattr(solver.material, name))
    np.testing.assert_array_equal(again.x, solver.x)
