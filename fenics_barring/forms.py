"""Discrete operators of the P1 cover, defined once in UFL and compiled once per run.

Everything here is per unit axial width (plane strain): masses in kg/m, forces in N/m.

* :func:`lumped_mass`: vertex-quadrature mass ∫ ρ 1·v dx, which for P1 equals the row-sum
  lumped mass; one value per node (both components are equal).
* :class:`StrainOperator`: the matrix B of ∫ ε_v(u)·τ dx with τ in a DG0 vector space
  (dim 3) and ε_v = (ε_xx, ε_yy, 2 ε_xy). For P1, B u is the cell area times the cell's
  (constant) strain, and Bᵀ s maps cell stresses s = (σ_xx, σ_yy, σ_xy) to the nodal
  internal forces of ∫ σ : ε(v) dx. The fast path reads its CSR arrays.
* :class:`InternalForceForm`: the readable reference (the oracle): interpolate the cell
  displacement gradients ∇u into DG0, and assemble ∫ P : ∇v dx from a DG0 stress Function
  P (the first Piola-Kirchhoff stress, :mod:`fenics_barring.kinematics`) with dolfinx every step.

Index conventions: nodes are the dofs of the blocked P1 space V (block size 2), local
numbering with ghosts last (``V.dofmap.index_map``); cells are the dofs of the DG0 space
(local owned ones, ``W.dofmap.index_map.size_local``). Ghost cells are never assembled.
"""

from __future__ import annotations

import numpy as np
import ufl
from dolfinx import fem, la
from petsc4py import PETSc

import dolfinx.fem.petsc  # noqa: F401  (registers fem.petsc)


def eps_v(w):
    """Engineering strain vector (ε_xx, ε_yy, 2 ε_xy) of a displacement field."""
    e = ufl.sym(ufl.grad(w))
    return ufl.as_vector([e[0, 0], e[1, 1], 2 * e[0, 1]])


def ghost_accumulate(vec: PETSc.Vec) -> None:
    """Add ghost contributions to their owners, then copy the owners' sums back to the ghosts."""
    vec.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    vec.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)


class Spaces:
    """The function spaces of the cover: V (P1 vector), W (DG0, 3 strain/stress components)."""

    def __init__(self, msh):
        self.mesh = msh
        self.V = fem.VectorFunctionSpace(msh, ("CG", 1))
        self.W = fem.VectorFunctionSpace(msh, ("DG", 0), dim=3)
        imap = self.V.dofmap.index_map
        self.n_owned = imap.size_local
        self.n_local = imap.size_local + imap.num_ghosts
        self.n_cells = self.W.dofmap.index_map.size_local

    def node_coordinates(self) -> np.ndarray:
        """(n_local, 2) reference coordinates X of the nodes (m), ghosts bitwise equal to their owners.

        ``tabulate_dof_coordinates`` pushes reference points forward cell by cell, so a node
        shared by two ranks can come out one ulp apart on each; the ranks then advance two
        slightly different copies of the same node. The owners' values are copied to the ghosts.
        """
        vec = la.create_petsc_vector(self.V.dofmap.index_map, 2)
        with vec.localForm() as loc:
            loc.array[:] = self.V.tabulate_dof_coordinates()[:, :2].ravel()
        vec.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        with vec.localForm() as loc:
            X = loc.array.reshape(-1, 2).copy()
        vec.destroy()
        return X

    def cell_areas(self) -> np.ndarray:
        """(n_cells,) cell areas (m²) in DG0 dof order, from the UFL form ∫ τ_0 dx."""
        tau = ufl.TestFunction(self.W)
        vec = fem.petsc.assemble_vector(fem.form(tau[0] * ufl.dx))
        return vec.array.reshape(-1, 3)[:, 0].copy()


def lumped_mass(spaces: Spaces, density: float) -> np.ndarray:
    """(n_local,) lumped nodal mass per unit width (kg/m), owners and ghosts complete."""
    V = spaces.V
    v = ufl.TestFunction(V)
    one = ufl.as_vector([1.0, 1.0])
    dxv = ufl.dx(metadata={"quadrature_rule": "vertex"})
    vec = fem.petsc.assemble_vector(fem.form(density * ufl.inner(one, v) * dxv))
    ghost_accumulate(vec)
    with vec.localForm() as loc:
        return loc.array.reshape(-1, 2)[:, 0].copy()


class StrainOperator:
    """B of ∫ ε_v(u)·τ dx as local CSR arrays: rows 3*cell+comp, columns 2*node+comp (local)."""

    def __init__(self, spaces: Spaces):
        V, W = spaces.V, spaces.W
        du, tau = ufl.TrialFunction(V), ufl.TestFunction(W)
        mat = fem.petsc.assemble_matrix(fem.form(ufl.inner(eps_v(du), tau) * ufl.dx))
        mat.assemble()
        indptr, cols_global, vals = mat.getValuesCSR()
        self.indptr = indptr.astype(np.int64)
        self.indices = _global_to_local_dofs(V, cols_global)
        self.data = vals.copy()
        mat.destroy()


def _global_to_local_dofs(V, cols: np.ndarray) -> np.ndarray:
    """Map unblocked global column indices of V to unblocked local ones (ghosts after owners)."""
    imap, bs = V.dofmap.index_map, V.dofmap.index_map_bs
    start = imap.local_range[0]
    node, comp = np.divmod(cols.astype(np.int64), bs)
    local = node - start
    ghost = (local < 0) | (local >= imap.size_local)
    if ghost.any():
        ghosts = np.asarray(imap.ghosts, dtype=np.int64)
        order = np.argsort(ghosts)
        pos = np.searchsorted(ghosts, node[ghost], sorter=order)
        local[ghost] = imap.size_local + order[pos]
    return (local * bs + comp).astype(np.int64)


class InternalForceForm:
    """Reference internal force: dolfinx interpolation of ∇u and assembly of ∫ P : ∇v dx.

    ``gradients(u_flat)`` returns the cell displacement gradients H (n_cells, 2, 2) with
    H[c, i, j] = ∂u_i/∂X_j; ``forces(P)`` takes cell stresses P (n_cells, 2, 2) (Pa) and returns
    the nodal forces (n_local*2,) (N/m) with ghost contributions accumulated. For a symmetric
    P = σ this is ∫ σ : ε(v) dx. Nothing is compiled after construction.
    """

    def __init__(self, spaces: Spaces):
        V = spaces.V
        T = fem.VectorFunctionSpace(spaces.mesh, ("DG", 0), dim=4)  # (xx, xy, yx, yy) row-major
        self.n_cells = spaces.n_cells
        self.u = fem.Function(V)
        self.grad = fem.Function(T)
        self.P = fem.Function(T)
        g = ufl.grad(self.u)
        self._grad_expr = fem.Expression(ufl.as_vector([g[0, 0], g[0, 1], g[1, 0], g[1, 1]]),
                                         T.element.interpolation_points())
        P = ufl.as_matrix([[self.P[0], self.P[1]], [self.P[2], self.P[3]]])
        self._form = fem.form(ufl.inner(P, ufl.grad(ufl.TestFunction(V))) * ufl.dx)
        self._vec = fem.petsc.create_vector(self._form)

    def gradients(self, u_flat: np.ndarray) -> np.ndarray:
        self.u.x.array[:] = u_flat
        self.grad.interpolate(self._grad_expr)
        return self.grad.x.array.reshape(-1, 2, 2)[: self.n_cells].copy()

    def forces(self, P: np.ndarray) -> np.ndarray:
        self.P.x.array.reshape(-1, 4)[: self.n_cells] = P.reshape(-1, 4)
        with self._vec.localForm() as loc:
            loc.set(0.0)
        fem.petsc.assemble_vector(self._vec, self._form)
        ghost_accumulate(self._vec)
        with self._vec.localForm() as loc:
            return loc.array.copy()

