"""report.md and assessment.png|pdf of ``assess`` (:mod:`fenics_barring.assessment.command`).

The figure: the predictor's core root per polygon band N (with a mating roll on its own support also the
pair's other coupled root, "mating", dashed, where it is its band's largest root), the explicit rates of the scan (σ on the mesh
that decides it, with its uncertainty as error bar; filled red: grows, open blue: decays, orange:
marginal; grey crosses at σ = 0: unresolved, no σ drawn); the memory roots' regeneration r_N of the
same bands (instability at r = 1); and, where the case states imperfections, the predicted forced
amplitude per harmonic with the explicit check (drawn only where its fit holds, R² ≥ R2_MIN).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from fenics_barring.assessment import scan
from fenics_barring.assessment.growth_rate import R2_MIN

CLASS_STYLE = {"grows": dict(marker="o", mfc="tab:red", color="tab:red"),
               "decays": dict(marker="o", mfc="none", color="tab:blue"),
               "marginal": dict(marker="D", mfc="none", color="tab:orange"),
               "unresolved": dict(marker="x", color="0.4")}


def _bands_shown(m, rows) -> list[int]:
    """The bands the predictor's core root visits over the range and those of the explicit speeds that the map holds
    (its bands N = round(Im s/ω) ≤ its largest: an explicit mode far above the predictor's can have bands beyond
    it; of two covered rolls the upper cover's N, not the mating cover's M)."""
    shown = {int(n) for n in m.core_polygon if n > 0} | {int(r["N"]) for r in rows
                                                          if r["N"] is not None and r.get("memory") != "mating"}
    return sorted(n for n in shown if n <= len(m.orders))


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
    mating = np.array([[o == "mating" for o in row] for row in m.origin], bool)
    for k, j in enumerate(np.flatnonzero(mating.any(axis=0))):
        ax.plot(m.omega, np.where(mating[:, j], np.asarray(m.sigma)[:, j], np.nan), "--", lw=1.4,
                color=plt.get_cmap("autumn")(k / 4 % 1), label=f"predictor mating root in band N = {m.orders[j]}")
    for cls, style in CLASS_STYLE.items():
        sel = [r for r in rows if r["class"] == cls and r["sigma"] is not None and math.isfinite(r["sigma"])]
        if not sel:
            continue
        if cls == "unresolved":   # its σ is not determined: no number is drawn, only where it is
            ax.plot([r["omega"] for r in sel], [0.0] * len(sel), ls="none", ms=7,
                    label="explicit: unresolved (σ not determined), drawn at 0", **style)
            continue
        ax.errorbar([r["omega"] for r in sel], [r["sigma"] for r in sel],
                    yerr=[r["sigma_err"] if r["sigma_err"] is not None and math.isfinite(r["sigma_err"]) else 0.0
                          for r in sel], ls="none", capsize=3, ms=5, label=f"explicit: {cls}", **style)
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
            if chk.get("fit_r2") is not None and chk["fit_r2"] >= R2_MIN:
                axf.semilogy([chk["omega"]], [chk["explicit"] * 1e6], "ks", ms=6, label="explicit check")
            else:
                axf.plot([], [], " ", label=f"explicit check: the line's fit does not hold (R² {chk['fit_r2']:.3g} "
                                            f"< {R2_MIN:g}), not drawn")
        axf.set_ylabel("forced core amplitude (µm)")
        axf.grid(alpha=0.3, which="both")
        axf.legend(fontsize=7)
    axes[-1, 0].set_xlabel("ω (rad/s)")
    fig.tight_layout()
    from fenics_barring.plots.common import save_figure
    return save_figure(fig, out_stem, formats)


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
    """The three margins in words, each with whether explicit runs confirm it."""
    sp, tm, lo = mg["speed"], mg["temperature"], mg["loss"]
    lines = [f"- **Speed**: {sp['statement']} (from the explicit scan).",
             f"- **Temperature**: {tm['statement']}.",
             f"- **Loss**: {lo.get('statement', '')}" + (f" (band N = {lo['N']}, crossing at ω = {lo['omega']:.2f} rad/s "
                                                         "by the predictor)" if lo.get("factor") else "") + "."]
    if lo.get("all_terms"):
        lines.append(f"  All Prony weights: {lo['all_terms']['statement']}.")
    for cf in lo.get("confirming_runs", []):
        lines.append(f"  Explicit run with the near terms × {cf['factor']:.3g} at {cf['omega']:.2f} rad/s "
                     f"(the frequency-corrected speed): σ = {_f(cf.get('sigma'))} ± {_f(cf.get('sigma_err'), '.3f')} "
                     f"1/s → {cf.get('class')}.")
    lines.append("  " + ("Confirmed by the explicit runs." if lo.get("confirmed") else "**Not confirmed** by explicit runs."))
    return lines


def pair_lines(result: dict) -> list[str]:
    """The pair's two coupled modes in words (a sprung mating roll), or nothing for the upper roll alone."""
    modes = result.get("modes", [])
    if len(modes) < 2:
        return []
    each = "; ".join(f"`{md['name']}` at {md['f']:.2f} Hz (predictor {md['f_predicted']:.2f} Hz), the upper roll's "
                     f"share of its kinetic energy {md['upper_share']:.2f}: {md['shape']}" for md in modes)
    return [f"The mating roll is on its own support: the kicked pair rings in two coupled modes, {each} (coupled when "
            "the share is between 1/3 and 2/3). The bands of both are scanned; each speed has a σ of each mode, with its "
            "error, in that mode's nearest band; the roll bars where either grows.", ""]


def cover_lines(result: dict) -> list[str]:
    """The two covers' memory bands in words (two covered rolls), or nothing for one cover."""
    if "speed_ratio" not in result:
        return []
    return ["Both rolls are covered: each cover's memory returns to the nip after its own roll's revolution, so a "
            "mode of f Hz has the bands N ω = 2π f of the upper roll's cover and M ω_l = 2π f of the mating roll's "
            f"cover (ω_l = {result['speed_ratio']:.4g} ω, the mating roll's angular speed: ω_M = 2π f/(M ω_l/ω)). "
            "Both families are scanned; the table lists the upper roll's bands, then the mating roll's, each named "
            "by its roll. The temperature and loss margins and the forced response are not computed for two "
            "covers.", ""]


def write_report(out: Path, result: dict, m, forced) -> None:
    """DIR/report.md and DIR/assessment.png|pdf."""
    out = Path(out)
    plot_assessment(out / "assessment", result, m, forced)
    rules = result["rules"]
    pair = len(result.get("modes", [])) > 1
    covered = "speed_ratio" in result   # two covered rolls: each band and speed named by its roll, upper first
    head = "band" if covered else "N"
    bands = (sorted(result["bands"], key=lambda b: list(scan.ROLLS).index(b["memory"])) if covered else
             result["bands"])
    damping = ", ".join(f"{k}: β = {v:.3g} s" if v else f"{k}: none" for k, v in rules["numerical_damping_beta"].items())
    lines = [f"# Barring assessment: {result['case']}", "", verdict_sentence(result), "",
             "![map and explicit points](assessment.png)", "",
             "## Bands", "",
             f"Explicit nipped frequency f_n = {result['explicit_frequency_hz']:.2f} Hz (the run at the case's speed "
             f"{result['case_omega']:g} rad/s). Every band N whose resonance ω_N = 2π f_n/N lies in the range "
             f"± {rules['range_margin']:.0%} is scanned over ω_N ± {rules['scan_halfwidth']:g} rad/s at "
             f"{rules['scan_step']:g} rad/s.", "",
             *pair_lines(result), *cover_lines(result),
             f"| {head} | ω_N (rad/s) | scanned (rad/s) | largest σ (1/s) at ω | classes | meshes |"
             + (" mode |" if pair else ""),
             "|---|---|---|---|---|---|" + ("---|" if pair else "")]
    for b in bands:
        counts = ", ".join(f"{b['classes'].count(c)} {c}" for c in ("grows", "decays", "marginal", "unresolved")
                           if b["classes"].count(c))
        sc = "—" if b["scanned"] is None else f"{b['scanned'][0]:.2f}–{b['scanned'][1]:.2f}"
        top = "—" if b["largest_sigma"] is None else f"{b['largest_sigma']:+.3f} at {b['largest_sigma_omega']:.2f}"
        lines.append(f"| {scan.band_name(b) if covered else b['N']} | {b['omega_N']:.2f} | {sc} | {top} | {counts} | "
                     f"{', '.join(b['meshes'])} |" + (f" {b['mode']}: {b['shape']} |" if pair else ""))
    lines += ["", "## Explicit speeds", "",
              f"Each speed run for {rules['end_time']:g} s at constant speed (round mesh, kicked core, no imperfection; "
              f"numerical damping {damping}); σ estimated over [{rules['fit_start']:g} s, end] with its standard error "
              f"(assessment.growth_rate). At each band's deciding speeds (largest σ, σ nearest zero) the "
              f"{rules['fine_mesh'] or '(no finer)'} mesh and the half step run too; the class uses the finer σ. "
              f"u combines the fit's error, the step's and the mesh's changes and the damping's bias; a speed grows or "
              f"decays when |σ| > max({rules['significance']:g} u, {rules['resolution']:.3f} 1/s), else it is marginal.",
              "", f"| ω (rad/s) | {head} | why | σ ± u (1/s) | mesh | σ coarse | σ finer | σ Δt/2 | f (Hz) | class |"
              + (" mode |" if pair else ""), "|---|---|---|---|---|---|---|---|---|---|" + ("---|" if pair else "")]
    for r in result["speeds"]:
        band = (scan.band_name(r) if r["N"] is not None else "—") if covered else r["N"]
        lines.append(f"| {r['omega']:.2f} | {band} | {r['reason']} | {_f(r['sigma'])} ± {_f(r['sigma_err'], '.3f')} | "
                     f"{r['mesh']} | {_f(r['sigma_coarse'])} | {_f(r['sigma_fine'])} | {_f(r['sigma_half_dt'])} | "
                     f"{_f(r['freq_hz'], '.2f')} | {r['class']} |" + (f" {r['mode']} |" if pair else ""))
    errs = [r["energy_error"] for r in result["speeds"] if r.get("energy_error") is not None]
    if errs:
        lines += ["", f"Largest relative energy error of these runs: {max(errs):.2g}."]
    if result["predictor_errors"]:
        lines += ["", "## The predictor's errors", "", *[f"- {e}." for e in result["predictor_errors"]]]
    lines += ["", "## Margins", "", *margin_lines(result["margins"]),
              "", "## Forced response from the stated imperfections", ""]
    fr = result["forced_response"]
    if "statement" in fr:
        lines.append(f"The forced response is {fr['statement']}.")
    elif not fr["harmonics"]:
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
