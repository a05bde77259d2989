"""The fast step against the reference path, its stable step, and its hot loop (docs/model.md, "Time integration
and energy"; docs/performance.md).

* the packed strain operator is the UFL one (same strains, same Bᵀσ);
* in a rolling state with rotation, contact and Prony history the fast and the reference
  internal forces agree to 1e-12 relative, and a 100-step history to 1e-10, on 1 and 2 ranks
  (every-step Prony update: the reference path has no multi-rate);
* the 2-rank history equals the serial one;
* power iteration finds ω_max of M⁻¹K (an exact eigensolver agrees), and the step 2/ω_max is
  sharp: slightly below it the scheme is stable, slightly above it it blows up;
* a step allocates no numpy array.
"""

import json
import math
import os
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI

from fenics_barring import config, kernels, stability
from fenics_barring.forms import StrainOperator
from fenics_barring.mesh import PRESETS, mesh_file
from fenics_barring.solver import Cover, FastForce, MaterialState, Solver
from tests import fast_path_mpi
from tests.blocks import elastic_free_vibration

HERE = Path(__file__).parent
COARSE = ["mesh.preset=coarse"]


@pytest.fixture(scope="module")
def cover():
    return Cover(config.load_case("default", COARSE))


@pytest.fixture(scope="module")
def serial():
    return fast_path_mpi.compare(MPI.COMM_SELF)


def history_rel(a: dict, b: dict, key: str) -> float:
    x, y = np.array(a[key]), np.array(b[key])
    assert x.shape == y.shape
    return float(np.abs(x - y).max() / np.abs(y).max())


def check_paths_agree(result: dict) -> None:
    assert result["n_contact"] > 0, "the compared state must have nodes in contact"
    assert result["force_rel"] <= 1e-12, result["force_rel"]
    assert result["diss_fast"] == pytest.approx(result["diss_ref"], rel=1e-12)
    assert result["h_rel"] <= 1e-12
    ref, fast = result["history"]["reference"], result["history"]["fast"]
    assert max(ref["n_contact"]) > 0
    for key in ("y", "contact_force", "EE"):
        assert history_rel(fast, ref, key) <= 1e-10, key
    assert result["displacement_rel"] <= 1e-10


# ----------------------------------------------------------------------------- the operator
def test_packed_strain_operator_is_the_ufl_operator(cover):
    """Strains B u / A and forces Bᵀσ from the packed per-cell form equal the CSR products."""
    B = StrainOperator(cover.spaces)
    nodes, geo = kernels.pack_strain_operator(B.indptr, B.indices, B.data, cover.area)
    rng = np.random.default_rng(3)
    u = rng.normal(size=2 * cover.spaces.n_local)
    rows = np.repeat(np.arange(B.indptr.size - 1), np.diff(B.indptr))
    Bu = np.bincount(rows, weights=B.data * u[B.indices], minlength=B.indptr.size - 1).reshape(-1, 3)
    b, d = geo[:, 0:3], geo[:, 3:6]
    ux, uy = u[2 * nodes], u[2 * nodes + 1]
    packed = np.column_stack([(b * ux).sum(1), (d * uy).sum(1), (d * ux + b * uy).sum(1)])
    np.testing.assert_allclose(packed, Bu, rtol=0, atol=1e-13 * np.abs(Bu).max())
    np.testing.assert_array_equal(geo[:, 7], cover.area)
    sig = rng.normal(size=(cover.n_cells, 3))
    BT = np.bincount(B.indices, weights=B.data * sig.ravel()[rows], minlength=u.size)
    f = np.zeros_like(u)
    np.add.at(f, 2 * nodes, b * sig[:, [0]] + d * sig[:, [2]])
    np.add.at(f, 2 * nodes + 1, d * sig[:, [1]] + b * sig[:, [2]])
    np.testing.assert_allclose(f, BT, rtol=0, atol=1e-13 * np.abs(BT).max())


def test_packing_rejects_an_operator_that_is_not_p1_strain(cover):
    B = StrainOperator(cover.spaces)
    data = B.data.copy()
    data[3] += 0.1 * np.abs(data).max()
    with pytest.raises(ValueError):
        kernels.pack_strain_operator(B.indptr, B.indices, data, cover.area)


# ----------------------------------------------------------------------------- fast = reference
@pytest.mark.slow
def test_fast_equals_reference_in_a_rolling_state(serial):
    """Rotation, contact, Prony history: same force (1e-12) and same 100-step history (1e-10)."""
    assert serial["ranks"] == 1 and abs(serial["theta"]) > 0.01
    check_paths_agree(serial)


@pytest.mark.mpi
@pytest.mark.slow
def test_fast_equals_reference_on_two_ranks_and_matches_serial(serial):
    mesh_file(PRESETS["coarse"])  # cached before the ranks start
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1")
    proc = subprocess.run(["mpirun", "-n", "2", sys.executable, str(HERE / "fast_path_mpi.py")], capture_output=True,
                          text=True, env=env, timeout=900, cwd=HERE.parent)
    assert proc.returncode == 0, proc.stderr[-3000:]
    par = json.loads(proc.stdout.strip().splitlines()[-1])
    assert par["ranks"] == 2 and par["dt"] == serial["dt"]
    check_paths_agree(par)
    for path in ("fast", "reference"):
        for key in ("y", "contact_force", "EE"):
            assert history_rel(par["history"][path], serial["history"][path], key) <= 1e-10, (path, key)
        assert par["history"][path]["n_contact"] == serial["history"][path]["n_contact"]


def test_fast_path_with_an_elastic_material():
    """No Prony terms at all (the kernel's no-op term): the force is B^T D B u."""
    case = config.load_case("default", [*COARSE, "material.g=[]", "material.k=[]", "material.tau=[]"])
    cv = Cover(case)
    u = np.random.default_rng(5).normal(scale=1e-6, size=2 * cv.spaces.n_local)
    f_fast, d_fast = FastForce(cv)(u, MaterialState.zeros(cv.n_cells, cv.prony), 1e-6)
    from fenics_barring.solver import ReferenceForce
    f_ref, d_ref = ReferenceForce(cv)(u, MaterialState.zeros(cv.n_cells, cv.prony), 1e-6)
    assert np.abs(f_fast - f_ref).max() <= 1e-12 * np.abs(f_ref).max()
    assert d_fast == d_ref == 0.0


def test_one_compiled_step_call_equals_the_force_call(cover):
    """FastForce.step_forces (u from x, forces, tied force in one call) = body_displacement + the force call."""
    rng = np.random.default_rng(7)
    x = cover.X + rng.normal(scale=1e-6, size=cover.X.shape)
    th = 0.3
    c, s = math.cos(th), math.sin(th)
    tied = cover.tied.astype(np.uint32)
    results = []
    for fused in (False, True):
        force = FastForce(cover, multirate=True)
        state = MaterialState.zeros(cover.n_cells, cover.prony)
        u = np.zeros_like(cover.X)
        for k in range(20):  # the slow and short-interval updates included
            dt = cover.dt if k else 0.0
            if fused:
                f, diss, fy = force.step_forces(x, c, s, u, tied, state, dt)
            else:
                kernels.body_displacement(x, cover.X, c, s, u)
                f, diss = force(u.reshape(-1), state, dt)
                f = f.reshape(-1, 2)
                fy = kernels.tied_force_y(f, tied, c, s)
        results.append((f.copy(), diss, fy, state.h.copy(), u.copy()))
    (f0, d0, y0, h0, u0), (f1, d1, y1, h1, u1) = results
    np.testing.assert_array_equal(u1, u0)
    np.testing.assert_array_equal(f1, f0)
    np.testing.assert_array_equal(h1, h0)
    assert d1 == d0 and y1 == y0


# ----------------------------------------------------------------------------- the stable step
@pytest.mark.slow
def test_power_iteration_finds_omega_max(cover):
    """ω_max of M⁻¹K on the free dofs against ARPACK, and the step that the cover uses."""
    import scipy.sparse as sps
    import scipy.sparse.linalg as sla
    case = cover.case
    K = stability.elastic_stiffness(cover.spaces.V, case.material.E0, case.material.nu)
    indptr, indices, data = K.getValuesCSR()
    n = cover.spaces.n_owned
    free = np.ones(n, dtype=bool)
    free[cover.tied] = False
    keep = np.repeat(free, 2)
    s = 1.0 / np.sqrt(np.repeat(cover.mass[:n], 2))
    A = (sps.diags(s) @ sps.csr_matrix((data, indices, indptr)) @ sps.diags(s)).tocsr()[keep][:, keep]
    exact = math.sqrt(sla.eigsh(A, k=1, which="LA", return_eigenvectors=False, tol=1e-10)[0])
    assert cover.omega_max <= exact * (1 + 1e-9)
    assert cover.omega_max == pytest.approx(exact, rel=5e-3)
    assert cover.dt_power == pytest.approx(2.0 / cover.omega_max, rel=1e-14)
    assert cover.dt == stability.round_down(case.solver.safety_factor * cover.dt_power)
    assert 0.999 * case.solver.safety_factor * cover.dt_power <= cover.dt
    # the sharper bound: larger than the altitude estimate L_min/c_d on this mesh
    assert cover.dt_power > cover.dt_estimate


def test_altitude_stable_step_is_available():
    cv = Cover(config.load_case("default", [*COARSE, "solver.stable_step=altitude"]))
    assert cv.dt == stability.round_down(0.9 * cv.dt_estimate) and cv.dt_power is None


@pytest.mark.parametrize("factor, stable", [(0.98, True), (1.03, False)])
def test_the_power_iteration_step_is_sharp(cover, factor, stable):
    amplitude, _ = elastic_free_vibration(factor * cover.dt_power)
    assert (amplitude < 1e-8) == stable, amplitude


# ----------------------------------------------------------------------------- the hot loop
def test_a_step_allocates_no_array():
    solver = Solver(config.load_case("default", [*COARSE, "load.ramp_time=0.0"]))
    assert len(solver.force.levels) > 0
    for _ in range(solver.force.levels[0] + 2):  # every kernel specialisation called once (numba's loading)
        solver.step()
    tracemalloc.start()
    try:
        before, _ = tracemalloc.get_traced_memory()
        tracemalloc.reset_peak()
        for _ in range(200):
            solver.step()
        after, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    # a single (n_nodes, 2) float array would be 47 kB
    assert peak - before < 4096 and after - before < 1024, (before, after, peak)


# ----------------------------------------------------------------------------- the benchmark command
@pytest.mark.slow
def test_bench_command_writes_the_figures(run_cli, tmp_path):
    out = tmp_path / "bench.json"
    res = run_cli(["bench", "--preset", "coarse", "--steps", "40", "--baseline-steps", "3", "--json", out],
                  cwd=HERE.parent)
    assert res.returncode == 0, res.stderr
    figures = json.loads(out.read_text())
    for key in ("kinematics", "elements", "nodes", "ranks", "dt", "ns_per_element_step", "minutes_per_simulated_second",
                "baseline_minutes_per_simulated_second", "speedup", "bytes_per_element"):
        assert key in figures, key
    assert figures["ranks"] == 1 and figures["kinematics"] == "green-lagrange"
    assert figures["speedup"] > 1 and figures["bytes_per_element"] > 100
    for word in ("ns per element per step", "min per simulated second", "speedup", "bytes per element"):
        assert word in res.stdout


def test_bench_command_rejects_a_bad_override(run_cli):
    res = run_cli(["bench", "--preset", "coarse", "--set", "solver.path=slow"])
    assert res.returncode == 2 and "solver.path" in res.stderr
