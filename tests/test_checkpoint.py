"""Long runs that survive: checkpoint/restart, kill -9, the instability guard, bad input;
a run moved to another rank count. The decisions of a restart (which case, which
directory, what is refused) are fenics_barring.restart's and are checked in-process; the command
line's one-line error and exit status once.

The reference is always an uninterrupted run of the same case: on the same ranks a restart
must reproduce it bit for bit (positions, velocities, Prony state, time series); a
checkpoint written on 2 ranks and continued on 1 or 8 must restore the written state
exactly and then follow the 2-rank history to round-off.
"""

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time

import h5py
import numpy as np
import pytest

from tests.conftest import MPI_ENV

#: a short rolling run on the coarse mesh: load and ω ramps, contact, all Prony terms
CASE = ["--set", "end_time=0.05", "--set", "output.xdmf_interval=0.005", "--set", "output.profile_interval=0.01",
        "--set", "output.progress=false", "--no-plots"]


def _command(args, nranks=None):
    cmd = [sys.executable, "-m", "fenics_barring", *map(str, args)]
    if nranks:
        cmd = [shutil.which("mpirun"), "-n", str(nranks), *cmd]
    return cmd


def _env(**extra):
    return {**os.environ, **MPI_ENV, **extra}


def _run(args, nranks=None, cwd=None, env=None):
    return subprocess.run(_command(args, nranks), env=env or _env(), capture_output=True, text=True, timeout=900,
                          cwd=cwd)


def _state(run_dir):
    """Every array of the checkpoint and the time series, for exact comparison."""
    with h5py.File(run_dir / "checkpoint.h5") as h5:
        state = {f"{g}/{k}": h5[g][k][()] for g in h5 for k in h5[g]}
        state["n"] = int(h5.attrs["n"])
    return state


def _global_state(run_dir):
    """The checkpoint's state in input order, whatever the rank count that wrote it.

    Node arrays (x, v) from their owners' rows by ``node_key``, per-cell arrays (last axis
    n_cells) by ``cell_key``, the energy accumulators summed over the ranks, the rest (the
    step counter k) from rank 0.
    """
    with h5py.File(run_dir / "checkpoint.h5") as h5:
        groups = [h5[f"rank{r}"] for r in range(int(h5.attrs["ranks"]))]
        keys = [(g["node_key"][()], g["cell_key"][()], int(g.attrs["n_owned"])) for g in groups]
        n_nodes = 1 + max(nk.max() for nk, _, _ in keys)
        n_cells = 1 + max(ck.max() for _, ck, _ in keys)
        state = {}
        for name in groups[0]:
            if name in ("node_key", "cell_key", "out"):     # the keys, and the step outputs (rewritten each step)
                continue
            data = [g[name][()] for g in groups]
            if name in ("x", "v"):
                out = np.full((n_nodes, *data[0].shape[1:]), np.nan)
                for a, (nk, _, n_owned) in zip(data, keys):
                    out[nk[:n_owned]] = a[:n_owned]
            elif name == "work":
                out = np.sum(data, axis=0)
            elif data[0].ndim and all(a.shape[-1] == len(ck) for a, (_, ck, _) in zip(data, keys)):
                out = np.full((*data[0].shape[:-1], n_cells), np.nan)
                for a, (_, ck, _) in zip(data, keys):
                    out[..., ck] = a
            else:
                out = data[0]
            state[name] = out
        state["n"] = int(h5.attrs["n"])
        state.update({key: float(h5.attrs[key]) for key in ("y", "ydot", "theta_prev", "E0")})
    return state


def _profile_times(run_dir):
    """The times (s) of the profiles written so far (the file is replaced atomically), or none."""
    try:
        with h5py.File(run_dir / "profiles.h5", "r") as h5:
            return h5["t"][()]
    except (OSError, KeyError):
        return np.zeros(0)


def _time_series(run_dir):
    with h5py.File(run_dir / "timeseries.h5") as h5:
        return {key: h5[key][()] for key in h5}


def _assert_same(a, b):
    assert a.keys() == b.keys()
    for key in a:
        assert np.array_equal(a[key], b[key], equal_nan=True), key


def _wait_for(predicate, proc, timeout=300):
    t0 = time.time()
    while not predicate():
        assert proc.poll() is None, "the run ended before it could be interrupted"
        assert time.time() - t0 < timeout
        time.sleep(0.05)


@pytest.fixture(scope="session")
def reference(tmp_path_factory):
    """Uninterrupted runs of CASE: {ranks: run directory}, made on demand, once per test run (the first test
    uses it, tests/conftest.py)."""
    base = tmp_path_factory.mktemp("reference")
    runs = {}

    def get(nranks):
        if nranks not in runs:
            out = base / f"r{nranks}"
            res = _run(["run", *CASE, "--out", out], nranks=nranks if nranks > 1 else None)
            assert res.returncode == 0, res.stderr
            runs[nranks] = out
        return runs[nranks]
    return get


def _kernels_uncompiled() -> bool:
    """Whether numba's cache of fenics_barring.kernels holds no time-loop kernel for the current source, so
    that the next run compiles it in-process (on an unknown numba version: False)."""
    from fenics_barring import kernels
    try:
        return not kernels.cover_step._cache._cache_file._load_index()
    except AttributeError:
        return False


@pytest.mark.mpi
@pytest.mark.slow
def test_sigterm_then_restart_is_bit_for_bit_on_two_ranks(reference, tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(_command(["run", *CASE, "--out", out], nranks=2), env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    # interrupt once the time loop has written its profile at t = 0.01 s: by then every kernel is
    # loaded (the slow Prony pass first runs at step 17), so the ranks reach their next record,
    # and checkpoint, well within the second after which mpirun kills ranks that ignore a SIGTERM
    _wait_for(lambda: _profile_times(out).max(initial=0.0) >= 0.01 - 1e-9, proc)
    time.sleep(0.1)  # the fast step runs the 0.05 s case in a few seconds on an idle machine
    os.killpg(proc.pid, signal.SIGTERM)
    stdout, stderr = proc.communicate(timeout=300)
    assert proc.returncode != 0, "the run finished before the signal"
    assert "interrupted by SIGTERM at t = " in stderr and "--restart" in stderr, stderr
    assert not (out / "summary.json").exists()
    t_stop = float(re.search(r"at t = ([0-9.e-]+) s", stderr).group(1))
    assert 0 < t_stop < 0.05
    # a plain run into the interrupted directory is refused; --restart continues it
    res = _run(["run", *CASE, "--out", out], nranks=2)
    assert res.returncode == 2 and "holds an interrupted run" in res.stderr
    res = _run(["run", "--restart", out, "--no-plots"], nranks=2)
    assert res.returncode == 0, res.stderr
    assert "restarted from" in res.stdout
    _assert_same(_state(out), _state(reference(2)))


@pytest.mark.slow
def test_kill9_then_restart_has_no_gap_or_duplicate(reference, tmp_path):
    """Also across numba's compile paths: the killed run compiles the kernels in-process, its restart and the
    reference load them from numba's cache (with FMA contraction these differed at round-off). The run compiles
    into the package's cache when that holds none (a fresh clone: this test runs first, tests/conftest.py), else
    into an empty cache of its own, which its restart reads."""
    out = tmp_path / "run"
    env = _env() if _kernels_uncompiled() else _env(NUMBA_CACHE_DIR=str(tmp_path / "numba-cache"))
    proc = subprocess.Popen(_command(["run", *CASE, "--set", "output.checkpoint_interval=0.5", "--out", out]),
                            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    _wait_for(lambda: (out / "checkpoint.h5").exists(), proc)
    time.sleep(0.7)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    # what is on disk is readable: the time series and every XDMF step the index lists
    with h5py.File(out / "timeseries.h5") as h5:
        t_saved = h5["t"][()]
    assert t_saved.size > 0
    index = (out / "cover.xdmf").read_text()
    for h5_file, path in re.findall(r">([^<>]+\.h5):(/[^<>]+)</DataItem>", index):
        with h5py.File(out / h5_file) as h5:
            assert np.all(np.isfinite(h5[path][()]))
    res = _run(["run", "--restart", out, "--no-plots"], env=env)
    assert res.returncode == 0, res.stderr
    with h5py.File(out / "timeseries.h5") as h5:
        t = h5["t"][()]
    dt = np.diff(t)
    np.testing.assert_allclose(dt, dt[0], rtol=1e-9)          # no gap, no duplicate
    _assert_same(_state(out), _state(reference(1)))
    # the XDMF index covers the whole run, each output time once
    times = re.findall(r'Time Value="([^"]+)"', (out / "cover.xdmf").read_text())
    expected = re.findall(r'Time Value="([^"]+)"', (reference(1) / "cover.xdmf").read_text())
    assert len(expected) >= 10 and times == expected            # every 0.005 s, as the uninterrupted run


@pytest.mark.slow     # a reference run on 2 ranks
def test_bad_checkpoints_and_mismatches_are_one_line_errors(reference, tmp_path):
    from mpi4py import MPI

    from fenics_barring import restart
    from fenics_barring.errors import InputError

    ref = reference(2)
    # a case that does not match the checkpoint: one line, exit 2, from the command line
    res = _run(["run", "--restart", ref, "--set", "material.nu=0.3", "--set", "end_time=0.06", "--no-plots"])
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        f"error: {ref}/checkpoint.h5: the case does not match the checkpoint: material.nu = 0.3 but the "
        "checkpoint was written with 0.35"]
    # the other decisions, where they are taken (fenics_barring.restart; the command line prints them as above)
    comm = MPI.COMM_SELF

    def refused(source, overrides=(), match=""):
        with pytest.raises(InputError, match=match) as err:
            restart.resume(comm, source, overrides=overrides)
        assert "\n" not in str(err.value)
        return str(err.value)

    # a key added to the case since the checkpoint was written takes its default: restarts
    older = tmp_path / "older"
    shutil.copytree(ref, older)
    with h5py.File(older / "checkpoint.h5", "r+") as h5:
        saved = json.loads(h5.attrs["case"])
        default_normal = saved["contact"].pop("normal")
        h5.attrs["case"] = json.dumps(saved)
    start = restart.resume(comm, older, overrides=["end_time=0.051"])
    assert start.restart and not start.branch and start.case.contact.normal == default_normal
    assert start.case.end_time == 0.051 and 0.05 <= start.t < 0.05 + 2e-6           # the run's last step
    # a finished run has nothing left to do
    refused(ref, match="past end_time")
    # another rank count from a checkpoint of format 1 (no partition keys)
    old = tmp_path / "format1"
    shutil.copytree(ref, old)
    with h5py.File(old / "checkpoint.h5", "r+") as h5:
        h5.attrs["format"] = 1
        for r in range(2):
            for key in ("node_key", "cell_key"):
                del h5[f"rank{r}"][key]
    assert refused(old, ["end_time=0.06"]) == (f"{old}/checkpoint.h5: written by 2 MPI ranks in format 1 (no "
                                               "partition keys), this run has 1; restart with mpirun -n 2")
    # truncated checkpoint: refused, nothing else touched
    bad = tmp_path / "bad"
    shutil.copytree(ref, bad)
    before = (bad / "timeseries.h5").read_bytes()
    ck = bad / "checkpoint.h5"
    ck.write_bytes(ck.read_bytes()[: ck.stat().st_size // 3])
    refused(bad, ["end_time=0.06"], match="the checkpoint is truncated or corrupt")
    assert (bad / "timeseries.h5").read_bytes() == before and (bad / "summary.json").exists()
    # no checkpoint at all
    refused(tmp_path / "nothing", match="no checkpoint")


@pytest.mark.slow
def test_unwritable_output_directory(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    res = _run(["run", *CASE, "--out", blocker / "run"])
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        f"error: cannot write to the output directory {blocker / 'run'}: Not a directory"]


@pytest.mark.slow
def test_full_disk_keeps_the_earlier_results(reference, tmp_path, monkeypatch):
    """A write failing with ENOSPC stops the run with one message; the last checkpoint stays intact."""
    import errno

    from mpi4py import MPI

    from fenics_barring import config, io, restart, runner
    from fenics_barring.errors import RunStopped

    run = tmp_path / "run"
    shutil.copytree(reference(1), run)
    before = {name: (run / name).read_bytes() for name in ("checkpoint.h5", "timeseries.h5")}

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(run / "timeseries.h5"))

    monkeypatch.setattr(io, "write_time_series", full)
    case = config.load_case("default", ["end_time=0.06", "output.xdmf_interval=0.005",
                                        "output.profile_interval=0.01", "output.progress=false"])
    with pytest.raises(RunStopped) as stopped:
        runner.run(restart.resume(MPI.COMM_WORLD, run, case=case))
    assert stopped.value.status == runner.EXIT_WRITE_ERROR
    assert "No space left on device" in str(stopped.value) and "\n" not in str(stopped.value)
    for name, data in before.items():
        assert (run / name).read_bytes() == data


@pytest.mark.slow
def test_guard_stops_a_run_with_a_too_large_time_step(tmp_path):
    out = tmp_path / "run"
    res = _run(["run", *CASE, "--set", "solver.safety_factor=1.6", "--out", out])
    assert res.returncode == 4, res.stderr
    line, = [ln for ln in res.stderr.splitlines() if ln.startswith("error:")]
    assert re.match(r"error: instability at t = [0-9.e-]+ s: ", line), line
    assert "solver.safety_factor = 1.6" in line and "above the stable bound" in line
    assert not (out / "summary.json").exists()


#: the rank-count and branch tests: 2 ranks to HALF, then continued to the end of CASE (0.05 s: 5400 steps)
HALF = 0.04


@pytest.fixture(scope="session")
def half_run(tmp_path_factory):
    """CASE stopped at t = HALF on 2 ranks (a finished run with its final checkpoint)."""
    out = tmp_path_factory.mktemp("half") / "r2"
    res = _run(["run", *CASE, "--set", f"end_time={HALF}", "--out", out], nranks=2)
    assert res.returncode == 0, res.stderr
    return out


@pytest.mark.mpi
@pytest.mark.slow
def test_redistributed_state_is_the_written_one(half_run):
    """A 2-rank checkpoint loaded on 1 rank: every node's x, v and every cell's Prony state bit for bit."""
    from fenics_barring import checkpoint, config
    from fenics_barring.solver import Solver

    meta = checkpoint.read_meta(half_run / checkpoint.NAME)
    case = config.case_from_dict(meta["case"], source=None)
    solver = Solver(case)
    series, extra = checkpoint.load(half_run / checkpoint.NAME, solver, meta)
    written = _global_state(half_run)
    node_key, cell_key, n_owned = checkpoint.partition_keys(solver)
    assert n_owned == len(node_key) == len(written["x"])          # 1 rank: every node owned, no ghost
    assert np.array_equal(solver.x, written["x"][node_key]) and np.array_equal(solver.v, written["v"][node_key])
    for name in checkpoint.FORCE_STATE:
        assert np.array_equal(getattr(solver.force, name), written[name][..., cell_key]), name
    assert solver.force._k == int(written["k"]) and solver.n == written["n"] and solver.y == written["y"]
    assert np.array_equal([getattr(solver.work, key) for key in checkpoint.WORK], written["work"])
    assert np.array_equal(series["t"], _time_series(half_run)["t"]) and extra == meta["extra"]


@pytest.fixture(scope="session")
def eight_ranks(half_run, tmp_path_factory):
    """half_run loaded on 8 ranks and continued to the end of CASE (tests/checkpoint_mpi.py): (its JSON line of
    the state comparison, the directory of the continued run's time series and final checkpoint)."""
    out = tmp_path_factory.mktemp("eight") / "run"
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    res = subprocess.run([shutil.which("mpirun"), "-n", "8", sys.executable, "-m", "tests.checkpoint_mpi",
                          str(half_run), "0.05", str(out)], env=_env(), capture_output=True, text=True, timeout=900,
                         cwd=root)
    assert res.returncode == 0, res.stderr
    line = [ln for ln in res.stdout.splitlines() if ln.startswith("{")][-1]
    return json.loads(line), out


@pytest.mark.mpi
@pytest.mark.slow
def test_redistributed_state_on_eight_ranks_ghosts_included(eight_ranks):
    """The same on 8 ranks (tests/checkpoint_mpi.py): owned and ghost nodes, owned cells, totals on rank 0."""
    result, _ = eight_ranks
    assert result["ranks"] == 8 and result["written"] == 2
    assert all(result["same"].values()), result


@pytest.mark.mpi
@pytest.mark.slow
def test_a_branch_that_lifts_the_nip_is_the_run_that_lifts_it_from_the_start(half_run, tmp_path):
    """`run --restart RUN --out NEW --set contact.removal_time=T` (T after RUN's checkpoint) continues RUN in
    NEW with the nip lifted at T: bit for bit the uninterrupted run with that removal time (2 ranks), its
    XDMF index the same times, RUN left as it was. A removal time before the checkpoint, or a branch
    into a finished run, is a one-line error that writes nothing (fenics_barring.restart decides both)."""
    from mpi4py import MPI

    from fenics_barring import restart
    from fenics_barring.errors import InputError

    lift = 0.045
    before = {p.name: p.read_bytes() for p in half_run.iterdir() if p.is_file()}
    branch, fresh = tmp_path / "branch", tmp_path / "fresh"
    res = _run(["run", "--restart", half_run, "--out", branch, "--set", "end_time=0.05",
                "--set", f"contact.removal_time={lift}", "--no-plots"], nranks=2)
    assert res.returncode == 0, res.stderr
    assert f"(branch of {half_run})" in res.stdout and "restarted from" in res.stdout
    res = _run(["run", *CASE, "--set", f"contact.removal_time={lift}", "--out", fresh], nranks=2)
    assert res.returncode == 0, res.stderr
    _assert_same(_state(branch), _state(fresh))
    times = re.findall(r'Time Value="([^"]+)"', (branch / "cover.xdmf").read_text())
    assert len(times) >= 10 and times == re.findall(r'Time Value="([^"]+)"', (fresh / "cover.xdmf").read_text())
    ts = _time_series(branch)
    assert ts["contact_force"][(ts["t"] > 0.01) & (ts["t"] < lift)].min() > 0   # nipped (the load ramps from 0)
    lifted = ts["t"] > lift + 1e-4
    assert lifted.sum() > 10 and np.all(ts["contact_force"][lifted] == 0) and np.all(ts["n_contact"][lifted] == 0)
    assert json.loads((branch / "summary.json").read_text())["branched_from"] == str(half_run)
    assert {p.name: p.read_bytes() for p in half_run.iterdir() if p.is_file()} == before
    comm = MPI.COMM_SELF
    early = tmp_path / "early"
    with pytest.raises(InputError) as err:
        restart.resume(comm, half_run, early, overrides=["end_time=0.05", "contact.removal_time=0.02"])
    assert "contact.removal_time = 0.02" in str(err.value) and f"after the checkpoint's t = {HALF:g}" in str(err.value)
    assert "\n" not in str(err.value) and not early.exists()
    into_finished = restart.resume(comm, half_run, fresh, overrides=["end_time=0.06"])
    assert into_finished.branch
    with pytest.raises(InputError, match="holds a finished run"):
        restart.check_destination(comm, into_finished)
    assert (fresh / "summary.json").exists()


@pytest.mark.mpi
@pytest.mark.parametrize("nranks", [1, 8])
@pytest.mark.slow
def test_restart_on_another_rank_count_continues_to_round_off(reference, half_run, tmp_path, nranks, request):
    """2 → 1 and 2 → 8 ranks from HALF: the continued history is the uninterrupted 2-rank one to round-off.
    On 1 rank through `run --restart`; on 8 the same load and time loop in tests/checkpoint_mpi.py (one
    8-rank launch for this test and the state check above)."""
    if nranks == 1:
        out = tmp_path / "run"
        shutil.copytree(half_run, out)
        res = _run(["run", "--restart", out, "--set", "end_time=0.05", "--no-plots"])
        assert res.returncode == 0, res.stderr
        assert "written on 2 ranks, continued on 1" in res.stdout
    else:
        out = request.getfixturevalue("eight_ranks")[1]
    ref = reference(2)
    a, b = _time_series(out), _time_series(ref)
    assert a.keys() == b.keys()
    assert np.array_equal(a["t"], b["t"]) and np.array_equal(a["n_contact"], b["n_contact"])
    energies = ("EE", "ECD", "EV", "EKE", "EW", "EW_load", "EW_drive", "EPW", "ETOT")
    e_scale = max(np.abs(b[key]).max() for key in energies)
    # measured on a 0.025-s continuation: y 1e-12, ydot and contact force 3e-11 of their largest values; the
    # energies 3.3e-14 of the largest energy (EW); rel_error (itself a ratio, ≤ 5e-5) to 2e-14
    for key in b:
        bound = (1e-11 * e_scale if key in energies else 1e-12 if key == "rel_error"
                 else 1e-9 * np.abs(b[key]).max())
        err = np.abs(a[key] - b[key]).max()
        assert err <= bound + 1e-300, (key, err, bound)
    # the final state, node by node and cell by cell: each row of each array to round-off of its scale
    # (measured: x 6e-15, v 4e-11, the Prony store Z and the interval sums 2.4e-10)
    sa, sb = _global_state(out), _global_state(ref)
    assert sa.keys() == sb.keys() and sa["n"] == sb["n"]
    for key in sb:
        x, y = np.asarray(sa[key], float), np.asarray(sb[key], float)
        if x.ndim >= 2:
            axis = -1 if key != "x" and key != "v" else 0          # rows of the state block, or node columns
            err, scale = np.abs(x - y).max(axis=axis), np.abs(y).max(axis=axis)
        else:
            err, scale = np.abs(x - y).max(initial=0.0), np.abs(y).max(initial=0.0)
        assert np.all(err <= 1e-8 * scale + 1e-300), (key, np.max(err / np.maximum(scale, 1e-300)))
