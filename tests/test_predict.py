"""The barring predictor: static nip (fenics_barring.nip) and delay model (fenics_barring.predict).

Quick checks of the numerics on synthetic models (exact exponential integrals, Newton on a
delay equation with Lambert-W roots, completeness of the roots by the argument principle),
the FE nip on the coarse mesh (elastic cover ⇒ no instability; the cache), the CLI, and
one comparison with explicit runs: f_n from the nip stiffness against the FFT of the
kicked core (coarse mesh, elastic cover, at rest and rolling), within 5 %.
"""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.special import lambertw

from fenics_barring import config
from fenics_barring.predict import (DelayModel, SpeedKernel, exp_integral, newton, parse_range, resonance_peaks,
                                    stability_map)
from fenics_barring.predict.delay_model import retardation_factors

ELASTIC = ["material.g=[]", "material.k=[]", "material.tau=[]"]


def synthetic_model(g=(0.03, 0.04, 0.04, 0.04), taus=(1e-4, 0.1, 1.0, 100.0), kind="fe"):
    """A roll like the paper's on a smooth synthetic kernel w_τ = g_τ k_n (1 - (Δ/Δ0)²)² over |Δ| < Δ0."""
    k_n, dpsi, d0 = 9.7e8, 1e-3, 0.02
    x = dpsi * np.arange(int(d0 / dpsi) + 3)
    shape = np.clip(1 - (x / d0) ** 2, 0, None) ** 2
    w = np.array([gi * k_n * shape for gi in g])
    return DelayModel(mass=572.0, damping=84.0, spring=51.8e6, k_n=k_n, taus=np.array(taus, float), w=w,
                      dpsi=dpsi, kind=kind)


def test_the_map_marks_the_resonance_of_the_explicit_runs(tmp_path, monkeypatch):
    """ω_9 is labelled at 2π f/9 of the explicit runs' median frequency when they are drawn (206.3 Hz:
    144.03 rad/s), at the core root's without them; never at the elastic nip's f_n, which is stiffer."""
    import matplotlib.pyplot as plt

    from fenics_barring.predict import report
    model = synthetic_model()
    m = stability_map(model, np.arange(138.0, 156.0, 2.0))
    figures = []
    monkeypatch.setattr(plt, "close", lambda fig=None: figures.append(fig) if hasattr(fig, "axes") else None)
    explicit = [{"label": "round medium", "omega": [146.0, 150.0], "sigma": [-1.5, -1.4], "freq_hz": [206.2, 206.4],
                 "r2": [0.9999, 0.9999]}]
    report.plot_map(m, model, tmp_path / "with", ("png",), explicit=explicit)
    report.plot_map(m, model, tmp_path / "without", ("png",))
    fc = float(np.nanmedian(m.core_freq))
    for fig, f in zip(figures, (206.3, fc)):
        (w9,) = [t.xy[0] for t in fig.axes[0].texts if t.get_text() == "ω_9"]
        assert w9 == pytest.approx(2 * np.pi * f / 9)
        assert abs(w9 - 2 * np.pi * model.natural_frequency / 9) > 0.1


#: the free coarse mesh and a perfect roll, where these figures were measured (the shipped default is round
#: and states an imperfection)
FREE_COARSE = ["mesh.preset=coarse", "mesh.sectors=0", "imperfection.cover_harmonics=[]"]


def coarse_nip(overrides, cache):
    from fenics_barring.nip import nip_result
    case = config.load_case("default", [*FREE_COARSE, *overrides])
    return case, nip_result(case, directory=cache)


# --- numerics ------------------------------------------------------------------------------


def test_exp_integral_is_exact_for_piecewise_linear_kernels():
    h = 0.01
    w = np.array([1.0, 0.7, 0.2, 0.5, 0.0])
    for b in (0.0, 3.0 - 40j, 300.0 + 5j, -2.0 + 1j):
        def f(t, part):
            v = np.exp(-b * t) * np.interp(t, h * np.arange(w.size), w)
            return v.real if part == "re" else v.imag
        ref = sum(quad(f, h * j, h * (j + 1), args=(p,), epsabs=1e-14)[0] * (1 if p == "re" else 1j)
                  for j in range(w.size - 1) for p in ("re", "im"))
        assert exp_integral(np.array([b]), h, w)[0] == pytest.approx(ref, rel=1e-10, abs=1e-14)


def test_newton_finds_the_lambert_w_roots_of_a_delay_equation():
    """x'(t) = a x(t - τ): s = a e^{-sτ}, roots s_k = W_k(aτ)/τ."""
    a, tau = -3.0, 0.5
    exact = np.array([lambertw(a * tau, k) / tau for k in range(-3, 4)])
    s, ok = newton(lambda z: z - a * np.exp(-z * tau), exact * (1 + 0.05) + 0.2j)
    assert ok.all()
    np.testing.assert_allclose(s, exact, rtol=1e-10)


def test_delay_model_reproduces_the_analytic_roots_of_a_point_delay():
    """The 'sketch' model without mass, c s + K − k_n ρ e^{−sT} = 0, has the roots s = −K/c + W_k(b T)/T,
    b = k_n ρ e^{KT/c}/c; the model's own root search (grid starts in every band) finds the branches k = 1…5."""
    c, K, knr, omega = 1.0, 2.0, 1.5, 2 * math.pi  # T = 1 s
    model = DelayModel(mass=0.0, damping=c, spring=0.0, k_n=K, kind="sketch", rho_fixed=knr / K)
    T = 2 * math.pi / omega
    b = knr / c * math.exp(K * T / c)
    roots = model.roots(omega, n_max=5, sigma_min=-50.0)
    found = np.array([r.s for r in roots])
    for k in range(1, 6):
        exact = -K / c + lambertw(b * T, k) / T
        assert np.min(np.abs(found - exact)) < 1e-8 * abs(exact)
    assert abs(model.characteristic(found, omega)).max() < 1e-9


def test_power_series_of_the_kernel_matches_the_exact_integrals():
    model = synthetic_model()
    omega = 146.1
    sk = SpeedKernel(model, omega, s_max=3000.0)
    s = np.array([1j * 1300, -1 + 2000j, 5 + 50j, -150 + 2500j])
    _, near, far, _ = sk._terms(s)
    for j, tau in enumerate(model.taus):
        b = (s + 1 / tau) / omega
        ref_near = exp_integral(b, model.dpsi, model.w[j]) / (omega * tau)
        ref_far = (np.exp(-b * (2 * math.pi - sk.theta_end)) * exp_integral(b, model.dpsi, model.w[j][::-1])
                   / (omega * tau))
        np.testing.assert_allclose(near[j], ref_near, rtol=1e-9)
        np.testing.assert_allclose(far[j], ref_far, rtol=1e-9, atol=1e-300)


def test_retardation_factors_are_the_creep_recovery_rates():
    """β/τ are the rates at which a laterally constrained column at zero stress recovers: one term exactly
    1 − p (E∞/E0 of the P-wave modulus); two terms far apart the eigenvalues of H' = diag(1/τ)(1 pᵀ − I) H."""
    G0, K0 = 1.0e9, 3.0e9
    M = K0 + 4 * G0 / 3
    beta = retardation_factors([0.1], [0.6], [0.2], G0, K0)
    np.testing.assert_allclose(beta, [1 - (0.2 * K0 + 0.6 * 4 * G0 / 3) / M], rtol=1e-14)
    taus, g, k = np.array([1.0, 1e-4]), np.array([0.3, 0.2]), np.array([0.1, 0.4])
    p = (k * K0 + g * 4 * G0 / 3) / M
    rates = -np.linalg.eigvals(np.diag(1 / taus) @ (np.outer(np.ones(2), p) - np.eye(2))).real
    np.testing.assert_allclose(np.sort(retardation_factors(taus, g, k, G0, K0) / taus), np.sort(rates), rtol=1e-3)


def test_the_memory_decays_at_the_retardation_rate_between_passages():
    """D(s) with β ≠ 1 against its definition summed revolution by revolution: the copy of the kernel at u ≈ mT
    decays as e^{−(s + 1/τ)(u − mT)} e^{−(s + β/τ) mT} (in the nip at 1/τ, between the passages at β/τ)."""
    model = synthetic_model(g=(0.6, 0.03), taus=(0.1, 1e-4))
    model.retardation = np.array([0.4, 0.97])
    omega, T = 146.1, 2 * math.pi / 146.1
    s = np.array([-2.0 + 1300j, 0.5 + 1320j, -3.0 + 9 * omega * 1j])  # Re s > −β/τ: the sum converges
    ref = model.mass * s**2 + model.damping * s + model.spring + model.k_n
    for j, (tau, beta) in enumerate(zip(model.taus, model.retardation)):
        b = (s + 1 / tau) / omega
        near = exp_integral(b, model.dpsi, model.w[j])  # the passage: θ = ωu ∈ [0, Θ]
        arrive = exp_integral(-b, model.dpsi, model.w[j])  # a copy's incoming side, θ = 2πm − x
        copies = sum(np.exp(-(s + beta / tau) * m * T) for m in range(1, 2000))
        ref -= (near * (1 + copies) + arrive * copies) / (omega * tau)
    np.testing.assert_allclose(model.characteristic(s, omega), ref, rtol=1e-7)


def winding_number(f, corners, n=20000):
    total = 0.0
    for a, b in zip(corners, corners[1:] + corners[:1]):
        z = a + (b - a) * np.linspace(0.0, 1.0, n)
        phase = np.unwrap(np.angle(f(z)))
        total += phase[-1] - phase[0]
    return total / (2 * math.pi)


@pytest.mark.parametrize("omega", [120.0, 146.1])
def test_the_root_search_finds_every_root_of_a_band(omega):
    """Argument principle on E (D without its poles) over Re s ∈ [−150, 50] in bands around the core root."""
    model = synthetic_model()
    sk = SpeedKernel(model, omega, s_max=30 * omega)
    roots = model.roots(omega)
    core = [r for r in roots if r.origin == "core"]
    assert len(core) == 1
    for N in (1, core[0].polygon - 1, core[0].polygon, core[0].polygon + 1):
        lo, hi = (N - 0.5) * omega, (N + 0.5) * omega
        count = winding_number(sk.E, [-150 + 1j * lo, 50 + 1j * lo, 50 + 1j * hi, -150 + 1j * hi])
        found = [r for r in roots if r.polygon == N and r.growth > -150]
        assert round(count) == len(found), (N, count, [r.s for r in found])
        assert abs(count - round(count)) < 1e-3


def test_a_strongly_relaxing_slow_cover_is_predicted_unstable_near_its_resonance():
    """The map detects instability: a single slow Prony term with a large weight regenerates more than it decays
    just below ω_N (r > 1 ⇔ σ > 0), and is stable far from it."""
    model = synthetic_model(g=(0.6,), taus=(1.0,))
    peak = resonance_peaks(model, [9])[0]
    assert peak.regeneration > 1.0 and peak.sigma > 0.0
    assert peak.omega_core - 1.0 < peak.omega < peak.omega_core
    far = stability_map(model, [peak.omega - 5.0])
    assert np.nanmax(far.sigma) < 0.0


def test_parse_range():
    np.testing.assert_allclose(parse_range("140:150:2.5"), [140, 142.5, 145, 147.5, 150])
    np.testing.assert_allclose(parse_range("146.1"), [146.1])
    for bad in ("150:140:1", "1:2", "a:b:c", "140:150:0", "-1"):
        with pytest.raises(ValueError):
            parse_range(bad)


# --- the FE nip ------------------------------------------------------------------------------


def test_the_map_of_an_elastic_cover_shows_no_instability(nip_cache):
    case, nip = coarse_nip(ELASTIC, nip_cache)
    model = DelayModel.from_nip(nip, case)
    assert model.taus.size == 0
    m = stability_map(model, parse_range("100:200:5"))
    assert np.nanmax(m.sigma) < 0.0
    np.testing.assert_allclose(m.core_sigma, -case.core.damping / (2 * nip.mass), rtol=1e-9)
    np.testing.assert_allclose(m.core_freq, nip.frequency, rtol=1e-6)
    assert np.isnan(m.regeneration).all()


def test_static_nip_of_the_coarse_mesh(nip_cache):
    """The static solve's placement 0 is the explicit model at rest (measured: 67.15 µm, 200.7 Hz); the
    placement average is the rolling nip, near the independent reference (67.4 µm, k + k_n = 9.85e8 N/m)."""
    case, nip = coarse_nip(ELASTIC, nip_cache)
    assert 1e6 * nip.deflection_placement0 == pytest.approx(67.15, abs=0.1)
    assert nip.frequency_placement0 == pytest.approx(200.7, rel=0.005)
    assert 1e6 * nip.static_deflection == pytest.approx(67.4, rel=0.02)
    assert nip.spring + nip.stiffness == pytest.approx(9.85e8, rel=0.06)
    assert 2.5e-3 < nip.nip_width / 2 < 4e-3
    assert nip.kernel_raw_zero == pytest.approx(np.mean(nip.stiffness_fixed_set), rel=0.02)
    assert nip.mass == pytest.approx(case.core.total_mass, rel=1e-3)
    # cached: the same result again, read from the JSON file (the key ignores the Prony series)
    _, again = coarse_nip([], nip_cache)
    assert again.stiffness == nip.stiffness and again.key == nip.key


def test_viscoelastic_cover_on_the_coarse_mesh(nip_cache):
    """Paper Prony series: every root decays; the polygon-N imprint is fed back most just below 2π f_core/N."""
    case, nip = coarse_nip([], nip_cache)
    model = DelayModel.from_nip(nip, case)
    m = stability_map(model, parse_range("140:150:2"))
    assert np.nanmax(m.sigma) < 0.0
    assert np.all((m.core_sigma < -1.0) & (m.core_sigma > -2.5))  # explicit runs: -1.6 … -2.0 1/s
    assert np.all(np.abs(m.core_freq / 208.6 - 1) < 0.01)  # explicit runs: 208.5 … 208.7 Hz
    peak = resonance_peaks(model, [9])[0]
    assert peak.omega_core - 0.5 < peak.omega < peak.omega_core
    assert 0.0 < peak.regeneration < 1.0


@pytest.mark.slow
def test_cli_predict(run_cli, tmp_path, nip_cache):
    # an explicit sweep's table (sweep.collect's fields): drawn on the map, set beside the core root
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    (sweep / "sweep.json").write_text(json.dumps({"case": "fake", "omega": [146.0, 144.0], "sigma": [0.4, -1.5],
                                                  "freq_hz": [209.0, 208.0], "fit_r2": [0.99, 0.98],
                                                  "runs": ["omega-146.00", "omega-144.00"]}))
    (sweep / "omega-146.00").mkdir()   # the label names the mesh: sweeps of one case on two meshes
    (sweep / "omega-146.00" / "summary.json").write_text(json.dumps({"elements": 4736}))
    res = run_cli(["predict", "--case", "default", "--omega", "144:146:1", "--cache-dir", nip_cache,
                   "--out", tmp_path / "p", "--sweep", sweep])
    assert res.returncode == 0, res.stderr
    assert "most unstable over the range" in res.stdout and "resonance N = 9" in res.stdout
    out = json.loads((tmp_path / "p" / "prediction.json").read_text())
    assert out["most_unstable"]["N"] in (8, 9) and out["resonance_peaks"][0]["N"] == 9
    rows, m = out["explicit"], out["map"]
    assert [r["omega"] for r in rows] == [144.0, 146.0] and [r["sigma"] for r in rows] == [-1.5, 0.4]
    for r in rows:   # the core root at the explicit speed, and the sign test against it
        k = m["omega"].index(r["omega"])
        assert r["predicted_core_sigma"] == pytest.approx(m["core_sigma"][k], rel=1e-12)
        assert r["same_sign"] == (r["sigma"] * m["core_sigma"][k] > 0)
    assert "explicit fake, 4736 elements at omega = 146.00 rad/s: sigma = +0.400 1/s" in res.stdout
    missing = run_cli(["predict", "--omega", "144:146:1", "--cache-dir", nip_cache, "--out", tmp_path / "r",
                       "--sweep", tmp_path / "nowhere"])
    assert missing.returncode == 2 and missing.stderr.count("\n") == 1 and "sweep.json" in missing.stderr
    assert not (tmp_path / "r").exists()
    assert (tmp_path / "p" / "stability_map.png").stat().st_size > 0
    assert (tmp_path / "p" / "stability_map.pdf").stat().st_size > 0
    bad = run_cli(["predict", "--omega", "150:140:1", "--cache-dir", nip_cache, "--out", tmp_path / "q"])
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and "--omega" in bad.stderr


# --- against the explicit model ------------------------------------------------------------------


@pytest.mark.slow
def test_nip_frequency_matches_the_explicit_fft(tmp_path, nip_cache):
    """Elastic cover, coarse mesh, kicked core: at rest the explicit model is placement 0 of the static solve,
    rolling at 146.1 rad/s it sees the placement average. f_n from the nip stiffness within 5 % of the FFT
    (measured: 200.66 vs 200.66 Hz at rest, 213.00 vs 213.02 Hz rolling)."""
    # the static solve is small-strain: compare with the explicit model's linear kinematics
    common = [*ELASTIC, *FREE_COARSE, "solver.kinematics=linear", "rotation.schedule=constant", "load.ramp_time=0.005",
              "load.kick_impulse=1.5", "load.kick_time=0.015", "end_time=0.1", "output.interval=2e-5",
              "output.xdmf_interval=0", "output.progress=false"]
    def start(omega):  # a run of its own (one rank): both side by side, while the nip is solved here
        sets = [a for s in [*common, f"rotation.omega={omega}"] for a in ("--set", s)]
        return subprocess.Popen([sys.executable, "-m", "fenics_barring", "run", "--case", "default", "--no-plots",
                                 "--out", str(tmp_path / f"w{omega}"), *sets],
                                stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)

    runs = {omega: start(omega) for omega in (0.0, 146.1)}
    case0, nip = coarse_nip(ELASTIC, nip_cache)
    for omega, f_pred in ((0.0, nip.frequency_placement0), (146.1, nip.frequency)):
        stderr = runs[omega].communicate(timeout=900)[1]
        assert runs[omega].returncode == 0, stderr[-2000:]
        summary = json.loads((tmp_path / f"w{omega}" / "summary.json").read_text())
        assert summary["vertical_frequency_hz"] == pytest.approx(f_pred, rel=0.05)
        assert summary["vertical_frequency_hz"] == pytest.approx(f_pred, rel=0.005)  # the measured agreement


def test_cover_modes_lie_far_above_the_roll_and_its_speeds():
    """The cover on its rigid core: the lowest family starts at about c_s/4h (13.6 kHz) and the critical
    speeds 2π f/n of its travelling waves exceed ten times the barring speed."""
    from fenics_barring.nip import cover_modes
    case = config.load_case("default", ["mesh.preset=coarse"])
    modes = cover_modes(case, nev=40)
    c_s = math.sqrt(case.material.G0 / case.material.density)
    assert modes.frequency[0] == pytest.approx(c_s / (4 * case.geometry.thickness), rel=0.05)
    assert modes.n[0] == 0 and max(modes.n) >= 10
    assert min(c for c in modes.critical_speed if math.isfinite(c)) > 10 * 146.1
