"""Kinematic contact between two deformable surfaces: the nip of two covered rolls (docs/model.md, "Two covered rolls").

Each roll's outer surface is the closed polygon of its outer-surface nodes in the order of their angle
(counter-clockwise, so a segment a → b with unit tangent t has the outward normal n = (t_y, -t_x); the run
near the nip, gathered from every MPI rank: :class:`fenics_barring.solver.nip_surfaces.NipSurface`). After
every node has been predicted to x* without contact (the central difference of
the internal forces, the tied nodes on their core), the contact is corrected on the predicted geometry,
frictionless, node to segment in both directions with equal weight (a balanced master-slave treatment, as
ABAQUS/Explicit's kinematic contact of two deformable surfaces):

1. a node s of one surface penetrates a segment (a, b) of the other if its gap to the segment's closest
   point p = (1 - ξ) x*_a + ξ x*_b (0 ≤ ξ ≤ 1; the nearest segment) is negative, g = (x*_s - p)·n < 0,
   with n the segment's outward normal;
2. the normal impulse that closes the gap, shared by the three nodes' lumped masses (the force λ on s along
   n, its reaction -λ split (1 - ξ, ξ) on a and b), closes g exactly in one step when
   λ Δt² = -g / w, w = 1/m_s + (1 - ξ)²/m_a + ξ²/m_b;
3. both passes (each surface's nodes against the other's segments) are evaluated on the same predicted
   positions and each applies half of its λ (:data:`BALANCE`): two identical surfaces node on node close
   their gap exactly, and neither surface is the master. A gap the halves leave open (a node mid-segment)
   is closed in the following steps;
4. each node moves by its correction Δx (the one its share of λ would have caused in one step,
   f_c = m Δx / Δt²), and its velocity by Δx / Δt, as the rigid-circle contact of
   :mod:`fenics_barring.contact`. The forces of one pair sum to zero (λ n - (1 - ξ) λ n - ξ λ n) and so
   do their moments about any point (λ n × (x_s - p) = λ g n × n = 0): the correction conserves the
   pair's momentum and angular momentum; their work, Σ f_c·(v⁻ + v⁺) Δt / 2 over both surfaces' nodes,
   is the contact work EPW of the energy books (≤ 0: the kinematic correction is an inelastic impact).

The correction adds no stiffness: the stable step is the covers' own (a penalty k_p would lower it to
2/ω with ω² = k_p w, w as in 2., and leave a penetration F/k_p). Units: SI, per unit axial width.
"""

from __future__ import annotations

import numpy as np

#: each pass's share of the impulse that closes its gaps (½: both surfaces are treated alike)
BALANCE = 0.5


def nearest_segments(points: np.ndarray, run_x: np.ndarray):
    """For each point (k, 2), the nearest segment of the open polyline ``run_x`` (n ≥ 2, counter-clockwise
    around its roll): segment j joins run_x[j] and run_x[j + 1].

    Returns:
        (j, xi, gap): segment index j, the closest point's parameter ξ in [0, 1] and the signed gap (x - p)·n
        to the segment's outward normal n (m, < 0 inside).
    """
    a, t = run_x[:-1], np.diff(run_x, axis=0)
    length2 = np.einsum("ij,ij->i", t, t)
    d = points[:, None, :] - a[None, :, :]
    xi = np.clip(np.einsum("kij,ij->ki", d, t) / length2, 0.0, 1.0)
    q = d - xi[..., None] * t[None]
    j = np.argmin(np.einsum("kij,kij->ki", q, q), axis=1)
    k = np.arange(points.shape[0])
    gap = np.einsum("ij,ij->i", q[k, j], outward_normals(t[j]))
    return j, xi[k, j], gap


def outward_normals(t: np.ndarray) -> np.ndarray:
    """Unit outward normals (k, 2) of segments with tangents t (k, 2) on a counter-clockwise boundary: t turned
    by -90°, normalised."""
    n = np.column_stack([t[:, 1], -t[:, 0]])
    return n / np.linalg.norm(n, axis=1)[:, None]


def one_pass(xs: np.ndarray, ms: np.ndarray, slave: np.ndarray, xm: np.ndarray, mm: np.ndarray, master: np.ndarray,
             weight: float = BALANCE):
    """The corrections of one pass: the ``slave`` nodes of one surface against the segments of the ``master``.

    Args:
        xs, xm: (n, 2) predicted lab positions of the two covers' nodes (m); ms, mm their lumped masses (kg/m).
        slave: the slave surface's candidate nodes (indices into xs); master: a run of the master surface's
            nodes in ring order (indices into xm), whose consecutive pairs are its segments.
        weight: the share of the gap-closing impulse this pass applies.
    Returns:
        (ds, dm, active, gap): the position corrections (n_s, 2) and (n_m, 2) (m), the mask over ``slave`` of
        the penetrating nodes and their gaps before the correction (m).
    """
    ds, dm = np.zeros_like(xs), np.zeros_like(xm)
    if slave.size == 0 or master.size < 2:
        return ds, dm, np.zeros(slave.size, dtype=bool), np.zeros(slave.size)
    j, xi, gap = nearest_segments(xs[slave], xm[master])
    inside = gap < 0.0
    ia, ib = master[j], master[j + 1]
    n = outward_normals(xm[ib] - xm[ia])
    w = 1.0 / ms[slave] + (1.0 - xi) ** 2 / mm[ia] + xi**2 / mm[ib]
    lam = np.where(inside, -weight * gap / w, 0.0)       # λ Δt² (kg m / m)
    ds[slave] += (lam / ms[slave])[:, None] * n
    np.add.at(dm, ia, -(lam * (1.0 - xi) / mm[ia])[:, None] * n)
    np.add.at(dm, ib, -(lam * xi / mm[ib])[:, None] * n)
    return ds, dm, inside, gap


def nip_candidates(x: np.ndarray, ring: np.ndarray, centre: np.ndarray, reach: float) -> np.ndarray:
    """The run of ``ring`` (in ring order) whose nodes lie within ``reach`` (m) of the other roll's lab
    ``centre``: the nodes that can touch it, contiguous around the nip (a roll is convex). The run starts after
    the first ring node out of reach, so that it does not wrap."""
    q = x[ring] - centre
    near = np.einsum("ij,ij->i", q, q) < reach * reach
    far = np.flatnonzero(~near)
    first = far[0] if far.size else ring.size - 1
    order = np.roll(np.arange(ring.size), -(first + 1))
    return ring[order[near[order]]]


def balanced_correction(xu, mu, ring_u, centre_u, radius_u, xl, ml, ring_l, centre_l, radius_l, margin):
    """Both passes of the balanced correction (module docstring) on the predicted positions xu, xl (n, 2).

    ``ring_u``, ``ring_l``: each surface's nodes in their counter-clockwise order (indices into xu, xl); the
    centres (lab, m) and outer radii (m) of the two rolls select the nodes within ``margin`` (m) of the other
    roll (:func:`nip_candidates`).

    Returns:
        (du, dl, touch_u, touch_l, depth): the corrections (n, 2) of each cover's nodes (m), the nodes of each
        surface that penetrate the other (local indices) and the deepest penetration before the correction (m).
    """
    cu = nip_candidates(xu, ring_u, centre_l, radius_l + margin)
    cl = nip_candidates(xl, ring_l, centre_u, radius_u + margin)
    du1, dl1, act_u, gap_u = one_pass(xu, mu, cu, xl, ml, cl)
    dl2, du2, act_l, gap_l = one_pass(xl, ml, cl, xu, mu, cu)
    depth = max(float(-gap_u[act_u].min(initial=0.0)), float(-gap_l[act_l].min(initial=0.0)), 0.0)
    return du1 + du2, dl1 + dl2, cu[act_u], cl[act_l], depth
