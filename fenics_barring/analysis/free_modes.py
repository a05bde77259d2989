"""A free vibration of several damped modes at once: the pair's two coupled vertical modes in one record.

A kicked pair (the upper roll and a mating roll on its own support) rings in both coupled modes, and the
core's displacement carries both. :func:`fit_free_modes` fits

    y(t) ≈ c0 + c1 τ + Σ_j A_j e^{σ_j τ} cos(2π f_j τ + φ_j),   τ = t − t0,

over [t0, t1] by variable projection: for given (σ_j, f_j) the offset, trend and each mode's cosine and sine
amplitudes are linear least squares; the (σ_j, f_j) are found by scipy.optimize.least_squares from the
frequencies given (Hz; the predictor's or a spectrum's peaks) and σ_j = 0. Modes a few 1/(t1 − t0) apart in
frequency are separated; t in s, y in m, σ in 1/s.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from fenics_barring.analysis.vibration import variable_projection


@dataclass(frozen=True)
class FreeMode:
    """One fitted damped mode: growth rate ``sigma`` (1/s, negative: decays), frequency ``f`` (Hz),
    ``amplitude`` A (m) at t0 and ``phase`` φ (rad)."""

    sigma: float
    f: float
    amplitude: float
    phase: float

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class FreeModesFit:
    """The modes sorted by frequency, the window [t0, t1] (s), R² of the fit, offset c0 (m), trend c1 (m/s)."""

    modes: tuple[FreeMode, ...]
    r2: float
    t0: float
    t1: float
    offset: float
    trend: float

    def to_dict(self) -> dict:
        return {"modes": [m.to_dict() for m in self.modes], "r2": self.r2, "t0": self.t0, "t1": self.t1,
                "offset": self.offset, "trend": self.trend}

    def model(self, t) -> np.ndarray:
        """The fitted y (m) at the times ``t`` (s)."""
        tau = np.asarray(t, float) - self.t0
        y = self.offset + self.trend * tau
        for m in self.modes:
            y = y + m.amplitude * np.exp(m.sigma * tau) * np.cos(2 * np.pi * m.f * tau + m.phase)
        return y


def fit_free_modes(t, y, f_guesses, t0: float | None = None, t1: float | None = None) -> FreeModesFit:
    """Fit one damped mode per frequency in ``f_guesses`` (Hz) to y(t) over [t0, t1] (s; default: the record).

    Raises:
        ValueError: no frequency given, or fewer than 8 samples per mode parameter in the window.
    """
    from scipy.optimize import least_squares
    f_guesses = [float(f) for f in f_guesses]
    if not f_guesses or min(f_guesses) <= 0:
        raise ValueError(f"f_guesses = {f_guesses} must be one or more frequencies > 0 Hz")
    t, y = np.asarray(t, float), np.asarray(y, float)
    t0 = float(t[0]) if t0 is None else float(t0)
    t1 = float(t[-1]) if t1 is None else float(t1)
    sel = (t >= t0) & (t <= t1)
    if sel.sum() < 8 * (2 + 4 * len(f_guesses)):
        raise ValueError(f"{int(sel.sum())} samples in [{t0:g}, {t1:g}] s: too few for {len(f_guesses)} modes")
    tt, yy = t[sel] - t0, y[sel]
    k = len(f_guesses)

    def design(p):
        cols = [np.ones_like(tt), tt]
        for j in range(k):
            env = np.exp(np.clip(p[2 * j] * tt, -50.0, 50.0))
            w = 2 * np.pi * p[2 * j + 1]
            cols += [env * np.cos(w * tt), env * np.sin(w * tt)]
        return np.column_stack(cols)

    solve, residual = variable_projection(design, yy)

    starts = [np.ravel([[s0, f] for f in f_guesses]) for s0 in (-2.0, 0.0, 2.0)]
    best = min((least_squares(residual, x0, method="lm") for x0 in starts), key=lambda r: float(r.cost))
    A, coef = solve(best.x)
    fitted = A @ coef
    r2 = 1.0 - float(np.sum((yy - fitted) ** 2)) / max(float(np.sum((yy - yy.mean()) ** 2)), 1e-300)
    modes = []
    for j in range(k):
        # c cos(wτ) + d sin(wτ) = hypot(c, d) cos(wτ + φ), φ = -atan2(d, c)
        c, d = coef[2 + 2 * j], coef[3 + 2 * j]
        modes.append(FreeMode(sigma=float(best.x[2 * j]), f=float(best.x[2 * j + 1]),
                              amplitude=float(np.hypot(c, d)), phase=float(-np.arctan2(d, c))))
    return FreeModesFit(modes=tuple(sorted(modes, key=lambda m: m.f)), r2=r2, t0=t0, t1=t1,
                        offset=float(coef[0]), trend=float(coef[1]))
