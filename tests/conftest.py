"""Shared test helpers."""

import os
import shutil
import subprocess
import sys

import pytest

#: Environment for mpirun: Open MPI refuses root without these and, for 8 ranks on
#: 2 cores, needs oversubscription allowed.
MPI_ENV = {
    "OMPI_ALLOW_RUN_AS_ROOT": "1",
    "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
    "OMPI_MCA_rmaps_base_oversubscribe": "1",
}


@pytest.fixture
def run_cli(tmp_path):
    """``run_cli(args, nranks=None, cwd=None, timeout=600)``: run ``python -m fenics_barring *args``.

    Runs in ``cwd`` (default: the test's ``tmp_path``), under ``mpirun -n nranks`` if
    ``nranks`` is given (skipping the test when mpirun is missing), and returns the
    :class:`subprocess.CompletedProcess` with text ``stdout`` and ``stderr``.
    """

    def run(args, nranks=None, cwd=None, timeout=600):
        command = [sys.executable, "-m", "fenics_barring", *map(str, args)]
        env = dict(os.environ)
        if nranks is not None:
            mpirun = shutil.which("mpirun")
            if mpirun is None:
                pytest.skip("mpirun not found")
            command = [mpirun, "-n", str(nranks), *command]
            env.update(MPI_ENV)
        return subprocess.run(command, cwd=cwd or tmp_path, env=env, capture_output=True, text=True,
                              timeout=timeout)

    return run
