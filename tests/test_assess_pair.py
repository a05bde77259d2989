"""``assess`` with a mating roll on its own support: the name of each coupled mode from its shape, the bands of
both modes, the predictor's windows of the mating mode, and the rate of each mode of a two-mode record."""

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.linalg import eigh

from fenics_barring.assessment import growth_rate, rules, scan

M_U = 572.0   # the upper roll's mass (kg)


def shares(m_l, k_l, k_n, k_u=0.0):
    """The upper roll's kinetic-energy share M Y_u² / (M Y_u² + m_l Y_l²) of each undamped mode (lower first) of
    two masses on their supports joined by the nip, from the generalised eigenproblem K Y = ω² M Y."""
    K = np.array([[k_u + k_n, -k_n], [-k_n, k_l + k_n]])
    w2, Y = eigh(K, np.diag([M_U, m_l]))
    return [M_U * Y[0, i] ** 2 / (M_U * Y[0, i] ** 2 + m_l * Y[1, i] ** 2) for i in range(2)]


def test_a_stiff_support_leaves_one_mode_to_each_roll():
    """A mating roll on a support 100 × stiffer than the nip barely moves in the upper roll's mode (its share
    → 1) and carries the other alone: upper-roll-dominated, mating-roll-dominated."""
    q = shares(m_l=400.0, k_l=1e11, k_n=9.6e8)
    assert q[0] > 0.99 and q[1] < 0.01
    assert [rules.mode_shape(x) for x in q] == ["upper-roll-dominated", "mating-roll-dominated"]


def test_a_mating_roll_tuned_to_the_nipped_mode_couples_both():
    """2000 kg on 3.158e9 N/m (its own mode 200 Hz, within 5 % of the upper roll's nipped 210 Hz) joined by the
    stiff nip 9.6e8 N/m: both modes are shared (Y_l/Y_u ≈ 0.47 and −0.63), both are coupled."""
    q = shares(m_l=2000.0, k_l=3.158e9, k_n=9.6e8)
    assert 0.5 < q[0] < 0.65 and 0.35 < q[1] < 0.5 and q[0] + q[1] == pytest.approx(1.0, abs=1e-12)
    assert [rules.mode_shape(x) for x in q] == ["coupled", "coupled"]


@pytest.mark.parametrize("q, expected", [
    (1.0, "upper-roll-dominated"), (0.67, "upper-roll-dominated"), (2 / 3, "coupled"), (0.5, "coupled"),
    (1 / 3, "coupled"), (0.33, "mating-roll-dominated"), (0.0, "mating-roll-dominated")])
def test_coupled_when_the_lesser_share_is_half_the_greater_at_least(q, expected):
    assert rules.mode_shape(q) == expected


def test_a_share_outside_zero_to_one_is_refused():
    with pytest.raises(ValueError, match="upper_share"):
        rules.mode_shape(1.2)


def test_the_bands_of_both_modes_are_scanned():
    """Explicit modes 158.66 Hz (core) and 264.0 Hz (mating) over 139–142 rad/s (± 3 %, 134.83–146.26): ω_N =
    2π f/N puts N = 7 of the core mode at 142.41 rad/s and N = 12 of the mating mode at 138.23; no other band of
    either (N = 8: 124.61, N = 11: 150.80, N = 13: 127.60 rad/s)."""
    modes = [{"name": "core", "f": 158.66}, {"name": "mating", "f": 264.0}]
    b = scan.mode_bands(modes, 139.0, 142.0, 3.0)
    assert [(x["N"], x["mode"]) for x in b] == [(12, "mating"), (7, "core")]
    assert [x["omega_N"] for x in b] == pytest.approx([2 * math.pi * 264.0 / 12, 2 * math.pi * 158.66 / 7], rel=1e-12)
    speeds = scan.speeds(b, [], 140.5, 139.0, 142.0)
    w = np.array([s["omega"] for s in speeds])
    for x in b:   # each band's ω_N ± 3 rad/s covered at the step, its speeds named for its mode
        inside = (w >= x["omega_N"] - 3.0) & (w <= x["omega_N"] + 3.0)
        assert np.max(np.diff(w[inside])) <= scan.STEP + 1e-9
        assert np.min(np.abs(w - x["omega_N"])) <= 0.5 * scan.STEP + 1e-9
    mid = 0.5 * (b[0]["omega_N"] + b[1]["omega_N"])
    for s in speeds:
        assert (s["N"], s["mode"]) == ((12, "mating") if s["omega"] < mid else (7, "core"))
    # a fixed mating roll: one mode, the upper roll's, and the bands of the single roll
    one = scan.mode_bands([{"name": "core", "f": 202.4}], 130.0, 165.0)
    assert [(x["N"], x["omega_N"]) for x in one] == [(x["N"], x["omega_N"]) for x in scan.bands(202.4, 130.0, 165.0)]


def test_the_verdict_names_the_band_of_each_mode():
    bands = [{"N": 12, "label": "band N = 12 of the mating mode (coupled)", "speeds": [138.0], "classes": ["grows"]},
             {"N": 7, "label": "band N = 7 of the core mode (coupled)", "speeds": [142.5], "classes": ["decays"]}]
    v, why = rules.verdict(bands)
    assert v == "bars" and "of the mating mode" in why


def test_a_growing_mating_root_is_a_predicted_window():
    """The predictor's map of a pair: in band 12 the largest root is the mating mode's, growing at 140–141 rad/s;
    the core root and the memory roots decay: the window is N = 12, 140–141 rad/s."""
    omega = np.array([139.0, 140.0, 141.0, 142.0])
    sigma = np.full((4, 12), -1.0)
    sigma[:, 11] = [-0.2, 0.3, 0.1, -0.4]
    origin = [["memory tau=0.1"] * 11 + ["mating"] for _ in omega]
    m = SimpleNamespace(omega=omega, orders=np.arange(1, 13), sigma=sigma, origin=origin,
                        regeneration=np.full((4, 12), 0.2), core_sigma=np.full(4, -0.5), core_polygon=np.full(4, 7))
    assert rules.predicted_windows(m) == [{"N": 12, "lo": 140.0, "hi": 141.0}]
    origin = [["memory tau=0.1"] * 12 for _ in omega]   # the same rates of a memory root: no window of their own
    assert rules.predicted_windows(SimpleNamespace(**{**vars(m), "origin": origin})) == []


@pytest.mark.slow
@pytest.mark.parametrize("s_core, s_mating, a_mating", [(-0.4, 1.0, 1.0), (0.3, -1.5, 0.3)])
def test_each_mode_of_a_two_mode_record_has_its_own_rate(s_core, s_mating, a_mating):
    """A kicked pair's record: a static deflection, the two coupled modes at 158.7 and 264.0 Hz with their own
    rates, 1 % noise; each mode's rate within 3 standard errors (and 0.02 1/s) of the truth, from frequencies
    0.3 % and 0.6 % off (the predictor's)."""
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 0.3 + 1e-12, 1e-4)
    y = (6.7e-5 + 1e-6 * np.exp(s_core * t) * np.cos(2 * np.pi * 158.7 * t + 0.3)
         + a_mating * 1e-6 * np.exp(s_mating * t) * np.cos(2 * np.pi * 264.0 * t + 1.1)
         + 1e-8 * rng.standard_normal(t.size))
    est = growth_rate.estimate_modes(t, y, [265.6, 159.1], 0.02, 0.3)
    assert [e.f for e in est] == pytest.approx([158.7, 264.0], abs=0.01)
    for e, truth in zip(est, (s_core, s_mating)):
        assert e.determined
        assert abs(e.sigma - truth) <= max(3 * e.sigma_err, 0.02)


def test_each_speed_is_classed_for_each_mode_in_its_own_band():
    """The pair: every speed has one row per mode, in that mode's nearest band (N = 12 of the mating mode, N = 7
    of the core mode over 137–144 rad/s); the speed grows where either mode grows, decays where both decay."""
    from fenics_barring.assessment.command import _mode_speeds, _per_speed
    modes = [{"name": "core", "f": 158.66}, {"name": "mating", "f": 264.0}]
    b = scan.mode_bands(modes, 139.0, 142.0, 1.0)
    speeds = scan.speeds(b, [], 140.5, 139.0, 142.0)
    rows = _mode_speeds(speeds, b, modes, pair=True)
    assert len(rows) == 2 * len(speeds)
    assert {(r["N"], r["mode"]) for r in rows} == {(7, "core"), (12, "mating")}
    assert _mode_speeds(speeds, b, modes, pair=False) == speeds
    classes = [{"omega": 140.0, "class": "decays"}, {"omega": 140.0, "class": "grows"},
               {"omega": 141.0, "class": "decays"}, {"omega": 141.0, "class": "decays"},
               {"omega": 142.0, "class": "marginal"}, {"omega": 142.0, "class": "decays"}]
    assert _per_speed(classes) == [{"omega": 140.0, "class": "grows"}, {"omega": 141.0, "class": "decays"},
                                   {"omega": 142.0, "class": "marginal"}]
