"""The diameter ratio as a design lever (fenics_barring.predict.ratio_lever), the explicit checks of the two-delay
predictor (fenics_barring.predict.ratio_check) and their committed results (docs/data/two-covers-checks.json,
docs/data/two-covers-overviscous-coarse.json).

Cheap tests only: no static nip, no explicit run (the runs are docs/predictor.md §6's)."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from fenics_barring import config
from fenics_barring.predict import RatioMap, Root
from fenics_barring.predict import ratio_check, ratio_lever

ROOT = Path(__file__).resolve().parents[1]
CASE = str(ROOT / "docs" / "cases" / "two-covers-overviscous.toml")
CHECKS = ROOT / "docs" / "data" / "two-covers-checks.json"
MAP = ROOT / "docs" / "data" / "two-covers-overviscous-coarse.json"
#: the predictor's calibrated error at the frequency-corrected speed (1/s; docs/predictor.md, "The predictor's
#: error, measured": within 0.3 1/s of the explicit σ)
CALIBRATED = 0.3


def tent_map(centres, half_width, omegas):
    """A synthetic map: at ratio i, σ = h − |ω − c_i| (1/s), one window (c_i − h, c_i + h) exactly (its edges
    lie on straight pieces of σ, which the windows' linear interpolation finds exactly)."""
    ratios = np.linspace(0.5, 2.0, len(centres))
    sigma = np.array([half_width - np.abs(omegas - c) for c in centres])
    z = np.zeros_like(sigma)
    return RatioMap(omegas, ratios, 1.0, sigma, z.astype(int), [[""] * omegas.size] * len(centres), sigma, z, z, z,
                    np.zeros(len(centres)), np.zeros(len(centres)))


def test_the_best_ratio_puts_the_nearest_window_furthest_from_the_operating_speed():
    """Windows of half-width 2 rad/s centred at c_i; ω_op = 150 rad/s. The clearance is |c_i − 150| − 2 outside
    the window, 0 inside; the best ratio is the one whose centre is furthest away (by hand: 165 → 13 rad/s)."""
    omegas = np.arange(120.0, 180.01, 0.5)
    centres = [150.3, 144.0, 165.0, 151.0, 137.5]
    m = tent_map(centres, 2.0, omegas)
    windows = m.windows()
    for w, c in zip(windows, centres):
        assert w == pytest.approx([(c - 2.0, c + 2.0)], abs=1e-9)
    expected = [max(abs(c - 150.0) - 2.0, 0.0) for c in centres]
    np.testing.assert_allclose(ratio_lever.clearances(windows, 150.0), expected, atol=1e-9)
    ratio, gap = ratio_lever.best_ratio(m.ratio, windows, 150.0)
    assert ratio == m.ratio[2] and gap == pytest.approx(13.0)


def test_an_operating_speed_per_ratio_is_the_same_as_windows_shifted_by_its_offset():
    """Reading ω_op + d_i on ratio i's windows is reading ω_op on the windows shifted by −d_i."""
    omegas = np.arange(120.0, 180.01, 0.5)
    centres, offsets = [150.3, 144.0, 165.0, 151.0, 137.5], np.array([1.0, -2.0, 0.5, 3.0, -1.5])
    shifted = tent_map([c - d for c, d in zip(centres, offsets)], 2.0, omegas)
    m = tent_map(centres, 2.0, omegas)
    np.testing.assert_allclose(ratio_lever.clearances(m.windows(), 150.0 + offsets),
                               ratio_lever.clearances(shifted.windows(), 150.0), atol=1e-9)
    assert ratio_lever.best_ratio(m.ratio, m.windows(), 150.0 + offsets) == \
        pytest.approx(ratio_lever.best_ratio(shifted.ratio, shifted.windows(), 150.0))


def test_a_ratio_without_windows_is_clear_and_ties_go_to_equal_rolls():
    assert ratio_lever.clearance([], 150.0) == math.inf
    assert ratio_lever.clearance([(140.0, 145.0), (160.0, 170.0)], 150.0) == pytest.approx(5.0)
    assert ratio_lever.best_ratio([0.5, 0.9, 1.2], [[(150.0, 152.0)], [], []], 150.0) == (0.9, math.inf)
    with pytest.raises(ValueError):
        ratio_lever.best_ratio([0.5], [], 150.0)


def test_the_kicked_run_of_a_ratio_is_the_assessments_with_the_mating_roll_resized():
    """D_l/D_u = 1.5 on the 0.21-m roll: R_l = 0.315 m with the case's 7-mm cover; both covers round, the kick and
    the load ramp of assess's runs, constant speed."""
    case = ratio_check.check_case(CASE, 1.5, 147.0)
    assert case.geometry.lower_radius == pytest.approx(1.5 * case.geometry.outer_radius)
    assert case.geometry.lower_radius - case.mating_roll.inner_radius == pytest.approx(0.007)
    assert case.mesh.sectors == case.mating_mesh.sectors == 64
    assert (case.load.kick_impulse, case.load.kick_time, case.load.ramp_time) == (1.5, 0.015, 0.005)
    assert case.rotation.schedule == "constant" and case.rotation.omega == 147.0
    assert case.end_time == ratio_check.END_TIME
    with pytest.raises(config.CaseError, match="diameter ratio 0.02"):
        ratio_check.check_case(CASE, 0.02, 147.0)


def test_the_decisive_roots_are_those_a_record_shows_as_vibrations():
    """A 0.3-s record: the coupled mode counts, the over-viscous term's imprint (τ/β = 0.1/0.382 = 0.26 s) counts,
    the paper's slowest one (1e4 s) is a steady line in it."""
    roots = [Root(-1.0 + 900j, 150.0, "core"), Root(0.5 + 900j, 150.0, "memory tau=0.1", 0.1, 0.1 / 0.382),
             Root(-1e-4 + 900j, 150.0, "mating memory tau=10000", 1e4, 1e4 / 0.97)]
    assert [r.origin for r in ratio_check.decisive_roots(roots, 0.3)] == ["core", "memory tau=0.1"]


def test_the_explicit_common_contact_of_two_covers_is_the_thin_layer_factor_stiffer_than_their_series():
    """Two thin layers (Winkler, F ∝ δ^(3/2) at one relative curvature) in one contact carry the force at 2^(2/3)
    times one layer's approach, where the predictor's series of two rigid-circle nips has twice it: the common
    contact is 2^(1/3) times as stiff as the series. The explicit runs' frequency against the predictor's core
    root, with the support spring k in parallel, (f_expl/f_pred)² = (k + X k_s)/(k + k_s), gives X within 3 % of
    2^(1/3) at every ratio (the Green–Lagrange nip's own 1–2 % softening included)."""
    checks = json.loads(CHECKS.read_text())["rows"]
    m = json.loads(MAP.read_text())["map"]
    k = config.load_case(CASE).core.stiffness
    assert len({r["ratio"] for r in checks}) >= 3
    for r in checks:
        i = int(np.argmin(np.abs(np.array(m["ratio"]) - r["ratio"])))
        assert m["ratio"][i] == pytest.approx(r["ratio"])
        ks = m["k_upper"][i] * m["k_mating"][i] / (m["k_upper"][i] + m["k_mating"][i])
        x = ((r["explicit_f"] / r["predicted"]["core_f"]) ** 2 * (k + ks) - k) / ks
        assert x == pytest.approx(2 ** (1 / 3), rel=0.03), r["run"]


def test_the_committed_checks_meet_the_issues_criterion():
    """≥ 3 diameter ratios × ≥ 3 speeds, every run determined and its energy books closed; wherever the explicit σ
    is clear of zero by the calibrated 0.3 1/s and its own error, the predictor at ω f_pred/f_expl has its sign."""
    rows = json.loads(CHECKS.read_text())["rows"]
    per_ratio = {}
    for r in rows:
        per_ratio.setdefault(r["ratio"], set()).add(r["omega"])
    assert len(per_ratio) >= 3 and sum(len(w) >= 3 for w in per_ratio.values()) >= 3
    clear = 0
    for r in rows:
        assert r["determined"] and r["energy_error"] < 1e-5, r["run"]
        pred, expl = r["predicted_at_f_expl"]["sigma"], r["explicit_sigma"]
        if abs(expl) > CALIBRATED + r["explicit_err"]:
            clear += 1
            assert np.sign(pred) == np.sign(expl), r["run"]
    assert clear >= len(rows) // 2   # most runs test a sign
