"""Round meshes and stated imperfections: forcing is an input, not an accident of the mesh
(docs/model.md, "Roundness and imperfections", "Checks" V10).

The paper's cover at 146.1 rad/s (the N = 9 speed), coarse mesh, a 50 ms ramp, runs to 0.6 s (the perfect
rolls) or 0.4 s (the forced ones):

* on round meshes (64 sectors, structured) without imperfection the vertical vibration left
  by the ramp decays (the envelope at 0.55 s below 0.75× its value at 0.25 s: measured 0.59 and
  0.61, σ = −1.8 and −1.6 1/s, 60 periods of the 206 Hz vibration) and a fit of a damped free
  vibration plus a steady 9 f_r harmonic over [0.15, 0.6] s puts the harmonic below 5 nm, 2.5e-3
  of the 2 µm free vibration it separates (measured 2.8 nm on both meshes, the fit's floor over
  that window; over [0.15, 1.0] s 1.4 and 3.2 nm; the free coarse mesh forces ≈ 3 µm);
* a ninth-harmonic out-of-roundness of the cover of 25 and 100 nm forces a response at
  9 f_r that is linear in the amplitude within 2 % (the perfect roll's run subtracted; 50 nm
  lies on the same line). At
  0.5, 1 and 2 µm it is not: the steady 9 f_r line is 28, 22.5 and 15.7 µm per µm, the nip's
  nonlinearity lowering the mode from 205.8 to 202.4 Hz as the vibration (14 … 31 µm) becomes
  a sizeable part of the 71 µm static approach (docs/validation.md);
* a core run-out e forces the core at f_r as the nipped spring-mass of
  :func:`fenics_barring.imperfections.runout_response` predicts with the nip stiffness of
  the static nip solve, within 5 %.
"""

import numpy as np
import pytest

from fenics_barring import analysis, config, imperfections, nip

pytestmark = pytest.mark.slow

OMEGA = 146.1
F_R = OMEGA / (2 * np.pi)


#: the round meshes without any imperfection (the shipped default states one)
PERFECT = ["imperfection.cover_harmonics=[]"]
SECTOR = ["mesh.sectors=64", *PERFECT]
RUNOUT = 5e-6  # m
#: the runs (tests/conftest.py default_runs): name -> (overrides of the default case, end time s); the perfect
#: sector mesh's run is the subtracted one below and the paper cover's energy books (tests/test_energy_books.py).
#: The forced runs end at 0.4 s: fitted over [0.15, 0.4] s their lines equal those over [0.15, 0.6] s within 0.3 %
#: (25 and 100 nm: 31.49 and 31.50 µm/µm against 31.58 and 31.47; run-out 4.79 µm either way); the perfect rolls
#: run to 0.6 s, the window their 5-nm bound needs (over [0.15, 0.5] s the sector mesh's fit floor is 5.7 nm)
DEFAULT_RUNS = {
    "perfect-sectors": (SECTOR, 0.6),
    "perfect-structured": (["mesh.structured=true", *PERFECT], 0.6),
    **{f"a9-{a}": ([*SECTOR, f"imperfection.cover_harmonics=[[9, {a}, 0.0]]"], 0.4) for a in (25e-9, 100e-9)},
    "runout": ([*SECTOR, f"imperfection.runout={RUNOUT}"], 0.4),
}


def run(default_runs, name):
    return default_runs(name, *DEFAULT_RUNS[name])


@pytest.mark.parametrize("mesh", [pytest.param("sectors", marks=pytest.mark.default_runs("perfect-sectors")),
                                  pytest.param("structured", marks=pytest.mark.default_runs("perfect-structured"))])
def test_a_round_roll_without_imperfection_does_not_bar(default_runs, mesh):
    cols = run(default_runs, "perfect-" + mesh)
    t, y = cols["t"], cols["y"]
    early, late = analysis.amplitude_at(t, y, [0.25, 0.55])
    assert late < 0.75 * early, (early, late)
    fit = analysis.fit_free_and_forced(t, y, 9 * F_R, t0=0.15)
    assert fit.r2 > 0.99 and fit.sigma < 0
    assert fit.forced_amplitude < 5e-9, fit


@pytest.mark.default_runs("perfect-sectors", "a9-2.5e-08", "a9-1e-07")
def test_a_ninth_harmonic_out_of_roundness_forces_a_linear_response(default_runs):
    y0 = run(default_runs, "perfect-sectors")
    amps = []
    for a in (25e-9, 100e-9):
        cols = run(default_runs, f"a9-{a}")
        # the imperfection's response alone (its mesh's step differs by a few 1e-4: interpolate)
        dy = cols["y"] - np.interp(cols["t"], y0["t"], y0["y"])
        fit = analysis.fit_free_and_forced(cols["t"], dy, 9 * F_R, t0=0.15)
        assert fit.r2 > 0.99
        amps.append(fit.forced_amplitude / a)
    assert amps[0] > 5.0  # a forced resonance: the imperfection amplified by the resonance
    assert amps[1] == pytest.approx(amps[0], rel=0.02)       # a factor 4 apart: a quadratic part would show


@pytest.mark.default_runs("perfect-sectors", "runout")
def test_core_runout_forces_the_nipped_spring_mass(default_runs):
    e = RUNOUT
    y0 = run(default_runs, "perfect-sectors")
    cols = run(default_runs, "runout")
    dy = cols["y"] - np.interp(cols["t"], y0["t"], y0["y"])
    fit = analysis.fit_free_and_forced(cols["t"], dy, F_R, t0=0.15, f_guess=209.0)
    case = config.load_case("default", SECTOR)
    res = nip.nip_result(case)
    Y = imperfections.runout_response(e, OMEGA, case.core.total_mass, case.core.stiffness, case.core.damping,
                                      res.stiffness)
    assert fit.forced_amplitude == pytest.approx(abs(Y), rel=0.05), (fit, abs(Y))
