"""Covers from measurements: ``material fit`` (the fenics_barring.cover_data package) and the
cover at its temperature (material.temperature, τ_i a_T in the solver's Prony series and in the predictor).

* round trip: E′, E″ of the paper's Prony series over 1e-2 … 1e6 Hz (30 points per decade) → ``material fit``
  → the written series reproduces E′ and E″ within 1 %, and the predictor's N = 9 core root at 146.1 rad/s
  (frequency and σ) within 2 % of the paper series';
* pyvisco's verification data (tests/data/pyvisco, BSD-3, its LICENSE kept): our fits against the ANSYS
  Prony series published there, to the tolerances stated at each test;
* the fit in a case: the predictor's core root of the fitted cover and its change within the fit's error,
  against the roots of the same series typed in; ``--bulk elastic`` against k = 0 typed in;
* time–temperature superposition on raw sets made from a stated series and a WLF or Arrhenius law,
  sets 0.5 … 4 decades apart, exact and with 1 % scatter; the shift law accepted or rejected by its RMS
  in decades;
* temperature: τ_i scaled by the analytic a_T, and the predictor's map moved accordingly;
* bad data: one-line error, exit 2, nothing written.
"""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from fenics_barring import cli, config
from fenics_barring.cover_data import files
from fenics_barring.cover_data import master_curve as mc
from fenics_barring.cover_data.command import cover_toml, fit_cover
from fenics_barring.cover_data.prony import fit_prony, relaxation_modulus, storage_loss
from fenics_barring.errors import InputError
from fenics_barring.material import Prony

DATA = Path(__file__).parent / "data"
PYVISCO = DATA / "pyvisco"
EXAMPLE = Path(__file__).resolve().parents[1] / "docs" / "cases" / "dma-sweep-raw.csv"
PAPER_G, PAPER_TAU, PAPER_E0 = np.array(config.PAPER_PRONY_WEIGHTS), np.array(config.PAPER_PRONY_TAU), 3.5166e9
#: WLF constants of the temperature checks (Williams, Landel and Ferry's), T_ref in °C
C1, C2, T_REF = 8.86, 101.6, 30.0
#: the coarse free mesh and perfect roll of tests/test_predict.py, whose FE nip kernel the test run shares
FREE_COARSE = ["mesh.preset=coarse", "mesh.sectors=0", "imperfection.cover_harmonics=[]"]


def write_csv(path, names, units, rows):
    path.write_text("\n".join([names, units] + [",".join(str(v) for v in row) for row in rows]) + "\n")
    return path


def paper_sweep(path, f):
    """E′, E″ (MPa) of the paper's series at the frequencies f (Hz), as a pyvisco master-curve file."""
    stor, loss = storage_loss(PAPER_E0, PAPER_G, PAPER_TAU, 2 * np.pi * f)
    return write_csv(path, "f,E_stor,E_loss", "Hz,MPa,MPa", zip(f, stor / 1e6, loss / 1e6))


def fit_cli(capsys, *args):
    """``cli.main(["material", "fit", *args])``: (status, stdout, stderr)."""
    status = cli.main(["material", "fit", *map(str, args)])
    out = capsys.readouterr()
    return status, out.out, out.err


def a_T(T):
    """log₁₀ a_T = −C1 (T − T_ref)/(C2 + T − T_ref), written out here (docs/model.md, "Covers from test
    data")."""
    return 10.0 ** (-C1 * (T - T_REF) / (C2 + T - T_REF))


# --------------------------------------------------------------------------------- round trip
@pytest.fixture(scope="module")
def paper_nip(nip_cache):
    from fenics_barring.nip import nip_result
    case = config.load_case("default", FREE_COARSE)
    return case, nip_result(case, directory=nip_cache)


def core_root(nip, case, omega=146.1):
    from fenics_barring.predict import DelayModel, stability_map
    m = stability_map(DelayModel.from_nip(nip, case), [omega])
    return float(m.core_freq[0]), float(m.core_sigma[0])


def material_overrides(material):
    return [f"material.{key}={value!r}" if not isinstance(value, list) else
            f"material.{key}=[{', '.join(repr(float(v)) for v in value)}]" for key, value in material.items()]


@pytest.mark.slow
def test_round_trip_of_the_paper_series(tmp_path, capsys, paper_nip):
    """Within 1 % in E′ and E″ over the data (tolerance of the fit 0.5 %), core root within 2 %.

    The predictor's nip is the paper cover's (E0 = 3.5166 GPa); the fitted E0 differs from it by
    less than 1e-5, far below what the FE nip could resolve, so the delay model gets the fitted g, k, τ
    on the paper nip.
    """
    f = 10.0 ** np.linspace(-2, 6, 8 * 30 + 1)
    status, _, err = fit_cli(capsys, paper_sweep(tmp_path / "paper.csv", f), "--nu", 0.35,
                             "--out", tmp_path / "cover.toml")
    assert status == 0, err
    cover = tomllib.loads((tmp_path / "cover.toml").read_text())["material"]
    assert cover["E0"] == pytest.approx(PAPER_E0, rel=1e-5)
    assert cover["k"] == cover["g"] and cover["nu"] == 0.35
    stor, loss = storage_loss(PAPER_E0, PAPER_G, PAPER_TAU, 2 * np.pi * f)
    s_fit, l_fit = storage_loss(cover["E0"], np.array(cover["g"]), np.array(cover["tau"]), 2 * np.pi * f)
    assert np.max(np.abs(s_fit / stor - 1)) < 0.01
    assert np.max(np.abs(l_fit / loss - 1)) < 0.01
    assert len(cover["g"]) < 10  # the terms beyond the data (τ = 1e3, 1e4 s) merged: the reduction worked
    case, nip = paper_nip
    fitted = config.load_case("default", FREE_COARSE + material_overrides(
        {"g": cover["g"], "k": cover["k"], "tau": cover["tau"]}))
    (f0, s0), (f1, s1) = core_root(nip, case), core_root(nip, fitted)
    assert f1 == pytest.approx(f0, rel=0.02)
    assert s1 == pytest.approx(s0, rel=0.02)
    assert (tmp_path / "cover.png").stat().st_size > 0


def test_core_root_within_the_fit_error(tmp_path, paper_nip):
    """The paper series fitted from 1e-2 … 1e4 Hz, put in the default roll (coarse free mesh, paper nip): the
    core root at 146.1 rad/s, and with the weights × (1 ± the fit's largest error). Each perturbed root is the
    one of the case with those weights typed in; with the fit's own error (8e-6) σ moves by < 0.01 1/s
    (measured 1.2e-5), with an error of 10 % by more than 0.1 1/s (0.147): reported as sensitive."""
    from dataclasses import replace

    from fenics_barring.cover_data.sensitivity import root_sensitivity
    case, nip = paper_nip
    fit = fit_cover(paper_sweep(tmp_path / "paper.csv", 10.0 ** np.linspace(-2, 4, 31)), nu=0.35)
    own = root_sensitivity(fit, case, nip=nip)
    assert own.omega == 146.1 and own.sigma < 0 and own.sigma_change < 0.01 and not own.sensitive
    loose = root_sensitivity(replace(fit, prony=replace(fit.prony, max_error=0.1)), case, nip=nip)
    g, k = np.array(fit.material()["g"]), np.array(fit.material()["k"])
    typed = config.load_case("default", FREE_COARSE + material_overrides(
        {"g": list(1.1 * g), "k": list(1.1 * k), "tau": fit.material()["tau"]}))
    freq, sigma = core_root(nip, typed)
    name, f_up, s_up = loose.variants[0]
    assert name.startswith("weights x (1 + 0.1") and (f_up, s_up) == (pytest.approx(freq, rel=1e-9),
                                                                      pytest.approx(sigma, rel=1e-9))
    assert loose.sigma_change > 0.1 and loose.sensitive and "sigma moves by up to" in loose.summary()


#: the default roll as a case file: the coarse free mesh, no imperfection, 146.1 rad/s at its end
FREE_COARSE_TOML = """end_time = 1.0

[mesh]
preset = "coarse"
sectors = 0

[imperfection]
cover_harmonics = []

[rotation]
schedule = "table"
times = [0.0, 0.05]
omega = [0.0, 146.1]
"""


@pytest.mark.slow
def test_material_fit_in_a_case(tmp_path, capsys, nip_cache, paper_nip):
    """``material fit --case`` with the paper series fitted from 1e-2 … 1e4 Hz and the default roll on the coarse
    free mesh: the case file reports the core root at the case's end speed, 146.1 rad/s, that of the paper
    series in that roll (on the paper nip) within 1e-4 (measured 207.68 Hz, -1.439 1/s on both; the fitted E0
    differs by 2e-7, whose FE nip the command solves), and its change within the fit's error, below 0.01 1/s."""
    import re
    case_file = tmp_path / "roll.toml"
    case_file.write_text(FREE_COARSE_TOML)
    out = tmp_path / "cover.toml"
    status, _, err = fit_cli(capsys, paper_sweep(tmp_path / "paper.csv", 10.0 ** np.linspace(-2, 4, 31)), "--nu",
                             0.35, "--case", case_file, "--cache-dir", nip_cache, "--out", out)
    assert status == 0, err
    text = " ".join(line.lstrip("# ") for line in out.read_text().splitlines())
    found = re.search(r"In the case given, the predictor's core root at ([\d.]+) rad/s: ([\d.]+) Hz, sigma = "
                      r"([-+\d.]+) 1/s; within the fit's error sigma moves by up to ([\d.e+-]+) 1/s", text)
    assert found, text
    omega, freq, sigma, change = map(float, found.groups())
    case, nip = paper_nip
    f_paper, s_paper = core_root(nip, case)
    assert omega == 146.1
    assert (freq, sigma) == (pytest.approx(f_paper, rel=1e-4), pytest.approx(s_paper, rel=1e-3))  # as printed
    assert change < 0.01 and "the verdict rests on the data's error" not in err


@pytest.mark.slow
def test_material_fit_warns_when_the_verdict_rests_on_the_data(tmp_path, capsys, nip_cache):
    """The same sweep with 5 % scatter on E′ and E″: the fit misses its data by more than 10 % (measured 11.9 %),
    the weights times 1 ± that move σ by more than 0.1 1/s (0.18): a warning that the verdict rests on the data's
    error, and the case file is still written with the figures."""
    f = 10.0 ** np.linspace(-2, 4, 31)
    stor, loss = storage_loss(PAPER_E0, PAPER_G, PAPER_TAU, 2 * np.pi * f)
    rng = np.random.default_rng(0)
    stor, loss = (m * (1 + 0.05 * rng.standard_normal(f.size)) for m in (stor, loss))
    data = write_csv(tmp_path / "noisy.csv", "f,E_stor,E_loss", "Hz,MPa,MPa", zip(f, stor / 1e6, loss / 1e6))
    case_file = tmp_path / "roll.toml"
    case_file.write_text(FREE_COARSE_TOML)
    out = tmp_path / "cover.toml"
    status, _, err = fit_cli(capsys, data, "--nu", 0.35, "--case", case_file, "--cache-dir", nip_cache, "--out", out)
    assert status == 0, err
    assert "more than 0.1 1/s, the verdict rests on the data's error" in err
    text = " ".join(line.lstrip("# ") for line in out.read_text().splitlines())
    assert "within the fit's error sigma moves by up to" in text
    fit = fit_cover(data, nu=0.35)
    assert fit.prony.max_error > 0.1


# --------------------------------------------------------------------------------- pyvisco
def ansys_terms(path):
    """(g_i, τ_i) of an ANSYS ``TB,PRONY`` material file: TBDATA rows hold (g, τ) pairs."""
    values = []
    for line in path.read_text().splitlines():
        if line.startswith("TBDATA"):
            values += [float(v) for v in line.split(",")[2:]]
    pairs = np.array(values).reshape(-1, 2)
    return pairs[:, 0], pairs[:, 1]


def retained(M0, g, tau, grid):
    """M∞ + Σ_{τ_i >= τ} M_i at each τ of ``grid`` (Pa): the modulus the series keeps at times well below τ,
    its relaxation spectrum summed from the slow end. The curves fix it; single terms they do not (the
    inverse problem is ill-posed), nor the terms faster than the data (they only set M0)."""
    return np.array([M0 * (1 - g.sum()) + M0 * g[tau >= t * (1 - 1e-6)].sum() for t in grid])


def test_pyvisco_frequency_master_curve_against_ansys():
    """pyvisco's verification/freq_master: 206 points over 1e-12 … 1e14 Hz at -5 °C, ANSYS 2020 R1's 27-term
    fit with one τ per decade (prony_terms.MPL, normalised weights only).

    Compared the way pyvisco's verification does, with the same objective (residuals in units of the
    largest modulus, weighting="modulus"), one fixed τ per decade, as ANSYS's. ANSYS's E0 is not in the file:
    the least-squares scale of its curves on the data. Over 1e-10 … 1e12 Hz (the two end decades are fixed
    by data on one side only): E′ within 1 % (measured 0.2 %), tan δ within 0.005 (0.0015), E″ within
    10 % (5.7 %): E″ is 1/10 … 1/30 of E′, so in this objective its relative error is that much looser,
    and the data's own E″ scatter about either series by 10 … 80 %. The terms: :func:`retained` within
    0.01 E0 at every decade of τ from 1e-13 to 1e10 s (measured 0.006, at the fast end).
    """
    data = files.read_test_data(PYVISCO / "freq_master" / "freq_user_master.csv")
    fit = fit_prony(data, per_decade=1, weighting="modulus", reduce=False, refine=False)
    g_a, tau_a = ansys_terms(PYVISCO / "freq_master" / "prony_terms.MPL")
    w = 2 * np.pi * data.x
    s_unit, l_unit = storage_loss(1.0, g_a, tau_a, w)
    E0_a = (s_unit @ data.stor + l_unit @ data.loss) / (s_unit @ s_unit + l_unit @ l_unit)
    s, lo = storage_loss(fit.M0, fit.g, fit.tau, w)
    s_a, l_a = E0_a * s_unit, E0_a * l_unit
    inner = (data.x >= 1e-10) & (data.x <= 1e12)
    assert np.max(np.abs(s / s_a - 1)[inner]) < 0.01
    assert np.max(np.abs(lo / l_a - 1)[inner]) < 0.10
    assert np.max(np.abs(lo / s - l_a / s_a)[inner]) < 0.005
    grid = 10.0 ** np.arange(-13, 11)
    diff = retained(fit.M0, fit.g, fit.tau, grid) - retained(E0_a, g_a, tau_a, grid)
    assert np.max(np.abs(diff)) < 0.01 * E0_a


@pytest.mark.slow
def test_pyvisco_relaxation_master_curve_against_ansys():
    """pyvisco's verification/time_master: E(t), 481 points over 3e-3 … 1.4e28 s, and ANSYS 19.2's 31-term fit
    with one τ per decade from 1e-2 s (E0 = 1739.03 MPa, prony_terms_KPf_MD.csv).

    * The same setup as ANSYS (one fixed τ per decade, no reduction): E0 within 0.1 % (measured 0.005 %),
      E(t) within 1 % of ANSYS's everywhere (0.31 %), :func:`retained` within 0.01 E0 at every decade
      (0.0013): the same Prony terms, to the scatter of the data.
    * The default fit (2 τ per decade, reduced, refined): within 1 % of the data (0.46 %) with fewer terms,
      within 3 % of ANSYS's curve (2.2 %, RMS 0.3 %): ANSYS's series itself misses the data by up to
      2.2 %, so two fits of the same scattered data differ by about the scatter.
    """
    data = files.read_test_data(PYVISCO / "time_master" / "time_user_master.csv")
    g_a, tau_a = ansys_terms(PYVISCO / "time_master" / "prony_terms.MPL")
    E0_a = 1739.03e6
    E_a = relaxation_modulus(E0_a, g_a, tau_a, data.x)
    same = fit_prony(data, per_decade=1, reduce=False, refine=False)
    assert same.M0 == pytest.approx(E0_a, rel=1e-3)
    assert np.max(np.abs(relaxation_modulus(same.M0, same.g, same.tau, data.x) / E_a - 1)) < 0.01
    grid = 10.0 ** np.arange(-2, 29)
    diff = retained(same.M0, same.g, same.tau, grid) - retained(E0_a, g_a, tau_a, grid)
    assert np.max(np.abs(diff)) < 0.01 * E0_a
    fit = fit_prony(data)
    E = relaxation_modulus(fit.M0, fit.g, fit.tau, data.x)
    assert np.max(np.abs(E / data.relax - 1)) < 0.01
    assert np.max(np.abs(E / E_a - 1)) < 0.03
    assert fit.n_terms < g_a.size


def test_pyvisco_shift_factors_and_wlf():
    """The published shift factors (-50 … 100 °C, T_ref = -5 °C) bend more than WLF at the cold end: the fit
    misses them by 0.44 decade RMS (a factor 2.75 on every τ), which the default limit of 0.1 decade rejects;
    the RMS and the largest residual reported are those of the law against the file's points."""
    shifts = files.read_shift_factors(PYVISCO / "freq_master" / "freq_user_master__shift_factors.csv", -5.0)
    law = mc.fit_shift_law(shifts)
    resid = law.log_shift(shifts.T) - shifts.log_aT
    assert law.rms == pytest.approx(np.sqrt(np.mean(resid**2)), rel=1e-12)
    assert law.max_residual == pytest.approx(np.max(np.abs(resid)), rel=1e-12) and law.n_fitted == shifts.T.size
    assert 0.3 < law.rms < 0.5 and not law.accepted
    assert mc.fit_shift_law(shifts, rms_limit=0.5).accepted


def arrhenius_log_shift(T, T_ref, E_a):
    """log₁₀ a_T = E_a / (R ln 10) (1/T − 1/T_ref), T in °C turned into K here, E_a in J/mol."""
    return E_a / (8.314462618 * np.log(10.0)) * (1.0 / (T + 273.15) - 1.0 / (T_ref + 273.15))


def test_shift_laws_are_accepted_or_rejected_by_decades():
    """Shifts from a known WLF law: C1, C2 recovered, accepted; the same with ±0.15 decade added alternately:
    RMS >= 0.1, rejected by default, accepted at 0.2, the largest residual where it is; an undetermined
    shift (2 decades off) is left out of the fit. An Arrhenius law (E_a = 250 kJ/mol) written out: its E_a
    recovered, the WLF form (C2 = T_ref + 273.15 K) equal to it at 150 °C."""
    T = np.arange(-20.0, 81.0, 10.0)
    exact = -C1 * (T - T_REF) / (C2 + T - T_REF)
    law = mc.fit_shift_law(files.ShiftFactors(T, exact, T_REF))
    assert (law.C1, law.C2) == (pytest.approx(C1, rel=1e-6), pytest.approx(C2, rel=1e-6))
    assert law.rms < 1e-9 and law.accepted
    bumps = 0.15 * (-1.0) ** np.arange(T.size)
    bumps[T == T_REF] = 0.0
    bumps[3] = 0.4
    rough = mc.fit_shift_law(files.ShiftFactors(T, exact + bumps, T_REF))
    assert rough.rms >= 0.1 and not rough.accepted and rough.T_worst == T[3]
    assert mc.fit_shift_law(files.ShiftFactors(T, exact + bumps, T_REF), rms_limit=0.2).accepted
    outlier = exact.copy()
    outlier[-1] += 2.0
    flagged = np.zeros(T.size, bool)
    flagged[-1] = True
    law = mc.fit_shift_law(files.ShiftFactors(T, outlier, T_REF, flagged))
    assert law.rms < 1e-9 and law.n_fitted == T.size - 1 and law.C1 == pytest.approx(C1, rel=1e-6)
    glassy = arrhenius_log_shift(T, T_REF, 250e3)
    law = mc.fit_shift_law(files.ShiftFactors(T, glassy, T_REF), "arrhenius")
    assert law.activation_energy == pytest.approx(250e3, rel=1e-9) and law.C2 == T_REF + 273.15
    assert law.log_shift(150.0) == pytest.approx(arrhenius_log_shift(150.0, T_REF, 250e3), rel=1e-9)
    with pytest.raises(InputError, match="allowed: wlf, arrhenius"):
        mc.fit_shift_law(files.ShiftFactors(T, glassy, T_REF), "vft")


# --------------------------------------------------------------------------------- time-temperature superposition
#: a cover measured through its glass transition: E0 = 3 GPa, E∞ = 10 MPa, weights Gaussian in log τ
#: (centre 1e-2 s, 1.8 decades wide) on two τ per decade over 1e-8 … 1e4 s
TRANSITION_TAU = 10.0 ** np.arange(-8.0, 4.01, 0.5)
TRANSITION_G = np.exp(-0.5 * ((np.log10(TRANSITION_TAU) + 2.0) / 1.8) ** 2)
TRANSITION_G *= (1.0 - 10e6 / 3e9) / TRANSITION_G.sum()
COVERS = {"paper": (PAPER_E0, PAPER_G, PAPER_TAU), "transition": (3e9, TRANSITION_G, TRANSITION_TAU)}
#: the universal WLF constants (at T_g), which reach the -9 decades of the sets below
C1_G, C2_G = 17.44, 51.6


def raw_sweep(path, temps, f=10.0 ** np.linspace(-1, 2, 16), cover="paper", log_aT=None, scatter=0.0, seed=0):
    """Raw sets of a cover at T_REF (E′, E″ in MPa at f in Hz, per temperature), shifted by ``log_aT`` per set
    (default: the WLF law C1, C2 above), with a multiplicative scatter."""
    E0, g, tau = COVERS[cover]
    log_aT = np.log10(a_T(np.asarray(temps))) if log_aT is None else log_aT
    rng = np.random.default_rng(seed)
    rows = []
    for T, shift in zip(temps, log_aT):
        stor, loss = storage_loss(E0, g, tau, 2 * np.pi * f * 10.0**shift)
        stor, loss = (m * (1 + scatter * rng.standard_normal(f.size)) for m in (stor, loss))
        rows += [(fi, s / 1e6, lo / 1e6, T) for fi, s, lo in zip(f, stor, loss)]
    return write_csv(path, "f,E_stor,E_loss,T", "Hz,MPa,MPa,C", rows)


def test_master_curve_recovers_the_shifts_of_a_stated_series(tmp_path):
    """Exact data: shifts within 0.005 decade of the WLF law they were made with (measured 2e-10), a_T(T_ref + 10)
    within 0.5 % (4e-11)."""
    temps = np.arange(0.0, 91.0, 10.0)
    data = files.read_test_data(raw_sweep(tmp_path / "raw.csv", temps))
    master, shifts = mc.master_curve(data, T_REF)
    np.testing.assert_allclose(shifts.log_aT, np.log10(a_T(temps)), atol=0.005)
    law = mc.fit_shift_law(shifts)
    assert 10.0 ** law.log_shift(T_REF + 10) == pytest.approx(a_T(T_REF + 10), rel=0.005)
    assert master.T is None and np.all(np.diff(master.x) >= 0)


#: steps (decades) between neighbouring sets of 0.1 … 100 Hz (3 decades): overlapping by 2.5 decades
#: down to a gap of 1 decade; off the 0.05-decade grid on which the shifts' scan starts, but for the ends
STEPS = np.array([0.5, 1.07, 2.02, 2.96, 4.0])


def steps_sweep(path, cover, scatter=0.0, seed=0):
    """Six sets whose neighbours lie STEPS apart, the third at T_g = 0 °C (a_T = 1), the temperatures those
    of the universal WLF law for these shifts: (path, temperatures, log₁₀ a_T)."""
    log_aT = np.concatenate([[0.0], -np.cumsum(STEPS)])
    log_aT -= log_aT[2]
    temps = -C2_G * log_aT / (C1_G + log_aT)
    return raw_sweep(path, temps, cover=cover, log_aT=log_aT, scatter=scatter, seed=seed), temps, log_aT


@pytest.mark.parametrize("cover", COVERS)
def test_shifts_of_any_size_between_neighbours(tmp_path, cover):
    """Noise-free sets 0.5 … 4 decades apart (the last pair with a decade between them): every shift within
    0.01 decade (measured 2e-9), none flagged, and the fitted WLF law is the one the temperatures were made
    with (C1, C2 within 1 %; RMS 1e-9 decade). The paper's cover changes E′ by 3 % per decade, the transition
    by up to 80 %. The Prony fit of the master curve: E′, E″ within 3 % of the cover's over the master
    curve's whole range (measured: paper 8e-10, transition 0.31 % / 0.60 %)."""
    path, temps, log_aT = steps_sweep(tmp_path / "raw.csv", cover)
    master, shifts = mc.master_curve(files.read_test_data(path), 0.0)
    np.testing.assert_allclose(shifts.log_aT, log_aT, atol=0.01)
    assert shifts.n_undetermined == 0
    law = mc.fit_shift_law(shifts)
    assert (law.C1, law.C2) == (pytest.approx(C1_G, rel=0.01), pytest.approx(C2_G, rel=0.01)) and law.accepted
    fit = fit_prony(master)
    E0, g, tau = COVERS[cover]
    omega = 2 * np.pi * np.geomspace(master.x.min(), master.x.max(), 200)
    for fitted, true in zip(storage_loss(fit.M0, fit.g, fit.tau, omega), storage_loss(E0, g, tau, omega)):
        assert np.max(np.abs(fitted / true - 1)) < 0.03


@pytest.mark.parametrize("seed", [1, 2, 5])
@pytest.mark.parametrize("cover", COVERS)
def test_shifts_with_one_percent_scatter(tmp_path, cover, seed):
    """The same sets with 1 % scatter on E′ and E″ (three draws here; figures over 12): the sets joined to the
    reference without a gap are determined and within 0.05 decade (measured: paper 0.027, transition 0.018);
    a shift off by more than 0.05 decade is flagged. Across the gap the last set lies where the cover has
    relaxed (E′ flat, E″ ∝ ω for the paper's): its shift is often flagged and right within 0.022 decade or,
    for the paper's cover in 3 of 12 draws (seed 5 here), 5.6 … 5.9 decades off, flagged. The Prony fit of the
    master curve gives E′, E″ within 3 % of the cover's over the determined sets' range less half a decade at
    each end, where the points of one set fix the curve from one side (measured: paper 0.3 % / 1.4 %,
    transition 2.3 % / 3.0 %), except in one draw of the paper's cover (seed 11), whose last set's shift is
    0.021 decade off, which is 4.9 % in an E″ ∝ ω. Over the whole range, the end half-decades included, E″ is
    within 3.7 % besides that draw."""
    path, temps, log_aT = steps_sweep(tmp_path / "raw.csv", cover, scatter=0.01, seed=seed)
    master, shifts = mc.master_curve(files.read_test_data(path), 0.0)
    joined = slice(0, -1)
    np.testing.assert_allclose(shifts.log_aT[joined], log_aT[joined], atol=0.05)
    assert not shifts.undetermined[joined].any()
    assert np.all(shifts.undetermined | (np.abs(shifts.log_aT - log_aT) <= 0.05))
    fit = fit_prony(master)
    E0, g, tau = COVERS[cover]
    determined = shifts.log_aT[~shifts.undetermined]
    lo, hi = 0.1 * 10.0 ** determined.min(), 100.0 * 10.0 ** determined.max()  # the sets' 0.1 … 100 Hz, shifted
    omega = 2 * np.pi * np.geomspace(lo * 10**0.5, hi / 10**0.5, 60)
    for fitted, true in zip(storage_loss(fit.M0, fit.g, fit.tau, omega), storage_loss(E0, g, tau, omega)):
        assert np.max(np.abs(fitted / true - 1)) < 0.03


@pytest.mark.parametrize("seed", [1, 4])
def test_where_the_storage_modulus_is_flat_the_loss_modulus_decides(tmp_path, seed):
    """The transition cover's glassy end: sets 1.5 decades apart, the colder ones at reduced 1e2 … 1e9 Hz, where
    E′ changes by 11 % per decade at 1e3 Hz and by 1.5 … 0.1 % at 1e5 … 1e8 Hz, while E″ falls by 45 … 85 % per
    decade. With 1 % scatter, E′ alone would fix the shift of the set at 1e5 … 1e8 Hz (2 % of change over its
    3 decades, 16 points) to about 0.4 decade; the shifts of E′ and E″ together are determined and within
    0.05 decade (measured over 8 draws: 0.024). The coldest set (3e6 … 3e9 Hz) lies beyond the fastest
    relaxation time, E″ ∝ 1/ω, where a shift is not fixed: flagged, or right within 0.05 (5.5 … 8.5 decades
    off in 4 of 8 draws, seed 4 here, each flagged)."""
    log_aT = np.array([7.5, 6.0, 4.5, 3.0, 1.5, 0.0])
    temps = -C2_G * log_aT / (C1_G + log_aT)
    path = raw_sweep(tmp_path / "glassy.csv", temps, cover="transition", log_aT=log_aT, scatter=0.01, seed=seed)
    _, shifts = mc.master_curve(files.read_test_data(path), 0.0)
    np.testing.assert_allclose(shifts.log_aT[1:], log_aT[1:], atol=0.05)
    assert not shifts.undetermined[1:].any()
    assert shifts.undetermined[0] or abs(shifts.log_aT[0] - log_aT[0]) <= 0.05


def test_shifts_are_monotone_in_temperature(tmp_path):
    """Two sets with their temperatures swapped (the colder one measured as if it were warmer): a one-line
    error naming the two sets."""
    temps = np.array([0.0, 10.0, 20.0, 30.0, 40.0])
    log_aT = np.log10(a_T(temps))
    path = raw_sweep(tmp_path / "raw.csv", temps, log_aT=log_aT[[0, 1, 3, 2, 4]])
    with pytest.raises(InputError, match=r"the sets at 20 and 30 C contradict a shift monotone in temperature"):
        mc.master_curve(files.read_test_data(path), 0.0)


@pytest.mark.slow
def test_shift_law_chosen_and_judged_on_the_command_line(tmp_path, capsys):
    """Raw sets (the paper's cover, 0 … 60 °C) shifted by a known law, through ``material fit``:

    * Arrhenius, E_a = 250 kJ/mol at 30 °C: with ``--shift-law arrhenius`` the file holds C2 = T_ref + 273.15 K
      and a C1 that gives E_a within 0.1 %, and a_T(40 °C) within 0.5 % of the law's (measured 3e-12, 9e-12:
      exact data);
    * WLF 8.86 / 101.6 K with ±0.15 decade added alternately (none at the reference): the WLF fit misses the
      shifts by more than 0.1 decade RMS (0.129, largest residual 0.197 at 50 °C), so ``--temperature 40``
      stops with one line (exit 2, nothing written); with ``--shift-rms 0.2`` the law is accepted and written.
    """
    temps = np.arange(0.0, 61.0, 10.0)
    out = tmp_path / "cover.toml"
    path = raw_sweep(tmp_path / "arrhenius.csv", temps, log_aT=arrhenius_log_shift(temps, T_REF, 250e3))
    status, _, err = fit_cli(capsys, path, "--nu", 0.35, "--reference-temperature", T_REF, "--temperature", 40,
                             "--shift-law", "arrhenius", "--out", out)
    assert status == 0, err
    mat = config.load_case(str(out)).material
    assert mat.wlf_c2 == pytest.approx(T_REF + 273.15, rel=1e-12)
    E_a = mat.wlf_c1 * 8.314462618 * np.log(10.0) * (T_REF + 273.15)
    assert E_a == pytest.approx(250e3, rel=1e-3)
    assert mat.shift_factor == pytest.approx(10.0 ** arrhenius_log_shift(40.0, T_REF, 250e3), rel=0.005)
    assert "Arrhenius E_a = 250" in out.read_text()

    bumps = 0.15 * (-1.0) ** np.arange(temps.size)
    bumps[temps == T_REF] = 0.0
    path = raw_sweep(tmp_path / "rough.csv", temps, log_aT=np.log10(a_T(temps)) + bumps)
    rough = tmp_path / "rough" / "cover.toml"
    status, _, err = fit_cli(capsys, path, "--nu", 0.35, "--reference-temperature", T_REF, "--temperature", 40,
                             "--out", rough)
    assert status == 2 and len(err.splitlines()) == 1 and "rejected: RMS limit 0.1 decade" in err, err
    assert not rough.parent.exists()
    status, _, err = fit_cli(capsys, path, "--nu", 0.35, "--reference-temperature", T_REF, "--temperature", 40,
                             "--shift-rms", 0.2, "--out", rough)
    assert status == 0, err
    assert "accepted: RMS limit 0.2 decade" in " ".join(line.lstrip("# ") for line in rough.read_text().splitlines())
    assert "wlf_c1" in tomllib.loads(rough.read_text())["material"]


@pytest.fixture(scope="module")
def pyvisco_raw_fit():
    """``material fit`` of pyvisco's raw example at -5 °C (10–20 s: 21 sets shifted at once)."""
    return fit_cover(PYVISCO / "examples" / "freq_user_raw.csv", nu=0.35, T_ref=-5.0)


@pytest.mark.slow
def test_pyvisco_raw_sets(pyvisco_raw_fit):
    """pyvisco's examples/freq_user_raw.csv: the shifts are monotone; E′ changes by only 5 … 15 % within the cold
    sets and the sets scatter by 6 % about any one master curve, so several steps between neighbours are not
    determined, and with them every shift relative to -5 °C: flagged (case-file comment, figure), no shift law
    fitted (so a_T away from -5 °C is refused). The shipped sweep has every shift determined."""
    fit = pyvisco_raw_fit
    shifts = fit.shifts
    assert np.all(np.diff(shifts.log_aT) <= 0)
    assert shifts.rms > 0.03 and shifts.n_undetermined > 0
    text = cover_toml(fit, "freq_user_raw.csv")
    assert "are not determined by the data" in text and "wlf_c1" not in text
    assert fit.law is None and "needs determined shift factors" in fit.law_note
    _, example = mc.master_curve(files.read_test_data(EXAMPLE), T_REF)
    assert example.n_undetermined == 0


def test_master_curve_of_relaxation_sets(tmp_path):
    """Relaxation tests (E(t), 1 … 1000 s) at 20 … 60 °C of the same cover: the sets shift to reduced time t / a_T,
    within 0.01 decade of the law (measured 2e-10: exact data on the smoother, a Prony series as the cover is); the
    Prony fit of the master curve within 0.5 % (0.39 %)."""
    temps = np.arange(20.0, 61.0, 10.0)
    t = 10.0 ** np.linspace(0, 3, 16)
    rows = [(ti, E / 1e6, T) for T in temps for ti, E in zip(t, relaxation_modulus(PAPER_E0, PAPER_G, PAPER_TAU,
                                                                                 t / a_T(T)))]
    data = files.read_test_data(write_csv(tmp_path / "relax.csv", "t,E_relax,T", "s,MPa,C", rows))
    master, shifts = mc.master_curve(data, T_REF)
    np.testing.assert_allclose(shifts.log_aT, np.log10(a_T(temps)), atol=0.01)
    fit = fit_prony(master)
    assert fit.max_error < 0.005


@pytest.mark.slow
def test_shipped_example_gives_the_cover_it_was_made_from(tmp_path, capsys):
    """docs/cases/dma-sweep-raw.csv (docs/cases/dma_example.py: the paper's series at 30 °C, WLF 8.86/101.6,
    0.5 % / 2 % scatter): a_T at 40 °C within 5 % of the law's (measured 0.007 %); over 1e-4 … 1e4 Hz at 30 °C
    the fitted E′ within 1 % (0.13 %) and E″ within 4 % (1.3 %) of the stated series'. The shifts are within
    0.041 decade of the law's (E′ rises only 2–3 % per decade, E″ is nearly flat); above 1e4 Hz, where only
    the coldest sets lie, E″ is within 3.8 %."""
    out = tmp_path / "cover.toml"
    status, _, err = fit_cli(capsys, EXAMPLE, "--nu", 0.35, "--reference-temperature", 30, "--temperature", 40,
                             "--out", out)
    assert status == 0, err
    case = config.load_case(str(out))
    mat = case.material
    assert mat.reference_temperature == 30.0 and mat.temperature == 40.0
    assert mat.shift_factor == pytest.approx(a_T(40.0), rel=0.05)
    f = 10.0 ** np.linspace(-4, 4, 41)
    stor, loss = storage_loss(PAPER_E0, PAPER_G, PAPER_TAU, 2 * np.pi * f)
    s_fit, l_fit = storage_loss(mat.E0, np.array(mat.g), np.array(mat.tau), 2 * np.pi * f)
    assert np.max(np.abs(s_fit / stor - 1)) < 0.01
    assert np.max(np.abs(l_fit / loss - 1)) < 0.04
    shipped = config.load_case(str(EXAMPLE.with_name("cover-from-dma.toml"))).material  # written by this command
    for key in ("E0", "g", "k", "tau", "reference_temperature", "temperature", "wlf_c1", "wlf_c2"):
        np.testing.assert_allclose(getattr(shipped, key), getattr(mat, key), rtol=1e-9, err_msg=key)


# --------------------------------------------------------------------------------- temperature
def test_the_cover_at_t_ref_plus_10_relaxes_with_a_t_times_tau(paper_nip):
    """Every τ_i (shear and bulk) times the analytic a_T to round-off; the predictor's model has those
    times, so its map is the map of the same cover with a_T τ_i typed in, and differs from the cover at T_ref."""
    from fenics_barring.predict import DelayModel, stability_map
    warm = ["material.temperature=40", f"material.reference_temperature={T_REF}", f"material.wlf_c1={C1}",
            f"material.wlf_c2={C2}"]
    case_ref, nip = paper_nip
    case_warm = config.load_case("default", FREE_COARSE + warm)
    expected = a_T(T_REF + 10)
    assert case_warm.material.shift_factor == pytest.approx(expected, rel=1e-14)
    p_ref, p_warm = Prony.from_material(case_ref.material), Prony.from_material(case_warm.material)
    np.testing.assert_allclose(p_warm.tau_g, expected * p_ref.tau_g, rtol=1e-14)
    np.testing.assert_allclose(p_warm.tau_k, expected * p_ref.tau_k, rtol=1e-14)
    typed = config.load_case("default", FREE_COARSE + material_overrides({"tau": list(expected * PAPER_TAU)}))
    omegas = [140.0, 146.1]
    m_warm = stability_map(DelayModel.from_nip(nip, case_warm), omegas)
    m_typed = stability_map(DelayModel.from_nip(nip, typed), omegas)
    m_ref = stability_map(DelayModel.from_nip(nip, case_ref), omegas)
    np.testing.assert_allclose(DelayModel.from_nip(nip, case_warm).taus, expected * PAPER_TAU, rtol=1e-14)
    np.testing.assert_allclose(m_warm.core_sigma, m_typed.core_sigma, rtol=1e-9)
    np.testing.assert_allclose(m_warm.core_freq, m_typed.core_freq, rtol=1e-9)
    assert np.all(np.abs(m_warm.core_sigma / m_ref.core_sigma - 1) > 1e-3)


def test_temperature_keys_are_checked():
    base = ["material.temperature=40", "material.reference_temperature=30"]
    with pytest.raises(config.CaseError, match="wlf_c1 and material.wlf_c2 are needed"):
        config.load_case("default", base)
    with pytest.raises(config.CaseError, match="material.reference_temperature"):
        config.load_case("default", ["material.temperature=40"])
    with pytest.raises(config.CaseError, match=r"must be > reference_temperature - wlf_c2 = -71.6"):
        config.load_case("default", ["material.temperature=-75", "material.reference_temperature=30",
                                     f"material.wlf_c1={C1}", f"material.wlf_c2={C2}"])
    assert config.load_case("default").material.shift_factor == 1.0
    assert "a_T = 1" in config.load_case("default").material.temperature_summary()


# --------------------------------------------------------------------------------- bad data
GOOD = [(0.1 * 10**i, 100.0 + i, 5.0 + i) for i in range(6)]


@pytest.mark.parametrize("names, units, rows, extra, fragment", [
    ("f,E_stor,E_loss", "Hz,MPa,MPa", [GOOD[0], (1.0, "abc", 5.0)] + GOOD[2:], [],
     "row 4, column E_stor: 'abc' is not a number"),
    ("f,E_stor,E_loss", "Hz,MPa,MPa", GOOD[:2] + [(10.0, -3.0, 5.0)] + GOOD[3:], [], "column E_stor = -3 must be > 0"),
    ("f,E_stor,E_loss", "Hz,MPa,MPa", GOOD[:4], [], "4 points; at least 5 are needed"),
    ("f,E_stor,E_loss", "Hz,MPa,MPa", GOOD + [GOOD[2]], [], "appears twice; f must increase strictly after sorting"),
    ("f,E_stor,E_loss", "Hz,MPa,MPa", GOOD[:3] + [(100.0, 100.0, 1001.0)] + GOOD[4:], [],
     "at most 10 is allowed"),
    ("f,E_stor,E_loss", "Hz,MPa,MPa", GOOD, ["--reference-temperature", "30", "--wlf", "8.86", "101.6",
                                             "--temperature", "-80"], "must be > T_ref - C2 = -71.6 C"),
    ("f,E_stor,E_loss", "Hz,psi,MPa", GOOD, [], "unit 'psi'; allowed: Pa, kPa, MPa, GPa"),
    ("f,E_stor,E_loss", "Hz,MPa,MPa", GOOD, ["--shift-rms", "0"], "--shift-rms = 0 must be > 0 (decades)"),
    ("f,E_stor,E_loss", "Hz,MPa,MPa", GOOD, ["--case", "nosuchcase"], "case 'nosuchcase' not found"),
    ("f,E_stor,E_loss", "Hz,MPa,MPa", GOOD, ["--cache-dir", "nips"], "--cache-dir is the directory of --case's"),
    ("x,E_stor,E_loss", "Hz,MPa,MPa", GOOD, [], "no column f (Hz, a DMA sweep) or t (s, a relaxation test)"),
])
def test_bad_data_is_one_line_exit_2_and_writes_nothing(tmp_path, capsys, names, units, rows, extra, fragment):
    data = write_csv(tmp_path / "bad.csv", names, units, rows)
    out = tmp_path / "out" / "cover.toml"
    status, _, err = fit_cli(capsys, data, "--nu", 0.35, "--out", out, *extra)
    assert status == 2
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and fragment in lines[0], err
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("units, fragment", [("K,-", "column T has the unit 'k'; allowed: C"),
                                             ("C,ln", "column log_aT has the unit 'ln'; allowed: -")])
def test_shift_factors_in_other_units_are_refused(tmp_path, units, fragment):
    path = write_csv(tmp_path / "shifts.csv", "T,log_aT", units, [(20.0, 1.0), (30.0, 0.0), (40.0, -1.0)])
    with pytest.raises(InputError) as err:
        files.read_shift_factors(path, 30.0)
    assert fragment in str(err.value)


def test_bad_data_through_the_command_line(run_cli, tmp_path):
    """The same check as a user meets it: ``python -m fenics_barring material fit`` in a subprocess."""
    data = write_csv(tmp_path / "short.csv", "t,E_relax", "s,MPa", [(1.0, 10.0), (2.0, 9.0)])
    result = run_cli(["material", "fit", data, "--nu", "0.35", "--out", tmp_path / "c.toml"])
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.splitlines() == [f"error: {data}: 2 points; at least 5 are needed"]
    assert not (tmp_path / "c.toml").exists() and not (tmp_path / "c.png").exists()


def test_bulk_that_does_not_relax(tmp_path, capsys):
    """``--bulk elastic``: k = 0, so the cover's K(t) is K0 = E0 / (3 (1 − 2ν)) at every time while G(t) relaxes
    as the fitted series; the default writes k = g."""
    f = 10.0 ** np.linspace(-2, 4, 31)
    path = paper_sweep(tmp_path / "paper.csv", f)
    status, _, err = fit_cli(capsys, path, "--nu", 0.35, "--bulk", "elastic", "--out", tmp_path / "elastic.toml")
    assert status == 0, err
    text = (tmp_path / "elastic.toml").read_text()
    assert "--bulk elastic" in text
    prony = Prony.from_material(config.load_case(str(tmp_path / "elastic.toml")).material)
    K0 = prony.K0
    assert K0 == pytest.approx(tomllib.loads(text)["material"]["E0"] / (3 * (1 - 0.7)), rel=1e-12)
    np.testing.assert_allclose(prony.bulk_modulus([0.0, 1.0, 1e6]), K0, rtol=1e-14)
    assert prony.shear_modulus(1e6) < 0.8 * prony.G0  # the paper weights of τ <= 100 s sum to 0.28
    same = fit_cover(path, nu=0.35).material()
    assert same["k"] == same["g"]


def test_bulk_choice_moves_the_core_root(tmp_path, paper_nip):
    """The paper series fitted from 1e-2 … 1e4 Hz with ``--bulk elastic``, in the default roll (coarse free mesh,
    paper nip) at 146.1 rad/s: the core root is that of the paper series with k = 0 typed in, within 0.1 %
    (measured 210.04 Hz, -0.580 1/s), and its σ lies above the paper cover's (k = g: 207.68 Hz, -1.439 1/s) by
    more than 0.5 1/s: the bulk terms carry about 60 % of the decay (docs/materials.md)."""
    from fenics_barring.cover_data.sensitivity import root_sensitivity
    case, nip = paper_nip
    fit = fit_cover(paper_sweep(tmp_path / "paper.csv", 10.0 ** np.linspace(-2, 4, 31)), nu=0.35, bulk="elastic")
    elastic = root_sensitivity(fit, case, nip=nip)
    typed = config.load_case("default", FREE_COARSE + material_overrides({"k": [0.0] * PAPER_G.size}))
    f_typed, s_typed = core_root(nip, typed)
    assert (elastic.freq, elastic.sigma) == (pytest.approx(f_typed, rel=1e-3), pytest.approx(s_typed, rel=1e-3))
    f_same, s_same = core_root(nip, case)
    assert s_same < 0 and elastic.sigma < 0 and elastic.sigma - s_same > 0.5


def test_terms_beyond_the_data_at_the_operating_temperature(tmp_path):
    """A master curve over 1e-2 … 1e4 Hz at 30 °C run at 40 °C (WLF stated): the data cover f / a_T(40 °C) there;
    the terms whose corner 1/(2π τ_i a_T) lies outside are the extrapolated ones (the slow end's terms, which
    stand in for the paper's τ = 1e3, 1e4 s), listed in the case file."""
    path = paper_sweep(tmp_path / "paper.csv", 10.0 ** np.linspace(-2, 4, 31))
    fit = fit_cover(path, nu=0.35, T_ref=T_REF, temperature=40.0, wlf=(C1, C2))
    lo, hi, beyond = fit.extrapolated_terms()
    assert (lo, hi) == (pytest.approx(1e-2 / a_T(40.0), rel=1e-9), pytest.approx(1e4 / a_T(40.0), rel=1e-9))
    tau = fit.prony.tau
    np.testing.assert_array_equal(beyond, (tau > 1 / (2 * np.pi * 1e-2)) | (tau < 1 / (2 * np.pi * 1e4)))
    assert beyond.any() and "extrapolated, not measured" in cover_toml(fit, "paper.csv")


def test_bulk_relaxing_like_the_shear_is_reported_where_no_polymer_has_it():
    """k = g with the transition cover's weights (Σ g = 1 − 10 MPa / 3 GPa) puts K∞ at 0.0033 K0: reported;
    not with --bulk elastic, nor for the paper's series (K∞ = 0.62 K0)."""
    from fenics_barring.cover_data.command import CoverFit
    from fenics_barring.cover_data.prony import PronyFit

    def cover(g, tau, bulk):
        return CoverFit(None, None, None, None, PronyFit(3e9, g, tau, 0.0, 0.0, g.size), 0.35, None, None, bulk)

    assert "K_inf = 0.0033 K0" in cover(TRANSITION_G, TRANSITION_TAU, "same").bulk_note()
    assert cover(TRANSITION_G, TRANSITION_TAU, "elastic").bulk_note() == ""
    assert cover(PAPER_G, PAPER_TAU, "same").bulk_note() == ""


def test_shear_data_give_e0_from_nu(tmp_path):
    """G′, G″ of a series with G0 → E0 = 2 (1 + ν) G0, the same g and τ."""
    f = 10.0 ** np.linspace(-2, 4, 61)
    G0 = PAPER_E0 / 2.7
    stor, loss = storage_loss(G0, PAPER_G, PAPER_TAU, 2 * np.pi * f)
    path = write_csv(tmp_path / "shear.csv", "f,G_stor,G_loss", "Hz,GPa,GPa", zip(f, stor / 1e9, loss / 1e9))
    fit = fit_cover(path, nu=0.35)
    assert fit.data.modulus == "G"
    assert fit.material()["E0"] == pytest.approx(2 * 1.35 * G0, rel=1e-4)
    with pytest.raises(InputError, match="--nu = 0.5 is outside"):
        fit_cover(path, nu=0.5)
