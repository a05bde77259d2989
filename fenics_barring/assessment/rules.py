"""The rules of the verdict: pure functions of the predictor's map and the explicit growth rates.

* :func:`closeness` and :func:`predicted_windows`: where the predictor calls a band unstable (it guides:
  its windows are scanned, never trusted);
* :func:`resolution`, :func:`uncertainty`, :func:`classify`: a speed's class by the size of its rate;
* :func:`verdict`: the roll's verdict from the classes of every scanned band;
* :func:`mode_shape`: the name of one of the pair's coupled modes (a mating roll on its own support) by who
  carries its kinetic energy.

A speed *grows* or *decays* only when |σ| exceeds both twice its uncertainty u (the fit's standard
error, the step's and the mesh's changes of σ, the numerical damping's bias on the core root, in
quadrature) and the window's resolution ln(1 + RESOLUTION_GAIN)/T_window (a rate that changes the
amplitude by less than that over the record is no rate); otherwise it is *marginal*; a record that does
not determine σ (:mod:`fenics_barring.assessment.growth_rate`) is *unresolved*.

Units: SI; ω in rad/s, σ in 1/s.
"""

from __future__ import annotations

import math

import numpy as np

#: a memory root's distance scale in its regeneration ratio r (-): near when r > 1 − REGEN_NEAR
REGEN_NEAR = 0.5
#: the core root's distance scale (1/s) for the predictor's closeness of a band
SIGMA_NEAR = 1.0
#: a rate is resolved when it changes the amplitude by more than this fraction over the fit window
RESOLUTION_GAIN = 0.03
#: |σ| must exceed this many uncertainties for a class other than "marginal"
SIGNIFICANCE = 2.0
#: a pair mode is "coupled" when the body carrying less of its kinetic energy carries at least this fraction of
#: what the other carries (the upper roll's share between 1/3 and 2/3)
COUPLED_RATIO = 0.5
SHAPES = ("upper-roll-dominated", "mating-roll-dominated", "coupled")
CLASSES = ("grows", "decays", "marginal", "unresolved")
VERDICTS = ("bars", "no barring", "unresolved")


# ---------------------------------------------------------------------------------- the predictor's word
def closeness(m) -> np.ndarray:
    """c[i, j] of band N = orders[j] at ω = omega[i] (-): max(σ_core/SIGMA_NEAR, (r − 1)/REGEN_NEAR); > 0 is a
    growing root of the predictor, > −1 a near one.

    ``m``: :class:`fenics_barring.predict.StabilityMap` (omega, orders, regeneration, core_sigma, core_polygon,
    sigma, origin). NaN regenerations count as far (−inf). With a mating roll on its own support the band's
    largest root, where it is the pair's other coupled mode (origin "mating"), counts as the core root does.
    """
    reg = np.where(np.isfinite(m.regeneration), (np.asarray(m.regeneration) - 1.0) / REGEN_NEAR, -np.inf)
    core = np.full(reg.shape, -np.inf)
    for i, (s, n) in enumerate(zip(m.core_sigma, m.core_polygon)):
        j = np.flatnonzero(np.asarray(m.orders) == n)
        if j.size and np.isfinite(s):
            core[i, j[0]] = s / SIGMA_NEAR
    for i, row in enumerate(m.origin):
        for j, origin in enumerate(row):
            if origin == "mating" and np.isfinite(m.sigma[i][j]):
                core[i, j] = max(core[i, j], m.sigma[i][j] / SIGMA_NEAR)
    return np.maximum(reg, core)


def windows(omega, c) -> list[tuple[float, float]]:
    """(first, last) speed of every run of consecutive speeds with c > 0."""
    out, start = [], None
    for i, grows in enumerate(np.asarray(c) > 0):
        if grows and start is None:
            start = i
        if start is not None and (not grows or i == len(c) - 1):
            end = i if grows else i - 1
            out.append((float(omega[start]), float(omega[end])))
            start = None
    return out


def predicted_windows(m) -> list[dict]:
    """The predictor's windows: [{"N", "lo", "hi"}] (rad/s) of every band, the speeds where c > 0."""
    c = closeness(m)
    out = []
    for j, N in enumerate(np.asarray(m.orders)):
        for lo, hi in windows(np.asarray(m.omega, float), c[:, j]):
            out.append({"N": int(N), "lo": lo, "hi": hi})
    return out


def slow_memory_growth(m, end_time: float) -> list[int]:
    """The bands with a memory root that grows (r ≥ 1) on a time scale longer than the runs (τ > end_time, s)."""
    slow = (np.asarray(m.regeneration) >= 1.0) & (np.asarray(m.regeneration_tau) > end_time)
    return sorted({int(m.orders[j]) for j in np.flatnonzero(np.any(slow, axis=0))})


# ---------------------------------------------------------------------------------- a speed's class
def resolution(window: float) -> float:
    """The smallest resolved rate (1/s) over a fit window of ``window`` s: ln(1 + RESOLUTION_GAIN)/window."""
    return math.log1p(RESOLUTION_GAIN) / window


def uncertainty(fit_err: float, dt_change: float = 0.0, mesh_change: float = 0.0, damping_bias: float = 0.0) -> float:
    """u (1/s): the fit's standard error, the step's and the mesh's changes of σ and the damping's bias, in quadrature.

    NaN parts (a check that did not run) count as 0; a NaN fit error makes u NaN.
    """
    parts = [0.0 if (x is None or not math.isfinite(x)) else float(x) for x in (dt_change, mesh_change, damping_bias)]
    return math.sqrt(float(fit_err) ** 2 + sum(p * p for p in parts))


def classify(sigma: float, u: float, window: float, determined: bool = True) -> str:
    """The class of a speed: "grows" / "decays" when |σ| > max(SIGNIFICANCE u, :func:`resolution`), else
    "marginal"; "unresolved" when the record does not determine σ (or σ, u are not finite)."""
    if not (determined and math.isfinite(sigma) and math.isfinite(u)):
        return "unresolved"
    if abs(sigma) <= max(SIGNIFICANCE * u, resolution(window)):
        return "marginal"
    return "grows" if sigma > 0 else "decays"


# ---------------------------------------------------------------------------------- a pair mode's name
def mode_shape(upper_share: float) -> str:
    """The name of a coupled mode of the pair from the upper roll's share of its kinetic energy,
    q = M Y_u² / (M Y_u² + m_l Y_l²) (-; M, m_l the two masses, Y_u, Y_l the mode's amplitudes):
    "coupled" when the smaller share is at least COUPLED_RATIO of the larger (1/3 ≤ q ≤ 2/3), else
    "upper-roll-dominated" (q > 2/3) or "mating-roll-dominated" (q < 1/3). A fixed mating roll: q = 1."""
    q = float(upper_share)
    if not 0.0 <= q <= 1.0:
        raise ValueError(f"upper_share {q:g} must be in [0, 1]")
    if min(q, 1.0 - q) >= COUPLED_RATIO * max(q, 1.0 - q) - 1e-12:   # q = 1/3 and 2/3 in floating point
        return "coupled"
    return "upper-roll-dominated" if q > 0.5 else "mating-roll-dominated"


# ---------------------------------------------------------------------------------- the verdict
def verdict(bands: list[dict], slow_growth_bands=(), outside: dict | None = None) -> tuple[str, str]:
    """(verdict, reason in words) from the scanned bands.

    ``bands``: [{"N", "classes": [class per scanned speed], "speeds": [ω ...]}], named by their ``label`` if they
    have one (a pair's bands: "band N = 11 of the mating mode"); ``outside``: the same for the
    explicit speeds in no band (the case's own speed, the range's ends), or None. "bars" when any explicit speed
    grows; "no barring" only when every explicit speed decays and no band has a slow memory root that grows
    (``slow_growth_bands``: the runs cannot see it); else "unresolved", naming the bands and why.
    """
    groups = [(b.get("label", f"band N = {b['N']}"), b) for b in bands]
    if outside and outside["speeds"]:
        groups.append(("outside the bands", outside))
    grows = [(name, w) for name, b in groups for c, w in zip(b["classes"], b["speeds"]) if c == "grows"]
    if grows:
        where = ", ".join(f"{w:.2f} rad/s ({name})" for name, w in grows[:6]) + (" …" if len(grows) > 6 else "")
        return "bars", f"{len(grows)} explicit speed(s) grow beyond their uncertainty: {where}"
    open_ = []
    for name, b in groups:
        for cls in ("marginal", "unresolved"):
            ws = [w for c, w in zip(b["classes"], b["speeds"]) if c == cls]
            if ws:
                open_.append(f"{name}: {len(ws)} speed(s) {cls} ({', '.join(f'{w:.2f}' for w in ws[:4])}"
                             f"{' …' if len(ws) > 4 else ''} rad/s)")
    if open_:
        return "unresolved", "no speed grows, but " + "; ".join(open_)
    if slow_growth_bands:
        return "unresolved", ("every scanned speed decays, but the predictor has a slow memory root that grows "
                              f"(r >= 1) in band(s) {', '.join(map(str, slow_growth_bands))}, on a time scale the "
                              "runs do not resolve")
    n = sum(len(b["classes"]) for _, b in groups)
    where = ", ".join(name for name, _ in groups) or "no band"
    return "no barring", f"all {n} explicit speeds ({where}) decay beyond their uncertainty"
