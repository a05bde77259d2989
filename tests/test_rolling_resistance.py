"""Rolling resistance of a standard linear solid (Hunter's problem): the independent solution and the model.

* the boundary-element solution (fenics_barring.validation.rolling_resistance) in its elastic limits is
  Hertz: half-width a = √(4 P R*/(π E*)) with E0 (fast rolling) and with E∞ = E0 (1 − g) (slow), the
  semi-elliptic pressure p0 √(1 − x²/a²), p0 = 2P/(πa), and no resistance;
* slow rolling: F R*/(P a∞) = g ζ/(1 − g) to first order in ζ = V τ/a∞ (the relaxed Hertz pressure moved
  upstream by V τ_r (1 − J0/J∞), derived in the module's docstring);
* the explicit model on a coarse mesh of the validation case (docs/cases/hunter-sls.toml) at ζ = 1: the
  contact torque over R_u against the boundary-element solution, and the cover's dissipation over V
  against the same torque (the steady power balance).
"""

import math

import numpy as np
import pytest

from fenics_barring.validation import hunter
from fenics_barring.validation import rolling_resistance as rr

G = 0.5


@pytest.mark.parametrize("ell, modulus", [(math.inf, 1.0 / (1.0 - G)), (0.0, 1.0)])
def test_elastic_limits_are_hertz(ell, modulus):
    load, radius = math.pi / 4, 1.0          # a∞ = 1 under E∞* = 1
    s = rr.solve_contact(load, radius, 1.0 - G, 1.0, ell, 1.3, cells=260)
    a = rr.hertz_half_width(load, radius, modulus)
    assert s.spread_half_width == pytest.approx(a, rel=5e-3)
    lo, hi = s.ends
    assert lo == pytest.approx(-a, abs=2 * (s.x[1] - s.x[0])) and hi == pytest.approx(a, abs=2 * (s.x[1] - s.x[0]))
    inside = np.abs(s.x) < 0.9 * a
    p0 = 2 * load / (math.pi * a)
    assert s.pressure[inside] == pytest.approx(p0 * np.sqrt(1 - (s.x[inside] / a) ** 2), rel=2e-2)
    assert abs(s.resistance) < 1e-9 * load


def test_slow_and_fast_rolling_approach_the_elastic_limits():
    c = rr.resistance_curve(np.array([1e-3, 1e3]), G, cells=200)
    assert c["resistance"][0] == pytest.approx(rr.slow_rolling_slope(G) * 1e-3, rel=3e-2)
    assert c["spread_half_width"] == pytest.approx([1.0, math.sqrt(1 - G)], rel=5e-3)
    assert 0 < c["resistance"][1] < 3e-3


def test_resistance_scales_with_the_hertz_width():
    """The dimensional solution of the validation case's numbers is the dimensionless curve times P a∞/R*."""
    P, R, E0, nu, V = 223.8, 0.02, 10e6, 0.35, 3.0
    a_inf = rr.hertz_half_width(P, R, E0 * (1 - G) / (1 - nu**2))
    s = rr.rolling(P, R, E0, nu, G, tau=a_inf / V, speed=V, cells=200)
    c = rr.resistance_curve(np.array([1.0]), G, cells=200)
    assert s.resistance * R / (P * a_inf) == pytest.approx(c["resistance"][0], rel=1e-6)
    assert 0.1 < c["resistance"][0] < 0.5 * rr.slow_rolling_slope(G)


@pytest.mark.slow
def test_model_rolling_resistance_at_unit_speed_parameter():
    """Coarse mesh (0.4 mm at the surface: 5 elements across 2 a∞, 4393 cells), ζ = 1: the contact torque over
    R_u within 5 % of the half-space solution (measured −0.5 %; the fine mesh of docs/validation.md +0.8 %),
    the cover's dissipation over V equal to it within 1 % (steady power balance), the load carried within 1 %."""
    coarse = ["mesh.size_outer=4e-4", "mesh.size_inner=4e-3", "output.progress=false"]
    p = hunter.run_point("docs/cases/hunter-sls.toml", coarse, zeta=1.0, elastic=None, window=3e-3)
    geo = hunter.nip_geometry(hunter.load_case("docs/cases/hunter-sls.toml", coarse))
    assert p["P"] == pytest.approx(geo.load, rel=1e-2)
    row = hunter.compare(geo, [p], cells=200)[0]
    assert row["model"] == pytest.approx(row["hunter"], rel=0.05)
    assert p["resistance_dissipation"] == pytest.approx(p["resistance"], rel=0.01)
