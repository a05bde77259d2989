"""Checkpoint and restart: the full state of a run in one HDF5 file, written atomically.

``checkpoint.h5`` in the run directory holds everything the time loop needs to continue
as if it had never stopped:

* per rank (group ``rank<r>``): lab positions ``x`` and half-step velocities ``v`` of the
  local nodes (m, m/s), the Prony state: for the fast path its structure-of-arrays store
  ``Z`` (strains, held stress, internal variables) with the multi-rate interval sums ``El``,
  ``Ei``, ``IL`` and the step counter ``k``; for the reference path ``eps``, ``h``, ``v_bulk``
  and, with a rate kinematics, ``Hp`` and ``frame`` (the fast path keeps those in ``Z``);
* per rank also the energy accumulators ``work`` (J/m, owned contributions) and the 8 step
  outputs ``out``; globally the core (``y`` m, ``ydot`` m/s), θ of the previous step (rad),
  the step counter and the reference energy E0 (J); with a sprung mating roll also its state
  (``y_l`` m, ``v_l`` m/s) and the contact resultant its next step reacts to (``nip_force``, N/m);
* per rank the partition keys: ``node_key``, the input index of each local node
  (``mesh.geometry.input_global_indices``: the node's row in the gmsh model, the same on
  any rank count), ``cell_key``, the input index of each owned cell in DG0 order
  (``mesh.topology.original_cell_index``), and the attribute ``n_owned``;
* with a covered mating roll (two covers in contact), the same per-rank arrays of its cover (``x``, ``v`` about its
  centre at rest, its Prony state, ``out``; no ``work``: the accumulators are the run's) with their own partition
  keys in groups ``mating_rank<r>``; its core's ``y_l``, ``v_l`` are the attributes of a sprung mating roll above;
  a restart on another rank count redistributes each body by its own keys;
* the time series so far (group ``series``, the columns of ``timeseries.h5``);
* the output cursors (``extra``: a JSON attribute the caller fills, e.g. which XDMF and
  profile times were written), the case (JSON), the package version, the rank count.

The file is written by rank 0 from gathered arrays to a temporary name and renamed, so a
kill at any moment leaves either the previous or the new checkpoint.

This module reads and writes the file; whether and how a run continues from it (which case,
which directory, a branch) is decided in :mod:`fenics_barring.restart`.

A restart on the **same number of ranks** (and the same partition keys) reads each rank's
group as it was written: the restarted run repeats the uninterrupted one bit for bit.

A restart on **another number of ranks** (or with a partition that moved) redistributes by
the keys: rank 0 reads every group, puts each array back in input order (node arrays from
their owners' rows, per-cell arrays along their cell axis) and sends each rank the rows of
its local nodes (ghosts get their owners' values) and the columns of its owned cells. The
restored state is the written one bit for bit except the energy accumulators, which are per
rank: their totals (summed in rank order, one rounding) go to rank 0 and the other ranks
start from 0. The history after the restart agrees with the uninterrupted run to round-off,
not bit for bit: the order of the sums over nodes shared between ranks (force assembly, the
lumped mass, the reductions of the tied-node force and the energies) follows the partition,
just as an uninterrupted run on that rank count differs from one on the original count.

Which array is which (:func:`_layout`): ``x``, ``v`` are per node (n_local, 2); the
reference path's ``eps``, ``h``, ``v_bulk``, ``Hp``, ``frame``, ``visc`` per cell along their first axis; ``work`` is
summed, ``out`` (rewritten by every step) zeroed; any other array whose last axis has the
length n_cells on every written rank is per cell along that axis (the fast path's state,
:data:`FORCE_STATE` or the force's ``checkpoint_arrays``), and the rest (``k``) are global
and must be equal on every written rank.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

import h5py
import numpy as np
from mpi4py import MPI

from fenics_barring import __version__, energy, kinematics
from fenics_barring.errors import InputError, on_root

log = logging.getLogger("fenics_barring")

#: file name of the checkpoint in a run directory
NAME = "checkpoint.h5"
#: layout version of the file written (2: with the partition keys)
FORMAT = 2
#: layout versions read (1: no keys, restarts on the writing rank count only)
READS = (1, 2)
#: the energy accumulators, per rank (each sums its owned contributions)
WORK = ("ECD", "EV", "EW_load", "EW_drive", "EPW")
#: the fast path's state arrays (FastForce attributes), unless the force lists its own in ``checkpoint_arrays``
FORCE_STATE = ("Z", "El", "Ei", "IL")
#: per-node arrays (n_local, ...): the owners' rows are kept, ghosts get them on restart
NODE_ARRAYS = ("x", "v")
#: per-cell arrays with the cells on the first axis (the reference path's MaterialState; Hp, frame: rate forms only;
#: visc: with numerical damping only)
CELL_FIRST = ("eps", "h", "v_bulk", "Hp", "frame", "visc")
#: per-rank arrays summed over the ranks (their totals go to rank 0 on another rank count)
SUMMED = ("work",)
#: per-rank arrays that the next step rewrites before reading them (zeroed on another rank count)
TRANSIENT = ("out",)
#: the prefix of the upper cover's per-rank groups (``rank<r>``) and of a covered mating roll's (``mating_rank<r>``)
GROUP, MATING_GROUP = "rank", "mating_rank"


class CheckpointError(InputError):
    """A checkpoint that cannot be used; the message is one line naming the file and why."""


def force_state_names(force) -> tuple[str, ...]:
    """The fast-path force's attributes saved in the checkpoint (``force.checkpoint_arrays`` or FORCE_STATE)."""
    return tuple(getattr(force, "checkpoint_arrays", FORCE_STATE))


def bodies(solver) -> list[tuple[str, object]]:
    """The bodies whose state a checkpoint holds, each with the prefix of its per-rank groups: the upper cover
    (the solver itself, groups ``rank<r>``) and a covered mating roll (``solver.pair``, groups ``mating_rank<r>``)."""
    return [(GROUP, solver)] + ([(MATING_GROUP, solver.pair)] if solver.pair is not None else [])


def _rank_arrays(body, work=None) -> dict[str, np.ndarray]:
    """This rank's arrays of one body (the solver's upper cover or its covered mating roll: ``x``, ``v``, ``out``,
    ``force``, ``material``, ``cover``) and the energy accumulators ``work`` (the solver's, with the upper cover's
    arrays); the Prony state once: the fast path's store Z (which holds ε, h, v) or the material's."""
    arrays = {"x": body.x, "v": body.v, "out": body.out}
    if work is not None:
        arrays["work"] = np.array([getattr(work, key) for key in WORK])
    force = body.force
    if hasattr(force, "Z"):
        arrays.update({name: getattr(force, name) for name in force_state_names(force)}, k=np.array(force._k))
    else:
        arrays.update(eps=body.material.eps, h=body.material.h, v_bulk=body.material.v)
        if kinematics.is_rate(body.cover.kinematics):
            arrays.update(Hp=body.material.Hp, frame=body.material.frame)
        if body.cover.damped:
            arrays.update(visc=body.material.visc)
    return {key: np.ascontiguousarray(value) for key, value in arrays.items()}


def _all_rank_arrays(solver) -> list[dict[str, np.ndarray]]:
    """:func:`_rank_arrays` of every body of :func:`bodies`, the work with the upper cover's."""
    return [_rank_arrays(body, solver.work if k == 0 else None) for k, (_, body) in enumerate(bodies(solver))]


def partition_keys(solver) -> tuple[np.ndarray, np.ndarray, int]:
    """(node_key (n_local,), cell_key (n_cells,), n_owned): input indices of this rank's nodes and owned cells of
    ``solver.cover`` (a solver's upper cover, or a covered mating roll's: anything with a ``cover``).

    A node (a block of the P1 space V) is matched to its geometry node through the cells:
    V's and the geometry's cell dofmaps list a P1 triangle's vertices in the same order. The
    owned cells are in DG0 dof order, the order of the per-cell state.
    """
    sp = solver.cover.spaces
    msh = sp.mesh
    vdofs = np.asarray(sp.V.dofmap.list.array, dtype=np.int64)
    gdofs = np.asarray(msh.geometry.dofmap.array, dtype=np.int64)
    if vdofs.shape != gdofs.shape:
        raise CheckpointError("the node keys need a P1 space on the P1 geometry")
    node_geo = np.full(sp.n_local, -1, dtype=np.int64)
    node_geo[vdofs] = gdofs
    wdofs = np.asarray(sp.W.dofmap.list.array, dtype=np.int64)
    cell_of_dof = np.full(sp.n_cells, -1, dtype=np.int64)
    own = wdofs < sp.n_cells
    cell_of_dof[wdofs[own]] = np.flatnonzero(own)
    if (node_geo < 0).any() or (cell_of_dof < 0).any():
        raise CheckpointError("a node or cell of this rank is in no local cell's dofmap")
    node_key = np.asarray(msh.geometry.input_global_indices, dtype=np.int64)[node_geo]
    cell_key = np.asarray(msh.topology.original_cell_index, dtype=np.int64)[cell_of_dof]
    return node_key, cell_key, int(sp.n_owned)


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
    mine = [(arrays, partition_keys(body)) for arrays, (_, body) in zip(_all_rank_arrays(solver), bodies(solver))]
    gathered = comm.gather(mine, root=0)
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
            if solver.mating is not None:
                h5.attrs.update(y_l=solver.mating.y, v_l=solver.mating.v, nip_force=solver.nip_force)
            prefixes = [prefix for prefix, _ in bodies(solver)]
            for r, parts in enumerate(gathered):
                for prefix, (arrays, (node_key, cell_key, n_owned)) in zip(prefixes, parts):
                    grp = h5.create_group(f"{prefix}{r}")
                    for key, value in arrays.items():
                        grp.create_dataset(key, data=value)
                    grp.create_dataset("node_key", data=node_key)
                    grp.create_dataset("cell_key", data=cell_key)
                    grp.attrs["n_owned"] = n_owned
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
    if meta["format"] not in READS:
        raise CheckpointError(f"{path}: checkpoint format {meta['format']}, this version reads "
                              f"{', '.join(map(str, READS))}")
    prefixes = (GROUP, MATING_GROUP) if f"{MATING_GROUP}0" in meta["groups"] else (GROUP,)
    missing = {f"{prefix}{r}" for prefix in prefixes for r in range(meta["ranks"])} | {"series"}
    if not missing <= set(meta["groups"]):
        raise CheckpointError(f"{path}: the checkpoint is incomplete (missing {sorted(missing - set(meta['groups']))})")
    return meta


def check_rank_count(path: Path, meta: dict, size: int) -> None:
    """Raise CheckpointError if the checkpoint cannot be read on ``size`` ranks (format 1 on another rank count)."""
    if meta["ranks"] != size and meta["format"] < 2:
        raise CheckpointError(f"{path}: written by {meta['ranks']} MPI ranks in format 1 (no partition keys), "
                              f"this run has {size}; restart with mpirun -n {meta['ranks']}")


def _raise_any(comm, error: str | None) -> None:
    """Collective: raise CheckpointError on every rank with the first rank's message, if any rank has one."""
    errors = [e for e in comm.allgather(error) if e]
    if errors:
        raise CheckpointError(errors[0])


def load(path: Path, solver, meta: dict) -> tuple[dict, dict]:
    """Restore ``solver`` from the checkpoint (collective); returns (time-series columns, extra).

    ``meta`` is :func:`read_meta` of the same file (read on rank 0 and broadcast). The solver
    must have been built for the same case (and so the same mesh and time step). On the
    writing rank count with the same partition each rank reads its own groups (bit for bit);
    otherwise the state of each body (:func:`bodies`) is redistributed by its partition keys
    (:func:`_redistribute`).
    """
    comm = solver.comm
    if abs(float(meta["dt"]) - solver.dt) > 0.0:
        raise CheckpointError(f"{path}: time step {meta['dt']:.6g} s in the checkpoint, {solver.dt:.6g} s now "
                              "(the stable-step estimate changed: a different mesh or material)")
    prefixes = [prefix for prefix, _ in bodies(solver)]
    if (f"{MATING_GROUP}0" in meta["groups"]) != (solver.pair is not None):
        raise CheckpointError(f"{path}: the checkpoint holds {'two covers' if solver.pair is None else 'one cover'}, "
                              "this model another number")
    keys = [partition_keys(body) for _, body in bodies(solver)]
    has_keys = meta["format"] >= 2
    parts, series, error = None, None, None
    if meta["ranks"] == comm.size:
        try:
            with h5py.File(path, "r") as h5:
                parts = [{key: h5[f"{prefix}{comm.rank}"][key][()] for key in h5[f"{prefix}{comm.rank}"]}
                         for prefix in prefixes]
                if comm.rank == 0:
                    series = {key: h5["series"][key][()] for key in h5["series"]}
        except (OSError, KeyError) as err:
            error = f"{path}: the checkpoint is truncated or corrupt ({err})"
        _raise_any(comm, error)
        same = True
        for arrays, (node_key, cell_key, _) in zip(parts, keys):
            written = arrays.pop("node_key", None), arrays.pop("cell_key", None)
            same = same and (not has_keys or (np.array_equal(written[0], node_key)
                                              and np.array_equal(written[1], cell_key)))
        exact = comm.allreduce(bool(same), op=MPI.LAND)
    else:
        check_rank_count(path, meta, comm.size)
        exact = False
    if not exact:
        if meta["ranks"] == comm.size:
            log.warning("%s: the mesh partition differs from the checkpoint's; the state is redistributed and the "
                        "run continues to round-off", path)
        else:
            log.info("%s: written on %d ranks, restarting on %d: the state is redistributed by node and cell and "
                     "the run continues to round-off (not bit for bit)", path, meta["ranks"], comm.size)
        parts = []
        for prefix, (node_key, cell_key, _) in zip(prefixes, keys):
            arrays, body_series = _redistribute(path, comm, meta["ranks"], node_key, cell_key, prefix)
            parts.append(arrays)
            series = body_series if series is None else series
    bad = None
    for (prefix, _), arrays, mine in zip(bodies(solver), parts, _all_rank_arrays(solver)):
        for key, value in mine.items():
            if key not in arrays or arrays[key].shape != value.shape:
                bad = (f"{path}: rank {comm.rank} array {prefix}/{key!r} does not fit this model (another mesh or "
                       "case)")
                break
    _raise_any(comm, bad)
    _restore(solver, parts, meta)
    series = comm.bcast(series, root=0)
    return series, meta["extra"]


def _restore_body(body, arrays: dict) -> None:
    """Copy one body's arrays into it (in place: the force's views stay valid)."""
    body.x[:] = arrays["x"]
    body.v[:] = arrays["v"]
    body.out[:] = arrays["out"]
    force = body.force
    if hasattr(force, "Z"):
        force._adopt(body.material)            # the material state becomes views of force.Z ...
        for name in force_state_names(force):  # ... then the stored store, interval sums and counter
            getattr(force, name)[...] = arrays[name]
        force._k = int(arrays["k"])
    else:
        body.material.eps[:] = arrays["eps"]
        body.material.h[:] = arrays["h"]
        body.material.v[:] = arrays["v_bulk"]
        if kinematics.is_rate(body.cover.kinematics):
            body.material.Hp[:] = arrays["Hp"]
            body.material.frame[:] = arrays["frame"]
        if body.cover.damped:
            body.material.visc[:] = arrays["visc"]


def _restore(solver, parts: list[dict], meta: dict) -> None:
    """Copy this rank's arrays of every body (:func:`bodies`) and the global scalars into ``solver``."""
    for (_, body), arrays in zip(bodies(solver), parts):
        _restore_body(body, arrays)
    solver.n = int(meta["n"])
    solver.theta_prev = float(meta["theta_prev"])
    solver.y, solver.ydot = float(meta["y"]), float(meta["ydot"])
    if solver.mating is not None:
        solver.mating.y, solver.mating.v = float(meta["y_l"]), float(meta["v_l"])
        solver.nip_force = float(meta["nip_force"])
    if solver.pair is not None:   # the mating roll's lab centre, as the step leaves it (the fields' contact gap)
        solver.centre[:] = solver.pair.rest_centre + np.array([0.0, solver.pair.y])
    solver.E0 = None if np.isnan(meta["E0"]) else float(meta["E0"])
    solver.work = energy.WorkAccumulators(**dict(zip(WORK, parts[0]["work"].tolist())))


def _layout(name: str, shapes: list[tuple], n_cells: list[int]) -> str:
    """How the per-rank array ``name`` (its shape on each written rank) is redistributed.

    ``node`` (rows by node key), ``cell0`` (first axis by cell key), ``cell`` (last axis by
    cell key), ``sum`` (totals to rank 0), ``zero`` (rewritten before use) or ``global`` (equal
    on every rank: rank 0's value).
    """
    if name in NODE_ARRAYS:
        return "node"
    if name in CELL_FIRST:
        return "cell0"
    if name in SUMMED:
        return "sum"
    if name in TRANSIENT:
        return "zero"
    if all(len(s) >= 1 and s[-1] == n for s, n in zip(shapes, n_cells)) and any(n > 0 for n in n_cells):
        return "cell"
    return "global"


def _redistribute(path: Path, comm, ranks_written: int, node_key: np.ndarray,
                  cell_key: np.ndarray, prefix: str = GROUP) -> tuple[dict, dict | None]:
    """Collective: this rank's arrays of one body (its groups ``<prefix><r>``) from a checkpoint written on another
    partition (and rank 0's series).

    Rank 0 reads every group of the body into input-ordered global arrays and sends each rank its part;
    any other rank holds only its own part.
    """
    requests = comm.gather((node_key, cell_key), root=0)
    error, series = None, None
    if comm.rank == 0:
        try:
            glob, layout, series = _read_global(path, ranks_written, prefix)
            for dest, (nk, ck) in enumerate(requests):
                _check_request(path, glob["_sizes"], nk, ck, dest)
        except CheckpointError as err:
            error = str(err)
        except (OSError, KeyError, ValueError) as err:
            error = f"{path}: the checkpoint is truncated or corrupt ({err})"
    error = comm.bcast(error, root=0)
    if error:
        raise CheckpointError(error)
    if comm.rank == 0:              # one rank's part at a time: rank 0 holds the global arrays and one part
        for dest in range(1, comm.size):
            comm.send(_part(glob, layout, *requests[dest], dest), dest=dest, tag=_TAG)
        return _part(glob, layout, *requests[0], 0), series
    return comm.recv(source=0, tag=_TAG), None


#: message tag of the redistributed parts
_TAG = 7214


def _check_request(path: Path, sizes: tuple[int, int], node_key: np.ndarray, cell_key: np.ndarray,
                   dest: int) -> None:
    """Rank 0: refuse a rank whose node or cell keys are outside the checkpoint's (another mesh)."""
    n_nodes, n_cells = sizes
    for keys, n, what in ((node_key, n_nodes, "nodes"), (cell_key, n_cells, "cells")):
        if keys.size and (keys.min() < 0 or keys.max() >= n):
            raise CheckpointError(f"{path}: rank {dest} has {what} the checkpoint does not know (another mesh)")


def _read_global(path: Path, ranks_written: int, prefix: str = GROUP) -> tuple[dict, dict, dict]:
    """Rank 0: (global arrays in input order, their layouts, the series) from every group ``<prefix><r>``."""
    with h5py.File(path, "r") as h5:
        groups = [h5[f"{prefix}{r}"] for r in range(ranks_written)]
        names = [key for key in groups[0] if key not in ("node_key", "cell_key")]
        keys = [(g["node_key"][()], g["cell_key"][()], int(g.attrs["n_owned"])) for g in groups]
        n_nodes = 1 + max(int(nk.max(initial=-1)) for nk, _, _ in keys)
        n_cells = 1 + max(int(ck.max(initial=-1)) for _, ck, _ in keys)
        glob, layout = {}, {}
        for name in names:
            data = [g[name][()] for g in groups]
            kind = layout[name] = _layout(name, [a.shape for a in data], [len(ck) for _, ck, _ in keys])
            if kind == "node":
                out = np.zeros((n_nodes, *data[0].shape[1:]), dtype=data[0].dtype)
                seen = np.zeros(n_nodes, dtype=bool)
                for a, (nk, _, n_owned) in zip(data, keys):
                    out[nk[:n_owned]] = a[:n_owned]
                    seen[nk[:n_owned]] = True
            elif kind in ("cell0", "cell"):
                axis = 0 if kind == "cell0" else -1
                shape = list(data[0].shape)
                shape[axis] = n_cells
                out = np.zeros(shape, dtype=data[0].dtype)
                seen = np.zeros(n_cells, dtype=bool)
                for a, (_, ck, _) in zip(data, keys):
                    if kind == "cell0":
                        out[ck] = a
                    else:
                        out[..., ck] = a
                    seen[ck] = True
            elif kind == "sum":
                out = data[0].copy()
                for a in data[1:]:
                    out = out + a
                seen = None
            else:
                out, seen = data[0], None
                if kind == "global" and not all(a.shape == out.shape and np.array_equal(a, out, equal_nan=True)
                                                for a in data):
                    raise CheckpointError(f"{path}: array {name!r} differs between the ranks that wrote it but is "
                                          "neither per node nor per cell; it cannot move to another rank count")
            if seen is not None and not seen.all():
                raise CheckpointError(f"{path}: array {name!r} misses {int((~seen).sum())} "
                                      f"{'nodes' if kind == 'node' else 'cells'}: the checkpoint is incomplete")
            glob[name] = out
        series = {key: h5["series"][key][()] for key in h5["series"]}
    glob["_sizes"] = (n_nodes, n_cells)
    return glob, layout, series


def _part(glob: dict, layout: dict, node_key: np.ndarray, cell_key: np.ndarray, dest: int) -> dict:
    """Rank 0: the arrays of rank ``dest``, whose local nodes and owned cells have these keys."""
    out = {}
    for name, kind in layout.items():
        a = glob[name]
        if kind == "node":
            out[name] = a[node_key]
        elif kind == "cell0":
            out[name] = a[cell_key]
        elif kind == "cell":
            out[name] = np.ascontiguousarray(a[..., cell_key])
        elif kind == "sum":
            out[name] = a if dest == 0 else np.zeros_like(a)
        elif kind == "zero":
            out[name] = np.zeros_like(a)
        else:
            out[name] = a
    return out
