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

# # 5 · A cover from its DMA sweep: data → Prony series → barring map → verdict
#
# A cover supplier gives storage and loss modulus against frequency at several temperatures, not
# Prony terms; the roll runs warmer than the lab. This notebook takes such a sweep to a barring
# verdict (docs/materials.md):
#
# 1. the raw sets of `docs/cases/dma-sweep-raw.csv`: a synthetic sweep made by
#    `docs/cases/dma_example.py` from a stated cover (the paper's Prony series at 30 °C, WLF
#    C1 = 8.86, C2 = 101.6 K), 10 temperatures 0 … 90 °C, 0.1 … 100 Hz, with 0.5 % / 2 % scatter on
#    E′ / E″, so that every fitted number can be held against the truth;
# 2. `python -m fenics_barring material fit`: master curve at 30 °C and shift factors (all sets
#    shifted at once, E′ and E″ together), WLF fit accepted by its RMS in decades, Prony series, the
#    `[material]` section for an operating temperature of 40 °C;
# 3. the predictor's map (docs/predictor.md) of the fitted cover at 30 °C and at 40 °C on the
#    shipped default roll (round coarse mesh);
# 4. `python -m fenics_barring assess` (docs/assess.md) on the cover at 40 °C: explicit runs over
#    the N = 9 band, its deciding speeds checked on the medium mesh and at half the step, and the verdict.
#
# Run time: 4.8 min of wall time on an idle 2-core machine, 4.6 of them the assessment (60-ms explicit
# runs, two at a time: six on the coarse mesh, the deciding speed on the medium mesh and at half the
# step, and the 1-s run that checks the forced response; on a fresh clone numba first compiles the
# kernels of the fitted cover, ≈ 1 min).

# +
import json
import logging
import sys
import tomllib
from pathlib import Path

import numpy as np
from IPython.display import Image, Markdown, display

from fenics_barring import cli, config, io, plots, predict
from fenics_barring.cover_data import files
from fenics_barring.material import wlf_log_shift

logging.basicConfig(level=logging.WARNING, format="%(message)s", stream=sys.stdout, force=True)
logging.getLogger("fenics_barring").setLevel(logging.INFO)

OUT = io.demo_output("05_cover_from_dma")
ROOT = Path(cli.__file__).resolve().parents[1]
DATA = ROOT / "docs" / "cases" / "dma-sweep-raw.csv"
T_REF, T_RUN = 30.0, 40.0          # °C: the master curve's temperature, the roll's
STATED = {"C1": 8.86, "C2": 101.6}  # the WLF law the sweep was made with (docs/cases/dma_example.py)
print("outputs in", OUT)
# -

# ## 1 · The raw sets
#
# pyvisco's layout: names `f,E_stor,E_loss,T,Set`, units `Hz,MPa,MPa,C,-`; each `Set` is one
# temperature (the temperature drifts by ±0.1 °C within a set; the set's mean is used). Cold sets
# are stiff and barely lossy, warm ones soft: time–temperature superposition slides them along
# log f into one master curve.

# +
print("".join(DATA.read_text().splitlines(keepends=True)[:5]), "...")
raw = files.read_test_data(DATA)
plt = plots.pyplot()
fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4))
for T in np.unique(raw.T):
    part = raw.take(raw.T == T)
    a1.semilogx(part.x, part.stor / 1e6, "o-", ms=3, label=f"{T:.0f} °C")
    a2.semilogx(part.x, part.loss / 1e6, "o-", ms=3)
a1.set_ylabel("E′ (MPa)"), a2.set_ylabel("E″ (MPa)")
for ax in (a1, a2):
    ax.set_xlabel("f (Hz)"), ax.grid(alpha=0.3)
a1.legend(fontsize=7, ncol=2)
fig.tight_layout()
fig.savefig(OUT / "raw_sets.png", dpi=110)
plt.close(fig)
display(Image(filename=str(OUT / "raw_sets.png"), width=800))
# -

# ## 2 · `material fit`
#
# ν is an input (a DMA sweep measures one modulus); k = g (`--bulk same`, the default: the bulk
# weights are the shear ones, as the paper takes them; `--bulk elastic` would keep K∞ = K0). The
# case file's header says which terms of the series the 0.1 … 100 Hz sweep at 40 °C measures, which
# rest on the shift of the other sets, and which are extrapolated. The fit: non-negative least
# squares on two relaxation times per decade,
# then the terms reduced while the largest and the RMS relative error stay within 0.5 % or 1.1 × the
# full fit's (scattered data), then a refinement of weights and times together.

# +
cover_file = OUT / "cover.toml"
status = cli.main(["material", "fit", str(DATA), "--nu", "0.35", "--reference-temperature", str(T_REF),
                   "--temperature", str(T_RUN), "--out", str(cover_file)])
assert status == 0
print(cover_file.read_text())
display(Image(filename=str(cover_file.with_suffix(".png")), width=900))
# -

# The fitted shift against the law the data were made with, and the fitted series against the
# stated one (the paper's) over the frequencies the master curve covers well:

# +
cover = tomllib.loads(cover_file.read_text())["material"]
a_fit = 10 ** wlf_log_shift(T_RUN, T_REF, cover["wlf_c1"], cover["wlf_c2"])
a_law = 10 ** wlf_log_shift(T_RUN, T_REF, STATED["C1"], STATED["C2"])
print(f"a_T({T_RUN:g} °C): fitted {a_fit:.4f}, stated law {a_law:.4f} ({100 * (a_fit / a_law - 1):+.2f} %)")
from fenics_barring.cover_data.prony import storage_loss
f = np.geomspace(1e-4, 1e4, 41)
w = 2 * np.pi * f
paper = storage_loss(3.5166e9, np.array(config.PAPER_PRONY_WEIGHTS), np.array(config.PAPER_PRONY_TAU), w)
fitted = storage_loss(cover["E0"], np.array(cover["g"]), np.array(cover["tau"]), w)
for name, a, b in zip(("E′", "E″"), fitted, paper):
    print(f"{name}: fitted / stated − 1 within {100 * np.max(np.abs(a / b - 1)):.2f} % over 1e-4 … 1e4 Hz")
# -

# ## 3 · The predictor's map at 30 °C and at 40 °C
#
# The shipped default roll (round coarse mesh) with the fitted `[material]`: once at the
# temperature of the fit (a_T = 1), once at 40 °C, where every τ_i is multiplied by a_T. The static
# nip (the FE kernel of the delay model) depends on E0 and ν only, so both maps share it.

# +
def case_with_cover(temperature):
    """The default case with the fitted cover at ``temperature`` (°C)."""
    data = config.load_case("default").to_dict()
    data["material"] = {**data["material"], **cover, "temperature": temperature}
    data["material"].pop("tau_bulk", None)
    data["name"] = f"dma-cover-{temperature:g}C"
    return config.case_from_dict(data)


OMEGAS = predict.parse_range("130:165:1")
maps = {}
for T in (T_REF, T_RUN):
    case = case_with_cover(T)   # run_predict logs its temperature and a_T
    maps[T] = predict.run_predict(case, OMEGAS, OUT / f"predict-{T:g}C", formats=("png",),
                                  cache_dir=OUT / "nip-cache")
display(Image(filename=str(OUT / f"predict-{T_RUN:g}C" / "stability_map.png"), width=900))
rows = []
for T, res in maps.items():
    m = res["map"]
    i = int(np.argmin(np.abs(np.array(m["omega"]) - 146.1)))
    peaks = {p["N"]: p["omega"] for p in res["resonance_peaks"]}
    rows.append({"T_C": T, "core_freq_hz": m["core_freq_hz"][i], "core_sigma": m["core_sigma"][i],
                 "peak_N9": peaks.get(9), "most_unstable": res["most_unstable"]})
    print(f"{T:g} °C: core root at {m['omega'][i]:g} rad/s {m['core_freq_hz'][i]:.2f} Hz, σ = {m['core_sigma'][i]:+.3f} 1/s; "
          f"most unstable root over 130–165 rad/s σ = {res['most_unstable']['sigma']:+.2e} 1/s "
          f"(N = {res['most_unstable']['N']}); resonance peaks ω*_N: "
          + ", ".join(f"N={n}: {w:.2f}" for n, w in sorted(peaks.items())))
(OUT / "maps.json").write_text(json.dumps(rows, indent=2))
# -

# ## 4 · The assessment of the cover at 40 °C
#
# `assess` over 142–144 rad/s, around the N = 9 resonance, with 60-ms explicit runs and the band
# scanned over ω_9 ± 0.5 rad/s only, to keep the notebook short (its defaults: 130–165 rad/s, 0.3-s
# runs, every band over ω_N ± 3 rad/s): it scans the band, checks its deciding speeds on the medium
# mesh and at half the step, classes each speed by the size of its growth rate against its
# uncertainty, and gives the verdict with the margins (docs/assess.md); the forced response of the
# default roll's stated imperfection is checked by a 1-s run at its resonance. The cover is passed as
# `--set material.KEY=VALUE` on the default case.

# +
def cover_sets(temperature):
    out = []
    for key, value in {**cover, "temperature": temperature}.items():
        text = "[" + ", ".join(repr(float(v)) for v in value) + "]" if isinstance(value, list) else repr(value)
        out += ["--set", f"material.{key}={text}"]
    return out


assess_dir = OUT / "assess-40C"
status = cli.main(["assess", "--case", "default", *cover_sets(T_RUN), "--omega", "142:144:1", "--end-time", "0.06",
                   "--scan-halfwidth", "0.5", "--workers", "2", "--out", str(assess_dir)])
assert status == 0
verdict = json.loads((assess_dir / "assessment.json").read_text())
print("verdict:", verdict["verdict"], "-", verdict["verdict_reason"])
display(Markdown((assess_dir / "report.md").read_text()))
# -

# ## What the temperature did
#
# At 40 °C every relaxation time is 0.16 of its 30 °C value: the cover's loss moves to higher
# frequencies, nearer the nipped vertical mode. In the measured run the predictor's core root
# at 146 rad/s (the map's speed nearest 146.1) went from 207.72 Hz, σ = −1.465 1/s (30 °C) to
# 205.14 Hz, σ = −1.609 1/s (40 °C): softer and better damped at f_n, and its N = 9 resonance
# peak ω*_9 moved from 144.93 to 142.92 rad/s. Every root decays at both temperatures, and the
# explicit runs agree: in the measured run the explicit nipped frequency was 204.47 Hz (ω_9 =
# 142.75 rad/s), the five scanned speeds 142–144 rad/s decayed at σ = −1.83 … −1.88 1/s (± 0.21,
# coarse mesh) and the case's 146.1 rad/s at −1.62 ± 0.20 1/s (medium mesh), so the verdict for
# this cover at 40 °C is "no barring" (checked on the coarse and medium meshes). The forced N = 9
# line of the default roll's 0.1 µm out-of-roundness at the explicit resonance, 142.66 rad/s, is
# 19.1 µm in the 1-s explicit check, against the predictor's 35.3 µm at its own, sharp peak
# 0.4 rad/s away: the predicted forced amplitude is twice the explicit one here, which does not
# touch the verdict (self-excitation and forced response are separate answers). The verdict
# rests on the fitted series; the figure and the case file of step 2 are where to see whether the fit can carry it (its error over the
# data, the shifts' uncertainty, the WLF law's RMS in decades, the terms that are
# extrapolated). It rests on the bulk weights too, which a DMA sweep does not measure: with
# `--bulk elastic` (K∞ = K0) the core root at 40 °C and 146 rad/s is 208.55 Hz, σ = −0.537 1/s
# and ω*_9 145.60 rad/s (docs/materials.md).
