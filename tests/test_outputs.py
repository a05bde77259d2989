"""Run outputs: summary.json, the time series, XDMF for ParaView and the surface profiles."""

import json
import re

import h5py
import numpy as np
import pytest

from fenics_barring.io import read_time_series
from tests.test_plots import assert_dent_clear

SUMMARY_KEYS = {"elements", "nodes", "ranks", "dt", "steps", "wall_s", "final_time", "max_rel_energy_error"}
SERIES = {"t", "theta", "omega", "y", "ydot", "contact_force", "n_contact", "EE", "ECD", "EV", "EKE", "EW",
          "EPW", "ETOT", "rel_error"}
CELL_FIELDS = {"sigma_xx", "sigma_yy", "sigma_zz", "sigma_xy", "pressure", "von_mises"}
NODE_FIELDS = {"displacement_body", "displacement_lab", "velocity", "contact_gap"}


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    import subprocess
    import sys
    out = tmp_path_factory.mktemp("outputs") / "run"
    res = subprocess.run([sys.executable, "-m", "fenics_barring", "run", "--case", "default", "--set", "end_time=0.006",
                          "--set", "output.xdmf_interval=0.002", "--set", "output.profile_interval=0.003",
                          "--set", "output.profile_times=[0.0045]",
                          # a perfect roll (the imperfect roll's render: tests/test_plots.py)
                          "--set", "imperfection.cover_harmonics=[]", "--out", str(out)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    (out.parent / "run-stdout.txt").write_text(res.stdout)
    return out


@pytest.mark.parametrize("end_time, omega", [(1.0, 146.1), (0.02, 146.1 * 0.02 / 0.05)])
def test_operating_point_in_the_units_of_the_trade(end_time, omega):
    """The speed is the schedule's largest up to end_time (the default ramps to 146.1 rad/s in 50 ms); surface
    speed ω R in m/min and the line load F/width in kN/m, as a roll engineer reads them."""
    from fenics_barring import config, runner
    case = config.load_case("default", overrides=[f"end_time={end_time}"])
    point = runner.operating_point(case)
    assert point["omega_rad_s"] == pytest.approx(omega)
    assert point["surface_speed_m_min"] == pytest.approx(omega * 0.21 * 60.0)      # 146.1 rad/s: 1841 m/min
    assert point["load_kn"] == 50.0 and point["line_load_kn_per_m"] == pytest.approx(50.0 / 0.15)


@pytest.mark.slow
def test_run_draws_its_figures(short_run):
    for name in ("displacement", "energy"):
        for ext in ("png", "pdf"):
            assert (short_run / "plots" / f"{name}.{ext}").stat().st_size > 1000


def test_summary_and_time_series(short_run):
    summary = json.loads((short_run / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary)
    assert {"omega_rad_s", "surface_speed_m_min", "load_kn", "line_load_kn_per_m"} <= set(summary)
    assert summary["final_time"] >= 0.006 and summary["steps"] * summary["dt"] == pytest.approx(summary["final_time"])
    ts = read_time_series(short_run / "timeseries.h5")
    assert SERIES <= set(ts)
    assert np.all(np.diff(ts["t"]) > 0) and ts["t"].size == pytest.approx(0.006 / 1e-4, abs=2)
    with h5py.File(short_run / "timeseries.h5") as h5:
        assert h5["y"].attrs["units"].startswith("m")
        assert json.loads(h5.attrs["case"])["name"] == "default"


def test_the_run_closes_with_each_summary_entry_once_and_no_long_list(short_run):
    """The closing lines: no list longer than 10 numbers (the 40-line roundness spectrum summarised), no
    warning, and every summary.json entry printed once."""
    out = (short_run.parent / "run-stdout.txt").read_text()
    for line in out.splitlines():
        for bracket in re.findall(r"\[[^\[\]]*\]", line):
            assert len(re.findall(r"[-+]?\d*\.?\d+(?:e[-+]?\d+)?", bracket)) <= 10, line
        assert not line.lower().startswith("warning")
    summary = json.loads((short_run / "summary.json").read_text())
    lines = out.splitlines()
    for key, value in summary.items():
        if value is not None:
            assert sum(line.startswith(f"{key}: ") for line in lines) == 1, key
    assert len(summary["roundness"]["nip_compliance"]) > 10
    assert f"at n = {summary['roundness']['max_nip_compliance_n']}," in out


def _read_xdmf(index):
    """{time: pyvista dataset} of an XDMF file, read as ParaView reads it (VTK's XDMF reader)."""
    import pyvista
    reader = pyvista.get_reader(str(index))
    out = {}
    for t in reader.time_values:
        reader.set_active_time_value(t)
        out[t] = reader.read()
    return out


def test_xdmf_is_one_dataset_per_output_time(short_run):
    import pyvista
    steps = _read_xdmf(short_run / "cover.xdmf")
    times = np.array(sorted(steps))
    assert len(times) in (3, 4)                                  # t ≈ 0, 0.002, 0.004 (and 0.006 = end)
    np.testing.assert_allclose(times, 0.002 * np.arange(len(times)), atol=2e-4)
    with h5py.File(short_run / "fields" / "cover.0.h5") as h5:
        X, tri = h5["mesh/geometry"][()], h5["mesh/topology"][()]
    summary = json.loads((short_run / "summary.json").read_text())
    assert X.shape[0] == summary["nodes"] and tri.shape[0] == summary["elements"]   # no ghost twice
    for t, grid in steps.items():
        assert isinstance(grid, pyvista.UnstructuredGrid)       # one dataset, not a block per field
        assert (grid.n_points, grid.n_cells) == (X.shape[0], tri.shape[0])
        assert set(grid.point_data.keys()) == NODE_FIELDS and set(grid.cell_data.keys()) == CELL_FIELDS
        for name in NODE_FIELDS | CELL_FIELDS:
            assert np.all(np.isfinite(grid[name]))
        assert grid["displacement_lab"].shape == (X.shape[0], 3)   # ParaView warps by 3-vectors
        np.testing.assert_array_equal(grid.points[:, :2], X)
    # the lab displacement is the body one turned by θ(t), about the origin
    last = steps[times[-1]]
    ts = read_time_series(short_run / "timeseries.h5")
    p, q = X + last["displacement_body"][:, :2], X + last["displacement_lab"][:, :2]
    turn = np.arctan2(np.sum(p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0]), np.sum(p * q))
    assert turn == pytest.approx(np.interp(times[-1], ts["t"], ts["theta"]), abs=1e-4)  # θ at the snapshot's time
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), np.linalg.norm(p, axis=1), rtol=0, atol=1e-15)
    gap = last["contact_gap"]
    assert gap.min() > -1e-9          # kinematic contact: no node left inside the lower cylinder
    assert gap.min() < 1e-6           # and some node touches it


def test_snapshot_reader_and_the_render_of_the_run(short_run):
    """io.read_snapshot reads what VTK reads; the run's render draws the nip dent clear of the lower cylinder."""
    from fenics_barring import plots
    from fenics_barring.io import read_snapshot
    steps = _read_xdmf(short_run / "cover.xdmf")
    snap = read_snapshot(short_run / "cover.xdmf")
    assert snap["t"] == max(steps)
    for name in NODE_FIELDS | CELL_FIELDS:
        vtk_values = steps[snap["t"]][name]
        np.testing.assert_array_equal(snap[name], vtk_values[:, :2] if vtk_values.ndim == 2 else vtk_values)
    assert (short_run / "plots" / "cover_nip.png").stat().st_size > 10000
    frame = plots.cover_frame(snap, plots.read_case(short_run / "timeseries.h5"))   # the run's own case
    ts = read_time_series(short_run / "timeseries.h5")
    np.testing.assert_allclose(frame["centre"][1], np.interp(snap["t"], ts["t"], ts["y"]), rtol=2e-2)
    scene = plots.render_scene(frame["mesh_points"], frame["triangles"], frame["displacement"], 100.0,
                               frame["centre"], frame["lower"])
    assert_dent_clear(scene, frame["centre"], frame["lower"])


def test_profiles(short_run):
    with h5py.File(short_run / "profiles.h5") as h5:
        np.testing.assert_allclose(h5["t"][:3], [0.0, 0.003, 0.0045], atol=2e-4)   # (and 0.006 = end)
        s, ur = h5["s"][()], h5["ur"][()]
        R = h5.attrs["outer_radius"]
        assert np.all(np.diff(s) >= 0) and s[0] >= 0 and s[-1] < 2 * np.pi * R
        assert ur.shape == (h5["t"].size, s.size)
        # the nip is the most compressed place, at the body-frame angle -π/2 - θ
        phi_nip = np.mod(-np.pi / 2 - h5["theta"][-1], 2 * np.pi)
        assert abs(np.angle(np.exp(1j * (s[np.argmin(ur[-1])] / R - phi_nip)))) < 0.05


@pytest.mark.slow
def test_xdmf_after_kill9_lists_only_readable_times(tmp_path):
    """A run killed (-9) while a segment is open: cover.xdmf lists the closed segments' times, all readable."""
    import os
    import signal
    import subprocess
    import sys
    import time
    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "fenics_barring", "run", "--case", "default",
                             "--set", "end_time=0.3", "--set", "output.xdmf_interval=0.001",
                             "--set", "output.checkpoint_interval=0.5", "--set", "output.progress=false",
                             "--no-plots", "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    t0 = time.time()
    while not (out / "cover.xdmf").exists():
        assert proc.poll() is None and time.time() - t0 < 300
        time.sleep(0.05)
    time.sleep(0.7)
    assert proc.poll() is None, "the run ended before it could be killed"
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    steps = _read_xdmf(out / "cover.xdmf")
    listed = np.array(sorted(steps))
    assert listed.size > 0
    for grid in steps.values():
        assert set(grid.point_data.keys()) == NODE_FIELDS and set(grid.cell_data.keys()) == CELL_FIELDS
        assert all(np.all(np.isfinite(grid[name])) for name in NODE_FIELDS | CELL_FIELDS)
    # each output time once, up to the last checkpoint, from closed segments only (the open one,
    # which kill -9 left without its XDMF file, is not referenced)
    np.testing.assert_allclose(listed, 0.001 * np.arange(listed.size), atol=2e-4)
    assert listed[-1] <= read_time_series(out / "timeseries.h5")["t"][-1] + 1e-5     # (records lag t by a step)
    for h5_name in set(re.findall(r">([^<>:]+\.h5):", (out / "cover.xdmf").read_text())):
        assert (out / h5_name).with_suffix(".xdmf").exists(), h5_name


@pytest.mark.mpi
@pytest.mark.slow
def test_xdmf_on_two_ranks_matches_one_rank(short_run, run_cli, tmp_path):
    """Gathered on rank 0 in the mesh file's order: the same grids on 2 ranks as on 1, no ghost twice."""
    out = tmp_path / "run2"
    res = run_cli(["run", "--case", "default", "--set", "end_time=0.006", "--set", "output.xdmf_interval=0.002",
                   "--set", "output.profile_interval=0", "--set", "imperfection.cover_harmonics=[]", "--no-plots",
                   "--out", out], nranks=2)
    assert res.returncode == 0, res.stderr
    one, two = _read_xdmf(short_run / "cover.xdmf"), _read_xdmf(out / "cover.xdmf")
    assert list(one) == list(two)
    for t in one:
        assert two[t].n_points == one[t].n_points and two[t].n_cells == one[t].n_cells
        np.testing.assert_allclose(two[t].points, one[t].points, rtol=0, atol=1e-15)
        np.testing.assert_array_equal(two[t].cells, one[t].cells)
        for name in NODE_FIELDS | CELL_FIELDS:
            scale = max(np.abs(one[t][name]).max(), 1e-30)
            np.testing.assert_allclose(two[t][name], one[t][name], rtol=0, atol=1e-6 * scale, err_msg=name)


@pytest.mark.mpi
@pytest.mark.slow
def test_xdmf_of_a_run_continued_on_another_rank_count(run_cli, tmp_path):
    """Segments written on 2 ranks and continued on 1 index as one series on the same grid."""
    out = tmp_path / "run"
    case = ["--case", "default", "--set", "output.xdmf_interval=0.002", "--set", "output.profile_interval=0",
            "--no-plots"]
    res = run_cli(["run", *case, "--set", "end_time=0.004", "--out", out], nranks=2)
    assert res.returncode == 0, res.stderr
    res = run_cli(["run", "--restart", out, "--set", "end_time=0.008", "--no-plots"])
    assert res.returncode == 0, res.stderr
    steps = _read_xdmf(out / "cover.xdmf")
    assert len(list((out / "fields").glob("cover.*.xdmf"))) == 2
    times = sorted(steps)                                    # each time once, every 0.002 s up to 0.008
    assert len(times) in (4, 5)
    np.testing.assert_allclose(times, 0.002 * np.arange(len(times)), atol=2e-4)
    first = steps[min(steps)]
    for grid in steps.values():
        np.testing.assert_array_equal(grid.cells, first.cells)
        np.testing.assert_allclose(grid.points, first.points, rtol=0, atol=1e-15)
        assert set(grid.point_data.keys()) == NODE_FIELDS and set(grid.cell_data.keys()) == CELL_FIELDS
