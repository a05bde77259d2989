"""Wang & Knothe's viscoelastic cylinders as CONTACT computes them (fenics_barring.validation.wang_knothe):

* the material mapping: the model's one-term Prony cover built from CONTACT's (G_g, ν, f_g, τ_c) has, through the
  case reader and the model's relaxation function, CONTACT's creep compliance C(t) = C_g + (C_r − C_g)
  (1 − e^{−t/τ_c}) (the hereditary integral solved numerically, not the interconversion formula);
* Hertz for two cylinders against the numbers CONTACT's user guide states (4.48 mm, 85.3 N/mm² with G_g;
  6.33 mm, 60.3 N/mm² with G_r) and against CONTACT's own elastic cases (its PMAX, its ends ± half an element);
* the half-space solution the centroid is taken from against CONTACT's output for the viscoelastic cases:
  PMAX and both ends; its elastic limits against Hertz;
* the ends fitted to a sampled pressure profile: exact on a semi-ellipse, within the sampling on the half-space
  solution's skewed viscoelastic profile;
* the correction of a measured point to the reference load: Hertz at another load, corrected, is Hertz at 600 N/mm.
The explicit model's runs themselves are docs/validation.md's (minutes each), not a test.
"""

import math

import numpy as np
import pytest

from fenics_barring.config import load_case
from fenics_barring.material import Prony
from fenics_barring.validation import wang_knothe as wk

CASE = "docs/cases/wang-knothe.toml"


@pytest.mark.parametrize("tau_c", [0.009, 0.045])
def test_the_mapped_cover_creeps_as_contacts_standard_linear_solid(tau_c):
    ref = wk.reference(2)
    case = load_case(CASE, wk.material_overrides(wk.ContactCase(0, tau_c, wk.G_GLASSY, wk.F_G, 0.0, 1, 1)))
    for mat in (case.material, case.mating_material):
        prony = Prony.from_material(mat)
        # constant shear stress 1 from t = 0: Σ_k G(t_n − t_{k−½}) Δγ_k = 1 for the strain increments Δγ_k
        n, t_end = 1500, 3 * tau_c
        t = np.linspace(0.0, t_end, n + 1)
        G = lambda s: prony.shear_modulus(s)   # noqa: E731
        gamma = np.zeros(n + 1)
        gamma[0] = 1.0 / float(G(0.0))
        mid = np.concatenate([[0.0], 0.5 * (t[1:] + t[:-1])])
        for i in range(1, n + 1):
            kernel = G(t[i] - mid[:i])            # the increments before step i, at their midpoints
            incr = np.diff(np.concatenate([[0.0], gamma[:i]]))
            gamma[i] = gamma[i - 1] + (1.0 - kernel @ incr) / float(G(t[i] - mid[i]))
        C_g = 1.0 / ref.shear_modulus
        C_r = C_g * (1.0 + ref.f_g)
        contact = C_g + (C_r - C_g) * (1.0 - np.exp(-t / tau_c))
        assert np.abs(gamma - contact).max() < 2e-3 * C_r
        assert prony.G0 * (1.0 - prony.g[0]) == pytest.approx(571.5e6, rel=1e-12)   # CONTACT's G_r, case 5
        assert prony.K0 * (1.0 - prony.k[0]) / (prony.G0 * (1.0 - prony.g[0])) == pytest.approx(
            2 * (1 + wk.NU) / (3 * (1 - 2 * wk.NU)), rel=1e-12)                   # ν constant


@pytest.mark.parametrize("G, a_guide, p_guide", [(1143e6, 4.48e-3, 85.3e6), (571.5e6, 6.33e-3, 60.3e6)])
def test_hertz_is_the_user_guides_and_contacts_elastic_cases(G, a_guide, p_guide):
    E = 2 * G * (1 + wk.NU)
    a, p0 = wk.hertz(wk.LOAD, wk.RADIUS, wk.RADIUS, E, wk.NU, E, wk.NU)
    assert a == pytest.approx(a_guide, abs=0.005e-3) and p0 == pytest.approx(p_guide, abs=0.05e6)
    ref = wk.reference(6 if G == wk.G_GLASSY else 5)
    assert ref.pmax == pytest.approx(p0, rel=1e-3)
    assert abs(ref.half_width - a) <= wk.GRID_DX / 2 and ref.centre_shift == pytest.approx(0.0, abs=1e-12)
    # two different cylinders: the textbook sum of curvatures and compliances
    a2, _ = wk.hertz(wk.LOAD, 0.1, 0.3, E, wk.NU, 2 * E, 0.3)
    E_star = 1 / ((1 - wk.NU**2) / E + (1 - 0.09) / (2 * E))
    assert a2 == pytest.approx(math.sqrt(4 * wk.LOAD * 0.075 / (math.pi * E_star)), rel=1e-12)


@pytest.mark.parametrize("number", [1, 2, 3, 4])
def test_the_half_space_solution_is_contacts(number):
    ref = wk.reference(number)
    hs = wk.half_space_summary(ref, cells=400)
    assert hs["pmax"] == pytest.approx(ref.pmax, rel=1e-3)
    for mine, theirs in zip(hs["ends"], ref.ends):
        assert abs(mine - theirs) <= wk.GRID_DX      # CONTACT's ends ± half an element, the BEM's cell 0.04 mm
    if number in (2, 3):
        assert hs["centroid_shift"] > 0.1e-3       # toward the inlet


@pytest.mark.parametrize("offset", [0.0, 0.37])
def test_the_fitted_ends_of_a_sampled_semi_ellipse_are_its_ends(offset):
    """A semi-ellipse on [−a + c, a + c] sampled at the 0.3-mm spacing of the case's surface mesh (at an offset of
    the grid): the ends within 1e-6 a (p² is a quadratic), though the samples are 0.3 mm apart."""
    a, c, h = 4.478e-3, 0.8e-3, 0.3e-3
    x = np.arange(-8e-3, 8e-3, h) + offset * h
    p = 85e6 * np.sqrt(np.clip(1 - ((x - c) / a) ** 2, 0, None))
    lo, hi = wk.fitted_ends(x, p)
    assert lo == pytest.approx(c - a, abs=1e-6 * a) and hi == pytest.approx(c + a, abs=1e-6 * a)


@pytest.mark.parametrize("number", [5, 6])
def test_the_half_space_solutions_elastic_limits_are_hertz(number):
    ref = wk.reference(number)
    E = wk.elastic_moduli(ref)[0]
    a, p0 = wk.hertz(wk.LOAD, wk.RADIUS, wk.RADIUS, E, wk.NU, E, wk.NU)
    hs = wk.half_space_summary(ref, cells=400)
    assert hs["pmax"] == pytest.approx(p0, rel=2e-3)
    assert hs["spread_half_width"] == pytest.approx(a, rel=1e-3)
    assert hs["fitted_half_width"] == pytest.approx(a, rel=2e-3)
    assert abs(hs["centroid_shift"]) < 1e-6 * a and abs(hs["fitted_centre_shift"]) < 1e-3 * a


@pytest.mark.parametrize("number", [2, 3])
def test_the_fitted_ends_of_a_skewed_viscoelastic_profile_are_its_ends(number):
    """The half-space solution's profile (τ_c = 9, 45 ms: steep at the inlet, long at the outlet) sampled every
    0.15 mm: the fitted ends within one BEM cell (0.02 mm) of the solution's own."""
    s = wk.half_space(wk.reference(number), cells=800)
    x, p = -s.x[::-1], s.pressure[::-1]          # + toward the inlet, increasing
    lo_true, hi_true = -s.ends[1], -s.ends[0]
    sel = np.arange(0, x.size, 7)                # 7 cells of 0.02 mm
    lo, hi = wk.fitted_ends(x[sel], p[sel])
    h = x[1] - x[0]
    assert abs(lo - lo_true) <= h and abs(hi - hi_true) <= h


def test_a_point_at_another_load_is_corrected_to_the_reference_load():
    """Hertz (G_g) at 540 kN/m as a measured point: compare() gives Hertz at 600 kN/m (a, p ∝ √P)."""
    E = wk.elastic_moduli(wk.reference(6))[0]
    P = 0.9 * wk.LOAD
    a, p0 = wk.hertz(P, wk.RADIUS, wk.RADIUS, E, wk.NU, E, wk.NU)
    point = {"case": 6, "size_outer": 3e-4, "P": P, "half_width": a, "centre_shift": 0.0, "fitted_half_width": a,
             "fitted_centre_shift": 0.0, "pmax": p0, "centroid_shift": 0.0, "spread_half_width": a}
    row = wk.compare([point])[0]
    a6, p6 = wk.hertz(wk.LOAD, wk.RADIUS, wk.RADIUS, E, wk.NU, E, wk.NU)
    for key in ("half_width", "fitted_half_width", "spread_half_width"):
        assert row["model"][key] == pytest.approx(a6, rel=1e-12)
    assert row["model"]["pmax"] == pytest.approx(p6, rel=1e-12)
    assert row["hertz"]["half_width"] == pytest.approx(a6, rel=1e-12)
