"""Mesh of the roll cover: a 2D annulus centred at the origin, built with gmsh, loaded into dolfinx.

Conventions
-----------
* Units are SI (m). Outer radius R = ``outer_radius``, inner radius r = R - ``thickness``.
* Linear (P1) triangles. Physical-group tags: :data:`COVER` (the surface), :data:`INNER_EDGE`
  (curve |x| = r, bonded to the core) and :data:`OUTER_SURFACE` (curve |x| = R, the contact side).
  Boundary nodes lie exactly on their circles (to round-off).
* Unstructured meshes (Frontal-Delaunay) have a target element size graded linearly in radius
  from ``size_inner`` at r to ``size_outer`` at R. The free mesh (``sectors = 0``) is one gmsh
  surface; it is not round: its cells' stiffness varies irregularly around the circumference.
* A sector-periodic mesh (``sectors = M``) is M identical sectors: gmsh meshes 0 <= φ <= 2π/M with
  its two radial edges periodic under the rotation by 2π/M, and the ring is M rotated copies, merged
  along those edges. Every harmonic n of its mass and stiffness around the circumference that is not
  a multiple of M vanishes to round-off (:mod:`fenics_barring.roundness` measures them).
* The structured variant has ``layers`` element layers, nodes on ``layers + 1`` concentric circles
  graded like the free mesh, an even number of nodes per circle at equal angular steps (about
  ``size_outer`` at R), each quadrilateral split into two triangles with alternating diagonals:
  periodic with n/2 sectors of two quadrilaterals.
* Meshes are cached as gmsh MSH 4.1 files ``cover-<key>.msh``; :func:`load_mesh` reads the file
  on rank 0 and distributes it with :func:`dolfinx.io.gmshio.model_to_mesh`.
* "Node" means a mesh-geometry node (a row of ``mesh.geometry.x``); for this P1 mesh nodes and
  vertices are in one-to-one correspondence but are numbered differently by dolfinx 0.5.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import signal
import tempfile
import threading
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from mpi4py import MPI

import dolfinx
import dolfinx.cpp
import dolfinx.io
import dolfinx.mesh

from .errors import InputError
from .material import dilatational_speed

COVER, INNER_EDGE, OUTER_SURFACE = 1, 2, 3  # gmsh physical-group tags (surface, inner curve, outer curve)

#: bump when the mesh generator changes, so that cached files are rebuilt (part of the key)
GENERATOR_VERSION = 2  # 2: structured meshes with an even node count per circle and radial grading

#: smallest sector count of a sector-periodic mesh (``sectors = 0`` is the free mesh)
MIN_SECTORS = 8


@dataclass(frozen=True)
class MeshParams:
    """Parameters of the cover mesh (units m).

    size_outer / size_inner: target element size at the outer surface / inner edge, linear grading
    in radius between them. sectors: 0 for the free mesh, else the number M of identical sectors
    (>= :data:`MIN_SECTORS`, at most :attr:`max_sectors`). structured=True: a layered variant with
    ``layers`` element layers through the thickness on circles spaced by the same grading
    (:func:`graded_radii`), :func:`structured_circle_nodes` nodes per circle (even; a multiple of
    2 M when ``sectors`` is set); ``layers = 0`` chooses :func:`graded_layers`. ``layers`` is
    ignored for unstructured meshes.
    """

    outer_radius: float = 0.21
    thickness: float = 0.007
    size_outer: float = 7.5e-4
    size_inner: float = 1.0e-3
    structured: bool = False
    layers: int = 0
    sectors: int = 0

    def __post_init__(self):
        def bad(field, value, rule):
            raise InputError(f"mesh.{field} = {value!r} {rule}")

        for name in ("outer_radius", "thickness", "size_outer", "size_inner", "layers", "sectors"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                bad(name, value, "must be a number")
        if not self.outer_radius > 0:
            bad("outer_radius", self.outer_radius, "must be > 0")
        if not self.thickness > 0:
            bad("thickness", self.thickness, "must be > 0")
        if not self.thickness < self.outer_radius:
            bad("thickness", self.thickness, f"must be < outer_radius {self.outer_radius!r}")
        for name in ("size_outer", "size_inner"):
            value = getattr(self, name)
            if not value > 0:
                bad(name, value, "must be > 0")
            if value > self.thickness:
                bad(name, value, f"must not exceed geometry thickness {self.thickness!r}")
        if not float(self.layers).is_integer():
            bad("layers", self.layers, "must be an integer >= 0")
        if self.layers < 0:
            bad("layers", self.layers, "must be >= 0 (0 = automatic)")
        if self.structured and 0 < self.layers < 3:
            bad("layers", self.layers, "must be >= 3 for a structured mesh (or 0 = automatic)")
        top = self.max_sectors
        if not (float(self.sectors).is_integer() and (self.sectors == 0 or MIN_SECTORS <= self.sectors <= top)):
            bad("sectors", self.sectors, f"must be 0 (a free mesh) or an integer from {MIN_SECTORS} to {top} "
                                         "(at least 2 outer elements per sector)")

    @property
    def inner_radius(self) -> float:
        """r = R - t (m)."""
        return self.outer_radius - self.thickness

    @property
    def max_sectors(self) -> int:
        """Largest allowed ``sectors``: 2 elements of ``size_outer`` along each sector's outer arc."""
        return max(MIN_SECTORS, int(math.pi * self.outer_radius / self.size_outer))

    @property
    def n_layers(self) -> int:
        """Element layers of the structured variant (the resolved value of ``layers``)."""
        return int(self.layers) or graded_layers(self)

    def key(self) -> str:
        """Short stable hash (10 hex digits) of the parameters that define the mesh."""
        d = {k: (float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else v)
             for k, v in asdict(self).items()}
        d["layers"] = self.n_layers if self.structured else 0
        d["generator"] = GENERATOR_VERSION
        text = json.dumps(d, sort_keys=True)
        return hashlib.sha1(text.encode()).hexdigest()[:10]


PRESETS: dict[str, MeshParams] = {
    # the paper's mesh: 27160 elements / 15103 nodes
    "paper": MeshParams(size_outer=0.75e-3, size_inner=1.0e-3),
    # about 4x fewer elements than "paper"
    "medium": MeshParams(size_outer=1.5e-3, size_inner=2.0e-3),
    # a few thousand elements, >= 3 element layers through the thickness; builds in well under 1 s
    "coarse": MeshParams(size_outer=2.2e-3, size_inner=2.2e-3),
}


# --------------------------------------------------------------------------------------- gmsh
def _import_gmsh():
    """Import gmsh, undoing its import-time ``signal(SIGINT, SIG_DFL)`` (so Ctrl-C still raises)."""
    main = threading.current_thread() is threading.main_thread()
    previous = signal.getsignal(signal.SIGINT) if main else None
    import gmsh
    if main and previous is not None:
        signal.signal(signal.SIGINT, previous)
    return gmsh


def _gmsh_start(gmsh) -> bool:
    """Make sure gmsh is initialised; return whether this call started it (and so must finalise it).

    gmsh >= 4.9 says whether it runs. gmsh 4.8 must not be asked before it is initialised: every API
    call first checks that it is, and reports that it is not through its error handler, which then
    reads options that are not set yet and can end the process with exit status 1 and no message.
    So with 4.8 gmsh is initialised unconditionally (a no-op when it runs: the caller's models and
    options stay) and counts as started here when it holds nothing but the default model of a fresh
    start (a caller's gmsh that holds nothing yet cannot be told from one and is finalised with it)."""
    if hasattr(gmsh, "isInitialized"):  # gmsh >= 4.9
        if gmsh.isInitialized():
            return False
        gmsh.initialize(readConfigFiles=False)
        return True
    gmsh.initialize(readConfigFiles=False)
    return gmsh.model.list() == [""] and gmsh.model.getCurrent() == ""


@contextlib.contextmanager
def _gmsh_model(name: str):
    """A fresh current gmsh model; initialises (and then finalises) gmsh unless already running."""
    gmsh = _import_gmsh()
    owner = _gmsh_start(gmsh)
    terminal = gmsh.option.getNumber("General.Terminal")
    gmsh.option.setNumber("General.Terminal", 0)
    previous = gmsh.model.getCurrent()
    gmsh.model.add(name)
    try:
        yield gmsh
    finally:
        gmsh.model.setCurrent(name)
        gmsh.model.remove()
        gmsh.option.setNumber("General.Terminal", terminal)
        if owner:
            gmsh.finalize()
        else:
            with contextlib.suppress(Exception):
                gmsh.model.setCurrent(previous)


def _size_field(gmsh, p: MeshParams) -> None:
    """Background size field: linear in radius from ``size_inner`` at r to ``size_outer`` at R; meshing options."""
    r, t = p.inner_radius, p.thickness
    field = gmsh.model.mesh.field
    f = field.add("MathEval")
    field.setString(f, "F", f"{p.size_inner!r} + ({p.size_outer - p.size_inner!r})"
                            f" * (Sqrt(x*x + y*y) - {r!r}) / {t!r}")
    field.setAsBackgroundMesh(f)
    for opt, value in (("Mesh.MeshSizeFromPoints", 0), ("Mesh.MeshSizeFromCurvature", 0),
                       ("Mesh.MeshSizeExtendFromBoundary", 0), ("Mesh.Algorithm", 6),
                       ("Mesh.ElementOrder", 1), ("General.NumThreads", 1)):
        gmsh.option.setNumber(opt, value)


def _build_unstructured(gmsh, p: MeshParams) -> None:
    R, r = p.outer_radius, p.inner_radius
    occ = gmsh.model.occ
    c_out = occ.addCircle(0.0, 0.0, 0.0, R)
    c_in = occ.addCircle(0.0, 0.0, 0.0, r)
    surface = occ.addPlaneSurface([occ.addCurveLoop([c_out]), occ.addCurveLoop([c_in])])
    occ.synchronize()
    gmsh.model.addPhysicalGroup(2, [surface], COVER)
    gmsh.model.addPhysicalGroup(1, [c_in], INNER_EDGE)
    gmsh.model.addPhysicalGroup(1, [c_out], OUTER_SURFACE)
    _size_field(gmsh, p)
    gmsh.model.mesh.generate(2)


def graded_radii(p: MeshParams, layers: int) -> np.ndarray:
    """Radii (m) of ``layers + 1`` circles from r to R whose spacing follows the linear size grading.

    With h(ρ) = h_i + (h_o - h_i)(ρ - r)/t the circles are equally spaced in ∫dρ/h, so the element
    sizes h(ρ_k) form a geometric progression from ``size_inner`` to ``size_outer`` (uniform when
    the two are equal). The first and last radii are exactly r and R.
    """
    r, R, t = p.inner_radius, p.outer_radius, p.thickness
    hi, ho = p.size_inner, p.size_outer
    s = np.arange(layers + 1) / layers
    if math.isclose(hi, ho, rel_tol=1e-12):
        radii = r + t * s
    else:
        radii = r + (hi * (ho / hi) ** s - hi) * t / (ho - hi)
    radii[0], radii[-1] = r, R
    return radii


def graded_layers(p: MeshParams) -> int:
    """Element layers that the size grading puts through the thickness: round(∫_r^R dρ / h(ρ)), >= 3."""
    hi, ho, t = p.size_inner, p.size_outer, p.thickness
    if math.isclose(hi, ho, rel_tol=1e-12):
        return max(3, round(t / ho))
    return max(3, round(t * math.log(hi / ho) / (hi - ho)))


def structured_circle_nodes(p: MeshParams) -> int:
    """Nodes on each circle of the structured variant: even (a multiple of 2 ``sectors`` when set),
    the nearest such count to 2πR / ``size_outer``, so the period-2 diagonal pattern closes."""
    period = 2 * max(int(p.sectors), 1)
    return period * max(-(-8 // period), round(2.0 * math.pi * p.outer_radius / (p.size_outer * period)))


def _structured_arrays(p: MeshParams):
    """Nodes (N, 2), triangles (T, 3) and inner / outer boundary segments of the structured variant."""
    n = structured_circle_nodes(p)
    L = p.n_layers
    radii = graded_radii(p, L)
    theta = 2.0 * math.pi * np.arange(n) / n
    xy = np.stack([np.outer(radii, np.cos(theta)), np.outer(radii, np.sin(theta))], axis=-1)   # (L+1, n, 2)
    idx = np.arange((L + 1) * n).reshape(L + 1, n)
    nxt = np.roll(idx, -1, axis=1)
    a, b, c, d = idx[:-1], nxt[:-1], nxt[1:], idx[1:]       # quad corners, counter-clockwise
    alt = ((np.arange(L)[:, None] + np.arange(n)[None, :]) % 2).astype(bool)
    t1 = np.where(alt[..., None], np.stack([a, b, c], -1), np.stack([a, b, d], -1))
    t2 = np.where(alt[..., None], np.stack([a, c, d], -1), np.stack([b, c, d], -1))
    tris = np.concatenate([t1.reshape(-1, 3), t2.reshape(-1, 3)])
    inner = np.stack([idx[0], nxt[0]], -1)
    outer = np.stack([idx[L], nxt[L]], -1)
    return xy.reshape(-1, 2), tris, inner, outer


def _sector_arrays(gmsh, p: MeshParams):
    """Mesh one sector 0 <= φ <= 2π/M with periodic radial edges; nodes, triangles and boundary
    segments of the whole ring built from M rotated copies (slave-edge nodes merged with the next
    copy's master-edge nodes through gmsh's periodic node map, checked against the coordinates)."""
    M = int(p.sectors)
    R, r = p.outer_radius, p.inner_radius
    alpha = 2.0 * math.pi / M
    ca, sa = math.cos(alpha), math.sin(alpha)
    geo = gmsh.model.geo
    centre = geo.addPoint(0.0, 0.0, 0.0)
    p0, p1 = geo.addPoint(r, 0.0, 0.0), geo.addPoint(R, 0.0, 0.0)
    p2, p3 = geo.addPoint(R * ca, R * sa, 0.0), geo.addPoint(r * ca, r * sa, 0.0)
    master, outer, slave, inner = (geo.addLine(p0, p1), geo.addCircleArc(p1, centre, p2),
                                   geo.addLine(p3, p2), geo.addCircleArc(p3, centre, p0))
    surface = geo.addPlaneSurface([geo.addCurveLoop([master, outer, -slave, inner])])
    geo.synchronize()
    # segment counts rounded to the size field (gmsh's own count rounds up: +19 % cells on coarse sectors)
    n_out = max(2, round(alpha * R / p.size_outer))
    n_in = max(2, round(alpha * r / p.size_inner))
    n_rad = graded_layers(p)
    for curve, segments in ((outer, n_out), (inner, n_in), (master, n_rad), (slave, n_rad)):
        gmsh.model.mesh.setTransfiniteCurve(curve, segments + 1)
    gmsh.model.mesh.setPeriodic(1, [slave], [master], [ca, -sa, 0, 0, sa, ca, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1])
    _size_field(gmsh, p)
    gmsh.model.mesh.generate(2)

    tags, coords, _ = gmsh.model.mesh.getNodes()
    pos = {int(tag): i for i, tag in enumerate(tags)}
    xy0 = coords.reshape(-1, 3)[:, :2]

    def elements(dim, tag):
        _, _, nodes = gmsh.model.mesh.getElements(dim, tag)
        width = 3 if dim == 2 else 2
        return np.array([pos[int(t)] for t in nodes[0]], dtype=np.int64).reshape(-1, width)

    tris0, inner0, outer0 = elements(2, surface), elements(1, inner), elements(1, outer)
    _, slave_tags, master_tags, _ = gmsh.model.mesh.getPeriodicNodes(1, slave)
    slaves = np.array([pos[int(t)] for t in slave_tags], dtype=np.int64)
    masters = np.array([pos[int(t)] for t in master_tags], dtype=np.int64)
    rotated = xy0[masters] @ np.array([[ca, sa], [-sa, ca]])
    if len(slaves) != n_rad + 1 or not np.allclose(rotated, xy0[slaves], rtol=0.0, atol=1e-12 * R):
        raise RuntimeError(f"gmsh did not mesh the sector's radial edges periodically (mesh.sectors = {M})")

    used = np.unique(tris0)                                   # drops the arc centre's node
    own = np.setdiff1d(used, slaves)
    rho = np.linalg.norm(xy0[own], axis=1)
    phi = np.arctan2(xy0[own, 1], xy0[own, 0])
    rho[np.isin(own, inner0)] = r                             # boundary nodes exactly on their circles
    rho[np.isin(own, outer0)] = R
    n_own = len(own)
    k = np.arange(M)[:, None]
    angle = phi[None, :] + k * alpha
    xy = np.stack([rho * np.cos(angle), rho * np.sin(angle)], axis=-1).reshape(-1, 2)
    local = np.full(len(xy0), -1, dtype=np.int64)             # sector-0 node -> own index (slaves: next copy)
    local[own] = np.arange(n_own)
    copy_of = np.zeros(len(xy0), dtype=np.int64)
    local[slaves] = local[masters]
    copy_of[slaves] = 1

    def ring(conn):
        return ((k[..., None] + copy_of[conn][None]) % M * n_own + local[conn][None]).reshape(-1, conn.shape[1])

    return xy, ring(tris0), ring(inner0), ring(outer0)


def _add_discrete(gmsh, xy: np.ndarray, tris: np.ndarray, inner: np.ndarray, outer: np.ndarray) -> None:
    """A discrete gmsh model of the given P1 mesh: nodes (N, 2), counter-clockwise-made triangles (T, 3),
    boundary segments (., 2) tagged :data:`INNER_EDGE` / :data:`OUTER_SURFACE`; node tags are 1 + index."""
    e1, e2 = xy[tris[:, 1]] - xy[tris[:, 0]], xy[tris[:, 2]] - xy[tris[:, 0]]
    clockwise = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0] < 0
    tris = np.where(clockwise[:, None], tris[:, [0, 2, 1]], tris)
    on_inner, on_outer = np.unique(inner), np.unique(outer)
    interior = np.setdiff1d(np.arange(len(xy)), np.concatenate([on_inner, on_outer]))
    coords = np.concatenate([xy, np.zeros((len(xy), 1))], axis=1)
    model = gmsh.model
    model.addDiscreteEntity(1, INNER_EDGE)
    model.addDiscreteEntity(1, OUTER_SURFACE)
    model.addDiscreteEntity(2, COVER, [INNER_EDGE, OUTER_SURFACE])
    for dim, tag, nodes in ((1, INNER_EDGE, on_inner), (1, OUTER_SURFACE, on_outer), (2, COVER, interior)):
        model.mesh.addNodes(dim, tag, 1 + nodes, coords[nodes].ravel())
    n_in, n_out = len(inner), len(outer)
    model.mesh.addElementsByType(INNER_EDGE, 1, 1 + np.arange(n_in), 1 + inner.ravel())
    model.mesh.addElementsByType(OUTER_SURFACE, 1, 1 + n_in + np.arange(n_out), 1 + outer.ravel())
    model.mesh.addElementsByType(COVER, 2, 1 + n_in + n_out + np.arange(len(tris)), 1 + tris.ravel())
    model.addPhysicalGroup(2, [COVER], COVER)
    model.addPhysicalGroup(1, [INNER_EDGE], INNER_EDGE)
    model.addPhysicalGroup(1, [OUTER_SURFACE], OUTER_SURFACE)


def _build(gmsh, p: MeshParams) -> None:
    """Build the mesh of ``p`` as the current gmsh model (free, sector-periodic or structured)."""
    if p.structured:
        _add_discrete(gmsh, *_structured_arrays(p))
    elif p.sectors:
        arrays = _sector_arrays(gmsh, p)
        gmsh.model.remove()                                   # the sector's model; the ring replaces it
        gmsh.model.add(f"cover-{p.key()}")
        _add_discrete(gmsh, *arrays)
    else:
        _build_unstructured(gmsh, p)


def _cache_dirs() -> list[Path]:
    """Default cache directories, preferred first: <repo>/meshes, ~/.cache/fenics_barring/meshes."""
    return [Path(__file__).resolve().parents[1] / "meshes",
            Path.home() / ".cache" / "fenics_barring" / "meshes"]


def _writable(directory: Path) -> bool:
    with contextlib.suppress(OSError):
        directory.mkdir(parents=True, exist_ok=True)
    return directory.is_dir() and os.access(directory, os.W_OK | os.X_OK)


def mesh_file(params: MeshParams, cache_dir: Path | None = None) -> Path:
    """Path of the cached gmsh MSH 4.1 file ``cover-<key>.msh``, building it first if missing.

    ``cache_dir`` defaults to ``<repo>/meshes`` (or ``~/.cache/fenics_barring/meshes`` when that is
    not writable; an existing file in either is used). The file is written to a temporary name in
    the same directory and moved into place atomically (``os.replace``). Call on ONE rank only.
    """
    name = f"cover-{params.key()}.msh"
    if cache_dir is not None:
        candidates = [Path(cache_dir)]
    else:
        candidates = _cache_dirs()
    for directory in candidates:
        if (directory / name).is_file():
            return directory / name
    cache = next((d for d in candidates if _writable(d)), candidates[-1])
    path = cache / name
    cache.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".cover-{params.key()}-", suffix=".msh", dir=cache)
    os.close(fd)
    try:
        with _gmsh_model(f"cover-{params.key()}") as gmsh:
            _build(gmsh, params)
            gmsh.option.setNumber("Mesh.MshFileVersion", 4.1)
            gmsh.option.setNumber("Mesh.Binary", 0)
            gmsh.option.setNumber("Mesh.SaveAll", 0)
            gmsh.write(tmp)
        os.chmod(tmp, 0o644)
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
    return path


# ------------------------------------------------------------------------------------ dolfinx
@dataclass
class CoverMesh:
    """Distributed cover mesh with its cell tags (:data:`COVER`) and facet tags
    (:data:`INNER_EDGE`, :data:`OUTER_SURFACE`)."""

    mesh: dolfinx.mesh.Mesh
    cell_tags: dolfinx.mesh.MeshTagsMetaClass
    facet_tags: dolfinx.mesh.MeshTagsMetaClass
    params: MeshParams


def load_mesh(params: MeshParams, comm=MPI.COMM_WORLD, cache_dir=None) -> CoverMesh:
    """Collective: rank 0 gets/builds the cached .msh and reads it; all ranks get the distributed mesh."""
    _import_gmsh()  # before gmshio, which imports gmsh too
    from dolfinx.io import gmshio
    error = None
    if comm.rank == 0:
        try:
            path = mesh_file(params, cache_dir)
        except Exception as exc:  # tell the other ranks before they block in model_to_mesh
            error = exc
    failed = comm.bcast(error is not None, root=0)
    if failed:
        if error is not None:
            raise error
        raise RuntimeError("load_mesh: building the mesh failed on rank 0")
    # dolfinx 0.5's model_to_mesh takes no partitioner; give its create_mesh the angular one
    default_create = gmshio.create_mesh
    gmshio.create_mesh = _create_mesh_in_sectors
    try:
        if comm.rank == 0:
            with _gmsh_model("cover-load") as gmsh:
                gmsh.merge(str(path))
                mesh, cell_tags, facet_tags = gmshio.model_to_mesh(gmsh.model, comm, 0, gdim=2)
        else:
            mesh, cell_tags, facet_tags = gmshio.model_to_mesh(None, comm, 0, gdim=2)
    finally:
        gmshio.create_mesh = default_create
    mesh.name = "cover"
    return CoverMesh(mesh, cell_tags, facet_tags, params)


def sector_partition(cells: np.ndarray, x: np.ndarray, nparts: int) -> np.ndarray:
    """Rank of each cell: the ring cut into ``nparts`` angular sectors of equal cell counts.

    Deterministic (the graph partitioners' results vary from run to run, and with them the
    rounding of every sum over a partition boundary) and natural for a ring: each rank holds
    an arc, with 2 radial cuts of a few nodes each. Ties in angle are broken by cell index.
    """
    centroid = x[cells].mean(axis=1)
    angle = np.arctan2(centroid[:, 1], centroid[:, 0])
    order = np.lexsort((np.arange(len(cells)), angle))
    dest = np.empty(len(cells), dtype=np.int32)
    dest[order] = (np.arange(len(cells), dtype=np.int64) * nparts // max(len(cells), 1)).astype(np.int32)
    return dest


def _create_mesh_in_sectors(comm, cells, x, domain):
    """dolfinx.mesh.create_mesh with :func:`sector_partition` (cells ghosted across shared facets)."""
    def part(comm_, nparts, dual_graph, ghosting):
        dest = sector_partition(cells[:, :3], x, nparts) if len(cells) else np.empty(0, dtype=np.int32)
        if not ghosting:
            return dolfinx.cpp.graph.AdjacencyList_int32(dest)
        # owner first, then the ranks owning a facet neighbour (what GhostMode.shared_facet asks for)
        nbrs, offs = dual_graph.array, dual_graph.offsets
        data, offsets = [], [0]
        for c in range(len(dest)):
            ranks = [int(dest[c])] + sorted(set(int(r) for r in dest[nbrs[offs[c]:offs[c + 1]]]) - {int(dest[c])})
            data.extend(ranks)
            offsets.append(len(data))
        return dolfinx.cpp.graph.AdjacencyList_int32(np.array(data, dtype=np.int32), np.array(offsets, dtype=np.int32))
    return dolfinx.mesh.create_mesh(comm, cells, x, domain, ghost_mode=dolfinx.mesh.GhostMode.shared_facet,
                                    partitioner=dolfinx.cpp.mesh.create_cell_partitioner(part))


def tagged_vertices(cm: CoverMesh, tag: int) -> np.ndarray:
    """Sorted unique local geometry-node indices (rows of ``mesh.geometry.x``, owned and ghost) of
    the vertices of the facets carrying ``tag``.

    Facet -> vertex via topology connectivity (1, 0), vertex -> geometry node via
    ``dolfinx.cpp.mesh.entities_to_geometry(mesh, 0, vertices, False)``.
    """
    mesh = cm.mesh
    mesh.topology.create_connectivity(1, 0)
    f2v = mesh.topology.connectivity(1, 0)
    facets = cm.facet_tags.indices[cm.facet_tags.values == tag]
    if len(facets) == 0:
        return np.empty(0, dtype=np.int32)
    vertices = np.unique(np.concatenate([f2v.links(f) for f in facets])).astype(np.int32)
    nodes = dolfinx.cpp.mesh.entities_to_geometry(mesh._mesh, 0, vertices, False)
    return np.unique(nodes.ravel()).astype(np.int32)


def mesh_stats(cm: CoverMesh) -> dict:
    """Global mesh statistics (collective; MPI reductions, ghosts counted once). Lengths in m, area m².

    Keys: elements, nodes, h_min / h_max (shortest / longest edge), min_altitude (smallest triangle
    altitude 2 A / longest edge), area (sum of cell areas), inner_nodes / outer_nodes (distinct
    nodes on the facets tagged :data:`INNER_EDGE` / :data:`OUTER_SURFACE`).
    """
    mesh, comm = cm.mesh, cm.mesh.comm
    tdim = mesh.topology.dim
    x = mesh.geometry.x[:, :2]
    cells = mesh.geometry.dofmap.array.reshape(-1, 3)  # P1 triangles: 3 nodes per cell
    n_owned = mesh.topology.index_map(tdim).size_local
    p0, p1, p2 = x[cells[:, 0]], x[cells[:, 1]], x[cells[:, 2]]
    edges = np.stack([np.linalg.norm(p1 - p0, axis=1), np.linalg.norm(p2 - p1, axis=1),
                      np.linalg.norm(p0 - p2, axis=1)], axis=1)
    e1, e2 = p1 - p0, p2 - p0
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    altitude = 2.0 * area / edges.max(axis=1)
    inf = math.inf
    h_min = comm.allreduce(edges.min() if len(edges) else inf, op=MPI.MIN)
    h_max = comm.allreduce(edges.max() if len(edges) else -inf, op=MPI.MAX)
    alt_min = comm.allreduce(altitude.min() if len(altitude) else inf, op=MPI.MIN)
    total_area = comm.allreduce(float(area[:n_owned].sum()), op=MPI.SUM)

    imap = mesh.geometry.index_map()
    local_to_global = np.asarray(imap.local_to_global(np.arange(imap.size_local + imap.num_ghosts,
                                                                dtype=np.int32)))
    counts = {}
    for name, tag in (("inner_nodes", INNER_EDGE), ("outer_nodes", OUTER_SURFACE)):
        gathered = comm.allgather(local_to_global[tagged_vertices(cm, tag)])
        counts[name] = int(len(np.unique(np.concatenate(gathered))))
    return {"elements": int(mesh.topology.index_map(tdim).size_global),
            "nodes": int(imap.size_global),
            "h_min": float(h_min), "h_max": float(h_max), "min_altitude": float(alt_min),
            "area": float(total_area), **counts}


def stable_dt_estimate(min_altitude: float, E0: float, nu: float, density: float) -> float:
    """Critical explicit time step (s), docs/model.md, "Time integration and energy": dt = L_min / c_d.

    c_d = sqrt((lam + 2 mu) / rho) is the dilatational wave speed with the 3D Lamé constants
    lam = E0 nu / ((1 + nu)(1 - 2 nu)), mu = E0 / (2 (1 + nu)) (plane strain). Units: m, Pa, kg/m³.
    """
    if not min_altitude > 0:
        raise InputError(f"min_altitude = {min_altitude!r} must be > 0")
    if not E0 > 0:
        raise InputError(f"material.E0 = {E0!r} must be > 0")
    if not -1.0 < nu < 0.5:
        raise InputError(f"material.nu = {nu!r} must be in (-1, 0.5)")
    if not density > 0:
        raise InputError(f"material.density = {density!r} must be > 0")
    return float(min_altitude / dilatational_speed(E0 / (2.0 * (1.0 + nu)), E0 / (3.0 * (1.0 - 2.0 * nu)), density))


def write_xdmf(cm: CoverMesh, path: Path) -> None:
    """Write the mesh, cell tags and facet tags to one XDMF file (collective)."""
    mesh = cm.mesh
    mesh.topology.create_connectivity(mesh.topology.dim - 1, mesh.topology.dim)
    with dolfinx.io.XDMFFile(mesh.comm, str(path), "w") as xdmf:
        xdmf.write_mesh(mesh)
        geometry = f"/Xdmf/Domain/Grid[@Name='{mesh.name}']/Geometry"
        xdmf.write_meshtags(cm.cell_tags, geometry)
        xdmf.write_meshtags(cm.facet_tags, geometry)
