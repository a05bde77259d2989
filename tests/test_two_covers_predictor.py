"""The predictor for two covered rolls (fenics_barring.predict.two_covers), checked against values computed here
independently of it:

* a rigid, memory-free mating cover leaves today's pair predictor's roots (core, mating and memory roots);
* two identical covers on identical rolls at the same speed: the roots are those of Z = 0 (the in-phase mode,
  closed form), of today's single roll on a rigid counter-surface and of the cover's own nip K = 0; and swapping
  two different rolls and covers (upper ↔ mating, ω ↔ ω_l) leaves the roots;
* without memory the two modes are the two-mass modes of an eigenvalue solution with the series nip stiffness;
* one triangular Prony kernel per cover: G(s) equals the hand-integrated closed form, each cover with its own
  roll's revolution delay;
* the argument principle counts as many roots in a band as the continuation finds;
* the static nip of the mating cover (nip.py on the mating cover's own mesh) and the refusals, one line each.
"""

import json
import math

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from fenics_barring import config
from fenics_barring.config import CaseError
from fenics_barring.predict import DelayModel
from fenics_barring.predict.two_covers import TwoCovers, nip_only
from tests.test_mating_roll import companion_roots
from tests.test_predict import synthetic_model, winding_number

OMEGA = 146.1


def rigid_cover(k=1e19):
    """A memory-free mating cover 1e10 x stiffer than the upper one: its compliance vanishes."""
    return DelayModel(mass=0.0, damping=0.0, spring=0.0, k_n=k)


def assert_same_roots(got, expected, rtol=1e-7):
    """One found root per expected one (an optimal one-to-one assignment), each within rtol of the expected root's
    length scale max(|Re s|, 0.01) (1/s; ≈ 1/τ for a memory root, whose neighbours can be that close)."""
    got, expected = np.asarray(got), np.asarray(expected)
    assert got.size == expected.size
    cost = np.abs(expected[:, None] - got[None, :])
    i, j = linear_sum_assignment(cost)
    scale = np.maximum(np.abs(expected[i].real), 1e-2)
    assert np.max(cost[i, j] / scale) < rtol, np.max(cost[i, j] / scale)


@pytest.mark.parametrize("mating", [None, (800.0, 300.0, 4e8)])
def test_a_rigid_mating_cover_gives_todays_pair_roots(mating):
    """Fixed and sprung mating roll: every root of today's predictor (one cover, memory in every band) within
    1e-9 of |s|, with the same origin and band."""
    upper = synthetic_model()
    upper.mating = mating
    ref = {(r.origin, r.polygon): r.s for r in upper.roots(OMEGA, n_max=12)}
    got = {(r.origin, r.polygon): r.s for r in TwoCovers(upper, rigid_cover(), 0.5).roots(OMEGA, n_max=12)}
    assert set(got) == set(ref) and len(ref) > 30
    for key, s in ref.items():
        assert abs(got[key] - s) < 1e-9 * abs(s), key


def test_identical_covers_on_identical_rolls_split_into_three_known_sets():
    """G = 2 Z K (Z + K) for Z_u = Z_l = Z, K_u = K_l = K: the in-phase mode Z = 0 (the nip not deformed; closed
    form), today's single roll on a rigid counter-surface (Z + K = 0) and the interface modes K = 0 (today's
    model of the cover without mass), every root within 1e-7 of its scale."""
    M, c, k = 572.0, 84.0, 51.8e6
    pair = synthetic_model()
    pair.mating = (M, c, k)
    roots = TwoCovers(pair, nip_only(synthetic_model()), 1.0).roots(OMEGA, n_max=12)
    in_phase = complex(-c / (2 * M), math.sqrt(k / M - (c / (2 * M)) ** 2))
    single = [r.s for r in synthetic_model().roots(OMEGA, n_max=12)]
    interface = [r.s for r in nip_only(synthetic_model()).roots(OMEGA, n_max=12)]
    assert_same_roots([r.s for r in roots], [in_phase, *single, *interface])


def test_swapping_the_rolls_leaves_the_roots():
    """Two different rolls with different covers, ω_l = 0.8 ω: the pair seen from the mating roll (its mass,
    support and cover on top, turning at ω_l) has the same roots, the names core and mating exchanged."""
    up = synthetic_model(g=(0.03, 0.05, 0.04), taus=(1e-4, 0.3, 1.0))
    low = synthetic_model(g=(0.02, 0.06), taus=(2e-4, 0.5))
    m_u, c_u, k_u = up.mass, up.damping, up.spring
    m_l, c_l, k_l = 700.0, 150.0, 9e7
    low.k_n = 6e8
    up.mating = (m_l, c_l, k_l)
    a = TwoCovers(up, nip_only(low), 0.8)
    top = synthetic_model(g=(0.02, 0.06), taus=(2e-4, 0.5))
    top.k_n, top.mass, top.damping, top.spring, top.mating = 6e8, m_l, c_l, k_l, (m_u, c_u, k_u)
    b = TwoCovers(top, nip_only(synthetic_model(g=(0.03, 0.05, 0.04), taus=(1e-4, 0.3, 1.0))), 1 / 0.8)
    ra, rb = a.roots(OMEGA, n_max=14), b.roots(0.8 * OMEGA, n_max=18)
    top_s = 12.5 * OMEGA  # below both band cuts
    sa = np.array([r.s for r in ra if r.s.imag < top_s])
    sb = np.array([r.s for r in rb if r.s.imag < top_s])
    assert sa.size > 40
    assert_same_roots(sb, sa, rtol=1e-7)
    names = {r.origin: r.s for r in ra if r.origin in ("core", "mating")}
    swapped = {r.origin: r.s for r in rb if r.origin in ("core", "mating")}
    assert abs(names["core"] - swapped["mating"]) < 1e-8 * abs(names["core"])
    assert abs(names["mating"] - swapped["core"]) < 1e-8 * abs(names["mating"])


@pytest.mark.parametrize("sprung", [False, True])
def test_memory_free_modes_are_the_two_mass_modes_with_the_series_nip(sprung):
    """Elastic covers k_u = 9.7e8, k_l = 6.1e8 N/m: one stiffness 1/(1/k_u + 1/k_l) between the masses; the roots
    are the damped modes of the first-order eigenvalue problem (fixed mating roll: the closed form of one mass)."""
    M, c, k = 572.0, 84.0, 51.8e6
    k_u, k_l = 9.7e8, 6.1e8
    k_s = 1.0 / (1.0 / k_u + 1.0 / k_l)
    mating = (400.0, 2e3, 1.2e9) if sprung else None
    upper = DelayModel(mass=M, damping=c, spring=k, k_n=k_u, mating=mating)
    roots = TwoCovers(upper, rigid_cover(k_l), 0.7).roots(OMEGA, n_max=30)
    if sprung:
        expected = companion_roots([M, 400.0], [c, 2e3], [k, 1.2e9], k_s)
    else:
        expected = np.array([complex(-c / (2 * M), math.sqrt((k + k_s) / M - (c / (2 * M)) ** 2))])
    got = np.sort_complex(np.array([r.s for r in roots]))
    assert {r.origin for r in roots} == ({"core", "mating"} if sprung else {"core"})
    np.testing.assert_allclose(got[np.argsort(got.imag)], expected, rtol=1e-9)


def triangle_stiffness(s, omega, k_n, g, tau, width):
    """K(s) = k_n − (1/τ) I(s)/(1 − e^{−(s + 1/τ)T}), T = 2π/ω, of one Prony term on the kernel
    w(Δ) = g k_n (1 − |Δ|/Θ) (periodic: w(Δ) + w(2π − Δ) over one revolution), integrated by hand:
    I = (g k_n/ω) [1/b − (1 − e^{−bΘ})/(b²Θ) + e^{−2πb} (−1/b + (e^{bΘ} − 1)/(b²Θ))], b = (s + 1/τ)/ω."""
    b = (s + 1.0 / tau) / omega
    th = width
    near = 1.0 / b - (1.0 - np.exp(-b * th)) / (b**2 * th)
    back = np.exp(-2 * math.pi * b) * (-1.0 / b + (np.exp(b * th) - 1.0) / (b**2 * th))
    integral = g * k_n / omega * (near + back)
    return k_n - integral / tau / (1.0 - np.exp(-2 * math.pi * b))


def triangle_model(k_n, g, tau, width, **support):
    """:class:`DelayModel` of one Prony term on that triangular kernel, sampled exactly (it is piecewise linear)."""
    dpsi = width / 40
    w = g * k_n * np.clip(1.0 - dpsi * np.arange(44) / width, 0.0, None)
    return DelayModel(k_n=k_n, taus=np.array([tau]), w=w[None, :], dpsi=dpsi, **support)


@pytest.mark.parametrize("sprung", [False, True])
def test_the_characteristic_function_of_one_prony_term_per_cover_is_the_hand_computed_one(sprung):
    """Upper cover τ = 0.5 s, g = 0.3, Θ = 0.02 rad; mating cover τ = 0.05 s, g = 0.2, Θ = 0.012 rad, turning at
    ω_l = 0.6 ω (T_l = T_u/0.6): G = Z_u Z_l (K_u + K_l) + K_u K_l (Z_u + Z_l) (fixed: Z_u (K_u + K_l) + K_u K_l),
    each K the closed form with its own delay, to 1e-10 at rates on and off the axis, near and far from poles."""
    mating = (800.0, 300.0, 4e8) if sprung else None
    upper = triangle_model(9.7e8, 0.3, 0.5, 0.02, mass=572.0, damping=84.0, spring=51.8e6, mating=mating)
    lower = triangle_model(7.0e8, 0.2, 0.05, 0.012, mass=0.0, damping=0.0, spring=0.0)
    model = TwoCovers(upper, lower, 0.6)
    s = np.array([-3.0 + 1300.0j, 0.5 + 700.0j, -1.9 + 9 * OMEGA * 1j, -20.0 + 6 * 0.6 * OMEGA * 1j + 0.3j])
    ku = triangle_stiffness(s, OMEGA, 9.7e8, 0.3, 0.5, 0.02)
    kl = triangle_stiffness(s, 0.6 * OMEGA, 7.0e8, 0.2, 0.05, 0.012)
    zu = 572.0 * s**2 + 84.0 * s + 51.8e6
    if sprung:
        zl = 800.0 * s**2 + 300.0 * s + 4e8
        expected = zu * zl * (ku + kl) + ku * kl * (zu + zl)
    else:
        expected = zu * (ku + kl) + ku * kl
    np.testing.assert_allclose(model.characteristic(s, OMEGA), expected, rtol=1e-10)
    got_u, got_l = model.dynamic_stiffness(s, OMEGA)
    np.testing.assert_allclose(got_u, ku, rtol=1e-11)
    np.testing.assert_allclose(got_l, kl, rtol=1e-11)


def test_the_argument_principle_counts_the_roots_of_a_band():
    """Around the core's band and its neighbours, the winding number of G Π_u Π_l over Re s ∈ [−150, 50] equals
    the number of roots found there (two covers of different memories, ω_l = 0.55 ω, sprung mating roll)."""
    up = synthetic_model()
    up.mating = (800.0, 300.0, 4e8)
    low = synthetic_model(g=(0.05, 0.03), taus=(3e-4, 0.7))
    low.k_n = 6e8
    model = TwoCovers(up, nip_only(low), 0.55)
    roots = model.roots(OMEGA, n_max=12)
    sku, skl = model.kernels(OMEGA, -200.0, 13.5 * OMEGA + 200.0)
    core = [r for r in roots if r.origin == "core"][0]
    for N in (core.polygon - 1, core.polygon, core.polygon + 1):
        lo, hi = (N - 0.5) * OMEGA, (N + 0.5) * OMEGA
        count = winding_number(lambda z: model._stage(sku, skl, z, 1.0, 1.0),
                               [-150 + 1j * lo, 50 + 1j * lo, 50 + 1j * hi, -150 + 1j * hi])
        found = [r for r in roots if r.polygon == N and r.growth > -150]
        assert abs(count - round(count)) < 1e-3
        assert round(count) == len(found), (N, count, [(r.origin, r.s) for r in found])


COVERED = ["mating_roll.inner_radius=0.393", "mating_roll.support=spring", "mating_roll.mass=800",
           "mating_roll.stiffness=4e8", "mating_roll.damping=300"]


@pytest.mark.slow
def test_the_mating_covers_static_nip_is_the_upper_covers_solve_on_its_own_mesh(nip_cache):
    """The paper's cover on both rolls (coarse meshes, R_l = 0.4 m): the mating cover's k_n from nip.py on its
    own mesh, within 2 % of the upper cover's (the same material and thickness, a flatter contact: R_l > R_u), the
    series stiffness their harmonic half-sum, and ω_l/ω = R_u/R_l."""
    case = config.load_case("default", COVERED)
    model = TwoCovers.from_case(case, cache_dir=nip_cache)
    assert model.lower.k_n == pytest.approx(model.upper.k_n, rel=0.02)
    assert model.k_series == pytest.approx(1 / (1 / model.upper.k_n + 1 / model.lower.k_n), rel=1e-12)
    assert model.speed_ratio == pytest.approx(0.21 / 0.4, rel=1e-12)
    assert model.lower.mass == 0.0 and model.upper.mating == (800.0, 300.0, 4e8)
    half = TwoCovers.from_case(case, cache_dir=nip_cache, diameter_ratio=0.5)
    assert half.speed_ratio == pytest.approx(2.0, rel=1e-12)


def test_refusals_are_one_line_errors(nip_cache):
    rigid = config.load_case("default")
    with pytest.raises(CaseError, match="^mating_roll.inner_radius is unset: the two-cover predictor needs a covered "
                                        "mating roll$"):
        TwoCovers.from_case(rigid, cache_dir=nip_cache)
    case = config.load_case("default", COVERED)
    with pytest.raises(ValueError, match=r"^kind = 'sketch': the two-cover predictor takes one of \('fe', 'rect'\)$"):
        TwoCovers.from_case(case, kind="sketch", cache_dir=nip_cache)
    with pytest.raises(CaseError, match=r"^diameter ratio 0.02: the mating roll's radius 0.0042 m must exceed its "
                                        r"cover's thickness 0.007 m \(ratio > 0.03333\)$"):
        TwoCovers.from_case(case, cache_dir=nip_cache, diameter_ratio=0.02)


@pytest.mark.slow
def test_cli_predict_ratio(run_cli, tmp_path, nip_cache):
    """``predict --ratio`` on a case with a covered mating roll: the JSON and figure of the (ω, D_l/D_u) map, the
    windows from σ (none for the paper's cover on both rolls); bad input is one line naming the option."""
    res = run_cli(["predict", "--case", "default", *sum((["--set", s] for s in COVERED), []), "--omega", "140:150:10",
                   "--ratio", "1.8:1.9:0.1", "--cache-dir", nip_cache, "--out", tmp_path / "p", "--format", "png"])
    assert res.returncode == 0, res.stderr
    out = json.loads((tmp_path / "p" / "two_covers.json").read_text())["map"]
    assert out["ratio"] == pytest.approx([1.8, 1.9]) and out["omega"] == [140.0, 150.0]
    assert out["windows"] == [[], []] and max(max(row) for row in out["sigma"]) < 0
    assert (tmp_path / "p" / "two_covers_map.png").stat().st_size > 0
    for args, word in ((["--ratio", "1:0.5:0.1"], "--ratio '1:0.5:0.1' must be A:B:STEP"),
                       (["--ratio", "1", "--kernel", "sketch"], "--kernel sketch: two covered rolls take"),
                       (["--modes", "3"], "--modes is for one cover only")):
        bad = run_cli(["predict", "--case", "default", *sum((["--set", s] for s in COVERED), []), "--omega", "140",
                       "--cache-dir", nip_cache, "--out", tmp_path / "q", *args])
        assert bad.returncode == 2 and bad.stderr.count("\n") == 1 and word in bad.stderr, bad.stderr
    rigid = run_cli(["predict", "--omega", "140", "--ratio", "1", "--cache-dir", nip_cache, "--out", tmp_path / "r"])
    assert rigid.returncode == 2 and rigid.stderr.count("\n") == 1 and "--ratio needs a covered mating roll" in \
        rigid.stderr


def test_windows_are_the_zero_crossings_of_sigma():
    """σ > 0 spans per ratio, edges at the linear interpolation of the zero crossing, a map edge where σ > 0."""
    from fenics_barring.predict.ratio_map import RatioMap
    sigma = np.array([[-1.0, 1.0, 3.0, -1.0, -2.0], [2.0, -2.0, -1.0, -1.0, 1.0], [-1.0] * 5])
    nan = np.full(sigma.shape, np.nan)
    m = RatioMap(np.arange(5.0) * 2.0, np.array([0.5, 1.0, 1.5]), 1.0, sigma, np.zeros(sigma.shape, int),
                 [[""] * 5] * 3, nan, nan, nan, nan, np.ones(3), np.ones(3))
    # ω = 0, 2, …, 8: −1 → 1 crosses at 1, 3 → −1 at 4 + 2·3/4 = 5.5; 2 → −2 at 1, −1 → 1 at 7, open at 8
    assert m.windows() == [[(1.0, 5.5)], [(0.0, 1.0), (7.0, 8.0)], []]
    sigma[0, 0] = np.nan  # a speed without roots: the window starts at the first positive speed
    assert m.windows()[0] == [(2.0, 5.5)]
    sigma[0, 3] = np.nan  # and ends at the last one
    assert m.windows()[0] == [(2.0, 4.0)]
