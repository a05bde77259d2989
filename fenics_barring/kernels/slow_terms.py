"""The multi-rate update of the slow Prony terms (docs/model.md, "Material"), compiled (numba): :func:`slow_update`, called
before the force pass of a step in which a level of slow terms is due."""

import numpy as np

from fenics_barring.kernels.jit import _THIRD, _jit_cells


#: cells per block of :func:`slow_update` (its scratch stays in L1)
SLOW_BLOCK = 512


@_jit_cells
def _slow_block(c0, nb, Z, hrow, vrow, G2, K0, g, k, area, due, inv_m, g_ptr, sl_g, sl_cg, k_ptr, sl_k, sl_ck,
                El, Ei, IL, rebase, resum, slow_g, slow_k, W, dS, diss):
    """The cells c0..c0+nb-1 (c0 unsigned) of :func:`slow_update`; returns ``diss`` plus their dissipation
    (a function of its own so that LLVM vectorises its loops, as for :func:`cover_forces`)."""
    for b in range(nb):
        c = c0 + np.uint64(b)
        W[6, b] = 0.0  # dissipation
        phi = Z[0, c] + Z[1, c]
        W[9, b], W[10, b], W[11, b], W[12, b] = Z[0, c] - phi * _THIRD, Z[1, c] - phi * _THIRD, Z[2, c], phi
        dS[0, c], dS[1, c], dS[2, c] = 0.0, 0.0, 0.0
    for jl in range(due.shape[0]):
        lv, im = due[jl], inv_m[jl]
        for b in range(nb):  # the interval's mean strain and change of strain (deviatoric, volumetric)
            c = c0 + np.uint64(b)
            mxx = (Ei[0, c] - IL[lv, 0, c]) * im
            myy = (Ei[1, c] - IL[lv, 1, c]) * im
            mxy = (Ei[2, c] - IL[lv, 2, c]) * im
            rxx, ryy, rxy = Z[0, c] - El[lv, 0, c], Z[1, c] - El[lv, 1, c], Z[2, c] - El[lv, 2, c]
            mphi, rphi = mxx + myy, rxx + ryy
            W[0, b], W[1, b], W[2, b] = mxx - mphi * _THIRD, myy - mphi * _THIRD, mxy
            W[3, b], W[4, b], W[5, b] = rxx - rphi * _THIRD, ryy - rphi * _THIRD, rxy
            W[7, b], W[8, b] = mphi, rphi
        for j in range(g_ptr[jl], g_ptr[jl + 1]):
            r = hrow + 3 * sl_g[j]
            a, cm, ck, dg = sl_cg[j, 0], sl_cg[j, 1], sl_cg[j, 2], sl_cg[j, 3]
            gi = G2 * g[sl_g[j]]
            for b in range(nb):
                c = c0 + np.uint64(b)
                hx, hy, hs = Z[r, c], Z[r + 1, c], Z[r + 2, c]
                nx = a * hx + cm * W[0, b] + ck * W[3, b]
                ny = a * hy + cm * W[1, b] + ck * W[4, b]
                ns = a * hs + cm * W[2, b] + ck * W[5, b]
                qx, qy, qs = nx - hx, ny - hy, ns - hs
                ax, ay, az = 2.0 * W[9, b] - hx - nx, 2.0 * W[10, b] - hy - ny, 2.0 * W[11, b] - hs - ns
                W[6, b] += dg * (ax * qx + ay * qy + (ax + ay) * (qx + qy) + 2.0 * az * qs)  # G_i (a + a'):q
                Z[r, c], Z[r + 1, c], Z[r + 2, c] = nx, ny, ns
                Z[3, c] -= gi * qx
                Z[4, c] -= gi * qy
                Z[5, c] -= gi * qs
                dS[0, c] -= gi * qx
                dS[1, c] -= gi * qy
                dS[2, c] -= gi * qs
        for j in range(k_ptr[jl], k_ptr[jl + 1]):
            r = vrow + sl_k[j]
            a, cm, ck, dk = sl_ck[j, 0], sl_ck[j, 1], sl_ck[j, 2], sl_ck[j, 3]
            ki = K0 * k[sl_k[j]]
            for b in range(nb):
                c = c0 + np.uint64(b)
                vi = Z[r, c]
                nv = a * vi + cm * W[7, b] + ck * W[8, b]
                q = nv - vi
                W[6, b] += dk * (2.0 * W[12, b] - vi - nv) * q  # ½K_i (b + b') q
                Z[r, c] = nv
                Z[3, c] -= ki * q
                Z[4, c] -= ki * q
                dS[0, c] -= ki * q
                dS[1, c] -= ki * q
        for b in range(nb):
            c = c0 + np.uint64(b)
            El[lv, 0, c], El[lv, 1, c], El[lv, 2, c] = Z[0, c], Z[1, c], Z[2, c]
            if rebase:
                IL[lv, 0, c], IL[lv, 1, c], IL[lv, 2, c] = 0.0, 0.0, 0.0
            else:
                IL[lv, 0, c], IL[lv, 1, c], IL[lv, 2, c] = Ei[0, c], Ei[1, c], Ei[2, c]
    for b in range(nb):
        c = c0 + np.uint64(b)
        if rebase:
            Ei[0, c], Ei[1, c], Ei[2, c] = 0.0, 0.0, 0.0
        if resum:
            hx, hy, hs, vv = 0.0, 0.0, 0.0, 0.0
            for j in range(slow_g.shape[0]):
                r = hrow + 3 * slow_g[j]
                hx += g[slow_g[j]] * Z[r, c]
                hy += g[slow_g[j]] * Z[r + 1, c]
                hs += g[slow_g[j]] * Z[r + 2, c]
            for j in range(slow_k.shape[0]):
                vv += k[slow_k[j]] * Z[vrow + slow_k[j], c]
            Z[3, c], Z[4, c], Z[5, c] = -G2 * hx - K0 * vv, -G2 * hy - K0 * vv, -G2 * hs
        diss += W[6, b] * area[c]
    return diss


@_jit_cells
def slow_update(Z, hrow, vrow, G0, K0, g, k, area, due, inv_m, g_ptr, sl_g, sl_cg, k_ptr, sl_k, sl_ck,
                El, Ei, IL, rebase, resum, slow_g, slow_k, W, dS):
    """Multi-rate update of the slow Prony terms of the levels due, and their held stress S (docs/model.md, "Material").

    Called before :func:`cover_forces` of step n, it advances each due level's terms from its
    previous update to t^{n-1} (the strain E in Z is e^{n-1}; Ei sums the steps up to n-1), over
    its interval Δ = m Δt, by h ← a h + (1 - a) ē + κ (e - e_L) with κ = (1 + a)/2 - β (a, β of
    Δ): ē is the interval's mean strain (Ei - IL)/m, e_L the strain at the level's previous
    update (El). That is the exact update for strain linear over Δ, and for any strain history
    it takes the interval's mean strain exactly, so oscillations shorter than Δ enter a slow
    term as their average instead of as samples. S (rows 3-5 of Z) gets the terms' stress
    increments, or is re-summed from all slow terms with ``resum`` (no round-off drift).
    Cells are taken in blocks of SLOW_BLOCK, term by term within a block.

    Args:
        Z, hrow, vrow, G0, K0: as in :func:`cover_forces`; g, k: all the Prony weights; area: cell areas (m²).
        due, inv_m: the levels updated now (rows of El, IL) and 1/m of each.
        g_ptr, sl_g, sl_cg: the shear terms of level due[j] are sl_g[g_ptr[j]:g_ptr[j+1]], with
            (a, 1-a, κ, G_i) in sl_cg; k_ptr, sl_k, sl_ck: the same for bulk (last entry ½K_i).
        El, IL: (n_levels, 3, n_cells) strain and Ei at each level's previous update; set here.
        rebase: every level is due: Ei and IL restart at 0 (keeps the sums short).
        slow_g, slow_k: all slow terms (for ``resum``).
        W: (13, SLOW_BLOCK) scratch.
        dS: (3, n_cells) set to the change of S by this update, for the share of the dissipation
            that :func:`cover_forces` books (``cross``).
    Returns:
        Energy dissipated by the updated terms per unit width (J/m) at the strain e^{n-1}: the
        free-energy decrease G_i (2e - h_i - h_i'):(h_i' - h_i) + ½K_i (2φ - v_i - v_i')(v_i' - v_i)
        (with :func:`cover_forces`' share, the booking of :func:`fenics_barring.material.dissipation_increment`).
    """
    G2 = 2.0 * G0
    n = Z.shape[1]
    diss = 0.0
    for first in range(0, n, SLOW_BLOCK):
        diss = _slow_block(np.uint64(first), min(SLOW_BLOCK, n - first), Z, hrow, vrow, G2, K0, g, k, area, due, inv_m,
                           g_ptr, sl_g, sl_cg, k_ptr, sl_k, sl_ck, El, Ei, IL, rebase, resum, slow_g, slow_k, W, dS,
                           diss)
    return diss
