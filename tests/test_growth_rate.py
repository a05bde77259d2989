"""The growth-rate estimator of ``assess`` (fenics_barring.assessment.growth_rate) on records whose σ is known:
damped sinusoids at and beside the N-th resonance, two hybridised roots, noise; its standard error covers the
truth; a record that cannot tell σ says so."""

import math

import numpy as np
import pytest

from fenics_barring.assessment import growth_rate

DT = 1e-4            # the explicit runs' output interval (s)
T0, T1 = 0.02, 0.3   # the fit window of assess (s)
F = 206.3            # a nipped core frequency (Hz)


def record(modes, noise=0.01, seed=0, t1=T1):
    """y(t) over [0, t1]: a relaxing static deflection, the damped vibrations ``modes`` = [(σ, f, A µm, φ)],
    a 3-kHz contact ripple and white noise of ``noise`` times the first mode's amplitude."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, t1 + 0.5 * DT, DT)
    y = -60e-6 * (1.0 - 0.05 * np.exp(-t / 0.08))
    for s, f, a, phi in modes:
        y += a * 1e-6 * np.exp(s * (t - T0)) * np.cos(2 * np.pi * f * (t - T0) + phi)
    y += 0.2e-6 * np.cos(2 * np.pi * 3000.0 * t)
    y += noise * modes[0][2] * 1e-6 * rng.standard_normal(t.size)
    return t, y


@pytest.mark.parametrize("sigma", [-2.0, -0.3, 0.0, 0.05, 0.3, 2.0])
@pytest.mark.parametrize("detune", [0.0, 0.2, 1.0, 5.0])
def test_a_single_root_at_and_beside_resonance(sigma, detune):
    """No steady line in a round roll's record: σ of one damped vibration within 0.05 1/s and 3 standard errors,
    whether or not f equals N f_r (the old free + forced fit turned σ = −0.30 at f = N f_r into +0.24)."""
    t, y = record([(sigma, F + detune, 5.0, 0.7)], seed=int(100 + 10 * sigma + 10 * detune))
    e = growth_rate.estimate(t, y, T0, T1)
    assert e.determined, e.reason
    assert abs(e.sigma - sigma) <= 0.05
    assert abs(e.sigma - sigma) <= 3 * e.sigma_err
    assert e.f == pytest.approx(F + detune, abs=0.05)


def test_two_hybridised_roots_the_growing_one_decides():
    """At resonance the core root and a memory root hybridise into two vibrations 1.1 Hz apart (the over-viscous
    cover at 146 rad/s: +1.74 1/s at 6.6 µm and −5.95 1/s at 2.5 µm): the estimate is the growing one; a single
    damped sinusoid through both misses it by more than 0.2 1/s."""
    t, y = record([(1.74, 208.18, 6.6, 0.3), (-5.95, 209.28, 2.5, 2.1)], seed=3)
    e = growth_rate.estimate(t, y, T0, T1)
    assert e.determined and len(e.modes) == 2
    assert abs(e.sigma - 1.74) <= 0.05 and abs(e.sigma - 1.74) <= 3 * e.sigma_err
    assert e.f == pytest.approx(208.18, abs=0.05)
    one = growth_rate.estimate(t, y, T0, T1, max_modes=1)
    assert abs(one.sigma - 1.74) > 0.2   # the bias the second root removes


@pytest.mark.slow
def test_the_standard_error_covers_the_truth():
    """Over 60 noisy records (σ, detuning, phase at random; 3 % noise) the error in units of the stated
    standard error has an RMS near 1, and 99 % lie within 3 standard errors."""
    rng = np.random.default_rng(42)
    z = []
    for k in range(60):
        s, d, phi = rng.uniform(-2, 2), rng.uniform(0, 2), rng.uniform(0, 2 * np.pi)
        t, y = record([(s, F + d, 5.0, phi)], noise=0.03, seed=100 + k)
        e = growth_rate.estimate(t, y, T0, T1)
        z.append((e.sigma - s) / e.sigma_err)
    z = np.asarray(z)
    assert 0.6 < math.sqrt(np.mean(z**2)) < 1.5
    assert np.mean(np.abs(z) <= 3.0) >= 0.98


def test_a_record_that_cannot_tell_sigma_says_so():
    """25 ms of a vibration buried in noise of its own size: the error exceeds what tells a sign; undetermined."""
    t, y = record([(0.3, F, 1.0, 0.0)], noise=1.0, seed=7, t1=0.045)
    e = growth_rate.estimate(t, y, T0, 0.045)
    assert not e.determined and e.reason
    assert e.sigma_err > growth_rate.SIGMA_ERR_MAX


def test_a_stated_line_is_fitted_beside_the_vibration():
    """With an imperfection's steady line 1 Hz from the vibration (a roll with a stated harmonic), both are fitted:
    σ within 0.05 1/s."""
    t, y = record([(-0.8, F, 5.0, 0.4)], seed=11)
    tt = np.arange(0.0, T1 + 0.5 * DT, DT)
    y = y + 2e-6 * np.cos(2 * np.pi * (F + 1.0) * tt + 1.0)
    e = growth_rate.estimate(t, y, T0, T1, lines=(F + 1.0,), f_guess=F)
    assert abs(e.sigma + 0.8) <= 0.05


def test_too_short_a_record_is_refused():
    t, y = record([(0.0, F, 5.0, 0.0)], t1=0.03)
    with pytest.raises(ValueError, match="0.02 s"):
        growth_rate.estimate(t, y, 0.02, 0.03)


@pytest.mark.parametrize("omega", ["144.5", "162.5"])
def test_a_clean_explicit_record_is_one_decaying_vibration(omega):
    """Recorded explicit runs (tests/data/kicked-paper-cover-coarse-OMEGA.npz: the paper cover on the round coarse
    mesh, kicked, 0.3 s, `assess`'s settings) are one decaying vibration: a second one of 0.2 % of the amplitude
    and an undetermined rate (+6.9 ± 3.7 1/s at 144.5 rad/s, which once passed as the record's σ) is not kept,
    and the single vibration's fit is not left where it started (162.5 rad/s: once stuck at R² 0.987); σ agrees
    with the log-slope of the band-passed record's Hilbert envelope, an independent measure."""
    from pathlib import Path

    from scipy.signal import butter, hilbert, sosfiltfilt
    data = np.load(Path(__file__).parent / "data" / f"kicked-paper-cover-coarse-{omega}.npz")
    t, y = data["t"], data["y_um"] * 1e-6
    e = growth_rate.estimate(t, y, T0, T1)
    assert e.determined and len(e.modes) == 1
    band = sosfiltfilt(butter(4, [150, 260], btype="band", fs=1 / np.median(np.diff(t)), output="sos"), y)
    inside = (t >= 0.05) & (t <= 0.27)
    slope = np.polyfit(t[inside], np.log(np.abs(hilbert(band))[inside]), 1)[0]
    assert slope < -1.0 and abs(e.sigma - slope) <= 0.1
