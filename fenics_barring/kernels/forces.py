"""The cell part of the explicit step, compiled (numba): one pass over the cells from the nodal displacement
to the internal nodal forces.

:func:`cover_forces` fuses displacement gradient → strain (linear, Green-Lagrange, or the corotated strain
increment of a rate form) → Prony update → stress → nodal force in one pass over the cells, on the
coefficients of the UFL strain operator B packed per cell by :func:`pack_strain_operator`
(:class:`fenics_barring.forms.StrainOperator`); its oracle is :class:`fenics_barring.forms.InternalForceForm`
+ :mod:`fenics_barring.kinematics` + :mod:`fenics_barring.material`. :func:`cover_step` is the cell part of
a step in one call: :func:`body_displacement`, :func:`cover_forces` and :func:`tied_force_y`.
"""

import numba
import numpy as np

from fenics_barring.kernels.jit import _THIRD, _jit, _jit_cells


@_jit
def body_displacement(x, X, c, s, u):
    """u = R(θ)ᵀ x - X for every local node; x, X, u are (n, 2)."""
    for i in range(x.shape[0]):
        u[i, 0] = c * x[i, 0] + s * x[i, 1] - X[i, 0]
        u[i, 1] = -s * x[i, 0] + c * x[i, 1] - X[i, 1]


def pack_strain_operator(indptr, indices, data, area):
    """Per-cell form of the UFL strain operator B for :func:`cover_forces` (set-up, numpy).

    B (rows 3c + (xx, yy, 2xy), columns 2 node + comp, local numbering) of P1 triangles has,
    for cell c with nodes n_a (a = 0, 1, 2), the entries B[3c, 2n_a] = b_a, B[3c+1, 2n_a+1] = d_a,
    B[3c+2, 2n_a] = d_a, B[3c+2, 2n_a+1] = b_a with b_a = A ∂N_a/∂x, d_a = A ∂N_a/∂y, and zeros
    elsewhere. This reads b_a and d_a from the assembled rows and checks that structure (to
    round-off) instead of assuming it; dolfinx assembles each row with all 6 dofs of its cell.

    Args:
        indptr, indices, data: local CSR of B (:class:`fenics_barring.forms.StrainOperator`).
        area: (n_cells,) cell areas A (m²).

    Returns:
        nodes: (n_cells, 3) uint32 local node indices (unsigned: no negative-index handling in the kernel).
        geo: (n_cells, 8) float64, one 64-byte record per cell: [b_0, b_1, b_2, d_0, d_1, d_2, 1/A, A].

    Raises:
        ValueError: if B does not have the P1 structure above.
    """
    n_cells = area.shape[0]
    indptr = np.asarray(indptr)
    if indptr.shape[0] - 1 != 3 * n_cells or np.any(np.diff(indptr) != 6):
        raise ValueError("B must have 3 rows per cell with the 6 dofs of its cell in each (P1 triangles)")
    cols = np.asarray(indices).reshape(n_cells, 3, 6)
    vals = np.asarray(data).reshape(n_cells, 3, 6)
    order = np.argsort(cols, axis=2, kind="stable")
    cols = np.take_along_axis(cols, order, axis=2)
    vals = np.take_along_axis(vals, order, axis=2)
    node = cols[:, :, 0::2] // 2
    if (np.any(cols != cols[:, :1, :]) or np.any(cols[:, :, 1::2] != cols[:, :, 0::2] + 1)
            or np.any(cols[:, :, 0::2] % 2 != 0) or np.any(np.diff(node[:, 0], axis=1) == 0)):
        raise ValueError("B does not couple each cell to the x and y dofs of 3 distinct nodes")
    b, d = vals[:, 0, 0::2], vals[:, 1, 1::2]
    scale = np.abs(vals).max(axis=(1, 2))[:, None]
    rest = np.concatenate([vals[:, 0, 1::2], vals[:, 1, 0::2], vals[:, 2, 0::2] - d, vals[:, 2, 1::2] - b], axis=1)
    if np.any(np.abs(rest) > 1e-13 * scale):
        raise ValueError("B is not the strain operator (ε_xx, ε_yy, 2ε_xy) of P1 triangles")
    geo = np.empty((n_cells, 8))
    geo[:, 0:3], geo[:, 3:6] = b, d
    geo[:, 6], geo[:, 7] = 1.0 / area, area
    return node[:, 0].astype(np.uint32), geo


#: cells per block of :func:`cover_forces` (its scratch W, FORCE_ROWS × FORCE_BLOCK, stays in L1)
FORCE_BLOCK = 256
#: rows of the scratch of :func:`cover_forces`: H (4), E (3), the every-step sums (4), dissipation (1), P (4)
FORCE_ROWS = 16


@_jit_cells
def _rate_strain(c0, nb, W, Z, prow, jaumann):
    """Cells c0..c0+nb-1 (c0 unsigned), a rate form (:func:`fenics_barring.kinematics.rate_increment`): the
    corotated strain ê^{n+1} = ê^n (Z rows 0-2) + Q_mᵀ ΔD Q_m from Hⁿ (Z rows prow..prow+3) to H^{n+1}
    (W rows 0-3) into W 4-6; H^{n+1} and the frame at n+1 (cos, sin) into Z rows prow..prow+5. Hughes-Winget midpoint
    ΔL = ΔF F_m⁻¹; the frame is the polar rotation of F (Green-Naghdi) or, with ``jaumann``, the stored frame
    turned by twice the half-angle rotation (1, t)/√(1 + t²), t = ¼(ΔL_yx - ΔL_xy), and renormalised.
    Branch-free per cell: ``jaumann`` is a literal, one compiled loop per value."""
    numba.literally(jaumann)
    for b in range(nb):
        c = c0 + np.uint64(b)
        hxx, hxy, hyx, hyy = (W[0 * FORCE_BLOCK + b], W[1 * FORCE_BLOCK + b], W[2 * FORCE_BLOCK + b],
                              W[3 * FORCE_BLOCK + b])
        pxx, pxy, pyx, pyy = Z[prow, c], Z[prow + 1, c], Z[prow + 2, c], Z[prow + 3, c]
        dxx, dxy, dyx, dyy = hxx - pxx, hxy - pxy, hyx - pyx, hyy - pyy
        mxx, mxy = 1.0 + 0.5 * (pxx + hxx), 0.5 * (pxy + hxy)
        myx, myy = 0.5 * (pyx + hyx), 1.0 + 0.5 * (pyy + hyy)
        ij = 1.0 / (mxx * myy - mxy * myx)
        lxx = (dxx * myy - dxy * myx) * ij  # ΔL = ΔF F_m⁻¹
        lxy = (dxy * mxx - dxx * mxy) * ij
        lyx = (dyx * myy - dyy * myx) * ij
        lyy = (dyy * mxx - dyx * mxy) * ij
        lsym = 0.5 * (lxy + lyx)
        if jaumann:
            t = 0.25 * (lyx - lxy)
            r = 1.0 / np.sqrt(1.0 + t * t)
            qc, qs = r, t * r
            fc, fs = Z[prow + 4, c], Z[prow + 5, c]
            cm, sm = fc * qc - fs * qs, fs * qc + fc * qs
            c1, s1 = cm * qc - sm * qs, sm * qc + cm * qs
            r = 1.0 / np.sqrt(c1 * c1 + s1 * s1)
            c1, s1 = c1 * r, s1 * r
        else:
            cm, sm = mxx + myy, myx - mxy
            r = 1.0 / np.sqrt(cm * cm + sm * sm)
            cm, sm = cm * r, sm * r
            c1, s1 = 2.0 + hxx + hyy, hyx - hxy
            r = 1.0 / np.sqrt(c1 * c1 + s1 * s1)
            c1, s1 = c1 * r, s1 * r
        cc, ss, cs = cm * cm, sm * sm, cm * sm
        W[4 * FORCE_BLOCK + b] = Z[0, c] + (cc * lxx + 2.0 * cs * lsym + ss * lyy)
        W[5 * FORCE_BLOCK + b] = Z[1, c] + (ss * lxx - 2.0 * cs * lsym + cc * lyy)
        W[6 * FORCE_BLOCK + b] = Z[2, c] + ((cc - ss) * lsym - cs * (lxx - lyy))
        Z[prow, c], Z[prow + 1, c], Z[prow + 2, c], Z[prow + 3, c] = hxx, hxy, hyx, hyy
        Z[prow + 4, c], Z[prow + 5, c] = c1, s1


@numba.njit(inline="always", fastmath=False, error_model="numpy")
def _strain_at(hxx, hxy, hyx, hyy, green):
    """A total form's strain (E_xx, E_yy, E_xy) of H: linear ε = ½(H + Hᵀ) or, with ``green`` (a constant
    where this is inlined), Green-Lagrange E = ½(H + Hᵀ + HᵀH)."""
    exx, eyy, exy = hxx, hyy, 0.5 * (hxy + hyx)
    if green:
        exx += 0.5 * (hxx * hxx + hyx * hyx)
        eyy += 0.5 * (hxy * hxy + hyy * hyy)
        exy += 0.5 * (hxx * hxy + hyx * hyy)
    return exx, eyy, exy


@_jit_cells
def _strain(nb, W, green):
    """:func:`_strain_at` of the block's H (W rows 0-3) into W rows 4-6."""
    numba.literally(green)
    for b in range(nb):
        hxx, hxy, hyx, hyy = (W[0 * FORCE_BLOCK + b], W[1 * FORCE_BLOCK + b], W[2 * FORCE_BLOCK + b],
                              W[3 * FORCE_BLOCK + b])
        W[4 * FORCE_BLOCK + b], W[5 * FORCE_BLOCK + b], W[6 * FORCE_BLOCK + b] = _strain_at(hxx, hxy, hyx, hyy, green)


@numba.njit(inline="always", fastmath=False, error_model="numpy")
def _terms_at(c, Z, hrow, vrow, advance, l0_g, w0_g, c0_g, l0_k, w0_k, c0_k, exx, eyy, exy):
    """Cell c: from the new strain (exx, eyy, exy) and the previous one (Z rows 0-2), the every-step terms
    (advanced if ``advance``, a constant where this is inlined); returns their sums Σ g_i h_i (xx, yy, xy),
    Σ k_i v_i and their dissipation (the kernel's weights, see :func:`cover_forces`)."""
    phi = exx + eyy
    dxx, dyy = exx - phi * _THIRD, eyy - phi * _THIRD
    oxx, oyy, oxy = Z[0, c], Z[1, c], Z[2, c]
    ophi = oxx + oyy
    pxx, pyy = oxx - ophi * _THIRD, oyy - ophi * _THIRD
    dcell = 0.0
    sxx, syy, sxy, sv = 0.0, 0.0, 0.0, 0.0
    for j in range(len(l0_g)):
        r = hrow + 3 * l0_g[j]
        a, co, cn, dg = c0_g[j]
        hx, hy, hs = Z[r, c], Z[r + 1, c], Z[r + 2, c]
        if advance:
            nx = a * hx + co * pxx + cn * dxx
            ny = a * hy + co * pyy + cn * dyy
            ns = a * hs + co * oxy + cn * exy
            qx, qy, qs = nx - hx, ny - hy, ns - hs
            ax, ay, az = pxx - hx + dxx - nx, pyy - hy + dyy - ny, oxy - hs + exy - ns
            dcell += dg * (ax * qx + ay * qy + (ax + ay) * (qx + qy) + 2.0 * az * qs)  # G_i (a⁻ + a⁺):q
            Z[r, c], Z[r + 1, c], Z[r + 2, c] = nx, ny, ns
            hx, hy, hs = nx, ny, ns
        sxx += w0_g[j] * hx
        syy += w0_g[j] * hy
        sxy += w0_g[j] * hs
    for j in range(len(l0_k)):
        r = vrow + l0_k[j]
        a, co, cn, dk = c0_k[j]
        vi = Z[r, c]
        if advance:
            nv = a * vi + co * ophi + cn * phi
            q = nv - vi
            dcell += dk * (ophi - vi + phi - nv) * q  # ½K_i (b⁻ + b⁺) q
            Z[r, c] = nv
            vi = nv
        sv += w0_k[j] * vi
    return sxx, syy, sxy, sv, dcell


@_jit_cells
def _every_step_terms(c0, nb, W, Z, hrow, vrow, advance, l0_g, w0_g, c0_g, l0_k, w0_k, c0_k):
    """Cells c0..c0+nb-1 (c0 unsigned): :func:`_terms_at` of the new strain (W rows 4-6, :func:`_strain` or
    :func:`_rate_strain`), the sums into W 7-10, the dissipation into W 11. Branch-free per cell: ``advance``
    is a literal, one compiled loop per value, so the loop vectorises."""
    numba.literally(advance)
    for b in range(nb):
        c = c0 + np.uint64(b)
        exx, eyy, exy = W[4 * FORCE_BLOCK + b], W[5 * FORCE_BLOCK + b], W[6 * FORCE_BLOCK + b]
        sxx, syy, sxy, sv, dcell = _terms_at(c, Z, hrow, vrow, advance, l0_g, w0_g, c0_g, l0_k, w0_k, c0_k,
                                             exx, eyy, exy)
        (W[7 * FORCE_BLOCK + b], W[8 * FORCE_BLOCK + b], W[9 * FORCE_BLOCK + b],
         W[10 * FORCE_BLOCK + b]) = sxx, syy, sxy, sv
        W[11 * FORCE_BLOCK + b] = dcell


@numba.njit(inline="always", fastmath=False, error_model="numpy")
def _short_terms_at(c, Z, hrow, vrow, l1_g, w1_g, c1_g, l1_k, w1_k, c1_k, G2, K0, exx, eyy, exy, dcell):
    """Cell c, a call ``due1``: the short-interval terms from E1 (Z rows 6-8, their last update) to this call's
    strain (exx, eyy, exy), with the previous call's strain in Z rows 0-2; their change of the held stress
    into Z rows 3-5, this strain into E1; returns ``dcell`` plus their dissipation."""
    phi = exx + eyy
    dxx, dyy = exx - phi * _THIRD, eyy - phi * _THIRD
    oxx, oyy, oxy = Z[0, c], Z[1, c], Z[2, c]
    ophi = oxx + oyy
    pxx, pyy = oxx - ophi * _THIRD, oyy - ophi * _THIRD
    lxx, lyy, lxy = Z[6, c], Z[7, c], Z[8, c]
    lphi = lxx + lyy
    lxx, lyy = lxx - lphi * _THIRD, lyy - lphi * _THIRD
    tx, ty, ts = Z[3, c], Z[4, c], Z[5, c]
    for j in range(len(l1_g)):
        r = hrow + 3 * l1_g[j]
        a, co, cn, dg = c1_g[j]
        hx, hy, hs = Z[r, c], Z[r + 1, c], Z[r + 2, c]
        qx = a * hx + co * lxx + cn * dxx - hx
        qy = a * hy + co * lyy + cn * dyy - hy
        qs = a * hs + co * lxy + cn * exy - hs
        ax, ay, az = pxx - hx + dxx - hx - qx, pyy - hy + dyy - hy - qy, oxy - hs + exy - hs - qs
        dcell += dg * (ax * qx + ay * qy + (ax + ay) * (qx + qy) + 2.0 * az * qs)
        Z[r, c], Z[r + 1, c], Z[r + 2, c] = hx + qx, hy + qy, hs + qs
        gi = G2 * w1_g[j]
        tx -= gi * qx
        ty -= gi * qy
        ts -= gi * qs
    for j in range(len(l1_k)):
        r = vrow + l1_k[j]
        a, co, cn, dk = c1_k[j]
        vi = Z[r, c]
        q = a * vi + co * lphi + cn * phi - vi
        dcell += dk * (ophi - vi + phi - vi - q) * q
        Z[r, c] = vi + q
        tv = K0 * w1_k[j] * q
        tx -= tv
        ty -= tv
    Z[3, c], Z[4, c], Z[5, c] = tx, ty, ts
    Z[6, c], Z[7, c], Z[8, c] = exx, eyy, exy
    return dcell


@numba.njit(inline="always", fastmath=False, error_model="numpy")
def _short_sum_at(c, Z, Ei, acc1, exx, eyy, exy):
    """Cell c, a call of the short-interval group: its interval as one trapezoid of the slow terms' strain
    sum, Ei += acc1 (E1 + E), E1 in Z rows 6-8, E = (exx, eyy, exy) this call's strain."""
    Ei[0, c] += acc1 * (Z[6, c] + exx)
    Ei[1, c] += acc1 * (Z[7, c] + eyy)
    Ei[2, c] += acc1 * (Z[8, c] + exy)


@numba.njit(inline="always", fastmath=False, error_model="numpy")
def _stress_at(c, Z, G2, K0, exx, eyy, exy, sxx, syy, sxy, sv):
    """Cell c: the stress S (xx, yy, xy) with the instantaneous moduli, the every-step terms' sums and the
    held stress (Z rows 3-5); the new strain into Z rows 0-2."""
    phi = exx + eyy
    dxx, dyy = exx - phi * _THIRD, eyy - phi * _THIRD
    p = K0 * (phi - sv)
    s0 = G2 * (dxx - sxx) + p + Z[3, c]
    s1 = G2 * (dyy - syy) + p + Z[4, c]
    s2 = G2 * (exy - sxy) + Z[5, c]
    Z[0, c], Z[1, c], Z[2, c] = exx, eyy, exy
    return s0, s1, s2


@numba.njit(inline="always", fastmath=False, error_model="numpy")
def _pk1_green(hxx, hxy, hyx, hyy, s0, s1, s2):
    """P = (I + H) S (xx, xy, yx, yy) of the Green-Lagrange stress S (xx, yy, xy)."""
    return ((1.0 + hxx) * s0 + hxy * s2, (1.0 + hxx) * s2 + hxy * s1,
            hyx * s0 + (1.0 + hyy) * s2, hyx * s2 + (1.0 + hyy) * s1)


@_jit_cells
def _stress(c0, nb, W, Z, G2, K0, green, rate, prow):
    """Cells c0..c0+nb-1 (c0 unsigned): :func:`_stress_at`, then P = (I + H) S (``green``), P = τ F⁻ᵀ with
    τ = Q S Qᵀ, Q the frame in Z rows prow + (4, 5) (``rate``: S is the corotated Kirchhoff stress τ̂) or
    P = S into W rows 12-15."""
    numba.literally(green)
    numba.literally(rate)
    for b in range(nb):
        c = c0 + np.uint64(b)
        exx, eyy, exy = W[4 * FORCE_BLOCK + b], W[5 * FORCE_BLOCK + b], W[6 * FORCE_BLOCK + b]
        s0, s1, s2 = _stress_at(c, Z, G2, K0, exx, eyy, exy, W[7 * FORCE_BLOCK + b], W[8 * FORCE_BLOCK + b],
                                W[9 * FORCE_BLOCK + b], W[10 * FORCE_BLOCK + b])
        if green:
            hxx, hxy, hyx, hyy = (W[0 * FORCE_BLOCK + b], W[1 * FORCE_BLOCK + b], W[2 * FORCE_BLOCK + b],
                                  W[3 * FORCE_BLOCK + b])
            (W[12 * FORCE_BLOCK + b], W[13 * FORCE_BLOCK + b], W[14 * FORCE_BLOCK + b],
             W[15 * FORCE_BLOCK + b]) = _pk1_green(hxx, hxy, hyx, hyy, s0, s1, s2)
        elif rate:
            fc, fs = Z[prow + 4, c], Z[prow + 5, c]
            cc, ss, cs = fc * fc, fs * fs, fc * fs
            txx = cc * s0 - 2.0 * cs * s2 + ss * s1  # τ = Q τ̂ Qᵀ
            tyy = ss * s0 + 2.0 * cs * s2 + cc * s1
            txy = (cc - ss) * s2 + cs * (s0 - s1)
            fxx, fxy = 1.0 + W[0 * FORCE_BLOCK + b], W[1 * FORCE_BLOCK + b]
            fyx, fyy = W[2 * FORCE_BLOCK + b], 1.0 + W[3 * FORCE_BLOCK + b]
            ij = 1.0 / (fxx * fyy - fxy * fyx)
            W[12 * FORCE_BLOCK + b] = (txx * fyy - txy * fxy) * ij
            W[13 * FORCE_BLOCK + b] = (txy * fxx - txx * fyx) * ij
            W[14 * FORCE_BLOCK + b] = (txy * fyy - tyy * fxy) * ij
            W[15 * FORCE_BLOCK + b] = (tyy * fxx - txy * fyx) * ij
        else:
            (W[12 * FORCE_BLOCK + b], W[13 * FORCE_BLOCK + b], W[14 * FORCE_BLOCK + b],
             W[15 * FORCE_BLOCK + b]) = s0, s2, s2, s1


@_jit_cells
def _viscous(c0, nb, W, Z, brow, G2, K0, bs):
    """Cells c0..c0+nb-1 (c0 unsigned): the numerical damping's viscous stress (docs/model.md, "Numerical damping",
    :mod:`fenics_barring.numerical_damping`) of the step's strain increment ΔE (W rows 4-6 less Z rows 0-2)
    folded into the sums W 7-10, its dissipation added to W 11.

    σ_v = bs (2G0 Δe + K0 Δφ I) + q I with bs = β/Δt, Δe the deviatoric increment, Δφ = tr ΔE and the bulk
    viscosity q = Δφ (a1 - a2 min(Δφ, 0)), a1 = ρ L_e b1 c_d/Δt and a2 = ρ (b2 L_e/Δt)² in Z rows brow,
    brow + 1. It enters :func:`_stress_at` as the sums less (bs Δe, bs Δφ + q/K0). Dissipation: the
    trapezoid ½(σ_v^n + σ_v^{n-1}):ΔE, σ_v^{n-1} (xx, yy, xy) in Z rows brow + 2..4 (set here)."""
    for b in range(nb):
        c = c0 + np.uint64(b)
        qxx = W[4 * FORCE_BLOCK + b] - Z[0, c]
        qyy = W[5 * FORCE_BLOCK + b] - Z[1, c]
        qxy = W[6 * FORCE_BLOCK + b] - Z[2, c]
        dphi = qxx + qyy
        q = dphi * (Z[brow, c] - Z[brow + 1, c] * min(dphi, 0.0))
        dxx, dyy = qxx - dphi * _THIRD, qyy - dphi * _THIRD
        vol = bs * K0 * dphi + q
        vxx, vyy, vxy = bs * G2 * dxx + vol, bs * G2 * dyy + vol, bs * G2 * qxy
        W[7 * FORCE_BLOCK + b] -= bs * dxx
        W[8 * FORCE_BLOCK + b] -= bs * dyy
        W[9 * FORCE_BLOCK + b] -= bs * qxy
        W[10 * FORCE_BLOCK + b] -= bs * dphi + q / K0
        W[11 * FORCE_BLOCK + b] += 0.5 * ((vxx + Z[brow + 2, c]) * qxx + (vyy + Z[brow + 3, c]) * qyy
                                          + 2.0 * (vxy + Z[brow + 4, c]) * qxy)
        Z[brow + 2, c], Z[brow + 3, c], Z[brow + 4, c] = vxx, vyy, vxy


@_jit_cells
def _fused_green(c0, nb, W, Z, hrow, vrow, G2, K0, l0_g, w0_g, c0_g, l0_k, w0_k, c0_k, due1,
                 l1_g, w1_g, c1_g, l1_k, w1_k, c1_k, acc1, Ei):
    """Cells c0..c0+nb-1 (c0 unsigned), Green-Lagrange, a call that advances the every-step terms without a
    slow update or a per-step strain sum: strain, every-step terms, (``due1``, a literal, one compiled loop
    per value: the short group's strain sum with acc1 > 0 and the short-interval terms), stress and P in one
    loop per cell, from H in W rows 0-3 to the dissipation in W 11 and P in W 12-15. The same per-cell
    functions, in the same order, as the separate loops: the same results bit for bit, without the round
    trips of the strain and the sums through the scratch."""
    numba.literally(due1)
    for b in range(nb):
        c = c0 + np.uint64(b)
        hxx, hxy, hyx, hyy = (W[0 * FORCE_BLOCK + b], W[1 * FORCE_BLOCK + b], W[2 * FORCE_BLOCK + b],
                              W[3 * FORCE_BLOCK + b])
        exx, eyy, exy = _strain_at(hxx, hxy, hyx, hyy, True)
        sxx, syy, sxy, sv, dcell = _terms_at(c, Z, hrow, vrow, True, l0_g, w0_g, c0_g, l0_k, w0_k, c0_k,
                                             exx, eyy, exy)
        if due1:
            _short_sum_at(c, Z, Ei, acc1, exx, eyy, exy)
            dcell = _short_terms_at(c, Z, hrow, vrow, l1_g, w1_g, c1_g, l1_k, w1_k, c1_k, G2, K0, exx, eyy, exy, dcell)
        W[11 * FORCE_BLOCK + b] = dcell
        s0, s1, s2 = _stress_at(c, Z, G2, K0, exx, eyy, exy, sxx, syy, sxy, sv)
        (W[12 * FORCE_BLOCK + b], W[13 * FORCE_BLOCK + b], W[14 * FORCE_BLOCK + b],
         W[15 * FORCE_BLOCK + b]) = _pk1_green(hxx, hxy, hyx, hyy, s0, s1, s2)


@_jit_cells
def _scatter(c0, nb, nodes, geo, W, f, diss):
    """Cells c0..c0+nb-1: scatter f_a = A P ∇N_a, A ∇N_a = (b_a, d_a), of P in W rows 12-15; returns ``diss``
    plus their dissipation (W row 11 times the area), summed in cell order."""
    for b in range(nb):
        c = c0 + np.uint64(b)
        diss += W[11 * FORCE_BLOCK + b] * geo[c, 7]
        pxx_, pxy_, pyx_, pyy_ = (W[12 * FORCE_BLOCK + b], W[13 * FORCE_BLOCK + b], W[14 * FORCE_BLOCK + b],
                                  W[15 * FORCE_BLOCK + b])
        i0, i1, i2 = nodes[c, 0], nodes[c, 1], nodes[c, 2]
        b0, b1, b2 = geo[c, 0], geo[c, 1], geo[c, 2]
        d0, d1, d2 = geo[c, 3], geo[c, 4], geo[c, 5]
        f[2 * i0] += b0 * pxx_ + d0 * pxy_
        f[2 * i0 + 1] += b0 * pyx_ + d0 * pyy_
        f[2 * i1] += b1 * pxx_ + d1 * pxy_
        f[2 * i1 + 1] += b1 * pyx_ + d1 * pyy_
        f[2 * i2] += b2 * pxx_ + d2 * pxy_
        f[2 * i2 + 1] += b2 * pyx_ + d2 * pyy_
    return diss


@_jit_cells
def _force_block(c0, nb, nodes, geo, u, Z, hrow, vrow, prow, G2, K0, kin, l0_g, w0_g, c0_g, l0_k, w0_k, c0_k, advance,
                 l1_g, w1_g, c1_g, l1_k, w1_k, c1_k, due1, accumulate, acc1, Ei, dS, cross, brow, visc, bs, W, f, diss):
    """The cells c0..c0+nb-1 (c0 unsigned) of :func:`cover_forces`; returns ``diss`` plus their dissipation.

    A function of its own, called per block: LLVM vectorises its loops over the block, which it does
    not do for the same loops nested in the loop over the blocks."""
    for b in range(nb):  # gather: H = ∂u/∂X = (1/A) Σ_a u_a ⊗ (b_a, d_a)
        c = c0 + np.uint64(b)
        i0, i1, i2 = nodes[c, 0], nodes[c, 1], nodes[c, 2]
        ux0, uy0 = u[2 * i0], u[2 * i0 + 1]
        ux1, uy1 = u[2 * i1], u[2 * i1 + 1]
        ux2, uy2 = u[2 * i2], u[2 * i2 + 1]
        inv_a = geo[c, 6]
        W[0 * FORCE_BLOCK + b] = (geo[c, 0] * ux0 + geo[c, 1] * ux1 + geo[c, 2] * ux2) * inv_a
        W[1 * FORCE_BLOCK + b] = (geo[c, 3] * ux0 + geo[c, 4] * ux1 + geo[c, 5] * ux2) * inv_a
        W[2 * FORCE_BLOCK + b] = (geo[c, 0] * uy0 + geo[c, 1] * uy1 + geo[c, 2] * uy2) * inv_a
        W[3 * FORCE_BLOCK + b] = (geo[c, 3] * uy0 + geo[c, 4] * uy1 + geo[c, 5] * uy2) * inv_a
    if kin == 1 and advance and not accumulate and not cross and not visc and (acc1 > 0.0 or not due1):
        # the common Green-Lagrange call (on the paper mesh 15 of 16 steps): one loop per cell, then the scatter
        if due1:
            _fused_green(c0, nb, W, Z, hrow, vrow, G2, K0, l0_g, w0_g, c0_g, l0_k, w0_k, c0_k, True,
                         l1_g, w1_g, c1_g, l1_k, w1_k, c1_k, acc1, Ei)
        else:
            _fused_green(c0, nb, W, Z, hrow, vrow, G2, K0, l0_g, w0_g, c0_g, l0_k, w0_k, c0_k, False,
                         l1_g, w1_g, c1_g, l1_k, w1_k, c1_k, acc1, Ei)
        return _scatter(c0, nb, nodes, geo, W, f, diss)
    # strain of the kinematics, then the every-step terms (tuples: unrolled at compile time); constant flags
    # select the loop (one compiled copy of the terms per value of ``advance``, whatever the kinematics)
    if kin == 0:
        _strain(nb, W, False)
    elif kin == 1:
        _strain(nb, W, True)
    elif kin == 2:
        _rate_strain(c0, nb, W, Z, prow, True)
    else:
        _rate_strain(c0, nb, W, Z, prow, False)
    if advance:
        _every_step_terms(c0, nb, W, Z, hrow, vrow, True, l0_g, w0_g, c0_g, l0_k, w0_k, c0_k)
    else:
        _every_step_terms(c0, nb, W, Z, hrow, vrow, False, l0_g, w0_g, c0_g, l0_k, w0_k, c0_k)
    if accumulate:
        for b in range(nb):
            c = c0 + np.uint64(b)
            Ei[0, c] += 0.5 * (Z[0, c] + W[4 * FORCE_BLOCK + b])
            Ei[1, c] += 0.5 * (Z[1, c] + W[5 * FORCE_BLOCK + b])
            Ei[2, c] += 0.5 * (Z[2, c] + W[6 * FORCE_BLOCK + b])
    if due1:  # short-interval terms, from E1 (their last update) to this call's strain
        if acc1 > 0.0:
            for b in range(nb):
                _short_sum_at(c0 + np.uint64(b), Z, Ei, acc1, W[4 * FORCE_BLOCK + b], W[5 * FORCE_BLOCK + b],
                              W[6 * FORCE_BLOCK + b])
        for b in range(nb):
            c = c0 + np.uint64(b)
            exx, eyy, exy = W[4 * FORCE_BLOCK + b], W[5 * FORCE_BLOCK + b], W[6 * FORCE_BLOCK + b]
            W[11 * FORCE_BLOCK + b] = _short_terms_at(c, Z, hrow, vrow, l1_g, w1_g, c1_g, l1_k, w1_k, c1_k, G2, K0,
                                                      exx, eyy, exy, W[11 * FORCE_BLOCK + b])
    if cross:  # the slow update's share: its h jumped between the two ends of the step
        for b in range(nb):
            c = c0 + np.uint64(b)
            W[11 * FORCE_BLOCK + b] -= 0.5 * (dS[0, c] * (W[4 * FORCE_BLOCK + b] - Z[0, c])
                                              + dS[1, c] * (W[5 * FORCE_BLOCK + b] - Z[1, c])
                                              + 2.0 * dS[2, c] * (W[6 * FORCE_BLOCK + b] - Z[2, c]))
    if visc and advance:
        _viscous(c0, nb, W, Z, brow, G2, K0, bs)
    if kin == 1:
        _stress(c0, nb, W, Z, G2, K0, True, False, prow)
    elif kin >= 2:
        _stress(c0, nb, W, Z, G2, K0, False, True, prow)
    else:
        _stress(c0, nb, W, Z, G2, K0, False, False, prow)
    return _scatter(c0, nb, nodes, geo, W, f, diss)


@_jit_cells
def cover_forces(nodes, geo, u, Z, hrow, vrow, prow, G0, K0, kin, l0_g, w0_g, c0_g, l0_k, w0_k, c0_k, advance,
                 l1_g, w1_g, c1_g, l1_k, w1_k, c1_k, due1, accumulate, acc1, Ei, dS, cross, brow, visc, bs, W, f):
    """Internal nodal forces f_a = A P ∇N_a (N/m, body frame) and the every-step Prony update, fused per block
    of cells.

    Per cell: displacement gradient H from the packed strain operator (:func:`pack_strain_operator`),
    strain E of the kinematics ``kin`` (0 linear ε = ½(H + Hᵀ), 1 Green-Lagrange E = ½(H + Hᵀ + HᵀH),
    2 Jaumann and 3 Green-Naghdi: the corotated strain ê advanced by the increment from the previous
    call's H, :func:`_rate_strain`; :mod:`fenics_barring.kinematics`), exact exponential update of the
    every-step Prony terms for strain linear over the step (docs/model.md, "Material"), stress S with the instantaneous
    moduli, P = S (linear), (I + H) S (Green-Lagrange) or τ F⁻ᵀ (rate forms, τ = Q S Qᵀ), scatter into f.
    A rate form's call is a step of its strain path whatever ``advance``: ê, Hⁿ and the frame move on.
    The multi-rate terms enter through their held stress S: the *short-interval* ones
    (a few steps) are advanced here in the calls ``due1``, by the same exact update over their interval,
    from the strain E1 stored at their previous update; :func:`slow_update` advances the others.

    The cells are taken in blocks of FORCE_BLOCK, in passes over the block: gather of H (scalar),
    the material update and the stress (branch-free loops over the state rows, which the compiler
    vectorises: the loop-invariant choices — kinematics, advance, due1, cross — select whole loops),
    the scatter of f and the sum of the dissipation in cell order (scalar). Every per-cell formula,
    and the order of every sum, is that of the one-loop version: the results equal it to round-off.

    Args:
        nodes: (n_cells, 3) uint32; geo: (n_cells, 8) [b_a, d_a, 1/A, A] (:func:`pack_strain_operator`).
        u: (2 n_local,) body-frame displacements (m).
        Z: (n_rows, n_cells) the per-cell state, one row per quantity (one base pointer for the
            compiler): rows 0-2 the strains (ε_xx, ε_yy, ε_xy) of the previous call (overwritten),
            rows 3-5 the stress (xx, yy, xy) of the multi-rate terms, -2G0 Σ g_i h_i - K0 Σ k_i v_i I
            (Pa), rows 6-8 the strain E1 at the short-interval terms' last update, rows
            hrow + 3i + (0, 1, 2) the deviatoric internal variable h_i (xx, yy, xy) of shear term i,
            row vrow + i the volumetric v_i of bulk term i; rate forms only: rows prow + (0, 1, 2, 3) the
            previous call's H (xx, xy, yx, yy), rows prow + (4, 5) the frame (cos α, sin α) (both set here).
        G0, K0: instantaneous moduli (Pa). kin: the kinematics, 0 linear, 1 Green-Lagrange, 2 Jaumann,
            3 Green-Naghdi (:data:`fenics_barring.kinematics.KERNEL_CODE`).
        l0_g, w0_g, c0_g: tuples of the every-step shear terms: index, weight g_i and
            (a, β-a, 1-β, G_i); l0_k, w0_k, c0_k the same for bulk (last entry ½K_i). A tuple
            must not be empty: a term with weight 0 and coefficients (1, 0, 0, 0) is a no-op.
            (G_i, ½K_i: the booked dissipation of :func:`fenics_barring.material.dissipation_increment`,
            G_i (a^n + a^{n+1}):q with p:q = p_xx q_xx + p_yy q_yy + (p_xx+p_yy)(q_xx+q_yy) + 2 p_xy q_xy
            for traceless tensors, a = e - h, q the increment of h.)
        advance: advance the every-step terms (Δt > 0).
        l1_g, w1_g, c1_g, l1_k, w1_k, c1_k: the short-interval terms, as l0_* with the coefficients
            over their interval m Δt; ``due1``: advance them in this call (E1 → this call's strain).
        accumulate, acc1: the trapezoidal sum Ei (3, n_cells) of the strain over the steps, for the
            slow terms: ``accumulate`` adds this step's (e^{n-1} + e^n)/2; with a short-interval
            group, acc1 = m/2 instead adds (E1 + e^n) m/2 in its calls (its interval as one
            trapezoid: the slow intervals are multiples of it).
        dS, cross: (3, n_cells) the change of the held stress S by the :func:`slow_update` of this
            call (set there); ``cross``: there was one, so book its share -½ ΔS:(e^n - e^{n-1}) of
            the dissipation (the update's h changed between the two ends of the step).
        brow, visc, bs: numerical damping (:func:`_viscous`; ``visc`` False: none, and Z has no rows from brow):
            the bulk-viscosity coefficients in Z rows brow, brow + 1, the previous viscous stress in rows
            brow + 2..4, bs = β/Δt (1/s) of the stiffness-proportional damping; applied in the calls with
            ``advance``, its dissipation in the returned sum. Off, the per-cell loops are those without it.
        W: (FORCE_ROWS * FORCE_BLOCK,) scratch, row k of the block at k FORCE_BLOCK (constant offsets: the
            compiler sees that the rows do not overlap).
        f: (2 n_local,) output, zeroed here.
    Returns:
        Energy dissipated by the terms advanced in this call per unit width (J/m), booked as the
        discrete free-energy decrease of the update performed (see c0_g), summed over the cells.
    """
    f[:] = 0.0
    G2 = 2.0 * G0
    diss = 0.0
    n = nodes.shape[0]
    for first in range(0, n, FORCE_BLOCK):
        diss = _force_block(np.uint64(first), min(FORCE_BLOCK, n - first), nodes, geo, u, Z, hrow, vrow, prow, G2, K0,
                            kin, l0_g, w0_g, c0_g, l0_k, w0_k, c0_k, advance, l1_g, w1_g, c1_g, l1_k, w1_k, c1_k, due1,
                            accumulate, acc1, Ei, dS, cross, brow, visc, bs, W, f, diss)
    return diss


@_jit
def cover_step(x, X, c, s, u, u_flat, tied, f_body, nodes, geo, Z, hrow, vrow, prow, G0, K0, kin, l0_g, w0_g, c0_g,
               l0_k, w0_k, c0_k, advance, l1_g, w1_g, c1_g, l1_k, w1_k, c1_k, due1, accumulate, acc1, Ei, dS, cross,
               brow, visc, bs, W, f):
    """The cell part of a step in one compiled call: u = R(θ)ᵀx - X (:func:`body_displacement`), the forces
    and the Prony update (:func:`cover_forces`), and the tied nodes' vertical lab force of this rank's cells.

    Args:
        x, X, c, s, u: as in :func:`body_displacement` (u set here); u_flat: u as (2 n_local,), f_body: f as
            (n_local, 2) (views); tied: every local tied node, owned or ghost.
        the rest: as in :func:`cover_forces`.
    Returns:
        (dissipation (J/m), fy) with fy = Σ [R(θ) f]_y over ``tied`` (N/m) of the forces before any ghost
        exchange, i.e. of this rank's cells only: summed over the ranks, the vertical force of the cover
        on all tied nodes (:func:`tied_force_y` after the exchange, summed in another order).
    """
    body_displacement(x, X, c, s, u)
    diss = cover_forces(nodes, geo, u_flat, Z, hrow, vrow, prow, G0, K0, kin, l0_g, w0_g, c0_g, l0_k, w0_k, c0_k,
                        advance, l1_g, w1_g, c1_g, l1_k, w1_k, c1_k, due1, accumulate, acc1, Ei, dS, cross, brow, visc,
                        bs, W, f)
    return diss, tied_force_y(f_body, tied, c, s)


@_jit
def tied_force_y(f_body, tied_owned, c, s):
    """Σ [R(θ) f_body]_y over the owned tied nodes (N/m): the cover's vertical lab force on the core."""
    fy = 0.0
    for j in range(tied_owned.shape[0]):
        i = tied_owned[j]
        fy += s * f_body[i, 0] + c * f_body[i, 1]
    return fy
