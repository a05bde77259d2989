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

# # 4 · A small speed sweep around the N = 9 resonance
#
# The roll vibrates most where a multiple of the rotation frequency meets the nipped
# eigenfrequency: N f_r = f_n, i.e. at the resonance speeds ω_N = 2π f_n / N. With
# f_n ≈ 209 Hz, ω_9 ≈ 146 rad/s (paper: polygon number 9 at 146.1 rad/s, amplitude vs
# speed in Fig. 9, measured at 12 s and 15 s).
#
# Here: three short runs of the `default` case (round coarse mesh, the stated 0.1 µm
# nine-lobed out-of-roundness, 50 kN and the speed both ramped in 50 ms) at ω = 140, 146.1 and
# 152 rad/s (1764, 1841 and 1915 m/min at the surface), 0.35 s each, each in its own
# subdirectory of one sweep directory; then `plots.plot_sweep` on that directory, which
# measures the vibration semi-amplitude of every run at the chosen times
# (`analysis.amplitude_at`, 4 periods around each time) and marks ω_N from the runs'
# nipped frequency (`summary.json`: `vertical_frequency_hz`). The paper's times (12 s,
# 15 s) are far beyond these runs, so the sweep times are set to 0.2 s and 0.3 s.
#
# 0.35 s is short: the vibration at the nipped mode excited by the ramps (≈ 3 µm) is still
# decaying, and the out-of-roundness forces a steady line at 9 f_r beside it, largest where
# 9 f_r comes near the nipped mode: a forced resonance. The two beat, so the amplitude at a
# given time also depends on the beat's phase; the fit below separates them. The report's
# sweep (`docs/validation.md`, "Fig. 9": 11 speeds on the free coarse mesh, 1 s each, read at
# 0.6 s and 0.9 s) peaks at the grid point 146.0 rad/s.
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
# the resonance speeds ω_N = 2π f_n / N in the plotted range.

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
# and polygon number over 0.15–0.35 s and, over 0.1–0.35 s, the fit of a free vibration
# (growth rate σ, σ < 0: decaying) beside a steady line at 9 f_r
# (`analysis.free_vibration_fit`): the envelope alone is a beat of the two, and an exponential
# fitted to it would not be a growth rate.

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
    fit = analysis.free_vibration_fit(cols, config.load_case("default", overrides=[
        f"rotation.omega=[0.0, {w}]", f"end_time={END}"]), t0=0.1, t1=END)
    fast = y - np.convolve(y, np.ones(48) / 48, mode="same")       # ≈ one 209 Hz period at 0.1 ms sampling
    ax.plot(t[50:-50], 1e6 * fast[50:-50], lw=0.5)
    ax.plot(te, 1e6 * env, color="C3", lw=1)
    ax.set_title(f"ω = {w} rad/s: f = {f:.1f} Hz, N = f/f_r = {N:.2f}; free vibration σ = {fit.sigma:.2f} 1/s, "
                 f"9 f_r line {1e6 * fit.forced_amplitude:.2f} µm (R² {fit.r2:.4f})", fontsize=9)
    ax.set_ylabel("y − mean (µm)")
    ax.grid(alpha=0.3)
    rows.append({"omega": w, "dominant_frequency_hz": f, "polygon_number": N, "sigma_per_s": fit.sigma,
                 "free_frequency_hz": fit.f, "forced_line_um": 1e6 * fit.forced_amplitude,
                 "amplitude_um": {f"{tk:g}": 1e6 * float(amps[tk][list(omega).index(w)]) for tk in amps}})
axes[-1].set_xlabel("time (s)")
axes[0].set_ylim(-6, 6)
fig.tight_layout()
fig.savefig(OUT / "responses.png", dpi=120)
plt.close(fig)
display(Image(filename=str(OUT / "responses.png"), width=800))
for r in rows:
    print(f"ω = {r['omega']:6.1f} rad/s: f = {r['dominant_frequency_hz']:.2f} Hz, N = {r['polygon_number']:.3f}, "
          f"σ = {r['sigma_per_s']:+.2f} 1/s, 9 f_r line {r['forced_line_um']:.2f} µm, amplitudes "
          + ", ".join(f"{v:.3f} µm at {k} s" for k, v in r["amplitude_um"].items()))
(OUT / "sweep_summary.json").write_text(json.dumps({"fn_hz": fn, "runs": rows}, indent=2))
# -

# The free vibration is the nipped mode at every speed (206.3 Hz on this mesh) and decays at
# every speed (this run: σ = −1.72, −1.66 and −1.93 1/s at 140, 146.1 and 152 rad/s): the
# paper's cover is not self-excited. The 9 f_r line is largest at 146.1 rad/s, where
# 9 f_r = 209.3 Hz lies 3 Hz above the mode (this run: 1.72, 3.16 and 0.82 µm; at 140 and
# 152 rad/s 9 f_r = 200.5 and 217.7 Hz): the forced resonance the sweep's peak is. The
# dominant frequency lies between the two lines, nearer the stronger one, and N = f/f_r is
# ≈ 9 only at 146.1 rad/s. The marked ω_9 comes from the runs' `vertical_frequency_hz`, the
# FFT peak of that beat (median 207.0 Hz, ω_9 = 144.5 rad/s); the mode's own 206.3 Hz gives
# 144.0 rad/s. The paper measures its sweep at 12 s and 15 s.
