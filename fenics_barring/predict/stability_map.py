"""The growth rates over a range of speeds (:func:`stability_map`, :class:`StabilityMap`) and the speeds of
the largest regeneration per polygon number (:func:`resonance_peaks`, :class:`ResonancePeak`)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from fenics_barring.predict.delay_model import DelayModel


@dataclass
class StabilityMap:
    """Growth rates over a range of speeds.

    Attributes:
        omega: (n_ω,) speeds (rad/s).
        orders: (n_N,) polygon numbers N.
        sigma: (n_ω, n_N) max Re s over the roots of band N (1/s); NaN where there is none.
        freq: (n_ω, n_N) Im s / 2π of that root (Hz).
        origin: (n_ω, n_N) where each of those roots was found (str).
        regeneration: (n_ω, n_N) max over the memory roots of band N of 1 + τ Re s (-): the part
            of the cover memory's own decay that the nip feeds back; ≥ 1 means the polygon-N
            imprint of that Prony term grows.
        regeneration_tau: (n_ω, n_N) the τ (s) of that root.
        core_sigma, core_freq, core_polygon: (n_ω,) the core root (continued from the roll on its
            memory-free nip): growth rate (1/s), frequency (Hz), band.
    """

    omega: np.ndarray
    orders: np.ndarray
    sigma: np.ndarray
    freq: np.ndarray
    origin: list
    regeneration: np.ndarray
    regeneration_tau: np.ndarray
    core_sigma: np.ndarray
    core_freq: np.ndarray
    core_polygon: np.ndarray

    def most_unstable(self) -> tuple[np.ndarray, np.ndarray]:
        """(N, σ) of the largest growth rate at each speed."""
        sig = np.where(np.isfinite(self.sigma), self.sigma, -np.inf)
        j = np.argmax(sig, axis=1)
        return self.orders[j], sig[np.arange(sig.shape[0]), j]

    def most_regenerative(self) -> tuple[np.ndarray, np.ndarray]:
        """(N, r) of the largest regeneration ratio at each speed (N = 0, r = NaN without memory roots)."""
        reg = np.where(np.isfinite(self.regeneration), self.regeneration, -np.inf)
        j = np.argmax(reg, axis=1)
        r = reg[np.arange(reg.shape[0]), j]
        return np.where(np.isfinite(r), self.orders[j], 0), np.where(np.isfinite(r), r, np.nan)

    def to_dict(self) -> dict:
        N, s = self.most_unstable()
        Nr, r = self.most_regenerative()
        nan = lambda a: [None if not np.isfinite(x) else float(x) for x in np.ravel(a)]  # noqa: E731
        return {"omega": self.omega.tolist(), "orders": self.orders.tolist(),
                "sigma": [nan(row) for row in self.sigma], "freq_hz": [nan(row) for row in self.freq],
                "origin": self.origin, "regeneration": [nan(row) for row in self.regeneration],
                "regeneration_tau": [nan(row) for row in self.regeneration_tau],
                "core_sigma": nan(self.core_sigma), "core_freq_hz": nan(self.core_freq),
                "core_polygon": self.core_polygon.tolist(),
                "most_unstable_N": N.tolist(), "most_unstable_sigma": nan(s),
                "most_regenerative_N": Nr.tolist(), "most_regenerative_r": nan(r)}


def stability_map(model: DelayModel, omegas, n_max: int | None = None, sigma_min: float = -200.0) -> StabilityMap:
    """σ_N(ω) for every speed in ``omegas`` (rad/s); bands N = 1 … n_max (default 1.6 ω_n/min ω + 2)."""
    omegas = np.asarray(omegas, float)
    wn = 2 * math.pi * model.natural_frequency
    if n_max is None:
        n_max = int(1.6 * wn / omegas.min()) + 2
    orders = np.arange(1, n_max + 1)
    sig = np.full((omegas.size, orders.size), np.nan)
    frq, reg, rtau = np.full_like(sig, np.nan), np.full_like(sig, np.nan), np.full_like(sig, np.nan)
    org = [[""] * orders.size for _ in omegas]
    cs, cf = np.full(omegas.size, np.nan), np.full(omegas.size, np.nan)
    cN = np.zeros(omegas.size, int)
    for i, om in enumerate(omegas):
        roots = model.roots(float(om), n_max, sigma_min)
        for r in roots:
            j = r.polygon - 1
            if not np.isfinite(sig[i, j]) or r.growth > sig[i, j]:
                sig[i, j], frq[i, j], org[i][j] = r.growth, r.frequency, r.origin
            if np.isfinite(r.regeneration) and not r.regeneration <= reg[i, j]:
                reg[i, j], rtau[i, j] = r.regeneration, r.tau
        core = [r for r in roots if r.origin == "core"]
        if core:
            c = min(core, key=lambda r: abs(r.s.imag - wn))
            cs[i], cf[i], cN[i] = c.growth, c.frequency, c.polygon
    return StabilityMap(omegas, orders, sig, frq, org, reg, rtau, cs, cf, cN)


@dataclass
class ResonancePeak:
    """The speed ω*_N (rad/s) at which the polygon-N imprint is fed back most (largest regeneration r)."""

    N: int
    omega: float
    regeneration: float
    tau: float
    sigma: float
    omega_elastic: float  # 2π f_n / N of the elastic nip (rad/s)
    omega_core: float  # 2π f_core / N of the core root at ω*_N (rad/s)

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def resonance_peaks(model: DelayModel, orders, sigma_min: float = -200.0, xtol: float = 1e-3) -> list[ResonancePeak]:
    """For each N in ``orders``: maximise r_N over ω near 2π f_core/N (bounded scalar search, ~0.5 s per N).

    The search window is [ω_c/N − 3, ω_c/N + 1] rad/s, ω_c = Im s of the core root; the
    feedback is largest just below ω_c/N (the roll is excited slightly below its resonance).
    """
    from scipy.optimize import minimize_scalar
    wn = 2 * math.pi * model.natural_frequency
    out = []
    for N in orders:
        N = int(N)
        om0 = wn / N
        rs = model.roots(om0, sigma_min=sigma_min, bands=[N])
        core = [r for r in rs if r.origin == "core"]
        wc = core[0].s.imag if core else wn
        best = {}

        def neg_r(om):
            rr = [r for r in model.roots(float(om), sigma_min=sigma_min, bands=[N]) if r.polygon == N
                  and np.isfinite(r.regeneration)]
            if not rr:
                return 0.0
            top = max(rr, key=lambda r: r.regeneration)
            if not best or top.regeneration > best["r"].regeneration:
                best.update(r=top, omega=float(om))
            return -top.regeneration

        minimize_scalar(neg_r, bounds=(wc / N - 3.0, wc / N + 1.0), method="bounded",
                        options={"xatol": xtol})
        if best:
            r = best["r"]
            core = [x for x in model.roots(best["omega"], sigma_min=sigma_min, bands=[N]) if x.origin == "core"]
            out.append(ResonancePeak(N, best["omega"], r.regeneration, r.tau, r.growth, wn / N,
                                     (core[0].s.imag if core else wn) / N))
    return out



def peaks_in_range(model: DelayModel, omegas, sigma_min: float = -200.0) -> list[ResonancePeak]:
    """The resonance peaks ω*_N (:func:`resonance_peaks`) inside [min ω, max ω] (rad/s): searched for every N whose
    window [ω_c/N − 3, ω_c/N + 1] can reach the range, allowing the core root's ω_c to differ from 2π f_n by 4 %."""
    lo, hi = float(np.min(omegas)), float(np.max(omegas))
    wn = 2 * math.pi * model.natural_frequency
    orders = [N for N in range(1, int(1.1 * wn / lo) + 2)
              if 1.04 * wn / N >= lo - 1.0 and 0.96 * wn / N <= hi + 3.0]
    return [p for p in resonance_peaks(model, orders, sigma_min) if lo <= p.omega <= hi]