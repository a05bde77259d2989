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

# # 1 · The static nip and the nipped vertical eigenfrequency
#
# The upper roll (outer radius R = 0.21 m, a 7 mm polymer cover on a rigid core, 572 kg)
# is pressed with F = 50 kN onto a rigid lower cylinder (R_l = 0.4 m). Its core sits on a
# vertical spring k = 51.8 MN/m with a small dashpot. Pressed into the cover, the roll rests
# on the *nip*, a stiff contact spring k_n ≈ 1e9 N/m in parallel with k: the nipped roll
# vibrates vertically at f_n = √((k + k_n)/M) / 2π ≈ 210 Hz (Karttunen & von Hertzen:
# 70 µm static displacement, f_n ≈ 210 Hz). A multiple N of the rotation frequency f_r = ω/2π
# meets f_n at the speeds ω_N = 2π f_n/N: N = 9 at ω = 146.1 rad/s, where the paper finds barring,
# a vibration the cover's memory makes grow (docs/model.md).
#
# This notebook measures both numbers two ways on the `default` case's mesh, the **round coarse
# mesh** (64 identical sectors, 4736 elements):
#
# 1. the explicit FE model at rest (ω = 0) with an *elastic* cover (instantaneous modulus
#    E0 = 3.52 GPa, no Prony terms): the load is ramped to 50 kN in 5 ms, the core is
#    kicked down with 1.5 N s at 15 ms, and the free response is recorded to 0.1 s
#    (the run of `docs/validation.md`, V6/V7);
# 2. the static FE contact solve of `fenics_barring.nip` (the same mesh and contact,
#    solved exactly): deflection, nip stiffness k_n, modal mass and f_n.
#
# Run time: about 15 s on one core.

# +
import json
import logging
import sys
import time

import numpy as np
from IPython.display import Image, display

from fenics_barring import analysis, config, io, nip, plots
from fenics_barring.runner import run_case

logging.basicConfig(level=logging.WARNING, format="%(message)s", stream=sys.stdout, force=True)
logging.getLogger("fenics_barring").setLevel(logging.INFO)


OUT = io.demo_output("01_static_nip")
print("outputs in", OUT)
# -

# ## The explicit run: load ramp, kick, free response
#
# The overrides turn the shipped `default` case (round coarse mesh, 146.1 rad/s) into the
# nip experiment: no rotation, a 5 ms load ramp, the kick, an elastic cover
# (`material.g = k = tau = []`), a perfect roll (no out-of-roundness: the static
# solve below knows none) and the small-strain kinematics of the static solve
# (`solver.kinematics = "linear"`; with the default Green-Lagrange strain the nipped
# frequency comes out 1.5 % lower, 199.4 Hz against 202.4 Hz on this mesh: the
# St Venant-Kirchhoff law softens in the nip's compression). The time series is sampled
# every 20 µs.

# +
overrides = [
    "rotation.schedule=constant", "rotation.omega=0.0",
    "load.ramp_time=0.005", "load.kick_impulse=1.5", "load.kick_time=0.015",
    "end_time=0.1", "output.interval=2e-5", "output.xdmf_interval=0", "output.profile_interval=0",
    "material.g=[]", "material.k=[]", "material.tau=[]", "imperfection.cover_harmonics=[]",
    "solver.kinematics=linear",
]
case = config.load_case("default", overrides=overrides)
run_dir = OUT / "run"
t0 = time.perf_counter()
summary = run_case(case, run_dir)
print(f"explicit run: {time.perf_counter() - t0:.0f} s wall, {summary['steps']} steps of {summary['dt']:.3g} s")
for key in ("elements", "nodes", "static_displacement_um", "vertical_frequency_hz", "nip_half_width_mm",
            "max_rel_energy_error"):
    print(f"  {key:24s} {summary[key]:.6g}")
# -

# `static_displacement_um` is the mean core displacement over the free response
# (15–100 ms) and `vertical_frequency_hz` the FFT peak of that response
# (`analysis.dominant_frequency`: Hann window, zero-padded, parabolic peak). On this mesh the
# run gives 67.17 µm and 202.4 Hz (`docs/validation.md`: the free coarse mesh, 4748 elements,
# 67.15 µm and 200.7 Hz; the paper mesh 67.32 µm and 209.9 Hz).
#
# ## The static nip solve
#
# `nip.compute_nip` solves the same discrete contact problem at rest as a linear
# complementarity problem for 16 positions of the nip spread over one surface-node spacing
# (2.29 mm on this mesh). *Placement 0* is the explicit run above (lower cylinder straight
# below the roll at θ = 0); the *placement average* is what a rolling cover sees, as its
# nodes pass through the nip.

t0 = time.perf_counter()
res = nip.compute_nip(case)
print(f"static nip solve: {time.perf_counter() - t0:.1f} s")
print("\n".join(res.summary_lines()))

# +
rows = [
    ("explicit run at rest (FFT of the kicked response)", summary["static_displacement_um"],
     summary["vertical_frequency_hz"]),
    ("static solve, placement 0 (= the explicit run at rest)", 1e6 * res.deflection_placement0,
     res.frequency_placement0),
    ("static solve, placement average (rolling)", 1e6 * res.static_deflection, res.frequency),
    ("paper (ABAQUS, viscoelastic cover, paper mesh)", 70.0, 210.0),
]
print(f"{'':58s} {'δ (µm)':>9s} {'f_n (Hz)':>9s}")
for label, d, f in rows:
    print(f"{label:58s} {d:9.2f} {f:9.2f}")
print(f"\nexplicit vs static placement 0: δ "
      f"{summary['static_displacement_um'] / (1e6 * res.deflection_placement0) - 1:+.2%},"
      f" f_n {summary['vertical_frequency_hz'] / res.frequency_placement0 - 1:+.2%}")
print(f"k_n = {res.stiffness:.4g} N/m, k + k_n = {res.spring + res.stiffness:.4g} N/m, modal mass {res.mass:.2f} kg")
(OUT / "nip_comparison.json").write_text(json.dumps(
    {"explicit": {"static_displacement_um": summary["static_displacement_um"],
                  "vertical_frequency_hz": summary["vertical_frequency_hz"]},
     "static_placement0": {"static_displacement_um": 1e6 * res.deflection_placement0,
                           "vertical_frequency_hz": res.frequency_placement0},
     "static_rolling": {"static_displacement_um": 1e6 * res.static_deflection,
                        "vertical_frequency_hz": res.frequency, "nip_stiffness_n_per_m": res.stiffness}},
    indent=2))
# -

# At rest the explicit model and the exact static solve of the same nip agree to a few
# hundredths of a per cent. The rolling (placement-averaged) nip is stiffer on this coarse
# mesh (≈ 213 Hz): at rest only 3–4 surface nodes carry the load and their position
# matters; rolling averages it out. With the paper's viscoelastic cover and the default
# Green–Lagrange strain the rolling roll's nipped mode is 206.3 Hz (notebook 2).
#
# ## Core displacement
#
# `plots.plot_displacement` draws the core displacement (the 5 ms ramp to ≈ −67 µm, the
# kick at 15 ms) and the envelope of the free vibration; below it, a zoom on the free
# response with its spectrum. The free vibration, ≈ 10 µm, is mostly left by the fast load
# ramp through the nip (which stiffens as the load grows); the 1.5 N s kick alone would give
# 1.5 N s / 572 kg / (2π · 200 Hz) ≈ 2 µm. With an elastic cover at rest nothing but the
# support dashpot damps it: σ ≈ −c/2M = −84 / (2 · 572) = −0.073 1/s, 0.5 % over the 0.07 s
# after the kick, so the envelope is flat once the ramp's transient has passed and the figure
# says that no exponential decay fits it (a rate is drawn only where its fit has R² ≥ 0.9).

cols = plots.read_time_series(run_dir / "timeseries.h5")
paths = plots.plot_displacement(cols, case, OUT, formats=("png",))
display(Image(filename=str(paths[0]), width=700))

# +
plt = plots.pyplot()  # matplotlib with the Agg backend, as the package's figures
t, y = cols["t"], cols["y"]
free = t >= case.load.kick_time
fig, (ax, axf) = plt.subplots(1, 2, figsize=(12, 4))
ax.plot(1e3 * t[free], 1e6 * y[free], lw=0.8)
ax.axhline(-1e6 * res.deflection_placement0, color="C3", ls="--", lw=1, label="static solve, placement 0")
ax.set_xlabel("time (ms)")
ax.set_ylabel("core displacement (µm)")
ax.set_title("free response after the kick")
ax.legend(loc="lower right", fontsize=8, framealpha=0.9)
ax.grid(alpha=0.3)
yf = y[free] - y[free].mean()
n = 16 * yf.size
spec = np.abs(np.fft.rfft(yf * np.hanning(yf.size), n))
freq = np.fft.rfftfreq(n, t[1] - t[0])
band = freq < 600
axf.plot(freq[band], spec[band] / spec[band].max(), lw=1)
axf.axvline(summary["vertical_frequency_hz"], color="C0", ls=":",
            label=f"explicit {summary['vertical_frequency_hz']:.1f} Hz")
axf.axvline(res.frequency_placement0, color="C3", ls="--",
            label=f"static, placement 0 {res.frequency_placement0:.1f} Hz")
axf.axvline(res.frequency, color="C2", ls="--", label=f"static, rolling {res.frequency:.1f} Hz")
axf.set_xlabel("frequency (Hz)")
axf.set_ylabel("normalised amplitude")
axf.legend(fontsize=8)
axf.grid(alpha=0.3)
fig.tight_layout()
fig.savefig(OUT / "free_response.png", dpi=120)
plt.close(fig)
display(Image(filename=str(OUT / "free_response.png"), width=900))
print("dominant frequency re-computed here:",
      f"{analysis.dominant_frequency(t[free], y[free], fmin=20.0):.2f} Hz")
