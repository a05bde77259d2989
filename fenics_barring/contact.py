"""Kinematic node-to-rigid-circle contact with the mating (lower) roll: the nip (docs/model.md, "Contact").

The mating roll is a rigid circle of radius R_l. Fixed in the lab (``mating_roll.support =
"fixed"``) its centre stays at c = (0, -(R_u + R_l)): the rolls touch at one point when the
core is at y = 0. On its own support it moves vertically by y_l(t) (:mod:`fenics_barring.roll`)
and its centre is c(t) = (0, -(R_u + R_l) + y_l(t)); the step below corrects against the circle
where it is at the step's end, t^{n+1}. Each step (predictor/corrector, as ABAQUS/Explicit's
kinematic contact):

1. every node is predicted to x* without contact;
2. an outer-surface (slave) node with gap g = |x* - c| - R_l < 0 penetrates;
3. it is moved back onto the circle along the normal n = (x^n - c)/|x^n - c| at its
   position at the start of the step: x^{n+1} = x* + s n with s ≥ 0 the root of
   |x* - c + s n| = R_l (s = -g to first order). That is the displacement the force
   f_c = m s n / Δt² would have caused had it been applied at step n; the normal at x^n
   keeps f_c orthogonal to the sliding velocity at time n (frictionless to second order).
   With ``contact.normal = "predicted"`` the normal is taken at x* instead,
   n = (x* - c)/|x* - c| and s = -g exactly (the closest point of the circle: the model's gap
   and normal (docs/model.md, "Contact"), the master-surface normal of a node-to-surface method), a variation of the
   study (docs/validation.md);
4. the velocity is made consistent with the corrected position: v⁺ += s n / Δt;
5. the rigid master needs no correction; f_c's reaction goes to the lab support, or, for a
   mating roll on its own support, to that roll: -Σ f_c,y (:func:`reaction`), which it takes
   in its next step (the time loop: :meth:`fenics_barring.solver.Solver.step`). The
   contact work is f_c·(v⁻ + v⁺)Δt/2, the work that the central-difference identity
   ½m|v⁺|² - ½m|v⁻|² = Σ f·(v⁺ + v⁻)Δt/2 assigns to it; the reaction's work on a moving mating
   roll, -Σ f_c,y v̄_l Δt, joins it.

The compiled step (:func:`fenics_barring.kernels.advance_nodes`) implements these formulas;
:func:`correct` is the readable version a test holds it equal to.
"""

from __future__ import annotations

import numpy as np


def lower_centre(outer_radius: float, lower_radius: float, y_l: float = 0.0) -> np.ndarray:
    """Lab position (m) of the mating roll's centre, (0, -(R_u + R_l) + y_l): at y_l = 0 (m, positive up; a
    fixed roll's) touching the upper roll's bottom point when the core is at y = 0."""
    return np.array([0.0, -(outer_radius + lower_radius) + y_l])


def correct(x_now: np.ndarray, x_pred: np.ndarray, centre: np.ndarray, radius: float, normal: str = "start"):
    """Kinematic correction of predicted positions that penetrate the circle.

    Args:
        x_now: (n, 2) positions at the start of the step (define the normals for ``"start"``).
        x_pred: (n, 2) predicted positions.
        normal: ``"start"`` (the normal at x_now) or ``"predicted"`` (at x_pred: radial projection).
    Returns:
        (x_corr, shift, active): corrected positions, the correction vectors s n (n, 2) (m),
        and the boolean mask of penetrating nodes.
    """
    d = x_pred - centre
    active = np.einsum("ij,ij->i", d, d) < radius**2
    n = (x_pred if normal == "predicted" else x_now) - centre
    n /= np.linalg.norm(n, axis=1)[:, None]
    pn = np.einsum("ij,ij->i", d, n)
    s = -pn + np.sqrt(np.maximum(pn**2 + radius**2 - np.einsum("ij,ij->i", d, d), 0.0))
    shift = np.where(active[:, None], s[:, None] * n, 0.0)
    return x_pred + shift, shift, active


def contact_force(mass: np.ndarray, shift: np.ndarray, dt: float) -> np.ndarray:
    """Force (N/m per width) that would have produced the correction in one step: m s n / Δt²."""
    return mass[:, None] * shift / dt**2


def reaction(force: np.ndarray) -> float:
    """The vertical force on the mating roll (N/m, positive up): minus the vertical resultant of the
    contact forces ``force`` (n, 2) on the cover."""
    return -float(force[:, 1].sum())
