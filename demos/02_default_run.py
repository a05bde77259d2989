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

# # 2 · The default run: a forced N = 9 resonance
#
# Barring is the self-excited vertical vibration of a polymer-covered roll: each time a
# point of the cover passes the nip it is compressed, and the viscoelastic cover
# remembers it, so the nip force carries an imprint of earlier revolutions. When a
# multiple N of the rotation frequency f_r = ω/2π meets the nipped vertical
# eigenfrequency f_n ≈ 209 Hz, the imprint and the vibration can reinforce each other and an
# N-sided *polygon* pattern grows on the cover. Karttunen & von Hertzen find N = 9 at
# ω = 146.1 rad/s (f_r = 23.25 Hz, 9 f_r = 209 Hz ≈ f_n ≈ 210 Hz). In this model the
# paper's cover does not bar (`docs/validation.md`, "Does the paper's cover bar?").
#
# The shipped `default` case is a *forced* resonance instead: a stated 0.1 µm nine-lobed
# out-of-roundness of the cover passes the nip at 9 f_r = 209.3 Hz, 3 Hz above the nipped
# vertical mode (206.3 Hz on this mesh), and forces a steady N = 9 vibration. This notebook
# runs it — round coarse mesh (64 identical sectors, 4736 elements), 10-term Prony cover, the
# load (50 kN, 333 kN/m) and the speed (146.1 rad/s, 1841 m/min at the surface) both ramped
# in 50 ms — shortened to 0.6 s of simulated time, and looks at
#
# * the core displacement and the waterfall of its short-time spectra (paper Figs. 4, 6),
# * the dominant frequency and the polygon number N = f / f_r,
# * the cover's outer surface u_r(s) (`profiles.h5`) and its harmonic content,
# * an off-screen render of the deformed cover at the nip.
#
# The core's vibration is two lines that beat: the steady 9 f_r line the out-of-roundness
# forces (3.14 µm in the 1-s default run, `docs/validation.md`, "Round meshes and forcing")
# and the free vibration the load ramp leaves at the nipped mode, which decays at
# σ ≈ −1.7 1/s. Neither grows.
#
# Run time: about 1 minute on an idle core (591 s measured beside three other jobs on 2 cores).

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


OUT = io.demo_output("02_default_run")
print("outputs in", OUT)
# -

# ## The run
#
# `end_time = 0.6 s`; the cover fields (XDMF, for ParaView and the render below) only at
# t = 0 and at 0.59 s, the last surface profile's time (`output.xdmf_interval = 0.59`: the last
# record of a run comes up to one output interval before its end); surface profiles every 10 ms
# (the default case's `output.profile_interval`).

END = 0.6
case = config.load_case("default", overrides=[f"end_time={END}", "output.xdmf_interval=0.59"])
OMEGA = case.rotation.omega[-1]
run_dir = OUT / "run"
t0 = time.perf_counter()
summary = run_case(case, run_dir)
print(f"run: {time.perf_counter() - t0:.0f} s wall, {summary['steps']} steps of {summary['dt']:.4g} s, "
      f"energy error {summary['max_rel_energy_error']:.2g}")
print(f"static displacement {summary['static_displacement_um']:.2f} µm (paper 70 µm), "
      f"nip half-width {summary['nip_half_width_mm']:.2f} mm")

# ## Core displacement and waterfall
#
# The upper panel is the core's vertical displacement (µm) with ω (rad/s); the lower one
# its vibration amplitude (half peak-to-peak, µm). The waterfall (`plots.plot_waterfall`,
# `analysis.waterfall`) is a sequence of Hann-windowed amplitude spectra over the nipped
# phase; the dashed lines on the spectrogram are the polygon orders N f_r(t).

cols = plots.read_time_series(run_dir / "timeseries.h5")
info = {}
for path in plots.plot_displacement(cols, case, OUT, formats=("png",), info=info):
    display(Image(filename=str(path), width=700))
for path in plots.plot_waterfall(cols, case, OUT, formats=("png",), info=info):
    display(Image(filename=str(path), width=1000))
print(json.dumps(info.get("waterfall", {}), indent=1))

# ## Dominant frequency and polygon number
#
# Over the second half of the run (0.3–0.6 s) the dominant frequency f of the core vibration
# (FFT peak, `analysis.dominant_frequency`) and N = f / f_r (`analysis.polygon_number`). A
# 0.3 s record resolves 3.3 Hz, so the peak lies between the forced line (209.3 Hz) and the
# free vibration (206.3 Hz) it beats with, nearer the stronger line (this run: 209.85 Hz,
# N = 9.02); `python -m fenics_barring line RUN_DIR --free` fits the two apart.

t, y = cols["t"], cols["y"]
sel = t >= 0.3
f_dom = analysis.dominant_frequency(t[sel], y[sel], fmin=20.0)
f_r = analysis.rotation_frequency(OMEGA)
N = float(analysis.polygon_number(f_dom, OMEGA))
amp = analysis.amplitude_at(t, y, [0.35, 0.45, 0.55])
print(f"ω = {OMEGA} rad/s: f_r = {f_r:.3f} Hz")
print(f"dominant frequency f = {f_dom:.2f} Hz  ->  polygon number N = f / f_r = {N:.3f}  (paper: 9, f_n ≈ 210 Hz)")
print("vibration semi-amplitude at 0.35 / 0.45 / 0.55 s:", ", ".join(f"{1e6 * a:.3f} µm" for a in amp))

# ## The cover's outer surface
#
# `profiles.h5` holds the radial displacement u_r(s, t) of the outer surface (m) in the
# frame turning with the core, relative to the core centre. In the body frame the material
# is at rest and the nip travels backwards at ωR ≈ 30.7 m/s, at s_nip = R((−π/2 − θ) mod 2π).
# While the roll is nipped the indentation (≈ 67 µm deep, ≈ 5 mm wide) dominates every
# harmonic of the profile (it is narrow, so its spectrum is flat), so the harmonic content
# below is taken with ±20 mm around the nip left out: what remains is the ripple field
# around the nip (notebook 3), the recovery behind it and any polygonal pattern. u_r is a
# displacement: the stated out-of-roundness of the reference geometry is not in it, and its
# order-9 harmonic is where a pattern the cover keeps would show.

# +
prof = plots.read_profiles(run_dir / "profiles.h5")
s, L, R = prof["s"], prof["circumference"], prof["outer_radius"]
k = prof["t"].size - 1
u = prof["ur"][k]
s_nip = float(analysis.nip_body_coordinate(prof["theta"][k], R, L))
dist = np.abs((s - s_nip + 0.5 * L) % L - 0.5 * L)
away = dist > 0.02
h_all = analysis.harmonic_content(s, u, nmax=30, circumference=L)
h = analysis.harmonic_content(s[away], u[away], nmax=30, circumference=L)
print(f"profile at t = {prof['t'][k]:.4f} s: nip at s = {s_nip:.4f} m, min u_r = {1e6 * u.min():.1f} µm")
print(f"whole profile: rms {1e6 * h_all.rms:.3f} µm, "
      f"A_1..A_12 = {np.round(1e6 * h_all.amplitudes[:12], 3)} µm (flat: the nip)")
print(f"nip left out:  rms {1e6 * h.rms:.3f} µm, dominant n = {h.dominant}, "
      f"A_9 = {1e3 * 1e6 * h.amplitudes[8]:.1f} nm")
# history of the order-9 content over the run (nip left out)
a9 = []
for j in range(prof["t"].size):
    sn = float(analysis.nip_body_coordinate(prof["theta"][j], R, L))
    keep = np.abs((s - sn + 0.5 * L) % L - 0.5 * L) > 0.02
    a9.append(analysis.harmonic_content(s[keep], prof["ur"][j][keep], nmax=30, circumference=L).amplitudes[8])
a9 = np.array(a9)

plt = plots.pyplot()  # matplotlib with the Agg backend, as the package's figures
fig = plt.figure(figsize=(13, 8))
ax = fig.add_subplot(2, 2, 1)
ax.plot(s, 1e6 * u, lw=0.8, color="k")
ax.axvline(s_nip, color="C3", lw=1)
ax.axvspan(s_nip - 0.02, s_nip + 0.02, color="C3", alpha=0.1, label="nip ± 20 mm")
ax.set_xlabel("body-frame circumferential coordinate s (m)")
ax.set_ylabel("u_r relative to the core (µm)")
ax.set_title(f"outer surface at t = {prof['t'][k]:.3f} s")
ax.legend(fontsize=8)
ax.grid(alpha=0.3)
axp = fig.add_subplot(2, 2, 2, projection="polar")
uu = np.where(away, u, np.nan)
axp.plot(np.append(s, s[0] + L) / R, 1e6 * np.append(uu, uu[0]), lw=0.9)
axp.plot([s_nip / R], [1e6 * np.nanmin(uu)], "v", color="C3", label="nip")
lo, hi = 1e6 * np.nanmin(uu), 1e6 * np.nanmax(uu)
span = max(hi - lo, 1e-3)
axp.set_rorigin(lo - 2 * span)
axp.set_ylim(lo - 0.1 * span, hi + 0.1 * span)
axp.set_title(f"polar: u_r from {lo:.2f} to {hi:.2f} µm (origin offset), nip ± 20 mm left out", fontsize=9)
axp.set_yticklabels([])
axp.tick_params(labelsize=7)
axh = fig.add_subplot(2, 2, 3)
colors = ["C3" if n == 9 else "C0" for n in h.orders]
axh.bar(h.orders, 1e3 * 1e6 * h.amplitudes, color=colors)
axh.set_xlabel("harmonic n (humps around the circumference)")
axh.set_ylabel("amplitude (nm)")
axh.set_title("harmonic content, nip left out (n = 9 in red)", fontsize=9)
axh.grid(alpha=0.3, axis="y")
axa = fig.add_subplot(2, 2, 4)
axa.plot(prof["t"], 1e3 * 1e6 * a9, "o-", ms=3)
axa.set_xlabel("time (s)")
axa.set_ylabel("A_9 of the surface (nm)")
axa.set_title("order-9 surface content over the run", fontsize=9)
axa.grid(alpha=0.3)
fig.tight_layout()
fig.savefig(OUT / "surface_harmonics.png", dpi=120)
plt.close(fig)
display(Image(filename=str(OUT / "surface_harmonics.png"), width=1000))
# -

# ## The deformed cover at the nip (pyvista, off screen)
#
# The last snapshot of `cover.xdmf` (`io.read_snapshot`) holds the reference mesh, the
# body- and lab-frame displacements and the von Mises stress of every cell;
# `plots.cover_frame` turns it into the lab frame, relative to the core. Each node's change
# of distance from the core centre is magnified 30 times, and the lower cylinder is drawn
# through the same map, so the magnified dent touches it instead of crossing it.
# `plots.render_cover` renders in a child process (VTK and dolfinx do not share a process
# well); `python -m fenics_barring plot RUN_DIR` draws the same picture as `cover_nip.png`.

# +
snap = io.read_snapshot(run_dir / "cover.xdmf")
frame = plots.cover_frame(snap, case)
png = plots.render_cover(frame["mesh_points"], frame["triangles"], frame["displacement"], frame["cell_values"],
                         OUT / "cover_nip.png", magnify=30.0, centre=frame["centre"], lower=frame["lower"],
                         focus=(0.0, frame["centre"][1] - R, 0.03), title=f"t = {snap['t']:.4f} s",
                         window_size=(1200, 900))
print(f"snapshot t = {snap['t']:.4f} s, θ = {frame['theta']:.1f} rad; von Mises stress up to "
      f"{snap['von_mises'].max() / 1e6:.1f} MPa -> {png}")
display(Image(filename=str(png), width=700))
# -

# The core vibrates at N = 9 (f ≈ 209 Hz = 9 f_r), and its amplitude beats (this run:
# 3.14, 2.46 and 4.19 µm at 0.35, 0.45 and 0.55 s) without growing: the forced line beside
# the decaying free vibration. The cover surface, away from the nip, holds tens of nanometres
# of ripples over every order n = 1–30 with no 9-lobed pattern standing out, and its order-9
# content scatters between 5 and 70 nm without a trend: the forced vibration leaves no
# nine-lobed pattern in 0.6 s (`docs/validation.md`, "Regeneration, measured directly": a
# nanometre-size pattern after 10 s, not the paper's 3.5 µm after 60 s).

results = {"dominant_frequency_hz": f_dom, "rotation_frequency_hz": f_r, "polygon_number": N,
           "amplitude_um": (1e6 * amp).tolist(), "surface_A9_nm": 1e9 * float(h.amplitudes[8]),
           "surface_dominant_n": h.dominant, "static_displacement_um": summary["static_displacement_um"],
           "waterfall": info.get("waterfall")}
(OUT / "forced_resonance.json").write_text(json.dumps(results, indent=2))
print(json.dumps(results, indent=1))
