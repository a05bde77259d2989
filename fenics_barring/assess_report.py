"""report.md and assessment.png|pdf of ``assess`` (:mod:`fenics_barring.assess_run`).

The figure: the predictor's core root per polygon band N, the explicit rates at the chosen speeds (σ at
Δt/2 or on the finer mesh, with the spread of the numerical check as error bar; filled: grows, open:
decays, grey crosses: unresolved); the memory roots' regeneration r_N of the same bands (instability at
r = 1); and, where the case states imperfections, the predicted forced amplitude per harmonic.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

CLASS_STYLE = {"grows": dict(marker="o", mfc="tab:red", color="tab:red"),
               "decays": dict(marker="o", mfc="none", color="tab:blue"),
               "unresolved": dict(marker="x", color="0.4")}


def _bands_shown(m, rows) -> list[int]:
    """The bands the predictor's core root visits over the range and those of the explicit speeds."""
    return sorted({int(n) for n in m.core_polygon if n > 0} | {int(r["N"]) for r in rows})


def plot_assessment(out_stem: Path, result: dict, m, forced, formats=("png", "pdf")) -> list[Path]:
    """The map with the explicit points and their error bars (module docstring)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = result["speeds"]
    npanel = 3 if forced else 2
    fig, axes = plt.subplots(npanel, 1, figsize=(8, 3.6 * npanel), sharex=True, squeeze=False)
    ax, axr = axes[0, 0], axes[1, 0]
    cmap = plt.get_cmap("viridis")
    bands = _bands_shown(m, rows)
    for k, N in enumerate(bands):
        color = cmap(k / max(len(bands) - 1, 1))
        core = np.where(np.asarray(m.core_polygon) == N, m.core_sigma, np.nan)
        ax.plot(m.omega, core, "-", lw=1.4, color=color, label=f"predictor core root in band N = {N}")
        axr.plot(m.omega, m.regeneration[:, N - 1], "-", lw=1.0, color=color, label=f"N = {N}")
    for cls, style in CLASS_STYLE.items():
        sel = [r for r in rows if r["class"] == cls and r["sigma_best"] is not None]
        if sel:
            ax.errorbar([r["omega"] for r in sel], [r["sigma_best"] for r in sel],
                        yerr=[r["uncertainty"] or 0.0 for r in sel], ls="none", capsize=3, ms=6,
                        label=f"explicit: {cls}", **style)
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_ylabel("growth rate σ (1/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    ax.set_title(f"{result['case']}: {result['verdict']}", fontsize=10)
    axr.axhline(1.0, color="tab:red", lw=0.8, ls="--")
    axr.set_ylabel("memory regeneration r_N (-), grows at 1")
    axr.grid(alpha=0.3)
    axr.legend(fontsize=7, loc="best")
    if forced:
        axf = axes[2, 0]
        for h in forced:
            axf.semilogy(h["omega"], np.asarray(h["amplitude"]) * 1e6, "-", lw=1.0,
                         label=f"ν = {h['nu']:g}, |D| = {h['amplitude_in'] * 1e6:.3g} µm")
        chk = result["forced_response"]["explicit_check"]
        if chk and chk.get("explicit") is not None and math.isfinite(chk["explicit"]):
            axf.semilogy([chk["omega"]], [chk["explicit"] * 1e6], "ks", ms=6, label="explicit check")
        axf.set_ylabel("forced core amplitude (µm)")
        axf.grid(alpha=0.3, which="both")
        axf.legend(fontsize=7)
    axes[-1, 0].set_xlabel("ω (rad/s)")
    fig.tight_layout()
    paths = []
    for fmt in formats:
        p = Path(out_stem).with_suffix(f".{fmt}")
        fig.savefig(p, dpi=130)
        paths.append(p)
    plt.close(fig)
    return paths


def _f(x, fmt="+.3f"):
    return "—" if x is None or (isinstance(x, float) and not math.isfinite(x)) else format(x, fmt)


def _um(x) -> str:
    """A length in m as µm (4 digits), or — for a missing value."""
    return _f(None if x is None else 1e6 * x, ".4g")


def verdict_sentence(result: dict) -> str:
    """The verdict in one sentence."""
    lo, hi = result["omega_range"]
    v = result["verdict"]
    head = {"bars": "**This roll bars**", "no barring": "**This roll does not bar**",
            "unresolved": "**Unresolved: this assessment cannot say whether the roll bars**"}[v]
    return f"{head} between {lo:g} and {hi:g} rad/s: {result['verdict_reason']}."


def margin_lines(mg: dict) -> list[str]:
    taus = ", ".join(f"{t:g}" for t in mg["terms_tau"]) or "none"
    lines = [f"Most dangerous band N = {mg['N']}; at F = 1: {mg.get('now_text', '')}.", "",
             f"- Terms near the revolution time (τ = {taus} s): {mg['statement']}"
             + (f" (crossing at ω = {mg['omega']:.2f} rad/s; admissible up to × {_f(mg['admissible_max'], '.3g')})"
                if mg["factor"] is not None else "") + "."]
    al = mg["all_terms"]
    lines.append(f"- All Prony weights: {al['statement']}"
                 + (f" (crossing at ω = {al['omega']:.2f} rad/s)" if al["factor"] is not None else "") + ".")
    for cf in mg.get("confirming_runs", []):
        lines.append(f"- Explicit run with the near terms × {cf['factor']:.3g} at {cf['omega']:.2f} rad/s: "
                     f"σ = {_f(cf.get('sigma'))} (Δt), {_f(cf.get('sigma_half_dt'))} (Δt/2) 1/s "
                     f"→ {cf.get('class')}.")
    if "confirmed" in mg:
        lines.append(f"- The explicit runs {'confirm' if mg['confirmed'] else 'do not confirm'} the crossing.")
    return lines


def write_report(out: Path, result: dict, m, forced) -> None:
    """DIR/report.md and DIR/assessment.png|pdf."""
    out = Path(out)
    plot_assessment(out / "assessment", result, m, forced)
    rules = result["rules"]
    lines = [f"# Barring assessment: {result['case']}", "", verdict_sentence(result), "",
             "![map and explicit points](assessment.png)", "",
             "## Explicit speeds", "",
             f"Each speed run for {rules['end_time']:g} s at constant speed (round mesh, kicked core, no imperfection, "
             f"numerical damping `{' '.join(rules['numerical_damping']) or 'none'}`), at safety factor "
             f"{rules['safety_factor']:g} and {rules['safety_factor'] / 2:g} (Δt/2), and on the "
             f"{rules['fine_preset'] or '(no finer)'} mesh where those two disagree (sign, or by more than "
             f"max({rules['rel_tol']:.0%}, {rules['abs_tol']:g} 1/s)).", "",
             "| ω (rad/s) | N | why | predicted core σ | σ (Δt) | σ (Δt/2) | σ (finer mesh) | f (Hz) | class "
             "| σ ± spread |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for r in result["speeds"]:
        lines.append(f"| {r['omega']:.2f} | {r['N']} | {r['reason']} | {_f(r['predicted_core_sigma'])} | "
                     f"{_f(r['sigma'])} | {_f(r['sigma_half_dt'])} | {_f(r['sigma_fine'])} | "
                     f"{_f(r['freq_hz'], '.2f')} | "
                     f"{r['class']} | {_f(r['sigma_best'])} ± {_f(r['uncertainty'], '.3f')} |")
    errs = [r["energy_error"] for r in result["speeds"] if r.get("energy_error") is not None]
    if errs:
        lines += ["", f"Largest relative energy error of these runs: {max(errs):.2g}."]
    lines += ["", "## Barring margin", "", result["margin"]["definition"] + ".", "", *margin_lines(result["margin"]),
              "", "## Forced response from the stated imperfections", ""]
    fr = result["forced_response"]
    if not fr["harmonics"]:
        lines.append("The case states no imperfection: no forced response.")
    else:
        lines.append(fr["definition"] + ".")
        lines.append("")
        for h in fr["harmonics"]:
            lines.append(f"- ν = {h['nu']:g} (|D| = {_um(h['amplitude_in'])} µm): largest "
                         f"{_um(h['amplitude_peak'])} µm at {h['omega_peak']:.2f} rad/s.")
        chk = fr["explicit_check"]
        if chk:
            ratio = chk["frequency_ratio"]
            how = (f"the predicted peak speed × the explicit/predicted frequency ratio {ratio:.4f}"
                   if ratio is not None and math.isfinite(ratio) else
                   "the predicted peak speed: no explicit run gave a frequency")
            lines.append(f"- Explicit check at the explicit model's own resonance, {chk['omega']:.2f} rad/s ({how}), "
                         f"ν = {chk['nu']:g}: {_um(chk['explicit'])} µm against the predicted peak "
                         f"{_um(chk['predicted'])} µm (fit of the ν f_r line beside the free vibration, "
                         f"R² {_f(chk['fit_r2'], '.4f')}).")
    lines += ["", "## Reproduce", "", "```bash", result["commands"]["assess"], "```", "",
              "Each explicit run alone (`runs/<name>`):", "", "```bash",
              *[result["commands"]["runs"][k] for k in sorted(result["commands"]["runs"])], "```", ""]
    (out / "report.md").write_text("\n".join(lines))
