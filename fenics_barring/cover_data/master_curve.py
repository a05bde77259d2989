"""Master curves of raw sets by time–temperature superposition, and the shift laws fitted to their shifts.

Conventions: τ_i(T) = a_T τ_i(T_ref); a test at temperature T and frequency f sees the reference
cover at the reduced frequency f a_T (reduced time t / a_T); log₁₀ a_T falls as T rises.

**Shifts** (:func:`master_curve`): all sets are shifted at once onto one smooth master curve, a
Prony series with free non-negative weights on a dense grid of relaxation times (the smoother,
:data:`SMOOTHER_PER_DECADE` per decade over the reduced range and :data:`SMOOTHER_MARGIN` decades
beyond). The shifts and the smoother's weights minimise together, in least squares, the relative
residuals of E′ and E″ (or of E(t)) of every point: both moduli decide the shift, and the
smoother, whose E′ and E″ are one spectrum's, carries the curve across a gap between sets. The
shifts are monotone by construction: the unknowns are the steps d_k = log a_T(T_k) − log a_T(T_k+1)
>= 0 between neighbouring temperatures. The start is found set by set outwards from the reference,
each step scanned over 0 … :data:`SCAN_WIDEST` decades against its neighbours' smoother, so that
no overlap is needed.

**Shift laws** (:func:`fit_shift_law`), both in the WLF form the case file holds:

* WLF: log₁₀ a_T = −C1 (T − T_ref)/(C2 + T − T_ref), valid for T − T_ref > −C2;
* Arrhenius: log₁₀ a_T = E_a/(R ln 10) (1/T − 1/T_ref), T in K, which is the WLF form with
  C2 = T_ref + 273.15 K and C1 = E_a/(R ln 10 (T_ref + 273.15 K)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from fenics_barring.cover_data.files import ModulusData, ShiftFactors
from fenics_barring.cover_data.prony import _design, _design_dlogtau
from fenics_barring.errors import InputError
from fenics_barring.material import wlf_log_shift

#: largest distance (K) between a requested reference temperature and the set taken as the reference
REF_SET_WITHIN = 0.5
#: relaxation times per decade of the smoother (the master curve the sets are shifted onto)
SMOOTHER_PER_DECADE = 2
#: decades of relaxation times of the smoother beyond the reduced range of the data
SMOOTHER_MARGIN = 2.0
#: step (decades) of the scan that starts each set's shift, and the widest step it tries
SCAN_STEP, SCAN_WIDEST = 0.05, 10.0
#: widest step (decades) the wrong way scanned, against a monotone shift
SCAN_REVERSE = 3.0
#: neighbours (already shifted) whose smoother a new set is scanned against
SCAN_NEIGHBOURS = 2
#: residual evaluations of the least squares of all shifts and the smoother together
REFINE_EVALUATIONS = 100
#: standard error (decades) of a shift above which the data do not determine it
UNDETERMINED_SE = 0.05
#: a step d_k below this (decades) while the data pull it below zero: the sets contradict a monotone shift;
#: its square per point: the least misfit gain of a step the wrong way that counts
MONOTONE_TOL = 1e-3
#: largest RMS (decades) of a shift law over the determined shifts for the law to be accepted
SHIFT_RMS_MAX = 0.1
#: shift laws
SHIFT_LAWS = ("wlf", "arrhenius")
#: 0 °C in K, the gas constant (J/(mol K))
ZERO_CELSIUS, GAS_CONSTANT = 273.15, 8.314462618


@dataclass(frozen=True)
class ShiftLaw:
    """A shift law in the WLF form, log₁₀ a_T = −C1 (T − T_ref)/(C2 + T − T_ref), and how well it fits.

    Attributes:
        law: ``"wlf"`` or ``"arrhenius"`` (then C2 = T_ref + 273.15 K).
        C1 (-), C2 (K), T_ref (°C): the constants; stated ones have no fit figures.
        rms, max_residual (decades): RMS and largest |law − shift| over the shifts fitted.
        T_worst (°C): where the largest residual is.
        n_fitted: shifts the law was fitted to (the reference's and the determined ones).
        rms_limit (decades): the law is accepted when ``rms <= rms_limit``.
        stated: the constants were given, not fitted.
    """

    law: str
    C1: float
    C2: float
    T_ref: float
    rms: float = 0.0
    max_residual: float = 0.0
    T_worst: float | None = None
    n_fitted: int = 0
    rms_limit: float = SHIFT_RMS_MAX
    stated: bool = False

    def log_shift(self, T):
        """log₁₀ a_T (-) at T (°C)."""
        return wlf_log_shift(T, self.T_ref, self.C1, self.C2)

    @property
    def accepted(self) -> bool:
        return self.stated or self.rms <= self.rms_limit

    @property
    def activation_energy(self) -> float:
        """E_a (J/mol) of an Arrhenius law."""
        return self.C1 * GAS_CONSTANT * math.log(10.0) * (self.T_ref + ZERO_CELSIUS)

    def summary(self) -> str:
        """One line: the constants and, for a fitted law, its errors in decades."""
        what = f"WLF C1 = {self.C1:.5g}, C2 = {self.C2:.5g} K at {self.T_ref:g} C"
        if self.law == "arrhenius":
            what = f"Arrhenius E_a = {self.activation_energy / 1e3:.4g} kJ/mol at {self.T_ref:g} C ({what})"
        if self.stated:
            return what + " (stated)"
        return (f"{what}, fitted to {self.n_fitted} shifts: RMS {self.rms:.3g} decade, largest residual "
                f"{self.max_residual:.3g} decade at {self.T_worst:.4g} C "
                f"({'accepted' if self.accepted else 'rejected'}: RMS limit {self.rms_limit:g} decade)")


# -------------------------------------------------------------------------------- master curves
def reduced(data: ModulusData, shifts: ShiftFactors | None) -> ModulusData:
    """The data at the reduced frequency f a_T (reduced time t / a_T), sorted; a master curve as it is."""
    if data.T is None:
        return data
    if shifts is None:
        raise InputError(f"{data.source}: raw sets at several temperatures need shift factors")
    log_aT = np.interp(data.T, shifts.T, shifts.log_aT)
    x = data.x * 10.0 ** (log_aT if data.domain == "freq" else -log_aT)
    out = replace(data, x=x, T=None)
    return out.take(np.argsort(x, kind="stable"))


class _Sets:
    """Raw sets in the form of the shift: per set the points' f (t) and their moduli, ascending temperature."""

    def __init__(self, data: ModulusData):
        self.domain, self.temps = data.domain, np.unique(data.T)
        self.parts = [data.take(data.T == T) for T in self.temps]
        self.scale = float(np.max(data.values))
        self.sign = 1.0 if data.domain == "freq" else -1.0   # reduced log x = log x + sign log a_T

    def rows(self, members, log_aT, tau, derivative=True):
        """Relative residual rows of the sets ``members`` at shifts ``log_aT``: (A, ∂A/∂log a_T or None, the set
        of each row)."""
        A, D, which = [], [], []
        for k, i in enumerate(members):
            part = self.parts[i]
            x = part.x * 10.0 ** (self.sign * log_aT[k])
            w_loss = part.loss if self.domain == "freq" else part.relax
            A.append(_design(self.domain, x, part.values, w_loss, tau))
            if derivative:  # u = ωτ (freq) or t/τ (time): ∂/∂log a_T = ∂/∂log₁₀ τ in both
                D.append(_design_dlogtau(self.domain, x, part.values, w_loss, tau))
            which.append(np.full(A[-1].shape[0], k))
        return np.vstack(A), (np.vstack(D) if derivative else None), np.concatenate(which)

    def smoother_times(self, members, log_aT, margin=SMOOTHER_MARGIN):
        """Relaxation times (s) of the smoother over the reduced range of ``members`` and ``margin`` beyond."""
        x = np.concatenate([np.log10(self.parts[i].x) + self.sign * s for i, s in zip(members, log_aT)])
        lo, hi = (-x.max() - math.log10(2 * math.pi), -x.min() - math.log10(2 * math.pi)) \
            if self.domain == "freq" else (x.min(), x.max())
        a, b = math.floor(lo - margin), math.ceil(hi + margin)
        return 10.0 ** np.arange(a, b + 1e-9, 1.0 / SMOOTHER_PER_DECADE)

    def misfit(self, members, log_aT):
        """Residual norm² of the best smoother (NNLS) through the sets ``members`` at shifts ``log_aT``."""
        from scipy.optimize import nnls
        A, _, _ = self.rows(members, log_aT, self.smoother_times(members, log_aT, 1.0), derivative=False)
        return nnls(A, np.ones(A.shape[0]), maxiter=50 * A.shape[1])[1] ** 2


def _start(sets: _Sets, i0: int) -> np.ndarray:
    """log₁₀ a_T per set, set by set outwards from the reference ``i0``: each step d >= 0 from the neighbour
    already shifted scanned at :data:`SCAN_STEP` over 0 … :data:`SCAN_WIDEST` decades against the smoother
    through the new set and its :data:`SCAN_NEIGHBOURS` shifted neighbours, then refined. Steps the wrong
    way (d < 0, down to −:data:`SCAN_REVERSE`) are scanned too, to find sets that contradict a monotone shift.

    Returns (log₁₀ a_T, spread, contradicted): ``spread`` (decades) per set, the width of the steps whose
    misfit is within Δχ² = 4 of the best one's (misfit × (1 + 4/dof), dof the points less the parameters,
    roughly); ``contradicted``, pairs (colder, warmer) of neighbours whose best step the wrong way beats every
    step d >= 0 by more than that.
    """
    from scipy.optimize import minimize_scalar

    n = sets.temps.size
    log_aT, spread = np.zeros(n), np.zeros(n)
    steps = np.arange(0.0, SCAN_WIDEST + 1e-9, SCAN_STEP)
    reverse = -np.arange(SCAN_STEP, SCAN_REVERSE + 1e-9, SCAN_STEP)
    done, contradicted = {i0}, []
    for i, j, away in [(i, i + 1, 1.0) for i in range(i0 - 1, -1, -1)] + [(i, i - 1, -1.0) for i in range(i0 + 1, n)]:
        near = [j + k * (j - i) for k in range(SCAN_NEIGHBOURS) if j + k * (j - i) in done]
        members = near + [i]

        def misfit(d):
            return sets.misfit(members, np.append(log_aT[near], log_aT[j] + away * d))

        costs = np.array([misfit(d) for d in steps])
        k = int(np.argmin(costs))
        dof = max(sum(2 * sets.parts[m].x.size for m in members) - 2 * len(members) - 1, 1)
        near_best = steps[costs <= costs[k] * (1.0 + 4.0 / dof)]
        spread[i] = near_best.max() - near_best.min()
        wrong_way = min(misfit(d) for d in reverse)
        if costs[k] > wrong_way * (1.0 + 4.0 / dof) + MONOTONE_TOL**2 * 2 * sets.parts[i].x.size:
            contradicted.append((min(i, j), max(i, j)))
        lo, hi = steps[max(k - 1, 0)], steps[min(k + 1, steps.size - 1)]
        best = minimize_scalar(misfit, bounds=(lo, hi), method="bounded", options={"xatol": 1e-4}) \
            if hi > lo else None
        d = best.x if best is not None and best.fun < costs[k] else steps[k]
        log_aT[i] = log_aT[j] + away * d
        done.add(i)
    return log_aT, spread, contradicted


def _refine(sets: _Sets, log_aT: np.ndarray, i0: int):
    """All shifts and the smoother together (scipy ``least_squares``, steps d_k >= 0, weights >= 0).

    Returns (log₁₀ a_T, standard error of each (decades), RMS relative residual, the steps d_k, the steps
    the data alone would give (one Gauss–Newton step from the optimum, each step without its bound), their
    standard errors).
    """
    from scipy.optimize import least_squares, nnls

    n, members = sets.temps.size, list(range(sets.temps.size))
    tau = sets.smoother_times(members, log_aT)
    m = tau.size
    # log a_T = S d: log a_T(T_i) = Σ_{k >= i} d_k − Σ_{k >= i0} d_k (zero at the reference)
    S = np.array([[(1.0 if k >= i else 0.0) - (1.0 if k >= i0 else 0.0) for k in range(n - 1)] for i in range(n)])

    def split(q):
        return S @ q[:n - 1], q[n - 1:]

    def residual(q):
        shifts, p = split(q)
        return sets.rows(members, shifts, tau, derivative=False)[0] @ p - 1.0

    def jacobian(q):
        shifts, p = split(q)
        A, D, which = sets.rows(members, shifts, tau)
        J_shift = np.zeros((A.shape[0], n))
        J_shift[np.arange(A.shape[0]), which] = D @ p[1:]
        return np.hstack([J_shift @ S, A])

    A, _, _ = sets.rows(members, log_aT, tau, derivative=False)
    p0, _ = nnls(A, np.ones(A.shape[0]), maxiter=50 * A.shape[1])
    q0 = np.concatenate([np.maximum(-np.diff(log_aT), 0.0), p0])
    res = least_squares(residual, q0, jac=jacobian, bounds=(np.zeros(q0.size), np.full(q0.size, np.inf)),
                        x_scale="jac", max_nfev=REFINE_EVALUATIONS)
    q = res.x
    shifts, p = split(q)
    J, r = jacobian(q), residual(q)
    free = np.concatenate([np.ones(n - 1, bool), p > 0])
    dof = max(r.size - int(free.sum()), 1)
    cov = np.linalg.pinv(J[:, free].T @ J[:, free]) * float(r @ r) / dof
    cov_d = cov[:n - 1, :n - 1]
    se = np.sqrt(np.maximum(np.einsum("ik,kl,il->i", S, cov_d, S), 0.0))
    H = np.einsum("ij,ij->j", J[:, :n - 1], J[:, :n - 1])
    unbounded = q[:n - 1] - (J[:, :n - 1].T @ r) / np.maximum(H, 1e-300)
    return shifts, se, float(np.sqrt(np.mean(r**2))), q[:n - 1], unbounded, np.sqrt(np.diag(cov_d))


def master_curve(data: ModulusData, T_ref: float | None = None) -> tuple[ModulusData, ShiftFactors]:
    """Raw sets → master curve at ``T_ref`` (°C) and the shift factors, by time–temperature superposition.

    ``T_ref`` must be one of the test temperatures, within :data:`REF_SET_WITHIN` (default: the middle
    one, to 0.1 °C); that set has a_T = 1. The shifts: module docstring. Each shift's uncertainty
    (``std_error``, decades) is the larger of its standard error (from the least squares' Jacobian and
    residual) and half the root sum of squares of the spreads of the steps between it and the reference
    (:func:`_start`: a gap between sets, or curves too flat to match, leave several steps alike); a shift
    whose uncertainty exceeds :data:`UNDETERMINED_SE` decade is marked ``undetermined``.

    Raises:
        InputError: the data contradict a shift monotone in temperature: a step the wrong way fits a set on
            its neighbours clearly better than any monotone one (:func:`_start`), or the best monotone shifts
            put two neighbours at the same a_T while their data pull the colder one to a smaller a_T by more
            than twice the step's standard error.
    """
    sets = _Sets(data)
    temps = sets.temps
    if T_ref is None:
        T_ref = round(float(temps[(temps.size - 1) // 2]), 1)
    i0 = int(np.argmin(np.abs(temps - T_ref)))
    if abs(temps[i0] - T_ref) > REF_SET_WITHIN:
        raise InputError(f"{data.source}: reference temperature {T_ref:g} C is none of the test temperatures "
                         f"({', '.join(f'{t:.4g}' for t in temps)}, within {REF_SET_WITHIN:g} K)")
    start, spread, contradicted = _start(sets, i0)
    if contradicted:
        pairs = ", ".join(f"{temps[a]:.4g} and {temps[b]:.4g} C" for a, b in contradicted)
        raise InputError(f"{data.source}: the sets at {pairs} contradict a shift monotone in temperature (the "
                         "colder set's data fit best at the smaller a_T); they do not follow one master curve")
    log_aT, se, rms, steps, unbounded, se_steps = _refine(sets, start, i0)
    # a shift inherits the scan spread of every step between it and the reference
    chain = np.array([np.sqrt(np.sum(spread[min(i, i0):max(i, i0) + 1] ** 2)) for i in range(temps.size)])
    uncertainty = np.maximum(se, 0.5 * chain)
    against = np.flatnonzero((steps < MONOTONE_TOL) & (unbounded < -np.maximum(2.0 * se_steps, MONOTONE_TOL)))
    if against.size:
        pairs = ", ".join(f"{temps[k]:.4g} and {temps[k + 1]:.4g} C" for k in against)
        raise InputError(f"{data.source}: the sets at {pairs} contradict a shift monotone in temperature (the "
                         "colder set's data fit best at the smaller a_T); they do not follow one master curve")
    shifts = ShiftFactors(temps, log_aT, float(T_ref), uncertainty > UNDETERMINED_SE, uncertainty, rms)
    return reduced(data, shifts), shifts


# -------------------------------------------------------------------------------- shift laws
def fit_shift_law(shifts: ShiftFactors, law: str = "wlf", rms_limit: float = SHIFT_RMS_MAX) -> ShiftLaw:
    """A shift law at ``shifts.T_ref`` by least squares on log₁₀ a_T over the determined shifts.

    WLF: linear start log a_T (C2 + ΔT) = −C1 ΔT, then the nonlinear residual with C1, C2 > 0 and
    C2 > −min ΔT (every shift where WLF is defined). Arrhenius: C2 = T_ref + 273.15 K, C1 linear.

    Args:
        law: one of :data:`SHIFT_LAWS`.
        rms_limit: the RMS (decades) up to which the law is accepted.
    """
    from scipy.optimize import least_squares

    if law not in SHIFT_LAWS:
        raise InputError(f"--shift-law {law!r}; allowed: {', '.join(SHIFT_LAWS)}")
    use = np.ones(shifts.T.size, bool) if shifts.undetermined is None else ~shifts.undetermined
    T, y = shifts.T[use], shifts.log_aT[use]
    dT = T - shifts.T_ref
    if np.count_nonzero(dT != 0) < 2:
        raise InputError(f"a {law} fit needs determined shift factors at two or more temperatures besides the "
                         f"reference; there are {np.count_nonzero(dT != 0)}")
    if law == "arrhenius":
        c2 = shifts.T_ref + ZERO_CELSIUS
        basis = -dT / (c2 + dT)
        c1 = float(basis @ y / (basis @ basis))
    else:
        nz = dT != 0
        (c1, c2), *_ = np.linalg.lstsq(np.column_stack([dT[nz], y[nz]]), -y[nz] * dT[nz], rcond=None)
        c2_min = max(1e-6, -dT.min() * (1.0 + 1e-6))
        x0 = np.array([max(c1, 1e-3), max(c2, 1.5 * c2_min, 1.0)])
        c1, c2 = least_squares(lambda q: wlf_log_shift(T, shifts.T_ref, *q) - y, x0,
                               bounds=([1e-6, c2_min], [np.inf, np.inf])).x
    resid = wlf_log_shift(T, shifts.T_ref, c1, c2) - y
    k = int(np.argmax(np.abs(resid)))
    return ShiftLaw(law, float(c1), float(c2), shifts.T_ref, float(np.sqrt(np.mean(resid**2))),
                    float(abs(resid[k])), float(T[k]), int(T.size), float(rms_limit))


def check_temperature(T: float, law: ShiftLaw):
    """``T`` (°C) must lie where the shift law is defined, T > T_ref − C2."""
    if T <= law.T_ref - law.C2:
        raise InputError(f"temperature {T:g} C must be > T_ref - C2 = {law.T_ref - law.C2:g} C "
                         "(where the WLF shift is defined)")
