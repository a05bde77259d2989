"""Helper for tests/test_two_covered_rolls.py: a short rolling run of two covered rolls, its history.

Run in-process (:func:`history`) or under mpirun as a script, which prints the result as JSON on rank 0::

    mpirun -n 2 python tests/two_covers_mpi.py

The case: tests/test_two_covered_rolls.py's pair of identical rolls with the paper's cover, rolling at 100 rad/s
under 144 kN ramped over 2 ms, STEPS steps on the fast path, recorded every EVERY.
"""

import json
import sys

import numpy as np

from mpi4py import MPI

from fenics_barring import config
from fenics_barring.solver import Solver

QUIET = ["output.progress=false", "output.xdmf_interval=0", "output.profile_interval=0",
         "imperfection.cover_harmonics=[]"]
ROLL = ["geometry.outer_radius=0.1", "geometry.thickness=0.005", "core.total_mass=10", "core.stiffness=2e8",
        "core.damping=100", "mesh.preset=coarse", "mesh.sectors=64"]
MATE = ["mating_roll.radius=0.1", "mating_roll.inner_radius=0.095", "mating_roll.support=spring",
        "mating_roll.mass=10", "mating_roll.stiffness=2e8", "mating_roll.damping=100",
        "mating_roll.mesh.preset=coarse", "mating_roll.mesh.sectors=64"]
ROLLING = ["rotation.schedule=constant", "rotation.omega=100.0", "load.ramp_time=0.002", "load.force=144e3",
           "output.interval=1e-9", "solver.prony_multirate=false"]
STEPS, EVERY = 1000, 100


def nip_ranks(s: Solver) -> list[list[int]]:
    """The ranks that own nodes of each surface's nip region (the nodes within the search's reach of the other
    roll's centre)."""
    ranks = []
    for surface, x, centre, radius in ((s._surfaces[0], s.x, s.centre, s.pair.radius),
                                       (s._surfaces[1], s.pair.x + s.pair.rest_centre, np.array([0.0, s.y]),
                                        s.case.geometry.outer_radius)):
        q = x[surface.local] - centre
        near = surface.owned & (np.einsum("ij,ij->i", q, q) < (radius + s._nip_margin) ** 2)
        ranks.append([r for r, k in enumerate(s.comm.allgather(int(near.sum()))) if k > 0])
    return ranks


def history(comm=MPI.COMM_WORLD) -> dict:
    """Every EVERY steps: the cores' displacements (m), the upper cover's contact force (N), nodes in contact, the
    energies (J) and the nip's half-width on each surface (m)."""
    s = Solver(config.load_case("default", [*QUIET, *ROLL, *MATE, *ROLLING]), comm, path="fast")
    out = {"ranks": comm.size, "y": [], "y_l": [], "half_widths": [], "nip_ranks": [[], []]}
    for _ in range(STEPS):
        record = s.n % EVERY == 0
        s.step(record=record)
        if record:
            out["y_l"].append(s.pair.y)
            out["half_widths"].append([s.nip_sides[0][1], s.nip_sides[1][1]])
            out["nip_ranks"] = [sorted(set(a) | set(b)) for a, b in zip(out["nip_ranks"], nip_ranks(s))]
    for key in ("y", "contact_force", "n_contact"):
        out[key] = [getattr(r, key) for r in s.records]
    for key in ("EE", "EKE", "ECD", "EPW", "EW", "ETOT"):
        out[key] = [r.energies[key] for r in s.records]
    return out


if __name__ == "__main__":
    result = history()
    if MPI.COMM_WORLD.rank == 0:
        print(json.dumps(result))
    sys.exit(0)
