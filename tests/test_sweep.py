"""Speed sweeps (Fig. 9): 3 speeds with 2 workers, interrupted and resumed."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from fenics_barring import analysis, config
from fenics_barring.io import read_time_series
from tests.blocks import stepping
from fenics_barring.sweep import rotation_overrides
from tests.conftest import MPI_ENV


def test_rotation_overrides_scale_the_schedule_to_the_speed():
    case = config.load_case("paper-fig6")
    over = rotation_overrides(case, 150.0)
    scaled = config.load_case("paper-fig6", over).rotation.to_schedule()
    assert scaled.omega(10.0) == pytest.approx(150.0) and scaled.omega(2.5) == pytest.approx(75.0)
    assert scaled.omega(61.5) == 0.0
    constant = config.load_case("default", ["rotation.schedule=constant"])
    assert config.load_case("default", ["rotation.schedule=constant", *rotation_overrides(constant, 120.0)]) \
        .rotation.to_schedule().omega(0.3) == 120.0


@pytest.mark.slow
def test_sweep_interrupted_and_resumed_gives_the_full_table(tmp_path):
    out = tmp_path / "sweep"
    cmd = [sys.executable, "-m", "fenics_barring", "sweep", "--omega", "140:150:5", "--workers", "2",
           "--set", "end_time=0.25", "--set", "output.xdmf_interval=0", "--set", "output.progress=false",
           "--out", str(out)]
    env = {**os.environ, **MPI_ENV}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    # the first two speeds run side by side; interrupt the third, alone, in its time loop
    t0 = time.time()
    while not (len(list(out.glob("omega-*/summary.json"))) >= 2 and stepping(out / "omega-150.00")):
        assert proc.poll() is None and time.time() - t0 < 600
        time.sleep(0.2)
    time.sleep(1.0)
    os.killpg(proc.pid, signal.SIGTERM)
    proc.wait(timeout=120)
    assert not (out / "sweep.json").exists()
    res = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr
    assert "already finished" in res.stdout
    log = (out / "omega-150.00" / "run.log").read_text()
    assert "interrupted by SIGTERM" in log and "restarted from" in log
    table = json.loads((out / "sweep.json").read_text())
    assert table["omega"] == [140.0, 145.0, 150.0] and table["failed"] == []
    for i, omega in enumerate(table["omega"]):
        cols = read_time_series(out / f"omega-{omega:.2f}" / "timeseries.h5")
        dt = np.diff(cols["t"])                                               # resumed without a gap:
        np.testing.assert_allclose(dt, dt[0], rtol=1e-9)                     # uniform records, about
        assert dt[0] == pytest.approx(1e-4, rel=0.01)                         # output.interval apart
        assert cols["omega"][-1] == pytest.approx(omega)
        expected = analysis.amplitude_at(cols["t"], cols["y"], [0.15, 0.225])
        np.testing.assert_allclose([table["amplitude"][k][i] for k in ("0.15", "0.225")], expected)
        assert np.all((expected > 1e-8) & (expected < 1e-4))                    # µm-size vibration
    # the free vibration after the ramps: decaying (the predictor finds every root of the paper's
    # cover decaying), near the nipped spring-mass frequency (predicted core root ≈ 208 Hz)
    assert np.all(np.array(table["sigma"]) < 0) and np.all(np.array(table["fit_r2"]) > 0.9)
    np.testing.assert_allclose(table["freq_hz"], 208.0, rtol=0.05)
    assert (out / "plots" / "sweep_amplitude.png").stat().st_size > 1000


@pytest.mark.slow
def test_sweep_through_mpi4py_futures(tmp_path):
    """--executor mpi: the runs go through MPIPoolExecutor workers spawned by MPI (not marked ``mpi``: each run is a
    process of its own, the ranks do not step a model together)."""
    import shutil
    out = tmp_path / "sweep"
    cmd = [shutil.which("mpirun"), "-n", "1", sys.executable, "-m", "fenics_barring", "sweep", "--executor", "mpi",
           "--omega", "140:145:5", "--set", "end_time=0.05", "--set", "output.xdmf_interval=0",
           "--set", "output.progress=false", "--times", "0.03", "--out", str(out)]
    res = subprocess.run(cmd, env={**os.environ, **MPI_ENV}, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stdout[-2000:] + res.stderr[-2000:]
    table = json.loads((out / "sweep.json").read_text())
    assert table["omega"] == [140.0, 145.0] and np.all(np.isfinite(table["amplitude"]["0.03"]))
