"""Kinematics of the cover in the body frame: the strain measure and the stress it is paired with.

The strain is measured in the frame rotating with the core (docs/model.md, "Kinematics"): H = ∂u/∂X is the
gradient of the body-frame displacement u = R(θ)ᵀx - X, which stays small while θ grows
to 10⁴ rad, so no round-off is lost to the rigid rotation. F = I + H. Two total forms (docs/model.md,
"Objective strain"):

* ``"green-lagrange"``: E = ½(H + Hᵀ + HᵀH), the Prony law (docs/model.md, "Material") acting on E gives the
  second Piola-Kirchhoff stress S, nodal forces from the first Piola-Kirchhoff stress
  P = (I + H) S: f_a = A P ∇N_a (total Lagrangian). E is exactly invariant under any
  rigid rotation of the deformed cover, so the free energy is, and the internal forces
  carry no net torque: Σ (X + u) × f_int = 0 to round-off.
* ``"linear"``: ε = ½(H + Hᵀ) and P = σ. Invariant under rotations to first order only:
  the internal forces carry a second-order torque Σ u × f_int, whose power under the
  prescribed rotation the solver books in the drive work (docs/formulation.md).

and two hypoelastic rate forms (the stress updated in a corotational frame), on a step of the strain path from Hⁿ
(the previous call's gradient) to H^{n+1} (:func:`rate_increment`):

* ``"green-naghdi"``: the frame is the polar rotation R of F (the Green-Naghdi rate; the
  corotational frame of ABAQUS/Explicit);
* ``"jaumann"``: the frame is the integral of the spin W (the Jaumann rate, ABAQUS/Standard's).

Both accumulate the corotated strain ê^{n+1} = êⁿ + Q_mᵀ ΔD Q_m (Hughes-Winget midpoint:
ΔL = ΔF F_m⁻¹, F_m = ½(Fⁿ + F^{n+1}), ΔD = sym ΔL, Q_m the frame at the midpoint), and the
Prony law acting on ê gives the corotated *Kirchhoff* stress τ̂: τ = Q τ̂ Qᵀ with Q the frame
at n+1, P = τ F⁻ᵀ, σ = τ/J. Kirchhoff, not Cauchy (ABAQUS writes its law for σ; they differ by the
factor J = 1 + O(1 %) in the nip), because then the stress power per reference volume is
τ:D = τ̂:dê and the stored energy is ψ(ê, h, v), so the energy books close as with the total
forms. τ is symmetric, so the forces carry no net torque, and a rigid rotation increment
gives ΔD = 0 exactly (ΔL is then skew: incrementally objective). ê is *not* a function of
F: over a closed deformation cycle (back to F = I) it returns to a nonzero, path-dependent
value (docs/formulation.md). The frame is stored as (cos α, sin α), Q = [[c, -s], [s, c]]:
no trigonometric function is evaluated (Green-Naghdi: the polar rotation of a 2×2 F is the
normalised (F_xx + F_yy, F_yx - F_xy); Jaumann: the Hughes-Winget rotation increment
(I - ½ΔW)⁻¹(I + ½ΔW) by the angle 2 atan(½ΔW_yx), applied as twice the half-angle rotation
(1, ½ΔW_yx)/√(1 + ¼ΔW_yx²)).

Plane strain: F_zz = 1, E_zz = 0 (rate forms: D_zz = 0, ê_zz = 0); the zz stress S_zz (τ̂_zz = τ_zz)
follows from the law and is carried for output (Cauchy σ_zz = S_zz / J). Component conventions:
a 2×2 tensor is stored as (n, 2, 2) with [i, j] = ∂u_i/∂X_j; symmetric strains and stresses as
the (xx, yy, xy) tensor components (not engineering shear), stress 4-vectors as (xx, yy, zz, xy);
a frame as (n, 2) (cos α, sin α).

The compiled force kernel (:func:`fenics_barring.kernels.cover_forces`) inlines these formulas;
the functions here are its readable twin and serve the reference path, the outputs and the tests.
"""

from __future__ import annotations

import numpy as np

#: the kinematics the solver offers (``solver.kinematics``); :data:`KERNEL_CODE` is the
#: force kernel's integer code of each
KINDS = ("green-lagrange", "linear", "jaumann", "green-naghdi")
KERNEL_CODE = {"linear": 0, "green-lagrange": 1, "jaumann": 2, "green-naghdi": 3}
#: the rate forms: their strain is a state advanced by each force call, not a function of H
RATE_KINDS = ("jaumann", "green-naghdi")


def check(kind: str) -> str:
    """Return ``kind`` if it is one of :data:`KINDS`, else raise ValueError naming them."""
    if kind not in KINDS:
        raise ValueError(f"kinematics {kind!r} is not one of {', '.join(KINDS)}")
    return kind


def is_rate(kind: str) -> bool:
    """Whether ``kind`` is a rate form (:data:`RATE_KINDS`)."""
    return check(kind) in RATE_KINDS


def strain(H: np.ndarray, kind: str) -> np.ndarray:
    """(n, 3) strain (xx, yy, xy) of displacement gradients H (n, 2, 2) of a total form, dimensionless.

    Green-Lagrange E = ½(H + Hᵀ + HᵀH) or linear ε = ½(H + Hᵀ). A rate form's strain is no
    function of H (:func:`rate_increment`): ValueError.
    """
    if is_rate(kind):
        raise ValueError(f"the {kind} strain is accumulated along the path (rate_increment), not a function of H")
    sym = 0.5 * (H + np.swapaxes(H, 1, 2))
    if kind == "green-lagrange":
        sym = sym + 0.5 * np.einsum("nki,nkj->nij", H, H)
    return np.stack([sym[:, 0, 0], sym[:, 1, 1], sym[:, 0, 1]], axis=1)


def polar_frame(H: np.ndarray) -> np.ndarray:
    """(n, 2) (cos β, sin β) of the polar rotation R of F = I + H (n, 2, 2), F = R U.

    In 2D, R is the rotation by β = atan2(F_yx - F_xy, F_xx + F_yy) (F non-degenerate).
    """
    F = np.eye(2)[None] + H
    v = np.stack([F[:, 0, 0] + F[:, 1, 1], F[:, 1, 0] - F[:, 0, 1]], axis=1)
    return v / np.sqrt(v[:, :1] ** 2 + v[:, 1:] ** 2)


def _compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n, 2) frame of the rotation by α_a + α_b, frames as (cos, sin)."""
    return np.stack([a[:, 0] * b[:, 0] - a[:, 1] * b[:, 1], a[:, 1] * b[:, 0] + a[:, 0] * b[:, 1]], axis=1)


def rate_increment(H0: np.ndarray, H1: np.ndarray, frame0: np.ndarray, kind: str) -> tuple[np.ndarray, np.ndarray]:
    """One step of a rate form from the gradient H0 to H1 (n, 2, 2): (Δê (n, 3), frame at H1 (n, 2)).

    Hughes-Winget midpoint: ΔF = H1 - H0, F_m = I + ½(H0 + H1), ΔL = ΔF F_m⁻¹, ΔD = sym ΔL
    (ΔD_zz = 0), ΔW_yx = ½(ΔL_yx - ΔL_xy); Δê = Q_mᵀ ΔD Q_m as (xx, yy, xy), dimensionless.
    Green-Naghdi: Q_m = polar rotation of F_m, the new frame the polar rotation of F1 (frame0
    unused). Jaumann: the new frame is frame0 turned by 2 atan(½ΔW_yx), Q_m the frame halfway
    (renormalised to |(c, s)| = 1 each step against round-off drift).
    """
    dF = H1 - H0
    Fm = np.eye(2)[None] + 0.5 * (H0 + H1)
    dL = dF @ np.linalg.inv(Fm)
    Dxx, Dyy, Dxy = dL[:, 0, 0], dL[:, 1, 1], 0.5 * (dL[:, 0, 1] + dL[:, 1, 0])
    if check(kind) == "green-naghdi":
        Qm, frame1 = polar_frame(0.5 * (H0 + H1)), polar_frame(H1)
    elif kind == "jaumann":
        t = 0.25 * (dL[:, 1, 0] - dL[:, 0, 1])  # tan of half the rotation increment
        half = np.stack([np.ones_like(t), t], axis=1) / np.sqrt(1.0 + t * t)[:, None]
        Qm = _compose(frame0, half)
        frame1 = _compose(Qm, half)
        frame1 /= np.sqrt(frame1[:, :1] ** 2 + frame1[:, 1:] ** 2)
    else:
        raise ValueError(f"{kind} is not a rate form")
    c, s = Qm[:, 0], Qm[:, 1]
    de = np.stack([c * c * Dxx + 2.0 * c * s * Dxy + s * s * Dyy,
                   s * s * Dxx - 2.0 * c * s * Dxy + c * c * Dyy,
                   (c * c - s * s) * Dxy - c * s * (Dxx - Dyy)], axis=1)
    return de, frame1


def rotate(S: np.ndarray, frame: np.ndarray) -> np.ndarray:
    """(n, 3) Q S Qᵀ of symmetric (xx, yy, xy) tensors S (n, 3), Q the rotation of ``frame`` (n, 2)."""
    c, s = frame[:, 0], frame[:, 1]
    return np.stack([c * c * S[:, 0] - 2.0 * c * s * S[:, 2] + s * s * S[:, 1],
                     s * s * S[:, 0] + 2.0 * c * s * S[:, 2] + c * c * S[:, 1],
                     (c * c - s * s) * S[:, 2] + c * s * (S[:, 0] - S[:, 1])], axis=1)


def _matrix(S: np.ndarray) -> np.ndarray:
    """(n, 2, 2) of symmetric (xx, yy, xy) tensors (n, 3)."""
    Sm = np.empty((S.shape[0], 2, 2))
    Sm[:, 0, 0], Sm[:, 1, 1] = S[:, 0], S[:, 1]
    Sm[:, 0, 1] = Sm[:, 1, 0] = S[:, 2]
    return Sm


def first_piola(H: np.ndarray, S: np.ndarray, kind: str, frame: np.ndarray | None = None) -> np.ndarray:
    """(n, 2, 2) stress P whose nodal forces are f_a = A P ∇N_a (Pa).

    S: (n, 3) stress (xx, yy, xy) paired with the strain (the second Piola-Kirchhoff stress
    for Green-Lagrange, P = (I + H) S; the small-strain stress for linear, P = S; the corotated
    Kirchhoff stress τ̂ for a rate form, P = τ F⁻ᵀ with τ = Q τ̂ Qᵀ, Q the rotation of ``frame``
    (n, 2), the frame at H).
    """
    if is_rate(kind):
        F = np.eye(2)[None] + H
        return _matrix(rotate(S, frame)) @ np.swapaxes(np.linalg.inv(F), 1, 2)
    Sm = _matrix(S)
    if kind == "linear":
        return Sm
    return Sm + H @ Sm


def cauchy(H: np.ndarray, S4: np.ndarray, kind: str, frame: np.ndarray | None = None) -> np.ndarray:
    """(n, 4) Cauchy stress (xx, yy, zz, xy) in the body frame (Pa) from the paired stress S4 (n, 4).

    Green-Lagrange: σ = F S Fᵀ / J with F = I + H, J = det F (plane strain: σ_zz = S_zz / J).
    Linear: σ = S. Rate forms: σ = Q τ̂ Qᵀ / J, σ_zz = τ̂_zz / J, with Q the rotation of
    ``frame`` (n, 2), the frame at H. The body frame is the lab frame turned by R(θ)ᵀ.
    """
    check(kind)
    if kind == "linear":
        return S4.copy()
    F = np.eye(2)[None] + H
    J = np.linalg.det(F)
    if is_rate(kind):
        tau = rotate(S4[:, [0, 1, 3]], frame)
        return np.stack([tau[:, 0], tau[:, 1], S4[:, 2], tau[:, 2]], axis=1) / J[:, None]
    sig = F @ _matrix(S4[:, [0, 1, 3]]) @ np.swapaxes(F, 1, 2) / J[:, None, None]
    return np.stack([sig[:, 0, 0], sig[:, 1, 1], S4[:, 2] / J, sig[:, 0, 1]], axis=1)


def cell_gradients(nodes: np.ndarray, geo: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(n_cells, 2, 2) displacement gradients H = ∂u/∂X of P1 cells (dimensionless).

    nodes, geo: the packed strain operator (:func:`fenics_barring.kernels.pack_strain_operator`:
    A ∂N_a/∂x = geo[:, a], A ∂N_a/∂y = geo[:, 3 + a], 1/A = geo[:, 6]); u: (n_local, 2) displacements (m).
    """
    ue = u[nodes.astype(np.int64)]                       # (n_cells, 3 nodes, 2 components)
    grad = np.stack([geo[:, 0:3], geo[:, 3:6]], axis=2)  # (n_cells, 3 nodes, 2 directions) = A ∇N_a
    return np.einsum("cai,caj->cij", ue, grad) * geo[:, 6, None, None]
