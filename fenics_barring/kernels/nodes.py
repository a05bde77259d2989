"""The node part of the central-difference step with kinematic contact (docs/model.md, "Contact"), compiled
(numba): :func:`advance_nodes` over the node runs of :func:`node_sets`; :mod:`fenics_barring.contact` holds
the formulas."""

import numpy as np

from fenics_barring.kernels.jit import _jit


def node_sets(free, is_outer, tied, n_owned):
    """The node index runs of :func:`advance_nodes`: (uint32 indices, int64[7] run bounds).

    Run k = 0..5 is sets[ptr[k]:ptr[k+1]]: free inner nodes owned, then ghost; free outer nodes
    (contact candidates) owned, then ghost; tied nodes owned, then ghost (owned: local index below
    ``n_owned``). Within a run the node kind is fixed, so the common case (a free inner node) meets
    no contact or ownership test that changes from one node to the next.
    """
    free, tied = np.asarray(free, dtype=np.int64), np.asarray(tied, dtype=np.int64)
    outer = np.asarray(is_outer, dtype=bool)[free]
    runs = [free[~outer & (free < n_owned)], free[~outer & (free >= n_owned)],
            free[outer & (free < n_owned)], free[outer & (free >= n_owned)],
            tied[tied < n_owned], tied[tied >= n_owned]]
    ptr = np.zeros(7, dtype=np.int64)
    ptr[1:] = np.cumsum([r.size for r in runs])
    return np.concatenate(runs).astype(np.uint32), ptr


@_jit
def advance_nodes(x, vel, f_body, c0, s0, f_lab, dt_over_mass, mass, sets, ptr, X, dt,
                  c1, s1, y1, contact_on, cx, cy, radius, normal_predicted, cm, sm, out):
    """Advance all local nodes one central-difference step; contact on the outer free nodes.

    ``sets``, ``ptr``: the node runs of :func:`node_sets` (free inner, free outer, tied nodes; owned,
    then ghost, in each). The body-frame internal force is turned to the lab, f = R(θ^n) f_body
    (stored in f_lab). Free nodes: v⁺ = v⁻ - f Δt/m (``dt_over_mass`` = Δt/m), x* = x + Δt v⁺ (f is
    the internal force; the contact force is the only external one). Outer nodes with x* inside the
    lower circle (centre (cx, cy), radius) are moved back onto it along the normal at x^n (or, with
    ``normal_predicted``, radially from x*: the closest point: the gap and normal of docs/model.md, "Contact"), with the
    velocity that goes with the corrected position (docs/model.md, "Contact", formulas in contact.py). Tied
    nodes: x = R(θ^{n+1}) X + (0, y^{n+1}), v⁺ = Δx/Δt.

    ``out`` (float64[9]) receives owned-node sums: [0] tied Σ ½m(|v⁺|²-|v⁻|²) + f·v̄Δt (J/m),
    [1] contact work Σ f_c·v̄Δt (J/m), [2] vertical contact force (N/m), [3] nodes in
    contact, [4] min and [5] max lab x of the contact nodes (m), [6] contact torque about
    the origin (N m/m), [7] largest penetration before correction (m), [8] the rotation's
    share of the internal-force work over all nodes (J/m, cm, sm = cos, sin θ^{n-1}):

        W_rot = Σ ½ f_body·[(R_nᵀ - R_{n+1}ᵀ) x^{n+1} - (R_nᵀ - R_{n-1}ᵀ) x^{n-1}],

    the part of the scheme's internal-force work Σ (R_n f_body)·(x^{n+1} - x^{n-1})/2 that is not
    Σ f_body·(u^{n+1} - u^{n-1})/2, the stored energy's. It vanishes with an objective strain
    (Σ (X + u) × f_body = 0) up to O(Δθ Δu); with linear strain it is the power of the second-order
    internal torque, which the prescribed rotation supplies (booked in the drive work). The sums
    run over the owned nodes run by run (inner, outer, tied); the free nodes' share of W_rot as
    the four sums of its expansion in c_n - c_{n±1}, s_n - s_{n±1}.
    """
    out[:] = 0.0
    out[4] = np.inf
    out[5] = -np.inf
    r2 = radius * radius
    inv_dt = 1.0 / dt
    dc1, ds1, dcm, dsm = c0 - c1, s0 - s1, c0 - cm, s0 - sm
    w_tied = 0.0  # out[0], summed in a register (out may alias the arrays for the compiler)
    # W_rot = ½[(c_n - c_{n+1}) Σ f·x^{n+1} + (s_n - s_{n+1}) Σ f × x^{n+1} - (c_n - c_{n-1}) Σ f·x^{n-1}
    #          - (s_n - s_{n-1}) Σ f × x^{n-1}] (f × x = f_x x_y - f_y x_x), the free nodes' four sums
    m1, m2, m3, m4 = 0.0, 0.0, 0.0, 0.0
    for k in range(4):  # the free runs; within one, ``owned`` and ``touch`` do not change
        owned, touch = k % 2 == 0, contact_on and k >= 2
        for j in range(ptr[k], ptr[k + 1]):
            i = sets[j]
            fx = c0 * f_body[i, 0] - s0 * f_body[i, 1]
            fy = s0 * f_body[i, 0] + c0 * f_body[i, 1]
            f_lab[i, 0], f_lab[i, 1] = fx, fy
            vmx, vmy = vel[i, 0], vel[i, 1]
            vx = vmx - fx * dt_over_mass[i]
            vy = vmy - fy * dt_over_mass[i]
            px, py = x[i, 0] + dt * vx, x[i, 1] + dt * vy
            if touch:
                dx, dy = px - cx, py - cy
                d2 = dx * dx + dy * dy
                if d2 < r2:
                    if normal_predicted:
                        nn = np.sqrt(d2)
                        nx, ny = dx / nn, dy / nn
                        sc = radius - nn
                    else:
                        nx, ny = x[i, 0] - cx, x[i, 1] - cy
                        nn = np.sqrt(nx * nx + ny * ny)
                        nx, ny = nx / nn, ny / nn
                        pn = dx * nx + dy * ny
                        sc = -pn + np.sqrt(pn * pn + r2 - d2)
                    px += sc * nx
                    py += sc * ny
                    vx += sc * nx * inv_dt
                    vy += sc * ny * inv_dt
                    if owned:
                        fcx = mass[i] * sc * nx * inv_dt * inv_dt
                        fcy = mass[i] * sc * ny * inv_dt * inv_dt
                        out[1] += 0.5 * dt * (fcx * (vx + vmx) + fcy * (vy + vmy))
                        out[2] += fcy
                        out[3] += 1.0
                        out[4] = min(out[4], x[i, 0])
                        out[5] = max(out[5], x[i, 0])
                        out[6] += x[i, 0] * fcy - x[i, 1] * fcx
                        out[7] = max(out[7], radius - np.sqrt(d2))
            if owned:  # W_rot's four sums (independent: no chain of dependent additions)
                qx, qy = x[i, 0] - dt * vmx, x[i, 1] - dt * vmy  # x^{n-1}
                fbx, fby = f_body[i, 0], f_body[i, 1]
                m1 += fbx * px + fby * py
                m2 += fbx * py - fby * px
                m3 += fbx * qx + fby * qy
                m4 += fbx * qy - fby * qx
            x[i, 0], x[i, 1] = px, py
            vel[i, 0], vel[i, 1] = vx, vy
    w_rot = 0.5 * (dc1 * m1 + ds1 * m2 - dcm * m3 - dsm * m4)
    for k in range(4, 6):  # the tied runs
        owned = k == 4
        for j in range(ptr[k], ptr[k + 1]):
            i = sets[j]
            fx = c0 * f_body[i, 0] - s0 * f_body[i, 1]
            fy = s0 * f_body[i, 0] + c0 * f_body[i, 1]
            f_lab[i, 0], f_lab[i, 1] = fx, fy
            xn = c1 * X[i, 0] - s1 * X[i, 1]
            yn = s1 * X[i, 0] + c1 * X[i, 1] + y1
            vx, vy = (xn - x[i, 0]) * inv_dt, (yn - x[i, 1]) * inv_dt
            if owned:
                vbx, vby = 0.5 * (vx + vel[i, 0]), 0.5 * (vy + vel[i, 1])
                w_tied += (0.5 * mass[i] * (vx * vx + vy * vy - vel[i, 0] ** 2 - vel[i, 1] ** 2)
                           + dt * (fx * vbx + fy * vby))
                qx, qy = x[i, 0] - dt * vel[i, 0], x[i, 1] - dt * vel[i, 1]
                w_rot += 0.5 * (f_body[i, 0] * (dc1 * xn + ds1 * yn - dcm * qx - dsm * qy)
                                + f_body[i, 1] * (-ds1 * xn + dc1 * yn + dsm * qx - dcm * qy))
            x[i, 0], x[i, 1] = xn, yn
            vel[i, 0], vel[i, 1] = vx, vy
    out[0], out[8] = w_tied, w_rot
