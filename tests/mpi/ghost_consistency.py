"""Run under mpirun: every ghost copy of a node stays bitwise equal to its owner during a rolling run.

Prints one JSON line on rank 0: the largest ghost-minus-owner difference of X, x and v.
"""

import json

import numpy as np
from dolfinx import la
from mpi4py import MPI
from petsc4py import PETSc

from fenics_barring.config import load_case
from fenics_barring.solver import Solver

comm = MPI.COMM_WORLD
solver = Solver(load_case("default", ["end_time=0.02", "load.ramp_time=0.01", "rotation.times=[0.0, 0.01]"]))
cv = solver.cover
n_owned = cv.spaces.n_owned
vec = la.create_petsc_vector(cv.spaces.V.dofmap.index_map, 2)


def ghost_minus_owner(a):
    with vec.localForm() as loc:
        loc.array[:] = a.ravel()
    vec.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
    with vec.localForm() as loc:
        d = np.abs(loc.array.reshape(-1, 2)[n_owned:] - a[n_owned:])
    return comm.allreduce(float(d.max()) if d.size else 0.0, op=MPI.MAX)


solver.run(0.02)
out = {"X": ghost_minus_owner(cv.X), "x": ghost_minus_owner(solver.x), "v": ghost_minus_owner(solver.v),
       "ghosts": comm.allreduce(cv.spaces.n_local - n_owned, op=MPI.SUM), "contact": solver.records[-1].n_contact}
if comm.rank == 0:
    print(json.dumps(out))
