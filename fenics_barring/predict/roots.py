"""The numerics of the root finder: complex Newton iteration (:func:`newton`), homotopy continuation of a set of
roots (:func:`continuation`), removal of duplicate roots (:func:`unique_roots`) and the exact integral of e^{−bθ}
against a piecewise-linear kernel (:func:`exp_integral`)."""

from __future__ import annotations

import numpy as np


def _phi1(x):
    """(1 − e^{−x})/x for complex x (series near 0)."""
    x = np.asarray(x, complex)
    small = np.abs(x) < 1e-3
    xs = np.where(small, 1.0, x)
    out = -np.expm1(-xs) / xs
    return np.where(small, 1 - x / 2 + x**2 / 6 - x**3 / 24, out)


def _phi2(x):
    """∫_0^1 t e^{−x t} dt = (1 − (1 + x) e^{−x})/x² for complex x (series near 0)."""
    x = np.asarray(x, complex)
    small = np.abs(x) < 2e-2
    xs = np.where(small, 1.0, x)
    out = (-np.expm1(-xs) - xs * np.exp(-xs)) / xs**2
    ser = 0.5 - x / 3 + x**2 / 8 - x**3 / 30 + x**4 / 144 - x**5 / 840
    return np.where(small, ser, out)


def exp_integral(b, h: float, w: np.ndarray) -> np.ndarray:
    """∫_0^{(n−1)h} e^{−bθ} w(θ) dθ, w piecewise linear through w[j] at θ = j h; exact, b complex array.

    Args:
        b: (m,) complex decay rates (1/rad).
        h: grid step (rad).
        w: (n,) or (m, n) real values.
    Returns:
        (m,) complex integrals.
    """
    b = np.atleast_1d(np.asarray(b, complex))
    w = np.asarray(w, float)
    theta = h * np.arange(w.shape[-1] - 1)
    x = b * h
    p1, p2 = _phi1(x)[:, None], _phi2(x)[:, None]
    e = np.exp(-b[:, None] * theta[None, :])
    w0, dw = w[..., :-1], np.diff(w, axis=-1)
    return h * np.sum(e * (w0 * p1 + dw * p2), axis=-1)


def newton(f, s0, tol: float = 1e-10, maxiter: int = 80, max_step=None, scale=None) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised complex Newton iteration on an analytic ``f`` (array → array) with a central-difference derivative.

    Args:
        f: analytic function of a complex array, element-wise.
        s0: starting points.
        tol: convergence when |Δs| < tol · scale.
        max_step: cap on |Δs| per iteration (scalar or per-point array), or None.
        scale: per-point length scale of s (default 1 + |s0|): the difference step is 1e-6 scale.
            A root closer than ~1e-4 scale to a singularity or another root needs a smaller one.
    Returns:
        (s, converged) arrays; points whose iteration produced a non-finite value are NaN.
    """
    s = np.array(s0, complex, ndmin=1)
    sc = np.broadcast_to(np.asarray(1.0 + np.abs(s) if scale is None else scale, float), s.shape).copy()
    done = np.zeros(s.shape, bool)
    ok = np.zeros(s.shape, bool)
    for _ in range(maxiter):
        act = np.flatnonzero(~done)
        if act.size == 0:
            break
        sa, h = s[act], 1e-6 * sc[act]
        with np.errstate(all="ignore"):
            fa = f(sa)
            d = (f(sa + h) - f(sa - h)) / (2 * h)
            step = fa / d
        bad = ~np.isfinite(step)
        step[bad] = 0.0
        if max_step is not None:
            cap = np.broadcast_to(np.asarray(max_step, float), s.shape)[act]
            big = np.abs(step) > cap
            step[big] *= cap[big] / np.abs(step[big])
        s[act] = sa - step
        conv = (np.abs(step) < tol * sc[act]) & ~bad
        done[act[conv | bad]] = True
        ok[act[conv]] = True
        s[act[bad]] = np.nan
    return s, ok & np.isfinite(s)


def continuation(family, s0, scale, cap, lambdas) -> tuple[np.ndarray, np.ndarray]:
    """Follow the roots ``s0`` of ``family(λ0)`` through λ in ``lambdas`` by complex Newton steps (:func:`newton`).

    Args:
        family: λ → an analytic function of a complex array (element-wise) whose roots are sought.
        s0: the roots at the start (1/s).
        scale: per-root length scale (1/s): Newton's step cap is min(``cap``, scale), its tolerance 1e-8 scale.
        cap: largest Newton step (1/s).
        lambdas: the continuation steps, ending at the λ whose roots are wanted.
    Returns:
        (s, converged at the last λ); a point that fails at one λ retries from its last value at the next.
    """
    s = np.array(s0, complex, ndmin=1)
    ok = np.ones(s.size, bool)
    for lam in lambdas:
        s_new, ok = newton(family(lam), s, max_step=np.minimum(cap, scale), scale=scale, tol=1e-8)
        s = np.where(ok, s_new, s)
    return s, ok


def unique_roots(s: np.ndarray, labels: list, rtol: float = 1e-6, scale=None) -> tuple[np.ndarray, list]:
    """Roots with duplicates (|Δs| < rtol · scale, default scale 1 + |s|) removed, keeping the first label of each."""
    scale = 1.0 + np.abs(s) if scale is None else np.broadcast_to(np.asarray(scale, float), np.shape(s))
    keep_s, keep_l, keep_c = [], [], []
    for z, lab, c in zip(s, labels, scale):
        if any(abs(z - y) < rtol * min(c, cy) for y, cy in zip(keep_s, keep_c)):
            continue
        keep_s.append(z)
        keep_l.append(lab)
        keep_c.append(c)
    return np.array(keep_s, complex), keep_l
