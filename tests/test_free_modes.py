"""The fit of several damped modes at once (fenics_barring.analysis.free_modes) on records of known modes."""

import numpy as np
import pytest

from fenics_barring.analysis.free_modes import fit_free_modes

#: two modes as a kicked pair rings (σ 1/s, f Hz, amplitude m, phase rad): one decaying, one growing
MODES = [(-0.4, 158.7, 20e-6, 0.3), (+0.7, 264.0, 3e-6, -1.2)]


def record(modes, t, offset=-83e-6, trend=2e-6):
    y = offset + trend * (t - t[0])
    for sigma, f, a, phi in modes:
        y = y + a * np.exp(sigma * (t - t[0])) * np.cos(2 * np.pi * f * (t - t[0]) + phi)
    return y


def test_two_modes_are_recovered_exactly_from_an_exact_record():
    t = np.arange(0.02, 0.4, 1e-4)
    fit = fit_free_modes(t, record(MODES, t), [159.0, 265.5], t0=0.02, t1=0.4)   # guesses ~1 Hz off
    assert fit.r2 == pytest.approx(1.0, abs=1e-12)
    for m, (sigma, f, a, phi) in zip(fit.modes, MODES):
        assert m.sigma == pytest.approx(sigma, abs=1e-8)
        assert m.f == pytest.approx(f, rel=1e-10)
        assert m.amplitude == pytest.approx(a, rel=1e-7)
        assert m.phase == pytest.approx(phi, abs=1e-7)
    assert fit.offset == pytest.approx(-83e-6, rel=1e-7) and fit.trend == pytest.approx(2e-6, rel=1e-5)
    np.testing.assert_allclose(fit.model(t), record(MODES, t), rtol=0, atol=1e-15)


def test_noise_and_a_fast_cover_mode_leave_the_rates_within_a_few_hundredths():
    """White noise of 2 % of the weaker mode and an unfitted 3 kHz ripple: σ within 0.03 1/s, f within 0.01 Hz."""
    rng = np.random.default_rng(5)
    t = np.arange(0.02, 0.4, 1e-4)
    y = record(MODES, t) + 0.06e-6 * rng.standard_normal(t.size) + 0.1e-6 * np.cos(2 * np.pi * 3000.0 * t)
    fit = fit_free_modes(t, y, [159.0, 265.5], t0=0.02)
    for m, (sigma, f, _, _) in zip(fit.modes, MODES):
        assert abs(m.sigma - sigma) < 0.03 and abs(m.f - f) < 0.01


@pytest.mark.parametrize("guesses, message", [
    ([], "f_guesses = [] must be one or more frequencies > 0 Hz"),
    ([-5.0], "f_guesses = [-5.0] must be one or more frequencies > 0 Hz"),
])
def test_bad_guesses_are_one_line_errors(guesses, message):
    t = np.arange(0.0, 0.1, 1e-4)
    with pytest.raises(ValueError) as err:
        fit_free_modes(t, np.sin(t), guesses)
    assert str(err.value) == message


def test_a_window_too_short_for_the_modes_is_an_error():
    t = np.arange(0.0, 0.1, 1e-3)
    with pytest.raises(ValueError, match="too few for 2 modes"):
        fit_free_modes(t, np.sin(t), [100.0, 200.0], t0=0.05)
