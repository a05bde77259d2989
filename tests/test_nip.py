"""V6/V7: the static nip at 50 kN and the nipped vertical eigenfrequency against independent values.

Independent reference (docs/model.md, "Reference values"; damped relaxation of an elastic cover with E0 on a 29k-cell
graded mesh, no rotation): 67.4 µm at 50 kN, tangent stiffness 9.85e8 N/m with the support
spring, so f_n = sqrt(9.85e8 / 572) / 2π ≈ 209 Hz. The coarse mesh is within a few per cent
of both (docs/validation.md has the values per mesh).
"""

import json
import math

import pytest

ELASTIC = ["--set", "material.g=[]", "--set", "material.k=[]", "--set", "material.tau=[]"]
NIPPED = ["--case", "default", "--set", "load.ramp_time=0.005", "--set", "load.kick_impulse=1.5",
          "--set", "load.kick_time=0.015", "--set", "end_time=0.1", "--set", "output.interval=2e-5",
          "--set", "output.xdmf_interval=0", "--no-plots"]


@pytest.mark.slow
def test_static_nip_and_eigenfrequency_of_the_rotating_roll(run_cli, tmp_path):
    """Elastic cover, ω = 60 rad/s, 50 kN reached in 5 ms, kicked at 15 ms: the mean core displacement
    and the dominant frequency of the free response match the independent values."""
    res = run_cli(["run", *NIPPED, *ELASTIC, "--set", "rotation.schedule=constant", "--set", "rotation.omega=60.0",
                   "--out", tmp_path / "nip"])
    assert res.returncode == 0, res.stderr
    s = json.loads((tmp_path / "nip" / "summary.json").read_text())
    f_ref = math.sqrt(9.85e8 / 572.0) / (2 * math.pi)
    assert s["static_displacement_um"] == pytest.approx(67.4, rel=0.05)
    assert s["vertical_frequency_hz"] == pytest.approx(f_ref, rel=0.06)
    assert 1.0 < s["nip_half_width_mm"] < 4.0
    assert s["max_rel_energy_error"] < 1e-3
