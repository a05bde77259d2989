"""Checkpoint and restart: the full state of a run in one HDF5 file, written atomically.

``checkpoint.h5`` in the run directory holds everything the time loop needs to continue
as if it had never stopped:

* per rank (group ``rank<r>``): lab positions ``x`` and half-step velocities ``v`` of the
  local nodes (m, m/s), the Prony state: for the fast path its structure-of-arrays store
  ``Z`` (strains, held stress, internal variables) with the multi-rate interval sums ``El``,
  ``Ei``, ``IL`` and the step counter ``k``; for the reference path ``eps``, ``h``, ``v_bulk``;
* per rank also the energy accumulators ``work`` (J/m, owned contributions) and the 8 step
  outputs ``out``; globally the core (``y`` m, ``ydot`` m/s), θ of the previous step (rad),
  the step counter and the reference energy E0 (J);
* the time series so far (group ``series``, the columns of ``timeseries.h5``);
* the output cursors (``extra``: a JSON attribute the caller fills, e.g. which XDMF and
  profile times were written), the case (JSON), the package version, the rank count.

The file is written by rank 0 from gathered arrays to a temporary name and renamed, so a
kill at any moment leaves either the previous or the new checkpoint. A restart needs the
same number of ranks: the mesh partition (angular sectors, :mod:`fenics_barring.mesh`) and
the local node and cell order are then the same, and the restarted run repeats the
uninterrupted one bit for bit.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import h5py
import numpy as np

from fenics_barring import __version__, energy
from fenics_barring.errors import InputError, on_root

#: file name of the checkpoint in a run directory
NAME = "checkpoint.h5"
#: layout version of the file
FORMAT = 1
#: the energy accumulators, per rank (each sums its owned contributions)
WORK = ("ECD", "EV", "EW_load", "EW_drive", "EPW")
#: case keys a restart may change: they do not alter the state's history
MAY_CHANGE = {("end_time",), ("output", "progress"), ("output", "checkpoint_interval")}


class CheckpointError(InputError):
    """A checkpoint that cannot be used; the message is one line naming the file and why."""


def _rank_arrays(solver) -> dict[str, np.ndarray]:
    """This rank's arrays; the Prony state once: the fast path's store Z (which holds ε, h, v) or the material's."""
    arrays = {"x": solver.x, "v": solver.v, "out": solver.out,
              "work": np.array([getattr(solver.work, key) for key in WORK])}
    force = solver.force
    if hasattr(force, "Z"):
        arrays.update(Z=force.Z, El=force.El, Ei=force.Ei, IL=force.IL, k=np.array(force._k))
    else:
        arrays.update(eps=solver.material.eps, h=solver.material.h, v_bulk=solver.material.v)
    return {key: np.ascontiguousarray(value) for key, value in arrays.items()}


def save(path: Path, solver, series: dict, extra: dict) -> None:
    """Write the checkpoint of ``solver`` (collective: every rank calls it).

    Args:
        path: the checkpoint file (written as ``.<name>.tmp`` then renamed).
        series: the time-series columns up to now (:func:`fenics_barring.solver.series`).
        extra: JSON-serialisable output cursors, returned by :func:`load`.

    Raises:
        OSError on every rank if rank 0 cannot write the file (the previous checkpoint is kept).
    """
    comm = solver.comm
    gathered = comm.gather(_rank_arrays(solver), root=0)
    on_root(comm, lambda: _write(Path(path), solver, gathered, series, extra), catch=OSError)


def _write(path: Path, solver, gathered: list, series: dict, extra: dict) -> None:
    """Rank 0's part of :func:`save`: the file from the gathered per-rank arrays, tmp then rename."""
    tmp = path.with_name(f".{path.name}.tmp")
    try:
        with h5py.File(tmp, "w") as h5:
            h5.attrs.update(format=FORMAT, version=__version__, ranks=len(gathered), n=solver.n, t=solver.t,
                            dt=solver.dt, theta_prev=solver.theta_prev, y=solver.y, ydot=solver.ydot,
                            E0=np.nan if solver.E0 is None else solver.E0, case=json.dumps(solver.case.to_dict()),
                            extra=json.dumps(extra))
            for r, arrays in enumerate(gathered):
                grp = h5.create_group(f"rank{r}")
                for key, value in arrays.items():
                    grp.create_dataset(key, data=value)
            grp = h5.create_group("series")
            for key, value in series.items():
                grp.create_dataset(key, data=np.asarray(value))
        os.replace(tmp, path)
    except OSError as err:
        tmp.unlink(missing_ok=True)
        raise OSError(f"cannot write the checkpoint {path}: {err.strerror or err} "
                      f"({getattr(err, 'filename', None) or tmp})") from None


def read_meta(path: Path) -> dict:
    """The checkpoint's scalar attributes (``case`` and ``extra`` decoded); raises CheckpointError if unusable."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no checkpoint (the run was not started with this version, or it "
                              "stopped before its first checkpoint)")
    try:
        with h5py.File(path, "r") as h5:
            meta = {key: h5.attrs[key] for key in h5.attrs}
            meta["groups"] = sorted(h5.keys())
        for key in ("case", "extra"):
            meta[key] = json.loads(meta[key])
        for key in ("format", "ranks", "n"):
            meta[key] = int(meta[key])
    except (OSError, KeyError, ValueError) as err:
        raise CheckpointError(f"{path}: the checkpoint is truncated or corrupt ({err}); delete it and use "
                              "--force to start over") from None
    if meta["format"] != FORMAT:
        raise CheckpointError(f"{path}: checkpoint format {meta['format']}, this version reads {FORMAT}")
    missing = {f"rank{r}" for r in range(meta["ranks"])} | {"series"}
    if not missing <= set(meta["groups"]):
        raise CheckpointError(f"{path}: the checkpoint is incomplete (missing {sorted(missing - set(meta['groups']))})")
    return meta


def case_difference(saved: dict, given: dict) -> str | None:
    """The first case value that differs between the checkpoint's and the given case, as a message, or None."""
    def walk(a, b, prefix=()):
        for key in sorted(set(a) | set(b)):
            here = (*prefix, key)
            if here in MAY_CHANGE:
                continue
            va, vb = a.get(key), b.get(key)
            if isinstance(va, dict) and isinstance(vb, dict):
                found = walk(va, vb, here)
                if found:
                    return found
            elif va != vb:
                return f"{'.'.join(here)} = {vb!r} but the checkpoint was written with {va!r}"
        return None
    return walk(saved, given)


def load(path: Path, solver, meta: dict) -> tuple[dict, dict]:
    """Restore ``solver`` from the checkpoint (collective); returns (time-series columns, extra).

    ``meta`` is :func:`read_meta` of the same file (read on rank 0 and broadcast). The solver
    must have been built for the same case on the same number of ranks.
    """
    comm = solver.comm
    if meta["ranks"] != comm.size:
        raise CheckpointError(f"{path}: written by {meta['ranks']} MPI ranks, this run has {comm.size}; restart "
                              f"with mpirun -n {meta['ranks']}")
    if abs(float(meta["dt"]) - solver.dt) > 0.0:
        raise CheckpointError(f"{path}: time step {meta['dt']:.6g} s in the checkpoint, {solver.dt:.6g} s now "
                              "(the stable-step estimate changed: a different mesh or material)")
    arrays, series = None, None
    try:
        with h5py.File(path, "r") as h5:
            grp = h5[f"rank{comm.rank}"]
            arrays = {key: grp[key][()] for key in grp}
            if comm.rank == 0:
                series = {key: h5["series"][key][()] for key in h5["series"]}
        error = None
    except (OSError, KeyError) as err:
        error = f"{path}: the checkpoint is truncated or corrupt ({err})"
    errors = [e for e in comm.allgather(error) if e]
    if errors:
        raise CheckpointError(errors[0])
    mine = _rank_arrays(solver)
    for key, value in mine.items():
        if key not in arrays or arrays[key].shape != value.shape:
            bad = f"{path}: rank {comm.rank} array {key!r} does not fit this model (another mesh or case)"
            break
    else:
        bad = None
    bad = [b for b in comm.allgather(bad) if b]
    if bad:
        raise CheckpointError(bad[0])

    solver.x[:] = arrays["x"]
    solver.v[:] = arrays["v"]
    solver.out[:] = arrays["out"]
    force = solver.force
    if hasattr(force, "Z"):
        force._adopt(solver.material)          # the material state becomes views of force.Z ...
        force.Z[:] = arrays["Z"]               # ... then the stored store, interval sums and counter
        force.El[:], force.Ei[:], force.IL[:] = arrays["El"], arrays["Ei"], arrays["IL"]
        force._k = int(arrays["k"])
    else:
        solver.material.eps[:] = arrays["eps"]
        solver.material.h[:] = arrays["h"]
        solver.material.v[:] = arrays["v_bulk"]
    solver.n = int(meta["n"])
    solver.theta_prev = float(meta["theta_prev"])
    solver.y, solver.ydot = float(meta["y"]), float(meta["ydot"])
    solver.E0 = None if np.isnan(meta["E0"]) else float(meta["E0"])
    solver.work = energy.WorkAccumulators(**dict(zip(WORK, arrays["work"].tolist())))
    series = comm.bcast(series, root=0)
    return series, meta["extra"]
