"""Kinematics of the cover in the body frame: the strain measure and the stress it is paired with.

The strain is measured in the frame rotating with the core (SPEC §2): H = ∂u/∂X is the
gradient of the body-frame displacement u = R(θ)ᵀx - X, which stays small while θ grows
to 10⁴ rad, so no round-off is lost to the rigid rotation. Two total forms (SPEC §2.1):

* ``"green-lagrange"``: E = ½(H + Hᵀ + HᵀH), the Prony law (SPEC §3) acting on E gives the
  second Piola-Kirchhoff stress S, nodal forces from the first Piola-Kirchhoff stress
  P = (I + H) S: f_a = A P ∇N_a (total Lagrangian). E is exactly invariant under any
  rigid rotation of the deformed cover, so the free energy is, and the internal forces
  carry no net torque: Σ (X + u) × f_int = 0 to round-off.
* ``"linear"``: ε = ½(H + Hᵀ) and P = σ. Invariant under rotations to first order only:
  the internal forces carry a second-order torque Σ u × f_int, whose power under the
  prescribed rotation the solver books in the drive work (docs/formulation.md).

Plane strain: F_zz = 1, E_zz = 0; the zz stress S_zz follows from the law and is carried
for output (Cauchy σ_zz = S_zz / J). Component conventions: a 2×2 tensor is stored as
(n, 2, 2) with [i, j] = ∂u_i/∂X_j; symmetric strains and stresses as the (xx, yy, xy)
tensor components (not engineering shear), stress 4-vectors as (xx, yy, zz, xy).

The compiled force kernel (:func:`fenics_barring.kernels.cover_forces`) inlines these formulas;
the functions here are its readable twin and serve the reference path, the outputs and the tests.
"""

from __future__ import annotations

import numpy as np

#: the kinematics the solver offers (``solver.kinematics``); :data:`KERNEL_CODE` is the
#: force kernel's integer code of each
KINDS = ("green-lagrange", "linear")
KERNEL_CODE = {"linear": 0, "green-lagrange": 1}


def check(kind: str) -> str:
    """Return ``kind`` if it is one of :data:`KINDS`, else raise ValueError naming them."""
    if kind not in KINDS:
        raise ValueError(f"kinematics {kind!r} is not one of {', '.join(KINDS)}")
    return kind


def strain(H: np.ndarray, kind: str) -> np.ndarray:
    """(n, 3) strain (xx, yy, xy) of displacement gradients H (n, 2, 2), dimensionless.

    Green-Lagrange E = ½(H + Hᵀ + HᵀH) or linear ε = ½(H + Hᵀ).
    """
    check(kind)
    sym = 0.5 * (H + np.swapaxes(H, 1, 2))
    if kind == "green-lagrange":
        sym = sym + 0.5 * np.einsum("nki,nkj->nij", H, H)
    return np.stack([sym[:, 0, 0], sym[:, 1, 1], sym[:, 0, 1]], axis=1)


def first_piola(H: np.ndarray, S: np.ndarray, kind: str) -> np.ndarray:
    """(n, 2, 2) stress P whose nodal forces are f_a = A P ∇N_a (Pa).

    S: (n, 3) stress (xx, yy, xy) paired with :func:`strain` (the second Piola-Kirchhoff
    stress for Green-Lagrange, P = (I + H) S; the small-strain stress for linear, P = S).
    """
    check(kind)
    Sm = np.empty((S.shape[0], 2, 2))
    Sm[:, 0, 0], Sm[:, 1, 1] = S[:, 0], S[:, 1]
    Sm[:, 0, 1] = Sm[:, 1, 0] = S[:, 2]
    if kind == "linear":
        return Sm
    return Sm + H @ Sm


def cauchy(H: np.ndarray, S4: np.ndarray, kind: str) -> np.ndarray:
    """(n, 4) Cauchy stress (xx, yy, zz, xy) in the body frame (Pa) from the paired stress S4 (n, 4).

    Green-Lagrange: σ = F S Fᵀ / J with F = I + H, J = det F (plane strain: σ_zz = S_zz / J).
    Linear: σ = S. The body frame is the lab frame turned by R(θ)ᵀ.
    """
    check(kind)
    if kind == "linear":
        return S4.copy()
    F = np.eye(2)[None] + H
    J = np.linalg.det(F)
    Sm = np.empty((S4.shape[0], 2, 2))
    Sm[:, 0, 0], Sm[:, 1, 1] = S4[:, 0], S4[:, 1]
    Sm[:, 0, 1] = Sm[:, 1, 0] = S4[:, 3]
    sig = F @ Sm @ np.swapaxes(F, 1, 2) / J[:, None, None]
    return np.stack([sig[:, 0, 0], sig[:, 1, 1], S4[:, 2] / J, sig[:, 0, 1]], axis=1)


def cell_gradients(nodes: np.ndarray, geo: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(n_cells, 2, 2) displacement gradients H = ∂u/∂X of P1 cells (dimensionless).

    nodes, geo: the packed strain operator (:func:`fenics_barring.kernels.pack_strain_operator`:
    A ∂N_a/∂x = geo[:, a], A ∂N_a/∂y = geo[:, 3 + a], 1/A = geo[:, 6]); u: (n_local, 2) displacements (m).
    """
    ue = u[nodes.astype(np.int64)]                       # (n_cells, 3 nodes, 2 components)
    grad = np.stack([geo[:, 0:3], geo[:, 3:6]], axis=2)  # (n_cells, 3 nodes, 2 directions) = A ∇N_a
    return np.einsum("cai,caj->cij", ue, grad) * geo[:, 6, None, None]
