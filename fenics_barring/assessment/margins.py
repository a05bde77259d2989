"""The margins a designer can act on: how far the roll is from barring, in speed, temperature and loss.

* **Speed margin** (:func:`speed_margin`): from the case's speed to the nearest explicit speed that grows,
  in rad/s and in surface speed (m/min), read from the explicit scan (so confirmed by construction).
* **Temperature margin** (:func:`temperature_margin`): °C from the cover's temperature to the nearest
  temperature at which the predictor's largest root at the case's speed crosses zero, through the case's
  WLF law (every τ_i scaled by the shift a_T); the predictor's word, headed "not confirmed".
* **Loss margin** (:func:`loss_margin`): the factor F on the Prony weights g_i, k_i of the terms near
  the revolution time (T/``NEAR_T`` ≤ τ ≤ ``NEAR_T`` T) at which the most dangerous band's largest root
  crosses zero, over the covers whose relaxed modulus stays above ``E_INF_FLOOR`` of the instantaneous
  one (Σg ≤ 1 − floor, Σk ≤ 1 − floor). The nip stiffness is that of the case's cover (the
  instantaneous moduli do not change with F). Confirmed by explicit runs either side of the crossing at
  the frequency-corrected speed (:mod:`fenics_barring.assessment.command`).

Units: SI; ω in rad/s, σ in 1/s, temperatures in °C.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from fenics_barring.assessment.scan import MAX_STEP, MERGE

#: Prony terms "near the revolution time": T/NEAR_T <= τ <= NEAR_T T
NEAR_T = 30.0
#: the loss margin keeps the relaxed modulus above this fraction of the instantaneous one
E_INF_FLOOR = 0.05
#: the factors of the loss margin's confirming runs, relative to the crossing factor
CONFIRM = (0.85, 1.15)
#: the temperature margin is searched this far (°C) either side of the cover's temperature
TEMPERATURE_SPAN = 40.0


def surface_speed_m_per_min(omega: float, radius: float) -> float:
    """Surface speed (m/min) of a roll of ``radius`` m turning at ``omega`` rad/s."""
    return 60.0 * omega * radius


def decaying_interval(rows: list[dict], case_omega: float, step: float = MAX_STEP) -> tuple | None:
    """The interval of scanned speeds around ``case_omega`` (rad/s) that all decay: neighbours at most ``step``
    (rad/s, the scan's step, plus the 0.2-rad/s merge of speeds) apart, the case's own speed (or a scanned
    speed nearest it within the merge) among them; (lo, hi) in rad/s, or None when the case's speed does not
    decay."""
    ws = sorted((r["omega"], r["class"]) for r in rows)
    near = min(range(len(ws)), key=lambda i: abs(ws[i][0] - case_omega), default=None)
    if near is None or abs(ws[near][0] - case_omega) > MERGE + 1e-9 or ws[near][1] != "decays":
        return None
    lo = hi = near
    while lo > 0 and ws[lo - 1][1] == "decays" and ws[lo][0] - ws[lo - 1][0] <= step + MERGE + 1e-9:
        lo -= 1
    while hi < len(ws) - 1 and ws[hi + 1][1] == "decays" and ws[hi + 1][0] - ws[hi][0] <= step + MERGE + 1e-9:
        hi += 1
    return ws[lo][0], ws[hi][0]


def speed_margin(rows: list[dict], case_omega: float, radius: float, step: float = MAX_STEP) -> dict:
    """The speed margin from the explicit classes: the nearest growing speed below and above ``case_omega``,
    and the interval around it in which every scanned speed decays (:func:`decaying_interval`).

    ``rows``: [{"omega", "class"}] of the scanned speeds; ``step``: the scan's step (rad/s). Returns below/above
    (rad/s or None), the margin (rad/s, the smaller distance; 0 when the case's own speed grows; None when no
    scanned speed grows), the same in m/min (surface speed of ``radius`` m), ``decays_within`` [lo, hi]
    (rad/s, or None) with ``decays_m_min`` [below, above] (m/min from the case's speed to its ends), and a
    statement.
    """
    grow = sorted(r["omega"] for r in rows if r["class"] == "grows")
    below = max((w for w in grow if w <= case_omega), default=None)
    above = min((w for w in grow if w >= case_omega), default=None)
    dist = [abs(w - case_omega) for w in (below, above) if w is not None]
    margin = min(dist) if dist else None
    out = {"case_omega": case_omega, "below": below, "above": above, "margin_rad_s": margin,
           "margin_m_min": None if margin is None else surface_speed_m_per_min(margin, radius), "confirmed": True}
    inside = decaying_interval(rows, case_omega, step)
    out["decays_within"] = None if inside is None else list(inside)
    out["decays_m_min"] = None if inside is None else [surface_speed_m_per_min(case_omega - inside[0], radius),
                                                       surface_speed_m_per_min(inside[1] - case_omega, radius)]
    if margin is None:
        lo, hi = min(r["omega"] for r in rows), max(r["omega"] for r in rows)
        out["statement"] = (f"no scanned speed between {lo:g} and {hi:g} rad/s grows: the nearest growth is "
                            "beyond the scanned speeds")
    elif margin == 0:
        out["statement"] = f"the roll grows at its own speed {case_omega:g} rad/s"
    else:
        out["statement"] = (f"the nearest growing speed is {margin:.2f} rad/s "
                            f"({out['margin_m_min']:.1f} m/min of surface speed) from the case's "
                            f"{case_omega:g} rad/s")
    if inside is not None:
        out["statement"] += (f"; every scanned speed from {inside[0]:g} to {inside[1]:g} rad/s decays, "
                             f"{out['decays_m_min'][0]:.0f} m/min below and {out['decays_m_min'][1]:.0f} m/min "
                             "above the case's surface speed")
    return out


def largest_sigma(model, omega: float, sigma_min: float = -200.0) -> float:
    """The predictor's largest root (1/s) over every band at ``omega`` (rad/s)."""
    roots = model.roots(float(omega), sigma_min=sigma_min)
    return max((r.growth for r in roots), default=-math.inf)


def temperature_margin(model, material, omega: float, span: float = TEMPERATURE_SPAN, step: float = 2.0) -> dict:
    """The temperature margin (module docstring) at the case's speed ``omega`` (rad/s).

    ``material``: the case's :class:`fenics_barring.config.Material`; the margin needs its temperature and WLF
    constants (else "not available"). Scans T ± ``span`` °C at ``step`` and bisects the first crossing each way.
    """
    from fenics_barring.material import wlf_log_shift
    if material.temperature is None or material.wlf_c1 is None or material.wlf_c2 is None:
        return {"available": False, "confirmed": False,
                "statement": "the case states no temperature with a WLF law: no temperature margin"}
    T0 = float(material.temperature)

    def sigma_at(T):
        shift = 10.0 ** (wlf_log_shift(T, material.reference_temperature, material.wlf_c1, material.wlf_c2)
                         - wlf_log_shift(T0, material.reference_temperature, material.wlf_c1, material.wlf_c2))
        with np.errstate(invalid="ignore", over="ignore"):
            return largest_sigma(dataclasses.replace(model, taus=np.asarray(model.taus) * shift), omega)

    now = sigma_at(T0)
    found = {}
    for sign, name in ((-1, "colder"), (1, "warmer")):
        prev = T0
        for T in T0 + sign * np.arange(step, span + 1e-9, step):
            if material.wlf_c2 + T - material.reference_temperature <= 0:
                break  # beyond the WLF law's pole
            if (sigma_at(T) >= 0) != (now >= 0):
                a, b = prev, T
                while abs(b - a) > 0.05:
                    mid = 0.5 * (a + b)
                    if (sigma_at(mid) >= 0) == (now >= 0):
                        a = mid
                    else:
                        b = mid
                found[name] = 0.5 * (a + b)
                break
            prev = T
    dist = {k: abs(v - T0) for k, v in found.items()}
    nearest = min(dist, key=dist.get) if dist else None
    verb = "bars" if now < 0 else "stops barring"
    statement = (f"the predictor's roll {verb} {dist[nearest]:.1f} °C {nearest} ({found[nearest]:.1f} °C) at "
                 f"{omega:g} rad/s (not confirmed by explicit runs)" if nearest else
                 f"no crossing within ±{span:g} °C of {T0:g} °C at {omega:g} rad/s (predictor, not confirmed)")
    return {"available": True, "confirmed": False, "temperature": T0, "sigma_now": now, "crossings": found,
            "margin_c": dist[nearest] if nearest else None, "statement": statement}


def near_revolution(taus, omega: float) -> np.ndarray:
    """Mask of the relaxation times τ (s) near the revolution time: T/NEAR_T <= τ <= NEAR_T T, T = 2π/ω."""
    T = 2 * math.pi / omega
    taus = np.asarray(taus, float)
    return (taus >= T / NEAR_T) & (taus <= NEAR_T * T)


def _weights(material):
    """((g, τ_g), (k, τ_k)) of the cover at its temperature (:meth:`fenics_barring.material.Prony.from_material`)."""
    from fenics_barring.material import Prony
    p = Prony.from_material(material)
    return (p.g.tolist(), p.tau_g.tolist()), (p.k.tolist(), p.tau_k.tolist())


def admissible_factor(material, taus_scaled) -> float:
    """The supremum of the factors F on the weights of the terms at ``taus_scaled`` (s, at the cover's
    temperature, as :attr:`DelayModel.taus`) keeping Σg, Σk ≤ 1 − E_INF_FLOOR."""
    sel = set(float(t) for t in taus_scaled)
    bound = math.inf
    for w, t in _weights(material):
        inside = sum(x for x, tt in zip(w, t) if tt in sel)
        rest = sum(x for x, tt in zip(w, t) if tt not in sel)
        if inside > 0:
            bound = min(bound, (1.0 - E_INF_FLOOR - rest) / inside)
    return bound


def scaled_material(material, taus_scaled, factor: float) -> list[str]:
    """``--set`` overrides of ``material.g``/``material.k`` with the weights of the terms at ``taus_scaled`` × F."""
    sel = set(float(t) for t in taus_scaled)
    (g, tg), (k, tk) = _weights(material)
    g = [x * factor if t in sel else x for x, t in zip(g, tg)]
    k = [x * factor if t in sel else x for x, t in zip(k, tk)]
    return [f"material.g={[float(x) for x in g]!r}", f"material.k={[float(x) for x in k]!r}"]


def scaled_model(model, taus_scaled, factor: float):
    """The delay model with the kernels of the terms at ``taus_scaled`` × F (w_τ is linear in its g and k)."""
    sel = np.isin(np.asarray(model.taus, float), np.asarray(list(taus_scaled), float))
    scale = np.where(sel, factor, 1.0)
    return dataclasses.replace(model, w=np.asarray(model.w) * scale[:, None],
                               rho_weights=np.asarray(model.rho_weights) * scale)


def band_state(model, omegas, N: int, sigma_min: float = -200.0) -> dict:
    """Band N over ``omegas``: its largest root (sigma 1/s, at omega rad/s), its core root's largest σ
    (core_sigma, None if the core root is never in band N) and its memory roots' largest regeneration r."""
    out = {"sigma": -math.inf, "omega": float("nan"), "core_sigma": None, "regeneration": None}
    for om in omegas:
        with np.errstate(invalid="ignore", divide="ignore"):  # a term scaled to zero has a zero kernel
            roots = model.roots(float(om), sigma_min=sigma_min, bands=[N])
        for r in roots:
            if r.polygon != N:
                continue
            if r.growth > out["sigma"]:
                out.update(sigma=r.growth, omega=float(om))
            if r.origin == "core" and (out["core_sigma"] is None or r.growth > out["core_sigma"]):
                out["core_sigma"] = r.growth
            if math.isfinite(r.regeneration) and (out["regeneration"] is None or r.regeneration > out["regeneration"]):
                out["regeneration"] = r.regeneration
    return out


def band_growth(model, omegas, N: int, sigma_min: float = -200.0) -> tuple[float, float]:
    """(max σ, its ω) over ``omegas`` of the roots of band N (1/s, rad/s); (−inf, NaN) without roots."""
    b = band_state(model, omegas, N, sigma_min)
    return b["sigma"], b["omega"]


def _describe(b: dict) -> str:
    parts = [f"largest root σ = {b['sigma']:.3g} 1/s at {b['omega']:.2f} rad/s"]
    if b["core_sigma"] is not None:
        parts.append(f"core root σ = {b['core_sigma']:.3g} 1/s")
    if b["regeneration"] is not None:
        parts.append(f"largest regeneration r = {b['regeneration']:.3g}")
    return ", ".join(parts)


def first_crossing(phi, lo: float, hi: float, scan: int = 8, rtol: float = 1e-3):
    """The first F in [lo, hi] where the sign of φ(F) changes from φ(lo)'s, scanning ``scan`` points
    (geometric when both are > 0; hi < lo scans downwards) and bisecting to ``rtol``; None if φ keeps
    its sign on the scan."""
    grid = np.geomspace(lo, hi, scan) if min(lo, hi) > 0 else np.linspace(lo, hi, scan)
    s0 = phi(grid[0]) >= 0
    prev = grid[0]
    for f in grid[1:]:
        if (phi(f) >= 0) != s0:
            a, b = prev, f
            while abs(b - a) > rtol * max(abs(a), abs(b), 1e-12):
                mid = 0.5 * (a + b)
                if (phi(mid) >= 0) == s0:
                    a = mid
                else:
                    b = mid
            return 0.5 * (a + b)
        prev = f
    return None


def loss_margin(model, material, omegas, N: int, omega_ref: float, which: str = "near") -> dict:
    """The margin of band N: the factor F on the Prony weights at which its largest root crosses zero.

    ``which``: ``"near"`` the terms near the revolution time at ``omega_ref`` (:func:`near_revolution`),
    ``"all"`` every term. F is searched from 1 towards barring (F > 1 up to the admissible bound
    :func:`admissible_factor`) for a stable roll, towards F = 0 for a barring one. Returns a dict:
    terms (their τ), factor (or None: no admissible factor crosses), omega (rad/s) and sigma (1/s)
    of the band's largest root at the crossing (or at F = 1), admissible_max, sigma_now (F = 1).
    """
    taus = np.asarray(model.taus, float)
    sel = taus[near_revolution(taus, omega_ref)] if which == "near" else taus
    out = {"which": which, "terms_tau": [float(t) for t in sel], "N": int(N)}
    state = band_state(model, omegas, N)
    now, om_now = state["sigma"], state["omega"]
    out.update(sigma_now=float(now), omega_now=om_now, now=state, now_text=_describe(state))
    if sel.size == 0:
        out.update(factor=None, admissible_max=None, omega=om_now, sigma=float(now),
                   statement="the cover has no Prony term of this kind: no loss to scale")
        return out
    fmax = admissible_factor(material, sel)
    out["admissible_max"] = float(fmax) if math.isfinite(fmax) else None

    def phi(f):
        return band_growth(scaled_model(model, sel, f), omegas, N)[0]

    top = (fmax if math.isfinite(fmax) else 20.0) * (1 - 1e-6)
    if now < 0:
        f = first_crossing(phi, 1.0, top)
    else:
        f = first_crossing(phi, 1.0, 0.0, scan=9)
    if f is None:
        end = band_state(scaled_model(model, sel, top if now < 0 else 0.0), omegas, N)
        out.update(factor=None, omega=om_now, sigma=float(now), at_limit=end, statement=(
            f"no admissible factor makes it bar (at × {top:.3g}: {_describe(end)})" if now < 0 else
            f"it bars even with these terms' loss removed ({_describe(end)})"))
        return out
    s, w = band_growth(scaled_model(model, sel, f), omegas, N)
    terms = "the weights of these terms" if which == "near" else "all weights"
    out.update(factor=float(f), omega=w, sigma=float(s), statement=(
        f"it bars with {terms} × {f:.3g}" if now < 0 else f"it stops barring with {terms} × {f:.3g}"))
    return out


def loss_confirmed(classes) -> bool:
    """Whether the confirming runs at the factors :func:`confirm_factors` (ascending, either side of the crossing)
    confirm the loss margin: the roll decays below the crossing and grows above it, both resolved."""
    return list(classes) == ["decays", "grows"]


def confirm_factors(factor: float, admissible_max) -> list[float]:
    """The two factors either side of a crossing for the confirming runs, kept admissible."""
    lo, hi = CONFIRM[0] * factor, CONFIRM[1] * factor
    if admissible_max is not None and hi >= admissible_max:
        hi = 0.5 * (factor + admissible_max)
    return [float(lo), float(hi)]
