"""Imperfections (docs/model.md, "Roundness and imperfections"): stress-free reference geometry, the lower
cylinder's motion, the forced response."""

import math

import numpy as np
import pytest

from fenics_barring import imperfections as imp
from fenics_barring.config import Imperfection, load_case
from fenics_barring.contact import lower_centre as nominal_lower_centre

R, RI, RL = 0.21, 0.203, 0.4           # the paper's roll (m)


def ring(radius, count, offset=0.0):
    """(count, 2) points uniformly on a circle about the origin, the first at angle ``offset``."""
    phi = offset + 2.0 * math.pi * np.arange(count) / count
    return np.column_stack([radius * np.cos(phi), radius * np.sin(phi)])


def annulus_points(seed=0, count=2000):
    """Scattered points of the cover's cross-section plus its two edges (a stand-in for mesh nodes)."""
    rng = np.random.default_rng(seed)
    r = rng.uniform(RI, R, count)
    phi = rng.uniform(-math.pi, math.pi, count)
    return np.vstack([np.column_stack([r * np.cos(phi), r * np.sin(phi)]), ring(RI, 360), ring(R, 360, 0.01)])


HARMONICS = ((9, 3e-6, 0.7), (2, -5e-6, -1.2), (31, 1e-6, 3.0))


# --- reference geometry ------------------------------------------------------------------------


def test_taper_is_zero_at_the_bonded_edge_and_full_at_the_surface():
    r = np.linspace(RI, R, 8)
    w = imp.taper_weight(r, "linear", RI, R)
    assert w[0] == 0.0 and w[-1] == 1.0
    np.testing.assert_allclose(w, (r - RI) / (R - RI), rtol=0, atol=1e-15)
    assert np.all(imp.taper_weight([RI * (1 - 1e-16), R * (1 + 1e-15)], "linear", RI, R) == [0.0, 1.0])
    assert np.all(imp.taper_weight(r, "none", RI, R) == 1.0)
    with pytest.raises(ValueError, match="taper"):
        imp.taper_weight(r, "cubic", RI, R)


@pytest.mark.parametrize("taper", ["linear", "none"])
def test_harmonics_move_nodes_radially_with_the_taper(taper):
    X = annulus_points()
    Xp = imp.reference_geometry(X, Imperfection(cover_harmonics=HARMONICS, taper=taper), RI, R)
    r, rp = np.hypot(*X.T), np.hypot(*Xp.T)
    phi = np.arctan2(X[:, 1], X[:, 0])
    np.testing.assert_allclose(np.arctan2(Xp[:, 1], Xp[:, 0]), phi, rtol=0, atol=1e-14)       # radial only
    expected = imp.taper_weight(r, taper, RI, R) * imp.harmonic_sum(phi, HARMONICS)
    np.testing.assert_allclose(rp - r, expected, rtol=0, atol=1e-16)
    inner = np.isclose(r, RI, rtol=0, atol=1e-15)
    if taper == "linear":
        np.testing.assert_allclose(rp[inner], RI, rtol=0, atol=1e-16)      # bonded edge untouched
    else:
        np.testing.assert_allclose(rp[inner] - RI, imp.harmonic_sum(phi[inner], HARMONICS), rtol=0, atol=1e-16)


def test_outer_surface_harmonic_content_equals_the_input():
    count = 4096
    phi = 2.0 * math.pi * np.arange(count) / count
    harmonics = Imperfection(cover_harmonics=HARMONICS)
    Xp = imp.reference_geometry(ring(R, count), harmonics, RI, R)
    np.testing.assert_allclose(np.hypot(*Xp.T), imp.outer_radius_profile(phi, harmonics, R), rtol=0, atol=1e-16)
    # Σ a_n cos(nφ + φ_n) = Re Σ a_n e^{iφ_n} e^{inφ}
    spectrum = np.fft.rfft(np.hypot(*Xp.T) - R) * (2.0 / count)
    for n, a, phase in HARMONICS:
        assert spectrum[n] == pytest.approx(a * np.exp(1j * phase), abs=1e-15)
    others = np.delete(np.abs(spectrum), [n for n, _, _ in HARMONICS])
    assert others.max() < 1e-15


def test_runout_shifts_the_whole_cover_rigidly():
    e, phase = 5e-6, 2.0
    X = annulus_points()
    shift = e * np.array([math.cos(phase), math.sin(phase)])
    Xp = imp.reference_geometry(X, Imperfection(runout=e, runout_phase=phase), RI, R)
    np.testing.assert_allclose(Xp - X, np.broadcast_to(shift, X.shape), rtol=0, atol=1e-16)   # ulp of 0.2 m
    # with harmonics n >= 2 on a uniform ring: the centroid moves by e and the shape is about the shifted axis
    ring_pts = ring(R, 720)
    both = Imperfection(runout=e, runout_phase=phase, cover_harmonics=((9, 3e-6, 0.7), (2, -5e-6, 0.1)))
    Xb = imp.reference_geometry(ring_pts, both, RI, R)
    np.testing.assert_allclose(Xb.mean(axis=0), shift, rtol=0, atol=1e-16)
    np.testing.assert_allclose(imp.runout_offset(both), shift, rtol=0, atol=0)
    phi = 2.0 * math.pi * np.arange(720) / 720
    np.testing.assert_allclose(np.hypot(*(Xb - shift).T), imp.outer_radius_profile(phi, both, R), rtol=0, atol=1e-16)
    # turning about the origin makes the cover's axis orbit at radius e
    for theta in (0.3, 2.0, 5.0):
        c, s = math.cos(theta), math.sin(theta)
        centre = (Xb @ np.array([[c, -s], [s, c]]).T).mean(axis=0)
        assert np.hypot(*centre) == pytest.approx(e, rel=1e-9)


def test_reference_geometry_is_pointwise_and_leaves_its_input_alone():
    X = annulus_points()
    X3 = np.column_stack([X, np.full(len(X), 0.25)])
    keep = X3.copy()
    full = Imperfection(runout=4e-6, runout_phase=-1.0, cover_harmonics=HARMONICS, lower_eccentricity=1e-6)
    Xp = imp.reference_geometry(X3, full, RI, R)
    assert np.array_equal(X3, keep) and Xp.shape == X3.shape and np.all(Xp[:, 2] == 0.25)
    perm = np.random.default_rng(1).permutation(len(X))
    assert np.array_equal(imp.reference_geometry(X[perm], full, RI, R), Xp[perm, :2])      # bitwise, any order
    perfect = imp.reference_geometry(X, Imperfection(), RI, R)
    assert np.array_equal(perfect, X) and perfect is not X
    with pytest.raises(ValueError, match="shape"):
        imp.reference_geometry(X[:, 0], full, RI, R)


@pytest.mark.parametrize("taper", ["linear", "none"])
def test_nominal_geometry_inverts_the_reference_geometry(taper):
    X = annulus_points()
    X3 = np.column_stack([X, np.full(len(X), 0.25)])
    full = Imperfection(runout=4e-6, runout_phase=-1.0, cover_harmonics=HARMONICS, taper=taper)
    Xp = imp.reference_geometry(X3, full, RI, R)
    keep = Xp.copy()
    back = imp.nominal_geometry(Xp, full, RI, R)
    assert np.array_equal(Xp, keep) and np.all(back[:, 2] == 0.25)
    # the harmonics move nodes by up to 9 µm; the round trip returns them to a few ulp of R
    np.testing.assert_allclose(back[:, :2], X, rtol=0, atol=2e-16 * R * 8)
    assert np.abs(Xp[:, :2] - X).max() > 5e-6
    assert np.array_equal(imp.nominal_geometry(X, Imperfection(), RI, R), X)


# --- the lower cylinder -------------------------------------------------------------------------


def test_lower_centre_without_eccentricity_is_the_nominal_centre():
    cx, cy = imp.lower_centre(np.linspace(0.0, 50.0, 7), Imperfection(runout=1e-6), R, RL)
    nominal = nominal_lower_centre(R, RL)
    assert np.all(cx == nominal[0]) and np.all(cy == nominal[1])
    assert imp.lower_centre(1.0, Imperfection(), R, RL, drop=2e-6) == (0.0, nominal[1] - 2e-6)


def test_lower_centre_orbits_at_e_with_the_lower_cylinders_speed():
    e, phase, omega = 4e-6, 0.8, 146.1
    t = np.arange(4096) * 2e-5
    theta = omega * t
    cx, cy = imp.lower_centre(theta, Imperfection(lower_eccentricity=e, lower_phase=phase), R, RL)
    assert cx.shape == cy.shape == theta.shape
    dx, dy = cx, cy + (R + RL)
    np.testing.assert_allclose(np.hypot(dx, dy), e, rtol=0, atol=2e-16)       # ulp of the 0.61 m centre
    angle = np.unwrap(np.arctan2(dy, dx))
    assert angle[0] == pytest.approx(phase, abs=1e-10)
    speed = np.polyfit(t, angle, 1)[0]
    assert speed == pytest.approx(-omega * R / RL, rel=1e-9)        # clockwise: counter-rotating
    # scalar in, scalar out, equal to the array's entries
    x0, y0 = imp.lower_centre(float(theta[100]), Imperfection(lower_eccentricity=e, lower_phase=phase), R, RL)
    assert isinstance(x0, float) and (x0, y0) == (cx[100], cy[100])
    assert imp.lower_angle(2.0, R, RL) == pytest.approx(-2.0 * R / RL)


def test_touching_drop_removes_the_initial_penetration():
    count = 3600                           # a node at the bottom, φ = -π/2
    outer = ring(R, count, offset=-math.pi / 2.0)
    centre = nominal_lower_centre(R, RL)
    assert imp.touching_drop(outer, centre, RL) < 1e-15                      # a round roll just touches
    e = 5e-6
    down = imp.reference_geometry(outer, Imperfection(runout=e, runout_phase=-math.pi / 2.0), RI, R)
    drop = imp.touching_drop(down, centre, RL)
    assert drop == pytest.approx(e, rel=1e-9)
    lowered = centre - np.array([0.0, drop])
    gaps = np.hypot(*(down - lowered).T) - RL
    assert gaps.min() == pytest.approx(0.0, abs=1e-15) and gaps.min() >= -1e-15
    up = imp.reference_geometry(outer, Imperfection(runout=e, runout_phase=math.pi / 2.0), RI, R)
    assert imp.touching_drop(up, centre, RL) == 0.0                          # a clearance needs no drop
    ecc = Imperfection(lower_eccentricity=3e-6, lower_phase=math.pi / 2.0)  # eccentricity pointing up
    assert imp.touching_drop(outer, imp.lower_centre(0.0, ecc, R, RL), RL) == pytest.approx(3e-6, rel=1e-9)


# --- the nip: interference and forced response ------------------------------------------------------


FULL = Imperfection(runout=5e-6, runout_phase=0.4, cover_harmonics=((9, 3e-6, 0.7), (3, -2e-6, -2.0)),
                    lower_eccentricity=4e-6, lower_phase=-0.9)


@pytest.mark.parametrize("theta", [0.0, 0.37, 1.9, 4.4, 123.4])
def test_nip_interference_is_the_geometric_overlap(theta):
    """The depth of overlap of the imperfect outer surface with the eccentric lower circle, to first order."""
    s = np.linspace(-0.01, 0.01, 4001)                      # body angles about the nip, -π/2 - θ
    phi = -math.pi / 2.0 - theta + s
    surface = np.column_stack([R * np.cos(phi), R * np.sin(phi)])
    body = imp.reference_geometry(surface, FULL, RI, R)
    c, sn = math.cos(theta), math.sin(theta)
    lab = body @ np.array([[c, -sn], [sn, c]]).T
    centre = np.array(imp.lower_centre(theta, FULL, R, RL))
    overlap = -(np.hypot(*(lab - centre).T) - RL).min()
    delta = imp.nip_interference(theta, FULL, R, RL)
    assert isinstance(delta, float)
    assert overlap == pytest.approx(delta, abs=2e-9)           # second-order terms ≈ 1e-9 m of ≈ 1e-5 m


def test_interference_harmonics_sum_to_the_interference():
    theta = np.linspace(0.0, 40.0, 1001)
    terms = imp.interference_harmonics(FULL, R, RL)
    assert [nu for nu, _ in terms] == [1.0, 9.0, 3.0, R / RL]
    total = sum((D * np.exp(1j * nu * theta)).real for nu, D in terms)
    np.testing.assert_allclose(total, imp.nip_interference(theta, FULL, R, RL), rtol=0, atol=1e-18)
    assert imp.interference_harmonics(Imperfection(cover_harmonics=((4, 0.0, 1.0),)), R, RL) == []


# paper values (full width): core on its spring, nip stiffness from docs/model.md, "Reference values"
# (k + k_nip ≈ 9.85e8 N/m)
M, K, C, KN = 572.0, 51.8e6, 84.0, 9.85e8 - 51.8e6


def residual(y_amplitude, nu, omega, m, k, c, kn, delta, t):
    """m ÿ + c ẏ + (k + k_nip) y - k_nip δ_imp(ωt) for y = Re[Y e^{iνωt}] (N), on the times t."""
    w = nu * omega
    z = np.exp(1j * w * t)
    y, yd, ydd = ((y_amplitude * z).real, (1j * w * y_amplitude * z).real, (-(w**2) * y_amplitude * z).real)
    return m * ydd + c * yd + (k + kn) * y - kn * delta


def test_runout_response_solves_the_single_dof_equation():
    e, phase, omega = 5e-6, 0.4, 146.1
    Y = imp.runout_response(e, omega, M, K, C, KN, phase=phase)
    t = np.linspace(0.0, 0.1, 2001)
    delta = imp.nip_interference(omega * t, Imperfection(runout=e, runout_phase=phase), R, RL)
    assert np.abs(residual(Y, 1.0, omega, M, K, C, KN, delta, t)).max() < 1e-9 * KN * e
    # quasi-static well below f_n: the core follows the run-out, k_nip/(k + k_nip) ≈ 0.95 of it
    assert abs(Y) == pytest.approx(e * KN / (K + KN - M * omega**2), rel=1e-6)
    assert 0.94 < abs(Y) / e < 0.97 and np.angle(Y) == pytest.approx(phase + math.pi / 2, abs=1e-4)
    static = 1j * e * np.exp(1j * phase) * KN / (K + KN)
    assert imp.runout_response(e, 1e-3, M, K, 0.0, KN, phase) == pytest.approx(static)
    # resonance: bounded by the dashpot alone
    omega_n = math.sqrt((K + KN) / M)
    assert abs(imp.runout_response(e, omega_n, M, K, C, KN)) == pytest.approx(KN * e / (C * omega_n), rel=1e-12)
    # linear in the amplitude
    assert imp.runout_response(2 * e, omega, M, K, C, KN, phase) == pytest.approx(2 * Y, rel=1e-14)


def test_runout_response_is_the_steady_state_of_a_time_integration():
    scipy_integrate = pytest.importorskip("scipy.integrate")
    e, phase, omega, c = 5e-6, 1.1, 146.1, 3e4               # damping ζ ≈ 0.02: steady after ≈ 0.1 s
    runout = Imperfection(runout=e, runout_phase=phase)

    def rhs(t, state):
        y, v = state
        return [v, (KN * imp.nip_interference(omega * t, runout, R, RL) - c * v - (K + KN) * y) / M]

    sol = scipy_integrate.solve_ivp(rhs, (0.0, 0.6), [0.0, 0.0], method="DOP853", rtol=1e-10, atol=1e-16,
                                    dense_output=True)
    t = np.linspace(0.5, 0.6, 401)
    Y = imp.runout_response(e, omega, M, K, c, KN, phase)
    np.testing.assert_allclose(sol.sol(t)[0], (Y * np.exp(1j * omega * t)).real, rtol=0, atol=1e-4 * e)


def test_forced_response_covers_every_imperfection_linearly():
    omega = 146.1
    response = imp.forced_response(FULL, omega, M, K, C, KN, R, RL)
    assert response[0] == (1.0, imp.runout_response(FULL.runout, omega, M, K, C, KN, FULL.runout_phase))
    t = np.linspace(0.0, 0.05, 1501)
    total = sum(residual(Y, nu, omega, M, K, C, KN, 0.0, t) for nu, Y in response)
    delta = imp.nip_interference(omega * t, FULL, R, RL)
    np.testing.assert_allclose(total - KN * delta, 0.0, atol=1e-9 * KN * 1e-5)
    assert imp.forced_response(Imperfection(), omega, M, K, C, KN, R, RL) == []


def test_case_inputs_reach_the_functions():
    case = load_case("default", ["imperfection.runout=5e-6", "imperfection.cover_harmonics=[[9, 2e-6, 0]]"])
    g = case.geometry
    Xp = imp.reference_geometry(ring(g.outer_radius, 1024), case.imperfection, g.inner_radius, g.outer_radius)
    assert Xp.mean(axis=0) == pytest.approx([5e-6, 0.0], abs=1e-16)
    assert imp.Imperfection is Imperfection


def test_mapping_the_mesh_geometry_gives_the_imperfect_cover():
    """The solver's recipe: map mesh.geometry.x before building the spaces; P1 nodes and masses follow."""
    pytest.importorskip("dolfinx")
    from fenics_barring.forms import Spaces, lumped_mass
    from fenics_barring.mesh import load_mesh

    a = 3e-6
    case = load_case("default", ["imperfection.runout=5e-6", "imperfection.runout_phase=1.0",
                                 f"imperfection.cover_harmonics=[[9, {a}, 0.5]]"])
    g, rho = case.geometry, case.material.density
    md = load_mesh(case.mesh_params())
    nominal = Spaces(md.mesh)
    X0, m0 = nominal.node_coordinates(), lumped_mass(nominal, rho)
    x = md.mesh.geometry.x
    x[:] = imp.reference_geometry(x, case.imperfection, g.inner_radius, g.outer_radius)
    mapped = Spaces(md.mesh)
    X = mapped.node_coordinates()
    expected = imp.reference_geometry(X0, case.imperfection, g.inner_radius, g.outer_radius)
    np.testing.assert_allclose(X, expected, rtol=0, atol=1e-16)
    # the area grows by ∫∫ w A²/t dr dφ = π a²/2 (the terms linear in the amplitude integrate to zero)
    growth = lumped_mass(mapped, rho).sum() / m0.sum() - 1.0
    assert growth == pytest.approx(math.pi * a**2 / 2.0 / g.cover_area, rel=0.05)
