"""Helper for tests/test_mesh.py: print the global mesh_stats of a mesh as JSON (rank 0).

Usage: mpirun -n N python tests/mpi_mesh_stats.py PRESET CACHE_DIR
"""
import json
import sys

from mpi4py import MPI

import numpy as np

from fenics_barring.mesh import INNER_EDGE, OUTER_SURFACE, PRESETS, load_mesh, mesh_stats, tagged_vertices

comm = MPI.COMM_WORLD
params = PRESETS[sys.argv[1]]
cm = load_mesh(params, comm, cache_dir=sys.argv[2])
stats = mesh_stats(cm)
# largest distance of this rank's tagged nodes (owned and ghost) from their circle
x = cm.mesh.geometry.x[:, :2]
err = max(float(np.abs(np.linalg.norm(x[tagged_vertices(cm, tag)], axis=1) - radius).max(initial=0.0))
          for tag, radius in ((INNER_EDGE, params.inner_radius), (OUTER_SURFACE, params.outer_radius)))
err = comm.allreduce(err, op=MPI.MAX)
if comm.rank == 0:
    print(json.dumps({**stats, "ranks": comm.size, "radius_error": err}))
