"""The explicit stability map against the delay-model predictor (issue #15).

Round coarse mesh (64 sectors), perfect roll, constant speed, 50 kN ramped in 5 ms, the core
kicked with 1.5 N s at 15 ms; the free vertical vibration after the kick (which the nip
writes onto the cover as a 2πf/ω-hump pattern) is fitted by
:func:`fenics_barring.analysis.free_vibration_fit`. The over-viscous test cover of
docs/validation.md (one Prony term g = k = 0.6 at τ = 0.1 s, no fast terms) is predicted
unstable in a window just above the N = 9 resonance (149.5-156 rad/s on this mesh) and stable
beside it. The explicit growth rate must agree in sign with the predictor's core root at
146, 154 and 160 rad/s (inside and on both sides of the window), and an elastic cover must
not grow. Green-Lagrange strain (the default) at safety factor 0.7: without fast Prony terms
nothing damps the cover's highest modes and 0.9 goes unstable after 0.5 s (docs/validation.md).
Measured (1 rank, 0.4 s): explicit −1.60 / +2.18 / −2.11 1/s against the predictor's
−0.90 / +0.20 / −0.32; the explicit window (≈ 147-157 rad/s) is wider and lower than the
predicted one (149.5-156), so speeds at its edges (148, 152) are not used.
"""

import numpy as np
import pytest

from fenics_barring import analysis, config, nip
from fenics_barring.predict import DelayModel, stability_map

pytestmark = [pytest.mark.slow, pytest.mark.mpi]

#: the kicked, constant-speed case of docs/cases/map-coarse.toml, from the shipped default
KICKED = ["mesh.sectors=64", "imperfection.cover_harmonics=[]", "load.ramp_time=0.005", "load.kick_impulse=1.5",
          "load.kick_time=0.015", "rotation.schedule=constant", "solver.safety_factor=0.7"]
OVERVISCOUS = ["material.g=[0.6]", "material.k=[0.6]", "material.tau=[0.1]"]
ELASTIC = ["material.g=[]", "material.k=[]", "material.tau=[]"]


def _sigma(default_runs, name, sets, omega, end_time=0.4):
    sets = [*KICKED, *sets, f"rotation.omega={omega}"]
    cols = default_runs(name, sets, end_time)
    return analysis.free_vibration_fit(cols, config.load_case("default", [*sets, f"end_time={end_time}"])).sigma


def test_the_explicit_growth_rate_agrees_in_sign_with_the_predictor(default_runs, tmp_path_factory):
    case = config.load_case("default", [*KICKED, *OVERVISCOUS, "rotation.omega=150"])
    model = DelayModel.from_nip(nip.nip_result(case, directory=tmp_path_factory.mktemp("nip")), case, "fe")
    speeds = np.array([146.0, 154.0, 160.0])
    predicted = stability_map(model, speeds).core_sigma
    assert list(np.sign(predicted)) == [-1.0, 1.0, -1.0]          # the window of the over-viscous cover
    explicit = np.array([_sigma(default_runs, f"overviscous-{w:g}", OVERVISCOUS, w) for w in speeds])
    assert np.all(np.sign(explicit) == np.sign(predicted)), (explicit, predicted)
    assert explicit[1] > 1.0                                        # grows clearly: ≥ 45 % over the window
    # elastic: measured −0.006 1/s (with linear kinematics the same run grows at +1.65 1/s, docs/validation.md)
    assert _sigma(default_runs, "elastic-150", ELASTIC, 150.0, end_time=0.3) < 0.25
