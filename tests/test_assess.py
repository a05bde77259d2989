"""``assess``: the scan's bands and speeds, the classes by size and the verdict, the margins, the numerical
damping's bias, the forced response against closed forms; the command's bad input; the files and keys of the test
run's one real assessment (tests/pool_assessment.py) and its rerun; the whole pipeline on runs of known rate ("bars"
and "no barring")."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from fenics_barring import cli, config
from fenics_barring.assessment import margins, rules, scan
from fenics_barring.assessment.forced import forced_response
from fenics_barring.numerical_damping import (MIN_DECAY_RATE, StiffnessDamping, cover_decay_rate, needs_damping,
                                              prony_decay_rate)
from fenics_barring.predict import DelayModel
from tests.pool_assessment import TINY

F_N = 202.4        # an explicit nipped frequency (Hz)
WINDOW = 0.28      # the fit window of assess (s)


# ---------------------------------------------------------------------------------- the scan
def test_every_band_with_its_resonance_in_the_range_is_scanned():
    """ω_N = 2π f_n/N: over 130–165 rad/s (± 3 %) at 202.4 Hz the bands N = 8 (158.96), 9 (141.30) and 10
    (127.17, within 3 % of 130) resonate; N = 7 (181.67) and 11 (115.61) do not."""
    b = scan.bands(F_N, 130.0, 165.0)
    assert [x["N"] for x in b] == [10, 9, 8]
    for x in b:
        assert x["omega_N"] == pytest.approx(2 * math.pi * F_N / x["N"], rel=1e-12)
    speeds = scan.speeds(b, [], 146.1, 130.0, 165.0)
    w = np.array([s["omega"] for s in speeds])
    assert {146.1, 130.0, 165.0} <= set(w.tolist())
    for x in b:   # a grid point within half a step of every resonance, the band ± 3 rad/s covered
        assert np.min(np.abs(w - x["omega_N"])) <= 0.5 * scan.STEP + 1e-9
        inside = np.sort(w[(w >= x["omega_N"] - 3.0) & (w <= x["omega_N"] + 3.0)])
        assert np.max(np.diff(inside)) <= scan.STEP + 1e-9 and inside.size >= 12
    with pytest.raises(ValueError, match="scan step"):
        scan.speeds(b, [], 146.1, 130.0, 165.0, step=1.0)


def test_a_wrong_predictor_cannot_hide_a_growing_band():
    """The explicit roll grows only within ±0.7 rad/s of ω_9 = 141.30 while the predictor points at 150–152
    rad/s: the scan runs the true window anyway and the verdict is "bars"; it also names the predictor's error."""
    b = scan.bands(F_N, 130.0, 165.0)
    pw = [{"N": 9, "lo": 150.0, "hi": 152.0}]
    speeds = scan.speeds(b, pw, 146.1, 130.0, 165.0)
    w9 = 2 * math.pi * F_N / 9

    def sigma(w):  # the explicit rate: a growing window at the resonance, decaying elsewhere
        return 0.6 - 1.2 * ((w - w9) / 0.7) ** 2 if abs(w - w9) < 3 else -1.5

    rows = [{**s, "sigma": sigma(s["omega"]), "class": rules.classify(sigma(s["omega"]), 0.05, WINDOW)}
            for s in speeds]
    bands = [{"N": x["N"], "speeds": [r["omega"] for r in rows if r["N"] == x["N"]],
              "classes": [r["class"] for r in rows if r["N"] == x["N"]]} for x in b]
    v, why = rules.verdict(bands)
    assert v == "bars" and "N = 9" in why
    assert any(141.0 <= r["omega"] <= 141.6 and r["class"] == "grows" for r in rows)


def test_the_deciding_speeds_are_the_largest_sigma_and_the_one_nearest_zero():
    rows = [{"omega": 140.0, "sigma": -1.0}, {"omega": 141.0, "sigma": 0.4}, {"omega": 142.0, "sigma": -0.05},
            {"omega": 143.0, "sigma": float("nan")}]
    assert scan.deciding_speeds(rows) == [141.0, 142.0]


# ---------------------------------------------------------------------------------- classes and verdict
def test_the_resolution_of_a_window():
    """A rate resolved over T changes the amplitude by more than 3 %: ln(1.03)/T."""
    assert rules.resolution(WINDOW) == pytest.approx(math.log(1.03) / 0.28)
    assert math.exp(rules.resolution(WINDOW) * WINDOW) == pytest.approx(1.03)


@pytest.mark.parametrize("sigma, u, determined, expected", [
    (0.30, 0.10, True, "grows"),        # 3 u and above the resolution (0.106 1/s)
    (-0.30, 0.10, True, "decays"),
    (0.30, 0.20, True, "marginal"),     # within 2 u
    (0.08, 0.01, True, "marginal"),     # well determined, but below the window's resolution
    (-0.08, 0.01, True, "marginal"),
    (1.50, 0.05, False, "unresolved"),  # the record does not determine σ
    (float("nan"), 0.1, True, "unresolved"),
    (0.5, float("nan"), True, "unresolved"),
])
def test_a_speed_is_classed_by_the_size_of_its_rate(sigma, u, determined, expected):
    assert rules.classify(sigma, u, WINDOW, determined) == expected


def test_the_uncertainty_adds_its_parts_in_quadrature():
    assert rules.uncertainty(0.03, 0.04) == pytest.approx(0.05)
    assert rules.uncertainty(0.02, 0.03, 0.06, 0.0) == pytest.approx(0.07)
    assert rules.uncertainty(0.05, float("nan"), None) == pytest.approx(0.05)   # checks that did not run
    assert math.isnan(rules.uncertainty(float("nan"), 0.1))


def test_the_verdict_needs_every_band_to_decay():
    def band(N, *classes):
        return {"N": N, "speeds": [140.0 + k for k in range(len(classes))], "classes": list(classes)}

    assert rules.verdict([band(9, "decays", "decays"), band(8, "decays")])[0] == "no barring"
    v, why = rules.verdict([band(9, "decays", "marginal"), band(8, "decays")])
    assert v == "unresolved" and "band N = 9" in why and "marginal" in why
    assert rules.verdict([band(9, "decays", "unresolved"), band(8, "grows")])[0] == "bars"
    v, why = rules.verdict([band(9, "decays")], slow_growth_bands=[9])
    assert v == "unresolved" and "slow memory root" in why
    # the speeds in no band (the case's own, the range's ends) count too: no "no barring" over unresolved speeds
    v, why = rules.verdict([], outside=band(None, "unresolved", "decays"))
    assert v == "unresolved" and "outside the bands" in why
    assert rules.verdict([band(9, "decays")], outside=band(None, "grows"))[0] == "bars"
    assert rules.verdict([band(9, "decays")], outside=band(None, "decays"))[0] == "no barring"


# ---------------------------------------------------------------------------------- margins
def test_the_speed_margin_is_the_nearest_growing_speed_in_rad_s_and_m_min():
    rows = [{"omega": w, "class": c} for w, c in [(138.0, "decays"), (140.0, "grows"), (150.0, "decays"),
                                                 (160.0, "grows"), (162.0, "marginal")]]
    m = margins.speed_margin(rows, 146.0, 0.21)
    assert (m["below"], m["above"], m["margin_rad_s"]) == (140.0, 160.0, 6.0)
    assert m["margin_m_min"] == pytest.approx(6.0 * 0.21 * 60.0)   # surface speed: ω R, per minute
    none = margins.speed_margin([{"omega": 140.0, "class": "decays"}], 146.0, 0.21)
    assert none["margin_rad_s"] is None and "beyond the scanned speeds" in none["statement"]


def test_the_decaying_interval_around_the_case_speed_stops_at_a_gap_or_a_speed_that_does_not_decay():
    """Every scanned speed from lo to hi decays, neighbours a scan step apart (146.1 is the case's own speed
    between the 0.5-rad/s grid points); a marginal speed or a gap wider than the step ends it."""
    rows = [{"omega": w, "class": c} for w, c in [(141.0, "decays"), (143.0, "marginal"), (143.5, "decays"),
                                                 (144.0, "decays"), (144.5, "decays"), (145.0, "decays"),
                                                 (145.5, "decays"), (146.0, "decays"), (146.1, "decays"),
                                                 (146.5, "decays"), (147.0, "decays"), (159.0, "decays")]]
    assert margins.decaying_interval(rows, 146.1, 0.5) == (143.5, 147.0)
    m = margins.speed_margin(rows, 146.1, 0.21, 0.5)
    assert m["decays_m_min"] == pytest.approx([(146.1 - 143.5) * 0.21 * 60.0, (147.0 - 146.1) * 0.21 * 60.0])
    rows[8]["class"] = "marginal"
    assert margins.decaying_interval(rows, 146.1, 0.5) is None


def test_admissible_factor_and_the_scaled_cover():
    mat = config.Material(g=(0.2, 0.3), k=(0.1, 0.5), tau=(0.01, 1.0))
    # the relaxed modulus stays above 5 % of the instantaneous one: scaling the 0.01-s term, Σg = 0.3 + 0.2 F
    # <= 0.95 → F <= 3.25; Σk = 0.5 + 0.1 F <= 0.95 → F <= 4.5; both terms: Σk = 0.6 F <= 0.95
    assert margins.E_INF_FLOOR == 0.05
    assert margins.admissible_factor(mat, [0.01]) == pytest.approx(3.25)
    assert margins.admissible_factor(mat, [0.01, 1.0]) == pytest.approx(0.95 / 0.6)
    sets = margins.scaled_material(mat, [0.01], 2.0)
    scaled = config.load_case("default", ["material.tau=[0.01, 1.0]", *sets]).material
    assert scaled.g == pytest.approx((0.4, 0.3)) and scaled.k == pytest.approx((0.2, 0.5))
    assert list(margins.near_revolution([1e-3, 1e-2, 1.0, 10.0], 2 * math.pi / 0.04)) == [False, True, True, False]


def test_first_crossing_is_the_first_sign_change_of_the_scan():
    # φ(F) = (F − 2)(F − 5): the first crossing above 1 is 2, not 5; downwards from 1 with φ = F − 0.3: 0.3
    assert margins.first_crossing(lambda f: (f - 2) * (f - 5), 1.0, 8.0) == pytest.approx(2.0, rel=2e-3)
    assert margins.first_crossing(lambda f: f - 0.3, 1.0, 0.0, scan=9) == pytest.approx(0.3, rel=2e-3)
    assert margins.first_crossing(lambda f: -1.0 - f, 1.0, 8.0) is None


M, C, K, KN = 572.0, 84.0, 5.0e7, 9.7e8


def _neutral_factor(model, omega, N):
    """The factor F on the sketch model's ρ at which band N has a root on the imaginary axis at ``omega``,
    from the neutral condition itself: D(iΩ) = Z(Ω) − k_n F ρ e^{−iΩT} = 0, Z = k + k_n − MΩ² + icΩ, T = 2π/ω,
    so Ω T + arg Z(Ω) = 2π N and F = |Z(Ω)| / (k_n ρ(ω))."""
    def Z(W):
        return model.spring + model.k_n - model.mass * W**2 + 1j * model.damping * W
    W = brentq(lambda W: W - omega * (N - np.angle(Z(W)) / (2 * math.pi)), (N - 0.5) * omega, (N + 0.5) * omega)
    return abs(Z(W)) / (model.k_n * model.rho(omega))


@pytest.mark.parametrize("gamma", [0.05, 0.3], ids=["stable", "barring"])
def test_the_loss_margin_is_the_factor_of_the_neutral_root(gamma):
    """The sketch model (a nip indentation returning after one revolution, ρ(ω) from one Prony term): the
    factor on the term's weights at which band 9's largest root over the speeds crosses zero is the smallest
    neutral factor over those speeds; above 1 for a stable roll (it bars with more loss), below for a barring
    one (it stops barring with less)."""
    tau = 0.1
    model = DelayModel(mass=M, damping=C, spring=K, k_n=KN, kind="sketch", taus=np.array([tau]), w=np.zeros((1, 2)),
                       rho_weights=np.array([gamma]), nip_width=0.006, radius=0.21)
    wn = math.sqrt((K + KN) / M)
    omegas = np.linspace(wn / 9 - 1.0, wn / 9 + 1.0, 11)
    lm = margins.loss_margin(model, config.Material(g=(gamma,), k=(gamma,), tau=(tau,)), omegas, 9, wn / 9)
    expected = min(_neutral_factor(model, w, 9) for w in omegas)
    assert lm["terms_tau"] == [tau] and lm["admissible_max"] == pytest.approx(0.95 / gamma)
    assert lm["factor"] == pytest.approx(expected, rel=2e-3)
    assert (lm["sigma_now"] < 0) == (expected > 1) and (expected > 1) == (gamma == 0.05)
    assert lm["statement"].startswith("it bars" if expected > 1 else "it stops barring")


def test_the_loss_margin_is_confirmed_only_by_a_decay_below_and_a_growth_above_the_crossing():
    assert margins.loss_confirmed(["decays", "grows"])
    for classes in (["grows", "decays"], ["decays", "marginal"], ["decays", "decays"], ["unresolved", "grows"],
                    ["decays"], []):
        assert not margins.loss_confirmed(classes)



def _imperfection(a=1e-7, n=9):
    return config.Imperfection(cover_harmonics=[[n, a, 0.0]])


def test_forced_response_on_an_elastic_nip_is_the_spring_mass_resonance():
    model = DelayModel(mass=M, damping=C, spring=K, k_n=KN)
    wn = math.sqrt((K + KN) / M)
    om = np.array([wn / 9, 0.5 * wn / 9])
    (h,) = forced_response(model, _imperfection(), om, 0.21, 0.4)
    assert h["nu"] == 9.0 and h["amplitude_in"] == pytest.approx(1e-7)
    # at resonance |Y| = k_n a / (c ω_n); at half the speed k_n a / |k + k_n − M (ω_n/2)²|
    assert h["amplitude"][0] == pytest.approx(KN * 1e-7 / (C * wn), rel=1e-9)
    assert h["amplitude"][1] == pytest.approx(KN * 1e-7 / (0.75 * (K + KN)), rel=1e-6)
    assert h["omega_peak"] == om[0]


def test_forced_response_with_the_memory_of_a_point_delay():
    # sketch model f_nip = k_n [x(t) − ρ x(t − T)]: a harmonic ν = n of the revolution returns in phase,
    # K_n(i n ω) = k_n (1 − ρ), Y = k_n (1 − ρ) a / (k + k_n (1 − ρ) − M Ω² + i c Ω), Ω = n ω
    rho = 0.3
    model = DelayModel(mass=M, damping=C, spring=K, k_n=KN, kind="sketch", rho_fixed=rho)
    om = 140.0
    (h,) = forced_response(model, _imperfection(), [om], 0.21, 0.4)
    W = 9 * om
    expected = KN * (1 - rho) * 1e-7 / abs(K + KN * (1 - rho) - M * W**2 + 1j * C * W)
    assert h["amplitude"][0] == pytest.approx(expected, rel=1e-9)



# ---------------------------------------------------------------------------------- numerical damping
def test_the_damping_bias_of_the_core_root_is_the_two_mass_closed_form():
    """A mass M on the support spring k and the nip spring k_n whose dashpot is β k_n (stiffness-proportional
    damping acts on the cover, i.e. on the nip): the root of M s² + β k_n s + k + k_n = 0 has Re s = −½ β k_n/M
    = −½ β ω² k_n/(k + k_n)."""
    M, k, kn, beta = 572.0, 5e7, 9.7e8, 3.4e-8
    s = np.roots([M, beta * kn, k + kn])
    f = abs(s[0].imag) / (2 * math.pi)
    assert StiffnessDamping(beta).core_bias(f, k, kn) == pytest.approx(-s[0].real, rel=1e-6)
    assert StiffnessDamping().core_bias(f, k, kn) == 0.0 and StiffnessDamping().overrides() == []


def test_the_damping_is_scaled_with_the_mesh():
    """β ∝ h keeps β ω_max/2 (ω_max ∝ 1/h) the same on every mesh."""
    from fenics_barring.mesh import PRESETS
    coarse, medium = StiffnessDamping.for_mesh("coarse"), StiffnessDamping.for_mesh("medium")
    assert medium.beta / coarse.beta == pytest.approx(PRESETS["medium"].size_outer / PRESETS["coarse"].size_outer)
    assert coarse.beta / PRESETS["coarse"].size_outer == pytest.approx(medium.beta / PRESETS["medium"].size_outer)
    with pytest.raises(ValueError):
        StiffnessDamping(-1.0)


def test_the_highest_modes_are_damped_by_the_slower_of_shear_and_p_wave():
    """A cover whose shear relaxes fast but whose bulk does not: the P-wave modulus K + 4G/3 relaxes by the
    shear weights in the share 4G0/3 : (K0 + 4G0/3) only, so its decay rate, not the shear's, decides."""
    mat = config.load_case("default", ["material.g=[0.3]", "material.k=[0.0]", "material.tau=[1e-5]"]).material
    from fenics_barring.material import Prony
    p = Prony.from_material(mat)
    share = (4 * p.G0 / 3) / (p.K0 + 4 * p.G0 / 3)
    w = 1e6
    shear = prony_decay_rate([0.3], [p.tau_g[0]], w)
    pwave = prony_decay_rate([0.3 * share], [p.tau_g[0]], w)
    assert pwave < shear
    assert cover_decay_rate(mat, w) == pytest.approx(pwave, rel=1e-9)
    assert needs_damping(mat, w) == (pwave < MIN_DECAY_RATE)


@pytest.mark.parametrize("args, field", [
    (["--omega", "165:130:1"], "--omega"),
    (["--case", "no-such-case"], "no-such-case"),
    (["--set", "solver.bulk_viscosity=[-0.1, 1.2]"], "bulk_viscosity"),
    (["--end-time", "0.01"], "--end-time"),
    (["--end-time", "0.04"], "0.0401"),     # its last record falls before 40 ms: short of the fit's 20 ms
])
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, args, field):
    out = tmp_path / "out"
    assert cli.main(["assess", *args, "--out", str(out)]) == cli.EXIT_INPUT_ERROR
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and field in err and err.startswith("error:")
    assert not out.exists()


@pytest.mark.slow
def test_end_to_end_files_and_keys(tiny_assessment):
    """The test run's one real assessment (tests/pool_assessment.py: killed and resumed)."""
    out, a = tiny_assessment.out, tiny_assessment.assessment
    assert tiny_assessment.returncode == 0, tiny_assessment.second_log[-3000:]
    assert a["verdict"] in rules.VERDICTS and a["omega_range"] == [150.0, 150.0]
    # no band resonates here: the meshes named are the speeds' own
    assert a["verdict_reason"].endswith("checked on the coarse and medium meshes")
    assert set(a["margins"]) == {"speed", "temperature", "loss"}
    # bands: those with ω_N = 2π f_n/N within 150 ± 3 %, f_n the explicit frequency
    f_n = a["explicit_frequency_hz"]
    assert [b["N"] for b in a["bands"]] == [x["N"] for x in scan.bands(f_n, 150.0, 150.0)]
    speeds = [r["omega"] for r in a["speeds"]]
    assert 150.0 in speeds and a["case_omega"] in speeds
    window = a["rules"]["end_time"] - a["rules"]["fit_start"]
    for r in a["speeds"]:
        # the class follows from the rate and its uncertainty by the stated rules
        assert r["class"] == rules.classify(r["sigma"], r["sigma_err"], window, r["class"] != "unresolved")
        if r["class"] != "unresolved":
            assert r["sigma_err"] >= r["fit_err"]
        for key in ("N", "sigma", "sigma_err", "sigma_half_dt", "sigma_fine", "mesh", "damping_bias"):
            assert key in r
    checked = [r for r in a["speeds"] if r["sigma_half_dt"] is not None]
    assert checked and all(r["sigma_fine"] is not None for r in checked)   # the medium mesh where it decides
    for r in checked:
        for tag in (f"coarse-omega-{r['omega']:.2f}-half", f"medium-omega-{r['omega']:.2f}"):
            assert (out / "runs" / tag / "summary.json").exists() and tag in a["commands"]["runs"]
    report = (out / "report.md").read_text()
    assert report.splitlines()[2].startswith("**") and "assessment.png" in report
    assert (out / "assessment.png").stat().st_size > 0 and (out / "prediction_map.json").exists()
    # the kicked round roll: the free vibration near the predictor's core frequency (Green–Lagrange, 0.7 % lower)
    assert f_n == pytest.approx(a["predictor"]["natural_frequency_hz"], rel=0.04)


@pytest.mark.slow
def test_a_rerun_resumes_without_running_again(tiny_assessment, capsys):
    out, a = tiny_assessment.out, tiny_assessment.assessment
    runs = sorted((out / "runs").glob("*/summary.json"))
    stamps = [p.stat().st_mtime_ns for p in runs]
    argv = [*TINY, "--end-time", "0.045", "--out", str(out)]
    assert cli.main(argv) == 0
    assert "already finished" in capsys.readouterr().out
    assert [p.stat().st_mtime_ns for p in runs] == stamps
    assert json.loads((out / "assessment.json").read_text())["speeds"] == a["speeds"]


@pytest.mark.slow
def test_a_rerun_with_other_options_is_refused(tiny_assessment, capsys):
    """The finished runs of DIR were made with the first request's options: another --end-time (or --set, speeds,
    damping) must not reuse them."""
    out = tiny_assessment.out
    before = (out / "assessment.json").read_text()
    argv = [*TINY, "--end-time", "0.05", "--out", str(out)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "end_time" in err[0] and "fresh --out" in err[0]
    assert (out / "assessment.json").read_text() == before


# ---------------------------------------------------------------------------------- the pipeline on known rates
#: the truth the synthetic runs carry: a growing window of band 9 (rad/s) and the rates in and outside it (1/s)
TRUE_WINDOW, SIGMA_IN, SIGMA_OUT, F_TRUE = (144.4, 145.6), 1.0, -1.5, 206.3


def _true_sigma(omega: float, window) -> float:
    return SIGMA_IN if window and window[0] <= omega <= window[1] else SIGMA_OUT


def _synthetic_execute(window):
    """A stand-in for :meth:`runs.Batch.execute`: every queued run's directory gets the record of a kicked roll
    with the known rate at its speed (the static deflection, a damped vibration at F_TRUE from the kick at
    15 ms, 1 % noise) and a summary, as the ``run`` command writes them."""
    from fenics_barring import io
    from fenics_barring.restart import SUMMARY

    def execute(self, workers, executor, stage):
        rng = np.random.default_rng(len(self.tasks))
        case = config.load_case("default")
        for task in self.tasks:
            out = Path(task["out"])
            end = float([x for x in task["overrides"] if x.startswith("end_time=")][-1].split("=")[1])
            t = np.arange(0.0, end + 5e-5, 1e-4)
            a = 2e-6 * np.exp(_true_sigma(task["omega"], window) * (t - 0.015)) * (t >= 0.015)
            y = -1.0e-4 + a * np.cos(2 * np.pi * F_TRUE * t + 0.3) + 2e-8 * rng.standard_normal(t.size)
            out.mkdir(parents=True, exist_ok=True)
            io.write_time_series(out / "timeseries.h5", {"t": t, "y": y}, case)
            io.write_json(out / SUMMARY, {"max_rel_energy_error": 1e-7})
        self.tasks = []
    return execute


@pytest.mark.slow
@pytest.mark.parametrize("window", [TRUE_WINDOW, None], ids=["bars", "decays"])
def test_the_pipeline_on_runs_of_known_rate_gives_the_verdict_of_the_truth(tmp_path, monkeypatch, window):
    """run_assess from the scan to the report, the explicit runs replaced by records of known σ(ω): a band
    that grows in a 1.2-rad/s window is found by the scan, classed "grows" there, and the verdict is "bars"
    with the speed margin to the window's nearest scanned speed; without the window: "no barring"."""
    from fenics_barring.assessment import command, runs
    monkeypatch.setattr(runs.Batch, "execute", _synthetic_execute(window))
    a = command.run_assess("default", ["imperfection.cover_harmonics=[]"], np.array([143.0, 147.0]),
                           tmp_path / "a", end_time=0.3)
    assert a["explicit_frequency_hz"] == pytest.approx(F_TRUE, abs=0.01)
    (band,) = [b for b in a["bands"] if b["N"] == 9]
    assert band["omega_N"] == pytest.approx(2 * math.pi * a["explicit_frequency_hz"] / 9, rel=1e-12)
    for r in a["speeds"]:
        assert abs(r["sigma"] - _true_sigma(r["omega"], window)) < max(2 * r["sigma_err"], 0.05), r
    grows = sorted(r["omega"] for r in a["speeds"] if r["class"] == "grows")
    scanned = [r["omega"] for r in a["speeds"]]
    assert grows == sorted(w for w in scanned if _true_sigma(w, window) > 0)
    assert all(r["class"] == "decays" for r in a["speeds"] if r["omega"] not in grows)
    assert "medium" in band["meshes"] and any(r["mesh"] == "medium" for r in a["speeds"])
    margin = a["margins"]["speed"]
    if window:
        assert a["verdict"] == "bars" and grows and band["largest_sigma"] == pytest.approx(SIGMA_IN, abs=0.05)
        assert margin["margin_rad_s"] == pytest.approx(a["case_omega"] - max(grows))
        assert margin["margin_m_min"] == pytest.approx(60 * margin["margin_rad_s"] * 0.21, rel=1e-3)
    else:
        assert a["verdict"] == "no barring" and not grows and margin["margin_rad_s"] is None
    assert (tmp_path / "a" / "report.md").read_text().splitlines()[2].startswith("**")
