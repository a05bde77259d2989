"""Run outputs: summary.json, the HDF5 time series, progress on rank 0.

Files are written to a temporary name and renamed, so a reader never sees a half-written file.
"""

from __future__ import annotations

import json
import logging
import os
import sys
import time
from pathlib import Path

import h5py
import numpy as np

from fenics_barring import analysis, kinematics, material
from fenics_barring.errors import on_root

log = logging.getLogger("fenics_barring")

#: units of the time-series columns
UNITS = {"t": "s", "theta": "rad", "omega": "rad/s", "y": "m (core, positive up)", "ydot": "m/s",
         "contact_force": "N (vertical, on the cover)", "n_contact": "-", "nip_half_width": "m",
         "penetration": "m (largest, before correction)", "EE": "J", "ECD": "J", "EV": "J", "EKE": "J",
         "EW": "J", "EW_load": "J", "EW_drive": "J", "EPW": "J", "ETOT": "J", "rel_error": "-",
         "y_mating": "m (mating roll's core, positive up)", "ydot_mating": "m/s",
         "contact_force_mating": "N (vertical, on the mating cover)", "n_contact_mating": "-",
         "nip_half_width_mating": "m", "EKE_mating": "J (in EKE)", "EE_mating": "J (in EE)"}


def _atomic(path: Path):
    path = Path(path)
    return path, path.with_name(f".{path.name}.tmp{os.getpid()}")


def jsonable(obj):
    """``obj`` made JSON-safe, recursively: dict keys → str, tuples and arrays → lists, numpy scalars → Python,
    non-finite floats → None (JSON has no NaN or inf)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (np.floating, float)):
        return float(obj) if np.isfinite(obj) else None
    if isinstance(obj, np.bool_):
        return bool(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def write_json(path: Path, data: dict) -> None:
    """Write ``data`` as JSON atomically (temporary name, then rename)."""
    path, tmp = _atomic(path)
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, path)


def write_time_series(path: Path, cols: dict, case) -> None:
    """One dataset per column (with a ``units`` attribute); the case as a JSON attribute."""
    path, tmp = _atomic(path)
    with h5py.File(tmp, "w") as h5:
        for name, data in cols.items():
            ds = h5.create_dataset(name, data=np.asarray(data))
            ds.attrs["units"] = UNITS.get(name, "")
        h5.attrs["case"] = json.dumps(case.to_dict())
    os.replace(tmp, path)


def read_time_series(path: Path) -> dict[str, np.ndarray]:
    """The columns of ``timeseries.h5`` (one dataset each, as :func:`write_time_series`)."""
    with h5py.File(path, "r") as h5:
        return {name: h5[name][()] for name in h5.keys() if isinstance(h5[name], h5py.Dataset)}


class Progress:
    """Progress of a run on rank 0: simulated time, steps/s, ETA and the current energy error.

    When stderr is a terminal, a tqdm bar over the simulated time (total ``end_time`` s)
    with steps/s and the energy error (``solver.records[-1].energies["rel_error"]``) as
    postfix, redrawn at most every ``refresh_s`` s of wall time. Otherwise (logs, CI,
    notebooks, redirected mpirun) one log line every ``every_s`` s of wall time. Ranks other
    than 0, and ``enabled=False``, do nothing.

    The counts start at the first :meth:`update` (the solver's n and t then), so a run
    restarted from a checkpoint shows its own steps/s and ETA; a line drawn before any step has
    been timed says "starting" instead of a rate and an ETA. :meth:`close` draws the
    solver's final state (the bar at 100 % after a complete run, or a last log line) and
    closes the bar; it may be called more than once, also after an exception.
    """

    #: minimum wall time between two redraws of the bar, s
    refresh_s = 0.25

    def __init__(self, end_time: float, dt: float, comm, enabled: bool = True, every_s: float = 10.0):
        self.end, self.dt = float(end_time), float(dt)
        self.enabled = bool(enabled) and comm.rank == 0
        self.every = every_s
        self.t0 = self.last = time.perf_counter()
        self.tty = self.enabled and self._isatty(sys.stderr)
        self.bar = None
        self.closed = False
        self.n0 = self.t_first = None          # solver.n and solver.t at the first update
        self.wall_first = None                 # perf_counter() at the first update
        self.solver = None                     # the solver of the updates, for close()
        self.n_shown = None                    # solver.n of the last line or redraw

    def update(self, solver) -> None:
        if not self.enabled or self.closed:
            return
        now = time.perf_counter()
        if self.n0 is None:
            self.n0, self.t_first, self.wall_first, self.solver = solver.n, solver.t, now, solver
            self.last = now  # the first line or redraw once steps have been timed (not the start-up's time)
            if self.tty:
                self._open_bar(solver.t)
        final = solver.t >= self.end - solver.dt
        if now - self.last < (self.refresh_s if self.bar is not None else self.every) and not final:
            return
        self.last = now
        self._show(solver, now)

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            if self.solver is not None and self.solver.n != self.n_shown:
                self._show(self.solver, time.perf_counter())
        except Exception as err:  # noqa: BLE001 - a display must not mask the run's own exception
            log.debug("progress: could not draw the final state (%s)", err)
        finally:
            bar, self.bar = self.bar, None
            if bar is not None:
                bar.close()

    # -- helpers -------------------------------------------------------------------------------
    def _show(self, solver, now: float) -> None:
        """Redraw the bar, or log a line, for the solver's current state."""
        self.n_shown = solver.n
        steps = solver.n - self.n0
        rate = steps / (now - self.wall_first) if steps > 0 and now > self.wall_first else 0.0
        err = solver.records[-1].energies["rel_error"] if solver.records else 0.0
        if self.bar is not None:
            speed = f"{rate:.0f} steps/s, " if rate > 0 else ""
            self.bar.set_postfix_str(f"{speed}energy error {err:.1e}", refresh=False)
            self.bar.update(max(min(solver.t, self.end) - self.bar.n, 0.0))
            return
        left = max(self.end - solver.t, 0.0)
        if rate > 0 or left < self.dt:
            eta = 0.0 if left < self.dt else left / self.dt / rate
            log.info("t = %.4f / %.4f s  %.0f steps/s  ETA %.0f s  energy error %.2e", solver.t, self.end, rate,
                     eta, err)
        else:  # no step timed yet: no rate, no ETA
            log.info("t = %.4f / %.4f s  starting  energy error %.2e", solver.t, self.end, err)

    def _open_bar(self, t: float) -> None:
        try:
            from tqdm import tqdm
        except ImportError:  # no tqdm: log lines
            self.tty = False
            return
        try:  # a terminal that reports no width (0 columns) would make tqdm drop bar_format
            cols = os.get_terminal_size(sys.stderr.fileno()).columns
        except (AttributeError, ValueError, OSError):
            cols = 0
        width = {"dynamic_ncols": True} if cols > 0 else {"ncols": 100}
        self.bar = tqdm(total=self.end, initial=min(t, self.end), file=sys.stderr, desc="simulated",
                        bar_format="{desc} {n:.4f}/{total:.4g} s {percentage:3.0f}%|{bar}| "
                                   "[{elapsed}<{remaining}{postfix}]",
                        mininterval=0.0, miniters=0, leave=True, **width)

    @staticmethod
    def _isatty(stream) -> bool:
        try:
            return bool(stream.isatty())
        except (AttributeError, ValueError, OSError):  # None, closed, or a stream without isatty
            return False


class OutputTimes:
    """Due times of a periodic output (``interval`` s, 0 = none) plus explicit ``times`` (s).

    ``due(t, dt)`` is true once for each due time τ with t - dt/2 < τ ≤ t + dt/2, i.e. at the
    step nearest to τ.
    """

    def __init__(self, interval: float, times=(), end: float = np.inf):
        periodic = np.arange(0.0, end + 0.5 * interval, interval) if interval > 0 else np.empty(0)
        self.times = np.unique(np.concatenate([periodic, np.asarray(times, float)]))
        self.times = self.times[self.times <= end + 1e-12]
        self.next = 0

    def due(self, t: float, dt: float) -> bool:
        hit = False
        while self.next < self.times.size and self.times[self.next] <= t + 0.5 * dt:
            hit = hit or self.times[self.next] > t - 0.5 * dt
            self.next += 1
        return hit


class UpperRoll:
    """The upper roll of a :class:`~fenics_barring.solver.Solver` as the field writer reads a roll (and
    :func:`cell_stress`: its ``cover``, ``material`` and ``body_displacement()``).

    ``name`` names its files (``cover.xdmf``, ``fields/cover.<k>.xdmf``); ``x``, ``v`` are its nodes' lab positions
    and half-step velocities (m, m/s) about ``origin``, the lab point its reference geometry X is centred on (m;
    None: the lab origin); ``gap()`` is the distance of every node from the mating roll's outer circle (m).
    """

    name = "cover"

    def __init__(self, solver):
        self.solver, self.comm, self.cover, self.origin = solver, solver.comm, solver.cover, None

    x = property(lambda self: self.solver.x)
    v = property(lambda self: self.solver.v)
    material = property(lambda self: self.solver.material)
    t = property(lambda self: self.solver.t)

    def body_displacement(self) -> np.ndarray:
        return self.solver.body_displacement()

    def gap(self) -> np.ndarray:
        s = self.solver
        return np.linalg.norm(s.x - s.centre, axis=1) - s.case.geometry.lower_radius


class MatingRoll(UpperRoll):
    """A covered mating roll (:class:`fenics_barring.solver.mating_cover.CoveredRoll`) as the field writer reads a
    roll: its files ``mating_cover.xdmf``, ``fields/mating_cover.<k>.xdmf``; its nodes about its centre at rest
    ``origin`` (a node's lab position is x + origin); its body-frame displacement at its own angle θ_l = q θ (q the
    roll's ``angle_factor``, negative: it turns clockwise); ``gap()`` the distance of every node from the upper
    roll's outer circle about the upper core's centre (0, y) (m)."""

    name = "mating_cover"

    def __init__(self, solver):
        super().__init__(solver)
        self.pair = solver.pair
        self.cover, self.origin = self.pair.cover, self.pair.rest_centre

    x = property(lambda self: self.pair.x)
    v = property(lambda self: self.pair.v)
    material = property(lambda self: self.pair.material)

    def body_displacement(self) -> np.ndarray:
        return self.pair.body_displacement(self.solver.theta(self.solver.t))

    def gap(self) -> np.ndarray:
        s = self.solver
        return np.linalg.norm(self.x + self.origin - np.array([0.0, s.y]), axis=1) - s.case.geometry.outer_radius


def rolls(solver) -> list[UpperRoll]:
    """The rolls whose fields a run writes: the upper roll, and a covered mating roll if the case has one."""
    return [UpperRoll(solver)] + ([MatingRoll(solver)] if solver.pair is not None else [])


def cell_stress(solver) -> np.ndarray:
    """(n_cells, 4) Cauchy stress (σ_xx, σ_yy, σ_zz, σ_xy) in the body frame (Pa) of the current state of ``solver``
    (a :class:`~fenics_barring.solver.Solver`'s upper cover, or any roll of :func:`rolls`).

    The material's stress is the one paired with the solver's strain (second Piola-Kirchhoff for
    Green-Lagrange, the corotated Kirchhoff stress for a rate form); :func:`fenics_barring.kinematics.cauchy`
    turns it into σ. A total form's σ takes H of the current displacement; a rate form's is a
    state of the last force call, so it takes that call's H and frame (``state.Hp``, ``state.frame``).
    """
    st, cv = solver.material, solver.cover
    dev, phi = material.split(st.eps)
    S = material.stress(dev, phi, st.h, st.v, cv.prony)
    if kinematics.is_rate(cv.kinematics):
        return kinematics.cauchy(st.Hp, S, cv.kinematics, st.frame)
    return kinematics.cauchy(cv.cell_gradients(solver.body_displacement()), S, cv.kinematics)


#: node fields of a snapshot: (name, number of components written); vectors padded to 3 (z = 0)
NODE_FIELDS = (("displacement_body", 3), ("displacement_lab", 3), ("velocity", 3), ("contact_gap", 1))
#: cell fields of a snapshot (Pa)
CELL_FIELDS = ("sigma_xx", "sigma_yy", "sigma_zz", "sigma_xy", "pressure", "von_mises")


class FieldWriter:
    """Snapshots of one roll's cover for ParaView: one XDMF segment ``path`` (.xdmf) over ``path.with_suffix(".h5")``.

    ``roll``: the roll written (:func:`rolls`: :class:`UpperRoll`, or :class:`MatingRoll` for a covered mating roll,
    whose file is a dataset of its own). Every snapshot is one grid of a temporal collection: the triangles, the
    nodes and all fields, node- and cell-centred, with its time (s), so VTK's XDMF readers (ParaView,
    pyvista) show one dataset per output time (dolfinx's XDMFFile writes a grid per function,
    which ParaView shows as one block per field). The grid's points are the roll's reference geometry in the lab,
    X + the roll's ``origin`` (the mating roll's centre at rest; the upper roll's is the lab origin), so the two
    rolls' files open in place beside each other. Node fields: ``displacement_body``
    u = R(θ)ᵀx - X (the deformation pattern in the frame turning with the roll, θ the roll's own angle, m),
    ``displacement_lab`` x - X (Warp By Vector shows the roll turning and the nip in place, m), ``velocity`` (lab,
    half-step, m/s), vectors with a zero third component (ParaView warps by 3-vectors only); ``contact_gap``: the
    distance of every node from the other roll's outer circle (:meth:`UpperRoll.gap`: the rigid lower cylinder,
    on the outer surface the contact gap; for two covers the other roll's undeformed circle about its core, m).
    Cell fields (body frame, Pa, from :func:`cell_stress`):
    ``sigma_xx``, ``sigma_yy``, ``sigma_zz``, ``sigma_xy``, ``pressure`` (-tr σ / 3) and
    ``von_mises``.

    Rank 0 gathers the owned nodes and cells of every rank (no ghost twice) and writes them
    in the mesh file's order (gmsh node and element order, whatever the number of ranks);
    the HDF5 file holds ``/mesh/geometry`` (n, 2) m and ``/mesh/topology`` (m, 3) once and
    ``/step/<j>/<field>`` per snapshot, with the time as attribute ``t``. The XDMF file is
    written at :meth:`close` only (atomically): until then the segment is not readable, and
    after a crash it is incomplete; :func:`write_xdmf_index` lists closed segments only.
    Collective: every rank calls; a failed write (OSError) is raised on every rank.
    """

    def __init__(self, path: Path, roll):
        cv, comm = roll.cover, roll.comm
        msh, sp = cv.spaces.mesh, cv.spaces
        self.path, self.comm, self.name = Path(path), comm, roll.name
        self.h5_path = self.path.with_suffix(".h5")
        n_cells = msh.topology.index_map(msh.topology.dim).size_local
        assert n_cells == cv.n_cells, "owned cells and DG0 dofs differ"
        # the mesh file's index of every local node (P1 dofs and geometry nodes of a cell in the same order)
        cell_nodes = sp.V.dofmap.list.array.reshape(-1, 3)
        geo_nodes = msh.geometry.dofmap.array.reshape(-1, 3)
        file_index = np.empty(sp.n_local, np.int64)
        file_index[cell_nodes] = np.asarray(msh.geometry.input_global_indices, np.int64)[geo_nodes]
        assert np.allclose(msh.geometry.x[geo_nodes, :2], cv.X[cell_nodes], rtol=0, atol=1e-12), \
            "P1 dofs and geometry nodes of a cell differ"
        self.n_owned = sp.n_owned
        self.cell_rows = sp.W.dofmap.list.array[:n_cells]      # row of each owned cell in cell_stress
        X = cv.X[: sp.n_owned] if roll.origin is None else cv.X[: sp.n_owned] + roll.origin
        gathered = comm.gather((file_index[: sp.n_owned], X,
                                np.asarray(msh.topology.original_cell_index[:n_cells], np.int64),
                                file_index[cell_nodes[:n_cells]]), root=0)
        self.times = []
        self.h5 = None
        if comm.rank == 0:
            node_id = np.concatenate([g[0] for g in gathered])
            cell_id = np.concatenate([g[2] for g in gathered])
            self.node_order, self.cell_order = np.argsort(node_id), np.argsort(cell_id)
            sorted_id = node_id[self.node_order]
            self.geometry = np.vstack([g[1] for g in gathered])[self.node_order]
            self.topology = np.searchsorted(sorted_id, np.vstack([g[3] for g in gathered])[self.cell_order])
        on_root(comm, self._create, catch=OSError)

    def _create(self) -> None:
        self.h5 = h5py.File(self.h5_path, "w")
        self.h5.create_dataset("mesh/geometry", data=self.geometry).attrs["units"] = "m"
        self.h5.create_dataset("mesh/topology", data=self.topology.astype(np.int64))

    def write(self, roll) -> None:
        """Add the snapshot of ``roll`` (the one the writer was made for) at its time ``roll.t`` (collective)."""
        cv = roll.cover
        nodes = np.column_stack([roll.body_displacement(), roll.x - cv.X, roll.v, roll.gap()])[: self.n_owned]
        sig = cell_stress(roll)[self.cell_rows]
        cells = np.column_stack([sig, -sig[:, :3].mean(axis=1),
                                 analysis.von_mises_plane_strain(sig[:, 0], sig[:, 1], sig[:, 3], sig[:, 2])])
        gathered = self.comm.gather((nodes, cells), root=0)
        t = roll.t

        def save():
            node_values = np.vstack([g[0] for g in gathered])[self.node_order]
            cell_values = np.vstack([g[1] for g in gathered])[self.cell_order]
            step = self.h5.create_group(f"step/{len(self.times)}")
            step.attrs["t"] = t
            for (name, size), block in zip(NODE_FIELDS, np.split(node_values, [2, 4, 6], axis=1)):
                step.create_dataset(name, data=np.pad(block, ((0, 0), (0, 1))) if size == 3 else block[:, 0])
            for k, name in enumerate(CELL_FIELDS):
                step.create_dataset(name, data=cell_values[:, k])
            self.times.append(t)
        on_root(self.comm, save, catch=OSError)

    def close(self) -> None:
        """Close the HDF5 file and write the segment's XDMF file (collective)."""
        def finish():
            if self.h5 is None:
                return
            self.h5.close()
            self.h5 = None
            _write_xdmf(self.path, [_snapshot_grid(self.h5_path.name, j, t, len(self.geometry), len(self.topology),
                                                   self.name) for j, t in enumerate(self.times)], self.name)
        on_root(self.comm, finish, catch=OSError)


class ProfileWriter:
    """Outer-surface profiles u_r(s) in the body frame, gathered on rank 0 into ``profiles.h5``.

    Datasets: ``s`` (n,) circumferential coordinate R·φ of the outer nodes, 0 ≤ s < 2πR, sorted
    (m, φ the body-frame angle from the x axis, counter-clockwise = the direction of rotation);
    ``t`` (k,) times (s); ``ur`` (k, n) radial displacement relative to the core centre (m,
    positive outwards: the cover's own deformation, paper Figs. 7 and 8); ``omega``
    (k,) ω at those times (rad/s); ``theta`` (k,) θ (rad): the nip sits at the body-frame angle
    φ_nip = -π/2 - θ (mod 2π). Attribute ``outer_radius`` (m). The file is rewritten
    (atomically) after each profile, so it is complete at any time.
    """

    def __init__(self, path: Path, solver, until: float | None = None):
        """``until`` (s): continue the file's profiles at times ≤ until (a restart), else start a new file."""
        cv = solver.cover
        comm = solver.comm
        self.path, self.comm = Path(path), comm
        owned = np.flatnonzero(cv.is_outer[: cv.spaces.n_owned])
        self.idx = owned
        X = cv.X[owned]
        R = solver.case.geometry.outer_radius
        phi = np.mod(np.arctan2(X[:, 1], X[:, 0]), 2 * np.pi)
        gathered = comm.gather(np.column_stack([phi, X]), root=0)
        self.R = R
        self.rows = []
        if comm.rank == 0:
            allp = np.vstack(gathered)
            self.order = np.argsort(allp[:, 0], kind="stable")
            self.s = R * allp[self.order, 0]
            if until is not None and self.path.exists():
                with h5py.File(self.path, "r") as h5:
                    keep = h5["t"][()] <= until + 1e-12
                    self.rows = [(t, w, th, ur) for t, w, th, ur in zip(h5["t"][keep], h5["omega"][keep],
                                                                        h5["theta"][keep], h5["ur"][keep])]

    def write(self, solver) -> None:
        cv, t = solver.cover, solver.t
        th = solver.theta(t)
        u = solver.body_displacement()
        X = cv.X[self.idx]
        core = np.array([np.sin(th), np.cos(th)]) * solver.y      # R(θ)ᵀ (0, y): the core's offset in the body frame
        ur = ((u[self.idx] - core) * X).sum(axis=1) / np.linalg.norm(X, axis=1)
        gathered = self.comm.gather(ur, root=0)

        def add_and_save():
            self.rows.append((t, solver.omega(t), th, np.concatenate(gathered)[self.order]))
            self._save()
        on_root(self.comm, add_and_save, catch=OSError)

    def _save(self) -> None:
        path, tmp = _atomic(self.path)
        try:
            with h5py.File(tmp, "w") as h5:
                h5.create_dataset("s", data=self.s).attrs["units"] = "m"
                h5.create_dataset("t", data=[r[0] for r in self.rows]).attrs["units"] = "s"
                h5.create_dataset("omega", data=[r[1] for r in self.rows]).attrs["units"] = "rad/s"
                h5.create_dataset("theta", data=[r[2] for r in self.rows]).attrs["units"] = "rad"
                h5.create_dataset("ur", data=np.array([r[3] for r in self.rows])).attrs["units"] = "m"
                h5.attrs["outer_radius"] = self.R
                h5.attrs["core_translation_removed"] = True
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)


def _snapshot_grid(h5_name: str, step: int, t: float, n_nodes: int, n_cells: int, name: str = "cover"):
    """The XDMF grid ``name`` of snapshot ``step`` of a FieldWriter HDF5 file: mesh, all fields, time."""
    import xml.etree.ElementTree as ET

    def data(parent, path, dims, number="Float"):
        ET.SubElement(parent, "DataItem", Dimensions=dims, NumberType=number, Precision="8",
                      Format="HDF").text = f"{h5_name}:{path}"

    grid = ET.Element("Grid", Name=name, GridType="Uniform")
    ET.SubElement(grid, "Time", Value=repr(float(t)))
    data(ET.SubElement(grid, "Topology", TopologyType="Triangle", NumberOfElements=str(n_cells)),
         "/mesh/topology", f"{n_cells} 3", "Int")
    data(ET.SubElement(grid, "Geometry", GeometryType="XY"), "/mesh/geometry", f"{n_nodes} 2")
    for name, size in NODE_FIELDS:
        kind = "Vector" if size > 1 else "Scalar"
        data(ET.SubElement(grid, "Attribute", Name=name, AttributeType=kind, Center="Node"),
             f"/step/{step}/{name}", f"{n_nodes} {size}" if size > 1 else str(n_nodes))
    for name in CELL_FIELDS:
        data(ET.SubElement(grid, "Attribute", Name=name, AttributeType="Scalar", Center="Cell"),
             f"/step/{step}/{name}", str(n_cells))
    return grid


def _write_xdmf(path: Path, grids, name: str = "cover") -> None:
    """An XDMF 3 file ``path`` (atomically) with one temporal collection ``name`` of ``grids``."""
    import xml.etree.ElementTree as ET
    root = ET.Element("Xdmf", Version="3.0")
    series = ET.SubElement(ET.SubElement(root, "Domain"), "Grid", Name=name, GridType="Collection",
                           CollectionType="Temporal")
    series.extend(grids)
    ET.indent(root)
    path, tmp = _atomic(path)
    tmp.write_text('<?xml version="1.0"?>\n' + ET.tostring(root, encoding="unicode") + "\n")
    os.replace(tmp, path)


def write_xdmf_index(path: Path, segments: list[Path]) -> None:
    """One XDMF file ``path`` with the snapshots of the XDMF ``segments`` (written by FieldWriter), in order.

    Each snapshot stays one grid (mesh and all fields at one time) of a single temporal
    collection, its HDF5 references made relative to ``path``'s directory: ParaView opens
    the index as one dataset with a time series. Written atomically; with no segment, no file.
    """
    import xml.etree.ElementTree as ET
    path = Path(path)
    if not segments:
        path.unlink(missing_ok=True)
        return
    grids, name = [], "cover"
    for seg in map(Path, segments):
        rel = os.path.relpath(seg.parent, path.parent)
        series = ET.parse(seg).getroot().find("Domain/Grid")
        name = series.get("Name", name)
        for grid in series:
            for item in grid.iter("DataItem"):
                item.text = item.text.strip() if rel == "." else f"{rel}/{item.text.strip()}"
            grids.append(grid)
    _write_xdmf(path, grids, name)


def read_snapshot(path: Path, t: float | None = None) -> dict:
    """The snapshot of an XDMF file of :class:`FieldWriter` (a segment or the index) nearest to ``t`` s.

    Default: the last one. Returns ``t`` (s), ``points`` (n, 2) reference coordinates (m),
    ``triangles`` (m, 3) and every field by name, vectors as (n, 2): the arrays of the file,
    read with h5py (no VTK, no dolfinx).

    Raises:
        ValueError: the file lists no snapshot.
    """
    import xml.etree.ElementTree as ET
    path = Path(path)
    grids = list(ET.parse(path).getroot().iter("Grid"))
    grids = [g for g in grids if g.find("Time") is not None]
    if not grids:
        raise ValueError(f"{path}: no snapshot")
    times = np.array([float(g.find("Time").get("Value")) for g in grids])
    k = times.size - 1 if t is None else int(np.argmin(np.abs(times - t)))
    grid = grids[k]

    def read(element):
        h5_name, dataset = element.find("DataItem").text.strip().rsplit(":", 1)
        with h5py.File(path.parent / h5_name, "r") as h5:
            return h5[dataset][()]

    out = {"t": float(times[k]), "points": read(grid.find("Geometry")), "triangles": read(grid.find("Topology"))}
    for attr in grid.findall("Attribute"):
        values = read(attr)
        out[attr.get("Name")] = values[:, :2] if values.ndim == 2 else values
    return out


def demo_output(name: str) -> Path:
    """Output directory of the demo notebook ``name`` (created): ``$FB_DEMO_OUT`` if set, else
    ``results/demos/<name>`` in the checkout holding the package (a notebook may run in
    ``demos/``), else under the working directory."""
    env = os.environ.get("FB_DEMO_OUT")
    if env:
        out = Path(env)
    else:
        root = next((d for d in (Path.cwd(), *Path.cwd().parents)
                     if (d / "pyproject.toml").is_file() and (d / "fenics_barring").is_dir()), Path.cwd())
        out = root / "results" / "demos" / name
    out.mkdir(parents=True, exist_ok=True)
    return out

