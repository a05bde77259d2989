"""The body-frame pattern under a travelling nip (fenics_barring.pattern) on synthetic profiles.

Profiles u_r(φ) = pattern (fixed in the body, growing linearly) + a 70 µm Gaussian nip dent
with an exponential recovery wake, carried round at the roll angle θ(t) = ω t: the separated
pattern must be the one put in, although the dent's own 9th harmonic is larger than it.
"""

import numpy as np
import pytest

from fenics_barring import analysis, pattern

R = 0.21
L = 2 * np.pi * R
OMEGA = 146.1


def dent(phi, phi_nip):
    """Nip indentation (m) centred at the body angle phi_nip, wake behind it (the body turns +φ)."""
    d = np.angle(np.exp(1j * (phi - phi_nip)))      # (-π, π]
    wake = np.where(d < 0, -3e-6 * np.exp(d / 0.4), 0.0)
    return -70e-6 * np.exp(-(d / 0.015) ** 2) + wake


def profiles(t, a0, rate, phase, n=9, nodes=4000):
    phi = np.sort(np.random.default_rng(3).uniform(0, 2 * np.pi, nodes))   # irregular nodes
    theta = OMEGA * t
    amp = a0 + rate * t
    ur = np.array([amp[k] * np.cos(n * phi + phase) + dent(phi, pattern.nip_angle(theta[k]))
                   for k in range(t.size)])
    return R * phi, theta, ur


def test_fourier_coefficient_convention():
    phi = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    c = analysis.fourier_coefficient(R * phi, 2e-6 * np.cos(9 * phi + 0.7) + 1e-6, 9, L)
    # linear interpolation onto the uniform grid attenuates order n by ≈ (n h)²/12 (h the node spacing)
    assert c == pytest.approx(1e-6 * np.exp(0.7j), rel=2e-3)
    assert np.angle(c) == pytest.approx(0.7, abs=1e-12)


def test_the_pattern_is_separated_from_the_travelling_nip():
    t = np.arange(0.0, 2.0, 0.02)
    s, theta, ur = profiles(t, 1e-7, 2e-7, 0.4)
    single = pattern.coefficients(s, ur[:1], 9, L)[0]
    assert 2 * abs(single) > 3e-7                    # one profile: the dent's harmonic dominates the 0.1 µm
    h = pattern.pattern_history(t, theta, s, ur, 9, np.ones(t.size, bool), 0.5, L)
    assert h.t.size == 4 and np.all(h.nipped)
    expected = 1e-7 + 2e-7 * h.t
    np.testing.assert_allclose(h.amplitude, expected, rtol=0, atol=2e-9)
    np.testing.assert_allclose(h.along(0.4), expected, rtol=0, atol=2e-9)
    np.testing.assert_allclose(2 * np.abs(h.rate), 2e-7, rtol=0.03)   # within-window slope: noisier
    # the nip field's own coefficient in coordinates travelling with it, by fine quadrature
    psi = np.linspace(-np.pi, np.pi, 400001)[:-1]
    Q = np.mean(dent(psi, 0.0) * np.exp(-9j * psi))
    np.testing.assert_allclose(h.nip, Q, rtol=0, atol=2e-9)
    assert abs(Q) > 1.5e-7


def test_profiles_out_of_contact_are_their_own_coefficient():
    t = np.array([0.0, 0.1])
    phi = np.linspace(0, 2 * np.pi, 500, endpoint=False)
    ur = np.array([3e-7 * np.cos(9 * phi - 1.0)] * 2)
    h = pattern.pattern_history(t, OMEGA * t, R * phi, ur, 9, np.zeros(2, bool), 0.5, L)
    np.testing.assert_allclose(h.amplitude, 3e-7, rtol=2e-3)
    np.testing.assert_allclose(h.along(-1.0), 3e-7, rtol=2e-3)
    assert np.all(np.isnan(h.rate)) and np.all(h.nip == 0)


def test_nip_phases_that_cannot_separate_are_refused():
    t = np.arange(6) * (2 * np.pi / OMEGA)           # whole revolutions: the nip at one body angle
    s, theta, ur = profiles(t, 1e-7, 0.0, 0.0)
    with pytest.raises(ValueError, match="too close"):
        pattern.separate(t, theta, pattern.coefficients(s, ur, 9, L), 9)
    h = pattern.pattern_history(t, theta, s, ur, 9, np.ones(t.size, bool), 10.0, L)
    assert h.t.size == 0                             # the window is left out, not fitted
