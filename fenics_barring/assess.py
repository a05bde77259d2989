"""Will this roll bar? The rules behind ``python -m fenics_barring assess`` (docs/assess.md).

The verdict combines the delay-model predictor (:mod:`fenics_barring.predict`) with explicit
runs (:mod:`fenics_barring.sweep`) at the speeds that decide it, each checked numerically:

1. **Map.** The predictor's roots over the speed range, every polygon number N.
2. **Speeds** (:func:`select_speeds`). A root's distance from instability is stated on its own
   scale: for the core root −σ/``SIGMA_NEAR`` (σ in 1/s, the rate the explicit run measures);
   for a memory root of a Prony term τ, whose σ = −(1 − r)/τ is of order 1/τ, (1 − r)/``REGEN_NEAR``
   (r the regeneration ratio). A band N is *near* when its closeness c = max(σ_core/SIGMA_NEAR,
   (r − 1)/REGEN_NEAR) exceeds −1 somewhere in the range. For every near band: its most dangerous
   speed (largest c) and the first and last speed of every predicted window (c > 0 on consecutive
   map speeds). Controls: the two ends of the range and the most dangerous speed over all bands.
3. **Numerical check** (:func:`classify`). Every speed is run at the case's step and at half of it
   (``solver.safety_factor`` halved); if the two disagree in sign or by more than
   max(``REL_TOL`` |σ|, ``ABS_TOL``), also at half the step on the next finer mesh preset. A speed
   *grows* or *decays* when the last two rates agree (same sign, within tolerance, fits with
   R² ≥ ``R2_MIN``); otherwise it is *unresolved*. The spread of the agreeing pair is its uncertainty.
4. **Verdict** (:func:`verdict`): "bars" when a resolved speed grows; "no barring" when every speed
   decays and the predictor has no growing root the runs cannot see (a slow memory root with r ≥ 1);
   else "unresolved". "bars" never rests on an unresolved speed.
5. **Margin** (:func:`loss_margin`): the factor F on the Prony weights g_i, k_i of the terms with
   τ near the revolution time (T/``NEAR_T`` ≤ τ ≤ ``NEAR_T`` T, T = 2π/ω at the most dangerous speed),
   and on all weights, at which the most dangerous band's largest root crosses zero, searched
   over the admissible covers (Σg < 1, Σk < 1).
6. **Forced response** (:func:`forced_response`): the steady core vibration a stated imperfection
   drives through the predictor's dynamic nip, per harmonic.

Units: SI; ω in rad/s, σ in 1/s.
"""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np

from fenics_barring import config, imperfections

log = logging.getLogger("fenics_barring")

#: the core root's distance scale (1/s): the predictor's measured disagreement with the explicit
#: core rate on the round coarse and medium meshes is up to 0.5 1/s (docs/validation.md)
SIGMA_NEAR = 1.0
#: a memory root's distance scale in its regeneration ratio r (-): near when r > 1 − REGEN_NEAR
REGEN_NEAR = 0.5
#: agreement of two explicit rates: same sign and |σ_a − σ_b| <= max(REL_TOL max|σ|, ABS_TOL)
REL_TOL = 0.10
ABS_TOL = 0.1
#: a free-vibration fit below this R² does not resolve its rate
R2_MIN = 0.99
#: Prony terms "near the revolution time": T/NEAR_T <= τ <= NEAR_T T
NEAR_T = 30.0
#: the factors of the margin's confirming runs, relative to the crossing factor
CONFIRM = (0.85, 1.15)
#: speeds closer than this (rad/s) are one explicit speed
MERGE = 0.25

#: simulated time of every explicit run (s): the map runs of docs/validation.md
END_TIME = 0.3
#: simulated time of the forced-response check (s): 1.5 decay times of the paper cover's |σ| ≈ 1.5 1/s, so
#: that the fit tells the steady ν f_r line from the free vibration at the same frequency by its envelope
FORCED_END_TIME = 1.0
CLASSES = ("grows", "decays", "unresolved")
VERDICTS = ("bars", "no barring", "unresolved")


# ---------------------------------------------------------------------------------- speeds
def closeness(m) -> np.ndarray:
    """c[i, j] of band N = orders[j] at ω = omega[i] (-): > −1 near, > 0 a growing root (module docstring).

    ``m``: :class:`fenics_barring.predict.StabilityMap` (or any object with omega, orders,
    regeneration, core_sigma, core_polygon). NaN regenerations count as far (−inf).
    """
    reg = np.where(np.isfinite(m.regeneration), (np.asarray(m.regeneration) - 1.0) / REGEN_NEAR, -np.inf)
    core = np.full(reg.shape, -np.inf)
    for i, (s, n) in enumerate(zip(m.core_sigma, m.core_polygon)):
        j = np.flatnonzero(np.asarray(m.orders) == n)
        if j.size and np.isfinite(s):
            core[i, j[0]] = s / SIGMA_NEAR
    return np.maximum(reg, core)


def windows(omega, c) -> list[tuple[float, float]]:
    """(first, last) map speed of every run of consecutive speeds with c > 0 (a predicted window)."""
    out, start = [], None
    for i, grows in enumerate(np.asarray(c) > 0):
        if grows and start is None:
            start = i
        if start is not None and (not grows or i == len(c) - 1):
            end = i if grows else i - 1
            out.append((float(omega[start]), float(omega[end])))
            start = None
    return out


def most_dangerous(m) -> tuple[float, int]:
    """(ω, N) of the largest closeness over the map (:func:`closeness`)."""
    c = closeness(m)
    i, j = np.unravel_index(int(np.argmax(np.where(np.isfinite(c), c, -np.inf))), c.shape)
    return float(np.asarray(m.omega)[i]), int(np.asarray(m.orders)[j])


def select_speeds(m) -> list[dict]:
    """The explicit speeds of the rule (module docstring, 2.): [{"omega", "N", "reason"}], sorted by ω.

    ``N`` is the band the speed was chosen for (for the ends of the range: the most dangerous
    band there). Speeds within ``MERGE`` rad/s are merged, keeping the first reason.
    """
    omega = np.asarray(m.omega, float)
    c = closeness(m)
    picks = []
    for j, N in enumerate(np.asarray(m.orders)):
        if not np.max(c[:, j]) > -1.0:
            continue
        i = int(np.argmax(c[:, j]))
        picks.append((float(omega[i]), int(N), f"most dangerous speed of N = {N}"))
        for lo, hi in windows(omega, c[:, j]):
            picks.append((lo, int(N), f"lower edge of the predicted window of N = {N}"))
            picks.append((hi, int(N), f"upper edge of the predicted window of N = {N}"))
    flat = np.where(np.isfinite(c), c, -np.inf)
    w, N = most_dangerous(m)
    picks.append((w, N, "control: the most dangerous speed over all N"))
    for i in (0, omega.size - 1):
        picks.append((float(omega[i]), int(m.orders[int(np.argmax(flat[i]))]), "control: end of the range"))
    out = []
    for w, N, why in picks:
        if all(abs(w - o["omega"]) >= MERGE for o in out):
            out.append({"omega": round(w, 2), "N": N, "reason": why})
    return sorted(out, key=lambda o: o["omega"])


# ---------------------------------------------------------------------------------- classes
def agree(a: float, b: float) -> bool:
    """Two rates (1/s) agree: both finite, same sign, |a − b| <= max(REL_TOL max(|a|, |b|), ABS_TOL)."""
    if not (math.isfinite(a) and math.isfinite(b)):
        return False
    return np.sign(a) == np.sign(b) and abs(a - b) <= max(REL_TOL * max(abs(a), abs(b)), ABS_TOL)


def needs_fine(sigma: float, sigma_half: float, r2=(1.0, 1.0)) -> bool:
    """Whether the finer mesh must decide: the step and the half step do not agree (or a fit is poor)."""
    return not (agree(sigma, sigma_half) and min(r2) >= R2_MIN)


def classify(sigma: float, sigma_half: float, sigma_fine: float | None = None,
             r2=(1.0, 1.0, 1.0)) -> tuple[str, float, float]:
    """(class, σ, uncertainty) of one speed from its rates at Δt, Δt/2 and, if run, on the finer mesh (1/s).

    The deciding pair is (Δt, Δt/2) when they agree, else (Δt/2, fine); its finer value is σ and
    the pair's spread |σ_a − σ_b| the uncertainty. No agreeing pair (or a fit with R² < R2_MIN in
    it): "unresolved", σ the finest rate, uncertainty the spread of all rates.
    """
    r2 = tuple(r2) + (1.0,) * (3 - len(r2))
    if not needs_fine(sigma, sigma_half, r2[:2]):
        return ("grows" if sigma_half > 0 else "decays"), float(sigma_half), float(abs(sigma - sigma_half))
    if sigma_fine is not None and agree(sigma_half, sigma_fine) and min(r2[1], r2[2]) >= R2_MIN:
        return ("grows" if sigma_fine > 0 else "decays"), float(sigma_fine), float(abs(sigma_half - sigma_fine))
    vals = [v for v in (sigma, sigma_half, sigma_fine) if v is not None and math.isfinite(v)]
    best = vals[-1] if vals else float("nan")
    return "unresolved", float(best), float(max(vals) - min(vals)) if vals else float("nan")


def verdict(classes, predictor_unseen_growth: bool = False) -> tuple[str, str]:
    """(verdict, reason in words) from the speeds' classes (module docstring, 4.)."""
    classes = list(classes)
    if "grows" in classes:
        return "bars", f"{classes.count('grows')} of {len(classes)} explicit speeds grow, numerically resolved"
    if "unresolved" in classes:
        return "unresolved", (f"no resolved speed grows, but {classes.count('unresolved')} of {len(classes)} "
                              "are numerically unresolved")
    if predictor_unseen_growth:
        return "unresolved", ("every explicit speed decays, but the predictor has a slow memory root that grows "
                              "(r >= 1) on a time scale the explicit runs do not resolve")
    return "no barring", f"all {len(classes)} explicit speeds decay, numerically resolved"


# ---------------------------------------------------------------------------------- margin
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
    temperature, as :attr:`DelayModel.taus`) keeping Σg < 1 and Σk < 1."""
    sel = set(float(t) for t in taus_scaled)
    bound = math.inf
    for w, t in _weights(material):
        inside = sum(x for x, tt in zip(w, t) if tt in sel)
        rest = sum(x for x, tt in zip(w, t) if tt not in sel)
        if inside > 0:
            bound = min(bound, (1.0 - rest) / inside)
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


def confirm_factors(factor: float, admissible_max) -> list[float]:
    """The two factors either side of a crossing for the confirming runs, kept admissible."""
    lo, hi = CONFIRM[0] * factor, CONFIRM[1] * factor
    if admissible_max is not None and hi >= admissible_max:
        hi = 0.5 * (factor + admissible_max)
    return [float(lo), float(hi)]


# ---------------------------------------------------------------------------------- forced response
def forced_response(model, imperfection, omegas, upper_radius: float, lower_radius: float) -> list[dict]:
    """Steady core vibration (m) that each stated imperfection harmonic drives, over ``omegas`` (rad/s).

    The core on the predictor's dynamic nip K_n(s) (:meth:`DelayModel.nip_stiffness`, memory of earlier
    revolutions included) driven by the nip interference δ_imp = Re Σ D_ν e^{iνθ}
    (:func:`fenics_barring.imperfections.interference_harmonics`): M ÿ + c ẏ + k y + K_n[y − δ_imp] = 0,
    so Y_ν = K_n(iνω) D_ν / D(iνω). On an elastic nip (K_n = k_n) this is
    :func:`fenics_barring.imperfections.forced_response`. Returns per harmonic: nu, amplitude_in (|D_ν|, m),
    omega (list, rad/s), amplitude (list of |Y_ν|, m), and the peak (omega_peak, amplitude_peak).
    """
    out = []
    for nu, D in imperfections.interference_harmonics(imperfection, upper_radius, lower_radius):
        amp = []
        for om in omegas:
            s = np.array([1j * nu * om])
            sk = model.speed(float(om))
            P = model.mass * s**2 + model.damping * s + model.spring
            Dv = sk.D(s)
            amp.append(float(abs((Dv - P)[0] * D / Dv[0])))
        k = int(np.argmax(amp))
        out.append({"nu": float(nu), "amplitude_in": float(abs(D)), "omega": [float(w) for w in omegas],
                    "amplitude": amp, "omega_peak": float(omegas[k]), "amplitude_peak": amp[k]})
    return out


# ---------------------------------------------------------------------------------- explicit runs
def finer_preset(preset: str) -> str | None:
    """The next finer mesh preset (coarse → medium → paper), None for the finest."""
    order = list(config.MESH_PRESETS)  # finest first
    i = order.index(preset)
    return order[i - 1] if i > 0 else None


def explicit_base(case, end_time: float, damping) -> list[str]:
    """``--set`` overrides that make ``case`` the explicit run of a speed (the case's own --set first).

    Round (the case's mesh preset in ``mesh.sectors`` identical sectors, 64 unless the case has
    sectors), no imperfection, the load on in 5 ms, the core kicked with 1.5 N s at 15 ms
    (docs/cases/map-coarse.toml), time series only, and the numerical damping ``damping``
    (``--set`` items, :data:`fenics_barring.numerical_damping.RECOMMENDED`).
    """
    sectors = case.mesh.sectors if case.mesh.sectors else 64
    return [f"mesh.sectors={sectors}", "imperfection.runout=0.0", "imperfection.cover_harmonics=[]",
            "imperfection.lower_eccentricity=0.0", "load.ramp_time=0.005", "load.kick_impulse=1.5",
            "load.kick_time=0.015", f"end_time={end_time!r}", "output.interval=1e-4", "output.xdmf_interval=0.0",
            "output.profile_interval=0.0", "output.profile_times=[]", "output.progress=false", *damping]


def speed_overrides(omega: float, safety_factor: float, preset: str | None = None) -> list[str]:
    """Constant speed ω (rad/s) at the given safety factor (and mesh preset)."""
    out = ["rotation.schedule=constant", f"rotation.omega={float(omega)!r}", f"solver.safety_factor={safety_factor!r}"]
    return out + ([f"mesh.preset={preset}"] if preset else [])
