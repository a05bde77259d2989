"""``--executor mpi`` under ``mpirun -n 3 python -m mpi4py.futures``: rank 0 drives, ranks 1 and 2 are the pool;
the whole job killed while a run is under way, then the same command again.

One test covers both commands: ``sweep`` (:func:`fenics_barring.sweep.run_sweep`) and ``assess``
(:meth:`fenics_barring.assessment.runs.Batch.execute`) run their runs through the same two functions,
:func:`fenics_barring.sweep.make_executor` (the MPIPoolExecutor) and :func:`fenics_barring.sweep.run_one` (skip a
finished run, continue an interrupted one, start the others), so a kill and resume of ``assess`` tests the pool
of both. ``assess`` is the one to test: its driver imports PETSc (the predictor's nip), which hung a pool world
before PETSc was initialised on COMM_SELF (``cli._petsc_on_this_rank_only``).

The kill is the batch scheduler's: SIGTERM to every process of the job (mpirun, the three ranks, the runs the
workers started), the kill escalated to SIGKILL only after 30 s (Open MPI's ``odls_base_sigkill_timeout``, set to
SLURM's default KillWait; mpirun's own 1 s would kill a run while it writes its checkpoint).

Not marked ``mpi``: the pool's ranks do not step a model together (each explicit run is a process of its own), so
the test runs beside the test run's background work instead of alone (tests/conftest.py).
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from fenics_barring.assessment import runs
from fenics_barring.io import read_time_series
from tests.blocks import stepping
from tests.conftest import MPI_ENV

ARGV = ["assess", "--case", "default", "--set", "imperfection.cover_harmonics=[]", "--set",
        "rotation.omega=[0.0, 150.0]", "--omega", "150", "--end-time", "0.045", "--executor", "mpi", "--workers", "2"]
#: the run at the case's own speed (150 rad/s, the range) runs alone first; its half-step check, run beside its
#: medium-mesh check, is the one killed
FIRST, KILLED = "coarse-omega-150.00", "coarse-omega-150.00-half"


def session_pids(sid: int) -> list[int]:
    """The live (not zombie) processes of session ``sid`` (Linux /proc)."""
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        state, _ppid, _pgrp, session = stat[stat.rindex(")") + 2:].split()[:4]
        if int(session) == sid and state != "Z":
            pids.append(int(d.name))
    return pids


def signal_session(sid: int, signum: int, timeout: float) -> bool:
    """Send ``signum`` to every process of session ``sid`` (again to any that appears) until none is left;
    whether it emptied within ``timeout`` s."""
    seen, t0 = set(), time.time()
    while time.time() - t0 < timeout:
        pids = session_pids(sid)
        if not pids:
            return True
        for pid in set(pids) - seen:
            try:
                os.kill(pid, signum)
            except ProcessLookupError:
                pass
        seen.update(pids)
        time.sleep(0.2)
    return False


@pytest.mark.slow
def test_assess_through_a_pool_world_killed_and_resumed(tmp_path):
    out = tmp_path / "a"
    cmd = [shutil.which("mpirun"), "-n", "3", "--oversubscribe", sys.executable, "-m", "mpi4py.futures",
           "-m", "fenics_barring", *ARGV, "--out", str(out)]
    env = {**os.environ, **MPI_ENV, "OMPI_MCA_odls_base_sigkill_timeout": "30"}
    first_log = tmp_path / "first.log"
    with open(first_log, "w") as fh:
        proc = subprocess.Popen(cmd, env=env, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        t0 = time.time()
        while not ((out / "runs" / FIRST / "summary.json").exists() and stepping(out / "runs" / KILLED)):
            assert proc.poll() is None, first_log.read_text()[-2000:]
            assert time.time() - t0 < 600, "the pool never reached the second run"
            time.sleep(0.2)
        time.sleep(2.0)                                          # well into the loop, its SIGTERM handler set
        # the job is gone within the grace time: no rank, no run of a worker left behind (an orphan would go on)
        assert signal_session(proc.pid, signal.SIGTERM, 120), "processes of the killed job are still running"
    finally:
        signal_session(proc.pid, signal.SIGKILL, 30)
        proc.wait(timeout=30)
    killed = out / "runs" / KILLED
    assert not (out / "assessment.json").exists() and not (killed / "summary.json").exists()
    assert (killed / "checkpoint.h5").exists() and "interrupted by SIGTERM" in (killed / "run.log").read_text()
    before = {p: p.stat().st_mtime_ns for p in (out / "runs" / FIRST).iterdir()}

    with open(tmp_path / "second.log", "w") as fh:
        proc = subprocess.Popen(cmd, env=env, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        assert proc.wait(timeout=900) == 0, (tmp_path / "second.log").read_text()[-3000:]
        assert signal_session(proc.pid, 0, 30), "processes of the finished job are still running"
    finally:
        signal_session(proc.pid, signal.SIGKILL, 30)
        proc.wait(timeout=30)
    log = (tmp_path / "second.log").read_text()
    # rank 0 alone logs, once; the finished run is skipped and left as it was, the killed one continues
    assert log.count("verdict:") == 1 and f"{FIRST}: done (already finished)" in log
    assert {p: p.stat().st_mtime_ns for p in (out / "runs" / FIRST).iterdir()} == before
    assert "restarted from" in (killed / "run.log").read_text()
    cols = read_time_series(killed / "timeseries.h5")
    dt = np.diff(cols["t"])                                      # resumed without a gap or a repeat, to the end
    np.testing.assert_allclose(dt, dt[0], rtol=1e-9)
    assert dt[0] == pytest.approx(1e-4, rel=0.01)                # output.interval apart
    assert cols["t"][-1] == pytest.approx(0.045, abs=1e-4)

    # the assessment is what its runs measured: every rate read again from its run's own record
    a = json.loads((out / "assessment.json").read_text())
    assert [r["omega"] for r in a["speeds"]] == [150.0]
    for r in a["speeds"]:
        base = f"coarse-omega-{r['omega']:.2f}"
        assert r["sigma_coarse"] == runs.growth(out / "runs" / base)["sigma"]
        for key, d in (("sigma_half_dt", f"{base}-half"), ("sigma_fine", f"medium-omega-{r['omega']:.2f}")):
            if r[key] is not None:
                assert r[key] == runs.growth(out / "runs" / d)["sigma"]
    # the kicked paper cover off every band decays, its core vibration near the predictor's nipped frequency
    assert all(r["class"] == "decays" for r in a["speeds"])
    assert a["explicit_frequency_hz"] == pytest.approx(a["predictor"]["natural_frequency_hz"], rel=0.04)
