"""V4: the free spinning cover against the plane-strain Lamé solution, and its energy balance."""

import numpy as np
import pytest

from fenics_barring.config import load_case
from fenics_barring.solver import Solver

OMEGA = 146.1
FREE_ELASTIC = ["contact.enabled=false", "load.force=0.0", "material.g=[]", "material.k=[]", "material.tau=[]"]


def lame_radial_displacement(r, case, omega):
    """Plane-strain rotating annulus, bonded inner edge u(a) = 0, free outer surface σ_r(b) = 0.

    u = A r + B/r - C r³ with C = ρω²/(8(λ+2μ)) solves d/dr[(1/r) d(r u)/dr] = -ρω² r/(λ+2μ).
    """
    m, g = case.material, case.geometry
    lam, mu, rho = m.lam, m.G0, m.density
    a, b = g.outer_radius - g.thickness, g.outer_radius
    C = rho * omega**2 / (8 * (lam + 2 * mu))
    M = np.array([[a, 1 / a], [2 * (lam + mu), -2 * mu / b**2]])
    A, B = np.linalg.solve(M, [C * a**3, (3 * (lam + 2 * mu) + lam) * C * b**2])
    return A * r + B / r - C * r**3


def radial_displacement(solver):
    X = solver.cover.X
    u = solver.body_displacement()
    r = np.linalg.norm(X, axis=1)
    return r, (u * X).sum(axis=1) / r


@pytest.mark.slow
def test_spun_up_cover_matches_lame_without_drift():
    """Spin-up 0 → 146.1 rad/s in 20 ms, then 10 revolutions: the outer-surface radial displacement
    equals the analytic one within 2 % at every sample, and does not drift."""
    t_up = 0.02
    case = load_case("default", FREE_ELASTIC + [f"rotation.times=[0.0, {t_up}]", f"rotation.omega=[0.0, {OMEGA}]",
                                                "output.interval=1e-3"])
    solver = Solver(case)
    exact = lame_radial_displacement(case.geometry.outer_radius, case, OMEGA)
    outer = solver.cover.is_outer[: solver.cover.spaces.n_owned]
    samples = []
    t_end = t_up + 10 * 2 * np.pi / OMEGA
    for t in np.linspace(t_up + 0.01, t_end, 12):
        solver.run(t)
        r, ur = radial_displacement(solver)
        samples.append(ur[: solver.cover.spaces.n_owned][outer].mean())
    samples = np.array(samples)
    assert exact > 1e-7
    np.testing.assert_allclose(samples, exact, rtol=0.02)
    assert abs(samples[-3:].mean() - samples[:3].mean()) < 0.005 * exact
    err = max(r.energies["rel_error"] for r in solver.records)
    assert err < 1e-6


def test_elastic_cover_at_constant_omega_conserves_lab_energy():
    """Rigid rotation at t = 0, elastic cover, ω constant: the drive work balances the exchange between
    kinetic and strain energy, |ETOT| < 1e-6 of the largest term (docs/model.md, "Checks" V4)."""
    case = load_case("default", FREE_ELASTIC + ["rotation.schedule=constant", f"rotation.omega={OMEGA}",
                                                "output.interval=2e-5"])
    solver = Solver(case)
    solver.run(0.02)
    e = [r.energies for r in solver.records]
    assert max(x["EE"] for x in e) > 1e-3   # J: strain energy really is exchanged with the drive
    assert max(abs(x["EW_drive"]) for x in e) > 0.1 * max(x["EE"] for x in e)
    assert max(x["rel_error"] for x in e) < 1e-6
