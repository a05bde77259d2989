"""Nip stiffness of the cover from a static FE contact solve (elastic cover, rigid lower cylinder).

The static problem is the explicit model's own discrete problem at rest: the same mesh,
the same P1 stiffness of the instantaneous moduli (E0, ν; :func:`fenics_barring.stability.
elastic_stiffness`, a UFL form assembled by dolfinx), the inner edge tied to the rigid core
and the same node-to-rigid-circle contact of the outer-surface nodes — solved exactly
instead of by damped dynamics:

* The core approaches the lower cylinder by δ (m, δ = −y, positive down): the tied nodes
  are displaced by δ ĉ, ĉ the unit vector from the roll centre towards the lower
  cylinder's centre c. A rigid translation costs no strain, so the free nodes are
  u_f = δ ĉ + Z λ with Z = K_ff⁻¹ N: λ_i ≥ 0 (N/m per width) are the contact forces of the
  candidate outer nodes along their normals n_i = (X_i − c)/|X_i − c|, N holds the normals.
* Gaps, linear in u (the error is |u_t|²/(2 R_l) ≈ 1e-10 m): g_i = g0_i − a_i δ + (C λ)_i
  with g0_i = |X_i − c| − R_l, a_i = −n_i·ĉ ≈ 1 and the contact compliance C = Nᵀ K_ff⁻¹ N.
* Signorini conditions g ≥ 0, λ ≥ 0, gᵀλ = 0: a linear complementarity problem with a
  symmetric positive-definite C, solved exactly as the non-negative least-squares problem
  min_λ≥0 |Lᵀλ + L⁻¹q|² (C = LLᵀ, q = g0 − a δ; :func:`scipy.optimize.nnls`).
* The cover pushes the core up with F_c(δ) = W Σ a_i λ_i (N, W the axial width); the
  support spring acts in parallel, so the static load is F(δ) = F_c(δ) + k δ. A mating roll on its own
  spring k_l (``mating_roll.support = "spring"``) gives way by F_c/k_l, so the core sits at δ + F_c/k_l and
  F(δ) = F_c(δ) + k (δ + F_c(δ)/k_l): the nip carries the load the pair shares, and the tangent nip
  stiffness is k_n = (dF/dδ − k)/(1 + k/k_l) (δ stays the approach of the two surfaces).

K_ff is factorised once (:func:`scipy.sparse.linalg.splu`); each δ costs one small NNLS,
so a whole load–deflection curve takes milliseconds after the factorisation.

Node placement. The nip holds only a few surface nodes on a coarse mesh (2–3 at 2.2 mm
spacing), so at rest the stiffness depends on where they sit relative to the nip centre.
Under rotation the nodes pass through the nip and the explicit model sees the average.
Every quantity is therefore computed for ``placements`` positions of the nip spread
uniformly over one surface-node spacing (placement 0 is the explicit model at θ = 0: the
lower cylinder straight below the roll), and the placement-averaged load–deflection
curve F̄(δ) gives the rolling values. The nip stiffness k_n is the tangent dF̄_c/dδ at
the working load (central difference over ±``load_step`` of the load); the fixed-contact-set
stiffness W aᵀC_AA⁻¹a of each placement is reported beside it.

Perturbation field. With the active set A held, a change dδ moves the cover by
φ dδ, φ = ĉ + Z_A C_AA⁻¹ a_A (m/m); its strain field ε_φ localises around the nip. Its
angular autocorrelation, in polar components so that it is the same tensor on a material
element that has turned by Δ,

    R_G(Δ) = W ∫ 2G0 e_φ(r, ψ) : e_φ(r, ψ − Δ) dA,   R_K(Δ) = W ∫ K0 φ_φ(r, ψ) φ_φ(r, ψ − Δ) dA

(e deviatoric, φ = tr ε, ψ the angle from the nip centre, N/m), is the memory kernel of
the delay model (:mod:`fenics_barring.predict`); R_G(0) + R_K(0) is the fixed-set stiffness.
It is sampled on a polar grid over ±``sector`` rad around the nip and averaged over the
placements. Units: SI; forces and stiffnesses for the full width (N, N/m).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

log = logging.getLogger("fenics_barring")

#: bump when the nip computation changes, so that cached results are recomputed
NIP_VERSION = 2

#: default loads of the load–deflection curve, N (full width)
DEFAULT_LOADS = (40e3, 45e3, 50e3, 55e3, 60e3)


def cache_dir() -> Path:
    """Directory of the cached nip results: ~/.cache/fenics_barring/nip."""
    return Path.home() / ".cache" / "fenics_barring" / "nip"


@dataclass
class NipResult:
    """The static nip of one (mesh, elastic moduli, geometry, support spring, load).

    Forces and stiffnesses are for the full width (N, N/m); lengths in m; angles in rad.

    Attributes:
        key: cache key of the inputs.
        load: working load F (N).
        E, nu: Young's modulus (Pa) and Poisson's ratio of the static solve.
        spring: support stiffness k (N/m), in parallel with the nip.
        mass: modal mass of the vertical mode (kg): the core plus Σ m_i |φ_i|² of the cover.
        total_mass: core + cover (kg).
        loads: loads of the load–deflection curve (N).
        deflection: (placements, loads) core approach δ at each load (m).
        deflection_mean: δ̄(F) of the placement-averaged curve (m).
        static_deflection: δ̄ at the working load (m).
        stiffness: tangent nip stiffness k_n = dF̄_c/dδ at the working load, spring excluded (N/m).
        stiffness_fixed_set: (placements,) W aᵀC_AA⁻¹a at the working load (N/m).
        stiffness_placement0: tangent of placement 0 alone (the explicit model at rest), N/m.
        deflection_placement0: δ of placement 0 at the working load (m).
        mass_placement0: modal mass of placement 0 (kg).
        half_width: (placements,) half the angular extent of the active nodes × R (m), as
            the explicit solver's ``nip_half_width``.
        half_width_moment: (placements,) Hertz-moment half-width 2 sqrt(Σλs²/Σλ) (m).
        n_active: (placements,) nodes in contact at the working load.
        kernel_dpsi: angular spacing of the kernel grid (rad).
        kernel_shear, kernel_bulk: R_G(Δ), R_K(Δ) for Δ = 0, dψ, 2dψ, … (N/m), placement
            average, scaled so that R_G(0) + R_K(0) = ``stiffness``.
        kernel_raw_zero: the unscaled R_G(0) + R_K(0) (N/m), a check of the sampling against
            the mean fixed-set stiffness.
        placements: number of nip positions averaged.
        node_spacing: mean angular spacing of the outer-surface nodes (rad).
        radius: outer radius R (m).
        mesh: elements and nodes.
        wall_s: seconds the computation took.
    """

    key: str
    load: float
    E: float
    nu: float
    spring: float
    mass: float
    total_mass: float
    loads: list
    deflection: list
    deflection_mean: list
    static_deflection: float
    stiffness: float
    stiffness_fixed_set: list
    stiffness_placement0: float
    deflection_placement0: float
    mass_placement0: float
    half_width: list
    half_width_moment: list
    n_active: list
    kernel_dpsi: float
    kernel_shear: list
    kernel_bulk: list
    kernel_raw_zero: float
    placements: int
    node_spacing: float
    radius: float
    mesh: dict
    wall_s: float

    # -- derived -----------------------------------------------------------------------------
    @property
    def frequency(self) -> float:
        """Nipped vertical eigenfrequency f_n = sqrt((k + k_n)/m) / 2π (Hz), placement average."""
        return math.sqrt((self.spring + self.stiffness) / self.mass) / (2.0 * math.pi)

    @property
    def frequency_placement0(self) -> float:
        """f_n of placement 0 alone (Hz): the explicit model at rest (θ = 0)."""
        return math.sqrt((self.spring + self.stiffness_placement0) / self.mass_placement0) / (2.0 * math.pi)

    @property
    def nip_width(self) -> float:
        """Contact width 2a (m) for the delay model: twice the mean Hertz-moment half-width."""
        return 2.0 * float(np.mean(self.half_width_moment))

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d.update(frequency_hz=self.frequency, frequency_placement0_hz=self.frequency_placement0,
                 nip_width=self.nip_width)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "NipResult":
        names = {f.name for f in dataclasses.fields(cls)}
        return cls(**{k: v for k, v in d.items() if k in names})

    def summary_lines(self) -> list[str]:
        """Human-readable lines: curve, stiffness, frequency, nip width."""
        spacing = 1e3 * self.node_spacing * self.radius
        lines = [f"static nip: E = {self.E:.5g} Pa, nu = {self.nu:g}, {self.mesh['elements']} elements, "
                 f"{self.placements} nip placements over one node spacing ({spacing:.2f} mm)"]
        for F, d in zip(self.loads, self.deflection_mean):
            lines.append(f"  load {F / 1e3:6.1f} kN: core deflection {1e6 * d:7.2f} um (placement mean)")
        kfs = np.asarray(self.stiffness_fixed_set)
        lines += [
            f"  working load {self.load / 1e3:.1f} kN: deflection {1e6 * self.static_deflection:.2f} um, "
            f"{np.mean(self.n_active):.1f} nodes in contact, half-width {1e3 * np.mean(self.half_width):.2f} mm "
            f"(node extent), {1e3 * np.mean(self.half_width_moment):.2f} mm (Hertz moment)",
            f"  nip stiffness k_n = {self.stiffness:.4g} N/m (tangent of the mean curve; fixed contact set "
            f"{kfs.mean():.4g} +- {kfs.std():.2g}); with the spring k + k_n = {self.spring + self.stiffness:.4g} N/m",
            f"  modal mass {self.mass:.2f} kg (total {self.total_mass:.1f} kg): f_n = {self.frequency:.2f} Hz "
            f"(placement 0, the explicit model at rest: {self.frequency_placement0:.2f} Hz, "
            f"deflection {1e6 * self.deflection_placement0:.2f} um)",
        ]
        return lines


def nip_key(case, loads, placements: int, E: float | None = None, sector: float = 0.12) -> str:
    """Cache key (16 hex digits) of everything the nip result depends on."""
    mat = case.material
    d = {"version": NIP_VERSION, "mesh": dataclasses.asdict(case.mesh_params()), "E": float(E or mat.E0),
         "nu": mat.nu, "density": mat.density, "geometry": dataclasses.asdict(case.geometry),
         "spring": case.core.stiffness, "total_mass": case.core.total_mass, "load": case.load.force,
         "loads": [float(x) for x in loads], "placements": int(placements), "sector": float(sector)}
    if case.mating_roll.sprung:  # (a fixed mating roll keeps the keys of the caches written before)
        d["mating_spring"] = case.mating_roll.stiffness
    return hashlib.sha1(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


class StaticCover:
    """The elastic cover on its rigid core, serial, with the contact compliance of its outer nodes.

    Args:
        case: a :class:`fenics_barring.config.Case` (mesh, geometry, material, core).
        E: Young's modulus of the static solve (Pa); default the instantaneous E0.
    """

    def __init__(self, case, E: float | None = None):
        from mpi4py import MPI
        from dolfinx import fem
        from scipy.sparse import csr_matrix
        from scipy.sparse.linalg import splu

        from fenics_barring.forms import Spaces, StrainOperator, lumped_mass
        from fenics_barring.mesh import INNER_EDGE, OUTER_SURFACE, load_mesh, mesh_stats
        from fenics_barring.stability import elastic_stiffness

        self.case = case
        geo, mat = case.geometry, case.material
        self.E = float(E if E is not None else mat.E0)
        self.nu = mat.nu
        self.G0 = self.E / (2.0 * (1.0 + self.nu))
        self.K0 = self.E / (3.0 * (1.0 - 2.0 * self.nu))
        self.width = geo.width
        self.R, self.R_l = geo.outer_radius, geo.lower_radius
        cm = load_mesh(case.mesh_params(), MPI.COMM_SELF)
        self.stats = mesh_stats(cm)
        sp = Spaces(cm.mesh)
        V = sp.V
        self.X = sp.node_coordinates()
        n = self.X.shape[0]
        self.mass = lumped_mass(sp, mat.density)  # kg/m per node
        cm.mesh.topology.create_connectivity(1, 2)
        ft = cm.facet_tags
        self.tied = np.sort(fem.locate_dofs_topological(V, 1, ft.find(INNER_EDGE)))
        self.outer = np.sort(fem.locate_dofs_topological(V, 1, ft.find(OUTER_SURFACE)))
        free = np.ones(n, dtype=bool)
        free[self.tied] = False
        self.free_nodes = np.flatnonzero(free)
        self.free_dofs = np.column_stack([2 * self.free_nodes, 2 * self.free_nodes + 1]).ravel()
        self.dof_pos = np.full(2 * n, -1, dtype=np.int64)  # global dof -> position among the free dofs
        self.dof_pos[self.free_dofs] = np.arange(self.free_dofs.size)
        Kp = elastic_stiffness(V, self.E, self.nu)
        indptr, indices, data = Kp.getValuesCSR()
        Kp.destroy()
        K = csr_matrix((data, indices, indptr), shape=(2 * n, 2 * n))
        self.K_ff = K[self.free_dofs][:, self.free_dofs].tocsr()  # N/m² per width; tied edge removed
        self.lu = splu(self.K_ff.tocsc())
        B = StrainOperator(sp)
        self.B = csr_matrix((B.data, B.indices, B.indptr), shape=(3 * sp.n_cells, 2 * n))
        self.area = sp.cell_areas()
        # cell geometry (DG0 dof order) for sampling the strain field
        geom = cm.mesh.geometry
        dm = geom.dofmap.array.reshape(-1, 3)
        cell_dof = sp.W.dofmap.list.array.reshape(-1)  # DG0 (block) dof of each cell
        tri = np.empty_like(dm)
        tri[cell_dof] = dm
        self.cell_xy = geom.x[:, :2]
        self.cell_tri = tri
        self.angle_outer = np.arctan2(self.X[self.outer, 1], self.X[self.outer, 0])
        self.node_spacing = 2.0 * math.pi / self.outer.size
        # mass of the whole upper roll, and of the cover (per width)
        self.cover_mass = float(self.mass.sum())
        self._Z = {}

    # -- compliance ----------------------------------------------------------------------------
    def compliance_columns(self, nodes: np.ndarray, normals: np.ndarray) -> np.ndarray:
        """Z = K_ff⁻¹ N (free dofs × len(nodes)): the free-node displacements of unit normal forces."""
        Nm = np.zeros((self.free_dofs.size, len(nodes)))
        for j, (i, nv) in enumerate(zip(nodes, normals)):
            Nm[self.dof_pos[2 * i], j] = nv[0]
            Nm[self.dof_pos[2 * i + 1], j] = nv[1]
        return self.lu.solve(Nm)

    def placement(self, phi: float, reach: float = 0.07) -> "NipPlacement":
        """The contact problem with the nip at angle −π/2 + ``phi`` (rad), candidates within ±``reach`` rad."""
        return NipPlacement(self, phi, reach)

    def cell_strains(self, u_flat: np.ndarray) -> np.ndarray:
        """(n_cells, 3) tensor strains (ε_xx, ε_yy, ε_xy) of nodal displacements (2 n,) (m)."""
        e = (self.B @ u_flat).reshape(-1, 3) / self.area[:, None]
        e[:, 2] *= 0.5
        return e


class NipPlacement:
    """The contact problem for one position of the nip (see the module docstring)."""

    def __init__(self, cover: StaticCover, phi: float, reach: float):
        self.cover, self.phi = cover, float(phi)
        alpha = -0.5 * math.pi + self.phi
        self.alpha = alpha
        self.chat = np.array([math.cos(alpha), math.sin(alpha)])
        self.centre = (cover.R + cover.R_l) * self.chat
        dang = np.angle(np.exp(1j * (cover.angle_outer - alpha)))
        sel = np.abs(dang) < reach
        self.nodes = cover.outer[sel]
        self.s = cover.R * dang[sel]  # arc coordinate from the nip centre (m)
        d = cover.X[self.nodes] - self.centre
        dist = np.linalg.norm(d, axis=1)
        self.normals = d / dist[:, None]
        self.g0 = dist - cover.R_l
        self.a = -(self.normals @ self.chat)
        self.Z = cover.compliance_columns(self.nodes, self.normals)
        rows = np.column_stack([cover.dof_pos[2 * self.nodes], cover.dof_pos[2 * self.nodes + 1]])
        C = (self.Z[rows[:, 0]] * self.normals[:, 0:1] + self.Z[rows[:, 1]] * self.normals[:, 1:2])
        self.C = 0.5 * (C + C.T)  # m/(N/m): symmetric to round-off
        self.L = np.linalg.cholesky(self.C)

    def forces(self, delta: float) -> np.ndarray:
        """Contact forces λ (N/m per width, ≥ 0) at the core approach δ (m): the exact LCP solution."""
        from scipy.linalg import solve_triangular
        from scipy.optimize import nnls
        q = self.g0 - self.a * delta
        if np.all(q >= 0.0):
            return np.zeros_like(q)
        b = -solve_triangular(self.L, q, lower=True)
        lam, _ = nnls(self.L.T, b, maxiter=50 * q.size)
        return lam

    def contact_force(self, delta: float) -> float:
        """F_c(δ): the cover's upward force on the core (N, full width)."""
        return self.cover.width * float(self.a @ self.forces(delta))

    def load(self, delta: float) -> float:
        """F(δ) = F_c(δ) + k δ: the load that holds the core at the approach δ (N); with a sprung mating roll
        F_c(δ) + k (δ + F_c(δ)/k_l) (module docstring)."""
        case = self.cover.case
        fc = self.contact_force(delta)
        give = fc / case.mating_roll.stiffness if case.mating_roll.sprung else 0.0
        return fc + case.core.stiffness * (delta + give)

    def deflection(self, load: float) -> float:
        """The approach δ (m) at which F(δ) = ``load`` (N): bracketing root of the monotone F."""
        from scipy.optimize import brentq
        hi = 1e-5
        while self.load(hi) < load:
            hi *= 2.0
        return float(brentq(lambda d: self.load(d) - load, 0.0, hi, xtol=1e-13, rtol=1e-12))

    def active(self, delta: float, tol: float = 0.0) -> np.ndarray:
        return self.forces(delta) > tol

    def fixed_set_stiffness(self, delta: float) -> float:
        """W aᵀ C_AA⁻¹ a of the active set at δ: dF_c/dδ with the contact set held (N/m)."""
        A = self.active(delta)
        if not A.any():
            return 0.0
        return self.cover.width * float(self.a[A] @ np.linalg.solve(self.C[np.ix_(A, A)], self.a[A]))

    def mode(self, delta: float) -> np.ndarray:
        """φ = ∂u/∂δ with the active set at δ held: (n, 2) nodal displacement per unit approach (m/m)."""
        cv = self.cover
        A = self.active(delta)
        phi = np.tile(self.chat, (cv.X.shape[0], 1))
        if A.any():
            dl = np.linalg.solve(self.C[np.ix_(A, A)], self.a[A])
            du = self.Z[:, A] @ dl
            flat = phi.reshape(-1)
            flat[cv.free_dofs] += du
        return phi

    def modal_mass(self, delta: float) -> float:
        """Σ m|φ|² over the whole roll (kg): core (rigid, |φ| = 1) plus the cover's nodes."""
        cv = self.cover
        phi = self.mode(delta)
        core = cv.case.core.total_mass - cv.width * cv.cover_mass
        return core + cv.width * float(cv.mass @ np.einsum("ij,ij->i", phi, phi))

    def half_widths(self, delta: float) -> tuple[float, float, int]:
        """(node-extent half-width, Hertz-moment half-width, active nodes) at δ (m, m, -)."""
        lam = self.forces(delta)
        A = lam > 0
        if not A.any():
            return 0.0, 0.0, 0
        s = self.s[A]
        ext = 0.5 * (s.max() - s.min())
        mom = 2.0 * math.sqrt(float(lam[A] @ s**2) / float(lam[A].sum()))
        return float(ext), float(mom), int(A.sum())

    def perturbation_strain(self, delta: float) -> np.ndarray:
        """Cell strains (n_cells, 3) of the fixed-set mode φ at δ (1/m per m of approach)."""
        return self.cover.cell_strains(self.mode(delta).reshape(-1))

    def kernel(self, delta: float, sector: float = 0.12, dr: float | None = None,
               dpsi: float | None = None) -> tuple[np.ndarray, np.ndarray, float]:
        """(R_G(Δ), R_K(Δ), dψ): angular autocorrelations (N/m) of the perturbation strain, Δ = k dψ ≥ 0.

        Sampled on a polar grid of ``sector`` rad either side of the nip centre; cell strains
        are taken in polar components at each sample point (see the module docstring).
        """
        from matplotlib.tri import Triangulation
        cv = self.cover
        h = cv.case.geometry.thickness
        r_in = cv.R - h
        dr = dr or h / 28.0
        dpsi = dpsi or 0.2e-3 / cv.R
        nr = int(round(h / dr))
        npsi = 2 * int(round(sector / dpsi))
        r = r_in + (np.arange(nr) + 0.5) * (h / nr)
        psi = (np.arange(npsi) - 0.5 * (npsi - 1)) * dpsi
        th = self.alpha + psi
        rr, tt = np.meshgrid(r, th, indexing="ij")
        xs, ys = rr * np.cos(tt), rr * np.sin(tt)
        tri = Triangulation(cv.cell_xy[:, 0], cv.cell_xy[:, 1], cv.cell_tri)
        cell = tri.get_trifinder()(xs.ravel(), ys.ravel()).reshape(xs.shape)
        eps = self.perturbation_strain(delta)
        e = eps[np.maximum(cell, 0)]
        e[cell < 0] = 0.0
        c, s = np.cos(tt), np.sin(tt)
        exx, eyy, exy = e[..., 0], e[..., 1], e[..., 2]
        err = exx * c * c + eyy * s * s + 2 * exy * c * s
        ett = exx * s * s + eyy * c * c - 2 * exy * c * s
        ert = (eyy - exx) * c * s + exy * (c * c - s * s)
        vol = err + ett
        dev = np.stack([err - vol / 3, ett - vol / 3, -vol / 3, math.sqrt(2.0) * ert])  # |·|² = e:e
        w = rr * (h / nr) * dpsi * cv.width  # area × width of each sample
        nfft = 2 * npsi

        def autocorr(a, b_w):  # Σ_r Σ_ψ a(r,ψ) a(r,ψ−Δ) w, Δ ≥ 0 (rows share r, so w is per row)
            fa = np.fft.rfft(a, nfft, axis=-1)
            ac = np.fft.irfft(fa * np.conj(fa), nfft, axis=-1)[..., :npsi]
            return (ac * b_w).sum(axis=tuple(range(ac.ndim - 1)))

        wr = w[:, 0][:, None]
        RG = 2.0 * cv.G0 * sum(autocorr(dev[k], wr) for k in range(4))
        RK = cv.K0 * autocorr(vol, wr)
        return RG, RK, dpsi


def compute_nip(case, loads=DEFAULT_LOADS, placements: int = 16, E: float | None = None,
                load_step: float = 0.05, sector: float = 0.12) -> NipResult:
    """Static load–deflection curve, tangent nip stiffness, modal mass and memory kernel (see module doc).

    Args:
        case: the case (mesh, geometry, material E0/ν/density, core spring and mass, load.force).
        loads: loads of the reported curve (N).
        placements: nip positions averaged over one outer-node spacing.
        E: Young's modulus (Pa); default the instantaneous E0 (the delay model adds the relaxation).
        load_step: the tangent is the central difference over F (1 ± load_step).
        sector: half-angle of the kernel's sampling sector (rad).
    """
    case.require_rigid_mating_roll("the static nip")
    t0 = time.perf_counter()
    cv = StaticCover(case, E)
    F = case.load.force
    k_spring = case.core.stiffness
    phis = (np.arange(placements) + 0.0) * cv.node_spacing / placements
    pls = [cv.placement(p) for p in phis]
    loads = [float(x) for x in loads]

    def mean_curve_deflection(load):
        """δ̄ with mean_φ F(δ̄; φ) = load."""
        from scipy.optimize import brentq
        f = lambda d: np.mean([p.load(d) for p in pls]) - load  # noqa: E731
        hi = 1e-5
        while f(hi) < 0:
            hi *= 2.0
        return float(brentq(f, 0.0, hi, xtol=1e-13, rtol=1e-12))

    defl = [[p.deflection(Fl) for Fl in loads] for p in pls]
    defl_mean = [mean_curve_deflection(Fl) for Fl in loads]
    d_w = mean_curve_deflection(F)
    d_lo, d_hi = mean_curve_deflection(F * (1 - load_step)), mean_curve_deflection(F * (1 + load_step))
    series = 1.0 + k_spring / case.mating_roll.stiffness if case.mating_roll.sprung else 1.0
    k_n = (2 * load_step * F / (d_hi - d_lo) - k_spring) / series
    # per placement, at its own working deflection
    d_p = [p.deflection(F) for p in pls]
    k_fixed = [p.fixed_set_stiffness(d) for p, d in zip(pls, d_p)]
    hw = [p.half_widths(d) for p, d in zip(pls, d_p)]
    masses = [p.modal_mass(d) for p, d in zip(pls, d_p)]
    p0 = pls[0]
    d0_lo, d0_hi = p0.deflection(F * (1 - load_step)), p0.deflection(F * (1 + load_step))
    k0 = (2 * load_step * F / (d0_hi - d0_lo) - k_spring) / series
    RG, RK = None, None
    for p, d in zip(pls, d_p):
        g, kb, dpsi = p.kernel(d, sector)
        RG = g if RG is None else RG + g
        RK = kb if RK is None else RK + kb
    RG, RK = RG / len(pls), RK / len(pls)
    raw0 = float(RG[0] + RK[0])
    scale = k_n / raw0
    res = NipResult(
        key=nip_key(case, loads, placements, E, sector), load=F, E=cv.E, nu=cv.nu, spring=k_spring,
        mass=float(np.mean(masses)), total_mass=case.core.total_mass, loads=loads,
        deflection=defl, deflection_mean=defl_mean, static_deflection=d_w, stiffness=float(k_n),
        stiffness_fixed_set=[float(x) for x in k_fixed], stiffness_placement0=float(k0),
        deflection_placement0=float(d_p[0]), mass_placement0=float(masses[0]),
        half_width=[h[0] for h in hw], half_width_moment=[h[1] for h in hw], n_active=[h[2] for h in hw],
        kernel_dpsi=float(dpsi), kernel_shear=(scale * RG).tolist(), kernel_bulk=(scale * RK).tolist(),
        kernel_raw_zero=raw0, placements=int(placements), node_spacing=float(cv.node_spacing), radius=cv.R,
        mesh={"elements": int(cv.stats["elements"]), "nodes": int(cv.stats["nodes"]),
              "preset": case.mesh.preset},
        wall_s=time.perf_counter() - t0)
    return res


def nip_result(case, loads=DEFAULT_LOADS, placements: int = 16, E: float | None = None,
               use_cache: bool = True, directory: Path | None = None) -> NipResult:
    """:func:`compute_nip`, cached as JSON under ``directory`` (default :func:`cache_dir`) by its inputs' key."""
    case.require_rigid_mating_roll("the static nip")
    key = nip_key(case, loads, placements, E)
    path = Path(directory or cache_dir()) / f"nip-{key}.json"
    if use_cache and path.is_file():
        try:
            res = NipResult.from_dict(json.loads(path.read_text()))
            log.debug("nip result from cache %s", path)
            return res
        except (ValueError, TypeError, KeyError):
            log.warning("ignoring an unreadable nip cache file %s", path)
    res = compute_nip(case, loads, placements, E)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".tmp{id(res)}")
        tmp.write_text(json.dumps(res.to_dict(), indent=1))
        tmp.replace(path)
    except OSError as err:
        log.warning("could not cache the nip result in %s: %s", path, err)
    return res


# ------------------------------------------------------------------------------ cover modes
@dataclass
class CoverModes:
    """Eigenmodes of the cover on its rigid (fixed) core, no contact, no rotation.

    Attributes:
        frequency: (m,) eigenfrequencies (Hz), ascending.
        n: (m,) circumferential wave number of each mode (dominant harmonic of the surface's
            radial and tangential displacement, in angle).
        family: (m,) branch index within its n (0 = the lowest mode with that n); the two
            members of a cos/sin pair carry the same (n, family).
        radial_share: (m,) share of the surface's |u_r|² in |u|² (-).
        critical_speed: (m,) ω_c = 2π f / n (rad/s): the speed at which the backward wave of the
            mode stands still in the lab, i.e. the nip (fixed in the lab) excites it at
            resonance (no gyroscopic or centrifugal correction; inf for n = 0).
        wall_s: seconds of the eigen-solve.
        solver: "slepc" or "scipy".
    """

    frequency: list
    n: list
    family: list
    radial_share: list
    critical_speed: list
    wall_s: float
    solver: str

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def families(self) -> dict:
        """{family: (n list, f list)} with one entry per (n, family) pair (Hz)."""
        out = {}
        seen = set()
        for n, fam, f in zip(self.n, self.family, self.frequency):
            if (n, fam) in seen:
                continue
            seen.add((n, fam))
            out.setdefault(fam, ([], []))
            out[fam][0].append(n)
            out[fam][1].append(f)
        return out

    def summary_lines(self) -> list[str]:
        crit = np.asarray(self.critical_speed)
        fin = np.isfinite(crit)
        lines = [f"cover modes on the rigid core ({len(self.frequency)} modes, {self.solver}, {self.wall_s:.1f} s): "
                 f"{self.frequency[0]:.0f} … {self.frequency[-1]:.0f} Hz"]
        for fam, (ns, fs) in sorted(self.families().items())[:3]:
            order = np.argsort(ns)
            ns, fs = np.asarray(ns)[order], np.asarray(fs)[order]
            pick = [i for i in range(len(ns)) if ns[i] in (0, 1, 2, 5, 10, 20, 40, 60, 80, 100, 150)]
            lines.append(f"  family {fam}: " + ", ".join(f"n={ns[i]}: {fs[i]:.0f} Hz" for i in pick)
                         + f" (n up to {ns.max()})")
        if fin.any():
            j = int(np.argmin(np.where(fin, crit, np.inf)))
            lines.append(f"  lowest critical speed 2 pi f/n = {crit[j]:.0f} rad/s (n = {self.n[j]}, "
                         f"{self.frequency[j]:.0f} Hz, family {self.family[j]}), reached at the largest n computed: "
                         "it falls towards c_R/R as n grows")
        return lines


def cover_modes(case, nev: int = 300, solver: str = "slepc") -> CoverModes:
    """The ``nev`` lowest eigenmodes of K φ = ω² M φ of the cover (instantaneous moduli, lumped mass),
    inner edge tied to a fixed rigid core (SLEPc shift-invert, or scipy's eigsh where slepc4py is missing)."""
    t0 = time.perf_counter()
    cv = StaticCover(case)
    m = np.repeat(cv.mass[cv.free_nodes], 2)
    scale = 1.0 / np.sqrt(m)
    from scipy.sparse import diags
    A = (diags(scale) @ cv.K_ff @ diags(scale)).tocsr()
    A.sort_indices()
    vals = vecs = None
    if solver == "slepc":
        try:
            from petsc4py import PETSc
            from slepc4py import SLEPc
        except ImportError:
            solver = "scipy"
    if solver == "slepc":
        from mpi4py import MPI
        Ap = PETSc.Mat().createAIJ(A.shape, csr=(A.indptr.astype(PETSc.IntType), A.indices.astype(PETSc.IntType),
                                                 A.data), comm=MPI.COMM_SELF)
        Ap.assemble()
        eps = SLEPc.EPS().create(MPI.COMM_SELF)
        eps.setOperators(Ap)
        eps.setProblemType(SLEPc.EPS.ProblemType.HEP)
        eps.setDimensions(nev, PETSc.DECIDE)
        eps.setWhichEigenpairs(SLEPc.EPS.Which.TARGET_MAGNITUDE)
        eps.setTarget(0.0)
        st = eps.getST()
        st.setType(SLEPc.ST.Type.SINVERT)
        ksp = st.getKSP()
        ksp.setType("preonly")
        ksp.getPC().setType("lu")
        eps.setTolerances(1e-10, 500)
        eps.solve()
        nconv = eps.getConverged()
        vals, vecs = [], []
        vr = Ap.createVecRight()
        for i in range(min(nconv, nev)):
            lam = eps.getEigenpair(i, vr)
            vals.append(lam.real)
            vecs.append(vr.getArray().copy())
        vals, vecs = np.array(vals), np.array(vecs).T
        eps.destroy()
        Ap.destroy()
    else:
        from scipy.sparse.linalg import eigsh
        vals, vecs = eigsh(A, k=nev, sigma=0.0, which="LM")
    order = np.argsort(vals)
    vals, vecs = vals[order], vecs[:, order]
    freq = np.sqrt(np.maximum(vals, 0.0)) / (2 * math.pi)
    # surface harmonics: u on the outer nodes, in polar components, interpolated on a uniform angle grid
    X = cv.X[cv.outer]
    th = np.arctan2(X[:, 1], X[:, 0])
    srt = np.argsort(th)
    th, nodes = th[srt], cv.outer[srt]
    pos = cv.dof_pos
    grid = np.linspace(-math.pi, math.pi, 1024, endpoint=False)
    ns, shares = [], []
    for j in range(vecs.shape[1]):
        phi = vecs[:, j] * scale
        ux, uy = phi[pos[2 * nodes]], phi[pos[2 * nodes + 1]]
        ur = ux * np.cos(th) + uy * np.sin(th)
        ut = -ux * np.sin(th) + uy * np.cos(th)
        spec = sum(np.abs(np.fft.rfft(np.interp(grid, th, u, period=2 * math.pi))) ** 2 for u in (ur, ut))
        ns.append(int(np.argmax(spec)))
        shares.append(float(np.sum(ur**2) / max(np.sum(ur**2 + ut**2), 1e-300)))
    fam, count = [], {}
    i = 0
    while i < len(freq):  # pairs of (nearly) equal frequency and equal n are one travelling-wave family member
        n = ns[i]
        k = count.get(n, 0)
        fam.append(k)
        if n > 0 and i + 1 < len(freq) and ns[i + 1] == n and abs(freq[i + 1] / freq[i] - 1) < 2e-3:
            fam.append(k)
            i += 1
        count[n] = k + 1
        i += 1
    crit = [2 * math.pi * f / n if n > 0 else float("inf") for f, n in zip(freq, ns)]
    return CoverModes(freq.tolist(), ns, fam, shares, crit, time.perf_counter() - t0, solver)
