"""Helper for tests/test_mating_roll.py: the fast and the reference path with a sprung mating roll.

Run in-process (:func:`compare`) or under mpirun as a script, which prints the result as JSON on rank 0::

    mpirun -n 2 python tests/mating_roll_mpi.py

The state: coarse mesh, every-step Prony update (the reference path has no multi-rate), 146.1 rad/s and the
full load from t = 0, a mating roll of 800 kg on 4e8 N/m and 2e3 N s/m, WARMUP steps on the fast path so that
the roll has moved into the nip; from copies of that state each path runs HISTORY more steps, recorded each.
"""

import json
import sys

import numpy as np
from mpi4py import MPI

from fenics_barring import config, energy
from fenics_barring.solver import Cover, MaterialState, Solver

SPRUNG = ["mating_roll.support=spring", "mating_roll.mass=800", "mating_roll.stiffness=4e8",
          "mating_roll.damping=2e3"]
CASE_OVERRIDES = ["mesh.preset=coarse", "rotation.schedule=constant", "rotation.omega=146.1", "load.ramp_time=0.0",
                  "solver.prony_multirate=false", "output.interval=1e-9", "output.progress=false", *SPRUNG]
WARMUP, HISTORY = 300, 40


def copy_state(src: Solver, dst: Solver) -> None:
    """Make ``dst`` continue exactly from ``src``'s state (same cover), the mating roll's included."""
    dst.x[:], dst.v[:] = src.x, src.v
    dst.y, dst.ydot, dst.n, dst.theta_prev = src.y, src.ydot, src.n, src.theta_prev
    dst.mating.y, dst.mating.v, dst.nip_force = src.mating.y, src.mating.v, src.nip_force
    m = src.material
    dst.material = MaterialState(m.eps.copy(), m.h.copy(), m.v.copy())
    dst.work = energy.WorkAccumulators(**src.work.as_dict())
    dst.E0, dst.records = src.E0, []


def compare(comm=MPI.COMM_WORLD) -> dict:
    """The two paths' histories from one warmed-up state: core and mating-roll displacement, contact force,
    energies (full width), and the largest position difference relative to the largest displacement."""
    case = config.load_case("default", CASE_OVERRIDES)
    cover = Cover(case, comm)
    warm = Solver(case, comm, path="fast", cover=cover)
    for _ in range(WARMUP):
        warm.step()
    hist = {}
    solvers = {}
    for path in ("reference", "fast"):
        solvers[path] = s = Solver(case, comm, path=path, cover=cover)
        copy_state(warm, s)
        y_l = []
        for _ in range(HISTORY):
            s.step(record=True)
            y_l.append(s.mating.y)
        hist[path] = {"y": [r.y for r in s.records], "y_l": y_l,
                      "contact_force": [r.contact_force for r in s.records],
                      **{key: [r.energies[key] for r in s.records] for key in ("EE", "EKE", "EV", "EPW", "ETOT")}}
    ref, fast = solvers["reference"], solvers["fast"]
    diff = comm.allreduce(float(np.abs(ref.x - fast.x).max(initial=0.0)), op=MPI.MAX)
    scale = comm.allreduce(float(np.abs(ref.x - cover.X).max(initial=0.0)), op=MPI.MAX)
    return {"ranks": comm.size, "warm_y_l": warm.mating.y, "history": hist, "displacement_rel": diff / scale}


if __name__ == "__main__":
    result = compare()
    if MPI.COMM_WORLD.rank == 0:
        sys.stdout.write(json.dumps(result) + "\n")
