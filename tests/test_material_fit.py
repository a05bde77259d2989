"""Covers from measurements: ``material fit`` (fenics_barring.viscoelastic_data, prony_fit, cover_fit) and the
cover at its temperature (material.temperature, τ_i a_T in the solver's Prony series and in the predictor).

* round trip: E′, E″ of the paper's Prony series over 1e-2 … 1e6 Hz (30 points per decade) → ``material fit``
  → the written series reproduces E′ and E″ within 1 %, and the predictor's N = 9 core root at 146.1 rad/s
  (frequency and σ) within 2 % of the paper series';
* pyvisco's verification data (tests/data/pyvisco, BSD-3, its LICENSE kept): our fits against the ANSYS
  Prony series published there, to the tolerances stated at each test;
* time–temperature superposition on raw sets made from a stated series and WLF law;
* temperature: τ_i scaled by the analytic a_T, and the predictor's map moved accordingly;
* bad data: one-line error, exit 2, nothing written.
"""

import tomllib
from pathlib import Path

import numpy as np
import pytest

from fenics_barring import cli, config
from fenics_barring import viscoelastic_data as vd
from fenics_barring.errors import InputError
from fenics_barring.material import Prony
from fenics_barring.prony_fit import fit_prony, relaxation_modulus, storage_loss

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
    data = vd.read_test_data(PYVISCO / "freq_master" / "freq_user_master.csv")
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
    data = vd.read_test_data(PYVISCO / "time_master" / "time_user_master.csv")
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
    """The published shift factors (-50 … 100 °C, T_ref = -5 °C) are WLF-like: the fit reproduces them within
    0.5 decade RMS (the points bend more than WLF at the cold end) with R² > 0.99."""
    shifts = vd.read_shift_factors(PYVISCO / "freq_master" / "freq_user_master__shift_factors.csv", -5.0)
    law = vd.fit_wlf(shifts)
    assert law.r2 > 0.99 and law.fits
    assert np.sqrt(np.mean((law.log_shift(shifts.T) - shifts.log_aT) ** 2)) < 0.5


# --------------------------------------------------------------------------------- time-temperature superposition
def raw_sweep(path, temps, f=10.0 ** np.linspace(-1, 2, 16)):
    """Raw sets of the paper's series at T_REF with the WLF law above: E′, E″ (MPa) at f (Hz) per temperature."""
    rows = []
    for T in temps:
        stor, loss = storage_loss(PAPER_E0, PAPER_G, PAPER_TAU, 2 * np.pi * f * a_T(T))
        rows += [(fi, s / 1e6, lo / 1e6, T) for fi, s, lo in zip(f, stor, loss)]
    return write_csv(path, "f,E_stor,E_loss,T", "Hz,MPa,MPa,C", rows)


def test_master_curve_recovers_the_shifts_of_a_stated_series(tmp_path):
    """Exact data: shifts within 0.005 decade of the WLF law they were made with, a_T(T_ref + 10) within 0.5 %."""
    temps = np.arange(0.0, 91.0, 10.0)
    data = vd.read_test_data(raw_sweep(tmp_path / "raw.csv", temps))
    master, shifts = vd.master_curve(data, T_REF)
    np.testing.assert_allclose(shifts.log_aT, np.log10(a_T(temps)), atol=0.005)
    law = vd.fit_wlf(shifts)
    assert 10.0 ** law.log_shift(T_REF + 10) == pytest.approx(a_T(T_REF + 10), rel=0.005)
    assert master.T is None and np.all(np.diff(master.x) >= 0)


def test_sets_that_do_not_superpose_are_flagged(tmp_path, capsys):
    """pyvisco's examples/freq_user_raw.csv: E′ changes by only 5 … 15 % within the cold sets and neighbouring
    curves do not superpose, so for several neighbours the best least-squares shift is the least overlap
    allowed: those shifts are flagged (log warning, case-file comment, figure); the shipped sweep has none."""
    data = vd.read_test_data(PYVISCO / "examples" / "freq_user_raw.csv")
    _, shifts = vd.master_curve(data, -5.0)
    assert shifts.undetermined.sum() > 0 and not shifts.undetermined[np.argmin(np.abs(shifts.T + 5.0))]
    _, example = vd.master_curve(vd.read_test_data(EXAMPLE), T_REF)
    assert example.n_undetermined == 0
    out = tmp_path / "cover.toml"
    status, _, err = fit_cli(capsys, PYVISCO / "examples" / "freq_user_raw.csv", "--nu", 0.35,
                             "--reference-temperature", -5, "--out", out)
    assert status == 0 and "do not superpose on their neighbours" in err
    assert "do not superpose on their neighbours" in out.read_text()


def test_master_curve_of_relaxation_sets(tmp_path):
    """Relaxation tests (E(t), 1 … 1000 s) at 20 … 60 °C of the same cover: the sets shift to reduced time t / a_T,
    within 0.01 decade of the law (measured 0.0005; exact data, interpolation between 16 points per set); the
    Prony fit of the master curve within 0.5 % (0.39 %)."""
    temps = np.arange(20.0, 61.0, 10.0)
    t = 10.0 ** np.linspace(0, 3, 16)
    rows = [(ti, E / 1e6, T) for T in temps for ti, E in zip(t, relaxation_modulus(PAPER_E0, PAPER_G, PAPER_TAU,
                                                                                 t / a_T(T)))]
    data = vd.read_test_data(write_csv(tmp_path / "relax.csv", "t,E_relax,T", "s,MPa,C", rows))
    master, shifts = vd.master_curve(data, T_REF)
    np.testing.assert_allclose(shifts.log_aT, np.log10(a_T(temps)), atol=0.01)
    fit = fit_prony(master)
    assert fit.max_error < 0.005


def test_shipped_example_gives_the_cover_it_was_made_from(tmp_path, capsys):
    """docs/cases/dma-sweep-raw.csv (docs/cases/dma_example.py: the paper's series at 30 °C, WLF 8.86/101.6,
    0.5 % / 2 % scatter): a_T at 40 °C within 5 % of the law's (measured 0.1 %); over 1e-4 … 1e4 Hz at 30 °C
    the fitted E′ within 1 % (0.12 %) and E″ within 4 % (2.6 %) of the stated series'. Above 1e4 Hz only the
    coldest sets lie, where E′ rises 2–3 % per decade: 0.5 % scatter shifts them by up to 0.1 decade, and the
    steep E″ there by up to 18 %."""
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
        vd.read_shift_factors(path, 30.0)
    assert fragment in str(err.value)


def test_bad_data_through_the_command_line(run_cli, tmp_path):
    """The same check as a user meets it: ``python -m fenics_barring material fit`` in a subprocess."""
    data = write_csv(tmp_path / "short.csv", "t,E_relax", "s,MPa", [(1.0, 10.0), (2.0, 9.0)])
    result = run_cli(["material", "fit", data, "--nu", "0.35", "--out", tmp_path / "c.toml"])
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.splitlines() == [f"error: {data}: 2 points; at least 5 are needed"]
    assert not (tmp_path / "c.toml").exists() and not (tmp_path / "c.png").exists()


def test_shear_data_give_e0_from_nu(tmp_path):
    """G′, G″ of a series with G0 → E0 = 2 (1 + ν) G0, the same g and τ."""
    f = 10.0 ** np.linspace(-2, 4, 61)
    G0 = PAPER_E0 / 2.7
    stor, loss = storage_loss(G0, PAPER_G, PAPER_TAU, 2 * np.pi * f)
    path = write_csv(tmp_path / "shear.csv", "f,G_stor,G_loss", "Hz,GPa,GPa", zip(f, stor / 1e9, loss / 1e9))
    from fenics_barring.cover_fit import fit_cover
    fit = fit_cover(path, nu=0.35)
    assert fit.data.modulus == "G"
    assert fit.material()["E0"] == pytest.approx(2 * 1.35 * G0, rel=1e-4)
    with pytest.raises(InputError, match="--nu = 0.5 is outside"):
        fit_cover(path, nu=0.5)
