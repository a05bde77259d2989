"""Compile the time loop's kernels for one group shape of the Prony terms, once, before the tests that use it.

numba compiles :func:`fenics_barring.kernels.cover_step` (and the cell loops under it) once per type signature, and
the signature holds the number of Prony terms advanced in the force pass (:class:`~fenics_barring.solver.FastForce`:
the every-step and the short-interval groups, tuples). The suite steps four such shapes: the paper's cover with
multi-rate (2 every-step terms), without it (10), a cover of one every-step term (an elastic cover's no-op term, the
over-viscous test cover, the medium mesh at half the step) and demo 05's fitted cover (3); two covered rolls add the
kernels of their common nip (:mod:`fenics_barring.kernels.surfaces`). Each costs about a minute of one core to
compile, and on a fresh clone every process that reaches a shape before the first has written numba's cache (both
ranks of a test under mpirun, for one) compiles it again. tests/conftest.py therefore runs this module for the
every-term shape (on two covered rolls: with their common nip's kernels), the one-term shape and the two covers in
the paper's multi-rate shape, one process each: the first two beside the first test (one process, which compiles
the paper's multi-rate shape: it checks numba's compile paths), the third, which then only loads kernels, after it;
all before the tests under mpirun, which then load every kernel from the cache.

``python -m tests.prewarm NAME`` (from the repository's root): the case ``SHAPES[NAME]`` stepped a few steps on the
coarse mesh, one rank, records included (the energy kernels)."""

import sys

from tests.two_covers_mpi import MATE, QUIET, ROLL, ROLLING

#: the shapes prewarmed: name -> overrides of the ``default`` case
SHAPES = {
    # two covered rolls with the paper's cover updated every step: the every-term kernels and the two covers' nip
    "every-term": [*QUIET, *ROLL, *MATE, *ROLLING],
    "one-term": ["material.g=[]", "material.k=[]", "material.tau=[]", "solver.stiffness_damping=5e-8"],
    # the paper's multi-rate shape, which the first test compiles, on two covered rolls: loaded from the cache
    "two-covers": [*QUIET, *ROLL, *MATE, *(s for s in ROLLING if not s.startswith("solver.prony_multirate"))],
}
#: the shapes compiled beside the first test: those that share none of its kernels' shapes
BESIDE_FIRST = ("every-term", "one-term")
COARSE = ["mesh.preset=coarse", "output.progress=false"]


def prewarm(name: str, steps: int = 3) -> None:
    """Step the case ``SHAPES[name]`` ``steps`` steps, each recorded: every kernel its time loop calls is compiled
    (or loaded from numba's cache)."""
    from mpi4py import MPI

    from fenics_barring import config
    from fenics_barring.solver import Solver

    solver = Solver(config.load_case("default", [*COARSE, *SHAPES[name]]), MPI.COMM_SELF)
    for _ in range(steps):
        solver.step(record=True)


if __name__ == "__main__":
    prewarm(sys.argv[1])
