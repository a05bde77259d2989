"""Figures of the cover surface profiles (``profiles.h5``): the nipped profile with the nip and
the nip-wave fronts (paper Fig. 7), the fronts' speeds, the pattern after unloading (Fig. 8)
and the body-frame pattern's history while nipped."""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from fenics_barring import analysis
from fenics_barring.plots.common import FORMATS, _cd, _interp_col, pyplot, _save

log = logging.getLogger("fenics_barring")


#: Paper's time of the nip-wave snapshot (Fig. 7), s.
PROFILE_TIME = 6.0
#: Profiles within this time (s) after the contact removal are not taken as the unloaded pattern:
#: they show the released nip dent springing back (tens of µm in the first milliseconds, over
#: every harmonic), not the pattern left in the cover.
RELEASE_SETTLE = 0.01


def _nip_present(prof, k, cols, case) -> bool:
    """Whether the roll is nipped at profile k: n_contact > 0 in the nearest sample, else before removal.

    (A profile is taken one step after the sample of its record, so the nearest sample, not the
    next one, is the profile's own.)
    """
    tk = float(prof["t"][k])
    if cols is not None and "n_contact" in cols:
        i = int(np.argmin(np.abs(cols["t"] - tk)))
        return bool(cols["n_contact"][i] > 0)
    if case is not None:
        if not case.contact.enabled:
            return False
        return case.contact.removal_time is None or tk < case.contact.removal_time
    return True


def _remove_core_translation(prof, cols) -> None:
    """Subtract the core's rigid translation from the body-frame profiles, in place, if θ and y are known.

    Sets ``prof["core_removed"]``; see :func:`fenics_barring.analysis.core_translation_radial`.
    Nothing is done if the file says it is done already (attribute ``core_translation_removed``).
    """
    if prof.get("core_removed"):
        return
    if prof.get("theta") is None or cols is None or "y" not in cols:
        log.info("profiles: θ or the core displacement missing, the core's translation is left in u_r")
        return
    y = np.interp(prof["t"], cols["t"], cols["y"])
    prof["ur"] = prof["ur"] - analysis.core_translation_radial(prof["s"], prof["theta"], y, prof["outer_radius"])
    prof["core_removed"] = True


def _ur_label(prof) -> str:
    suffix = ", relative to the core" if prof.get("core_removed") else ""
    return f"radial displacement of cover surface (µm){suffix}"


def _nip_s(prof, k) -> float:
    """Body-frame nip position (m) of profile k: from θ if the file has it, else the minimum of u_r."""
    if prof.get("theta") is not None:
        return float(analysis.nip_body_coordinate(prof["theta"][k], prof["outer_radius"], prof["circumference"]))
    return analysis.nip_position(prof["s"], prof["ur"][k], prof["circumference"])


def _front_exclude(cols, tk) -> float:
    """Distance (m) from the nip centre ignored by the front search: the nip and its extrusion bumps.

    Four nip half-widths (from the time series), at least 10 mm.
    """
    b = _interp_col(cols, "nip_half_width", tk)
    return max(4.0 * b, 10e-3) if b else 10e-3


def plot_profiles(prof, cols, case, out_dir, formats=FORMATS, profile_time=None, info=None) -> list[Path]:
    """Radial surface displacement (µm) along the circumference with the nip and fronts marked (Fig. 7).

    The profile nearest ``profile_time`` (s; default: the nipped profile nearest the
    paper's 6 s) is drawn, with the nip (from θ if the file has it, else the minimum of
    u_r) and the farthest points on both sides where |u_r − local baseline| exceeds 30 %
    of the largest disturbance outside the nip, if separated from the nip's own deformation
    (:func:`fenics_barring.analysis.front_distance`, ``baseline="local"``, ``detached=True``). When at
    least 3 profiles around it are close enough in time for a front to move less than a
    quarter of the circumference between them at c_d, the front speeds are fitted
    (:func:`fenics_barring.analysis.front_speed`) and drawn in ``fronts``. The points are
    marked as the disturbance's edges, not as fronts: a single profile does not tell a front
    running through the material from a wake the nip carries along (in steady rolling the
    ripples travel with the nip, demos/03_nip_waves.py); ``fronts`` does.
    """
    plt = pyplot()
    s, ur, L = prof["s"], prof["ur"], prof["circumference"]
    tp = prof["t"]
    if profile_time is None:  # the nipped profile nearest the paper's 6 s, else any
        nipped_idx = [j for j in range(tp.size) if _nip_present(prof, j, cols, case)]
        cand = np.array(nipped_idx or range(tp.size))
        k = int(cand[np.argmin(np.abs(tp[cand] - PROFILE_TIME))])
    else:
        k = int(np.argmin(np.abs(tp - profile_time)))
    tk = float(tp[k])
    nipped = _nip_present(prof, k, cols, case)
    fig, ax = plt.subplots(figsize=(10, 5))
    ax.plot(s, 1e6 * ur[k], lw=0.8, color="k")
    ax.set_xlabel("body-frame circumferential coordinate s (m)")
    ax.set_ylabel(_ur_label(prof))
    ax.set_xlim(0, L)
    ax.grid(alpha=0.3)
    title = f"Cover surface at t = {tk:.4g} s"
    out = {"time_s": tk, "nipped": nipped}
    fronts = {}
    if nipped:
        s_nip = _nip_s(prof, k)
        exclude = _front_exclude(cols, tk)
        ax.axvline(s_nip, color="C3", lw=1.0)
        ax.axvspan(s_nip - exclude, s_nip + exclude, color="C3", alpha=0.08)
        ax.annotate("nip", (s_nip, ax.get_ylim()[0]), xytext=(4, 8), textcoords="offset points", color="C3")
        omega = _interp_col(cols, "omega", tk)
        if omega is None and prof.get("omega") is not None:
            omega = float(prof["omega"][k])
        if omega:
            # in the body frame the nip moves at -ωR: material ahead of it (s < s_nip for ω > 0) enters
            side = -1 if omega > 0 else 1
            y0, y1 = ax.get_ylim()
            ax.annotate("nip entry side", (s_nip + side * 1.2 * exclude, y1 - 0.12 * (y1 - y0)),
                        ha="right" if side < 0 else "left", color="C3", fontsize=8)
        for direction in (1, -1):
            d = analysis.front_distance(s, ur[k], s_nip, direction, L, exclude=exclude, baseline="local",
                                        detached=True)
            if np.isfinite(d):
                sf = float(np.mod(s_nip + direction * d, L))
                fronts[direction] = sf
                ax.axvline(sf, color="C0", ls="--", lw=1.0)
                ax.annotate("edge (30 %)", (sf, ax.get_ylim()[1]), xytext=(3, -12), textcoords="offset points",
                            color="C0", fontsize=8)
        out.update(nip_s=s_nip, fronts_s={str(d): v for d, v in fronts.items()})
        if 1 in fronts:
            sf = fronts[1]
            rel = (s - sf + 0.5 * L) % L - 0.5 * L          # signed distance from the front, across the seam
            sel = np.abs(rel) < 0.06
            if sel.sum() > 3:
                ins = ax.inset_axes([0.58, 0.08, 0.38, 0.35])
                order = np.argsort(rel[sel])                 # continuous through s = 0 / L
                ins.plot((sf + rel[sel])[order], 1e6 * ur[k][sel][order], lw=0.8, color="k")
                ins.axvline(sf, color="C0", ls="--", lw=0.8)
                ins.tick_params(labelsize=7)
                ins.set_title("near the disturbance's edge", fontsize=7)
    else:
        title += " (no contact)"
    ax.set_title(title)
    paths = _save(fig, out_dir, "profile", formats)
    paths += _plot_fronts(prof, cols, case, k, out_dir, formats, out)
    if info is not None:
        info["profile"] = out
    return paths


def _plot_fronts(prof, cols, case, k, out_dir, formats, out) -> list[Path]:
    """Front distance from the nip vs time over the profiles around k, with fitted speeds."""
    c_d = _cd(case)
    tp, L = prof["t"], prof["circumference"]
    if c_d is None or tp.size < 3:
        return []
    gap = 0.25 * L / c_d
    lo = hi = k
    while lo > 0 and 0 < tp[lo] - tp[lo - 1] <= gap and _nip_present(prof, lo - 1, cols, case):
        lo -= 1
    while hi < tp.size - 1 and 0 < tp[hi + 1] - tp[hi] <= gap and _nip_present(prof, hi + 1, cols, case):
        hi += 1
    if hi - lo + 1 < 3 or not _nip_present(prof, k, cols, case):
        log.info("skipping the front-speed plot: fewer than 3 nipped profiles within %.3g s of each other", gap)
        return []
    idx = slice(lo, hi + 1)
    exclude = _front_exclude(cols, float(tp[k]))
    omega = _interp_col(cols, "omega", float(tp[k]))
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    out["front_speeds"] = {}
    for direction, color in ((1, "C0"), (-1, "C1")):
        try:
            nips = np.array([_nip_s(prof, j) for j in range(lo, hi + 1)])
            fit = analysis.front_speed(tp[idx], prof["s"], prof["ur"][idx], direction=direction, nip=nips,
                                       circumference=L, exclude=exclude, baseline="local")
        except ValueError as err:
            log.info("no front speed towards %+d: %s", direction, err)
            continue
        side = '+s' if direction > 0 else '−s'
        if analysis.fits(fit.r2):
            ax.plot(fit.t, 1e3 * fit.distance, "o", color=color, ms=3)
            x = np.array([fit.t[0], fit.t[-1]])
            d0 = np.mean(fit.distance) - fit.speed_rel_nip * np.mean(fit.t)
            ax.plot(x, 1e3 * (d0 + fit.speed_rel_nip * x), "-", color=color,
                    label=f"{side}: {fit.speed_material:.0f} m/s rel. material, {fit.speed_rel_nip:.0f} m/s rel. nip "
                          f"(R² {fit.r2:.3f})")
        else:
            ax.plot(fit.t, 1e3 * fit.distance, "o", color=color, ms=3,
                    label=f"{side}: no steady front speed (R² {fit.r2:.3f} < {analysis.FIT_R2_MIN:g})")
        out["front_speeds"][str(direction)] = {k_: v for k_, v in fit.to_dict().items()
                                               if k_ not in ("t", "distance", "nip")}
    if not out["front_speeds"]:
        pyplot().close(fig)
        return []
    ax.set_xlabel("time (s)")
    ax.set_ylabel("front distance from the nip (mm)")
    title = "Nip-wave fronts"
    if c_d:
        title += f" (c_d = {c_d:.0f} m/s"
        title += f", ωR = {abs(omega) * prof['outer_radius']:.1f} m/s)" if omega else ")"
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, out_dir, "fronts", formats)


def _releasing(prof, case) -> np.ndarray:
    """Mask of the profiles taken within :data:`RELEASE_SETTLE` after the contact removal."""
    t = prof["t"]
    if case is None or case.contact.removal_time is None:
        return np.zeros(t.size, bool)
    return (t >= case.contact.removal_time) & (t < case.contact.removal_time + RELEASE_SETTLE)


def _unloaded_profiles(prof, cols, case) -> np.ndarray:
    """Indices of the profiles taken after contact removal (no nip), the release's first
    :data:`RELEASE_SETTLE` s left out."""
    if case is None or case.contact.removal_time is None:
        if case is not None and not case.contact.enabled:
            return np.arange(prof["t"].size)
        return np.array([], int)
    idx = np.flatnonzero((prof["t"] >= case.contact.removal_time) & ~_releasing(prof, case))
    return np.array([k for k in idx if not _nip_present(prof, k, cols, case)], int)


def plot_pattern(prof, cols, case, out_dir, formats=FORMATS, nmax=30, info=None) -> list[Path]:
    """Polygonal pattern after unloading: u_r(s), a polar plot of its orders 2…nmax and its harmonics (Fig. 8).

    Draws the first and the last profile after contact removal (paper: 60 s and 61 s), the first
    :data:`RELEASE_SETTLE` s after it left out. The legend names the largest harmonic of the orders 2…nmax:
    n = 1 is not a pattern on the cover but an offset of the surface against the core centre (the core's
    swing on its spring once the nip no longer holds it). Beside the profile, and in the polar plot, the
    sum of the orders 2…nmax about the mean: the pattern without the node-scale scatter above nmax, which can
    be larger than a nanometre-size pattern. Amplitudes are drawn in nm when they are all below 10 nm.
    """
    idx = _unloaded_profiles(prof, cols, case)
    if idx.size == 0:
        log.info("skipping the pattern plot (Fig. 8): no profile after contact removal")
        return []
    plt = pyplot()
    s, L, R = prof["s"], prof["circumference"], prof["outer_radius"]
    picks = sorted({int(idx[0]), int(idx[-1])})
    harmonics = [analysis.harmonic_content(s, prof["ur"][k], nmax=nmax, circumference=L) for k in picks]
    nano = max(float(h.amplitudes[1:].max()) for h in harmonics) < 1e-8
    scale, unit = (1e9, "nm") if nano else (1e6, "µm")
    fig = plt.figure(figsize=(13, 8))
    ax = fig.add_subplot(2, 2, 1)
    axs = ax.twinx()
    axp = fig.add_subplot(2, 2, 2, projection="polar")
    axh = fig.add_subplot(2, 1, 2)
    out = []
    lo = np.inf
    hi = -np.inf
    phi = 2.0 * np.pi * s / L
    for j, (k, h) in enumerate(zip(picks, harmonics)):
        u = 1e6 * prof["ur"][k]
        low = np.zeros_like(phi)
        for n, amp, phase in zip(h.orders[1:], h.amplitudes[1:], h.phases[1:]):
            low += amp * np.cos(n * phi - phase)
        largest = int(h.orders[1 + np.argmax(h.amplitudes[1:])])
        a_largest = scale * float(h.amplitudes[largest - 1])
        ax.plot(s, u, lw=0.5, alpha=0.5, label=f"t = {prof['t'][k]:.4g} s (mean {1e6 * h.mean:.3g} µm)",
                color=f"C{j}")
        axs.plot(s, scale * low, lw=1.6, color=f"C{j + 2}", label=f"t = {prof['t'][k]:.4g} s: orders 2–{nmax}")
        axp.plot(np.append(s, s[0] + L) / R, scale * np.append(low, low[0]), lw=1.2, color=f"C{j}")
        lo, hi = min(lo, scale * low.min()), max(hi, scale * low.max())
        width = 0.8 / len(picks)
        axh.bar(h.orders + (j - 0.5 * (len(picks) - 1)) * width, scale * h.amplitudes, width=width,
                color=f"C{j}", label=f"t = {prof['t'][k]:.4g} s: largest of n = 2–{nmax}: n = {largest} "
                                     f"({a_largest:.3g} {unit})")
        out.append({"time_s": float(prof["t"][k]), "dominant": h.dominant, "largest_from_2": largest,
                    "mean_um": 1e6 * h.mean, "rms_um": 1e6 * h.rms, "amplitudes_um": (1e6 * h.amplitudes).tolist()})
    ax.set_xlabel("body-frame circumferential coordinate s (m)")
    ax.set_ylabel(_ur_label(prof).replace(" of cover surface", ""))
    axs.set_ylabel(f"orders 2–{nmax} about the mean ({unit})")
    ax.set_xlim(0, L)
    ax.grid(alpha=0.3)
    lines, labels = ax.get_legend_handles_labels()
    lines2, labels2 = axs.get_legend_handles_labels()
    ax.legend(lines + lines2, labels + labels2, fontsize=8)
    ax.set_title("Cover pattern after contact removal")
    span = max(hi - lo, 1e-6)
    axp.set_rorigin(lo - 2.0 * span)
    axp.set_ylim(lo - 0.1 * span, hi + 0.1 * span)
    axp.set_title(f"polar: orders 2–{nmax} (radius in {unit} about the mean, origin offset)", fontsize=9)
    axp.tick_params(labelsize=7)
    from matplotlib.ticker import MaxNLocator
    axp.yaxis.set_major_locator(MaxNLocator(3))
    axp.set_rlabel_position(100)
    axh.set_xlabel("harmonic n (humps around the circumference; n = 1: the surface's offset against the core "
                   "centre, not a pattern)")
    axh.set_ylabel(f"amplitude ({unit})")
    axh.set_xticks(np.arange(1, nmax + 1, 1 if nmax <= 30 else 2))
    axh.grid(alpha=0.3, axis="y")
    axh.legend(fontsize=8)
    if info is not None:
        info["pattern"] = out
    return _save(fig, out_dir, "pattern", formats)


def _pattern_order(case) -> int | None:
    """The order n of the body-frame pattern to follow: the case's first stated cover harmonic."""
    if case is None or not case.imperfection.cover_harmonics:
        return None
    return int(case.imperfection.cover_harmonics[0][0])


def plot_pattern_history(prof, cols, case, out_dir, formats=FORMATS, window=None, info=None) -> list[Path]:
    """The body-frame n-hump pattern vs time, separated from the travelling nip (:mod:`fenics_barring.pattern`).

    Needs θ in ``profiles.h5``, a stated cover harmonic of order n (the pattern followed) and at
    least 8 nipped profiles. ``window`` (s): the separation window, default 10 profile
    intervals. Draws the pattern amplitude 2|P| and its signed component along the stated
    harmonic's phase (positive: the deformation adds to the out-of-roundness), the windows'
    misfit (windows with at least 3/4 the profiles of the fullest), and the profiles after contact
    removal (but for the release's first
    :data:`RELEASE_SETTLE` s); fits linear and exponential growth to the nipped amplitude
    (``info["pattern_history"]``), each drawn only if its R² reaches
    :data:`fenics_barring.analysis.FIT_R2_MIN`.
    """
    from fenics_barring import pattern

    order = _pattern_order(case)
    if order is None or prof.get("theta") is None:
        log.info("skipping the pattern history: no stated cover harmonic or no θ in profiles.h5")
        return []
    # the contact as scheduled (no time series), not the instantaneous one: a roll that chatters is still nipped
    nipped = np.array([_nip_present(prof, k, None, case) for k in range(prof["t"].size)])
    if nipped.sum() < 8:
        log.info("skipping the pattern history: fewer than 8 nipped profiles")
        return []
    tn = prof["t"][nipped]
    if window is None:
        window = 10.0 * float(np.median(np.diff(tn)))
    after_ramp = (prof["t"] >= case.load.ramp_time) & ~_releasing(prof, case)
    h = pattern.pattern_history(prof["t"][after_ramp], prof["theta"][after_ramp], prof["s"], prof["ur"][after_ramp],
                                order, nipped[after_ramp], window, prof["circumference"])
    if h.nipped.sum() < 3:
        log.info("skipping the pattern history: fewer than 3 separable windows")
        return []
    seed_a, seed_phase = float(case.imperfection.cover_harmonics[0][1]), float(case.imperfection.cover_harmonics[0][2])
    # a window holding fewer profiles (the last one, cut by the removal or the end) separates the
    # pattern from the nip field less well: only windows of at least 3/4 the fullest count are drawn
    on = h.nipped & (h.count >= 0.75 * h.count[h.nipped].max())
    if on.sum() < 3:
        log.info("skipping the pattern history: fewer than 3 full separable windows")
        return []
    fit = analysis.fit_growth(h.t[on], h.amplitude[on])
    plt = pyplot()
    fig, (ax, axr) = plt.subplots(2, 1, figsize=(10, 7), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    ax.plot(h.t[on], 1e6 * h.amplitude[on], "o-", ms=3, label=f"amplitude 2|P|, nipped ({window:.3g} s windows)")
    ax.plot(h.t[on], 1e6 * h.along(seed_phase)[on], "s-", ms=3,
            label=f"component along the stated harmonic (a = {1e6 * seed_a:.3g} µm)")
    x = h.t[on] - fit.t0
    notes = []
    if analysis.fits(fit.r2_linear):
        ax.plot(h.t[on], 1e6 * (fit.a0_linear + fit.rate_linear * x), "k--", lw=0.8,
                label=f"linear fit {1e6 * fit.rate_linear:+.3g} µm/s (R² {fit.r2_linear:.3f})")
    else:
        notes.append(f"no linear trend of the amplitude (R² {fit.r2_linear:.3f} < {analysis.FIT_R2_MIN:g})")
    if analysis.fits(fit.r2_exp):
        ax.plot(h.t[on], 1e6 * fit.a0_exp * np.exp(fit.sigma * x), "k:", lw=1.0,
                label=f"exponential fit σ = {fit.sigma:+.3g} 1/s (R² {fit.r2_exp:.3f})")
    else:
        notes.append(f"no exponential growth or decay of the amplitude (R² {fit.r2_exp:.3f} < "
                     f"{analysis.FIT_R2_MIN:g})")
    if notes:
        ax.text(0.01, 0.03, "\n".join(notes), transform=ax.transAxes, fontsize=8, va="bottom",
                bbox={"facecolor": "white", "alpha": 0.8, "edgecolor": "0.7"})
    if (~h.nipped).any():
        ax.plot(h.t[~h.nipped], 1e6 * h.amplitude[~h.nipped], "v", color="C3", label="amplitude after contact removal")
        ax.plot(h.t[~h.nipped], 1e6 * h.along(seed_phase)[~h.nipped], "^", color="C3", mfc="none",
                label="along the stated harmonic, after removal")
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_ylabel(f"n = {order} pattern (µm)")
    ax.set_title(f"Body-frame {order}-hump pattern of the cover surface")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    axr.plot(h.t[on], 1e6 * h.residual[on], ".-", color="0.4", label="window misfit (rms of c_k)")
    axr.plot(h.t[on], 1e6 * 2 * np.abs(h.nip[on]), ".-", color="C2", label="travelling nip field 2|Q|")
    axr.set_xlabel("time (s)")
    axr.set_ylabel("µm")
    axr.grid(alpha=0.3)
    axr.legend(fontsize=8)
    if info is not None:
        info["pattern_history"] = {
            "order": order, "window_s": window, "t_s": h.t.tolist(), "nipped": h.nipped.tolist(), "drawn": on.tolist(),
            "amplitude_um": (1e6 * h.amplitude).tolist(), "along_stated_um": (1e6 * h.along(seed_phase)).tolist(),
            "nip_field_um": (2e6 * np.abs(h.nip)).tolist(), "misfit_um": (1e6 * h.residual).tolist(),
            "growth_fit": fit.to_dict()}
    return _save(fig, out_dir, "pattern_history", formats)
