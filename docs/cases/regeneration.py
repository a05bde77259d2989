"""The regeneration table of docs/validation.md from run directories of docs/cases/regeneration-coarse.toml.

Each run (the case as shipped, or with ``--set mesh.preset=medium`` and the Prony-group variants
of docs/validation.md) rolls a seeded nine-lobed cover at constant speed and lifts the nip at
``contact.removal_time``. Per run this prints one markdown row:

* the steady vibration at 9 f_r: the semi-amplitude of y (fenics_barring.analysis.amplitude_at,
  four periods of 9 f_r) every min(0.5, T_lift/8) s over [min(3, T_lift/2), T_lift - 0.5] s, its mean, and σ of an exponential fit;
* the nipped pattern P along the seed over [1, T_lift] s (min … max) and the linear growth of |P|
  (the ``pattern_history`` of ``python -m fenics_barring plot RUN``, run here when missing);
* the nine-lobed component along the seed 0.34 s and 0.46 s after the lift, its amplitude then,
  and the mean radial offset of the surface 0.46 s after the lift.

    python docs/cases/regeneration.py RUN [RUN ...]
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

AFTER = (0.34, 0.46)   # s after the lift


def _analysis(run: Path) -> dict:
    path = run / "plots" / "analysis.json"
    if not path.exists():
        subprocess.run([sys.executable, "-m", "fenics_barring", "plot", str(run)], check=True, capture_output=True)
    return json.loads(path.read_text())


def row(run: Path) -> dict:
    from fenics_barring import analysis, io, plots

    summary = json.loads((run / "summary.json").read_text())
    case = plots.read_case(run / "timeseries.h5")
    lift = float(case.contact.removal_time)
    omega = float(case.rotation.omega[-1])
    f9 = 9.0 * omega / (2.0 * np.pi)
    cols = io.read_time_series(run / "timeseries.h5")
    times = np.arange(min(3.0, 0.5 * lift), lift - 0.5 + 1e-9, min(0.5, 0.125 * lift))   # settled, clear of the lift
    amp = analysis.amplitude_at(cols["t"], cols["y"], times, f0=f9)
    steady = analysis.fit_growth(times, amp)
    ph = _analysis(run)["pattern_history"]
    t, along, ampl, nipped = (np.asarray(ph[k]) for k in ("t_s", "along_stated_um", "amplitude_um", "nipped"))
    on = nipped.astype(bool) & (t >= 1.0) & (t <= lift)
    fit = ph["growth_fit"]
    prof = plots.read_profiles(run / "profiles.h5")
    after = []
    for dt in AFTER:
        k = int(np.argmin(np.abs(t - (lift + dt))))
        after.append((float(t[k] - lift), float(along[k]), float(ampl[k])))
    k = int(np.argmin(np.abs(prof["t"] - (lift + AFTER[-1]))))
    mean_offset = float(np.mean(prof["ur"][k]))
    return {"run": run.name, "elements": summary["elements"], "ranks": summary["ranks"], "steps": summary["steps"],
            "wall_s": summary["wall_s"], "max_rel_energy_error": summary["max_rel_energy_error"],
            "vibration_um": 1e6 * float(np.nanmean(amp)), "vibration_sigma": steady.sigma,
            "nipped_along_um": (float(along[on].min()), float(along[on].max())),
            "growth_um_per_s": 1e6 * fit["rate_linear"], "growth_r2": fit["r2_linear"],
            "after_lift": after, "mean_offset_um": 1e6 * mean_offset}


def main(argv) -> None:
    rows = [row(Path(a)) for a in argv]
    print("| run | elements | steady vibration at 9 f_r (µm, 3 s–lift − 0.5 s) | nipped P along the seed (µm, 1 s–lift) "
          "| growth of \\|P\\| (µm/s, R²) | along the seed 0.34 / 0.46 s after the lift (µm) | \\|P\\| then (µm) "
          "| mean offset 0.46 s after (µm) | energy error | steps, wall (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        (d1, a1, m1), (d2, a2, m2) = r["after_lift"]
        print(f"| {r['run']} | {r['elements']} | {r['vibration_um']:.2f} (σ = {r['vibration_sigma']:+.4f} 1/s) "
              f"| {r['nipped_along_um'][0]:+.3f} … {r['nipped_along_um'][1]:+.3f} "
              f"| {r['growth_um_per_s']:+.4f}, {r['growth_r2']:.2f} | {a1:+.4f} / {a2:+.4f} | {m1:.4f} / {m2:.4f} "
              f"| {r['mean_offset_um']:+.3f} | {r['max_rel_energy_error']:.1e} | {r['steps']}, {r['wall_s']:.0f} |")


if __name__ == "__main__":
    main(sys.argv[1:])
