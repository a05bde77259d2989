"""Prony series fitted to a master curve: storage and loss modulus, or a relaxation modulus.

Model (docs/model.md, "Material"), M the measured modulus (E or G), M_i = g_i M0, M∞ = M0 (1 − Σ g_i):

    M′(ω) = M∞ + Σ M_i ω²τ_i²/(1 + ω²τ_i²),   M″(ω) = Σ M_i ωτ_i/(1 + ω²τ_i²),
    M(t) = M∞ + Σ M_i e^{−t/τ_i}.

The fit (:func:`fit_prony`) minimises the relative residuals (M′_fit − M′)/M′ and
(M″_fit − M″)/M″ (or (M_fit − M)/M) in least squares (or, ``weighting="modulus"``, the
residuals in units of the largest modulus), in three steps:

1. non-negative least squares for M∞, M_i on fixed relaxation times spread log-evenly over the
   data's range (``per_decade`` per decade, from 1/ω_max to 1/ω_min, or t_min to t_max:
   :func:`tau_grid`), which keeps every weight >= 0 and drops the terms the data do not need;
2. term reduction: of the :data:`CANDIDATES` terms contributing least to the curves, the one
   whose removal raises the error least is removed and the rest refitted (NNLS; refined as in 3
   when NNLS alone exceeds the limit), as long as the largest and the RMS error each stay within
   ``max(tolerance, 1.1 × the full fit's)``;
3. a refinement of the series: weights (>= 0) and log τ_i together (scipy ``least_squares`` on
   the same residuals), so the fewer terms move to where they fit best.

Data without a rubbery plateau at the slow end can fit best with M∞ = 0; M∞ is then raised to
:data:`MIN_PLATEAU_FRACTION` of the slow end's modulus (a solid cover needs Σ g_i < 1) and
:attr:`PronyFit.plateau` says that the data do not fix it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np



def storage_loss(M0: float, g, tau, omega):
    """M′(ω), M″(ω) (Pa) of the series (M0 in Pa, weights g, times τ in s) at the angular frequencies
    ω (rad/s)."""
    g, tau = np.asarray(g, float), np.asarray(tau, float)
    wt = np.asarray(omega, float)[..., None] * tau
    stor = M0 * (1.0 - np.sum(g, axis=-1)) + M0 * np.sum(g * wt**2 / (1.0 + wt**2), axis=-1)
    loss = M0 * np.sum(g * wt / (1.0 + wt**2), axis=-1)
    return stor, loss


def relaxation_modulus(M0: float, g, tau, t):
    """M(t) (Pa) of the series at the times t (s)."""
    g, tau = np.asarray(g, float), np.asarray(tau, float)
    return M0 * (1.0 - np.sum(g * (1.0 - np.exp(-np.asarray(t, float)[..., None] / tau)), axis=-1))


@dataclass(frozen=True)
class PronyFit:
    """A fitted Prony series and how well it fits.

    Attributes:
        M0: instantaneous modulus of the measured kind (E or G), Pa.
        g: weights (-), tau: relaxation times (s) at the data's reference temperature, ascending τ.
        rms, max_error: RMS and largest relative residual over the data (M′ and M″, or M(t)), whatever
            the weighting of the fit.
        n_start: terms of the non-negative least-squares fit before the reduction.
        plateau: M∞ is at least :data:`PLATEAU_FRACTION` of the modulus at the data's slow end; else the
            data do not reach a plateau and M∞ (the cover's long-time stiffness) is not fixed by them.
    """

    M0: float
    g: np.ndarray
    tau: np.ndarray
    rms: float
    max_error: float
    n_start: int
    plateau: bool = True

    @property
    def n_terms(self) -> int:
        return int(self.g.size)


#: residual evaluations of a refinement in the reduction (each costs an SVD of the Jacobian: a cap keeps the
#: fit in seconds); the final refinement has 10 times as many
REFINE_EVALUATIONS = 40
#: M∞ below this fraction of the slow end's modulus: the data do not fix the equilibrium modulus
PLATEAU_FRACTION = 0.5
#: the least M∞ of a fit, as a fraction of the slow end's modulus (a fit at M∞ = 0 is raised to it)
MIN_PLATEAU_FRACTION = 1e-3
#: terms tried for removal at each reduction step: those contributing least to the curves
CANDIDATES = 4
#: residual weightings: each point relative to its own value, or all in units of the largest modulus
WEIGHTINGS = ("relative", "modulus")


def _design(domain, x, w_stor, w_loss, tau):
    """Rows of the weighted residuals, linear in (M∞, M_1 … M_n): A p − b (each row divided by its weight)."""
    if domain == "freq":
        wt = 2.0 * math.pi * x[:, None] * tau[None, :]
        stor = np.hstack([np.ones((x.size, 1)), wt**2 / (1.0 + wt**2)]) / w_stor[:, None]
        loss = np.hstack([np.zeros((x.size, 1)), wt / (1.0 + wt**2)]) / w_loss[:, None]
        return np.vstack([stor, loss])
    return np.hstack([np.ones((x.size, 1)), np.exp(-x[:, None] / tau[None, :])]) / w_stor[:, None]


def _design_dlogtau(domain, x, w_stor, w_loss, tau):
    """∂(row of :func:`_design`)/∂ log₁₀ τ_k per term column k (the M∞ column does not depend on τ)."""
    ln10 = math.log(10.0)
    if domain == "freq":
        u = 2.0 * math.pi * x[:, None] * tau[None, :]
        q = (1.0 + u**2) ** 2
        return ln10 * np.vstack([2 * u**2 / q / w_stor[:, None], u * (1 - u**2) / q / w_loss[:, None]])
    z = x[:, None] / tau[None, :]
    return ln10 * z * np.exp(-z) / w_stor[:, None]


class _Problem:
    """The data of one fit in the scaled form the three steps share (moduli in units of the largest)."""

    def __init__(self, data, weighting="relative"):
        if weighting not in WEIGHTINGS:
            raise ValueError(f"weighting = {weighting!r} must be one of {WEIGHTINGS}")
        self.domain = data.domain
        self.x = np.asarray(data.x, float)
        slowest = 1.0 / (2.0 * math.pi * self.x.min()) if data.domain == "freq" else self.x.max()
        self.log_tau_max = math.log10(slowest) + 1.0
        self.scale = float(np.max(data.values))
        y = [np.asarray(data.values, float) / self.scale]
        if data.domain == "freq":
            y.append(np.asarray(data.loss, float) / self.scale)
        w = y if weighting == "relative" else [np.ones_like(v) for v in y]
        self.w = (w[0], w[-1])
        self.b = np.concatenate([v / wv for v, wv in zip(y, w)])

    def residual(self, p, tau):
        return _design(self.domain, self.x, *self.w, tau) @ p - self.b

    def weakest(self, p, tau, count):
        """Indices of the ``count`` terms contributing least to the fitted curves (weight × column norm)."""
        A = _design(self.domain, self.x, *self.w, tau)
        return np.argsort(p[1:] * np.linalg.norm(A[:, 1:], axis=0))[:count]

    def nnls(self, tau):
        from scipy.optimize import nnls
        A = _design(self.domain, self.x, *self.w, tau)
        p, _ = nnls(A, self.b, maxiter=50 * A.shape[1])
        return p

    def refine(self, p, tau, evaluations=REFINE_EVALUATIONS):
        """Weights >= 0 and log₁₀ τ together (each τ within a decade of its start, none more than a decade
        slower than the data's slow end), from (p, τ); returns the better of start and result."""
        from scipy.optimize import least_squares
        n = tau.size
        lo = np.concatenate([np.zeros(n + 1), np.log10(tau) - 1.0])
        hi = np.concatenate([np.full(n + 1, np.inf), np.minimum(np.log10(tau) + 1.0, self.log_tau_max)])
        lo[n + 1:] = np.minimum(lo[n + 1:], hi[n + 1:] - 1e-9)
        q0 = np.concatenate([p, np.log10(tau)])
        def jac(q):
            t = 10.0 ** q[n + 1:]
            return np.hstack([_design(self.domain, self.x, *self.w, t),
                              _design_dlogtau(self.domain, self.x, *self.w, t) * q[1:n + 1][None, :]])

        res = least_squares(lambda q: self.residual(q[:n + 1], 10.0 ** q[n + 1:]), np.clip(q0, lo, hi), jac=jac,
                            bounds=(lo, hi), x_scale="jac", max_nfev=evaluations)
        q = res.x
        if worst(self.residual(q[:n + 1], 10.0 ** q[n + 1:])) > worst(self.residual(p, tau)):
            return p, tau
        return q[:n + 1], 10.0 ** q[n + 1:]


def rms(r) -> float:
    return float(np.sqrt(np.mean(np.square(r))))


def worst(r) -> float:
    return float(np.max(np.abs(r)))


def tau_grid(data, per_decade: int = 2) -> np.ndarray:
    """Relaxation times (s), ``per_decade`` per decade, from the whole decade below 1/ω_max (t_min) up to 1/ω_min
    (t_max), not beyond: a slower term would stand in for the equilibrium modulus, which the data then no
    longer fix."""
    if data.domain == "freq":
        lo, hi = 1.0 / (2.0 * math.pi * data.x.max()), 1.0 / (2.0 * math.pi * data.x.min())
    else:
        lo, hi = data.x.min(), data.x.max()
    a, b = math.floor(math.log10(lo)), math.floor(math.log10(hi))
    return 10.0 ** np.linspace(a, b, per_decade * (b - a) + 1)


def fit_prony(data, tolerance: float = 0.005, per_decade: int = 2, reduce: bool = True,
              weighting: str = "relative", refine: bool = True) -> PronyFit:
    """Fit a Prony series to the master curve ``data`` (:class:`fenics_barring.cover_data.files.ModulusData`).

    Args:
        tolerance: largest and RMS error (in the fit's weighting) the term reduction may reach, or
            1.1 × those of the full fit if larger (noisy data).
        per_decade: relaxation times per decade of the starting grid.
        reduce: run the term reduction (else the refined NNLS series).
        weighting: ``"relative"``: each residual relative to its data point (M′, M″ and M(t) alike,
            the measure of the fit's error); ``"modulus"``: residuals in units of the largest
            modulus (≈ M0), as pyvisco and ANSYS normalise, which lets the small loss moduli of
            the slow end go.
        refine: move the relaxation times (step 3); without it, and without ``reduce``, the series
            is the NNLS one on the fixed grid, as ANSYS and pyvisco fit by default.
    """
    prob = _Problem(data, weighting)
    tau = tau_grid(data, per_decade)
    p = prob.nnls(tau)
    keep = np.concatenate([[True], p[1:] > 0])
    p, tau = p[keep], tau[keep[1:]]
    n_start = tau.size
    if refine:
        p, tau = prob.refine(p, tau)
    r = prob.residual(p, tau)
    limit = np.array([max(tolerance, 1.1 * worst(r)), max(tolerance, 1.1 * rms(r))])

    def within(p_k, t_k):
        r_k = prob.residual(p_k, t_k)
        return worst(r_k) <= limit[0] and rms(r_k) <= limit[1]

    while reduce and tau.size > 1:
        trials = []
        for k in prob.weakest(p, tau, CANDIDATES):
            t_k = np.delete(tau, k)
            p_k = prob.nnls(t_k)
            trials.append((worst(prob.residual(p_k, t_k)), p_k, t_k))
        _, p_k, t_k = min(trials, key=lambda item: item[0])
        if not within(p_k, t_k):
            if refine:
                p_k, t_k = prob.refine(p_k, t_k)
            if not within(p_k, t_k):
                break
        p, tau = p_k, t_k
    if refine:
        p, tau = prob.refine(p, tau, 10 * REFINE_EVALUATIONS)
    order = np.argsort(tau)
    M_inf, M_i = p[0] * prob.scale, p[1:][order] * prob.scale
    tau = tau[order]
    slow_end = float(data.values[np.argmin(data.x if data.domain == "freq" else -data.x)])
    # a solid needs M∞ > 0 (sum of g < 1); data without a plateau can fit best with M∞ = 0
    M_inf = max(M_inf, MIN_PLATEAU_FRACTION * slow_end)
    M0 = M_inf + M_i.sum()
    keep = M_i > 0
    r = _Problem(data).residual(np.concatenate([[M_inf], M_i[keep]]) / prob.scale, tau[keep])
    return PronyFit(M0=float(M0), g=M_i[keep] / M0, tau=tau[keep], rms=rms(r), max_error=float(np.max(np.abs(r))),
                    n_start=n_start, plateau=bool(M_inf >= PLATEAU_FRACTION * slow_end))
