"""Compiled (numba) kernels of the explicit step. Each has a readable twin elsewhere:

* :func:`cell_forces` fuses strain → Prony update → stress → nodal force, reading the CSR
  arrays of the UFL strain operator B (:class:`fenics_barring.forms.StrainOperator`). Its
  oracle is :class:`fenics_barring.forms.InternalForceForm` + :mod:`fenics_barring.material`.
* :func:`advance_nodes` is the node part of the central-difference step (paper Eqs. 3-5)
  with kinematic contact (SPEC §4); :mod:`fenics_barring.contact` holds the formulas.

Rotation convention: R(θ) = [[c, -s], [s, c]] with c = cos θ, s = sin θ maps body-frame
vectors to the lab; lab position x = R(θ)(X + u).
"""

from __future__ import annotations

import numba
import numpy as np

_jit = numba.njit(cache=True, fastmath=False, nogil=True)


@_jit
def body_displacement(x, X, c, s, u):
    """u = R(θ)ᵀ x - X for every local node; x, X, u are (n, 2)."""
    for i in range(x.shape[0]):
        u[i, 0] = c * x[i, 0] + s * x[i, 1] - X[i, 0]
        u[i, 1] = -s * x[i, 0] + c * x[i, 1] - X[i, 1]


@_jit
def cell_forces(indptr, indices, data, area, u, eps, h, v, G0, K0, g, k,
                ag, cg_old, cg_new, ak, ck_old, ck_new, dg, dk, update, f):
    """Internal nodal forces f = Bᵀ σ (N/m, body frame) and the Prony update, fused per cell.

    Args:
        indptr, indices, data: CSR of B (rows 3*cell + comp, columns 2*node + comp, local).
        area: (n_cells,) cell areas (m²).
        u: (2 n_local,) body-frame displacements (m).
        eps: (n_cells, 3) cell strains (ε_xx, ε_yy, ε_xy) of the previous evaluation; overwritten.
        h: (n_cells, m_g, 3) deviatoric internal variables (xx, yy, xy); v: (n_cells, m_k) volumetric.
        G0, K0: instantaneous moduli (Pa); g, k: Prony weights.
        ag, cg_old, cg_new: per shear term a, β - a, 1 - β of the exact update over this interval;
        ak, ck_old, ck_new: the same for the bulk terms.
        dg, dk: per term 2 G_i τ_i / Δ and K_i τ_i / Δ (midpoint dissipation weights).
        update: (m_g + m_k,) bool, which terms are updated in this call (multi-rate).
        f: (2 n_local,) output, zeroed here.
    Returns:
        Energy dissipated over the interval per unit width (J/m), summed over the cells.
    """
    f[:] = 0.0
    mg = g.shape[0]
    mk = k.shape[0]
    diss = 0.0
    for c in range(area.shape[0]):
        r0 = 3 * c
        e0, e1, e2 = 0.0, 0.0, 0.0
        for j in range(indptr[r0], indptr[r0 + 1]):
            e0 += data[j] * u[indices[j]]
        for j in range(indptr[r0 + 1], indptr[r0 + 2]):
            e1 += data[j] * u[indices[j]]
        for j in range(indptr[r0 + 2], indptr[r0 + 3]):
            e2 += data[j] * u[indices[j]]
        inv_a = 1.0 / area[c]
        exx, eyy, exy = e0 * inv_a, e1 * inv_a, 0.5 * e2 * inv_a
        phi = exx + eyy
        dxx, dyy = exx - phi / 3.0, eyy - phi / 3.0
        pxx = eps[c, 0] - (eps[c, 0] + eps[c, 1]) / 3.0
        pyy = eps[c, 1] - (eps[c, 0] + eps[c, 1]) / 3.0
        pxy = eps[c, 2]
        pphi = eps[c, 0] + eps[c, 1]
        sxx, syy, sxy, sv = 0.0, 0.0, 0.0, 0.0
        dcell = 0.0
        for i in range(mg):
            hx, hy, hs = h[c, i, 0], h[c, i, 1], h[c, i, 2]
            if update[i]:
                nx = ag[i] * hx + cg_old[i] * pxx + cg_new[i] * dxx
                ny = ag[i] * hy + cg_old[i] * pyy + cg_new[i] * dyy
                ns = ag[i] * hs + cg_old[i] * pxy + cg_new[i] * exy
                qx, qy, qs = nx - hx, ny - hy, ns - hs
                dcell += dg[i] * (qx * qx + qy * qy + (qx + qy) * (qx + qy) + 2.0 * qs * qs)
                h[c, i, 0], h[c, i, 1], h[c, i, 2] = nx, ny, ns
                hx, hy, hs = nx, ny, ns
            sxx += g[i] * hx
            syy += g[i] * hy
            sxy += g[i] * hs
        for i in range(mk):
            vi = v[c, i]
            if update[mg + i]:
                nv = ak[i] * vi + ck_old[i] * pphi + ck_new[i] * phi
                q = nv - vi
                dcell += dk[i] * q * q
                v[c, i] = nv
                vi = nv
            sv += k[i] * vi
        p = K0 * (phi - sv)
        s0 = 2.0 * G0 * (dxx - sxx) + p
        s1 = 2.0 * G0 * (dyy - syy) + p
        s2 = 2.0 * G0 * (exy - sxy)
        diss += dcell * area[c]
        eps[c, 0], eps[c, 1], eps[c, 2] = exx, eyy, exy
        for j in range(indptr[r0], indptr[r0 + 1]):
            f[indices[j]] += data[j] * s0
        for j in range(indptr[r0 + 1], indptr[r0 + 2]):
            f[indices[j]] += data[j] * s1
        for j in range(indptr[r0 + 2], indptr[r0 + 3]):
            f[indices[j]] += data[j] * s2
    return diss


@_jit
def lab_forces(f_body, c, s, f_lab):
    """f_lab = R(θ) f_body for (n, 2) arrays."""
    for i in range(f_body.shape[0]):
        f_lab[i, 0] = c * f_body[i, 0] - s * f_body[i, 1]
        f_lab[i, 1] = s * f_body[i, 0] + c * f_body[i, 1]


@_jit
def advance_nodes(x, vel, f_lab, mass, free, is_outer, tied, X, n_owned, dt,
                  c1, s1, y1, contact_on, cx, cy, radius, out):
    """Advance all local nodes one central-difference step; contact on the outer free nodes.

    Free nodes: v⁺ = v⁻ - Δt f/m, x* = x + Δt v⁺ (f is the internal force; the contact force
    is the only external one). Outer nodes with x* inside the lower circle (centre (cx, cy),
    radius) are moved back onto it along the normal at x^n, with the velocity that goes with
    the corrected position (SPEC §4, formulas in contact.py). Tied nodes:
    x = R(θ^{n+1}) X + (0, y^{n+1}), v⁺ = Δx/Δt.

    ``out`` (float64[8]) receives owned-node sums: [0] tied Σ ½m(|v⁺|²-|v⁻|²) + f·v̄Δt (J/m),
    [1] contact work Σ f_c·v̄Δt (J/m), [2] vertical contact force (N/m), [3] nodes in
    contact, [4] min and [5] max lab x of the contact nodes (m), [6] contact torque about
    the origin (N m/m), [7] largest penetration before correction (m).
    """
    out[:] = 0.0
    out[4] = np.inf
    out[5] = -np.inf
    r2 = radius * radius
    for j in range(free.shape[0]):
        i = free[j]
        vmx, vmy = vel[i, 0], vel[i, 1]
        vx = vmx - dt * f_lab[i, 0] / mass[i]
        vy = vmy - dt * f_lab[i, 1] / mass[i]
        px, py = x[i, 0] + dt * vx, x[i, 1] + dt * vy
        if contact_on and is_outer[i]:
            dx, dy = px - cx, py - cy
            d2 = dx * dx + dy * dy
            if d2 < r2:
                nx, ny = x[i, 0] - cx, x[i, 1] - cy
                nn = np.sqrt(nx * nx + ny * ny)
                nx, ny = nx / nn, ny / nn
                pn = dx * nx + dy * ny
                sc = -pn + np.sqrt(pn * pn + r2 - d2)
                px += sc * nx
                py += sc * ny
                vx += sc * nx / dt
                vy += sc * ny / dt
                if i < n_owned:
                    fcx = mass[i] * sc * nx / (dt * dt)
                    fcy = mass[i] * sc * ny / (dt * dt)
                    out[1] += 0.5 * dt * (fcx * (vx + vmx) + fcy * (vy + vmy))
                    out[2] += fcy
                    out[3] += 1.0
                    out[4] = min(out[4], x[i, 0])
                    out[5] = max(out[5], x[i, 0])
                    out[6] += x[i, 0] * fcy - x[i, 1] * fcx
                    out[7] = max(out[7], radius - np.sqrt(d2))
        x[i, 0], x[i, 1] = px, py
        vel[i, 0], vel[i, 1] = vx, vy
    for j in range(tied.shape[0]):
        i = tied[j]
        xn = c1 * X[i, 0] - s1 * X[i, 1]
        yn = s1 * X[i, 0] + c1 * X[i, 1] + y1
        vx, vy = (xn - x[i, 0]) / dt, (yn - x[i, 1]) / dt
        if i < n_owned:
            vbx, vby = 0.5 * (vx + vel[i, 0]), 0.5 * (vy + vel[i, 1])
            out[0] += (0.5 * mass[i] * (vx * vx + vy * vy - vel[i, 0] ** 2 - vel[i, 1] ** 2)
                       + dt * (f_lab[i, 0] * vbx + f_lab[i, 1] * vby))
        x[i, 0], x[i, 1] = xn, yn
        vel[i, 0], vel[i, 1] = vx, vy


@_jit
def kinetic_energy(vel, mass, n_owned):
    """Σ ½ m |v|² over the owned nodes (J/m)."""
    ke = 0.0
    for i in range(n_owned):
        ke += 0.5 * mass[i] * (vel[i, 0] ** 2 + vel[i, 1] ** 2)
    return ke
