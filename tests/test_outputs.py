"""Run outputs: summary.json, the time series, XDMF for ParaView and the surface profiles."""

import json
import re

import h5py
import numpy as np
import pytest

from fenics_barring.io import read_time_series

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
                          "--set", "output.profile_times=[0.0045]", "--out", str(out)],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    return out


def test_run_draws_its_figures(short_run):
    for name in ("displacement", "energy"):
        for ext in ("png", "pdf"):
            assert (short_run / "plots" / f"{name}.{ext}").stat().st_size > 1000


def test_summary_and_time_series(short_run):
    summary = json.loads((short_run / "summary.json").read_text())
    assert SUMMARY_KEYS <= set(summary)
    assert summary["final_time"] >= 0.006 and summary["steps"] * summary["dt"] == pytest.approx(summary["final_time"])
    ts = read_time_series(short_run / "timeseries.h5")
    assert SERIES <= set(ts)
    assert np.all(np.diff(ts["t"]) > 0) and ts["t"].size == pytest.approx(0.006 / 1e-4, abs=2)
    with h5py.File(short_run / "timeseries.h5") as h5:
        assert h5["y"].attrs["units"].startswith("m")
        assert json.loads(h5.attrs["case"])["name"] == "default"


def _xdmf_data(index):
    """{(field name, time string): (h5 file, dataset path)} of the time steps an XDMF file lists."""
    text = index.read_text()
    refs = re.findall(r'>([^<>]+\.h5):(/Function/(\w+)/([\w.+-]+))</DataItem>', text)
    return {(name, step): (index.parent / h5, path) for h5, path, name, step in refs}


def test_xdmf_has_the_fields_at_the_output_times(short_run):
    index = short_run / "cover.xdmf"
    xdmf = index.read_text()
    names = set(re.findall(r'Attribute Name="(\w+)"', xdmf))
    assert names == CELL_FIELDS | NODE_FIELDS
    mesh = re.search(r'>([^<>]+\.h5):/Mesh/cover/geometry<', xdmf).group(1)
    with h5py.File(short_run / mesh) as h5:
        n_nodes, n_cells = h5["Mesh/cover/geometry"].shape[0], h5["Mesh/cover/topology"].shape[0]
    data = _xdmf_data(index)
    for name in NODE_FIELDS | CELL_FIELDS:
        steps = {step: ref for (field, step), ref in data.items() if field == name}
        assert len(steps) in (3, 4)                      # t ≈ 0, 0.002, 0.004 (and 0.006 = end)
        for h5_file, path in steps.values():
            with h5py.File(h5_file) as h5:
                values = h5[path][()]
            assert values.shape[0] == (n_cells if name in CELL_FIELDS else n_nodes)
            assert np.all(np.isfinite(values))
    times = sorted(float(step.replace("_", ".")) for field, step in data if field == "velocity")
    np.testing.assert_allclose(times, 0.002 * np.arange(len(times)), atol=2e-4)
    h5_file, path = data[("contact_gap", max((s for f, s in data if f == "contact_gap"),
                                              key=lambda k: float(k.replace("_", "."))))]
    with h5py.File(h5_file) as h5:
        last = h5[path][()]
    assert last.min() > -1e-9          # kinematic contact: no node left inside the lower cylinder
    assert last.min() < 1e-6           # and some node touches it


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
