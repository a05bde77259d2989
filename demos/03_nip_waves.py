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

# # 3 · Nip waves in the cover
#
# The nip compresses the cover by ≈ 67 µm over a contact ≈ 5 mm wide; the cover's surface
# next to it bulges and ripples (paper Fig. 7: the cover surface around the nip). Elastic
# waves in the cover material (E0 = 3.52 GPa, ν = 0.35, ρ = 9000 kg/m³) travel at
#
# * c_d = √((λ + 2G)/ρ) ≈ 792 m/s (dilatational),
# * c_s = √(G/ρ) ≈ 380 m/s (shear) and c_R ≈ 0.93 c_s ≈ 355 m/s (Rayleigh, along a free
#   surface; Viktorov's c_R/c_s = (0.862 + 1.14ν)/(1 + ν)),
#
# 10–25 times faster than the surface speed ωR = 30.7 m/s at which the nip runs through
# the cover at 146.1 rad/s. A wave front needs only 0.8 ms at c_d to cover half the
# circumference (0.66 m), so the surface profiles have to be 0.1 ms apart to follow one.
#
# The run: the `default` case (round coarse mesh, load and speed ramped to 50 kN and 146.1 rad/s
# in 50 ms) to 79.5 ms, with 15 surface profiles 0.1 ms apart at the end. At 78.55 ms the
# lower cylinder is withdrawn (`contact.removal_time`): the first 6 profiles show the
# steadily rolling nip, the last 9 the waves sent out when the 50 kN nip force is
# released at once. Profiles are in the frame turning with the core (the material is at
# rest there and the nip moves backwards at ωR), relative to the core centre.
#
# Run time: about 10 s on one core.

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


OUT = io.demo_output("03_nip_waves")
print("outputs in", OUT)
# -

# +
T_PROFILES = np.round(0.0780 + 1e-4 * np.arange(15), 6)     # 78.0 ... 79.4 ms, 0.1 ms apart
T_RELEASE = 0.07855                                          # between the 6th and the 7th profile
END = 0.0795                                                 # (the nip is then half-way round, s ≈ L/2)
case = config.load_case("default", overrides=[
    f"end_time={END}", "output.xdmf_interval=0", "output.profile_interval=0",
    "output.profile_times=[" + ", ".join(f"{t:.6g}" for t in T_PROFILES) + "]",
    f"contact.removal_time={T_RELEASE}",
])
mat = case.material
c_d, c_s = mat.c_d, float(np.sqrt(mat.G0 / mat.density))
c_R = c_s * (0.862 + 1.14 * mat.nu) / (1.0 + mat.nu)
print(f"c_d = {c_d:.1f} m/s, c_s = {c_s:.1f} m/s, c_R = {c_R:.1f} m/s")
run_dir = OUT / "run"
t0 = time.perf_counter()
summary = run_case(case, run_dir)
print(f"run: {time.perf_counter() - t0:.0f} s wall, {summary['steps']} steps of {summary['dt']:.4g} s")
# -

cols = plots.read_time_series(run_dir / "timeseries.h5")
prof = plots.read_profiles(run_dir / "profiles.h5")
s, L, R = prof["s"], prof["circumference"], prof["outer_radius"]
tp = prof["t"]
nips = np.asarray(analysis.nip_body_coordinate(prof["theta"], R, L))
nipped = tp < T_RELEASE
omega = float(np.interp(tp[0], cols["t"], cols["omega"]))
print(f"{tp.size} profiles: {nipped.sum()} nipped ({1e3 * tp[0]:.2f}–{1e3 * tp[nipped][-1]:.2f} ms), "
      f"{(~nipped).sum()} after the release ({1e3 * tp[~nipped][0]:.2f}–{1e3 * tp[-1]:.2f} ms)")
print(f"ω = {omega} rad/s, ωR = {omega * R:.2f} m/s; the nip moves {1e3 * omega * R * 1e-4:.1f} mm "
      "through the material between profiles")

# ## The rolling nip
#
# `plots.plot_profiles` draws a nipped profile (the middle one of the six) with the nip
# (red, from θ) and the points where the disturbance away from the nip (|u_r − local
# median| > 30 % of its largest value, `analysis.front_distance`) ends on either side; with
# the neighbouring profiles it also draws the front distances from the nip against time.

paths = plots.plot_profiles(prof, cols, case, OUT, formats=("png",), profile_time=float(tp[nipped][2]))
for path in paths:
    display(Image(filename=str(path), width=800))

# In steady rolling the ripples are attached to the nip: `analysis.front_speed` over the
# six nipped profiles (front positions measured from the moving nip) finds no front that
# runs away from it: the distances jump around without a trend (R² ≈ 0.1), the ripples
# travel with the nip through the material.

for direction in (1, -1):
    try:
        fit = analysis.front_speed(tp[nipped], s, prof["ur"][nipped], direction=direction, nip=nips[nipped],
                                   circumference=L, exclude=0.01, baseline="local")
    except ValueError as err:
        print(f"direction {direction:+d}: {err}")
        continue
    print(f"direction {direction:+d}: front distance from the nip {np.round(1e3 * fit.distance, 0)} mm; "
          f"fit {fit.speed_rel_nip:.0f} m/s relative to the nip (R² = {fit.r2:.2f})")

# ## The released nip: wave fronts
#
# When the lower cylinder is withdrawn the compressed cover springs back and sends waves
# both ways round the roll. The source is at rest in the material (at the nip's position at
# the release), so the fronts are tracked from that fixed point (`nip=` a float).
# `analysis.front_speed` puts the front at the farthest point where the change of u_r
# since the last nipped profile exceeds a fraction `rel_threshold` of its largest value
# outside ±10 mm: the default 30 % follows the bulk of the disturbance, 10 % its leading
# part. (Much lower thresholds reach the noise floor of the profiles.)

# +
after = ~nipped
s_src = float(nips[nipped][-1] + (nips[after][0] - nips[nipped][-1]) * (T_RELEASE - tp[nipped][-1])
              / (tp[after][0] - tp[nipped][-1]))
ref = prof["ur"][nipped][-1]                                 # the last nipped profile
fits = {}
for thr in (0.3, 0.1):
    for direction in (1, -1):
        try:
            fit = analysis.front_speed(tp[after], s, prof["ur"][after], direction=direction, nip=s_src,
                                       circumference=L, exclude=0.01, baseline=ref, rel_threshold=thr)
        except ValueError as err:
            print(f"threshold {thr:g}, direction {direction:+d}: {err}")
            continue
        fits[(thr, direction)] = fit
        print(f"threshold {thr:4.2f}, direction {direction:+d}: {fit.speed_material:5.0f} ± {fit.stderr:3.0f} m/s "
              f"(R² {fit.r2:.3f}) = {fit.speed_material / c_d:.2f} c_d = {fit.speed_material / c_s:.2f} c_s")
speeds = {f"{thr:g}": float(np.mean([fits[(thr, d)].speed_material for d in (1, -1) if (thr, d) in fits]))
          for thr in (0.3, 0.1) if any((thr, d) in fits for d in (1, -1))}
print("mean of both directions:", {k: f"{v:.0f} m/s" for k, v in speeds.items()}, f"c_d = {c_d:.0f} m/s")
(OUT / "fronts.json").write_text(json.dumps(
    {"c_d": c_d, "c_s": c_s, "c_R": c_R, "release_s": T_RELEASE, "source_s": s_src, "front_speed_by_threshold": speeds,
     "fits": {f"{thr:g},{d:+d}": {k: v for k, v in f.to_dict().items() if k not in ("nip",)}
              for (thr, d), f in fits.items()}}, indent=2))
# -

# +
plt = plots.pyplot()  # matplotlib with the Agg backend, as the package's figures
d = (s - s_src + 0.5 * L) % L - 0.5 * L                      # distance from the source, −L/2 … L/2
order = np.argsort(d)
fig, (ax, axt) = plt.subplots(1, 2, figsize=(14, 5.5), gridspec_kw={"width_ratios": [3, 2]})
step = 4.0                                                    # µm between the curves
for j, k in enumerate(np.flatnonzero(after)):
    ax.plot(1e3 * d[order], 1e6 * (prof["ur"][k] - ref)[order] + step * j, lw=0.7,
            color=plt.cm.viridis(j / after.sum()))
    dt_k = tp[k] - T_RELEASE
    for sign in (1, -1):
        ax.plot(sign * 1e3 * c_d * dt_k, step * j, "|", color="C3", ms=12, mew=1.5)
        ax.plot(sign * 1e3 * c_s * dt_k, step * j, "|", color="C1", ms=12, mew=1.5)
    ax.annotate(f"{1e3 * dt_k:.2f} ms", (1e3 * 0.62 * L / 2, step * j + 0.6), fontsize=7)
ax.set_ylim(-2 * step, step * (after.sum() + 1))
ax.set_xlim(-1e3 * L / 2, 1e3 * L / 2)
ax.set_xlabel("distance from the released nip (mm)")
ax.set_ylabel(f"change of u_r since the release (µm), curves offset by {step:g} µm")
ax.set_title("after the release: red | at c_d t, orange | at c_s t", fontsize=10)
ax.grid(alpha=0.3)
for (thr, direction), fit in sorted(fits.items()):
    c = {0.3: "C0", 0.1: "C2"}[thr]
    m = "o" if direction > 0 else "s"
    axt.plot(1e3 * (fit.t - T_RELEASE), 1e3 * fit.distance, m, color=c, ms=4,
             label=f"{thr:g} of max, {'+s' if direction > 0 else '−s'}: {fit.speed_material:.0f} m/s")
x = np.array([0.0, tp[-1] - T_RELEASE])
axt.plot(1e3 * x, 1e3 * c_d * x, "--", color="C3", label=f"c_d = {c_d:.0f} m/s")
axt.plot(1e3 * x, 1e3 * c_s * x, ":", color="C1", label=f"c_s = {c_s:.0f} m/s")
axt.plot(1e3 * x, 1e3 * c_R * x, "-.", color="0.5", label=f"c_R = {c_R:.0f} m/s")
axt.set_xlabel("time since the release (ms)")
axt.set_ylabel("front distance (mm)")
axt.set_title("front distance vs time (analysis.front_speed)", fontsize=10)
axt.legend(fontsize=7)
axt.grid(alpha=0.3)
fig.tight_layout()
fig.savefig(OUT / "release_fronts.png", dpi=120)
plt.close(fig)
display(Image(filename=str(OUT / "release_fronts.png"), width=1000))
# -

# The fronts of the radial surface motion do not run at c_d: the bulk of the released
# disturbance (30 %) travels a little below the Rayleigh/shear speed (≈ 0.35–0.4 c_d), its
# leading part (10 %) at ≈ 0.45–0.6 c_d. Radial motion of the surface is carried mostly by surface
# and shear waves, and in a 7 mm layer bonded to a rigid core the guided waves are
# dispersive (the packet spreads between the orange and the red marks). A dilatational
# front at c_d carries too little radial surface displacement to stand out of the
# profiles' noise on this coarse mesh (2.3 mm surface elements).
