"""Which ingredient changes the answer: the default case's variations at 146.1 rad/s (docs/validation.md).

Each variation is the shipped ``default`` case (paper cover, round 64-sector coarse mesh, a
stated 0.1 µm nine-lobed out-of-roundness, 146.1 rad/s after a 50 ms ramp) run to 0.6 s with
one change. From the core displacement y(t) over [0.15, 0.6] s a damped free vibration plus a
steady 9 f_r harmonic is fitted (fenics_barring.analysis.fit_free_and_forced): σ (1/s) and f
(Hz) of the free vibration left by the ramp, and the steady 9 f_r amplitude per µm of the
imperfection. On the free mesh the mesh forces 9 f_r itself, so the same run without the
imperfection is subtracted first. Beside it, the amplification of a nipped spring-mass with
the run's own f and σ, k_n / (M |ω_n² − ω_F² + 2 i |σ| ω_F|) (k_n the static nip stiffness of
fenics_barring.nip for the default case, M the roll's mass, ω_F = 2π · 9 f_r, ω_n² = ω_f² + σ²
with ω_f = 2π f): how much of a variation's change is only the resonance moving.

    python docs/cases/variations.py run [--ranks N] [--out DIR] [NAME ...]   # runs missing ones
    python docs/cases/variations.py table [--out DIR]                       # markdown + variations.json
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

OMEGA = 146.1
A9 = 0.1e-6            # the default case's stated imperfection (m)
T0, END = 0.15, 0.6    # fit window (s)
BASE = ["end_time=0.6", "output.xdmf_interval=0", "output.profile_interval=0", "output.checkpoint_interval=0",
        "output.progress=false"]
PERFECT = ["imperfection.cover_harmonics=[]"]

#: name: (description, overrides, the run subtracted before the fit or None[, the stated amplitude (m)])
VARIATIONS = {
    "base": ("Green–Lagrange, round coarse, Δt = 0.9 × 2/ω_max, 9000 kg/m³ (the default)", [], None),
    "linear": ("linear strain", ["solver.kinematics=linear"], None),
    "jaumann": ("Jaumann rate form", ["solver.kinematics=jaumann"], None),
    "green-naghdi": ("Green–Naghdi rate form", ["solver.kinematics=green-naghdi"], None),
    "jaumann-20nm": ("Jaumann rate form, 20 nm imperfection (closer to linear)",
                     ["solver.kinematics=jaumann", "imperfection.cover_harmonics=[[9, 0.02e-6, 0.0]]"], None, 0.02e-6),
    "free-mesh-perfect": ("free coarse mesh, no stated imperfection", ["mesh.sectors=0", *PERFECT], None),
    "free-mesh": ("free coarse mesh (its own forcing subtracted)", ["mesh.sectors=0"], "free-mesh-perfect"),
    "medium": ("medium mesh, 64 sectors", ["mesh.preset=medium"], None),
    "contact-predicted": ("contact normal at the predicted position x* (SPEC §4) instead of x^n",
                          ["contact.normal=predicted"], None),
    "dt-half": ("Δt halved (safety factor 0.45)", ["solver.safety_factor=0.45"], None),
    "density-1500": ("density 1500 kg/m³ (the paper's unscaled value)", ["material.density=1500"], None),
}


def run(names, out: Path, ranks: int) -> None:
    env = {**os.environ, "OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}
    for name in names:
        d = out / name
        if (d / "summary.json").exists():
            continue
        sets = [a for s in [*BASE, *VARIATIONS[name][1]] for a in ("--set", s)]
        cmd = [sys.executable, "-m", "fenics_barring", "run", "--case", "default", *sets, "--out", str(d), "--no-plots",
               "--force"]
        if ranks > 1:
            cmd = ["mpirun", "-n", str(ranks), *cmd]
        start = time.time()
        proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
        (out / f"{name}.log").write_text(proc.stdout + proc.stderr)
        print(f"{name}: exit {proc.returncode}, {time.time() - start:.0f} s wall on {ranks} rank(s)", flush=True)


def amplitude(name: str) -> float:
    """The stated 9-lobe amplitude (m) of a variation."""
    spec = VARIATIONS[name]
    return spec[3] if len(spec) > 3 else A9


def fit(out: Path, name: str) -> dict:
    from fenics_barring import analysis, io

    cols = io.read_time_series(out / name / "timeseries.h5")
    t, y = cols["t"], cols["y"]
    ref = VARIATIONS[name][2]
    if ref is not None:
        c0 = io.read_time_series(out / ref / "timeseries.h5")
        y = y - np.interp(t, c0["t"], c0["y"])
    f = analysis.fit_free_and_forced(t, y, 9 * OMEGA / (2 * np.pi), t0=T0, t1=END)
    summary = json.loads((out / name / "summary.json").read_text())
    return {"name": name, "description": VARIATIONS[name][0], "sigma": f.sigma, "freq_hz": f.f, "r2": f.r2,
            "forced_um_per_um": None if name == "free-mesh-perfect" else f.forced_amplitude / amplitude(name),
            "detuning_hz": 9 * OMEGA / (2 * np.pi) - f.f,
            "forced_um": 1e6 * f.forced_amplitude, "max_rel_energy_error": float(np.max(cols["rel_error"])),
            "dt": summary.get("dt"), "steps": summary.get("steps"), "wall_s": summary.get("wall_s"), "elements": summary.get("elements")}


def spring_mass_amplification(rows) -> None:
    """Adds "sdof_um_per_um" to each row (see the module docstring)."""
    from fenics_barring import config, nip

    case = config.load_case("default")
    k_n, M = nip.nip_result(case).stiffness, case.core.total_mass
    wF = 2 * np.pi * 9 * OMEGA / (2 * np.pi)
    for r in rows:
        wn2 = (2 * np.pi * r["freq_hz"]) ** 2 + r["sigma"] ** 2
        r["sdof_um_per_um"] = float(k_n / (M * abs(wn2 - wF**2 + 2j * abs(r["sigma"]) * wF)))


def table(out: Path) -> None:
    rows = [fit(out, n) for n in VARIATIONS if (out / n / "summary.json").exists()]
    spring_mass_amplification(rows)
    base = next((r for r in rows if r["name"] == "base"), None)
    print("| variation | σ (1/s) | f (Hz) | 9 f_r − f (Hz) | 9 f_r line per µm of imperfection | spring-mass estimate "
          "| fit R² | moves > 10 % |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        if r["name"] == "free-mesh-perfect":
            line = f"{r['forced_um']:.3g} µm (the mesh's own forcing)"
            moved = ""
        else:
            line = f"{r['forced_um_per_um']:.3g}"
            moved = ""
            if base is not None and r is not base:
                ds = abs(r["sigma"] - base["sigma"]) / abs(base["sigma"])
                da = abs(r["forced_um_per_um"] - base["forced_um_per_um"]) / base["forced_um_per_um"]
                moved = ", ".join(k for k, v in (("σ", ds), ("line", da)) if v > 0.1) or "no"
        print(f"| {r['description']} | {r['sigma']:+.3f} | {r['freq_hz']:.2f} | {r['detuning_hz']:+.2f} | {line} "
              f"| {r['sdof_um_per_um']:.3g} | {r['r2']:.4f} | {moved} |")
    (out / "variations.json").write_text(json.dumps(rows, indent=1))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("what", choices=["run", "table"])
    p.add_argument("names", nargs="*", help="variations to run (default: all)")
    p.add_argument("--out", type=Path, default=Path("results/variations-146"))
    p.add_argument("--ranks", type=int, default=1)
    a = p.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    if a.what == "run":
        unknown = [n for n in a.names if n not in VARIATIONS]
        if unknown:
            p.error(f"unknown variation(s) {unknown}; allowed: {', '.join(VARIATIONS)}")
        run(a.names or list(VARIATIONS), a.out, a.ranks)
    else:
        table(a.out)


if __name__ == "__main__":
    main()
