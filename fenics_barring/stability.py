"""Critical time step of the explicit scheme: power iteration for ω_max of M⁻¹K (docs/model.md, "Time integration
and energy").

The central-difference scheme is stable for Δt < 2/ω_max, with ω_max² the largest
eigenvalue of M⁻¹K: M the lumped mass, K the stiffness of the instantaneous (elastic)
moduli G0, K0 — the Prony terms only soften the explicit response, and kinematic contact
adds no stiffness — on the free degrees of freedom (the inner-edge nodes are tied to the
rigid core, so their displacements are prescribed). Both operators come from UFL forms:
K from ∫ D ε_v(du)·ε_v(v) dx with the plane-strain matrix D of (λ, μ) acting on the
engineering strains ε_v = (ε_xx, ε_yy, 2ε_xy) of :mod:`fenics_barring.forms`, M from
:func:`fenics_barring.forms.lumped_mass`.

The iteration runs on the symmetric form A = M^{-1/2} K M^{-1/2} restricted to the free
dofs, z ← A z / |A z|, with the Rayleigh quotient zᵀAz → ω_max². A Rayleigh quotient
never exceeds the true ω_max², so 2/sqrt(zᵀAz) is slightly *above* the true bound; the
fixed iteration count below brings it within a fraction of a percent (the tests compare
it with an exact eigensolver), well inside the safety factor. The start vector is a hash
of the node coordinates, so the result does not depend on the number of MPI ranks.
"""

from __future__ import annotations

import math

import numpy as np
import ufl
from dolfinx import fem

from petsc4py import PETSc

import dolfinx.fem.petsc  # noqa: F401  (registers fem.petsc)

from fenics_barring.forms import eps_v

#: power iterations at start-up (each one a stiffness matrix-vector product)
POWER_ITERATIONS = 300


def elastic_stiffness(V, E0: float, nu: float) -> PETSc.Mat:
    """Assembled stiffness (N/m per unit width, per m of displacement) of the instantaneous moduli.

    K = ∫ D ε_v(du)·ε_v(v) dx with D = [[λ+2μ, λ, 0], [λ, λ+2μ, 0], [0, 0, μ]] (plane strain,
    engineering shear strain), λ = E0 ν/((1+ν)(1-2ν)), μ = E0/(2(1+ν)). No boundary conditions.
    """
    lam = E0 * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    mu = E0 / (2.0 * (1.0 + nu))
    D = ufl.as_matrix([[lam + 2 * mu, lam, 0.0], [lam, lam + 2 * mu, 0.0], [0.0, 0.0, mu]])
    du, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    K = fem.petsc.assemble_matrix(fem.form(ufl.inner(D * eps_v(du), eps_v(v)) * ufl.dx))
    K.assemble()
    return K


def _start_vector(X_owned: np.ndarray) -> np.ndarray:
    """A pseudo-random (2 n_owned,) vector that depends only on each node's coordinates (m), not on the ranks."""
    xs, ys = X_owned[:, 0], X_owned[:, 1]
    a = np.sin(12.9898e3 * xs + 78.233e3 * ys) * 43758.5453
    b = np.sin(39.3468e3 * xs + 11.135e3 * ys) * 24634.6345
    return np.column_stack([a - np.floor(a) - 0.5, b - np.floor(b) - 0.5]).ravel()


def omega_max(V, mass: np.ndarray, fixed_nodes: np.ndarray, E0: float, nu: float,
              iterations: int = POWER_ITERATIONS) -> tuple[float, np.ndarray]:
    """Largest circular eigenfrequency (rad/s) of M⁻¹K on the free dofs, by power iteration.

    Args:
        V: the blocked P1 space of the cover (block size 2).
        mass: (n_local,) lumped nodal mass per unit width (kg/m), ghosts included.
        fixed_nodes: local indices of the nodes with prescribed displacement (the tied inner edge).
        E0, nu: instantaneous Young's modulus (Pa) and Poisson's ratio.
        iterations: number of power iterations.

    Returns:
        (ω_max, history) with history the ω estimates after each iteration (rad/s).
        Collective over the mesh's communicator.
    """
    imap = V.dofmap.index_map
    n_owned = imap.size_local
    K = elastic_stiffness(V, E0, nu)
    X = V.tabulate_dof_coordinates()[:n_owned, :2]
    free = np.ones(n_owned, dtype=bool)
    fixed = np.asarray(fixed_nodes, dtype=np.int64)
    free[fixed[fixed < n_owned]] = False
    scale = np.repeat(free / np.sqrt(mass[:n_owned]), 2)  # M^{-1/2} on free dofs, 0 on fixed ones
    x, y = K.createVecs()
    z = _start_vector(X) * (scale > 0)
    comm = V.mesh.comm
    history = np.empty(iterations)
    norm = math.sqrt(comm.allreduce(float(z @ z)))
    z /= norm
    for it in range(iterations):
        x.array[:] = scale * z
        K.mult(x, y)
        w = scale * y.array_r
        rq, ww = comm.allreduce(np.array([z @ w, w @ w]))
        history[it] = math.sqrt(max(rq, 0.0))
        z = w / math.sqrt(ww)
    K.destroy()
    return float(history[-1]), history


def critical_step(omega: float) -> float:
    """Stability limit 2/ω_max (s) of the central-difference scheme."""
    return 2.0 / omega


def round_down(value: float, digits: int = 4) -> float:
    """``value`` rounded down to ``digits`` significant digits (a reproducible, slightly smaller step)."""
    if not value > 0.0:
        return value
    e = math.floor(math.log10(value)) - digits + 1
    mantissa = math.floor(value / 10.0**e * (1.0 + 1e-12))  # 1e-6 / 1e-9 is 999.99...
    if mantissa >= 10**digits:  # log10 rounded up
        mantissa, e = mantissa // 10, e + 1
    return min(float(f"{mantissa}e{e}"), value)
