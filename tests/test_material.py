"""V2: the Prony update against the analytic generalized-Maxwell response (docs/model.md, "Material", "Checks")."""

import numpy as np
import pytest

from fenics_barring import material

PAPER_G = np.array([.0291, .0292, .0329, .0341, .0365, .0397, .0363, .0410, .0423, .0408])
PAPER_TAU = 10.0 ** np.arange(-5, 5)


@pytest.fixture
def prony():
    E0, nu = 3.5166e9, 0.35
    return material.Prony(G0=E0 / (2 * (1 + nu)), K0=E0 / (3 * (1 - 2 * nu)), g=PAPER_G, tau_g=PAPER_TAU,
                          k=PAPER_G.copy(), tau_k=PAPER_TAU.copy())


def ramp_then_hold(t, T, tau):
    """Analytic h(t)/e0 of ḣ = (e - h)/τ for e = e0 t/T on [0, T], then e0."""
    t = np.asarray(t, float)[..., None]
    ramp = (t + tau * np.expm1(-t / tau)) / T
    hT = (T + tau * np.expm1(-T / tau)) / T
    hold = hT * np.exp(-(t - T) / tau) - np.expm1(-(t - T) / tau)
    return np.where(t <= T, ramp, hold)


def integrate(prony, strain_of_t, times):
    """Drive one cell through strain_of_t (returns (1, 3) tensor strains) at the given times."""
    h = np.zeros((1, len(prony.g), 3))
    v = np.zeros((1, len(prony.k)))
    eps = strain_of_t(times[0])
    out = []
    for t0, t1 in zip(times[:-1], times[1:]):
        e1 = strain_of_t(t1)
        d0, p0 = material.split(eps)
        d1, p1 = material.split(e1)
        h, v = material.update_internal(h, v, d0, p0, d1, p1, t1 - t0, prony)
        eps = e1
        out.append(material.stress(d1, p1, h, v, prony)[0])
    return np.array(out)


def test_relaxation_moduli_match_paper_eq2(prony):
    t = np.array([0.0, 1e-5, 1.0, 1e4])
    G = prony.shear_modulus(t)
    assert G[0] == pytest.approx(prony.G0, rel=1e-15)
    expected = prony.G0 * (1 - np.sum(PAPER_G * (1 - np.exp(-1.0 / PAPER_TAU))))
    assert G[2] == pytest.approx(expected, rel=1e-14)
    assert prony.bulk_modulus(1e12) == pytest.approx(prony.K0 * (1 - PAPER_G.sum()), rel=1e-12)


@pytest.mark.parametrize("nsteps", [7, 40])
def test_ramp_and_relaxation_are_exact(prony, nsteps):
    """Piecewise-linear strain (ramp over T, then hold): the exact update reproduces the analytic
    hereditary integral to round-off at every step, whatever the step size."""
    T, e0 = 3e-4, 1e-3
    shear = np.array([[0.0, 0.0, 1.0]])     # pure shear: deviatoric, φ = 0
    volum = np.array([[1.0, 1.0, 0.0]])     # plane-strain biaxial: φ = 2, e = (1/3, 1/3, -2/3, 0)

    def strain(t):
        return e0 * min(t / T, 1.0) * (shear + volum)

    times = np.concatenate([np.linspace(0, T, nsteps + 1), T + np.geomspace(1e-6, 1e3, 3 * nsteps)])
    sig = integrate(prony, strain, times)
    hfac = ramp_then_hold(times[1:], T, PAPER_TAU)            # (n, terms)
    r = np.minimum(times[1:] / T, 1.0)
    G0, K0 = prony.G0, prony.K0
    sxy = 2 * G0 * e0 * (r - hfac @ PAPER_G)                  # e_xy = e0, h_xy = e0 hfac
    p = K0 * 2 * e0 * (r - hfac @ PAPER_G)                     # φ = 2 e0 r
    sxx = 2 * G0 * (e0 / 3) * (r - hfac @ PAPER_G) + p
    szz = 2 * G0 * (-2 * e0 / 3) * (r - hfac @ PAPER_G) + p
    scale = 2 * G0 * e0
    np.testing.assert_allclose(sig[:, 3], sxy, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(sig[:, 0], sxx, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(sig[:, 1], sxx, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(sig[:, 2], szz, rtol=0, atol=1e-12 * scale)
    # the hold phase reaches the relaxed regime of the fast terms: G(t)/G0 < 1 - Σ_{τ_i < 1e3 s} g_i + 1e-3
    assert sig[-1, 3] / scale < 1 - PAPER_G[:8].sum() + 1e-3


def test_free_energy_and_dissipation_balance_the_stress_work(prony):
    """Σ σ:Δε (trapezoidal stress work) = Δψ + booked dissipation to round-off, for an oscillating
    strain history, and the booked dissipation is the analytic one (midpoint rule of Σ 2G_iτ_i|ḣ_i|²)."""
    n = 4000
    times = np.linspace(0.0, 2e-3, n + 1)
    w = 2 * np.pi * 3e3

    def strain(t):
        return 1e-3 * np.array([[np.sin(w * t), 0.3 * np.sin(2 * w * t), 0.5 * (1 - np.cos(w * t))]])

    h = np.zeros((1, 10, 3))
    v = np.zeros((1, 10))
    eps = strain(0.0)
    d, p = material.split(eps)
    sig_old = material.stress(d, p, h, v, prony)
    work, diss, rate = 0.0, 0.0, 0.0
    weights = np.array([1.0, 1.0, 2.0])
    for t0, t1 in zip(times[:-1], times[1:]):
        e1 = strain(t1)
        d0, p0 = material.split(eps)
        d1, p1 = material.split(e1)
        h1, v1 = material.update_internal(h, v, d0, p0, d1, p1, t1 - t0, prony)
        diss += material.dissipation_increment(d0, p0, h, v, d1, p1, h1, v1, prony)[0]
        dh, dv = (h1 - h) / (t1 - t0), (v1 - v) / (t1 - t0)
        rate += (material.norm2(dh[0]) @ (2 * prony.G0 * prony.g * prony.tau_g)
                 + dv[0] ** 2 @ (prony.K0 * prony.k * prony.tau_k)) * (t1 - t0)
        sig = material.stress(d1, p1, h1, v1, prony)
        work += 0.5 * (sig + sig_old)[0, [0, 1, 3]] @ (weights * (e1 - eps)[0])
        h, v, eps, sig_old = h1, v1, e1, sig
    d, p = material.split(eps)
    psi = material.free_energy_density(d, p, h, v, prony)[0]
    assert diss > 0
    assert psi + diss == pytest.approx(work, rel=1e-12)
    assert diss == pytest.approx(rate, rel=1e-3)
