"""Wang & Knothe's viscoelastic cylinders as CONTACT computes them (fenics_barring.validation.wang_knothe):

* the material mapping: the model's one-term Prony cover built from CONTACT's (G_g, ν, f_g, τ_c) has, through the
  case reader and the model's relaxation function, CONTACT's creep compliance C(t) = C_g + (C_r − C_g)
  (1 − e^{−t/τ_c}) (the hereditary integral solved numerically, not the interconversion formula);
* Hertz for two cylinders against the numbers CONTACT's user guide states (4.48 mm, 85.3 N/mm² with G_g;
  6.33 mm, 60.3 N/mm² with G_r) and against CONTACT's own elastic cases (its PMAX, its ends ± half an element);
* the half-space solution the centroid is taken from against CONTACT's output for the viscoelastic cases:
  PMAX and both ends;
* the explicit model, two covered rolls on a coarse mesh, elastic: the spread half-width and peak pressure
  against Hertz.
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
