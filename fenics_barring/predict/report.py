"""The predictor as a command (:func:`run_predict`: nip, delay model, map, prediction.json) and its
output: the speed range (:func:`parse_range`), the table (:func:`table_lines`), the figure
(:func:`plot_map`) and the comparison with explicit runs (:func:`explicit_comparison`)."""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path

import numpy as np

from fenics_barring.analysis import FIT_R2_MIN, fits
from fenics_barring.io import jsonable, write_json
from fenics_barring.predict.delay_model import DelayModel
from fenics_barring.predict.stability_map import StabilityMap, peaks_in_range, stability_map

log = logging.getLogger("fenics_barring")


def parse_range(text: str, option: str = "--omega", unit: str = "rad/s") -> np.ndarray:
    """``"A:B:STEP"`` → A, A + STEP, …, B (inclusive, in ``unit``); a single number is one value. The error names
    ``option``."""
    try:
        parts = [float(p) for p in text.split(":")]
    except ValueError:
        parts = []
    if len(parts) == 1 and parts[0] > 0:
        return np.array(parts)
    if len(parts) != 3 or parts[2] <= 0 or parts[1] < parts[0] or parts[0] <= 0:
        raise ValueError(f"{option} {text!r} must be A:B:STEP with 0 < A <= B and STEP > 0 ({unit}), or one value")
    n = int(math.floor((parts[1] - parts[0]) / parts[2] + 1e-9)) + 1
    return parts[0] + parts[2] * np.arange(n)


def table_lines(m: StabilityMap, model: DelayModel) -> list[str]:
    """Per speed: the most unstable N and its σ, the most regenerative N and its r, the core root."""
    N, s = m.most_unstable()
    Nr, r = m.most_regenerative()
    fn = model.natural_frequency
    lines = [f"{'omega':>8} {'f_r':>7} {'N*':>4} {'sigma*':>11} {'N_r':>4} {'r':>8} {'tau_r':>7}   "
             f"{'core sigma':>10} {'core f':>8} {'N_core':>6}",
             f"{'rad/s':>8} {'Hz':>7} {'':>4} {'1/s':>11} {'':>4} {'-':>8} {'s':>7}   {'1/s':>10} {'Hz':>8}"]
    for i, om in enumerate(m.omega):
        j = max(int(Nr[i]) - 1, 0)
        lines.append(f"{om:8.2f} {om / (2 * math.pi):7.3f} {int(N[i]):4d} {s[i]:11.4g} {int(Nr[i]):4d} "
                     f"{r[i]:8.4f} {m.regeneration_tau[i, j]:7.3g}   "
                     f"{m.core_sigma[i]:10.4g} {m.core_freq[i]:8.2f} {m.core_polygon[i]:6d}")
    fc = np.nanmedian(m.core_freq) if np.isfinite(m.core_freq).any() else fn
    orders = range(max(1, int(2 * math.pi * fn / m.omega.max()) - 1), int(2 * math.pi * fn / m.omega.min()) + 2)
    lines.append(f"f_n = {fn:.2f} Hz (elastic nip), core root {fc:.2f} Hz (viscoelastic nip); "
                 "omega_N = 2 pi f_n / N: " + ", ".join(f"N={n}: {2 * math.pi * fn / n:.1f}" for n in orders))
    return lines


def plot_map(m: StabilityMap, model: DelayModel, out_stem: Path, formats=("png", "pdf"),
             title: str = "", peaks=(), explicit=()) -> list[Path]:
    """σ_N(ω) and the regeneration r_N(ω) per polygon number, with ω_N = 2π f_n/N marked (matplotlib Agg).

    Panels: growth rate σ_N = max Re s of band N (left axis) with the core root's (dashed, right
    axis); the regeneration ratio r_N (the memory roots' 1 + τ Re s; instability at 1) with the
    resonance peaks ``peaks`` (:class:`ResonancePeak`) marked; the most unstable and the most
    regenerative N. Red lines at ω_N = 2π f/N: thin solid of the elastic nip's f_n, dotted of the core root's
    frequency, and, with explicit runs, dashed of their median frequency; the ω_N label sits on the explicit
    resonance if there are explicit runs, else on the core root's (the elastic nip's is 1–2 % stiffer than
    either). ``explicit``: explicit runs' free vibrations (:func:`fenics_barring.sweep.read_fit` dicts), drawn
    as dots on the core root's axis (their σ is the core's vertical vibration's) and, in the N panel,
    at N = 2π f/ω.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fn = model.natural_frequency
    fc = float(np.nanmedian(m.core_freq)) if np.isfinite(m.core_freq).any() else fn
    Nstar, _ = m.most_unstable()
    Nr, _ = m.most_regenerative()
    near = {int(round(2 * math.pi * fc / om)) for om in m.omega}
    show = sorted(near | {int(n) for n in Nstar} | {int(n) for n in Nr if n > 0})
    show = [n for n in show if 1 <= n <= int(m.orders.max())]
    lo, hi = min(show), max(show)
    fig, (ax, axr, ax2) = plt.subplots(3, 1, figsize=(8, 9), sharex=True,
                                       gridspec_kw={"height_ratios": [3, 3, 1]})
    cmap = plt.get_cmap("viridis")
    for N in range(lo, hi + 1):
        color = cmap((N - lo) / max(hi - lo, 1))
        ax.plot(m.omega, m.sigma[:, N - 1], "-", color=color, lw=1.2, label=f"N = {N}")
        axr.plot(m.omega, m.regeneration[:, N - 1], "-", color=color, lw=1.2, label=f"N = {N}")
    axc = ax.twinx()
    axc.plot(m.omega, m.core_sigma, "k--", lw=1.0, label="core root (right)")
    markers = "os^Dv"
    for j, ex in enumerate(explicit):
        mk = markers[j % len(markers)]
        # a fitted rate is drawn only where its fit holds (analysis.FIT_R2_MIN); the legend counts the others
        good = np.array([fits(r) for r in ex["r2"]], bool)
        dropped = f", {int((~good).sum())} below R² {FIT_R2_MIN:g} not drawn" if (~good).any() else ""
        omega, freq = np.asarray(ex["omega"])[good], np.asarray(ex["freq_hz"])[good]
        axc.plot(omega, np.asarray(ex["sigma"])[good], mk, color="k", mfc="none" if j else "k", ms=5,
                 label=f"explicit σ, {ex['label']}{dropped} (right)")
        ax2.plot(omega, 2 * math.pi * freq / omega, mk, color="k", mfc="none", ms=4,
                 label=f"explicit 2πf/ω, {ex['label']}")
    axc.set_ylabel("core root Re s (1/s)")
    for p in peaks:
        axr.plot([p.omega], [p.regeneration], "rv", ms=6)
        axr.annotate(f"ω*_{p.N} = {p.omega:.2f}\nr = {p.regeneration:.3f}", (p.omega, p.regeneration),
                     textcoords="offset points", xytext=(4, 4), fontsize=7, color="tab:red")
    freqs = [f for ex in explicit for f, r2 in zip(ex["freq_hz"], ex["r2"]) if fits(r2)]
    fx = float(np.median(freqs)) if freqs else None
    lines = [(fn, "-", 0.4), (fc, ":", 0.8)] + ([(fx, "--", 0.8)] if fx else [])
    labelled = fx if fx else fc
    for N in range(lo, hi + 1):
        for f, ls, lw in lines:
            wN = 2 * math.pi * f / N
            if m.omega.min() <= wN <= m.omega.max():
                for a in (ax, axr, ax2):
                    a.axvline(wN, color="tab:red", lw=lw, ls=ls)
                if f == labelled:
                    ax.annotate(f"ω_{N}", (wN, 1.0), xycoords=("data", "axes fraction"), ha="center",
                                va="bottom", color="tab:red", fontsize=8)
    ax.set_ylabel("σ_N = max Re s of band N (1/s)")
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = axc.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, fontsize=7, ncol=3 if len(explicit) < 2 else 2, loc="lower left")
    ax.grid(alpha=0.3)
    axr.set_ylabel("regeneration r_N = 1 + τ Re s (-)")
    axr.grid(alpha=0.3)
    ax2.plot(m.omega, Nstar, "o-", ms=3, label="max σ")
    ax2.plot(m.omega, np.where(Nr > 0, Nr, np.nan), "s--", ms=3, label="max r")
    ax2.set_ylabel("N")
    ax2.legend(fontsize=7)
    ax2.set_xlabel("ω (rad/s)")
    ax2.grid(alpha=0.3)
    fig.suptitle(title or f"delay model ({model.kind} kernel)", fontsize=10)
    explicit_f = f", dashed {fx:.1f} Hz (explicit runs, median)" if fx else ""
    ax.set_title(f"ω_N = 2π f/N: thin solid f = {fn:.1f} Hz (elastic nip), dotted {fc:.1f} Hz (core root)"
                 f"{explicit_f}", fontsize=8, pad=14)
    fig.tight_layout()
    from fenics_barring.plots.common import save_figure
    return save_figure(fig, out_stem, formats)


def _mesh_name(case) -> str:
    """``medium``, or ``round medium`` for a mesh of identical sectors: the mesh a map was computed on, which a
    ``--set mesh.preset=...`` may have changed from the case file's."""
    return f"round {case.mesh.preset}" if case.mesh.sectors else case.mesh.preset


def explicit_comparison(m: StabilityMap, explicit) -> list[dict]:
    """Each explicit point (:func:`fenics_barring.sweep.read_fit` dicts) beside the predicted core
    root at its speed (linear interpolation of the map): label, ω (rad/s), explicit σ (1/s) and
    f (Hz), predicted core σ and f, and whether the two σ agree in sign."""
    rows = []
    for ex in explicit:
        for w, sg, f, r2 in zip(ex["omega"], ex["sigma"], ex["freq_hz"], ex["r2"]):
            ps = float(np.interp(w, m.omega, m.core_sigma))
            pf = float(np.interp(w, m.omega, m.core_freq))
            rows.append({"label": ex["label"], "omega": float(w), "sigma": float(sg), "freq_hz": float(f),
                         "fit_r2": float(r2), "predicted_core_sigma": ps, "predicted_core_freq_hz": pf,
                         "same_sign": bool(np.sign(sg) == np.sign(ps))})
    return rows


def run_predict(case, omegas, out_dir: Path, kind: str = "fe", placements: int = 16, n_max: int | None = None,
                use_cache: bool = True, formats=("png", "pdf"), sigma_min: float = -200.0,
                cache_dir: Path | None = None, refine: bool = True, modes: int = 0, explicit=()) -> dict:
    """The whole predictor: nip (cached), delay model, stability map; writes prediction.json and the plots.

    Returns the content of prediction.json: the nip result, f_n, the map, the most unstable
    and the most regenerative (N, ω) over the range, the resonance peaks ω*_N inside the
    range (``refine``: located by :func:`resonance_peaks` and added to the map's speeds) and
    the wall times (s). ``modes`` > 0 also computes that many eigenmodes of the cover on its
    rigid core (:func:`fenics_barring.nip.cover_modes`) and writes cover_modes.json.
    ``explicit``: explicit sweeps' free-vibration fits (:func:`fenics_barring.sweep.read_fit`),
    drawn on the map and compared with the core root (:func:`explicit_comparison`, in the JSON
    as "explicit" and logged).
    """
    from fenics_barring import nip as nipmod
    t0 = time.perf_counter()
    nip = nipmod.nip_result(case, placements=placements, use_cache=use_cache, directory=cache_dir)
    t_nip = time.perf_counter() - t0
    cached = nip.wall_s > 2 * t_nip
    for line in nip.summary_lines():
        log.info("%s", line)
    log.info("%s", case.material.temperature_summary())
    model = DelayModel.from_nip(nip, case, kind)
    t1 = time.perf_counter()
    omegas = np.asarray(omegas, float)
    peaks = []
    if refine and kind != "sketch" and model.taus.size:
        peaks = peaks_in_range(model, omegas, sigma_min)
        omegas = np.unique(np.concatenate([omegas, [p.omega for p in peaks]]))
    m = stability_map(model, omegas, n_max, sigma_min)
    t_map = time.perf_counter() - t1
    for line in table_lines(m, model):
        log.info("%s", line)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = plot_map(m, model, out_dir / "stability_map", formats, peaks=peaks, explicit=explicit,
                     title=f"{_mesh_name(case)} mesh ({nip.mesh['elements']} elements), case {case.name}: "
                           f"delay model ({kind} kernel)")
    comparison = explicit_comparison(m, explicit)
    for row in comparison:
        log.info("explicit %s at omega = %.2f rad/s: sigma = %+.3f 1/s, f = %.2f Hz (R2 %.3f); predicted core root "
                 "sigma = %+.3f 1/s, f = %.2f Hz%s", row["label"], row["omega"], row["sigma"], row["freq_hz"],
                 row["fit_r2"], row["predicted_core_sigma"], row["predicted_core_freq_hz"],
                 "" if row["same_sign"] else "  (opposite sign)")
    for p in peaks:
        log.info("resonance N = %d: omega* = %.3f rad/s (2 pi f_core/N = %.3f, 2 pi f_n/N = %.3f), r = %.4f "
                 "(tau = %g s), sigma = %.4g 1/s", p.N, p.omega, p.omega_core, p.omega_elastic, p.regeneration,
                 p.tau, p.sigma)
    N, s = m.most_unstable()
    i = int(np.nanargmax(s))
    Nr, r = m.most_regenerative()
    result = {"case": case.name, "kind": kind, "nip": nip.to_dict(), "natural_frequency_hz": model.natural_frequency,
              "map": m.to_dict(), "most_unstable": {"omega": float(m.omega[i]), "N": int(N[i]), "sigma": float(s[i])},
              "resonance_peaks": [p.to_dict() for p in peaks], "explicit": comparison,
              "timing_s": {"nip": t_nip, "nip_cached": cached, "nip_first_computation": nip.wall_s, "map": t_map,
                           "total": time.perf_counter() - t0}}
    if np.isfinite(r).any():
        k = int(np.nanargmax(r))
        result["most_regenerative"] = {"omega": float(m.omega[k]), "N": int(Nr[k]), "r": float(r[k]),
                                       "tau": float(m.regeneration_tau[k, int(Nr[k]) - 1])}
    if modes > 0:
        cm = nipmod.cover_modes(case, nev=modes)
        for line in cm.summary_lines():
            log.info("%s", line)
        write_json(out_dir / "cover_modes.json", jsonable(cm.to_dict()))
        fin = [c for c in cm.critical_speed if math.isfinite(c)]
        result["cover_modes"] = {"lowest_hz": cm.frequency[0], "modes": len(cm.frequency),
                                 "lowest_critical_speed": min(fin) if fin else None, "wall_s": cm.wall_s}
        result["timing_s"]["cover_modes"] = cm.wall_s
    write_json(out_dir / "prediction.json", jsonable(result))
    log.info("most unstable over the range: omega = %.2f rad/s, N = %d, sigma = %.4g 1/s%s", m.omega[i], N[i], s[i],
             "  (every root decays)" if s[i] < 0 else "")
    if "most_regenerative" in result:
        mr = result["most_regenerative"]
        log.info("largest regeneration: omega = %.2f rad/s, N = %d, r = %.4f (tau = %g s; r >= 1 grows)",
                 mr["omega"], mr["N"], mr["r"], mr["tau"])
    log.info("nip %.2f s (%s), map of %d speeds %.2f s; wrote %s and %s", t_nip,
             "cached" if cached else "computed now", m.omega.size, t_map,
             out_dir / "prediction.json", ", ".join(str(p) for p in paths))
    return result
