"""The core's forced line: the vibration of y at N f_r (f_r = ω/2π), window by window, and its growth.

A roll whose cover carries an N-lobed pattern is forced at N f_r as the pattern passes the
nip. Whether barring develops shows in how that line's amplitude evolves at constant speed:
steady (a forced response), decaying, or growing (the pattern regenerating). In windows of
``window`` s every ``every`` s the core displacement is fitted by least squares as

    y(t) ≈ c0 + c1 (t - a) + A cos(2π f (t - a)) + B sin(2π f (t - a)),   t ∈ [a, a + window),

f = N ω̄/2π with ω̄ the window's mean speed (rad/s): the line's semi-amplitude is √(A² + B²)
(m). Beside it the window's mean y (m) and the half peak-to-peak of y at the window's centre
(:func:`fenics_barring.analysis.amplitude_at`, 4 periods of its dominant line). A free
vibration at f_n left in the record leaks into the line by about |sin(π Δf T)/(π Δf T)| of its
amplitude (Δf = N f_r - f_n, T the window): nothing for windows of whole beat periods 1/|Δf|,
at most 1/(π |Δf| T) otherwise; so fit after it has decayed, or in windows of whole beat periods.
The growth of the line over the windows (and that of the half peak-to-peak) is fitted
exponentially (σ, 1/s) and linearly (m/s) by :func:`fenics_barring.analysis.fit_growth`.

Over a short record, where the free vibration has not decayed, :func:`free_and_line` fits both at
once instead (:func:`fenics_barring.analysis.fit_free_and_forced`): the damped free vibration's σ
and f beside the steady line's amplitude, optionally after subtracting a reference run's record
(e.g. the same roll without the imperfection, whose mesh forces the line itself).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fenics_barring import analysis
from fenics_barring.errors import InputError


@dataclass(frozen=True)
class LineHistory:
    """The N f_r line of y over windows.

    Attributes:
        order: N, the order of the line (lobes of the pattern).
        window: window length (s).
        starts: window starts a (s), (n,).
        frequency: N f_r of each window (Hz), (n,).
        amplitude: semi-amplitude of the line in each window (m), (n,).
        mean: mean core displacement of each window (m), (n,).
        half_peak_to_peak: half the peak-to-peak of y at the window centres (m), (n,), NaN where not in the record.
        growth: :class:`fenics_barring.analysis.GrowthFit` of ``amplitude`` against the window centres.
        half_growth: the same of ``half_peak_to_peak``.
    """

    order: int
    window: float
    starts: np.ndarray
    frequency: np.ndarray
    amplitude: np.ndarray
    mean: np.ndarray
    half_peak_to_peak: np.ndarray
    growth: analysis.GrowthFit
    half_growth: analysis.GrowthFit

    @property
    def centres(self) -> np.ndarray:
        """Window centres (s)."""
        return self.starts + 0.5 * self.window


def _check_order(order: int) -> None:
    if order < 1:
        raise InputError(f"order = {order} must be a positive integer (the lobes of the pattern)")


def line_in_window(t: np.ndarray, y: np.ndarray, f: float, start: float, window: float) -> tuple[float, float]:
    """(semi-amplitude of the line at ``f`` Hz, mean of ``y``) (m) over [start, start + window) s (module docstring)."""
    sel = (t >= start) & (t < start + window)
    s = t[sel] - start
    basis = np.column_stack([np.ones_like(s), s, np.cos(2 * np.pi * f * s), np.sin(2 * np.pi * f * s)])
    c = np.linalg.lstsq(basis, y[sel], rcond=None)[0]
    return float(np.hypot(c[2], c[3])), float(y[sel].mean())


def line_history(t: np.ndarray, y: np.ndarray, omega: np.ndarray, order: int = 9, t0: float | None = None,
                 t1: float | None = None, window: float = 0.25, every: float = 0.5) -> LineHistory:
    """The order-``order`` line of ``y`` (m) in windows of ``window`` s starting every ``every`` s from t0 to t1.

    ``t`` (s), ``y`` (m) and ``omega`` (rad/s) are the run's time series; t0, t1 default to the
    record's first time and its last time less a window. Only windows that end inside the record
    are used. Raises InputError (naming the bound) if fewer than three windows fit.
    """
    t, y, omega = (np.asarray(a, float) for a in (t, y, omega))
    _check_order(order)
    if not (window > 0 and every > 0):
        raise InputError(f"window = {window:g} s and every = {every:g} s must be positive")
    first = float(t[0]) if t0 is None else float(t0)
    last = float(t[-1]) - window if t1 is None else float(t1)
    starts = np.arange(first, last + 1e-9, every)
    starts = starts[(starts >= t[0]) & (starts + window <= t[-1] + 1e-12)]
    if starts.size < 3:
        raise InputError(f"from t0 = {first:g} s to t1 = {last:g} s only {starts.size} window(s) of {window:g} s "
                         f"every {every:g} s fit in the record [{t[0]:g}, {t[-1]:g}] s; at least 3 are needed")
    freq = np.array([order * omega[(t >= a) & (t < a + window)].mean() / (2 * np.pi) for a in starts])
    fits = np.array([line_in_window(t, y, f, a, window) for a, f in zip(starts, freq)])
    centres = starts + 0.5 * window
    half = analysis.amplitude_at(t, y, centres)
    if np.isfinite(half).sum() < 3:
        raise InputError(f"the half peak-to-peak of y (4 periods about each window centre) lies in the record at "
                         f"{int(np.isfinite(half).sum())} of the {starts.size} window centres; at least 3 are needed "
                         f"(move t0 = {first:g} s and t1 = {last:g} s inside the record)")
    return LineHistory(order=int(order), window=float(window), starts=starts, frequency=freq, amplitude=fits[:, 0],
                       mean=fits[:, 1], half_peak_to_peak=half, growth=analysis.fit_growth(centres, fits[:, 0]),
                       half_growth=analysis.fit_growth(centres, half))


def report(history: LineHistory) -> list[str]:
    """The history as text: one line per window, then each growth rate with its standard error and R², or,
    below :data:`fenics_barring.analysis.FIT_R2_MIN`, that it does not fit (the values are in ``history``)."""
    h = history
    lines = [f"{a:8.3f}-{a + h.window:.3f} s  {h.order} f_r = {f:7.2f} Hz  line {amp * 1e6:8.4f} µm  "
             f"mean y {m * 1e6:10.4f} µm  half peak-to-peak {p * 1e6:8.4f} µm"
             for a, f, amp, m, p in zip(h.starts, h.frequency, h.amplitude, h.mean, h.half_peak_to_peak)]
    for what, g in ((f"{h.order} f_r line", h.growth), ("half peak-to-peak", h.half_growth)):
        exp = (f"σ = {g.sigma:+.4f} ± {g.sigma_stderr:.4f} 1/s (R² {g.r2_exp:.3f})" if analysis.fits(g.r2_exp)
               else f"no exponential growth or decay fits (R² {g.r2_exp:.3f} < {analysis.FIT_R2_MIN:g})")
        lin = (f"linear {g.rate_linear * 1e6:+.4f} ± {g.rate_linear_stderr * 1e6:.4f} µm/s (R² {g.r2_linear:.3f})"
               if analysis.fits(g.r2_linear)
               else f"no linear trend fits (R² {g.r2_linear:.3f} < {analysis.FIT_R2_MIN:g})")
        lines.append(f"{what} over {g.n} windows: {exp}; {lin}")
    return lines


def free_and_line(t: np.ndarray, y: np.ndarray, omega: np.ndarray, order: int = 9, t0: float | None = None,
                  t1: float | None = None, reference: tuple | None = None) -> analysis.FreeForcedFit:
    """``y`` (m) over [t0, t1] s as a damped free vibration plus the steady order-``order`` line (module docstring).

    The line's frequency is N ω̄/2π with ω̄ the window's mean speed (rad/s); t0, t1 default to the
    record's ends. ``reference``: (t, y) of another run, interpolated onto ``t`` and subtracted first.
    Raises InputError (naming the bound) if the window holds fewer than 100 samples.
    """
    t, y, omega = (np.asarray(a, float) for a in (t, y, omega))
    _check_order(order)
    first = float(t[0]) if t0 is None else float(t0)
    last = float(t[-1]) if t1 is None else float(t1)
    sel = (t >= first) & (t <= last)
    if sel.sum() < 100:
        raise InputError(f"from t0 = {first:g} s to t1 = {last:g} s the record [{t[0]:g}, {t[-1]:g}] s holds "
                         f"{int(sel.sum())} samples; at least 100 are needed")
    if reference is not None:
        y = y - np.interp(t, *(np.asarray(a, float) for a in reference))
    f_line = order * omega[sel].mean() / (2 * np.pi)
    return analysis.fit_free_and_forced(t, y, f_line, t0=first, t1=last)


def report_free(fit: analysis.FreeForcedFit, order: int) -> list[str]:
    """The fit of :func:`free_and_line` as text, or, below :data:`fenics_barring.analysis.FIT_R2_MIN`, that it
    does not fit (the values are in ``fit``)."""
    window = f"{fit.t0:.3f}-{fit.t1:.3f} s"
    if not analysis.fits(fit.r2):
        return [f"{window}: a damped free vibration plus a steady {order} f_r line does not fit "
                f"(R² {fit.r2:.3f} < {analysis.FIT_R2_MIN:g})"]
    return [f"{window}: free vibration σ = {fit.sigma:+.3f} 1/s at f = {fit.f:.2f} Hz "
            f"({fit.free_amplitude * 1e6:.4f} µm at {fit.t0:.3f} s); steady {order} f_r line "
            f"{fit.forced_amplitude * 1e6:.4f} µm at {fit.forced_frequency:.2f} Hz "
            f"({order} f_r − f = {fit.forced_frequency - fit.f:+.2f} Hz); R² {fit.r2:.4f}"]
