"""fenics_barring.analysis on synthetic signals with known answers."""

import numpy as np
import pytest

from fenics_barring import analysis

DT = 1e-4          # s, the solver's output interval
FN = 210.0         # Hz, the paper's vertical eigenfrequency
R = 0.21           # m, outer radius
L = 2 * np.pi * R  # m, circumference
OMEGA = 146.1      # rad/s
C_D = 792.0        # m/s


def growing(t, amplitude, static=-70e-6, drift=30e-6, f=FN, phase=0.3):
    """Core displacement: a static deflection with a drift (m, m/s) plus a sinusoid of amplitude(t)."""
    return static + drift * t + amplitude * np.sin(2 * np.pi * f * t + phase)


@pytest.mark.parametrize("method", ["window", "hilbert"])
def test_exponential_growth_rate(method):
    t = np.arange(0.0, 2.0, DT)
    y = growing(t, 1e-7 * np.exp(3.0 * t))
    te, amp = analysis.amplitude_envelope(t, y, method=method)
    fit = analysis.fit_growth(te, amp, 0.2, 1.8)
    assert fit.sigma == pytest.approx(3.0, rel=5e-3)
    assert fit.r2_log > 0.999 and fit.better == "exponential"
    assert fit.doubling_time == pytest.approx(np.log(2) / 3.0, rel=5e-3)
    # the envelope itself, not only its slope
    mid = (te > 0.5) & (te < 1.5)
    assert np.allclose(amp[mid], 1e-7 * np.exp(3.0 * te[mid]), rtol=0.03)


def test_linear_growth_rate():
    t = np.arange(0.0, 2.0, DT)
    y = growing(t, 1e-7 + 2e-6 * t)
    te, amp = analysis.amplitude_envelope(t, y)
    fit = analysis.fit_growth(te, amp, 0.2, 1.8)
    assert fit.rate_linear == pytest.approx(2e-6, rel=5e-3)
    # a peak-to-peak window of a growing signal reads slightly ahead of its centre
    assert fit.a0_linear == pytest.approx(1e-7 + 2e-6 * 0.2, rel=0.05)
    assert fit.r2_linear > 0.9999 and fit.better == "linear"
    d = fit.to_dict()
    assert d["better"] == "linear" and set(d) >= {"sigma", "rate_linear", "r2_exp", "r2_linear"}


def test_amplitude_at_given_times():
    t = np.arange(0.0, 16.0, 5 * DT)
    y = growing(t, 1e-6 + 0.5e-6 * t)
    amp = analysis.amplitude_at(t, y, [12.0, 15.0, 15.999, 20.0])
    assert amp[:2] == pytest.approx([7e-6, 8.5e-6], rel=0.01)
    assert np.isnan(amp[2]) and np.isnan(amp[3])  # window not inside the record


def test_envelope_resamples_non_uniform_times():
    rng = np.random.default_rng(0)
    t = np.sort(np.arange(0.0, 1.0, DT) + rng.uniform(0, 0.2 * DT, 10000))
    y = growing(t, 1e-6)
    te, amp = analysis.amplitude_envelope(t, y, f0=FN)
    assert np.allclose(amp, 1e-6, rtol=0.01)


def test_waterfall_peak_frequency_and_amplitude():
    t = np.arange(0.0, 10.0, DT)
    y = growing(t, 2e-6, drift=0.0) + 0.3e-6 * np.sin(2 * np.pi * 47.0 * t)
    times, freq, amp = analysis.waterfall(t, y, window=1.0, overlap=0.5, t0=1.0, t1=9.0, fmax=500.0)
    assert freq[-1] <= 500.0 and amp.shape == (times.size, freq.size)
    assert times[0] == pytest.approx(1.5, abs=1e-3) and np.all(np.diff(times) == pytest.approx(0.5))
    peaks = freq[np.argmax(amp, axis=1)]
    assert np.all(np.abs(peaks - FN) <= 1.0)
    assert np.max(amp, axis=1) == pytest.approx(np.full(times.size, 2e-6), rel=0.01)
    k47 = np.argmin(np.abs(freq - 47.0))
    assert amp[:, k47] == pytest.approx(np.full(times.size, 0.3e-6), rel=0.02)


def test_polygon_number_and_resonance_speeds():
    assert analysis.polygon_number(210.0, 2 * np.pi * 23.25) == pytest.approx(210 / 23.25)
    assert round(float(analysis.polygon_number(210.0, OMEGA))) == 9
    assert analysis.rotation_frequency(OMEGA) == pytest.approx(23.25, abs=0.01)
    w = analysis.resonance_speeds(210.0, [9, 10])
    assert w[0] == pytest.approx(2 * np.pi * 210 / 9) and w[0] == pytest.approx(146.6, abs=0.1)


def test_dominant_frequency_still_works():
    t = np.arange(0.0, 0.5, DT)
    assert analysis.dominant_frequency(t, growing(t, 1e-6), fmin=20.0) == pytest.approx(FN, abs=0.2)


def surface_nodes(n=1760, seed=0):
    """Sorted, slightly irregular body-frame coordinates of the outer-surface nodes on [0, L)."""
    rng = np.random.default_rng(seed)
    return np.sort(np.mod(np.arange(n) * L / n + rng.uniform(-0.2, 0.2, n) * L / n, L))


def test_harmonic_content_nine_humps():
    rng = np.random.default_rng(1)
    s = surface_nodes()
    ur = (3.5e-6 + 1e-6 * np.cos(9 * s / R + 0.4) + 0.25e-6 * np.cos(3 * s / R) + 0.1e-6 * np.cos(18 * s / R)
          + rng.normal(0.0, 0.1e-6, s.size))
    h = analysis.harmonic_content(s, ur, nmax=30, circumference=L)
    assert h.dominant == 9
    assert h.mean == pytest.approx(3.5e-6, rel=0.01)
    assert h.amplitudes[8] == pytest.approx(1e-6, rel=0.03)
    assert h.amplitudes[2] == pytest.approx(0.25e-6, rel=0.1)
    assert h.phases[8] == pytest.approx(-0.4, abs=0.05)  # A cos(n s/R - φ)
    assert np.all(np.delete(h.amplitudes, [2, 8, 17]) < 0.05e-6)
    # the default circumference (last node + mean spacing) gives the same order
    assert analysis.harmonic_content(s, ur).dominant == 9


def _periodic(x):
    return (x + 0.5 * L) % L - 0.5 * L


def travelling_profiles(s, times, t0=6.0, s_nip0=0.9, seed=2):
    """Body-frame profiles: a nip dip moving at -ωR and two pulses leaving it at ±c_d (rel. to the material)."""
    rng = np.random.default_rng(seed)
    rows = []
    for t in times:
        s_nip = s_nip0 - OMEGA * R * (t - t0)
        u = 3e-6 - 60e-6 * np.exp(-(_periodic(s - s_nip) / 3e-3) ** 2)
        u += 2e-6 * np.exp(-(_periodic(s - s_nip0 - C_D * (t - t0)) / 2e-3) ** 2)
        u -= 1.5e-6 * np.exp(-(_periodic(s - s_nip0 + C_D * (t - t0)) / 2e-3) ** 2)
        rows.append(u + rng.normal(0.0, 0.05e-6, s.size))
    return np.array(rows)


@pytest.mark.parametrize("direction", [1, -1])
def test_nip_wave_front_speed(direction):
    s = surface_nodes()
    times = 6.0 + np.arange(1, 21) * 2e-5
    ur = travelling_profiles(s, times)
    fit = analysis.front_speed(times, s, ur, direction=direction, circumference=L)
    assert fit.speed_material == pytest.approx(C_D, rel=0.01)
    # relative to the nip, which moves at -ωR in the body frame
    assert fit.nip_speed == pytest.approx(-OMEGA * R, rel=0.02)
    assert fit.speed_rel_nip == pytest.approx(C_D + direction * OMEGA * R, rel=0.01)
    assert fit.r2 > 0.999 and fit.t.size == times.size
    # the nip velocity given as -ωR instead of fitted
    fit2 = analysis.front_speed(times, s, ur, direction=direction, omega=OMEGA, outer_radius=R)
    assert fit2.nip_speed == pytest.approx(-OMEGA * R)
    assert fit2.speed_material == pytest.approx(C_D, rel=0.01)


def test_front_speed_on_a_pattern_with_the_core_translation():
    """Pulses on a 9-hump pattern plus a 70 µm core translation: local and previous-profile baselines."""
    s = surface_nodes()
    times = 6.0 + np.arange(1, 21) * 2e-5
    theta = OMEGA * (times - 6.0) + 0.3
    y = -70e-6 + 2e-6 * np.sin(2 * np.pi * 210.0 * times)
    pattern = 1e-6 * np.cos(9 * s / R)
    translation = analysis.core_translation_radial(s, theta, y, R)
    ur = travelling_profiles(s, times) + pattern + translation
    nip = 0.9 - OMEGA * R * (times - 6.0)  # the minimum of u_r is no longer the nip: give it
    for baseline in ("local", "previous"):
        fit = analysis.front_speed(times, s, ur, direction=1, nip=nip, circumference=L, baseline=baseline)
        assert fit.speed_material == pytest.approx(C_D, rel=0.01), baseline
    # the whole-profile median cannot follow the translation: the front is lost
    fit = analysis.front_speed(times, s, ur, direction=1, nip=nip, circumference=L, baseline="median")
    assert fit.speed_material != pytest.approx(C_D, rel=0.05)
    # subtracting the translation restores the flat profile
    assert np.abs(ur - translation - pattern - travelling_profiles(s, times)).max() < 1e-15


def test_core_translation_radial():
    s = surface_nodes()
    # core 70 µm down: the cover moves +70 µm radially at the nip (φ = -π/2 - θ), -70 µm opposite
    theta = 0.7
    u = analysis.core_translation_radial(s, theta, -70e-6, R)
    k_nip = np.argmin(np.abs(s - analysis.nip_body_coordinate(theta, R)))
    assert u[k_nip] == pytest.approx(70e-6, rel=1e-4)
    assert u.min() == pytest.approx(-70e-6, rel=1e-4)
    # it is an n = 1 harmonic of 70 µm
    assert analysis.harmonic_content(s, u, circumference=L).amplitudes[0] == pytest.approx(70e-6, rel=1e-3)


def test_detached_front_ignores_the_nip_tail():
    s = surface_nodes()
    s_nip = 0.5
    tail = -10e-6 * np.exp(-np.abs(_periodic(s - s_nip)) / 4e-3)  # the nip's deformation, decaying slowly
    assert np.isfinite(analysis.front_distance(s, tail, s_nip, 1, L, exclude=0.01))
    assert np.isnan(analysis.front_distance(s, tail, s_nip, 1, L, exclude=0.01, detached=True))
    pulse = tail + 1e-6 * np.exp(-(_periodic(s - s_nip - 0.2) / 2e-3) ** 2)
    d = analysis.front_distance(s, pulse, s_nip, 1, L, exclude=0.01, detached=True, baseline="local")
    assert 0.2 < d < 0.206


def test_nip_position_and_body_coordinate():
    s = surface_nodes()
    ur = travelling_profiles(s, [6.0 + 1e-4])[0]
    assert analysis.nip_position(s, ur, L) == pytest.approx(0.9 - OMEGA * R * 1e-4, abs=2e-4)
    # θ = 0: the nip (lab angle -π/2) is at s = 3πR/2; it moves at -ωR
    assert analysis.nip_body_coordinate(0.0, R) == pytest.approx(1.5 * np.pi * R)
    assert analysis.nip_body_coordinate(0.01, R) == pytest.approx(1.5 * np.pi * R - 0.01 * R)


def test_front_from_a_fixed_source():
    s = surface_nodes()
    times = np.arange(1, 11) * 1e-5
    ur = np.array([1e-6 * np.exp(-(_periodic(s - 0.2 - 500.0 * t) / 2e-3) ** 2) for t in times])
    fit = analysis.front_speed(times, s, ur, direction=1, nip=0.2, circumference=L, exclude=0.0)
    assert fit.nip_speed == 0.0 and fit.speed_material == pytest.approx(500.0, rel=0.01)
    with pytest.raises(ValueError, match="front was found"):
        analysis.front_speed(times, s, np.zeros_like(ur), nip=0.2, circumference=L)


def test_profile_shift():
    s = surface_nodes()
    u1 = np.cos(9 * s / R) + 0.3 * np.cos(4 * s / R + 1.0)
    u2 = np.cos(9 * (s - 0.004) / R) + 0.3 * np.cos(4 * (s - 0.004) / R + 1.0)
    assert analysis.profile_shift(s, u1, u2, L) == pytest.approx(0.004, abs=2e-4)


def test_von_mises_plane_strain():
    assert analysis.von_mises_plane_strain(1.0, 0.0, 0.0, 0.0) == pytest.approx(1.0)
    assert analysis.von_mises_plane_strain(0.0, 0.0, 1.0, 0.0) == pytest.approx(np.sqrt(3.0))
    assert analysis.von_mises_plane_strain(2.0, 2.0, 0.0, 2.0) == pytest.approx(0.0)


def test_free_and_forced_fit_separates_a_decaying_resonance_from_a_steady_harmonic():
    """0.67 Hz apart (the N = 9 resonance): σ, f and both amplitudes come back from 0.7 s of signal."""
    t = np.arange(0.0, 0.7, 1e-4)
    free = 1e-6 * np.exp(-1.8 * t) * np.cos(2 * np.pi * 208.6 * t + 0.3)
    y = -70e-6 + 2e-6 * t + free + 0.4e-6 * np.cos(2 * np.pi * 209.27 * t + 1.0)
    fit = analysis.fit_free_and_forced(t, y, 209.27)
    assert fit.sigma == pytest.approx(-1.8, rel=1e-6) and fit.f == pytest.approx(208.6, rel=1e-9)
    assert fit.free_amplitude == pytest.approx(1e-6, rel=1e-6)
    assert fit.forced_amplitude == pytest.approx(0.4e-6, rel=1e-6)
    assert analysis.fit_free_and_forced(t, -70e-6 + free, 209.27).forced_amplitude < 1e-15


def test_free_vibration_fit_forces_a_seeded_roll_at_its_stated_order():
    """At 160 rad/s the free vibration (208.6 Hz) lies nearest 8 f_r, but a roll seeded with 9 lobes is forced at
    9 f_r (229.2 Hz): the fit takes the stated order and recovers σ and both amplitudes."""
    from fenics_barring import config
    omega = 160.0
    case = config.load_case("default", ["rotation.schedule=constant", f"rotation.omega={omega}",
                                        "imperfection.cover_harmonics=[[9, 1e-6, 0.0]]", "end_time=0.6"])
    f9 = 9 * omega / (2 * np.pi)
    t = np.arange(0.0, 0.6, 1e-4)
    y = -70e-6 + 8e-6 * np.exp(-1.0 * t) * np.cos(2 * np.pi * 208.6 * t) + 0.3e-6 * np.cos(2 * np.pi * f9 * t + 0.5)
    cols = {"t": t, "y": y, "omega": np.full_like(t, omega)}
    fit = analysis.free_vibration_fit(cols, case, t0=0.05)
    assert fit.forced_frequency == pytest.approx(f9, rel=1e-12)
    assert fit.sigma == pytest.approx(-1.0, rel=1e-5) and fit.forced_amplitude == pytest.approx(0.3e-6, rel=1e-4)
