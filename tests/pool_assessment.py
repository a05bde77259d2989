"""The test run's one real assessment: ``assess`` on the paper cover at 150 rad/s alone, through an MPI pool world
(``mpirun -n 3 python -m mpi4py.futures``: rank 0 drives, ranks 1 and 2 are the pool), the whole job killed while a
run is under way, then the same command again to its end.

The resumed assessment is the one the end-to-end tests read (tests/test_assess.py), and what the kill left on disk
and the two jobs' logs are what tests/test_executor_mpi.py checks: one assessment, instead of one to check its files
and another to kill. ``sweep`` (:func:`fenics_barring.sweep.run_sweep`) and ``assess``
(:meth:`fenics_barring.assessment.runs.Batch.execute`) run their runs through the same two functions,
:func:`fenics_barring.sweep.make_executor` and :func:`fenics_barring.sweep.run_one`, so the kill and resume of
``assess`` tests the pool of both; tests/test_sweep.py runs the process pool.

The kill is the batch scheduler's: SIGTERM to every process of the job (mpirun, the three ranks, the runs the
workers started), the kill escalated to SIGKILL only after 30 s (Open MPI's ``odls_base_sigkill_timeout``, set to
SLURM's default KillWait; mpirun's own 1 s would kill a run while it writes its checkpoint).
"""

import dataclasses
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

from tests.blocks import stepping
from tests.conftest import MPI_ENV

#: the assessment without --end-time, --out and the executor: the paper cover over 150 rad/s alone, its own speed
#: (no band resonates there)
TINY = ["assess", "--case", "default", "--set", "imperfection.cover_harmonics=[]", "--set",
        "rotation.omega=[0.0, 150.0]", "--omega", "150"]
#: 45-ms explicit runs (a 25-ms fit window) on the round coarse mesh, the deciding speed checked on the medium mesh
#: and at half the step, two at a time in the pool
ARGV = [*TINY, "--end-time", "0.045", "--executor", "mpi", "--workers", "2"]
#: the run at the case's own speed (150 rad/s, the range) runs alone first; its half-step check, run beside its
#: medium-mesh check, is the one killed
FIRST, KILLED = "coarse-omega-150.00", "coarse-omega-150.00-half"


@dataclasses.dataclass
class PoolAssessment:
    """What :func:`killed_and_resumed` saw: the output directory; after the kill, whether the job's processes were
    all gone within the grace time, the files of the first and the killed run and the killed run's log; after the
    resumed job, its exit status, log and whether its processes were gone."""

    out: Path
    emptied_on_sigterm: bool
    after_kill: set
    first_stamps: dict
    killed_log: str
    returncode: int
    second_log: str
    emptied_after_exit: bool

    @property
    def assessment(self) -> dict:
        return json.loads((self.out / "assessment.json").read_text())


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


def killed_and_resumed(root: Path) -> PoolAssessment:
    """Run :data:`ARGV` into ``root``/a through the pool world, SIGTERM the job once the first run has finished and
    the killed one is stepping, then run the same command again to its end."""
    out = root / "a"
    cmd = [shutil.which("mpirun"), "-n", "3", "--oversubscribe", sys.executable, "-m", "mpi4py.futures",
           "-m", "fenics_barring", *ARGV, "--out", str(out)]
    env = {**os.environ, **MPI_ENV, "OMPI_MCA_odls_base_sigkill_timeout": "30"}
    first_log = root / "first.log"
    with open(first_log, "w") as fh:
        proc = subprocess.Popen(cmd, env=env, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        t0 = time.time()
        while not ((out / "runs" / FIRST / "summary.json").exists() and stepping(out / "runs" / KILLED)):
            assert proc.poll() is None, first_log.read_text()[-2000:]
            assert time.time() - t0 < 600, "the pool never reached the second run"
            time.sleep(0.2)
        time.sleep(2.0)                                          # well into the loop, its SIGTERM handler set
        emptied = signal_session(proc.pid, signal.SIGTERM, 120)
    finally:
        signal_session(proc.pid, signal.SIGKILL, 30)
        proc.wait(timeout=30)
    killed = out / "runs" / KILLED
    after_kill = {str(p.relative_to(out)) for p in [out / "assessment.json", killed / "summary.json",
                                                   killed / "checkpoint.h5"] if p.exists()}
    killed_log = (killed / "run.log").read_text() if (killed / "run.log").exists() else ""
    stamps = {p.name: p.stat().st_mtime_ns for p in (out / "runs" / FIRST).iterdir()}

    second_log = root / "second.log"
    with open(second_log, "w") as fh:
        proc = subprocess.Popen(cmd, env=env, stdout=fh, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        returncode = proc.wait(timeout=900)
        emptied_after = signal_session(proc.pid, 0, 30)
    finally:
        signal_session(proc.pid, signal.SIGKILL, 30)
        proc.wait(timeout=30)
    return PoolAssessment(out, emptied, after_kill, stamps, killed_log, returncode, second_log.read_text(),
                          emptied_after)
