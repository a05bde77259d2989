"""The explicit stability map against the delay-model predictor.

Round coarse mesh (64 sectors), constant speed, 50 kN ramped in 5 ms, the cover **seeded** with a
stated 0.1 µm nine-lobed out-of-roundness (the shipped default's): the seed forces a steady
9 f_r line and the ramp leaves a free vertical vibration, which the nip writes onto the cover
as a 2πf/ω-hump pattern; :func:`fenics_barring.analysis.free_vibration_fit` separates the two
(free: σ, f; forced: at the stated order) over [0.109, 0.3] s. The test cover is the
over-viscous one of docs/validation.md (g = k = 0.6 at τ = 0.1 s) *with the paper's fastest
term* (g = k = 0.0291 at τ = 10 µs): without that term nothing damps the cover's highest
modes, which the kinematic contact keeps exciting, and on this mesh even an elastic cover then
grows or decays at up to ±2 1/s depending on speed, Δt and mesh (measured: +2.2 1/s
at 154 rad/s, +0.6 with Δt halved, −0.04 on the medium mesh; docs/validation.md), so a growth
rate of that cover says nothing about its memory. With the fast term the elastic control
decays and the memory's window shows: the predictor calls 148 rad/s unstable and 154 and 160
stable; the explicit growth rate must agree in sign at the three, and the elastic cover with
the same fast term and the same seed must decay at the unstable speed. Green-Lagrange strain
(the default) at safety factor 0.7. Measured (1 rank, 0.3 s): seeded +0.69 / −0.57 /
−0.98 1/s against the predictor's +1.30 / −0.22 / −0.80; elastic at 148 rad/s −0.44 (to 0.4 s:
+0.50 / −0.57 / −1.14 and −0.55; kicked instead of seeded, to 0.4 s: +0.45 / −0.56 / −1.19 and −0.56:
the seed and the kick start the same free vibration). A 1 µm seed forces 18 µm at 148 rad/s, where the
nip is no longer linear (f 207.1 against 208.4 Hz) and the fitted σ depends on the window (−0.005 … +0.25): the seed
stays at 0.1 µm. The explicit window (growth at 146 and 148, −0.14 at 150) lies ≈ 1–2 rad/s
below the predicted one (146.5–151.5) as its frequency lies 0.7 % below (208.4 against 210.0 Hz),
so the speeds at its edges are not used.
"""

import numpy as np
import pytest

from fenics_barring import analysis, config, nip
from fenics_barring.predict import DelayModel, stability_map

pytestmark = pytest.mark.slow

#: the seeded, constant-speed case: the shipped default's round mesh and 0.1 µm nine-lobed seed, stated here
SEEDED = ["mesh.sectors=64", "imperfection.cover_harmonics=[[9, 1e-7, 0.0]]", "load.ramp_time=0.005",
          "rotation.schedule=constant", "solver.safety_factor=0.7"]
#: the over-viscous term with the paper's fastest one, and that fast term alone
OVERVISCOUS = ["material.g=[0.0291, 0.6]", "material.k=[0.0291, 0.6]", "material.tau=[1e-5, 0.1]"]
ELASTIC = ["material.g=[0.0291]", "material.k=[0.0291]", "material.tau=[1e-5]"]
SPEEDS = (148.0, 154.0, 160.0)  # rad/s
END = 0.3  # s
#: the runs (tests/conftest.py default_runs): name -> (overrides of the default case, end time s)
DEFAULT_RUNS = {
    **{f"seeded-overviscous-fast-{w:g}": ([*SEEDED, *OVERVISCOUS, f"rotation.omega={w}"], END) for w in SPEEDS},
    "seeded-elastic-fast-148": ([*SEEDED, *ELASTIC, "rotation.omega=148.0"], END),
}


def _sigma(default_runs, name):
    sets, end_time = DEFAULT_RUNS[name]
    cols = default_runs(name, sets, end_time)
    return analysis.free_vibration_fit(cols, config.load_case("default", [*sets, f"end_time={end_time}"])).sigma


@pytest.mark.default_runs(*DEFAULT_RUNS)
def test_a_seeded_roll_grows_where_the_predictor_says_and_an_elastic_one_does_not(default_runs, tmp_path_factory):
    case = config.load_case("default", [*SEEDED, *OVERVISCOUS, "imperfection.cover_harmonics=[]", "rotation.omega=150"])
    model = DelayModel.from_nip(nip.nip_result(case, directory=tmp_path_factory.mktemp("nip")), case, "fe")
    predicted = stability_map(model, np.array(SPEEDS)).core_sigma
    assert list(np.sign(predicted)) == [1.0, -1.0, -1.0]          # the memory's window, and beside it
    explicit = np.array([_sigma(default_runs, f"seeded-overviscous-fast-{w:g}") for w in SPEEDS])
    assert np.all(np.sign(explicit) == np.sign(predicted)), (explicit, predicted)
    assert explicit[0] > 0.2                                        # grows: ≥ 4 % over the 0.19-s window
    # no memory, the same fast damping and seed: decays at the speed where the over-viscous cover grows
    assert _sigma(default_runs, "seeded-elastic-fast-148") < -0.1
