"""Tests of fenics_barring.mesh: preset counts, tags, area, parallel consistency, cache, validation."""

import dataclasses
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI

from fenics_barring.mesh import (COVER, INNER_EDGE, MIN_SECTORS, OUTER_SURFACE, PRESETS, MeshParams, load_mesh,
                                 mesh_file, mesh_stats, stable_dt_estimate, structured_circle_nodes,
                                 tagged_vertices, write_xdmf)
from fenics_barring.roundness import mesh_arrays

PAPER_ELEMENTS, PAPER_NODES = 27160, 15103
STRUCTURED = MeshParams(structured=True, layers=5)
SECTORS = 64
COARSE_SECTORS = dataclasses.replace(PRESETS["coarse"], sectors=SECTORS)


@pytest.fixture(scope="session")
def cache_dir(tmp_path_factory):
    """A fresh mesh cache, so that every run also exercises the gmsh build."""
    return tmp_path_factory.mktemp("meshes")


@pytest.fixture(scope="session")
def loaded(cache_dir):
    """name -> (CoverMesh, stats) for every preset and the structured variant, loaded on COMM_SELF."""
    out = {}
    for name, params in [*PRESETS.items(), ("structured", STRUCTURED), ("coarse-sectors", COARSE_SECTORS)]:
        cm = load_mesh(params, MPI.COMM_SELF, cache_dir)
        out[name] = (cm, mesh_stats(cm))
    return out


def radial_cell_crossings(cm, n_angles=720):
    """Cells crossed by the radial segment r..R at each of n_angles angles (serial mesh).

    A triangle away from the origin meets the ray at angle theta iff its angular extent contains
    theta, so this count is exact.
    """
    x = cm.mesh.geometry.x[:, :2]
    cells = cm.mesh.geometry.dofmap.array.reshape(-1, 3)
    phi = np.arctan2(x[:, 1], x[:, 0])[cells]
    counts = []
    for theta in np.linspace(0.0, 2.0 * np.pi, n_angles, endpoint=False) + 1.234e-4:
        d = np.angle(np.exp(1j * (phi - theta)))
        lo, hi = d.min(axis=1), d.max(axis=1)
        counts.append(int(np.sum((lo <= 0) & (hi >= 0) & (hi - lo < np.pi))))
    return np.array(counts)


# ------------------------------------------------------------------------------- presets
def test_paper_counts(loaded):
    s = loaded["paper"][1]
    assert abs(s["elements"] / PAPER_ELEMENTS - 1) < 0.10, s
    assert abs(s["nodes"] / PAPER_NODES - 1) < 0.10, s


def test_medium_about_quarter_of_paper(loaded):
    ratio = loaded["paper"][1]["elements"] / loaded["medium"][1]["elements"]
    assert 3.0 < ratio < 5.0, ratio


def test_coarse_size_and_layers(loaded):
    cm, s = loaded["coarse"]
    assert 2000 <= s["elements"] <= 6000, s
    p = cm.params
    assert max(p.size_inner, p.size_outer) <= p.thickness / 3
    # a radial segment crosses two triangles per element layer: >= 3 layers means >= 6 cells
    assert radial_cell_crossings(cm).min() >= 6


@pytest.mark.parametrize("name", [*PRESETS, "structured", "coarse-sectors"])
def test_area_tags_and_circles(loaded, name):
    cm, s = loaded[name]
    p = cm.params
    R, r = p.outer_radius, p.inner_radius
    assert s["area"] == pytest.approx(math.pi * (R**2 - r**2), rel=1e-3)
    assert set(np.unique(cm.cell_tags.values)) == {COVER}
    assert len(cm.cell_tags.indices) == s["elements"]
    assert set(np.unique(cm.facet_tags.values)) == {INNER_EDGE, OUTER_SURFACE}
    x = cm.mesh.geometry.x
    for tag, radius, key in ((INNER_EDGE, r, "inner_nodes"), (OUTER_SURFACE, R, "outer_nodes")):
        nodes = tagged_vertices(cm, tag)
        assert len(nodes) == s[key] > 100
        assert np.all(np.diff(nodes) > 0)
        np.testing.assert_allclose(np.linalg.norm(x[nodes, :2], axis=1), radius, rtol=0, atol=1e-9)
    # every node on the circles is tagged (no untagged boundary nodes)
    radii = np.linalg.norm(x[:, :2], axis=1)
    assert np.sum(np.abs(radii - r) < 1e-9) == s["inner_nodes"]
    assert np.sum(np.abs(radii - R) < 1e-9) == s["outer_nodes"]
    assert np.all((radii > r - 1e-9) & (radii < R + 1e-9))
    # boundary spacing follows the target sizes (structured: n equal steps on every circle; sectors:
    # a whole number of segments on each sector's arc)
    if p.sectors and not p.structured:
        assert s["inner_nodes"] == p.sectors * round(2 * math.pi * r / p.sectors / p.size_inner)
        assert s["outer_nodes"] == p.sectors * round(2 * math.pi * R / p.sectors / p.size_outer)
    elif not p.structured:
        assert s["inner_nodes"] == pytest.approx(2 * math.pi * r / p.size_inner, rel=0.02)
    assert s["outer_nodes"] == pytest.approx(2 * math.pi * R / p.size_outer, rel=0.05 if p.sectors else 0.02)
    assert 0 < s["min_altitude"] <= s["h_min"] <= s["h_max"]


def test_structured_layers(loaded):
    cm, s = loaded["structured"]
    p = STRUCTURED
    L = p.n_layers
    assert L == 5
    radii = np.linalg.norm(cm.mesh.geometry.x[:, :2], axis=1)
    levels = np.unique(np.round(radii, 9))
    assert len(levels) == L + 1
    # graded: equal steps of ∫dρ/h for h linear in ρ, i.e. layer thicknesses in geometric progression
    # from the inner edge to the outer surface with ratio (size_outer / size_inner)^(1/L), summing to t
    gaps = np.diff(levels)
    np.testing.assert_allclose(gaps[1:] / gaps[:-1], (p.size_outer / p.size_inner) ** (1 / L), rtol=1e-6)
    assert gaps.sum() == pytest.approx(p.thickness, abs=1e-9)
    n = s["outer_nodes"]
    assert n % 2 == 0
    assert s["inner_nodes"] == n and s["nodes"] == n * (L + 1) and s["elements"] == 2 * n * L
    assert np.all(radial_cell_crossings(cm, n_angles=90) == 2 * L)


def test_structured_auto_layers():
    # round(∫_r^R dρ / h(ρ)) with h linear from size_inner to size_outer (numerical quadrature here)
    for kwargs in ({}, {"size_outer": 0.005}, {"size_outer": 1.5e-3, "size_inner": 2e-3}, {"size_inner": 7.5e-4}):
        p = MeshParams(structured=True, **kwargs)
        rho = np.linspace(p.inner_radius, p.outer_radius, 100001)
        h = p.size_inner + (p.size_outer - p.size_inner) * (rho - p.inner_radius) / p.thickness
        assert p.n_layers == max(3, round(np.trapz(1 / h, rho))), kwargs
    assert MeshParams(structured=True).n_layers == 8


@pytest.mark.parametrize("size_outer", [0.75e-3, 1.5e-3, 2.2e-3, 1.234e-3, 0.5e-3])
def test_structured_even_nodes_per_circle(size_outer):
    """Every circle of the structured variant has the same even node count (the period-2 diagonal pattern
    closes at the seam: an odd 2πR/h = 1759.3 at the paper size would break it), nearest to 2πR / h;
    with sectors = M a multiple of 2 M."""
    p = MeshParams(structured=True, size_outer=size_outer, size_inner=size_outer)
    n = structured_circle_nodes(p)
    assert n % 2 == 0 and abs(n - 2 * math.pi * p.outer_radius / size_outer) <= 1
    q = dataclasses.replace(p, sectors=SECTORS)
    assert structured_circle_nodes(q) % (2 * SECTORS) == 0
    assert abs(structured_circle_nodes(q) - 2 * math.pi * p.outer_radius / size_outer) <= SECTORS


def test_structured_paper_size_mesh(cache_dir):
    """The structured variant at the paper's sizes: 1760 nodes on each of its 9 circles, graded."""
    x, cells, inner, outer = mesh_arrays(mesh_file(MeshParams(structured=True), cache_dir))
    radii = np.linalg.norm(x, axis=1)
    levels, counts = np.unique(np.round(radii, 9), return_counts=True)
    assert len(levels) == 9 and np.all(counts == 1760)
    assert len(inner) == len(outer) == 1760 and len(cells) == 2 * 1760 * 8
    assert np.diff(levels)[0] > np.diff(levels)[-1]  # 1.0 mm at the inner edge, 0.75 mm outside


# ------------------------------------------------------------------------------- sector meshes
def _rotation_map(x, angle):
    """Index of the node that each node's rotation by ``angle`` lands on (-1 if none within 1e-12 m)."""
    from scipy.spatial import cKDTree
    c, s = math.cos(angle), math.sin(angle)
    rotated = x @ np.array([[c, s], [-s, c]])
    dist, idx = cKDTree(x).query(rotated)
    return np.where(dist < 1e-12, idx, -1)


@pytest.mark.parametrize("name", list(PRESETS))
def test_sector_mesh_is_rotated_copies(cache_dir, name):
    """sectors = 64: the rotation by 2π/64 maps nodes onto nodes and triangles onto triangles, the seams
    are closed (each interior edge in exactly 2 triangles, boundary edges only on the circles), and
    the element count is within 10 % of the free preset's (and of the paper's 27160 for "paper")."""
    p = dataclasses.replace(PRESETS[name], sectors=SECTORS)
    x, cells, inner, outer = mesh_arrays(mesh_file(p, cache_dir))
    to = _rotation_map(x, 2 * math.pi / SECTORS)
    assert np.all(to >= 0) and len(np.unique(to)) == len(x)
    as_set = {tuple(sorted(t)) for t in cells}
    assert {tuple(sorted(t)) for t in to[cells]} == as_set
    edges = np.sort(np.concatenate([cells[:, [0, 1]], cells[:, [1, 2]], cells[:, [2, 0]]]), axis=1)
    unique, count = np.unique(edges, axis=0, return_counts=True)
    assert set(count) <= {1, 2}
    boundary = unique[count == 1]
    radii = np.linalg.norm(x, axis=1)
    on_circle = np.isclose(radii, p.inner_radius, rtol=0, atol=1e-12) | np.isclose(radii, p.outer_radius,
                                                                                      rtol=0, atol=1e-12)
    assert np.all(on_circle[boundary]) and len(boundary) == len(inner) + len(outer)
    assert len(cells) % SECTORS == 0 and len(x) % SECTORS == 0
    free_x, free_cells, _, _ = mesh_arrays(mesh_file(PRESETS[name], cache_dir))
    assert abs(len(cells) / len(free_cells) - 1) < 0.10, (len(cells), len(free_cells))
    if name == "paper":
        assert abs(len(cells) / PAPER_ELEMENTS - 1) < 0.10 and abs(len(x) / PAPER_NODES - 1) < 0.10


def test_tagged_vertices_are_geometry_nodes(loaded):
    """tagged_vertices returns rows of geometry.x, consistent with the facet-geometry map."""
    from dolfinx.cpp.mesh import entities_to_geometry
    cm = loaded["medium"][0]
    facets = cm.facet_tags.indices[cm.facet_tags.values == OUTER_SURFACE]
    via_facets = np.unique(entities_to_geometry(cm.mesh._mesh, 1, facets, False))
    np.testing.assert_array_equal(tagged_vertices(cm, OUTER_SURFACE), via_facets)


def test_sector_partition_holds_whole_sectors(cache_dir):
    """With 64 sectors, the angular partition into 2, 4, 8 or 16 ranks gives each rank 64/nparts whole
    sectors, so the ranks' pieces are exact rotated copies of one another (deterministic, as for any mesh)."""
    from fenics_barring.mesh import sector_partition
    x, cells, _, _ = mesh_arrays(mesh_file(COARSE_SECTORS, cache_dir))
    to = _rotation_map(x, 2 * math.pi / SECTORS)
    for nparts in (2, 4, 8, 16):
        dest = sector_partition(cells, x, nparts)
        np.testing.assert_array_equal(dest, sector_partition(cells, x, nparts))
        assert np.all(np.bincount(dest) == len(cells) // nparts)
        step = to.copy()
        for _ in range(SECTORS // nparts - 1):
            step = to[step]                                   # rotation by 2π/nparts
        pieces = [{tuple(sorted(t)) for t in cells[dest == k]} for k in range(nparts)]
        for k in range(nparts):
            rotated = {tuple(sorted(t)) for t in step[cells[dest == k]]}
            assert rotated == pieces[(k + 1) % nparts]


# ------------------------------------------------------------------------------- parallel
@pytest.mark.mpi
@pytest.mark.slow
def test_two_ranks_match_serial(loaded, cache_dir):
    script = Path(__file__).with_name("mpi_mesh_stats.py")
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1")
    for name in ("medium", "coarse"):
        proc = subprocess.run(["mpirun", "-n", "2", sys.executable, str(script), name, str(cache_dir)],
                              capture_output=True, text=True, env=env, timeout=300,
                              cwd=Path(__file__).parents[1])
        assert proc.returncode == 0, proc.stderr[-3000:]
        par = json.loads(proc.stdout.strip().splitlines()[-1])
        ser = loaded[name][1]
        assert par["ranks"] == 2 and par["radius_error"] < 1e-9
        for key in ("elements", "nodes", "inner_nodes", "outer_nodes"):
            assert par[key] == ser[key], (name, key, par, ser)
        for key in ("area", "h_min", "h_max", "min_altitude"):
            assert par[key] == pytest.approx(ser[key], rel=1e-12), (name, key)


_SECTOR_STATS = """
import dataclasses, json, sys
from mpi4py import MPI
from fenics_barring.mesh import PRESETS, load_mesh, mesh_stats
params = dataclasses.replace(PRESETS["coarse"], sectors=int(sys.argv[1]))
stats = mesh_stats(load_mesh(params, MPI.COMM_WORLD, cache_dir=sys.argv[2]))
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps(stats))
"""


@pytest.mark.mpi
def test_sector_mesh_two_ranks_match_serial(loaded, cache_dir):
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1")
    proc = subprocess.run(["mpirun", "-n", "2", sys.executable, "-c", _SECTOR_STATS, str(SECTORS), str(cache_dir)],
                          capture_output=True, text=True, env=env, timeout=300, cwd=Path(__file__).parents[1])
    assert proc.returncode == 0, proc.stderr[-3000:]
    par, ser = json.loads(proc.stdout.strip().splitlines()[-1]), loaded["coarse-sectors"][1]
    for key in ("elements", "nodes", "inner_nodes", "outer_nodes"):
        assert par[key] == ser[key], key
    for key in ("area", "h_min", "h_max", "min_altitude"):
        assert par[key] == pytest.approx(ser[key], rel=1e-12), key


# ------------------------------------------------------------------------------- cache / io
def test_cache_reuses_file(tmp_path):
    params = PRESETS["coarse"]
    path = mesh_file(params, tmp_path)
    assert path == tmp_path / f"cover-{params.key()}.msh" and path.is_file()
    assert path.read_text().startswith("$MeshFormat\n4.1 ")
    mtime = path.stat().st_mtime_ns
    time.sleep(0.05)
    assert mesh_file(params, tmp_path) == path
    assert path.stat().st_mtime_ns == mtime
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]  # no temp files left


def test_key_is_stable_and_distinguishes():
    a = MeshParams()
    assert a.key() == MeshParams(outer_radius=0.21, thickness=0.007).key()
    assert len(a.key()) == 10 and int(a.key(), 16) >= 0
    assert len({p.key() for p in PRESETS.values()} | {STRUCTURED.key(), a.key()}) == 4
    assert MeshParams(sectors=64).key() != a.key() != MeshParams(sectors=48).key()
    assert MeshParams(structured=True, sectors=64).key() != MeshParams(structured=True).key()
    assert MeshParams(sectors=64).key() == MeshParams(sectors=64.0).key()
    assert MeshParams(layers=4).key() == a.key()  # layers is irrelevant when unstructured
    assert MeshParams(structured=True, layers=8).key() == MeshParams(structured=True).key()  # 8 = automatic


def test_write_xdmf(loaded, tmp_path):
    from dolfinx.io import XDMFFile
    cm, s = loaded["coarse"]
    path = tmp_path / "cover.xdmf"
    write_xdmf(cm, path)
    assert path.is_file() and path.with_suffix(".h5").is_file()
    with XDMFFile(MPI.COMM_SELF, str(path), "r") as f:
        mesh = f.read_mesh(name="cover")
        mesh.topology.create_connectivity(1, 2)
        facets = f.read_meshtags(mesh, name="Facet tags")
    assert mesh.topology.index_map(2).size_global == s["elements"]
    assert np.sum(facets.values == OUTER_SURFACE) == np.sum(cm.facet_tags.values == OUTER_SURFACE)


# ------------------------------------------------------------------------------- validation
@pytest.mark.parametrize("kwargs, field", [
    ({"size_outer": -1.0}, "mesh.size_outer"),
    ({"size_outer": 0.01}, "mesh.size_outer"),
    ({"size_inner": 0.0}, "mesh.size_inner"),
    ({"size_inner": 0.02}, "mesh.size_inner"),
    ({"thickness": 0.0}, "mesh.thickness"),
    ({"thickness": 0.3}, "mesh.thickness"),
    ({"outer_radius": -0.21}, "mesh.outer_radius"),
    ({"layers": -1}, "mesh.layers"),
    ({"layers": 2.5}, "mesh.layers"),
    ({"structured": True, "layers": 2}, "mesh.layers"),
    ({"size_outer": float("nan")}, "mesh.size_outer"),
    ({"size_inner": "1e-3"}, "mesh.size_inner"),
    ({"layers": float("inf")}, "mesh.layers"),
    ({"sectors": 3}, "mesh.sectors"),
    ({"sectors": -64}, "mesh.sectors"),
    ({"sectors": 64.5}, "mesh.sectors"),
    ({"sectors": 5000}, "mesh.sectors"),
    ({"sectors": True}, "mesh.sectors"),
])
def test_bad_parameters(kwargs, field):
    with pytest.raises(ValueError) as info:
        MeshParams(**kwargs)
    message = str(info.value)
    assert message.startswith(field + " = ") and "\n" not in message


def test_size_message_text():
    with pytest.raises(ValueError, match=r"^mesh\.size_outer = -1 must be > 0$"):
        MeshParams(size_outer=-1)
    with pytest.raises(ValueError, match=r"^mesh\.size_outer = 0\.01 must not exceed geometry thickness 0\.007$"):
        MeshParams(size_outer=0.01)


def test_sectors_message_text():
    with pytest.raises(ValueError, match=r"^mesh\.sectors = 3 must be 0 \(a free mesh\) or an integer from 8 to 879 "):
        MeshParams(sectors=3)
    assert MeshParams(sectors=MIN_SECTORS).sectors == MIN_SECTORS == 8


def test_case_sectors_validation():
    from fenics_barring import config
    params = config.load_case("default", ["mesh.sectors=64"]).mesh_params()
    assert params == dataclasses.replace(PRESETS["coarse"], sectors=64)
    for bad in ("3", "-1", "2.5", "true"):
        with pytest.raises(ValueError) as info:
            config.load_case("default", [f"mesh.sectors={bad}"])
        assert str(info.value).startswith("mesh.sectors = ") and "\n" not in str(info.value)


def test_stable_dt_estimate():
    # nu = 0.25: lam + 2 mu = E (1 - nu) / ((1 + nu)(1 - 2 nu)) = 1.2 E
    assert stable_dt_estimate(1e-3, 1e6, 0.25, 1200.0) == pytest.approx(1e-3 / math.sqrt(1.2e6 / 1200))
    assert stable_dt_estimate(2e-3, 1e6, 0.25, 1200.0) == pytest.approx(2 * stable_dt_estimate(1e-3, 1e6, 0.25, 1200.0))
    for bad in [(0.0, 1e6, 0.3, 1e3), (1e-3, -1.0, 0.3, 1e3), (1e-3, 1e6, 0.5, 1e3), (1e-3, 1e6, 0.3, 0.0)]:
        with pytest.raises(ValueError):
            stable_dt_estimate(*bad)


def test_gmsh_4_8_is_not_asked_anything_before_it_is_initialised():
    """gmsh 4.8 answers an API call made before initialize() through its error handler, which reads options not
    set yet and can end the process with exit status 1 and no message: mesh._gmsh_start initialises first."""
    from types import SimpleNamespace

    from fenics_barring import mesh

    def fake(models, current):
        calls = []

        def asked(answer):
            def call():
                assert calls[:1] == ["initialize"], f"gmsh asked before initialize(): {calls}"
                return answer
            return call

        class Option:
            def __getattr__(self, name):
                raise AssertionError(f"gmsh.option.{name} asked before it is needed")

        gmsh = SimpleNamespace(initialize=lambda readConfigFiles: calls.append("initialize"), option=Option(),
                               model=SimpleNamespace(list=asked(models), getCurrent=asked(current)))
        return gmsh, calls

    gmsh, calls = fake([""], "")
    assert mesh._gmsh_start(gmsh) is True and calls == ["initialize"]    # a fresh start: ours to finalise
    gmsh, calls = fake(["", "caller"], "caller")
    assert mesh._gmsh_start(gmsh) is False                                  # the caller's gmsh: left running


@pytest.mark.slow
def test_a_running_gmsh_is_left_running(tmp_path):
    """An already initialised gmsh is left running (and its current model current); gmsh's import-time SIGINT
    override is undone (in a fresh interpreter, where the mesh module is the first to import gmsh)."""
    import gmsh
    gmsh.initialize()
    try:
        gmsh.model.add("caller")
        mesh_file(MeshParams(size_outer=3e-3, size_inner=3e-3), tmp_path)
        assert gmsh.model.getCurrent() == "caller"
        assert "caller" in gmsh.model.list()
    finally:
        gmsh.finalize()
    script = ("import signal, sys\nfrom mpi4py import MPI\nbefore = signal.getsignal(signal.SIGINT)\n"
              "from fenics_barring.mesh import MeshParams, load_mesh\n"
              f"load_mesh(MeshParams(size_outer=3e-3, size_inner=3e-3), MPI.COMM_SELF, {str(tmp_path)!r})\n"
              "assert 'gmsh' in sys.modules and signal.getsignal(signal.SIGINT) is before\nprint('same')")
    res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0 and res.stdout.strip() == "same", res.stderr[-2000:]
