"""Steady rolling of a rigid cylinder on a viscoelastic half-space (Hunter's problem), plane strain, frictionless.

An independent solution for the model's rolling contact (docs/validation.md, "Rolling resistance
against Hunter's solution"): a one-dimensional boundary-element method of its own, sharing no code
with the explicit model.

The problem
-----------
A rigid cylinder of radius R* presses with the force P (N/m per unit width) on a half-space whose
material moves through the contact at the speed V in +x (the cylinder's frame; the material enters
at the upstream edge, x < 0). The material is a standard linear solid with a constant Poisson's ratio
ν: E(t) = E0 [1 − g (1 − e^{−t/τ})] (one Prony term with equal shear and bulk weights, the model's
``g = k = [g]``, ``tau = [τ]``), relaxed modulus E∞ = E0 (1 − g). Plane strain replaces E by
E* = E/(1 − ν²); the creep compliance of E* is

    J(t) = J∞ − (J∞ − J0) e^{−t/τ_r},   J0 = (1 − ν²)/E0,  J∞ = (1 − ν²)/E∞,  τ_r = τ/(1 − g).

Surface displacement into the body, u(x), under the pressure p(s) (correspondence principle for the
moving material, the history of the point now at x having passed the load at x − V t):

    u(x) = ∫ p(s) k_v(x − s) ds,
    k_v(ξ) = −(2/π) [ J∞ ln|ξ| − (J∞ − J0) e^{−b} Ei(b) ],   b = ξ / (V τ_r),

which is J0's elastic kernel −(2/π) J0 ln|ξ| near the load and J∞'s far from it (Ei: the
exponential integral; the derivation: ∫_0^∞ J'(t) ln|ξ − V t| dt = (J∞ − J0)[ln|ξ| − e^{−b} Ei(b)]).
In the contact u(x) = δ − x²/(2 R*), outside u(x) ≥ δ − x²/(2 R*), p ≥ 0, ∫ p = P. The pressure is
piecewise constant on a uniform grid, collocated at the cell centres; an active-set iteration finds
the contact. Outputs:

* the rolling-resistance force F = −∫ p(x) x dx / R* (N/m, > 0 against the rolling): the horizontal
  force on the cylinder of the equivalent flat problem, the drive torque over the radius of a
  roll whose surface moves at V, and the dissipated power over V;
* the contact half-width from the pressure's spread, a_σ = 2 √(⟨x²⟩ − ⟨x⟩²) (exact for the
  Hertz semi-ellipse, ⟨x²⟩ = a²/4), and from the contact's ends.

Scaling: with a∞ = √(4 P R*/(π E∞*)) (Hertz under the relaxed modulus), F R*/(P a∞) is a function of
ζ = V τ / a∞ and g alone (:func:`resistance_curve`). Its limits, which the tests use: Hertz with
E0 as ζ → ∞ and with E∞ as ζ → 0, where to first order the pressure is the relaxed Hertz one shifted
upstream by V τ_r (1 − J0/J∞), so that F R*/(P a∞) → g ζ/(1 − g) (:func:`slow_rolling_slope`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg, special

EULER_GAMMA = 0.5772156649015329


def hertz_half_width(load: float, radius: float, modulus: float) -> float:
    """Plane-strain Hertz half-width a = √(4 P R / (π E*)) (m) for the line load P (N/m), the effective
    radius R (m) and the plane-strain modulus E* = E/(1 − ν²) (Pa)."""
    return math.sqrt(4.0 * load * radius / (math.pi * modulus))


def effective_radius(r1: float, r2: float) -> float:
    """R* = R1 R2 / (R1 + R2) (m) of two convex cylinders in contact."""
    return r1 * r2 / (r1 + r2)


def slow_rolling_slope(g: float) -> float:
    """d(F R*/(P a∞))/dζ at ζ = V τ/a∞ → 0: g/(1 − g) (the relaxed Hertz pressure moved upstream by
    V τ_r (1 − J0/J∞) = V τ g/(1 − g))."""
    return g / (1.0 - g)


def _scaled_ei(b: np.ndarray) -> np.ndarray:
    """e^{−b} Ei(b), with its asymptotic series Σ k!/b^{k+1} for |b| > 40 (no overflow)."""
    b = np.asarray(b, dtype=float)
    out = np.empty_like(b)
    big = np.abs(b) > 40.0
    small = ~big
    with np.errstate(divide="ignore"):
        out[small] = np.exp(-b[small]) * special.expi(b[small])
    bb = b[big]
    term = 1.0 / bb
    acc = term.copy()
    for k in range(1, 14):
        term = term * k / bb
        acc += term
    out[big] = acc
    return out


def _psi(b: np.ndarray) -> np.ndarray:
    """ψ(b) = ln|b| − e^{−b} Ei(b): continuous, ψ(0) = −γ (Euler's constant)."""
    b = np.asarray(b, dtype=float)
    out = np.full_like(b, -EULER_GAMMA)
    nz = b != 0.0
    out[nz] = np.log(np.abs(b[nz])) - _scaled_ei(b[nz])
    return out


def _log_cell(xi: np.ndarray, h: float) -> np.ndarray:
    """∫_{−h/2}^{h/2} ln|ξ − σ| dσ, exactly."""
    def F(z):
        az = np.abs(z)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(az > 0, z * np.log(np.where(az > 0, az, 1.0)) - z, 0.0)
    return F(xi + 0.5 * h) - F(xi - 0.5 * h)


def influence(n: int, h: float, j0: float, j_inf: float, ell: float, order: int = 8) -> np.ndarray:
    """(n, n) matrix A: the displacement into the body at cell centre i (m) of a unit pressure on cell j
    of width h (m), A_ij = ∫_cell j k_v(x_i − s) ds; ``ell`` = V τ_r (m; ``inf``: the instantaneous
    compliance j0 throughout, 0: the relaxed j_inf). Toeplitz: built from its 2n − 1 values."""
    m = np.arange(-(n - 1), n) * h
    if ell == 0.0 or math.isinf(ell):
        a = -(2.0 / math.pi) * (j_inf if ell == 0.0 else j0) * _log_cell(m, h)
    else:
        t, w = np.polynomial.legendre.leggauss(order)
        b = (m[:, None] - 0.5 * h * t[None, :]) / ell
        visco = h * math.log(ell) + 0.5 * h * (_psi(b) @ w)
        a = -(2.0 / math.pi) * (j0 * _log_cell(m, h) + (j_inf - j0) * visco)
    col = a[n - 1:]        # A_i0 = a(i h)
    row = a[n - 1::-1]     # A_0j = a(−j h)
    return linalg.toeplitz(col, row)


@dataclass(frozen=True)
class SteadyContact:
    """A solved steady contact; lengths m, pressure Pa, force N/m (all per unit width)."""

    x: np.ndarray          # cell centres
    pressure: np.ndarray   # p at the cell centres
    approach: float        # δ, the cylinder's indentation
    load: float
    radius: float

    @property
    def centroid(self) -> float:
        """⟨x⟩ = ∫ p x / P (m); < 0: upstream."""
        return float(np.sum(self.pressure * self.x) / np.sum(self.pressure))

    @property
    def resistance(self) -> float:
        """F = −∫ p x dx / R* (N/m), > 0 against the rolling."""
        return -self.load * self.centroid / self.radius

    @property
    def spread_half_width(self) -> float:
        """a_σ = 2 √(⟨x²⟩ − ⟨x⟩²) (m): the Hertz half-width for a semi-elliptic pressure."""
        p = self.pressure
        m2 = float(np.sum(p * self.x**2) / np.sum(p))
        return 2.0 * math.sqrt(max(m2 - self.centroid**2, 0.0))

    @property
    def ends(self) -> tuple[float, float]:
        """The contact's upstream and downstream ends (m): the outermost loaded cells' outer faces."""
        on = np.flatnonzero(self.pressure > 0)
        h = self.x[1] - self.x[0]
        return float(self.x[on[0]] - 0.5 * h), float(self.x[on[-1]] + 0.5 * h)


def solve_contact(load: float, radius: float, j0: float, j_inf: float, ell: float,
                  half_span: float, cells: int = 400, max_iter: int = 200) -> SteadyContact:
    """The steady contact of :mod:`this module <fenics_barring.validation.rolling_resistance>` on
    ``cells`` cells over [−half_span, half_span] (m; it must hold the contact) by active sets."""
    h = 2.0 * half_span / cells
    x = -half_span + (np.arange(cells) + 0.5) * h
    A = influence(cells, h, j0, j_inf, ell)
    target = -x**2 / (2.0 * radius)
    a_guess = hertz_half_width(load, radius, 1.0 / j_inf)
    active = np.abs(x) < a_guess
    for _ in range(max_iter):
        idx = np.flatnonzero(active)
        k = idx.size
        M = np.zeros((k + 1, k + 1))
        M[:k, :k] = A[np.ix_(idx, idx)]
        M[:k, k] = -1.0
        M[k, :k] = h
        sol = np.linalg.solve(M, np.concatenate([target[idx], [load]]))
        p = np.zeros(cells)
        p[idx] = sol[:k]
        delta = sol[k]
        gap = A @ p - delta - target
        drop = active & (p < 0)
        add = ~active & (gap < -1e-12 * abs(delta))
        if not drop.any() and not add.any():
            if active[0] or active[-1]:
                raise ValueError(f"half_span = {half_span!r} m is too small: the contact reaches its end")
            return SteadyContact(x, p, float(delta), load, radius)
        active = (active & ~drop) | add
    raise RuntimeError(f"active-set iteration did not settle in {max_iter} steps")


def sls_compliances(E0: float, nu: float, g: float) -> tuple[float, float]:
    """(J0, J∞) (1/Pa): the plane-strain compliances 1/E0* and 1/E∞* of the standard linear solid."""
    return (1.0 - nu**2) / E0, (1.0 - nu**2) / (E0 * (1.0 - g))


def rolling(load: float, radius: float, E0: float, nu: float, g: float, tau: float, speed: float,
            cells: int = 400) -> SteadyContact:
    """The steady contact for a cover of the model's kind: ``E0`` (Pa), ``nu``, one Prony term of weight
    ``g`` (shear and bulk) and relaxation time ``tau`` (s), rolling at ``speed`` (m/s; inf: the
    instantaneous limit, 0: the relaxed one) under ``load`` (N/m) against the effective radius (m)."""
    j0, j_inf = sls_compliances(E0, nu, g)
    ell = speed * tau / (1.0 - g)
    a_inf = hertz_half_width(load, radius, 1.0 / j_inf)
    return solve_contact(load, radius, j0, j_inf, ell, 1.3 * a_inf, cells)


def resistance_curve(zeta: np.ndarray, g: float, cells: int = 400) -> dict[str, np.ndarray]:
    """Dimensionless steady rolling over ζ = V τ/a∞: F R*/(P a∞), a_σ/a∞, ⟨x⟩/a∞ (R* = a∞ = E∞* = 1)."""
    out = {"zeta": np.asarray(zeta, float), "resistance": [], "spread_half_width": [], "centroid": []}
    load = math.pi / 4.0  # a∞ = 1
    for z in out["zeta"]:
        s = solve_contact(load, 1.0, 1.0 - g, 1.0, z / (1.0 - g), 1.3, cells)
        out["resistance"].append(s.resistance / load)
        out["spread_half_width"].append(s.spread_half_width)
        out["centroid"].append(s.centroid)
    return {k: np.asarray(v, float) for k, v in out.items()}


def curve_peak(g: float, cells: int = 400, lo: float = 0.1, hi: float = 10.0) -> tuple[float, float]:
    """(ζ_peak, F R*/(P a∞) at it): the maximum of :func:`resistance_curve` over [lo, hi], golden-section
    search in log ζ."""
    f = lambda lz: -resistance_curve(np.array([math.exp(lz)]), g, cells)["resistance"][0]  # noqa: E731
    from scipy.optimize import minimize_scalar
    res = minimize_scalar(f, bounds=(math.log(lo), math.log(hi)), method="bounded", options={"xatol": 1e-3})
    return math.exp(res.x), -res.fun
