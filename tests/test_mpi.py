"""V9: partition invariance on 1, 2 and 8 ranks, and the paper-fig6 case under mpirun (docs/model.md, "Checks")."""

import json

import numpy as np
import pytest

from fenics_barring.io import read_time_series

SHORT_ROLLING = ["--case", "default", "--set", "end_time=0.004", "--set", "output.interval=2e-5",
                 "--set", "load.ramp_time=0.004", "--set", "rotation.times=[0.0, 0.004]", "--no-plots"]


@pytest.fixture(scope="module")
def serial_history(tmp_path_factory):
    import subprocess
    import sys
    out = tmp_path_factory.mktemp("serial") / "run"
    subprocess.run([sys.executable, "-m", "fenics_barring", "run", *SHORT_ROLLING, "--out", str(out)], check=True,
                   capture_output=True)
    return read_time_series(out / "timeseries.h5"), json.loads((out / "summary.json").read_text())


@pytest.mark.mpi
@pytest.mark.parametrize("nranks", [2, 8])
@pytest.mark.slow
def test_core_history_is_partition_invariant(run_cli, tmp_path, serial_history, nranks):
    """Load ramp, rotation, contact and all Prony terms: the core displacement history on 2 and 8
    ranks equals the serial one to 1e-9 relative; the energy error stays below 1e-3."""
    ts1, summary1 = serial_history
    assert summary1["ranks"] == 1
    res = run_cli(["run", *SHORT_ROLLING, "--out", tmp_path / "run"], nranks=nranks)
    assert res.returncode == 0, res.stderr
    ts = read_time_series(tmp_path / "run" / "timeseries.h5")
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["ranks"] == nranks
    assert summary["elements"] == summary1["elements"] and summary["nodes"] == summary1["nodes"]
    y1, y = ts1["y"], ts["y"]
    assert y.shape == y1.shape and np.abs(y1).max() > 1e-6
    assert np.abs(y - y1).max() <= 1e-9 * np.abs(y1).max()
    assert ts["n_contact"].max() >= 1
    np.testing.assert_allclose(ts["contact_force"], ts1["contact_force"], rtol=0,
                               atol=1e-9 * np.abs(ts1["contact_force"]).max())
    assert summary["max_rel_energy_error"] < 1e-3 and summary1["max_rel_energy_error"] < 1e-3


@pytest.mark.mpi
@pytest.mark.slow
def test_paper_fig6_case_runs_half_a_second_on_two_ranks(run_cli, tmp_path):
    out = tmp_path / "fig6"
    res = run_cli(["run", "--case", "paper-fig6", "--set", "mesh.preset=coarse", "--set", "end_time=0.5",
                   "--set", "output.xdmf_interval=0", "--no-plots", "--out", out], nranks=2, timeout=1800)
    assert res.returncode == 0, res.stderr
    summary = json.loads((out / "summary.json").read_text())
    ts = read_time_series(out / "timeseries.h5")
    assert summary["final_time"] >= 0.5 and summary["ranks"] == 2
    # the paper-fig6 ramps: ω = 146.1 t / 5 rad/s and F = 50 kN t / 2 s at t = 0.5 s
    assert ts["omega"][-1] == pytest.approx(146.1 * ts["t"][-1] / 5.0, rel=1e-12)
    # quasi-static nip: contact force and spring force (-k y, upwards for y < 0) carry the load F
    last = ts["t"] > 0.45
    residual = ts["contact_force"][last] - 51.8e6 * ts["y"][last] - 50e3 * ts["t"][last] / 2.0
    assert abs(residual.mean()) < 0.05 * 50e3 * 0.5 / 2.0
    assert summary["max_rel_energy_error"] < 1e-3


@pytest.mark.mpi
@pytest.mark.slow
def test_ghost_copies_stay_equal_to_their_owners(tmp_path):
    """A node shared by two ranks is advanced on both: the copies must stay bitwise equal, or the
    ranks integrate two different meshes (seen: 1 ulp in X grew to 0.1 µm in 0.2 s and then to a
    blow-up). 2 ranks, 20 ms of rolling with contact."""
    import os
    import subprocess
    import sys
    from pathlib import Path
    from tests.conftest import MPI_ENV
    script = Path(__file__).parent / "mpi" / "ghost_consistency.py"
    res = subprocess.run(["mpirun", "-n", "2", sys.executable, str(script)], capture_output=True, text=True,
                         env={**os.environ, **MPI_ENV}, cwd=Path(__file__).parents[1], timeout=600)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out["ghosts"] > 0 and out["contact"] > 0
    assert out["X"] == 0.0 and out["x"] == 0.0 and out["v"] == 0.0
