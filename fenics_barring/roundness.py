"""How round a cover mesh is: the harmonics, around the circumference, of what the nip sees.

A perfectly round cover looks the same to the nip at every angle φ. A mesh is not perfectly
round: its lumped masses, its outer-node radii and, above all, the stiffness of its irregular
triangles vary with φ, and as the cover turns at f_r each harmonic n of that variation forces the
roll at n f_r (docs/roundness.md). This module measures three such variations, serially, from the
mesh's nodes and triangles (numpy / scipy, no dolfinx, no MPI):

* ``nip_compliance``: C(φ) = wᵀ K⁻¹ w, the work-conjugate (load-weighted mean) inward radial
  displacement of the outer surface under a nip-like load of unit resultant centred at φ, m per
  N/m of width. The load is a Hertz-shaped radial pressure p(s) = 2/(π a) √(1 - (s/a)²) of
  half-width a along the outer arc s; K is the plane-strain elastic stiffness (E, ν) of the
  cover with its inner edge fixed. K is factorised once (scipy ``splu``) and the outer nodes'
  radial flexibility matrix G = Bᵀ K⁻¹ B (one solve per outer node, in blocks) gives C at any
  number of angles: C = diag(Wᵀ G W).
* ``outer_radius``: the radius of the outer nodes, as a curve linear between them in φ.
* ``mass``: the lumped (vertex-quadrature) masses as point masses at their nodes' angles.

Each is reported as relative line amplitudes: for f(φ) = f̄ + Σ f_n cos(nφ + ψ_n), the value
f_n / f̄ for n = 1 … n_max. The sampling of C uses a multiple of the mesh's rotational period
(M for ``sectors = M``, n/2 for the structured variant), so for a periodic mesh every line that is
not a multiple of the period is round-off.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .errors import InputError

#: Half-width of the nip-like load, m (the paper's nip at 50 kN is 6–7.5 mm wide: docs/model.md, "Reference values").
NIP_HALF_WIDTH = 3.0e-3
#: Highest harmonic reported.
N_MAX = 40
#: Fewest load positions around the circumference (rounded up to a multiple of the mesh's period).
MIN_SAMPLES = 4096
#: Outer-node solves per block when building the radial flexibility matrix.
BLOCK = 128


# ----------------------------------------------------------------------------- mesh arrays
def mesh_arrays(path):
    """Nodes and cells of a cached cover mesh file (gmsh MSH, as written by :func:`fenics_barring.mesh.mesh_file`).

    Returns:
        (x, cells, inner, outer): node coordinates (N, 2) in m; triangles (T, 3) as row indices of x;
        sorted node indices on the :data:`~fenics_barring.mesh.INNER_EDGE` and
        :data:`~fenics_barring.mesh.OUTER_SURFACE` physical groups. Only nodes used by a triangle
        are kept.
    """
    from .mesh import COVER, INNER_EDGE, OUTER_SURFACE, _gmsh_model

    with _gmsh_model("roundness") as gmsh:
        gmsh.merge(str(path))
        tags, coords, _ = gmsh.model.mesh.getNodes()
        order = np.argsort(tags)
        tags, xyz = tags[order], coords.reshape(-1, 3)[order]

        def group_nodes(dim, tag, width):
            conn = []
            for entity in gmsh.model.getEntitiesForPhysicalGroup(dim, tag):
                _, _, nodes = gmsh.model.mesh.getElements(dim, entity)
                conn.append(np.asarray(nodes[0], dtype=np.int64).reshape(-1, width))
            return np.searchsorted(tags, np.concatenate(conn))

        tri = group_nodes(2, COVER, 3)
        inner = group_nodes(1, INNER_EDGE, 2)
        outer = group_nodes(1, OUTER_SURFACE, 2)
    used, cells = np.unique(tri, return_inverse=True)
    renumber = np.full(len(tags), -1, dtype=np.int64)
    renumber[used] = np.arange(len(used))
    return (xyz[used, :2].copy(), cells.reshape(-1, 3), np.unique(renumber[inner]), np.unique(renumber[outer]))


def polar_angle(x):
    """Angle φ = atan2(y, x) of each row of x (N, 2), rad in (-π, π]."""
    return np.arctan2(x[:, 1], x[:, 0])


# ----------------------------------------------------------------------------- operators
def triangle_areas(x, cells):
    """Signed areas (T,) of the triangles, m² (positive when counter-clockwise)."""
    e1, e2 = x[cells[:, 1]] - x[cells[:, 0]], x[cells[:, 2]] - x[cells[:, 0]]
    return 0.5 * (e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])


def lumped_mass(x, cells, density=1.0):
    """Vertex-quadrature (= row-sum) lumped P1 mass per node, kg per m of width: ρ A / 3 from each triangle."""
    m = np.zeros(len(x))
    np.add.at(m, cells.ravel(), np.repeat(density * np.abs(triangle_areas(x, cells)) / 3.0, 3))
    return m


def plane_strain_stiffness(x, cells, E, nu):
    """Elastic P1 stiffness (2N × 2N CSR, dofs (u_x, u_y) interleaved), N/m per m of width.

    Plane strain: σ = D ε with D = E / ((1 + ν)(1 - 2ν)) [[1 - ν, ν, 0], [ν, 1 - ν, 0], [0, 0, (1 - 2ν)/2]]
    and engineering shear strain; K_e = A Bᵀ D B for each constant-strain triangle.
    """
    if not E > 0:
        raise InputError(f"material.E0 = {E!r} must be > 0")
    if not -1.0 < nu < 0.5:
        raise InputError(f"material.nu = {nu!r} must be in (-1, 0.5)")
    area = triangle_areas(x, cells)
    p = x[cells]                                                       # (T, 3, 2)
    # gradients of the barycentric shape functions: dN_a/dx = (y_b - y_c) / 2A, dN_a/dy = (x_c - x_b) / 2A
    b = np.stack([p[:, 1, 1] - p[:, 2, 1], p[:, 2, 1] - p[:, 0, 1], p[:, 0, 1] - p[:, 1, 1]], 1) / (2 * area[:, None])
    c = np.stack([p[:, 2, 0] - p[:, 1, 0], p[:, 0, 0] - p[:, 2, 0], p[:, 1, 0] - p[:, 0, 0]], 1) / (2 * area[:, None])
    B = np.zeros((len(cells), 3, 6))
    B[:, 0, 0::2], B[:, 1, 1::2], B[:, 2, 0::2], B[:, 2, 1::2] = b, c, c, b
    D = E / ((1 + nu) * (1 - 2 * nu)) * np.array([[1 - nu, nu, 0], [nu, 1 - nu, 0], [0, 0, (1 - 2 * nu) / 2]])
    Ke = np.abs(area)[:, None, None] * np.einsum("tki,kl,tlj->tij", B, D, B)
    dofs = np.stack([2 * cells, 2 * cells + 1], -1).reshape(-1, 6)
    rows = np.repeat(dofs, 6, axis=1).ravel()
    cols = np.tile(dofs, (1, 6)).ravel()
    n = 2 * len(x)
    return sp.csr_matrix((Ke.ravel(), (rows, cols)), shape=(n, n))


def hertz_loads(phi_nodes, phi0, radius, half_width):
    """Radial nodal loads (n_o × J, dense) of unit-resultant Hertz pressures centred at the angles ``phi0``.

    The outer boundary is taken as linear between its nodes in φ (``phi_nodes``, rad, any order); the
    pressure is p(s) = 2/(π a) √(1 - (s/a)²) with s = ``radius`` (φ - φ0) and a = ``half_width``, m.
    Each column holds the consistent nodal loads ∫ p N_i ds (exact: closed-form integrals), which sum
    to 1 (N/m per N/m of resultant) when the half-width spans at least one node spacing.
    """
    order = np.argsort(phi_nodes)
    phi = phi_nodes[order]
    n_o = len(phi)
    nxt = np.roll(np.arange(n_o), -1)
    seg_a, seg_b = phi, np.where(nxt == 0, phi[0] + 2 * math.pi, phi[nxt])
    W = np.zeros((n_o, len(phi0)))

    def F0(t):  # ∫ √(1 - t²) dt
        return 0.5 * (t * np.sqrt(1 - t * t) + np.arcsin(t))

    def F1(t):  # ∫ t √(1 - t²) dt
        return -(1 - t * t) ** 1.5 / 3.0

    scale = radius / half_width
    for j0 in range(0, len(phi0), 256):
        centre = np.asarray(phi0[j0:j0 + 256])[None, :]
        shift = np.angle(np.exp(1j * (seg_a[:, None] - centre)))          # φ_a - φ0 in (-π, π]
        xa = scale * shift
        xb = xa + scale * (seg_b - seg_a)[:, None]
        lo, hi = np.clip(xa, -1.0, 1.0), np.clip(xb, -1.0, 1.0)
        i0, i1 = F0(hi) - F0(lo), F1(hi) - F1(lo)
        dx = xb - xa
        to_b = (i1 - xa * i0) / dx * (2 / math.pi)
        to_a = (xb * i0 - i1) / dx * (2 / math.pi)
        to_a[nxt] += to_b                                           # nxt is a permutation: no repeats
        W[order, j0:j0 + 256] = to_a
    return W


def _radial_solver(x, cells, inner, outer, E, nu):
    """``solve(F)``: inward radial displacements of the outer nodes (n_o × k) under inward radial nodal
    forces F (n_o × k), the inner edge fixed; one ``splu`` factorisation, solves in blocks of :data:`BLOCK`."""
    K = plane_strain_stiffness(x, cells, E, nu)
    fixed = np.zeros(2 * len(x), dtype=bool)
    fixed[2 * inner], fixed[2 * inner + 1] = True, True
    free = np.flatnonzero(~fixed)
    index = np.full(2 * len(x), -1)
    index[free] = np.arange(len(free))
    lu = spla.splu(K[free][:, free].tocsc())
    n_hat = -x[outer] / np.linalg.norm(x[outer], axis=1)[:, None]     # inward unit normals
    rows = np.stack([index[2 * outer], index[2 * outer + 1]], 1)
    if np.any(rows < 0):
        raise InputError("roundness: an outer-surface node is also on the inner edge")

    def solve(F):
        out = np.empty_like(F)
        for j0 in range(0, F.shape[1], BLOCK):
            j = slice(j0, min(j0 + BLOCK, F.shape[1]))
            rhs = np.zeros((len(free), F[:, j].shape[1]))
            rhs[rows[:, 0]] = n_hat[:, :1] * F[:, j]
            rhs[rows[:, 1]] = n_hat[:, 1:] * F[:, j]
            u = lu.solve(rhs)
            out[:, j] = n_hat[:, :1] * u[rows[:, 0]] + n_hat[:, 1:] * u[rows[:, 1]]
        return out

    return solve


def radial_flexibility(x, cells, inner, outer, E, nu):
    """G (n_o × n_o): inward radial displacement of outer node i under a unit inward force at outer node j,
    m per N/m of width, the inner edge fixed (one factorisation, n_o solves in blocks)."""
    G = _radial_solver(x, cells, inner, outer, E, nu)(np.eye(len(outer)))
    return 0.5 * (G + G.T)


def nip_compliance(x, cells, inner, outer, E, nu, angles, half_width=NIP_HALF_WIDTH):
    """C(φ) at the given ``angles`` (rad): wᵀ K⁻¹ w for the unit Hertz load of :func:`hertz_loads`, m per N/m.

    With fewer angles than outer nodes the loads are solved for directly, else through
    :func:`radial_flexibility` (the cost is then independent of the number of angles)."""
    radius = float(np.mean(np.linalg.norm(x[outer], axis=1)))
    W = hertz_loads(polar_angle(x[outer]), np.asarray(angles, dtype=float), radius, half_width)
    if W.shape[1] < len(outer):
        return np.einsum("ij,ij->j", W, _radial_solver(x, cells, inner, outer, E, nu)(W))
    G = radial_flexibility(x, cells, inner, outer, E, nu)
    return np.einsum("ij,ij->j", W, G @ W)


# ----------------------------------------------------------------------------- harmonics
def sampled_lines(values, n_max=N_MAX):
    """Relative line amplitudes f_n / f̄, n = 1 … n_max, of a function sampled at J equal angular steps."""
    F = np.fft.rfft(np.asarray(values, dtype=float)) / len(values)
    if len(F) <= n_max:
        raise InputError(f"roundness: {len(values)} samples cannot resolve harmonic {n_max}")
    return 2.0 * np.abs(F[1:n_max + 1]) / F[0].real


def point_lines(phi, weights, n_max=N_MAX):
    """Relative line amplitudes of point weights (e.g. masses) at angles ``phi``: 2 |Σ w e^{-inφ}| / Σ w."""
    n = np.arange(1, n_max + 1)[:, None]
    return 2.0 * np.abs(np.exp(-1j * n * phi[None, :]) @ weights) / np.sum(weights)


def curve_lines(phi, values, n_max=N_MAX):
    """Relative line amplitudes of a closed curve f(φ), linear in φ between the samples (exact integrals)."""
    order = np.argsort(phi)
    a, fa = phi[order], values[order]
    b, fb = np.roll(a, -1), np.roll(fa, -1)
    b[-1] += 2 * math.pi
    h = b - a
    mean = np.sum(0.5 * (fa + fb) * h) / (2 * math.pi)
    n = np.arange(1, n_max + 1)[:, None]
    k = -1j * n
    Ea, Eb = np.exp(k * a), np.exp(k * b)
    slope = (fb - fa) / h
    # ∫_a^b (f_a + slope (φ - a)) e^{kφ} dφ
    integral = fa * (Eb - Ea) / k + slope * (h * Eb / k - (Eb - Ea) / k**2)
    return np.abs(integral.sum(axis=1)) / math.pi / mean


# ----------------------------------------------------------------------------- the spectrum
def rotational_period(params):
    """The number of identical sectors the mesh of ``params`` is made of (1: none, a free mesh)."""
    from .mesh import structured_circle_nodes

    if params.structured:
        return structured_circle_nodes(params) // 2
    return int(params.sectors) or 1


def sample_count(period, minimum=MIN_SAMPLES):
    """Load positions around the circumference: the smallest multiple of ``period`` >= ``minimum``."""
    return period * -(-minimum // period)


def spectrum_of_arrays(x, cells, inner, outer, E, nu, period=1, n_max=N_MAX, half_width=NIP_HALF_WIDTH,
                       samples=None):
    """Out-of-roundness spectrum of a cover mesh given as arrays (see :func:`mesh_arrays`); serial.

    Args:
        x, cells, inner, outer: nodes (m), triangles, inner-edge and outer-surface node indices.
        E, nu: Young's modulus (Pa) and Poisson's ratio of the elastic cover (plane strain).
        period: rotational period of the mesh (its sector count, 1 if none): lines at multiples of it
            are expected and are left out of the ``max_*`` figures.
        n_max: highest harmonic.
        half_width: half-width of the nip-like load, m.
        samples: load positions (default :func:`sample_count` of ``period``).

    Returns:
        A JSON-able dict: ``harmonics`` [1 … n_max]; relative line amplitudes ``nip_compliance``,
        ``outer_radius``, ``mass`` (lists); their means ``mean_nip_compliance`` (m per N/m),
        ``mean_outer_radius`` (m), ``mass_per_width`` (kg/m per kg/m³ of density, i.e. the area, m²);
        ``max_nip_compliance`` etc. (the largest line not a multiple of ``period``, and its ``n``);
        ``period_nip_compliance`` and ``period_mass``, the lines at n = ``period`` (when 1 < period
        < samples / 2); ``period``, ``samples``, ``half_width``, ``E``, ``nu``. The relative lines do
        not depend on E (C ∝ 1/E).
    """
    J = int(samples) if samples else sample_count(period)
    angles = 2 * math.pi * np.arange(J) / J
    C = nip_compliance(x, cells, inner, outer, E, nu, angles, half_width)
    phi_out = polar_angle(x[outer])
    radius = np.linalg.norm(x[outer], axis=1)
    keep = np.linalg.norm(x, axis=1) > 0
    mass = lumped_mass(x, cells)
    lines = {"nip_compliance": sampled_lines(C, n_max),
             "outer_radius": curve_lines(phi_out, radius, n_max),
             "mass": point_lines(polar_angle(x[keep]), mass[keep], n_max)}
    n = np.arange(1, n_max + 1)
    odd = n % period != 0 if period > 1 else np.ones(n_max, dtype=bool)
    out = {"harmonics": n.tolist(), "period": int(period), "samples": J, "half_width": float(half_width),
           "E": float(E), "nu": float(nu), "mean_nip_compliance": float(np.mean(C)),
           "mean_outer_radius": float(np.mean(radius)), "mass_per_width": float(mass.sum())}
    if period > 1 and 2 * period < J:  # the first harmonic the periodic mesh does force, n = period
        out["period_nip_compliance"] = float(2 * abs(np.fft.rfft(C)[period]) / abs(np.sum(C)))
        out["period_mass"] = float(point_lines(polar_angle(x[keep]), mass[keep], period)[-1])
    for name, line in lines.items():
        out[name] = [float(v) for v in line]
        i = int(np.argmax(np.where(odd, line, -1.0)))
        out[f"max_{name}"] = float(line[i]) if odd.any() else 0.0
        out[f"max_{name}_n"] = int(n[i]) if odd.any() else 0
    return out


def spectrum(params, E, nu, n_max=N_MAX, half_width=NIP_HALF_WIDTH, samples=None, cache_dir=None):
    """:func:`spectrum_of_arrays` of the (cached) mesh of ``params`` (a :class:`~fenics_barring.mesh.MeshParams`).

    Serial: call it on one rank (e.g. ``errors.on_root(comm, lambda: spectrum(...))``); it reads the
    cached gmsh file (building it if missing), not the distributed dolfinx mesh. Costs one sparse LU
    factorisation and one solve per outer node (about a second for the coarse preset), once: the result is
    stored beside the mesh file (:func:`_stored_spectrum_path`) and read from there by the next call with the same
    mesh, E, ν, n_max, half-width and samples (and this module's source unchanged). A file that cannot be read is
    computed again; one that cannot be written is not stored.
    """
    from .mesh import mesh_file

    path = mesh_file(params, cache_dir)
    stored = _stored_spectrum_path(path, E, nu, n_max, half_width, samples)
    try:
        return json.loads(stored.read_text())
    except (OSError, ValueError):
        pass
    x, cells, inner, outer = mesh_arrays(path)
    out = spectrum_of_arrays(x, cells, inner, outer, E, nu, rotational_period(params), n_max, half_width, samples)
    out["sectors"] = int(params.sectors)
    out["structured"] = bool(params.structured)
    from .io import write_json

    with contextlib.suppress(OSError):  # atomic: a concurrent reader sees the whole file or none
        write_json(stored, out)
    return out


def _stored_spectrum_path(mesh_path: Path, E, nu, n_max, half_width, samples) -> Path:
    """Where :func:`spectrum` stores the spectrum of the mesh file ``mesh_path``: beside it, named by the mesh
    file's name and a digest of the arguments and of this module's source (JSON floats round-trip exactly)."""
    key = json.dumps([repr(float(E)), repr(float(nu)), int(n_max), repr(float(half_width)),
                      None if samples is None else int(samples)])
    digest = hashlib.sha1(key.encode() + Path(__file__).read_bytes()).hexdigest()[:16]
    return Path(mesh_path).with_name(f"{Path(mesh_path).stem}.roundness-{digest}.json")


def format_table(spec, rows=(1, 2, 3, 5, 9, 10, 15, 20, 25, 30, 40)):
    """Lines of text: the spectrum's relative lines at the harmonics ``rows`` and its maxima."""
    lines = [f"out-of-roundness (relative line amplitudes; nip load half-width {1e3 * spec['half_width']:g} mm, "
             f"{spec['samples']} positions, mesh period {spec['period']}):",
             f"{'n':>4} {'nip compliance':>15} {'outer radius':>13} {'lumped mass':>12}"]
    for n in rows:
        if n <= len(spec["harmonics"]):
            i = n - 1
            lines.append(f"{n:>4} {spec['nip_compliance'][i]:>15.3e} {spec['outer_radius'][i]:>13.3e} "
                         f"{spec['mass'][i]:>12.3e}")
    excl = f", n not a multiple of {spec['period']}" if spec["period"] > 1 else ""
    lines.append(f" max over n = 1..{len(spec['harmonics'])}{excl}: nip compliance {spec['max_nip_compliance']:.3e} "
                 f"(n = {spec['max_nip_compliance_n']}), outer radius {spec['max_outer_radius']:.3e}, "
                 f"lumped mass {spec['max_mass']:.3e}")
    if "period_nip_compliance" in spec:
        lines.append(f" at n = {spec['period']} (forced by the mesh's period): nip compliance "
                     f"{spec['period_nip_compliance']:.3e}, lumped mass {spec['period_mass']:.3e}")
    lines.append(f" mean nip compliance {spec['mean_nip_compliance']:.4e} m per N/m")
    return lines
