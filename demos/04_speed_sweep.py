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

# # 4 · A small speed sweep around the N = 9 barring speed
#
# The roll vibrates most where a multiple of the rotation frequency meets the nipped
# eigenfrequency: N f_r = f_n, i.e. at the barring speeds ω_N = 2π f_n / N. With
# f_n ≈ 209 Hz, ω_9 ≈ 146 rad/s (paper: polygon number 9 at 146.1 rad/s, amplitude vs
# speed in Fig. 9, measured at 12 s and 15 s).
#
# Here: three short runs of the `default` case (coarse mesh, 50 kN and the speed both
# ramped in 50 ms) at ω = 140, 146.1 and 152 rad/s, 0.35 s each, each in its own
# subdirectory of one sweep directory; then `plots.plot_sweep` on that directory, which
# measures the vibration semi-amplitude of every run at the chosen times
# (`analysis.amplitude_at`, 4 periods around each time) and marks ω_N from the runs'
# nipped frequency (`summary.json`: `vertical_frequency_hz`). The paper's times (12 s,
# 15 s) are far beyond these runs, so the sweep times are set to 0.2 s and 0.3 s.
#
# 0.35 s is short: the vibration at f_n excited by the ramps (≈ 3 µm) is still decaying,
# and how fast it decays depends on the speed — the cover's memory of the previous
# revolutions acts on it. Only later does the N f_r response to the coarse mesh's small
# out-of-roundness take over, amplified at the resonance (`docs/validation.md`: over 1 s
# the amplitude at 0.95 s peaks at ≈ 146 rad/s).
#
# Run time: about 1.5 minutes on one core (3 × 25 s).

# +
import json
import logging
import sys
import time

import numpy as np
from IPython.display import Image, display

from fenics_barring import analysis, config, io, plots

from fenics_barring.runner import run_case

logging.basicConfig(level=logging.WARNING, format="%(message)s", stream=sys.stdout, force=True)
logging.getLogger("fenics_barring").setLevel(logging.INFO)


OUT = io.demo_output("04_speed_sweep")
print("outputs in", OUT)
# -

# ## The runs
#
# Each run is the default case with `rotation.omega = [0, ω]` (the ramp to ω in 50 ms),
# no XDMF and no surface profiles.

# +
SPEEDS = (140.0, 146.1, 152.0)     # rad/s
END = 0.35                          # s
TIMES = (0.2, 0.3)                  # s, the sweep's amplitude times
sweep_dir = OUT / "sweep"
summaries = {}
for w in SPEEDS:
    case = config.load_case("default", overrides=[
        f"rotation.omega=[0.0, {w}]", f"end_time={END}", "output.xdmf_interval=0", "output.profile_interval=0"])
    t0 = time.perf_counter()
    summaries[w] = run_case(case, sweep_dir / f"omega_{w:.1f}")
    sm = summaries[w]
    print(f"ω = {w:6.1f} rad/s: {time.perf_counter() - t0:4.0f} s wall, f_n = {sm['vertical_frequency_hz']:.2f} Hz, "
          f"static displacement {sm['static_displacement_um']:.2f} µm, energy error {sm['max_rel_energy_error']:.1e}")
# -

# ## Amplitude vs speed
#
# `plots.plot_sweep` reads the run directories (`plots.read_sweep`: one subdirectory with
# a `timeseries.h5` per speed) and draws the amplitude at each of `times` against ω, with
# the barring speeds ω_N = 2π f_n / N in the plotted range.

paths = plots.plot_sweep(sweep_dir, OUT, formats=("png",), times=TIMES)
display(Image(filename=str(paths[0]), width=700))
omega, amps, source = plots.read_sweep(sweep_dir, times=TIMES)
sweep_info = json.loads((OUT / "sweep_analysis.json").read_text())
print("source:", source)
print(f"{'ω (rad/s)':>10s}" + "".join(f"{f'A({t:g} s) µm':>14s}" for t in amps))
for i, w in enumerate(omega):
    print(f"{w:10.1f}" + "".join(f"{1e6 * a[i]:14.3f}" for a in amps.values()))
fn = sweep_info.get("fn_hz")
print(f"f_n (median of the runs) = {fn:.2f} Hz -> ω_9 = 2π f_n / 9 = "
      f"{analysis.resonance_speeds(fn, [9])[0]:.2f} rad/s")

# ## The three responses
#
# The core displacement about its mean (the load ramp and the static deflection removed
# with a one-period moving average) with its envelope, and per run the dominant frequency
# and polygon number over 0.15–0.35 s and the envelope's exponential rate σ over
# 0.1–0.33 s (`analysis.fit_growth`; σ < 0: decaying), shown where its R² reaches
# `analysis.FIT_R2_MIN`.

# +
plt = plots.pyplot()  # matplotlib with the Agg backend, as the package's figures
fig, axes = plt.subplots(len(SPEEDS), 1, figsize=(10, 2.4 * len(SPEEDS)), sharex=True, sharey=True)
rows = []
for ax, w in zip(axes, SPEEDS):
    cols = plots.read_time_series(sweep_dir / f"omega_{w:.1f}" / "timeseries.h5")
    t, y = cols["t"], cols["y"]
    te, env = analysis.amplitude_envelope(t, y)
    sel = t >= 0.15
    f = analysis.dominant_frequency(t[sel], y[sel], fmin=20.0)
    N = float(analysis.polygon_number(f, w))
    g = analysis.fit_growth(te, env, 0.1, 0.33)
    fast = y - np.convolve(y, np.ones(48) / 48, mode="same")       # ≈ one 209 Hz period at 0.1 ms sampling
    ax.plot(t[50:-50], 1e6 * fast[50:-50], lw=0.5)
    ax.plot(te, 1e6 * env, color="C3", lw=1)
    rate = (f"σ = {g.sigma:.2f} 1/s (R² {g.r2_exp:.2f})" if analysis.fits(g.r2_exp)
            else f"no exponential growth or decay (R² {g.r2_exp:.2f} < {analysis.FIT_R2_MIN:g})")
    ax.set_title(f"ω = {w} rad/s: f = {f:.1f} Hz, N = f/f_r = {N:.2f}, {rate}", fontsize=9)
    ax.set_ylabel("y − mean (µm)")
    ax.grid(alpha=0.3)
    rows.append({"omega": w, "dominant_frequency_hz": f, "polygon_number": N, "sigma_per_s": g.sigma,
                 "amplitude_um": {f"{tk:g}": 1e6 * float(amps[tk][list(omega).index(w)]) for tk in amps}})
axes[-1].set_xlabel("time (s)")
axes[0].set_ylim(-3, 3)
fig.tight_layout()
fig.savefig(OUT / "responses.png", dpi=120)
plt.close(fig)
display(Image(filename=str(OUT / "responses.png"), width=800))
for r in rows:
    print(f"ω = {r['omega']:6.1f} rad/s: f = {r['dominant_frequency_hz']:.2f} Hz, N = {r['polygon_number']:.3f}, "
          f"σ = {r['sigma_per_s']:+.2f} 1/s, amplitudes "
          + ", ".join(f"{v:.3f} µm at {k} s" for k, v in r["amplitude_um"].items()))
(OUT / "sweep_summary.json").write_text(json.dumps({"fn_hz": fn, "runs": rows}, indent=2))
# -

# All three runs vibrate at f_n ≈ 209 Hz, the nipped eigenfrequency, whatever the speed:
# N = f/f_r is 9.0 only at 146.1 rad/s, where 9 f_r = 209.2 Hz meets f_n (at 140 and
# 152 rad/s, 9 f_r = 200.5 and 217.7 Hz). In these first 0.35 s the ramp transient at f_n
# decays several times faster at 146.1 rad/s than at 140 or 152 rad/s, so at 0.2–0.3 s
# the sweep shows a *dip* at ω_9, not yet the paper's peak: once the transient has gone
# (≈ 0.3 s) the N = 9 vibration grows at the resonance (notebook 2: 0.4 → 1.6 µm from
# 0.35 to 0.55 s), and a sweep measured at ≈ 1 s peaks at ≈ 146 rad/s
# (`docs/validation.md`: 7 speeds, 1 s each; the paper measures at 12 s and 15 s).
