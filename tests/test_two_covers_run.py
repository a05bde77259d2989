"""Two covered rolls through the ``run`` command: the time series of both rolls, the summary and log naming both,
a run stopped by SIGTERM and restarted equal to the uninterrupted one bit for bit (both covers' nodes, Prony
states and cores in the checkpoint), a branch continued on 2 ranks (both covers redistributed by their own
partition keys), and the XDMF of each body (tests/test_outputs.py for one cover).

The pair: tests/test_two_covered_rolls.py's two identical rolls (R = 0.1 m, 5-mm paper cover, the coarse 64-sector
mesh, 1216 nodes each, 10 kg on 2e8 N/m), rolling at 100 rad/s under 144 kN ramped over 2 ms, END s on the fast
path, stopped at STOP s."""

import json
import math
import os
import shutil
import signal
import subprocess
import sys

import h5py
import numpy as np
import pytest
from mpi4py import MPI

from fenics_barring import config, io, restart, runner
from fenics_barring.errors import RunStopped
from tests.conftest import MPI_ENV
from tests.test_checkpoint import _assert_same, _state, _time_series
from tests.two_covers_mpi import MATE, ROLL

END, STOP = 0.003, 0.0015
OMEGA, R, R_IN = 100.0, 0.1, 0.095
SETS = [*ROLL, *MATE, "imperfection.cover_harmonics=[]", "rotation.schedule=constant", f"rotation.omega={OMEGA}",
        "load.ramp_time=0.002", "load.force=144e3", "solver.prony_multirate=false", f"end_time={END}",
        "output.interval=1e-4", "output.xdmf_interval=0.0005", "output.profile_interval=0.0",
        "output.progress=false", "name=two-covers"]
NODE_FIELDS = {name for name, _ in io.NODE_FIELDS}


def _case():
    return config.load_case("default", SETS)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run (1 rank, in-process) and its figures."""
    from fenics_barring import plots
    out = tmp_path_factory.mktemp("two-covers") / "reference"
    summary = runner.run_case(_case(), out, MPI.COMM_SELF)
    plots.plot_dir(out, formats=("png",))
    return out, summary


@pytest.fixture(scope="module")
def stopped(tmp_path_factory, reference):
    """The run stopped by SIGTERM at STOP (the signal's flag raised at the record there, as the handler raises it),
    a copy of its directory kept before it is continued."""
    out = tmp_path_factory.mktemp("two-covers") / "stopped"
    record = runner._Run.on_record

    def on_record(loop, s):
        if s.t >= STOP - 1e-12:
            loop.signal = signal.SIGTERM
        record(loop, s)
    runner._Run.on_record = on_record
    try:
        with pytest.raises(RunStopped) as stop:
            runner.run_case(_case(), out, MPI.COMM_SELF)
    finally:
        runner._Run.on_record = record
    assert stop.value.status == 128 + signal.SIGTERM
    kept = out.parent / "stopped-at-checkpoint"
    shutil.copytree(out, kept)
    return out, kept


def test_the_time_series_holds_both_rolls(reference):
    """Both cores move (the nip pushes the mating core down onto its spring), the nip seen from each surface carries
    equal and opposite vertical forces (the balanced correction's pairs) on the same number of nodes within one, and
    the mating roll's kinetic energy is its cover's rigid rotation, ½ (½ m (R² + r²)) ω_l² at |ω_l| = ω R_u/R_l
    (1 % for the polygonal ring and the core's motion); the books close."""
    out, summary = reference
    ts = _time_series(out)
    assert {"y_mating", "ydot_mating", "contact_force_mating", "n_contact_mating", "nip_half_width_mating",
            "EKE_mating", "EE_mating"} <= ts.keys()
    on = ts["n_contact"] > 0
    assert on.sum() >= 10 and ts["y_mating"][-1] < -1e-7 and ts["y"][-1] < -1e-7
    np.testing.assert_allclose(ts["contact_force_mating"][on], -ts["contact_force"][on], rtol=1e-9)
    assert ts["contact_force"][-1] > 0.3 * 144e3
    assert np.all(np.abs(ts["n_contact_mating"][on] - ts["n_contact"][on]) <= 1)
    case = _case()
    m_cover = summary["mating_cover_mass_kg"]
    assert m_cover == pytest.approx(case.material.density * math.pi * (R**2 - R_IN**2) * case.geometry.width,
                                    rel=2e-3)
    rigid = 0.5 * (0.5 * m_cover * (R**2 + R_IN**2)) * OMEGA**2
    np.testing.assert_allclose(ts["EKE_mating"], rigid, rtol=1e-2)
    assert np.all(ts["EKE_mating"] < ts["EKE"]) and np.all(ts["EE_mating"] <= ts["EE"])
    assert summary["max_rel_energy_error"] < 1e-5


def test_the_summary_and_the_figures_name_both_rolls(reference):
    out, summary = reference
    on_disk = json.loads((out / "summary.json").read_text())
    assert on_disk["mating_nodes"] == on_disk["nodes"] == 1216 and on_disk["mating_elements"] == on_disk["elements"]
    assert on_disk["mating_omega_rad_s"] == pytest.approx(OMEGA)          # identical radii: the same speed
    assert (out / "plots" / "displacement.png").exists() and (out / "plots" / "energy.png").exists()
    assert not (out / "plots" / "cover_nip.png").exists()                 # the render holds one cover


def test_a_stopped_and_restarted_run_is_the_uninterrupted_one_bit_for_bit(reference, stopped):
    """Every array of the final checkpoint (both covers' nodes and Prony states, the work) and of the time series,
    and the XDMF times of both bodies."""
    out, kept = stopped
    with h5py.File(kept / "checkpoint.h5") as h5:
        assert float(h5.attrs["t"]) == pytest.approx(STOP, abs=2e-4) and "mating_rank0" in h5
    assert not (kept / "summary.json").exists()
    start = restart.resume(MPI.COMM_SELF, out)
    runner.run(start, MPI.COMM_SELF)
    _assert_same(_state(out), _state(reference[0]))
    _assert_same(_time_series(out), _time_series(reference[0]))
    for name in ("cover", "mating_cover"):
        times = [g["t"] for g in _snapshots(out / f"{name}.xdmf")]
        assert times == [g["t"] for g in _snapshots(reference[0] / f"{name}.xdmf")] and len(times) >= 6


def _snapshots(path):
    """Every snapshot of an XDMF index: {"t", "points", fields...} (fenics_barring.io.read_snapshot)."""
    import xml.etree.ElementTree as ET
    times = [float(e.get("Value")) for e in ET.parse(path).getroot().iter("Time")]
    return [io.read_snapshot(path, t) for t in times]


def test_each_body_has_its_own_xdmf_with_every_field(reference):
    """The mating roll's file: its ring in place below the upper roll (|X - c| in [r, R] about its centre at rest
    c = (0, -2R)), every field the upper cover's has, its lab displacement the body one turned by its own angle
    θ_l = -θ R_u/R_l (clockwise) about its centre; both files open in VTK as one dataset per time."""
    import pyvista
    out, _ = reference
    ts = _time_series(out)
    for name in ("cover", "mating_cover"):
        reader = pyvista.get_reader(str(out / f"{name}.xdmf"))
        assert len(reader.time_values) >= 6                    # every 0.5 ms of the 3 ms
        reader.set_active_time_value(reader.time_values[-1])
        grid = reader.read()
        assert isinstance(grid, pyvista.UnstructuredGrid) and grid.n_points == 1216
        assert set(grid.point_data.keys()) == NODE_FIELDS and set(grid.cell_data.keys()) == set(io.CELL_FIELDS)
    upper, last = _snapshots(out / "cover.xdmf")[-1], _snapshots(out / "mating_cover.xdmf")[-1]
    centre = np.array([0.0, -2 * R])
    r = np.linalg.norm(last["points"] - centre, axis=1)
    assert r.min() == pytest.approx(R_IN, abs=1e-9) and r.max() == pytest.approx(R, abs=1e-9)
    assert np.linalg.norm(upper["points"], axis=1).max() == pytest.approx(R, abs=1e-9)
    p = last["points"] - centre + last["displacement_body"]
    q = last["points"] - centre + last["displacement_lab"]
    turn = math.atan2(np.sum(p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]), np.sum(p * q))
    theta_l = -np.interp(last["t"], ts["t"], ts["theta"])
    assert math.remainder(turn - theta_l, 2 * math.pi) == pytest.approx(0.0, abs=1e-4)
    for snap in (upper, last):
        assert all(np.all(np.isfinite(v)) for k, v in snap.items() if k != "t")
        assert snap["von_mises"].max() > 1e6                                      # the nip's stress, MPa


@pytest.mark.mpi
@pytest.mark.slow
def test_a_branch_continued_on_two_ranks_follows_the_serial_run(reference, stopped, tmp_path):
    """The 1-rank checkpoint at STOP continued on 2 ranks as a branch (``run --restart DIR --out NEW``): both covers
    redistributed by their own keys; the branch follows the uninterrupted serial run to round-off (the partition's
    order of sums), its log names both rolls, its XDMF holds both bodies' snapshots before and after the restart."""
    _, kept = stopped
    branch = tmp_path / "branch"
    cmd = ["mpirun", "-n", "2", sys.executable, "-m", "fenics_barring", "run", "--restart", str(kept), "--out",
           str(branch), "--no-plots"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env={**os.environ, **MPI_ENV})
    assert proc.returncode == 0, proc.stderr[-3000:]
    log = proc.stdout + proc.stderr
    assert "restarting on 2" in log and "covered mating roll: R_l = 0.1 m" in log
    one, two = _time_series(reference[0]), _time_series(branch)
    assert one.keys() == two.keys()
    books = max(np.abs(one[k]).max() for k in ("EE", "EKE"))
    for key in ("y", "y_mating", "contact_force", "contact_force_mating", "EE", "EKE", "ECD", "EPW", "ETOT"):
        scale = books if key.startswith("E") else np.abs(one[key]).max()
        np.testing.assert_allclose(two[key], one[key], rtol=0, atol=1e-9 * scale, err_msg=key)
    with h5py.File(branch / "checkpoint.h5") as h5:
        assert int(h5.attrs["ranks"]) == 2 and {"mating_rank0", "mating_rank1"} <= set(h5)
    for name in ("cover", "mating_cover"):
        assert len(_snapshots(branch / f"{name}.xdmf")) == len(_snapshots(reference[0] / f"{name}.xdmf"))

