"""Helper for tests/test_fast_path.py: the fast path against the reference path in a rolling state.

Run in-process (:func:`compare`) or under mpirun as a script, which prints the result as JSON
on rank 0::

    mpirun -n 2 python tests/fast_path_mpi.py

The state: coarse mesh, all 10 Prony terms (every-step update: the reference path has no
multi-rate), the barring speed from t = 0, the full load from t = 0 so that the core moves
into the nip, WARMUP steps with the reference path. From copies of that state the two paths
evaluate the internal force once, then each runs HISTORY more steps.
"""

import json
import math
import sys

import numpy as np
from mpi4py import MPI

from fenics_barring import config, energy, kernels
from fenics_barring.solver import Cover, MaterialState, Solver

CASE_OVERRIDES = ["mesh.preset=coarse", "rotation.schedule=constant", "rotation.omega=146.1", "load.ramp_time=0.0",
                  "solver.prony_multirate=false", "output.interval=1e-9", "output.progress=false"]
WARMUP, HISTORY = 300, 100


def copy_state(src: Solver, dst: Solver) -> None:
    """Make ``dst`` continue exactly from ``src``'s state (same cover)."""
    dst.x[:], dst.v[:] = src.x, src.v
    dst.y, dst.ydot, dst.n, dst.theta_prev = src.y, src.ydot, src.n, src.theta_prev
    m = src.material
    dst.material = MaterialState(m.eps.copy(), m.h.copy(), m.v.copy())
    dst.work = energy.WorkAccumulators(**src.work.as_dict())
    dst.E0, dst.records = src.E0, []


def global_rel(comm, diff: float, scale: float) -> float:
    return comm.allreduce(diff, op=MPI.MAX) / comm.allreduce(scale, op=MPI.MAX)


def compare(comm=MPI.COMM_WORLD) -> dict:
    case = config.load_case("default", CASE_OVERRIDES)
    cover = Cover(case, comm)
    warm = Solver(case, comm, path="reference", cover=cover)
    for _ in range(WARMUP):
        warm.step()
    solvers = {}
    for path in ("reference", "fast"):
        solvers[path] = s = Solver(case, comm, path=path, cover=cover)
        copy_state(warm, s)
    # one force evaluation from the same state (it advances the Prony terms by dt)
    th = warm.theta(warm.t)
    u = np.zeros_like(warm.x)
    kernels.body_displacement(warm.x, cover.X, math.cos(th), math.sin(th), u)
    forces = {}
    for path, s in solvers.items():
        state = MaterialState(warm.material.eps.copy(), warm.material.h.copy(), warm.material.v.copy())
        f, diss = s.force(u.ravel(), state, s.dt)
        forces[path] = (f.copy(), comm.allreduce(diss, op=MPI.SUM), state.h.copy())
    (f_ref, d_ref, h_ref), (f_fast, d_fast, h_fast) = forces["reference"], forces["fast"]
    n_contact = comm.allreduce(int(warm.out[3]), op=MPI.SUM)
    h_scale = comm.allreduce(float(np.abs(h_ref).max(initial=0.0)), op=MPI.MAX)
    # HISTORY more steps, recorded every step
    for s in solvers.values():
        for _ in range(HISTORY):
            s.step(record=True)
    hist = {path: {"y": [r.y for r in s.records], "contact_force": [r.contact_force for r in s.records],
                   "n_contact": [r.n_contact for r in s.records],
                   "ETOT": [r.energies["ETOT"] for r in s.records], "EE": [r.energies["EE"] for r in s.records]}
            for path, s in solvers.items()}
    ref, fast = solvers["reference"], solvers["fast"]
    pos = global_rel(comm, float(np.abs(ref.x - fast.x).max(initial=0.0)),
                     float(np.abs(ref.x - cover.X).max(initial=0.0)))
    return {
        "ranks": comm.size, "dt": cover.dt, "n_contact": n_contact, "theta": th,
        "force_rel": global_rel(comm, float(np.abs(f_fast - f_ref).max(initial=0.0)),
                                float(np.abs(f_ref).max(initial=0.0))),
        "diss_ref": d_ref, "diss_fast": d_fast,
        "h_rel": comm.allreduce(float(np.abs(h_fast - h_ref).max(initial=0.0)), op=MPI.MAX) / h_scale,
        "h_scale": h_scale,
        "displacement_rel": pos,
        "history": hist,
    }


if __name__ == "__main__":
    result = compare()
    if MPI.COMM_WORLD.rank == 0:
        sys.stdout.write(json.dumps(result) + "\n")
