"""Figures of a run's time series: the core displacement and its amplitude with the fits that
fit (paper Figs. 3 and 6), the waterfall of short-time spectra (Fig. 4) and the energy balance
(Fig. 5)."""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

from fenics_barring import analysis
from fenics_barring.plots.common import FORMATS, _contact_window, _minmax, pyplot, _save

log = logging.getLogger("fenics_barring")


def plot_displacement(cols, case, out_dir, formats=FORMATS, fit=None, info=None) -> list[Path]:
    """Core displacement (µm) and ω (rad/s) vs time; the amplitude envelope with the fits that fit (Figs. 3, 6).

    With a covered mating roll (a ``y_mating`` column) its core's displacement is drawn beside the upper core's; the
    envelope and its fits are the upper core's. When the contact is removed before the end of the run, a second
    panel shows the nipped phase (after the load ramp, up to the removal) on its own scale: the core's drop onto
    its spring (≈ 1 mm) would otherwise flatten the µm vibration of the top panel.

    On the envelope: its exponential and linear growth fits over ``fit`` = (t0, t1) s (default
    the settled nipped window if ω is constant there, else none), and over that window the fit
    of a damped free vibration beside a steady N f_r line
    (:func:`fenics_barring.analysis.free_vibration_fit`: the steady line's amplitude, the free
    vibration's frequency and σ). Each is drawn only if its R² reaches
    :data:`fenics_barring.analysis.FIT_R2_MIN`; otherwise the legend says that it does not fit.
    """
    plt = pyplot()
    t, y = cols["t"], cols["y"]
    removal = case.contact.removal_time if case is not None else None
    zoom = removal is not None and removal < t[-1]
    ratios = [3, 2, 2] if zoom else [3, 2]
    fig, axes = plt.subplots(len(ratios), 1, figsize=(9, 1.4 * sum(ratios)), sharex=True,
                             gridspec_kw={"height_ratios": ratios})
    ax, ax2 = axes[0], axes[-1]
    ax.plot(*_minmax(t, 1e6 * y), lw=0.5, color="C0", label="upper roll's core")
    ax.set_ylabel("core vertical displacement (µm)")
    ax.grid(alpha=0.3)
    if "y_mating" in cols:   # a covered mating roll: its core's motion beside the upper one's
        ax.plot(*_minmax(t, 1e6 * cols["y_mating"]), lw=0.5, color="C2", label="mating roll's core")
        ax.legend(fontsize=8, loc="lower right")
    if zoom:
        t_a, t_b = _contact_window(case, cols)
        sel = (t >= t_a) & (t < t_b)
        axz = axes[1]
        axz.plot(*_minmax(t[sel], 1e6 * y[sel]), lw=0.5, color="C0")
        axz.set_ylabel("nipped phase (µm)")
        axz.grid(alpha=0.3)
        ax.axvline(removal, color="k", lw=0.8, ls=":")
        axz.axvline(removal, color="k", lw=0.8, ls=":", label=f"contact removed at {removal:g} s")
        axz.legend(fontsize=8, loc="best")
    if "omega" in cols:
        axw = ax.twinx()
        axw.plot(*_minmax(t, cols["omega"]), color="C3", lw=1.2)
        axw.set_ylabel("ω (rad/s)", color="C3")
        axw.tick_params(axis="y", colors="C3")
    title = "Core displacement" + (f" — {case.name}" if case is not None else "")
    ax.set_title(title)
    f0 = info.get("dominant_frequency_hz") if info is not None else None
    try:
        te, amp = analysis.amplitude_envelope(t, y, f0=f0)
    except ValueError as err:
        log.info("no amplitude envelope: %s", err)
        te = amp = None
    if te is not None and amp.size:
        ax2.semilogy(te, 1e6 * np.maximum(amp, 1e-12), lw=0.8, color="C0", label="envelope (half peak-to-peak)")
        top = ax2.get_ylim()[1]
        notes = []
        steady = _constant_speed_window(cols, case, f0)
        beating = False
        if steady is not None:
            beating, more = _draw_free_and_forced(ax2, cols, case, f0, steady[1], info)
            notes += more
        if fit is None:
            fit = steady
        if fit is not None:
            try:
                g = analysis.fit_growth(te, amp, *fit)
            except ValueError as err:
                log.info("no growth fit: %s", err)
            else:
                notes += _draw_growth(ax2, g, beating)
                if info is not None:
                    info["growth"] = g.to_dict()
        lo, hi = ax2.get_ylim()
        ax2.set_ylim(max(lo, 1e-3 * top), hi)   # a fitted line far below the envelope does not squash it
        for note in notes:
            ax2.plot([], [], " ", label=note)
        ax2.legend(fontsize=8, loc="upper left", bbox_to_anchor=(0.0, -0.22), ncol=1, frameon=False)
        _plain_log_ticks(ax2)
    ax2.set_ylabel("amplitude (µm)")
    ax2.set_xlabel("time (s)")
    ax2.grid(alpha=0.3, which="both")
    return _save(fig, out_dir, "displacement", formats)


def _plain_log_ticks(ax) -> None:
    """Tick labels of a logarithmic y axis as plain numbers (0.5, 2, 30), not powers of ten."""
    from matplotlib.ticker import FuncFormatter
    fmt = FuncFormatter(lambda v, _: f"{v:g}")
    ax.yaxis.set_major_formatter(fmt)
    ax.yaxis.set_minor_formatter(FuncFormatter(lambda v, _: f"{v:g}" if f"{v:.1e}"[0] in "25" else ""))


def _constant_speed_window(cols, case, f0) -> tuple[float, float] | None:
    """(t0, t1) s of the settled window (:func:`fenics_barring.analysis.settled_window`) if ω is constant there.

    The end is kept four periods of ``f0`` (Hz; default the window's dominant frequency) off the
    contact removal, so that no envelope window of :func:`fenics_barring.analysis.amplitude_envelope`
    reaches past it. None without a case, a settled window or ω.
    """
    if case is None or "omega" not in cols:
        return None
    win = analysis.settled_window(case)
    if win is None:
        return None
    t = cols["t"]
    sel = (t >= win[0]) & (t <= win[1])
    w = cols["omega"][sel]
    if not f0 and sel.sum() >= 8:
        f0 = analysis.dominant_frequency(t[sel], cols["y"][sel], fmin=20.0)
    margin = 4.0 / f0 if f0 else 0.0
    if w.size and np.ptp(w) <= 1e-6 * max(abs(w).max(), 1.0) and win[1] - margin > win[0]:
        return win[0], win[1] - margin
    return None


def _draw_growth(ax, g, beating: bool = False) -> list[str]:
    """Growth fits of an envelope on ``ax`` (µm), each drawn only if its R² reaches the threshold.

    Returns the notes that name the fits not drawn (:data:`fenics_barring.analysis.FIT_R2_MIN`).
    ``beating``: the record is fitted as a free vibration beating with a steady line; then a
    growth fit that reaches the threshold is not drawn either (a stretch of the beat looks like
    growth), and a note says so.
    """
    x = np.linspace(g.t0, g.t1, 200)
    span = f"{g.t0:.3g}–{g.t1:.3g} s"
    notes = []
    beat = "not drawn: it is the beat of the free vibration with the steady line fitted above"
    if not analysis.fits(g.r2_exp):
        notes.append(f"{span}: no exponential growth or decay of the envelope "
                     f"(R² {g.r2_exp:.3f} < {analysis.FIT_R2_MIN:g})")
    elif beating:
        notes.append(f"{span}: exponential fit of the envelope (R² {g.r2_exp:.2f}) {beat}")
    else:
        ax.semilogy(x, 1e6 * g.a0_exp * np.exp(g.sigma * (x - g.t0)), "--", color="C1",
                    label=f"exp: σ = {g.sigma:.3g} 1/s (R² {g.r2_exp:.3f})")
    lin = g.a0_linear + g.rate_linear * (x - g.t0)
    if not analysis.fits(g.r2_linear):
        notes.append(f"{span}: no linear trend of the envelope (R² {g.r2_linear:.3f} < {analysis.FIT_R2_MIN:g})")
    elif beating:
        notes.append(f"{span}: linear fit of the envelope (R² {g.r2_linear:.2f}) {beat}")
    else:
        ax.semilogy(x[lin > 0], 1e6 * lin[lin > 0], ":", color="C2", lw=1.5,
                    label=f"linear: {1e6 * g.rate_linear:.3g} µm/s (R² {g.r2_linear:.3f})")
    return notes


def _draw_free_and_forced(ax, cols, case, f0, t1, info) -> tuple[bool, list[str]]:
    """The fit of a damped free vibration plus a steady N f_r line up to ``t1`` (s)
    (:func:`fenics_barring.analysis.free_vibration_fit`).

    Drawn on the amplitude axis ``ax`` (µm) when its R² reaches the threshold: the envelope of
    the fitted displacement (as the measured one), the steady line's amplitude and the free
    vibration's A e^{στ}; otherwise a note says that it does not fit. Returns (beating, notes):
    ``beating`` when the fit is drawn and both parts matter, the steady line at least a tenth of
    the free vibration's largest amplitude in the window (then the envelope beats between them).
    """
    try:
        ff = analysis.free_vibration_fit(cols, case, t1=t1)
    except ValueError as err:
        log.info("no free-vibration fit: %s", err)
        return False, []
    if info is not None:
        info["free_and_forced"] = ff.to_dict()
    f_r = float(analysis.rotation_frequency(np.interp(ff.t1, cols["t"], cols["omega"])))
    order = int(round(ff.forced_frequency / f_r))
    if not analysis.fits(ff.r2):
        return False, [f"{ff.t0:.3g}–{ff.t1:.3g} s: no damped free vibration + steady {order} f_r line fits "
                       f"(R² {ff.r2:.3f} < {analysis.FIT_R2_MIN:g})"]
    t = cols["t"]
    tm = t[(t >= ff.t0) & (t <= ff.t1)]
    try:
        te, env = analysis.amplitude_envelope(tm, ff.model(tm), f0=f0)
    except ValueError:
        te = env = np.array([])
    ax.semilogy(te, 1e6 * np.maximum(env, 1e-12), "--", color="C3", lw=1.0,
                label=f"fit {ff.t0:.3g}–{ff.t1:.3g} s (R² {ff.r2:.4f}): free vibration + steady line")
    ax.semilogy([ff.t0, ff.t1], [1e6 * ff.forced_amplitude] * 2, "-", color="C2", lw=1.2,
                label=f"steady {order} f_r line ({ff.forced_frequency:.1f} Hz): {1e6 * ff.forced_amplitude:.3g} µm")
    ax.semilogy(tm, 1e6 * ff.free_amplitude * np.exp(ff.sigma * (tm - ff.t0)), ":", color="C1", lw=1.5,
                label=f"free vibration ({ff.f:.1f} Hz): {1e6 * ff.free_amplitude:.3g} µm at {ff.t0:.3g} s, "
                      f"σ = {ff.sigma:+.3g} 1/s")
    free_max = ff.free_amplitude * max(1.0, float(np.exp(ff.sigma * (ff.t1 - ff.t0))))
    return bool(ff.forced_amplitude >= 0.1 * free_max), []


def _default_window(span: float, dt: float) -> float:
    return max(min(1.0, span / 4.0), 16 * dt)


def plot_waterfall(cols, case, out_dir, formats=FORMATS, window=None, span=None, fmax=500.0,
                   info=None) -> list[Path]:
    """Short-time amplitude spectra of the core displacement over the nipped phase (Fig. 4).

    ``span`` = (t0, t1) s, default the nipped phase after the load ramp; ``window`` the
    segment length (s, default min(1 s, span/4)), 50 % overlap, Hann.
    """
    plt = pyplot()
    t, y = cols["t"], cols["y"]
    t0, t1 = span if span is not None else _contact_window(case, cols)
    dt = float(np.mean(np.diff(t)))
    window = window if window is not None else _default_window(t1 - t0, dt)
    try:
        tw, f, amp = analysis.waterfall(t, y, window=window, overlap=0.5, t0=t0, t1=t1,
                                        fmax=min(fmax, 0.5 / dt), pad=2)
    except ValueError as err:
        log.info("skipping the waterfall: %s", err)
        return []
    if tw.size == 0 or f.size < 3:
        log.info("skipping the waterfall: the nipped phase (%.3g s) is too short for a spectrum", t1 - t0)
        return []
    fig = plt.figure(figsize=(14, 6))
    ax3 = fig.add_subplot(1, 2, 1, projection="3d")
    for k in range(tw.size):
        ax3.plot(f, np.full(f.size, tw[k]), 1e6 * amp[k], lw=0.6, color=plt.cm.viridis(k / max(tw.size - 1, 1)))
    ax3.set_xlabel("frequency (Hz)")
    ax3.set_ylabel("time (s)")
    ax3.set_zlabel("amplitude (µm)")
    ax3.view_init(elev=30, azim=-60)
    ax3.set_title(f"Waterfall {t0:.3g}–{t1:.3g} s (window {window:.3g} s, Hann, 50 % overlap)", fontsize=9)
    ax = fig.add_subplot(1, 2, 2)
    a = 1e6 * amp
    floor = max(a.max() * 1e-4, 1e-9)
    from matplotlib.colors import LogNorm
    norm = LogNorm(vmin=floor, vmax=max(a.max(), 2 * floor))
    mesh = ax.pcolormesh(f, tw, np.maximum(a, floor), shading="nearest", norm=norm, cmap="magma", rasterized=True)
    fig.colorbar(mesh, ax=ax, label="amplitude (µm)")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("time (s)")
    # the lines N f_r(t) of the polygon orders through the dominant peak's neighbourhood
    k_peak = np.unravel_index(np.argmax(amp[:, 1:]), amp[:, 1:].shape)
    f_dom = float(f[1:][k_peak[1]])
    # lines closer than 1/window are not told apart (the default run's 206 and 209 Hz in 0.24 s windows)
    ax.set_title(f"largest peak {f_dom:.1f} Hz at t = {tw[k_peak[0]]:.3g} s (resolution 1/window = "
                 f"{1.0 / window:.2g} Hz)", fontsize=9)
    if "omega" in cols:
        fr = analysis.rotation_frequency(np.abs(np.interp(tw, t, cols["omega"])))
        if fr.max() > 0:
            pos = fr[fr > 0]
            n_lo = max(1, int(math.floor(f_dom / pos.max())) - 1)
            n_hi = int(math.ceil(f_dom / pos.min())) + 1
            if n_hi - n_lo > 12:
                n_mid = int(round(f_dom / pos[-1]))
                n_lo, n_hi = max(1, n_mid - 6), n_mid + 6
            for n in range(n_lo, n_hi + 1):
                ax.plot(n * fr, tw, color="w", lw=0.6, ls="--", alpha=0.7)
                if n * fr[-1] <= f[-1]:
                    ax.text(n * fr[-1], tw[-1], f"N={n}", color="w", fontsize=6, ha="center", va="top",
                            rotation=90)
            ax.set_xlim(f[0], f[-1])
        if info is not None:
            w_dom = float(np.interp(tw[k_peak[0]], t, cols["omega"]))
            info["waterfall"] = {"t0": t0, "t1": t1, "window_s": window, "peak_hz": f_dom,
                                 "peak_time_s": float(tw[k_peak[0]]), "omega_at_peak": w_dom,
                                 "polygon_number_at_peak": float(analysis.polygon_number(f_dom, w_dom))
                                 if w_dom else None}
    return _save(fig, out_dir, "waterfall", formats)


ENERGY_TERMS = (("EE", "EE strain + spring"), ("ECD", "ECD viscoelastic dissipation"), ("EV", "EV dashpot"),
                ("EKE", "EKE kinetic"), ("EW", "EW external work"), ("EPW", "EPW contact work"))


def plot_energy(cols, case, out_dir, formats=FORMATS) -> list[Path]:
    """Energy balance terms (J) and the relative error of ETOT (%) on a second axis (Fig. 5)."""
    plt = pyplot()
    present = [(k, label) for k, label in ENERGY_TERMS if k in cols]
    if not present:
        log.info("skipping the energy plot: no energy columns")
        return []
    t = cols["t"]
    fig, ax = plt.subplots(figsize=(9, 5.5))
    for k, label in present:
        ax.plot(*_minmax(t, cols[k]), lw=1.0, label=label)
    if "EW" in cols and "EPW" in cols:
        ax.plot(*_minmax(t, cols["EW"] + cols["EPW"]), "k--", lw=1.0, label="Eext = EW + EPW")
    if "ETOT" in cols:
        ax.plot(*_minmax(t, cols["ETOT"]), color="0.4", lw=1.0, label="ETOT")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("energy (J)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="center right")
    if "rel_error" in cols:
        # logarithmic: an error of 1e-5 % shows beside the 0.1 % mark instead of lying on zero
        err = 100 * np.abs(cols["rel_error"])
        top = max(float(err.max()), 1e-12)
        floor = 1e-4 * top
        axe = ax.twinx()
        axe.semilogy(*_minmax(t, np.maximum(err, floor)), color="C9", lw=0.8)
        axe.axhline(0.1, color="C9", ls=":", lw=0.8)
        axe.set_ylabel(f"relative error |ETOT| / max term (%), largest {top:.2g} %", color="C9")
        axe.tick_params(axis="y", which="both", colors="C9")
        axe.set_ylim(floor, max(0.2, 2 * top))
    ax.set_title("Energy balance ETOT = EE + ECD + EV + EKE − EW − EPW")
    return _save(fig, out_dir, "energy", formats)
