"""The balanced node-to-segment contact of two deformable surfaces, compiled (numba): :func:`balanced_correction`
does what :func:`fenics_barring.surface_contact.balanced_correction` does (its readable twin, held equal to it by
tests/test_two_covered_rolls.py), with the formulas of that module."""

import numpy as np

from fenics_barring.kernels.jit import _jit


@_jit
def nip_run(x, ring, cx, cy, reach, run):
    """The run of ``ring`` within ``reach`` (m) of the point (cx, cy), in ring order, not wrapping, into ``run``;
    returns its length (:func:`fenics_barring.surface_contact.nip_candidates`)."""
    n = ring.size
    r2 = reach * reach
    count = 0
    first = -1
    for j in range(n):   # start after a node that is out of reach, so that the run does not wrap
        i = ring[j]
        dx, dy = x[i, 0] - cx, x[i, 1] - cy
        if dx * dx + dy * dy >= r2:
            first = j
            break
    if first < 0:
        first = n - 1
    for k in range(1, n + 1):
        i = ring[(first + k) % n]
        dx, dy = x[i, 0] - cx, x[i, 1] - cy
        if dx * dx + dy * dy < r2:
            run[count] = i
            count += 1
    return count


@_jit
def _one_pass(xs, ms, slave, ns, xm, mm, master, nm, weight, ds, dm, touch):
    """One pass (:func:`fenics_barring.surface_contact.one_pass`): the ``ns`` slave nodes against the segments of the
    ``nm``-node master run; corrections added to ds, dm; the penetrating slave nodes into ``touch``.
    Returns (their count, the deepest gap's depth m)."""
    count = 0
    depth = 0.0
    if nm < 2:
        return 0, 0.0
    for k in range(ns):
        s = slave[k]
        best, jb, xib = np.inf, 0, 0.0
        for j in range(nm - 1):
            a, b = master[j], master[j + 1]
            tx, ty = xm[b, 0] - xm[a, 0], xm[b, 1] - xm[a, 1]
            dx, dy = xs[s, 0] - xm[a, 0], xs[s, 1] - xm[a, 1]
            xi = min(max((dx * tx + dy * ty) / (tx * tx + ty * ty), 0.0), 1.0)
            qx, qy = dx - xi * tx, dy - xi * ty
            q2 = qx * qx + qy * qy
            if q2 < best:
                best, jb, xib = q2, j, xi
        a, b = master[jb], master[jb + 1]
        tx, ty = xm[b, 0] - xm[a, 0], xm[b, 1] - xm[a, 1]
        length = np.sqrt(tx * tx + ty * ty)
        nx, ny = ty / length, -tx / length
        qx, qy = xs[s, 0] - xm[a, 0] - xib * tx, xs[s, 1] - xm[a, 1] - xib * ty
        gap = qx * nx + qy * ny
        if gap < 0.0:
            w = 1.0 / ms[s] + (1.0 - xib) ** 2 / mm[a] + xib * xib / mm[b]
            lam = -weight * gap / w
            ds[s, 0] += lam / ms[s] * nx
            ds[s, 1] += lam / ms[s] * ny
            ca, cb = lam * (1.0 - xib) / mm[a], lam * xib / mm[b]
            dm[a, 0] -= ca * nx
            dm[a, 1] -= ca * ny
            dm[b, 0] -= cb * nx
            dm[b, 1] -= cb * ny
            touch[count] = s
            count += 1
            depth = max(depth, -gap)
    return count, depth


@_jit
def balanced_correction(xu, mu, ring_u, cu_x, cu_y, radius_u, xl, ml, ring_l, cl_x, cl_y, radius_l, margin, weight,
                        du, dl, run_u, run_l, touch_u, touch_l):
    """Both passes on the predicted positions xu, xl (n, 2) (lab, m): corrections into du, dl (zeroed first, m);
    the penetrating nodes of each surface into touch_u, touch_l (scratch of ring size, as run_u, run_l).

    Returns (touching nodes of the upper surface, of the lower, the deepest penetration m)."""
    du[:] = 0.0
    dl[:] = 0.0
    nu = nip_run(xu, ring_u, cl_x, cl_y, radius_l + margin, run_u)
    nl = nip_run(xl, ring_l, cu_x, cu_y, radius_u + margin, run_l)
    cnt_u, dep_u = _one_pass(xu, mu, run_u, nu, xl, ml, run_l, nl, weight, du, dl, touch_u)
    cnt_l, dep_l = _one_pass(xl, ml, run_l, nl, xu, mu, run_u, nu, weight, dl, du, touch_l)
    return cnt_u, cnt_l, max(dep_u, dep_l)
