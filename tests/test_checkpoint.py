"""Long runs that survive (issue #6): checkpoint/restart, kill -9, the instability guard, bad input.

The reference is always an uninterrupted run of the same case on the same ranks: a restart
must reproduce it bit for bit (positions, velocities, Prony state, time series).
"""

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


def _env():
    return {**os.environ, **MPI_ENV}


def _run(args, nranks=None, cwd=None):
    return subprocess.run(_command(args, nranks), env=_env(), capture_output=True, text=True, timeout=900, cwd=cwd)


def _state(run_dir):
    """Every array of the checkpoint and the time series, for exact comparison."""
    with h5py.File(run_dir / "checkpoint.h5") as h5:
        state = {f"{g}/{k}": h5[g][k][()] for g in h5 for k in h5[g]}
        state["n"] = int(h5.attrs["n"])
    return state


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


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """Uninterrupted runs of CASE: {ranks: run directory}, made on demand."""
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


def test_sigterm_then_restart_is_bit_for_bit_on_two_ranks(reference, tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(_command(["run", *CASE, "--out", out], nranks=2), env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    # interrupt once the time loop has written its first profile (t > 0)
    _wait_for(lambda: (out / "profiles.h5").exists(), proc)
    time.sleep(1.0)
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


def test_kill9_then_restart_has_no_gap_or_duplicate(reference, tmp_path):
    out = tmp_path / "run"
    proc = subprocess.Popen(_command(["run", *CASE, "--set", "output.checkpoint_interval=0.5", "--out", out]),
                            env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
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
    res = _run(["run", "--restart", out, "--no-plots"])
    assert res.returncode == 0, res.stderr
    with h5py.File(out / "timeseries.h5") as h5:
        t = h5["t"][()]
    dt = np.diff(t)
    np.testing.assert_allclose(dt, dt[0], rtol=1e-9)          # no gap, no duplicate
    _assert_same(_state(out), _state(reference(1)))
    # the XDMF index covers the whole run, each output time once
    steps = re.findall(r'Attribute Name="velocity"', (out / "cover.xdmf").read_text())
    assert len(steps) == 11                                     # t = 0, 0.005, ..., 0.05


def test_bad_checkpoints_and_mismatches_are_one_line_errors(reference, tmp_path):
    ref = reference(1)
    # a case that does not match the checkpoint
    res = _run(["run", "--restart", ref, "--set", "material.nu=0.3", "--set", "end_time=0.06", "--no-plots"])
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        f"error: {ref}/checkpoint.h5: the case does not match the checkpoint: material.nu = 0.3 but the "
        "checkpoint was written with 0.35"]
    # a finished run has nothing left to do
    res = _run(["run", "--restart", ref, "--no-plots"])
    assert res.returncode == 2 and "past end_time" in res.stderr
    # another rank count
    res = _run(["run", "--restart", ref, "--set", "end_time=0.06", "--no-plots"], nranks=2)
    assert res.returncode == 2 and "written by 1 MPI ranks, this run has 2" in res.stderr
    # truncated checkpoint: refused, nothing else touched
    bad = tmp_path / "bad"
    shutil.copytree(ref, bad)
    before = (bad / "timeseries.h5").read_bytes()
    ck = bad / "checkpoint.h5"
    ck.write_bytes(ck.read_bytes()[: ck.stat().st_size // 3])
    res = _run(["run", "--restart", bad, "--set", "end_time=0.06", "--no-plots"])
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1
    assert "the checkpoint is truncated or corrupt" in res.stderr
    assert (bad / "timeseries.h5").read_bytes() == before and (bad / "summary.json").exists()
    # no checkpoint at all
    res = _run(["run", "--restart", tmp_path / "nothing", "--no-plots"])
    assert res.returncode == 2 and "no checkpoint" in res.stderr


def test_unwritable_output_directory(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")
    res = _run(["run", *CASE, "--out", blocker / "run"])
    assert res.returncode == 2
    assert res.stderr.strip().splitlines() == [
        f"error: cannot write to the output directory {blocker / 'run'}: Not a directory"]


def test_full_disk_keeps_the_earlier_results(reference, tmp_path, monkeypatch):
    """A write failing with ENOSPC stops the run with one message; the last checkpoint stays intact."""
    import errno

    from fenics_barring import config, io, runner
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
        runner.run_case(case, run, restart=True)
    assert stopped.value.status == runner.EXIT_WRITE_ERROR
    assert "No space left on device" in str(stopped.value) and "\n" not in str(stopped.value)
    for name, data in before.items():
        assert (run / name).read_bytes() == data


def test_guard_stops_a_run_with_a_too_large_time_step(tmp_path):
    out = tmp_path / "run"
    res = _run(["run", *CASE, "--set", "solver.safety_factor=1.6", "--out", out])
    assert res.returncode == 4, res.stderr
    line, = [ln for ln in res.stderr.splitlines() if ln.startswith("error:")]
    assert re.match(r"error: instability at t = [0-9.e-]+ s: ", line), line
    assert "solver.safety_factor = 1.6" in line and "time step too large" in line
    assert not (out / "summary.json").exists()
