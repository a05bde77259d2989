"""The growth rate σ of a kicked roll's vertical vibration, with its standard error (SI units).

What the record holds. After the kick, the core displacement y(t) of a round roll without stated
imperfections is a slowly varying static part (the deflection and its relaxation) plus the free
roots of the nipped roll: the core root (the vertical vibration, σ, f ≈ 200 Hz) and, near the
N-th resonance (f ≈ N f_r), the memory roots of the cover that the nip couples to it; at resonance
the two hybridise into a pair of damped vibrations a few hertz apart, each with its own σ. A round
roll has no steady source: no line at N f_r is fitted unless the case states an imperfection
(``lines``), and then the fit is degenerate at f = N f_r (a decaying vibration is told from the line
only by its envelope, :func:`fenics_barring.analysis.fit_free_and_forced`).

The model fitted over [t0, t1], τ = t − t0::

    y(τ) = p0 + p1 τ + p2 τ² + Σ_k e^{σ_k τ} (a_k cos 2π f_k τ + b_k sin 2π f_k τ) + Σ_l (c_l cos + d_l sin)(2π F_l τ)

with K = 1 or 2 damped vibrations (:data:`MAX_MODES`) chosen by the Bayesian information criterion on
the record's effective number of samples. The record is low-passed (zero phase) and decimated first:
the contact's kilohertz noise does not carry the vertical vibration. Variable projection: at each
(σ_k, f_k) the linear coefficients are a least-squares problem; (σ_k, f_k) start from a matrix pencil
of the record and are refined by Levenberg–Marquardt. Their standard errors are the Jacobian's
(Golub & Pereyra's projected functional) covariance s² (JᵀJ)⁻¹, s² the residual variance, scaled
by the residual's spectral density at f_k over its mean (1 for white noise; larger for the colored
residual of a contact-driven record or of an unmodelled root near f_k).

The record's growth rate is the largest σ_k (``sigma``) with its standard error (``sigma_err``): the
root that decides whether the vibration grows. It is *determined* when the fit holds (R² ≥
:data:`R2_MIN`) and its error is below :data:`SIGMA_ERR_MAX`; otherwise the record does not tell σ.
A pair (a mating roll on its own support) rings in two coupled vertical modes whose frequencies lie further
apart than the fit's band (159 and 264 Hz for a 2000-kg mating roll on a 200-Hz support): :func:`estimate_modes`
fits both at once (:func:`fenics_barring.analysis.free_modes.fit_free_modes`) and then estimates each one's rate
and error as above on the record with the other's fitted vibration taken out. Each mode's R² is that of the
pair's record: its fit's residual over the variance of the whole record (the smaller mode of a pair carries a few
per cent of the record, and the other mode's small misfit is its residual too).
Validated on synthetic records (tests/test_growth_rate.py): σ ∈ [−2, 2] 1/s, f − N f_r ∈ [0, 5] Hz,
1 % noise, the windows of ``assess``: error ≤ 0.05 1/s and within 3 standard errors.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

#: at most this many damped vibrations are fitted near the dominant frequency
MAX_MODES = 2
#: modes are searched for within this factor of the dominant frequency (a fraction either side)
BAND = 0.35
#: the record is low-passed at this multiple of the dominant frequency before decimation
LOWPASS = 2.5
#: a fit below this R² does not determine σ
R2_MIN = 0.99
#: a standard error of σ above this (1/s) leaves σ undetermined: the record cannot tell the sign of a rate
#: of that size (over a 0.3-s record it changes the amplitude by 15 %)
SIGMA_ERR_MAX = 0.5
#: a second vibration is kept only if each fitted vibration carries at least this share of their energy over the
#: window (explicit records: the hybridised roots near resonance carry 2–60 %; a fit's small misfit taken up
#: by a fast-growing vibration, 1e-5 to 1.3e-4)
MODE_SHARE_MIN = 1e-3
#: a second vibration is kept only if each fitted rate's standard error is at most SIGMA_ERR_MAX or this
#: fraction of the rate's size
MODE_SIGMA_REL = 0.25
#: the rates searched (1/s): |σ| up to this (a factor e^6 over a 0.3-s record)
SIGMA_MAX = 20.0
#: a second vibration is kept only if its share of the record is at least this many times the noise's
#: share per fitted parameter (a signal-to-noise ratio of 5 in amplitude)
MODE_SNR2 = 25.0


@dataclass(frozen=True)
class Mode:
    """One damped vibration A e^{στ} cos(2π f τ + φ) of the fit: σ (1/s) and f (Hz) with their standard
    errors, A (m) at t0."""

    sigma: float
    sigma_err: float
    f: float
    f_err: float
    amplitude: float


@dataclass(frozen=True)
class GrowthRate:
    """The estimate of a record (module docstring).

    Attributes:
        sigma: the largest σ_k (1/s). sigma_err: its standard error (1/s). f: that mode's frequency (Hz).
        modes: every fitted :class:`Mode`, largest amplitude first. r2: coefficient of determination of the
        fit (on the low-passed record). noise_factor: the residual's spectral density at f over its mean.
        determined: whether the record tells σ (module docstring); reason: why not ('' when it does).
        t0, t1: the window (s). lines: the frequencies of the fitted steady lines (Hz).
    """

    sigma: float
    sigma_err: float
    f: float
    modes: tuple
    r2: float
    noise_factor: float
    determined: bool
    reason: str
    t0: float
    t1: float
    lines: tuple = ()

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["modes"] = [dataclasses.asdict(m) for m in self.modes]
        return d


# ---------------------------------------------------------------------------------- the record
def _prepare(t, y, t0, t1, f0):
    """The window [t0, t1] of y, low-passed at LOWPASS f0 (zero phase) and decimated: (τ, y, dt)."""
    from scipy.signal import butter, sosfiltfilt
    t, y = np.asarray(t, float), np.asarray(y, float)
    dt = float(np.median(np.diff(t)))
    if np.max(np.abs(np.diff(t) - dt)) > 1e-6 * dt:
        grid = np.arange(t[0], t[-1] + 0.5 * dt, dt)
        y, t = np.interp(grid, t, y), grid
    sel = (t >= t0 - 1e-12) & (t <= t1 + 1e-12)
    tt, yy = t[sel] - t0, y[sel]
    fc = LOWPASS * f0
    q = max(1, int(0.25 / (fc * dt)))          # keep 4 samples per period of the cut-off
    if fc < 0.45 / dt:
        sos = butter(6, fc, fs=1.0 / dt, output="sos")
        # the static part is taken out before filtering (and back after), so the filter's edges see
        # only the vibration
        base = np.polyval(np.polyfit(tt, yy, 2), tt)
        yy = sosfiltfilt(sos, yy - base, padtype="odd") + base
    return tt[::q], yy[::q], dt * q


def _dominant(tau, y, fmin):
    """Dominant frequency (Hz) above fmin of a record without its quadratic trend (zero-padded FFT peak)."""
    x = y - np.polyval(np.polyfit(tau, y, 2), tau)
    n = 8 * x.size
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size), n))
    freq = np.fft.rfftfreq(n, tau[1] - tau[0])
    spec[freq < fmin] = 0.0
    return float(freq[int(np.argmax(spec))])


# ---------------------------------------------------------------------------------- the model
def _design(tau, p, lines):
    """Columns of the linear problem at the nonlinear parameters p = (σ_1, f_1, σ_2, f_2, ...)."""
    cols = [np.ones_like(tau), tau, tau**2]
    for s, f in zip(p[0::2], p[1::2]):
        env = np.exp(np.clip(s * tau, -50.0, 50.0))
        w = 2 * np.pi * f
        cols += [env * np.cos(w * tau), env * np.sin(w * tau)]
    for F in lines:
        cols += [np.cos(2 * np.pi * F * tau), np.sin(2 * np.pi * F * tau)]
    return np.column_stack(cols)


def _project(tau, y, p, lines):
    A = _design(tau, p, lines)
    scale = np.abs(A).max(axis=0)
    scale[scale == 0] = 1.0
    coef = np.linalg.lstsq(A / scale, y, rcond=None)[0] / scale
    return A, coef


def _pencil(tau, y, order: int):
    """Poles s = σ + 2πi f (1/s) of the matrix pencil of order ``order`` of the detrended record."""
    x = y - np.polyval(np.polyfit(tau, y, 2), tau)
    n = x.size
    L = n // 3
    H = np.lib.stride_tricks.sliding_window_view(x, L + 1)
    _, _, vh = np.linalg.svd(H, full_matrices=False)
    V = vh[:order].T
    z = np.linalg.eigvals(np.linalg.pinv(V[:-1]) @ V[1:])
    z = z[np.abs(z) > 0]
    return np.log(z) / (tau[1] - tau[0])


def _refine(tau, y, start, lines, band):
    """Trust-region least squares on the projected residual from ``start``, σ within ±SIGMA_MAX and f
    within ``band``; (result with the Jacobian of the residual in the record's units, design, coef)."""
    from scipy.optimize import least_squares
    lo, hi = band
    p0 = np.asarray(start, float)
    p0[1::2] = np.clip(p0[1::2], lo * (1 + 1e-9), hi * (1 - 1e-9))
    p0[0::2] = np.clip(p0[0::2], -0.99 * SIGMA_MAX, 0.99 * SIGMA_MAX)
    bounds = (np.ravel([[-SIGMA_MAX, lo]] * (p0.size // 2)), np.ravel([[SIGMA_MAX, hi]] * (p0.size // 2)))

    scale = float(np.std(y)) or 1.0   # residuals of order one: the tolerances are relative to the record

    def residual(p):
        A, coef = _project(tau, y, p, lines)
        return (A @ coef - y) / scale

    res = least_squares(residual, p0, method="trf", bounds=bounds, x_scale=1.0, xtol=1e-12, ftol=1e-12,
                        gtol=1e-12)
    res.jac = res.jac * scale
    A, coef = _project(tau, y, res.x, lines)
    return res, A, coef


def _noise_factor(resid, dt, freqs) -> float:
    """max over ``freqs`` of the residual's spectral density there over its mean (Welch; white noise: ≈ 1)."""
    from scipy.signal import welch
    nper = min(resid.size, max(64, resid.size // 4))
    fr, psd = welch(resid, fs=1.0 / dt, nperseg=nper)
    mean = float(np.mean(psd))
    if mean <= 0:
        return 1.0
    vals = []
    for f in freqs:
        near = (fr >= (1 - BAND) * f) & (fr <= (1 + BAND) * f)
        vals.append(float(np.mean(psd[near])) / mean if near.any() else float(np.interp(f, fr, psd)) / mean)
    return max(1.0, max(vals))


def _fit(tau, y, start, lines, band):
    """One fit from ``start``: dict with p, coef, rss, cov (of p, white-noise scale), model."""
    res, A, coef = _refine(tau, y, start, lines, band)
    model = A @ coef
    r = model - y
    dof = max(tau.size - A.shape[1] - res.x.size, 1)
    s2 = float(r @ r) / dof
    J = res.jac
    try:
        cov = s2 * np.linalg.inv(J.T @ J)
    except np.linalg.LinAlgError:
        cov = np.full((res.x.size, res.x.size), np.inf)
    return {"p": res.x, "coef": coef, "rss": float(r @ r), "cov": cov, "model": model, "resid": -r,
            "nparam": A.shape[1] + res.x.size}


# ---------------------------------------------------------------------------------- the estimate
def estimate(t, y, t0: float | None = None, t1: float | None = None, lines=(), f_guess: float | None = None,
             fmin: float = 20.0, max_modes: int = MAX_MODES) -> GrowthRate:
    """The growth rate of the record y(t) (m, s) over [t0, t1] (s) (module docstring).

    Args:
        t, y: the record (s, m); resampled to its median step if not uniform.
        t0, t1: the window (default: the whole record). lines: frequencies (Hz) of steady lines to fit
            beside the vibrations (a stated imperfection's ν f_r; none for a round roll).
        f_guess: the vibration's frequency (Hz; default the dominant one above ``fmin``).
        max_modes: fit at most this many damped vibrations (1 or 2).
    Raises:
        ValueError: fewer than 0.02 s or 64 samples in the window.
    """
    t = np.asarray(t, float)
    t0 = float(t[0]) if t0 is None else float(t0)
    t1 = float(t[-1]) if t1 is None else float(t1)
    if t1 - t0 < 0.02 or np.count_nonzero((t >= t0) & (t <= t1)) < 64:
        raise ValueError(f"fewer than 0.02 s or 64 samples of record in [{t0:g}, {t1:g}] s")
    sel = (t >= t0) & (t <= t1)
    f0 = _dominant(t[sel] - t0, np.asarray(y, float)[sel], fmin) if f_guess is None else float(f_guess)
    tau, yy, dt = _prepare(t, y, t0, t1, f0)
    lines = tuple(float(F) for F in lines)
    band = ((1 - BAND) * f0, (1 + BAND) * f0)

    poles = _pencil(tau, yy, 2 * (max_modes + len(lines)) + 8)
    cand = [s for s in poles if band[0] <= s.imag / (2 * np.pi) <= band[1] and abs(s.real) < 40.0]
    if not cand:
        cand = [complex(0.0, 2 * np.pi * f0)]
    # rank the pencil's poles by their amplitude in a joint linear fit
    p_all = np.ravel([[s.real, s.imag / (2 * np.pi)] for s in cand])
    _, coef = _project(tau, yy, p_all, lines)
    amp = [math.hypot(coef[3 + 2 * k], coef[4 + 2 * k]) for k in range(len(cand))]
    order = np.argsort(amp)[::-1]

    fits = []
    for K in range(1, max_modes + 1):
        starts = [cand[i] for i in order[:K]]
        if len(starts) < K:  # a second start beside the first, 1/T above it
            starts.append(starts[0] + 2j * np.pi / (tau[-1] + dt))
        fit = _fit(tau, yy, np.ravel([[s.real, s.imag / (2 * np.pi)] for s in starts]), lines, band)
        fit["K"] = K
        if K == 1:
            # the effective number of independent samples, from the residual's correlation
            n_eff = tau.size / max(_correlation_time(fit["resid"]), 1.0)
        elif not (_modes_significant(fit, tau, dt, lines) and _modes_determined(fit, dt)):
            continue
        fit["bic"] = n_eff * math.log(fit["rss"] / tau.size) + fit["nparam"] * math.log(n_eff)
        fits.append(fit)
    best = min(fits, key=lambda f: f["bic"])
    return _summarise(best, tau, yy, dt, t0, t1, lines)


def estimate_modes(t, y, freqs, t0: float | None = None, t1: float | None = None) -> list[GrowthRate]:
    """One :func:`estimate` per vibration of a record that rings at the separated frequencies ``freqs`` (Hz; the
    pair's two coupled modes), sorted by frequency: all are fitted at once
    (:func:`fenics_barring.analysis.free_modes.fit_free_modes`, over [t0, t1] s), then each one's rate is
    estimated from its fitted frequency on y(t) (m) less the other fitted vibrations.

    Raises:
        ValueError: as :func:`estimate`, or too few samples for the joint fit.
    """
    from fenics_barring.analysis.free_modes import fit_free_modes
    t, y = np.asarray(t, float), np.asarray(y, float)
    t0 = float(t[0]) if t0 is None else float(t0)
    t1 = float(t[-1]) if t1 is None else float(t1)
    joint = fit_free_modes(t, y, freqs, t0, t1)
    tau = t - t0
    parts = [m.amplitude * np.exp(np.clip(m.sigma * tau, -50.0, 50.0)) * np.cos(2 * np.pi * m.f * tau + m.phase)
             for m in joint.modes]
    total = np.sum(parts, axis=0)
    sel = (t >= t0) & (t <= t1)

    def variance(x):
        return float(np.sum((x[sel] - x[sel].mean()) ** 2))

    out = []
    for m, part in zip(joint.modes, parts):
        own = y - (total - part)
        e = estimate(t, own, t0, t1, f_guess=m.f)
        r2 = 1.0 - (1.0 - e.r2) * variance(own) / variance(y)   # the residual over the pair's record
        reason = _reason(r2, e.sigma_err)
        out.append(dataclasses.replace(e, r2=float(r2), determined=not reason, reason=reason))
    return out


def _modes_significant(fit, tau, dt, lines) -> bool:
    """Whether every fitted vibration stands out of the noise and is part of the vibration: its part of the
    record has at least MODE_SNR2 times the noise variance (s², scaled by the noise factor at its frequency)
    per sample, and at least MODE_SHARE_MIN of the fitted vibrations' energy over the window."""
    p, coef = fit["p"], fit["coef"]
    dof = max(tau.size - fit["nparam"], 1)
    s2 = fit["rss"] / dof
    A = _design(tau, p, lines)
    energies = []
    for k in range(p.size // 2):
        part = A[:, 3 + 2 * k:5 + 2 * k] @ coef[3 + 2 * k:5 + 2 * k]
        q = _noise_factor(fit["resid"], dt, [p[2 * k + 1]])
        if float(part @ part) < MODE_SNR2 * s2 * q * 2:
            return False
        energies.append(float(part @ part))
    return min(energies) >= MODE_SHARE_MIN * sum(energies)


def _modes_determined(fit, dt) -> bool:
    """Whether the record tells every fitted vibration's rate: its standard error at most SIGMA_ERR_MAX or
    MODE_SIGMA_REL of the rate itself (a fast decay known to be fast). A vibration of a fraction of a per cent
    of the record whose rate is unknown to its own size is the fit absorbing the model's small misfit, not a
    root (the paper cover's clean records: +6.9 ± 3.7 1/s at 0.2 % of the amplitude)."""
    p = fit["p"]
    return all(err <= max(SIGMA_ERR_MAX, MODE_SIGMA_REL * abs(p[2 * k]))
               for k, (err, _) in enumerate(_mode_errors(fit, dt)))


def _mode_errors(fit, dt) -> list:
    """(σ_k's, f_k's) standard errors (1/s, Hz) of each fitted vibration: the fit's covariance scaled by the
    residual's spectral density at the fitted frequencies over its mean (:func:`_noise_factor`)."""
    p, cov = fit["p"], fit["cov"]
    q = _noise_factor(fit["resid"], dt, p[1::2])
    return [(math.sqrt(max(cov[2 * k, 2 * k] * q, 0.0)), math.sqrt(max(cov[2 * k + 1, 2 * k + 1] * q, 0.0)))
            for k in range(p.size // 2)]


def _correlation_time(resid) -> float:
    """Integrated autocorrelation time of the residual (samples): 1 + 2 Σ ρ_k up to the first ρ_k < 0."""
    r = resid - resid.mean()
    n = r.size
    spec = np.fft.rfft(r, 2 * n)
    ac = np.fft.irfft(spec * np.conj(spec))[:n]
    if ac[0] <= 0:
        return 1.0
    rho = ac / ac[0]
    neg = np.flatnonzero(rho < 0)
    m = int(neg[0]) if neg.size else n
    return float(1.0 + 2.0 * np.sum(rho[1:m]))


def _reason(r2: float, sigma_err: float) -> str:
    """Why a fit of R² ``r2`` whose largest rate has the standard error ``sigma_err`` (1/s) does not determine σ
    ('' when it does)."""
    if not (math.isfinite(r2) and r2 >= R2_MIN):
        return f"the fit does not hold (R² = {r2:.3g} < {R2_MIN:g})"
    if not (math.isfinite(sigma_err) and sigma_err <= SIGMA_ERR_MAX):
        return f"σ's standard error {sigma_err:.3g} 1/s exceeds {SIGMA_ERR_MAX:g} 1/s"
    return ""


def _summarise(fit, tau, y, dt, t0, t1, lines) -> GrowthRate:
    p, cov, coef = fit["p"], fit["cov"], fit["coef"]
    sst = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - fit["rss"] / sst if sst > 0 else 1.0
    q = _noise_factor(fit["resid"], dt, p[1::2])
    modes = [Mode(sigma=float(p[2 * k]), sigma_err=float(s_err), f=float(p[2 * k + 1]), f_err=float(f_err),
                  amplitude=float(math.hypot(coef[3 + 2 * k], coef[4 + 2 * k])))
             for k, (s_err, f_err) in enumerate(_mode_errors(fit, dt))]
    modes.sort(key=lambda m: -m.amplitude)
    top = max(modes, key=lambda m: m.sigma)
    reason = _reason(r2, top.sigma_err)
    return GrowthRate(sigma=top.sigma, sigma_err=top.sigma_err, f=top.f, modes=tuple(modes), r2=float(r2),
                      noise_factor=float(q), determined=not reason, reason=reason, t0=t0, t1=t1, lines=lines)
