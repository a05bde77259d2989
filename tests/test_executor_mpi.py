"""``--executor mpi``: the test run's one real assessment (tests/pool_assessment.py) ran through an MPI pool world
(``mpirun -n 3 python -m mpi4py.futures``), was killed while a run was under way and was run again to its end: the
kill leaves no process behind and a checkpoint of the run it interrupted, the second job skips the finished run and
continues the killed one without a gap, and the assessment is what its runs measured.

``assess`` is the one to test: its driver imports PETSc (the predictor's nip), which hung a pool world before PETSc
was initialised on COMM_SELF (``cli._petsc_on_this_rank_only``).

Not marked ``mpi``: the pool's ranks do not step a model together (each explicit run is a process of its own), so
the test runs beside the test run's background work instead of alone (tests/conftest.py).
"""

import numpy as np
import pytest

from fenics_barring.assessment import runs
from fenics_barring.io import read_time_series
from tests.pool_assessment import FIRST, KILLED


@pytest.mark.slow
def test_assess_through_a_pool_world_killed_and_resumed(tiny_assessment):
    pool = tiny_assessment
    out = pool.out
    # the job is gone within the grace time: no rank, no run of a worker left behind (an orphan would go on)
    assert pool.emptied_on_sigterm, "processes of the killed job are still running"
    killed = out / "runs" / KILLED
    assert pool.after_kill == {f"runs/{KILLED}/checkpoint.h5"}     # no assessment, no summary of the killed run
    assert "interrupted by SIGTERM" in pool.killed_log

    assert pool.returncode == 0, pool.second_log[-3000:]
    assert pool.emptied_after_exit, "processes of the finished job are still running"
    log = pool.second_log
    # rank 0 alone logs, once; the finished run is skipped and left as it was, the killed one continues
    assert log.count("verdict:") == 1 and f"{FIRST}: done (already finished)" in log
    assert {p.name: p.stat().st_mtime_ns for p in (out / "runs" / FIRST).iterdir()} == pool.first_stamps
    assert "restarted from" in (killed / "run.log").read_text()
    cols = read_time_series(killed / "timeseries.h5")
    dt = np.diff(cols["t"])                                      # resumed without a gap or a repeat, to the end
    np.testing.assert_allclose(dt, dt[0], rtol=1e-9)
    assert dt[0] == pytest.approx(1e-4, rel=0.01)                # output.interval apart
    assert cols["t"][-1] == pytest.approx(0.045, abs=1e-4)

    # the assessment is what its runs measured: every rate read again from its run's own record
    a = pool.assessment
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
