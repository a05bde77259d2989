# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:light
#     text_representation:
#       extension: .py
#       format_name: light
#       format_version: '1.5'
#       jupytext_version: 1.19.7
#   kernelspec:
#     display_name: Python 3 (fenics_barring .venv)
#     language: python
#     name: fenics-barring
# ---

# # 7 · The diameter ratio as a countermeasure
#
# Size presses, soft calenders and many press nips run two covered rolls. The nip then holds two viscoelastic
# memories: the upper cover's returns to the nip after the upper roll's revolution, the mating cover's after the
# mating roll's, and at equal surface speeds the two delays are in the ratio of the diameters D_l/D_u. Each
# memory feeds the vibration back where the speed is just above one of its resonances, so changing the mating
# roll's diameter moves half of the barring windows and reshapes the others: the designer's strongest lever.
# This notebook uses it on the over-viscous test cover on both rolls (`docs/cases/two-covers-overviscous.toml`,
# the cover that bars just above its N = 9 resonance on a rigid mating roll, docs/validation.md):
#
# 1. the two-delay predictor's map over speed and D_l/D_u (docs/predictor.md, "Two covered rolls"), read from
#    its committed digest (`docs/data/two-covers-overviscous-coarse.json`; the command is printed);
# 2. the predictor's frequency against the explicit model's, measured by the committed kicked runs
#    (`docs/data/two-covers-checks.json`): the map's speeds are read at ω f_pred/f_expl;
# 3. at an operating speed, the clearance of each ratio — how far its nearest window lies from the operating
#    speed — and the ratio that makes it largest (`predict.ratio_lever`);
# 4. the predictor's roots at that ratio, computed here (the two static nips of that ratio);
# 5. the explicit confirmation: the kicked explicit runs of the two covered rolls at the operating speed, at the
#    best ratio and at equal rolls, read from the committed table (`python -m fenics_barring.predict.ratio_check`).
#
# Run time: ≈ 15 s (the static nips of one ratio and the roots at three speeds); the explicit runs are read, not
# run (3–6 min each on one core).

# +
import json
import logging
import sys
from pathlib import Path

import numpy as np
from IPython.display import Image, display
from matplotlib.colors import TwoSlopeNorm

from fenics_barring import cli, config, io, plots
from fenics_barring.predict import TwoCovers, ratio_check, ratio_lever

logging.basicConfig(level=logging.WARNING, format="%(message)s", stream=sys.stdout, force=True)

OUT = io.demo_output("07_diameter_ratio")
ROOT = Path(cli.__file__).resolve().parents[1]
CASE = ROOT / "docs" / "cases" / "two-covers-overviscous.toml"
MAP = ROOT / "docs" / "data" / "two-covers-overviscous-coarse.json"
CHECKS = ROOT / "docs" / "data" / "two-covers-checks.json"
OMEGA_OP = 146.0   # rad/s, the operating speed of the upper roll (near the paper's 146.1 rad/s)
print("outputs in", OUT)
# -

# ## 1 · The map over speed and diameter ratio
#
# For each ratio D_l/D_u the mating roll's radius is R_l = ratio · R_u with the same 7-mm cover; both static nips
# are solved again and the two covers act in series in the nip (their compliances add). The colour is the largest
# growth rate over all roots, the black contour its zero: inside it the roll bars.

# +
digest = json.loads(MAP.read_text())
m = digest["map"]
omega, ratio = np.array(m["omega"]), np.array(m["ratio"])
sigma = np.array([[np.nan if v is None else v for v in row] for row in m["sigma"]])
windows = [[tuple(w) for w in row] for row in m["windows"]]
print("command:", digest["command"])
print(f"{ratio.size} ratios {ratio[0]:g}–{ratio[-1]:g} x {omega.size} speeds {omega[0]:g}–{omega[-1]:g} rad/s; "
      f"{100 * np.mean(sigma > 0):.0f} % of the plane bars")
for r in (0.5, 1.0, 1.5, 2.0):
    i = int(np.argmin(np.abs(ratio - r)))
    print(f"D_l/D_u = {ratio[i]:.2f}: core root {m['core_freq_hz'][i]:.1f} Hz, windows " +
          ", ".join(f"{lo:.1f}–{hi:.1f}" for lo, hi in windows[i]) + " rad/s")
# -

# ## 2 · The predictor's frequency, measured
#
# The kicked explicit runs of the two covered rolls vibrate at a higher frequency than the predictor's coupled
# mode: its nip is each cover against a rigid circle at the common force, in series, while the two covers share
# one contact that is wider than either's against a rigid circle, so it is stiffer than their series. For two
# thin layers (a Winkler foundation each, F ∝ δ^(3/2) at the same relative curvature) the common contact is
# 2^(1/3) times as stiff as the series of the two rigid-circle nips; with the support spring k in parallel the
# frequency rises by sqrt((k + 2^(1/3) k_s)/(k + k_s)). Every window of the map moves with the frequency, so an
# explicit speed ω sits on the map at ω f_pred/f_expl. The factor is taken per checked ratio (the median over its
# runs: a resonance pulls one run's frequency a little) and interpolated between them.

# +
checks = json.loads(CHECKS.read_text())
rows = checks["rows"]
case = config.load_case(str(CASE))
k = case.core.stiffness
shift = np.array([r["predicted"]["core_f"] / r["explicit_f"] for r in rows])
for r, s in zip(rows, shift):
    i = int(np.argmin(np.abs(ratio - r["ratio"])))
    ks = m["k_upper"][i] * m["k_mating"][i] / (m["k_upper"][i] + m["k_mating"][i])
    thin = np.sqrt((k + 2 ** (1 / 3) * ks) / (k + ks))
    print(f"D_l/D_u = {r['ratio']:.2f}, ω = {r['omega']:6.2f} rad/s: f_expl = {r['explicit_f']:.2f} Hz, f_pred = "
          f"{r['predicted']['core_f']:.2f} Hz, f_expl/f_pred = {1 / s:.4f} (thin layers: {thin:.4f})")
checked = sorted({r["ratio"] for r in rows})
per_ratio = [float(np.median([s for r, s in zip(rows, shift) if r["ratio"] == c])) for c in checked]
SHIFT = np.interp(ratio, checked, per_ratio)   # f_pred/f_expl at every ratio of the map
print("the map's speed of an explicit speed ω: ω × " +
      ", ".join(f"{s:.4f} (D_l/D_u = {c:.2f})" for c, s in zip(checked, per_ratio)) + ", interpolated between")
# -

# ## 3 · The ratio that clears the operating speed
#
# The clearance of a ratio is the distance from the operating speed to its nearest window (0 inside one), on the
# map at ω_op f_pred/f_expl. The best ratio puts the nearest window furthest away (`ratio_lever.best_ratio`;
# ties go to the ratio nearest 1).

# +
w_op = OMEGA_OP * SHIFT
gap = ratio_lever.clearances(windows, w_op)
best, best_gap = ratio_lever.best_ratio(ratio, windows, w_op)
i_best, equal = int(np.flatnonzero(ratio == best)[0]), float(ratio[np.argmin(np.abs(ratio - 1.0))])
print(f"operating speed {OMEGA_OP:g} rad/s, on the map {w_op.min():.2f}–{w_op.max():.2f} rad/s: inside a window "
      f"at {np.mean(gap == 0) * 100:.0f} % of the ratios")
print(f"equal rolls D_l/D_u = {equal:.2f}: clearance {gap[ratio == equal][0]:.2f} rad/s")
print(f"best ratio D_l/D_u = {best:.2f}: nearest window {best_gap:.2f} rad/s away on the map, "
      f"{best_gap / SHIFT[i_best]:.2f} rad/s in the explicit speed")
plt = plots.pyplot()
fig, (ax, axc) = plt.subplots(1, 2, figsize=(12, 4.8), sharey=True, gridspec_kw={"width_ratios": [3, 1]})
pc = ax.pcolormesh(omega, ratio, np.clip(sigma, -3, None), cmap="RdBu_r", shading="nearest",
                   norm=TwoSlopeNorm(vmin=-3.0, vcenter=0.0, vmax=max(float(np.nanmax(sigma)), 1e-3)))
fig.colorbar(pc, ax=ax, label="predictor: max Re s (1/s)")
ax.contour(omega, ratio, sigma, levels=[0.0], colors="k", linewidths=0.8)
ax.plot(w_op, ratio, "k--", lw=1, label=f"ω_op f_pred/f_expl (ω_op = {OMEGA_OP:g} rad/s)")
ax.axhline(best, color="tab:green", lw=1.5, label=f"best ratio {best:.2f}")
ax.set_xlabel("ω (rad/s), upper roll, the predictor's speed"), ax.set_ylabel("D_l/D_u (-)")
ax.legend(fontsize=8, loc="upper left")
axc.plot(np.where(np.isfinite(gap), gap, np.nan), ratio, "k.-", ms=3)
axc.axhline(best, color="tab:green", lw=1.5)
axc.set_xlabel(f"clearance at {OMEGA_OP:g} rad/s (rad/s, map)")
fig.tight_layout()
fig.savefig(OUT / "ratio_map.png", dpi=110)
plt.close(fig)
display(Image(filename=str(OUT / "ratio_map.png"), width=1000))
# -

# ## 4 · The predictor at the best ratio
#
# The two static nips of the best ratio (nip.py, each cover against a rigid circle of the other roll's radius, at
# the common force) and the roots at the operating speed (on the map) and 2 rad/s either side of it.

# +
model = TwoCovers.from_case(case, diameter_ratio=best, cache_dir=OUT / "nip-cache")
print(f"k_u = {model.upper.k_n:.4g} N/m, k_l = {model.lower.k_n:.4g} N/m, in series {model.k_series:.4g} N/m")
live = []
for w in (w_op[i_best] - 2.0, w_op[i_best], w_op[i_best] + 2.0):
    p = ratio_check.predicted(model, w)
    live.append(p)
    print(f"ω = {w:.2f} rad/s: largest σ = {p['sigma']:+.3f} 1/s ({p['origin']}, N = {p['N']}), core root "
          f"{p['core_f']:.2f} Hz, σ = {p['core_sigma']:+.3f} 1/s")
# -

# ## 5 · The explicit confirmation
#
# Kicked explicit runs of the two covered rolls (round coarse 64-sector meshes on both covers, Green–Lagrange
# strain, the 1.5 N s kick of `assess`, constant speed, 1 rank), each σ from the assessment's estimator with its
# error, beside the predictor's σ at the same ratio, at ω and at ω f_pred/f_expl.

# +
print("command:", checks["command"])
print(" D_l/D_u  ω (rad/s)  explicit σ (1/s)   predictor σ at ω, at ω f_pred/f_expl")
for r in rows:
    q = r["predicted_at_f_expl"] or {"sigma": np.nan}
    print(f"  {r['ratio']:5.2f}   {r['omega']:7.2f}   {r['explicit_sigma']:+6.3f} ± {r['explicit_err']:.3f}   "
          f"{r['predicted']['sigma']:+6.3f}, {q['sigma']:+6.3f}")
agree = [r["sign_agrees_at_f_expl"] for r in rows if r["determined"]]
print(f"signs agree at {sum(agree)} of {len(agree)} runs (at ω f_pred/f_expl)")
at_op = {round(r["ratio"], 3): r for r in rows if abs(r["omega"] - OMEGA_OP) < 1e-6}
for label, rr in (("equal rolls", equal), ("best ratio", best)):
    run = at_op[round(rr, 3)]
    print(f"{label} D_l/D_u = {rr:.2f} at {OMEGA_OP:g} rad/s: the explicit run "
          f"{'grows' if run['explicit_sigma'] > 0 else 'decays'}, σ = {run['explicit_sigma']:+.3f} ± "
          f"{run['explicit_err']:.3f} 1/s (predictor at ω f_pred/f_expl: {run['predicted_at_f_expl']['sigma']:+.3f})")
paths = ratio_check.plot_checks(MAP, rows, OUT / "checks", formats=("png",))
display(Image(filename=str(paths[0]), width=800))
(OUT / "ratio_choice.json").write_text(json.dumps(io.jsonable({
    "omega_op": OMEGA_OP, "map_speed_factor": dict(zip(checked, per_ratio)), "best_ratio": best, "clearance": best_gap, "clearances": gap,
    "ratios": ratio, "predicted_at_best": live, "explicit_at_op": {f"{k:.3f}": v for k, v in at_op.items()},
    "sign_agreement": [sum(agree), len(agree)]}), indent=2))
# -

# ## What the ratio did
#
# At 146 rad/s, near the paper's speed, a pair of equal rolls bars: on the map the operating speed falls inside a
# window of D_l/D_u = 1.0, and the kicked explicit run grows (this run's table: σ = +0.65 ± 0.18 1/s, the predictor
# +0.53 1/s at ω f_pred/f_expl). Over D_l/D_u = 0.5–2.0 the best ratio is 0.50, the smallest the map holds: its
# nearest window lies 6.4 rad/s away on the map, ≈ 7 rad/s in explicit speed, and the explicit run there decays
# (σ = −0.45 ± 0.02 1/s, the predictor −0.32 1/s). The lever is sharp: the clearance jumps between 0 and 3 rad/s
# within 0.05 of the ratio, because the mating cover's windows move along their lines ω = ratio · ω_c/M. And the
# map has to be read at ω f_pred/f_expl: at the operating speed itself, without the correction, the predictor
# puts equal rolls outside every window (σ = −0.57 1/s) — the 11 % offset of its series nip moves every window.
