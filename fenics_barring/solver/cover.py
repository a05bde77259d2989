"""The discrete cover, built once per run (:class:`Cover`: mesh with the imperfect reference geometry,
spaces, strain operator, node sets, lumped mass, the stable step and the numerical damping), and the
per-cell material state the force paths advance (:class:`MaterialState`)."""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
from dolfinx import fem, la
from mpi4py import MPI

from fenics_barring import imperfections, kernels, kinematics, material, numerical_damping, stability
from fenics_barring.forms import Spaces, StrainOperator, ghost_accumulate, lumped_mass
from fenics_barring.mesh import INNER_EDGE, OUTER_SURFACE, load_mesh, mesh_stats, stable_dt_estimate

log = logging.getLogger("fenics_barring")


@dataclass
class MaterialState:
    """Per owned cell: strain (ε_xx, ε_yy, ε_xy) of the last evaluation, h (n, m_g, 3), v (n, m_k);
    for the rate kinematics also the gradient Hp (n, 2, 2) and the frame (n, 2) (cos α, sin α) of
    the last evaluation (:func:`fenics_barring.kinematics.rate_increment`; the total forms leave them).

    ``eps`` holds the strain the Prony law acts on: E, ε, or a rate form's corotated strain ê.
    Hp and frame default to the undeformed start: Hp = 0, frame (1, 0) (α = 0). ``visc`` (n, 3) is the
    numerical damping's viscous stress (xx, yy, xy) of the last advancing evaluation (Pa, 0 at the start;
    :mod:`fenics_barring.numerical_damping`), for the booking of its dissipation.
    """

    eps: np.ndarray
    h: np.ndarray
    v: np.ndarray
    Hp: np.ndarray | None = None
    frame: np.ndarray | None = None
    visc: np.ndarray | None = None

    def __post_init__(self):
        n = self.eps.shape[0]
        if self.visc is None:
            self.visc = np.zeros((n, 3))
        if self.Hp is None:
            self.Hp = np.zeros((n, 2, 2))
        if self.frame is None:
            self.frame = np.zeros((n, 2))
            self.frame[:, 0] = 1.0

    @classmethod
    def zeros(cls, n_cells: int, prony: material.Prony) -> "MaterialState":
        return cls(np.zeros((n_cells, 3)), np.zeros((n_cells, len(prony.g), 3)),
                   np.zeros((n_cells, len(prony.k))))

    def free_energy(self, prony: material.Prony, area: np.ndarray) -> float:
        """Σ ψ A over the owned cells (J/m); compiled (kernels.free_energy = material.free_energy_density)."""
        return float(kernels.free_energy(self.eps, self.h, self.v, prony.G0, prony.K0, np.asarray(prony.g, float),
                                         np.asarray(prony.k, float), area))


class Cover:
    """The discrete cover, built once per run: mesh, spaces, operators, node sets, mass, dt.

    Args:
        case: the case.
        mating: build the covered mating roll's cover (``[mating_roll]`` inner_radius, its
            ``[mating_roll.material]`` and ``[mating_roll.mesh]``: :meth:`~fenics_barring.config.case.Case.
            mating_mesh_params`), round (the case's imperfections are the upper cover's), in the frame of
            the mating roll's own centre; default the upper roll's cover.
    """

    def __init__(self, case, comm: MPI.Comm = MPI.COMM_WORLD, mating: bool = False):
        self.case, self.comm = case, comm
        self.mesh_data = load_mesh(case.mating_mesh_params() if mating else case.mesh_params(), comm)
        if not mating:
            # the stress-free reference geometry of the imperfect cover (docs/model.md, "Roundness and
            # imperfections"), before any operator
            g = case.geometry
            x = self.mesh_data.mesh.geometry.x
            x[:] = imperfections.reference_geometry(x, case.imperfection, g.inner_radius, g.outer_radius)
        self.stats = mesh_stats(self.mesh_data)
        self.spaces = sp = Spaces(self.mesh_data.mesh)
        self.material = mat = case.mating_material if mating else case.material
        self.prony = material.Prony.from_material(mat)
        self.X = sp.node_coordinates()
        self.mass = lumped_mass(sp, mat.density)
        self.area = sp.cell_areas()
        self.kinematics = case.solver.kinematics
        B = StrainOperator(sp)
        # the per-cell strain operator (kernels.pack_strain_operator): the fast kernel's and kinematics.cell_gradients'
        self.cell_nodes, self.cell_geo = kernels.pack_strain_operator(B.indptr, B.indices, B.data, self.area)
        del B
        ft = self.mesh_data.facet_tags
        V = sp.V
        self.mesh_data.mesh.topology.create_connectivity(1, 2)
        self.tied = np.flatnonzero(_tagged_nodes(V, ft, INNER_EDGE)).astype(np.int64)
        self.is_outer = _tagged_nodes(V, ft, OUTER_SURFACE)
        free = np.ones(sp.n_local, dtype=np.bool_)
        free[self.tied] = False
        self.free = np.flatnonzero(free).astype(np.int64)
        owned = lambda idx: idx[idx < sp.n_owned]  # noqa: E731
        self.tied_owned = owned(self.tied)
        self.cover_mass = comm.allreduce(float(self.mass[: sp.n_owned].sum()), op=MPI.SUM)
        self.tied_mass = comm.allreduce(float(self.mass[self.tied_owned].sum()), op=MPI.SUM)
        self.tied_moment = comm.allreduce(self.mass[self.tied_owned] @ self.X[self.tied_owned], op=MPI.SUM)
        # stable step (docs/model.md, "Time integration and energy"): L_min/c_d and 2/ω_max
        # of M⁻¹K (power iteration)
        self.dt_estimate = stable_dt_estimate(self.stats["min_altitude"], mat.E0, mat.nu, mat.density)
        self.stable_step = case.solver.stable_step
        if self.stable_step == "power":
            self.omega_max, history = stability.omega_max(V, self.mass, self.tied, mat.E0, mat.nu)
            self.dt_power = stability.critical_step(self.omega_max)
            self.dt_bound = self.dt_power
            change = abs(history[-1] / history[-11] - 1.0) if len(history) > 10 else float("nan")
            log.info("stable step: 2/ω_max = %.4g s (ω_max = %.5g rad/s of M⁻¹K, %d power iterations, last 10 "
                     "changed it by %.1e), %.3f x L_min/c_d = %.4g s", self.dt_power, self.omega_max,
                     len(history), change, self.dt_power / self.dt_estimate, self.dt_estimate)
        else:
            self.omega_max = self.dt_power = None
            self.dt_bound = self.dt_estimate
        # numerical damping (docs/model.md, "Numerical damping"): the cells' characteristic length, c_d,
        # and the damped stable step
        sv = case.solver
        self.bulk_viscosity, self.stiffness_damping = tuple(sv.bulk_viscosity), float(sv.stiffness_damping)
        self.damped = numerical_damping.is_on(sv)
        self.char_length = numerical_damping.characteristic_length(self.cell_geo)
        self.c_d = material.dilatational_speed(self.prony.G0, self.prony.K0, mat.density)
        omega_top = self.omega_max if self.omega_max is not None else 2.0 / self.dt_estimate
        if self.damped:
            xi = numerical_damping.damping_ratio(self.bulk_viscosity[0], self.stiffness_damping, omega_top)
            self.dt_bound *= numerical_damping.step_factor(xi)
            log.info("numerical damping: bulk viscosity [%g, %g], stiffness damping %g s: ξ = %.4g of critical at "
                     "ω_max = %.5g rad/s, stable step reduced by %.4f to %.4g s", *self.bulk_viscosity,
                     self.stiffness_damping, xi, omega_top, numerical_damping.step_factor(xi), self.dt_bound)
        self.undamped = numerical_damping.undamped_warning(case, omega_top, mat)
        if self.undamped:
            log.warning(self.undamped)
        self.dt = stability.round_down(case.solver.safety_factor * self.dt_bound)
        if case.solver.safety_factor > 1.0:
            log.warning("solver.safety_factor = %g puts the time step above the stable bound: expect the "
                        "instability guard to stop the run", case.solver.safety_factor)

    @property
    def n_cells(self) -> int:
        return self.spaces.n_cells

    def cell_gradients(self, u: np.ndarray) -> np.ndarray:
        """(n_cells, 2, 2) body-frame displacement gradients H = ∂u/∂X of the displacements u (n_local, 2)."""
        return kinematics.cell_gradients(self.cell_nodes, self.cell_geo, u)


def _tagged_nodes(V, facet_tags, tag) -> np.ndarray:
    """(n_local,) bool: nodes on facets with ``tag``, the same on every rank that holds the node.

    A rank knows the tags of its own facets only, so a ghost node whose tagged facets all
    belong to another rank would be missed; the flags are therefore summed onto the owners
    and copied back to the ghosts.
    """
    vec = la.create_petsc_vector(V.dofmap.index_map, 1)
    with vec.localForm() as loc:
        loc.set(0.0)
        loc.array[fem.locate_dofs_topological(V, 1, facet_tags.find(tag))] = 1.0
    ghost_accumulate(vec)
    with vec.localForm() as loc:
        flags = loc.array > 0.5
    vec.destroy()
    return flags
