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

# # 6 · A mating roll that moves the barring window
#
# In the seed paper the lower cylinder is fixed in the lab. In a press the mating roll sits on its own
# bearings and housings: a mass on a support, with a vertical mode of its own. When that mode lies near the
# upper roll's nipped frequency (≈ 210 Hz), the nip couples the two rolls into a pair with two vertical modes,
# and every barring window (the speeds at which a polygon band N resonates with a vertical mode, ω_N = 2π f/N)
# moves. This notebook shows it on the over-viscous test cover (`docs/cases/map-overviscous-coarse.toml`, the
# cover the project uses to see barring at all, docs/validation.md):
#
# 1. the pair's two coupled modes: frequencies, and who carries their kinetic energy;
# 2. the predictor's barring windows (docs/predictor.md) with the mating roll fixed and on its support;
# 3. the explicit check: `assess` (docs/assess.md) of the sprung case over 139–142 rad/s, read from its
#    committed summary (`docs/figures/assess-pair-coarse.json`; the command that made it is printed), against
#    the predictor's roots of both modes.
#
# The mating roll: 2000 kg on a 3.158e9 N/m support with a 200 N s/m dashpot (all for the full roll width, as
# `[core]`'s), its own mode √(k_l/m_l)/2π = 200 Hz, within 5 % of the upper roll's nipped frequency.
# Run time: ≈ 15 s (two static nip solves and two maps); the explicit runs are read, not run.

# +
import json
import logging
import math
import sys
from pathlib import Path

import numpy as np
from IPython.display import Image, display

from fenics_barring import cli, config, io, nip, plots, predict
from fenics_barring.assessment import rules

logging.basicConfig(level=logging.WARNING, format="%(message)s", stream=sys.stdout, force=True)

OUT = io.demo_output("06_mating_roll")
ROOT = Path(cli.__file__).resolve().parents[1]
CASE = ROOT / "docs" / "cases" / "map-overviscous-coarse.toml"
SPRUNG = ["mating_roll.support=spring", "mating_roll.mass=2000", "mating_roll.stiffness=3158270000.0",
          "mating_roll.damping=200"]
EXPLICIT = ROOT / "docs" / "figures" / "assess-pair-coarse.json"
OMEGAS = np.arange(130.0, 175.01, 0.5)   # rad/s
print("outputs in", OUT)
# -

# ## 1 · The pair's two coupled modes
#
# Two masses on their supports joined by the nip's static stiffness k_n (the static contact solve,
# `fenics_barring.nip`): the upper roll (M, k) and the mating roll (m_l, k_l). The undamped modes and the upper
# roll's share of each mode's kinetic energy, q = M Y_u² / (M Y_u² + m_l Y_l²); a mode is *coupled* when
# 1/3 ≤ q ≤ 2/3 (the lesser body carries at least half of what the other does), else upper-roll-dominated or
# mating-roll-dominated (`assessment.rules.mode_shape`).

# +
models = {}
for name, sets in (("fixed", []), ("sprung", SPRUNG)):
    case = config.load_case(str(CASE), sets)
    models[name] = predict.DelayModel.from_nip(nip.nip_result(case, directory=OUT / "nip-cache"), case)
fixed, sprung = models["fixed"], models["sprung"]
print(f"fixed mating roll: the upper roll's nipped mode {fixed.natural_frequency:.1f} Hz "
      f"(k_n = {fixed.k_n:.3g} N/m)")
m_l, _, k_l = sprung.mating
print(f"mating roll alone on its support: {math.sqrt(k_l / m_l) / (2 * math.pi):.1f} Hz")
modes = []
for (s, name), q in zip(sprung.pair_modes(), sprung.upper_share()):
    modes.append({"name": name, "f_hz": s.imag / (2 * math.pi), "upper_share": q, "shape": rules.mode_shape(q)})
    print(f"pair mode '{name}': {s.imag / (2 * math.pi):.1f} Hz, upper roll's share {q:.2f} -> {rules.mode_shape(q)}")
# -

# ## 2 · The predictor's windows, fixed and sprung
#
# The delay model's roots at every speed (0.5 rad/s steps over 130–175 rad/s): on the fixed mating roll the
# core root, on the sprung one both coupled modes' roots (`DelayModel.roots`, origins `core` and `mating`).
# A window is a run of speeds at which a root grows (σ > 0).

# +
def mode_sigmas(model, omegas, origins):
    """origin -> (the largest σ (1/s) of the roots named ``origin`` at each speed, their band N)."""
    out = {o: (np.full(omegas.size, np.nan), np.zeros(omegas.size, int)) for o in origins}
    for i, w in enumerate(omegas):
        roots = model.roots(float(w))
        for o, (sig, band) in out.items():
            rs = [r for r in roots if r.origin == o]
            if rs:
                top = max(rs, key=lambda r: r.growth)
                sig[i], band[i] = top.growth, top.polygon
    return out


curves = {("fixed", o): v for o, v in mode_sigmas(fixed, OMEGAS, ["core"]).items()}
curves.update({("sprung", o): v for o, v in mode_sigmas(sprung, OMEGAS, ["core", "mating"]).items()})
windows = {}
for (roll, origin), (sig, band) in curves.items():
    windows[f"{roll} {origin}"] = [{"N": int(band[np.argmin(np.abs(OMEGAS - lo))]), "lo": lo, "hi": hi}
                                   for lo, hi in rules.windows(OMEGAS, sig)]
    print(f"{roll} mating roll, {origin} root: windows " +
          (", ".join(f"N = {w['N']}: {w['lo']:.1f}–{w['hi']:.1f} rad/s" for w in windows[f"{roll} {origin}"])
           or "none"))
# -

# ## 3 · The explicit check
#
# The committed summary of one `assess` of the sprung case at 140.5 rad/s over 139–142 rad/s (round coarse
# mesh, 0.2-s kicked runs, its deciding speeds on the medium mesh and at half the step): each speed's σ of both
# coupled modes with its uncertainty, fitted at once from the core's record (`assessment.growth_rate.estimate_modes`),
# beside the predictor's roots.

# +
explicit = json.loads(EXPLICIT.read_text())
print("command:", explicit["command"])
print("verdict:", explicit["verdict"], "-", explicit["verdict_reason"])
for b in explicit["bands"]:
    print(f"band N = {b['N']} of the {b['mode']} mode ({b['shape']}): ω_N = {b['omega_N']:.2f} rad/s")
plt = plots.pyplot()
fig, ax = plt.subplots(figsize=(10, 4.5))
style = {("fixed", "core"): ("0.5", "--"), ("sprung", "core"): ("C0", "-"), ("sprung", "mating"): ("C3", "-")}
for key, (sig, band) in curves.items():
    color, ls = style[key]
    ax.plot(OMEGAS, sig, ls, color=color, label=f"predictor, {key[0]} mating roll: {key[1]} root")
for name, color in (("core", "C0"), ("mating", "C3")):
    pts = [(r["omega"], r["sigma"], r["sigma_err"]) for r in explicit["speeds"] if r["mode"] == name]
    w, s, e = (np.array(v) for v in zip(*pts))
    ax.errorbar(w, s, yerr=e, fmt="o", ms=4, color=color, label=f"explicit, sprung: {name} mode")
ax.axhline(0.0, color="k", lw=0.8)
ax.set_xlabel("ω (rad/s)"), ax.set_ylabel("σ (1/s)"), ax.grid(alpha=0.3), ax.legend(fontsize=8)
ax.set_title("over-viscous cover: fixed mating roll vs 2000 kg on a 200-Hz support")
fig.tight_layout()
fig.savefig(OUT / "mating_roll_windows.png", dpi=110)
plt.close(fig)
display(Image(filename=str(OUT / "mating_roll_windows.png"), width=900))
agree = []
for r in explicit["speeds"]:   # one row per speed and mode; marginal rows have no sign to agree with
    if r["class"] in ("grows", "decays"):
        sig, _ = curves[("sprung", r["mode"])]
        agree.append(bool((np.interp(r["omega"], OMEGAS, sig) > 0) == (r["class"] == "grows")))
print(f"the predictor's sign agrees with the explicit class at {sum(agree)} of the {len(agree)} (mode, speed) pairs "
      "that grow or decay")
two_mass = {"M": sprung.mass, "k": sprung.spring, "m_l": m_l, "k_l": k_l, "k_n": sprung.k_n}
(OUT / "windows.json").write_text(json.dumps({"modes": modes, "windows": windows, "two_mass": two_mass,
                                              "sign_agreement": [sum(agree), len(agree)]}, indent=2))
# -

# ## What the mating roll did
#
# On the fixed mating roll the upper roll's nipped mode (213.0 Hz on the elastic nip) has its predicted
# windows at N = 10, 9, 8 (132.0–136.0, 146.5–151.5 and 165.0–171.0 rad/s). On its support the
# mating roll (alone: 200.0 Hz) and the upper roll share both coupled modes, 159.7 Hz and 268.1 Hz, the
# upper roll carrying 0.58 and 0.42 of their kinetic energy: both are coupled, neither roll's alone. Each
# mode has its own bands: the N = 9 window is gone, the `mating` mode opens N = 12 at 139.0–142.5 rad/s
# (and N = 13, 11, 10 at 130.0–131.0, 151.5–155.5, 167.0–171.5 rad/s; σ up to +1.6 1/s), the `core` mode
# N = 7 at 143.0–148.0 and N = 6 at 166.5–173.0 rad/s (weaker, σ up to +0.5 1/s). At 140 rad/s, where the
# predictor has no window on the fixed mating roll, it has one on this one.
#
# The explicit check agrees: the assessment at 140.5 rad/s (explicit modes 158.61 and 263.96 Hz) bars, the
# `mating` mode growing at 139.0–141.0 rad/s (σ = +0.76 … +1.15 1/s, ± 0.29–0.42 on the coarse and medium
# meshes) in its band N = 12 (ω_12 = 2π · 263.96/12 = 138.21 rad/s) while the `core` mode decays
# (−0.25 … −0.59 1/s) up to 142.5 rad/s. Of the (mode, speed) pairs that grow or decay beyond their
# uncertainty, the predictor's sign agrees at all 17. Its N = 12 window, 139.0–142.5 rad/s, holds the
# explicit growth at 139.0–141.0 rad/s, though the explicit mode's frequency is 1.6 % below the elastic
# nip's 268.1 Hz, which moves its band's resonance down; the predictor's peak rate, +1.55 1/s, lies above
# the explicit +1.15 1/s (as in docs/validation.md, "A mating roll on its own support").
