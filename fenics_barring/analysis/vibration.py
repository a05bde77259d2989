"""The core's vibration in a run's time series (SI units): the settled loaded window and its
figures, the amplitude envelope and the amplitude at given times (paper Fig. 9), and the fits of
growth (exponential and linear, Figs. 3 and 6) and of a free vibration beside a steady forced
harmonic, with the R² threshold :data:`FIT_R2_MIN` below which a fit is not shown.

The amplitude of a vibration is its semi-amplitude A of y = y_static + A sin(2π f t)
(half the peak-to-peak value), in m.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from fenics_barring.analysis.spectra import _uniform, dominant_frequency, rotation_frequency


def settled_window(case) -> tuple[float, float] | None:
    """(t_a, t_b) of the settled constant-load phase, or None if the case has none.

    t_b is the end time or the contact-removal time; the first quarter after the load
    ramp is left out so that the ramp's transient has decayed. A case with a kick after
    the ramp (``load.kick_impulse``, ``load.kick_time``) starts the window at the kick:
    its free response gives the nipped eigenfrequency.
    """
    ld = case.load
    t_ramp = ld.ramp_time
    t_b = case.end_time
    if case.contact.removal_time is not None:
        t_b = min(t_b, case.contact.removal_time)
    if not case.contact.enabled or ld.force <= 0 or t_b <= 1.1 * t_ramp:
        return None
    if ld.kick_impulse > 0 and t_ramp <= ld.kick_time < t_b:
        return ld.kick_time, t_b
    return t_ramp + 0.25 * (t_b - t_ramp), t_b


def settled_load_summary(cols: dict, case) -> dict:
    """static_displacement_um, nip_half_width_mm and vertical_frequency_hz over the settled window.

    The static displacement is the mean downward core displacement (µm), the nip half-width
    the mean half-extent of the nodes in contact (mm), and the vertical frequency the
    dominant frequency of the core displacement in the window (FFT, Hz), given when the
    window holds at least 0.02 s.
    """
    win = settled_window(case)
    if win is None or cols["t"].size == 0:
        return {}
    sel = (cols["t"] >= win[0]) & (cols["t"] <= win[1])
    if sel.sum() < 8:
        return {}
    out = {"settled_window_s": [float(win[0]), float(win[1])],
           "static_displacement_um": float(-1e6 * np.mean(cols["y"][sel])),
           "nip_half_width_mm": float(1e3 * np.mean(cols["nip_half_width"][sel]))}
    if cols["t"][sel][-1] - cols["t"][sel][0] >= 0.02:
        out["vertical_frequency_hz"] = dominant_frequency(cols["t"][sel], cols["y"][sel], fmin=20.0)
    return out


def _remove_slow(y: np.ndarray, dt: float, f0: float) -> np.ndarray:
    """y minus its centred moving average over one period of f0 (Hz): removes offsets and slow trends.

    The boxcar is exactly one period wide (fractional end taps: the overlap of each
    sample's cell with [-T/2, T/2]), so it nulls the f0 component and its harmonics, and
    it reproduces a linear trend exactly.
    """
    from scipy.ndimage import convolve1d
    width = 1.0 / (f0 * dt)  # samples per period
    half = 0.5 * width
    k = np.arange(-int(np.ceil(half)), int(np.ceil(half)) + 1)
    kernel = np.clip(np.minimum(k + 0.5, half) - np.maximum(k - 0.5, -half), 0.0, None) / width
    return y - convolve1d(y, kernel, mode="nearest")


def amplitude_envelope(t: np.ndarray, y: np.ndarray, window: float | None = None, f0: float | None = None,
                       periods: float = 4.0, hop: float = 0.5, method: str = "window"):
    """Vibration amplitude (m) of the core displacement ``y`` (m) as a function of time.

    The amplitude is the semi-amplitude of the oscillation about its slowly varying mean
    (static deflection, load ramp): for y = y_s(t) + A(t) sin(2π f t) it returns A. The
    slow part is removed first by subtracting the centred moving average over one period
    of ``f0`` (Hz; default: the dominant frequency above 20 Hz, :func:`dominant_frequency`).

    Methods:
        ``"window"`` (default): half the peak-to-peak value in sliding windows of length
        ``window`` (s) (default ``periods`` periods of ``f0``) advanced by ``hop`` × window;
        returns the window centres. For a growing signal the value is the mean of the
        amplitudes at the two extremes in the window, which lie up to half a window
        after the centre (a constant offset: fitted growth rates are unaffected).
        ``"hilbert"``: |analytic signal| (scipy.signal.hilbert) of the same fast part,
        returned at every sample. Suited to a single narrow-band component.
    Windows within half a period of the record's ends (edge effects of the moving
    average; for ``"hilbert"`` ``window``/2) are left out.

    Args:
        t: times, s (resampled linearly if not uniform). y: displacement, m.
    Returns:
        (t_env [s], amplitude [m]) 1-D arrays.
    """
    t, y, dt = _uniform(t, y)
    if f0 is None:
        f0 = dominant_frequency(t, y, fmin=20.0)
    if window is None:
        window = periods / f0
    n = int(round(window / dt)) + 1
    edge = int(round(0.5 / (f0 * dt))) + 1
    if n < 3 or n + 2 * edge > t.size:
        raise ValueError(f"envelope window {window:.4g} s does not fit {t.size} samples of {dt:.3g} s")
    fast = _remove_slow(y, dt, f0)
    if method == "window":
        step = max(1, int(round(hop * (n - 1))))
        rows = np.lib.stride_tricks.sliding_window_view(fast[edge:t.size - edge], n)[::step]
        amp = 0.5 * (rows.max(axis=1) - rows.min(axis=1))
        tc = t[edge] + (np.arange(amp.size) * step + 0.5 * (n - 1)) * dt
        return tc, amp
    if method == "hilbert":
        from scipy.signal import hilbert
        env = np.abs(hilbert(fast))
        trim = max(edge, (n - 1) // 2)
        sel = slice(trim, t.size - trim)
        return t[sel], env[sel]
    raise ValueError(f"method = {method!r} must be 'window' or 'hilbert'")


def amplitude_at(t: np.ndarray, y: np.ndarray, times, window: float | None = None, f0: float | None = None,
                 periods: float = 4.0, f0_span: float = 0.2, fmin: float = 20.0) -> np.ndarray:
    """Vibration semi-amplitude (m) of ``y`` (m) in a window centred on each of ``times`` (s).

    Same definition as :func:`amplitude_envelope` (``"window"``): half the peak-to-peak of
    y minus its one-period moving average, over ``window`` s (default ``periods`` periods
    of ``f0`` Hz). Without ``f0`` it is estimated at each time as the dominant frequency
    above ``fmin`` (Hz) of the ``f0_span`` s of signal centred there, so that a load ramp
    or the contact removal elsewhere in the record does not matter. NaN where the window
    (plus half a period) is not inside the record. This is the Fig. 9 amplitude (paper:
    at t = 12 s and 15 s).
    """
    t, y, dt = _uniform(t, y)
    times = np.atleast_1d(np.asarray(times, float))
    out = np.full(times.shape, np.nan)
    for i, tc in enumerate(times):
        f = f0
        if f is None:
            near = (t >= tc - 0.5 * f0_span) & (t <= tc + 0.5 * f0_span)
            if near.sum() < 8:
                continue
            f = dominant_frequency(t[near], y[near], fmin=fmin)
        w = periods / f if window is None else window
        pad = 1.0 / f
        a, b = tc - 0.5 * w, tc + 0.5 * w
        if a - 0.5 * pad < t[0] - 1e-9 or b + 0.5 * pad > t[-1] + 1e-9:
            continue
        ext = (t >= a - pad) & (t <= b + pad)
        fast = _remove_slow(y[ext], dt, f)
        inner = (t[ext] >= a) & (t[ext] <= b)
        if inner.sum() < 3:
            continue
        out[i] = 0.5 * (fast[inner].max() - fast[inner].min())
    return out


#: A fitted rate or line is shown (drawn in a figure, printed on it) only when the fit's coefficient
#: of determination R² is at least this; below it the figure says that the model does not fit.
FIT_R2_MIN = 0.9


def fits(r2: float) -> bool:
    """Whether a fit with coefficient of determination ``r2`` is good enough to show (R² ≥ :data:`FIT_R2_MIN`)."""
    return bool(np.isfinite(r2) and r2 >= FIT_R2_MIN)


@dataclass(frozen=True)
class FreeForcedFit:
    """y(t) ≈ c0 + c1 τ + A e^{στ} cos(2π f τ + φ) + B cos(2π f_F τ + φ_F), τ = t - t0, over [t0, t1] (s).

    Attributes:
        sigma: growth rate σ of the free vibration (1/s; negative: damped). f: its frequency (Hz).
        free_amplitude: A (m) at t0. forced_frequency: f_F (Hz, given). forced_amplitude: B (m),
        the steady harmonic. r2: coefficient of determination of the fit. t0, t1: the window (s).
        offset: c0 (m). trend: c1 (m/s). free_phase: φ, forced_phase: φ_F (rad).
    """

    sigma: float
    f: float
    free_amplitude: float
    forced_frequency: float
    forced_amplitude: float
    r2: float
    t0: float
    t1: float
    offset: float
    trend: float
    free_phase: float
    forced_phase: float

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)

    def free(self, t) -> np.ndarray:
        """The fitted free vibration A e^{στ} cos(2π f τ + φ) (m) at the times ``t`` (s)."""
        tau = np.asarray(t, float) - self.t0
        return self.free_amplitude * np.exp(self.sigma * tau) * np.cos(2 * np.pi * self.f * tau + self.free_phase)

    def forced(self, t) -> np.ndarray:
        """The fitted steady harmonic B cos(2π f_F τ + φ_F) (m) at the times ``t`` (s)."""
        tau = np.asarray(t, float) - self.t0
        return self.forced_amplitude * np.cos(2 * np.pi * self.forced_frequency * tau + self.forced_phase)

    def model(self, t) -> np.ndarray:
        """The whole fitted y (m) at the times ``t`` (s)."""
        tau = np.asarray(t, float) - self.t0
        return self.offset + self.trend * tau + self.free(t) + self.forced(t)


def variable_projection(design, yy):
    """The closures of a variable-projection fit of ``yy`` by ``design(p) @ coef``, linear in coef:
    ``solve(p)`` → (A, coef), the column-scaled least squares at the nonlinear parameters p, and
    ``residual(p)``, the misfit relative to max |yy| (for ``scipy.optimize.least_squares``)."""
    def solve(p):
        A = design(p)
        scale = np.abs(A).max(axis=0)
        coef = np.linalg.lstsq(A / scale, yy, rcond=None)[0] / scale
        return A, coef

    def residual(p):
        A, coef = solve(p)
        return (A @ coef - yy) / (np.abs(yy).max() + 1e-300)

    return solve, residual


def fit_free_and_forced(t: np.ndarray, y: np.ndarray, forced_frequency: float, t0: float | None = None,
                        t1: float | None = None, f_guess: float | None = None) -> FreeForcedFit:
    """Fit a free vibration of unknown σ and f plus a steady harmonic at ``forced_frequency`` (Hz).

    Variable projection: for each (σ, f) the offset, trend and the two harmonics' cosine and
    sine amplitudes are a linear least-squares problem; (σ, f) are found by
    scipy.optimize.least_squares from f_guess (default: the dominant frequency above 20 Hz)
    and σ = 0. The two frequencies need not be far apart: a free vibration that decays over the
    window is told from a steady one by its envelope, so a window of a few 1/|σ| separates them
    when f ≈ f_F (the resonance). y in m, t in s (resampled if not uniform).
    """
    from scipy.optimize import least_squares
    t, y, _ = _uniform(t, y)
    t0 = t[0] if t0 is None else t0
    t1 = t[-1] if t1 is None else t1
    sel = (t >= t0) & (t <= t1)
    tt, yy = t[sel] - t0, y[sel]
    wF = 2 * np.pi * forced_frequency

    def design(p):
        sigma, f = p
        env = np.exp(np.clip(sigma * tt, -50.0, 50.0))   # finite while the search tries a far-off σ
        w = 2 * np.pi * f
        return np.column_stack([np.ones_like(tt), tt, env * np.cos(w * tt), env * np.sin(w * tt),
                                np.cos(wF * tt), np.sin(wF * tt)])

    solve, residual = variable_projection(design, yy)

    f0 = dominant_frequency(tt, yy, fmin=20.0) if f_guess is None else f_guess
    best = min((least_squares(residual, [s0, f0], x_scale=[1.0, 1.0], method="lm") for s0 in (-2.0, 0.0, 2.0)),
               key=lambda r: float(r.cost))
    A, coef = solve(best.x)
    model = A @ coef
    # c cos(wτ) + d sin(wτ) = hypot(c, d) cos(wτ + φ) with φ = -atan2(d, c)
    return FreeForcedFit(sigma=float(best.x[0]), f=float(best.x[1]), free_amplitude=float(np.hypot(coef[2], coef[3])),
                         forced_frequency=float(forced_frequency), forced_amplitude=float(np.hypot(coef[4], coef[5])),
                         r2=_r2(yy, model), t0=float(t0), t1=float(t1), offset=float(coef[0]), trend=float(coef[1]),
                         free_phase=float(-np.arctan2(coef[3], coef[2])),
                         forced_phase=float(-np.arctan2(coef[5], coef[4])))


def free_vibration_fit(cols: dict, case, t0: float | None = None, t1: float | None = None) -> FreeForcedFit:
    """The growth rate σ (1/s) and frequency f (Hz) of a run's free vertical vibration.

    :func:`fit_free_and_forced` on the core displacement y over [t0, t1] (default t0: the
    start of :func:`settled_window` — the kick, or a quarter into the settled load — plus
    5 ms; default t1: the end of that window, the contact removal or the end of the run), with the
    steady harmonic at N f_r, f_r = ω/2π the rotation frequency at t1: N the order of the
    case's first stated cover harmonic (a seeded roll is forced at N f_r whatever its free
    frequency), else the integer nearest f / f_r for the dominant frequency f of the window (a
    round roll without imperfections has none).

    Raises:
        ValueError: the run has no settled window, fewer than 0.02 s in [t0, t1], or does
            not turn at t1.
    """
    win = settled_window(case)
    if t0 is None:
        if win is None:
            raise ValueError("the case has no settled loaded phase to fit")
        t0 = win[0] + 0.005
    t, y = np.asarray(cols["t"], float), np.asarray(cols["y"], float)
    if t1 is None:
        t1 = win[1] if win is not None else float(t[-1])
    sel = (t >= t0) & (t <= t1)
    if sel.sum() < 8 or t[sel][-1] - t[sel][0] < 0.02:
        raise ValueError(f"fewer than 0.02 s of record in [{t0:g}, {t1:g}] s")
    f_guess = dominant_frequency(t[sel], y[sel], fmin=20.0)
    f_r = float(rotation_frequency(np.interp(t[sel][-1], t, cols["omega"])))
    if f_r <= 0:
        raise ValueError("the roll does not turn at the end of the window: no rotation harmonic to fit")
    stated = [int(n) for n, a, _ in case.imperfection.cover_harmonics if a != 0.0]
    order = stated[0] if stated else max(round(f_guess / f_r), 1)
    return fit_free_and_forced(t, y, order * f_r, t0=t0, t1=t1, f_guess=f_guess)


@dataclass(frozen=True)
class GrowthFit:
    """Growth of a vibration amplitude over [t0, t1] (s), fitted two ways.

    Exponential A = A0 exp(σ (t - t0)): least squares on log A. ``sigma`` (1/s) with its
    standard error, ``a0_exp`` (m), ``r2_log`` (R² of the log-linear fit) and ``r2_exp``
    (R² of the fitted exponential against A itself).
    Linear A = A0 + r (t - t0): ``rate_linear`` (m/s) with standard error, ``a0_linear``
    (m) and ``r2_linear`` (R² against A). ``r2_exp`` and ``r2_linear`` are comparable:
    ``better`` names the model with the larger one. ``n`` is the number of points used.
    """

    t0: float
    t1: float
    n: int
    sigma: float
    sigma_stderr: float
    a0_exp: float
    r2_log: float
    r2_exp: float
    rate_linear: float
    rate_linear_stderr: float
    a0_linear: float
    r2_linear: float

    @property
    def better(self) -> str:
        return "exponential" if self.r2_exp > self.r2_linear else "linear"

    @property
    def doubling_time(self) -> float:
        """ln 2 / σ (s); inf when σ ≤ 0."""
        return float(np.log(2.0) / self.sigma) if self.sigma > 0 else float("inf")

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d.update(better=self.better, doubling_time=self.doubling_time)
        return d


def _line_fit(x, y):
    """Least-squares line y = a + b x: (a, b, stderr of b, R²)."""
    n = x.size
    xm, ym = x.mean(), y.mean()
    sxx = float(np.sum((x - xm) ** 2))
    b = float(np.sum((x - xm) * (y - ym)) / sxx)
    a = float(ym - b * xm)
    res = y - (a + b * x)
    sst = float(np.sum((y - ym) ** 2))
    r2 = 1.0 - float(np.sum(res**2)) / sst if sst > 0 else 1.0
    se = float(np.sqrt(np.sum(res**2) / (n - 2) / sxx)) if n > 2 else float("nan")
    return a, b, se, r2


def _r2(y, model):
    sst = float(np.sum((y - y.mean()) ** 2))
    return 1.0 - float(np.sum((y - model) ** 2)) / sst if sst > 0 else 1.0


def fit_growth(t: np.ndarray, amplitude: np.ndarray, t0: float | None = None, t1: float | None = None) -> GrowthFit:
    """Exponential rate σ (1/s) and linear rate (m/s) of an amplitude envelope over [t0, t1] (s).

    ``t``, ``amplitude``: envelope times (s) and values (m), e.g. from
    :func:`amplitude_envelope`. Non-positive amplitudes are left out of the log fit.
    See :class:`GrowthFit`. Paper Fig. 6: linear growth 7-17 s, then fast, then slower.
    """
    t = np.asarray(t, float)
    a = np.asarray(amplitude, float)
    t0 = float(t[0]) if t0 is None else float(t0)
    t1 = float(t[-1]) if t1 is None else float(t1)
    sel = (t >= t0) & (t <= t1) & np.isfinite(a)
    if sel.sum() < 3:
        raise ValueError(f"fit_growth needs at least 3 envelope points in [{t0:g}, {t1:g}] s")
    x, y = t[sel] - t0, a[sel]
    a0l, rl, sel_se, r2l = _line_fit(x, y)
    pos = y > 0
    if pos.sum() >= 3:
        la, sg, sg_se, r2log = _line_fit(x[pos], np.log(y[pos]))
        a0e = float(np.exp(la))
        r2e = _r2(y, a0e * np.exp(sg * x))
    else:
        sg = sg_se = a0e = r2log = r2e = float("nan")
    return GrowthFit(t0=t0, t1=t1, n=int(sel.sum()), sigma=sg, sigma_stderr=sg_se, a0_exp=a0e, r2_log=r2log,
                     r2_exp=r2e, rate_linear=rl, rate_linear_stderr=sel_se, a0_linear=a0l, r2_linear=r2l)
