"""Master curves of raw sets by time–temperature superposition, and the shift laws fitted to their shifts.

Conventions: τ_i(T) = a_T τ_i(T_ref); a test at temperature T and frequency f sees the
reference cover at the reduced frequency f a_T (reduced time t / a_T); WLF
log₁₀ a_T = −C1 (T − T_ref)/(C2 + T − T_ref), valid for T − T_ref > −C2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from fenics_barring.cover_data.files import ModulusData, ShiftFactors
from fenics_barring.errors import InputError
from fenics_barring.material import wlf_log_shift

#: largest distance (K) between a requested reference temperature and the set taken as the reference
REF_SET_WITHIN = 0.5
#: R² below which a WLF fit of the shift factors is reported as not fitting
WLF_R2_MIN = 0.99


@dataclass(frozen=True)
class WLF:
    """WLF constants C1 (-), C2 (K) at ``T_ref`` (°C), with the fit's R² on log₁₀ a_T and its RMS (decades)."""

    C1: float
    C2: float
    T_ref: float
    r2: float = 1.0
    rms: float = 0.0

    def log_shift(self, T):
        return wlf_log_shift(T, self.T_ref, self.C1, self.C2)

    @property
    def fits(self) -> bool:
        return self.r2 >= WLF_R2_MIN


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


def _pair_shift(x_ref, y_ref, x_new, y_new):
    """Horizontal shift s (decades) with y_new(x) ≈ y_ref(x + s): least squares over the overlap.

    x in decades (log₁₀ f or t, each ascending), y = log₁₀ modulus (E′ of a sweep, E(t) of a
    relaxation test). The reference set is interpolated linearly; a shift counts only if at least
    half the new set's points (and 3) fall inside the reference range, so that a few points at
    an end cannot decide it. Grid search at 0.01 decade, then a bounded refinement.

    Returns (s, at_edge), ``at_edge`` True when the best shift lies at an end of the shifts allowed
    (the least overlap): the sets do not superpose and the data do not determine s; None if no
    shift gives that overlap.
    """
    from scipy.optimize import minimize_scalar

    need = max(3, (x_new.size + 1) // 2)

    def cost(s):
        inside = (x_new + s >= x_ref[0]) & (x_new + s <= x_ref[-1])
        if inside.sum() < need:
            return math.inf
        return float(np.mean((np.interp(x_new[inside] + s, x_ref, y_ref) - y_new[inside]) ** 2))

    lo, hi = x_ref[0] - x_new[-1], x_ref[-1] - x_new[0]
    grid = np.linspace(lo, hi, int(100 * (hi - lo)) + 2)
    costs = np.array([cost(s) for s in grid])
    allowed = np.flatnonzero(np.isfinite(costs))
    if not allowed.size:
        return None
    k = int(np.argmin(costs))
    at_edge = k - allowed[0] <= 2 or allowed[-1] - k <= 2
    s0, step = grid[k], grid[1] - grid[0]
    res = minimize_scalar(cost, bounds=(s0 - step, s0 + step), method="bounded", options={"xatol": 1e-6})
    return (float(res.x) if res.fun <= costs.min() else float(s0)), bool(at_edge)


def master_curve(data: ModulusData, T_ref: float | None = None) -> tuple[ModulusData, ShiftFactors]:
    """Raw sets → master curve at ``T_ref`` (°C) and the shift factors, by time–temperature superposition.

    ``T_ref`` must be one of the test temperatures, within :data:`REF_SET_WITHIN` (default: the middle
    one, to 0.1 °C); that set has a_T = 1. Going outwards from
    it, each set is shifted horizontally (in log f or log t) onto its neighbour already shifted,
    matching log E′ (log E(t)) over their overlap in least squares (:func:`_pair_shift`); a set whose
    best shift is the least overlap allowed is marked ``undetermined``.
    """
    temps = np.unique(data.T)
    if T_ref is None:
        T_ref = round(float(temps[(temps.size - 1) // 2]), 1)
    i0 = int(np.argmin(np.abs(temps - T_ref)))
    if abs(temps[i0] - T_ref) > REF_SET_WITHIN:
        raise InputError(f"{data.source}: reference temperature {T_ref:g} C is none of the test temperatures "
                         f"({', '.join(f'{t:.4g}' for t in temps)}, within {REF_SET_WITHIN:g} K)")
    sign = 1.0 if data.domain == "freq" else -1.0
    curve = {}
    for T in temps:
        part = data.take(data.T == T)
        curve[T] = (np.log10(part.x), np.log10(part.values))
    log_aT, undetermined = np.zeros(temps.size), np.zeros(temps.size, bool)
    for order in (range(i0 + 1, temps.size), range(i0 - 1, -1, -1)):
        for i in order:
            j = i - 1 if i > i0 else i + 1
            xr, yr = curve[temps[j]]
            xn, yn = curve[temps[i]]
            found = _pair_shift(xr + sign * log_aT[j], yr, xn, yn)
            if found is None:
                raise InputError(f"{data.source}: the set at T = {temps[i]:g} C cannot overlap the set at "
                                 f"{temps[j]:g} C over half its points: no shift can be found")
            log_aT[i] = sign * found[0]
            undetermined[i] = found[1]
    shifts = ShiftFactors(temps, log_aT, float(T_ref), undetermined)
    return reduced(data, shifts), shifts


def fit_wlf(shifts: ShiftFactors) -> WLF:
    """WLF constants C1, C2 at ``shifts.T_ref`` by least squares on log₁₀ a_T.

    Start: the linear form log a_T (C2 + ΔT) = −C1 ΔT; then the nonlinear residual with
    C1, C2 > 0 and C2 > −min ΔT (every shift inside the range where WLF is defined).
    """
    from scipy.optimize import least_squares

    dT, y = shifts.T - shifts.T_ref, shifts.log_aT
    use = dT != 0
    if use.sum() < 2:
        raise InputError("a WLF fit needs shift factors at two or more temperatures besides the reference")
    A = np.column_stack([dT[use], y[use]])
    (c1, c2), *_ = np.linalg.lstsq(A, -y[use] * dT[use], rcond=None)
    c2_min = max(1e-6, -dT.min() * (1.0 + 1e-6))
    x0 = np.array([max(c1, 1e-3), max(c2, 1.5 * c2_min, 1.0)])
    res = least_squares(lambda p: wlf_log_shift(shifts.T, shifts.T_ref, *p) - y, x0,
                        bounds=([1e-6, c2_min], [np.inf, np.inf]))
    c1, c2 = res.x
    resid = wlf_log_shift(shifts.T, shifts.T_ref, c1, c2) - y
    ss = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum(resid**2)) / ss if ss > 0 else 1.0
    return WLF(float(c1), float(c2), shifts.T_ref, r2, float(np.sqrt(np.mean(resid**2))))


def check_temperature(T: float, wlf: WLF):
    """``T`` (°C) must lie where WLF is defined, T > T_ref − C2."""
    if T <= wlf.T_ref - wlf.C2:
        raise InputError(f"temperature {T:g} C must be > T_ref - C2 = {wlf.T_ref - wlf.C2:g} C "
                         "(where the WLF shift is defined)")
