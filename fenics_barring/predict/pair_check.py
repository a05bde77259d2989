"""The predictor for the pair against explicit kicked runs: both coupled modes' σ and f, speed by speed.

A kicked run with a mating roll on its own support rings in the pair's two coupled vertical modes. For each
finished run directory (``run`` with its ``timeseries.h5``) this fits both modes to the core's displacement
(:func:`fenics_barring.analysis.free_modes.fit_free_modes`, started from the predictor's two frequencies,
over [t0, t1]) and sets each beside the delay model's root of the same name (``"core"``, ``"mating"``,
:meth:`fenics_barring.predict.DelayModel.roots`) at the run's speed::

    python -m fenics_barring.predict.pair_check RUN_DIR [RUN_DIR ...] [--t0 0.02] [--t1 END] [--json FILE]

All runs must be of one case apart from the speed (the static nip is solved once, from the first run's case,
and cached as for ``predict``). Units: ω rad/s, σ 1/s, f Hz.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from fenics_barring.analysis.free_modes import fit_free_modes


def compare_run(run: Path, model, t0: float = 0.02, t1: float | None = None) -> dict:
    """One run's speed, its two fitted modes and the model's two pair roots (matched by name and frequency)."""
    from fenics_barring import plots
    cols = plots.read_series(run / "timeseries.h5")
    case = plots.read_case(run / "timeseries.h5")
    if case is None or not case.mating_roll.sprung:
        raise ValueError(f"{run}: not a run with a mating roll on its own support")
    if case.rotation.schedule != "constant":
        raise ValueError(f"{run}: rotation.schedule = {case.rotation.schedule!r}; the check needs one speed per run")
    omega = float(case.rotation.omega)
    roots = sorted((r for r in model.roots(omega) if r.origin in ("core", "mating")), key=lambda r: r.frequency)
    if len(roots) != 2:
        raise ValueError(f"{run}: the model has {len(roots)} pair roots at {omega:g} rad/s, not 2")
    t = np.asarray(cols["t"], float)
    fit = fit_free_modes(t, np.asarray(cols["y"], float), [r.frequency for r in roots], t0=t0,
                         t1=float(t[-1]) if t1 is None else t1)
    modes = []
    for root, mode in zip(roots, fit.modes):
        modes.append({"name": root.origin, "N": root.polygon, "predicted_sigma": root.growth,
                      "predicted_f": root.frequency, "explicit_sigma": mode.sigma, "explicit_f": mode.f,
                      "explicit_amplitude": mode.amplitude, "sign_agrees": bool(np.sign(mode.sigma) ==
                                                                                np.sign(root.growth))})
    return {"run": str(run), "omega": omega, "r2": fit.r2, "modes": modes}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fenics_barring.predict.pair_check",
                                     description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+", type=Path, help="finished run directories, one speed each")
    parser.add_argument("--t0", type=float, default=0.02, help="start of the fitted window, s (default: 0.02)")
    parser.add_argument("--t1", type=float, default=None, help="end of the fitted window, s (default: the run's end)")
    parser.add_argument("--json", type=Path, default=None, help="also write the table as JSON here")
    args = parser.parse_args(argv)
    from fenics_barring import nip, plots
    from fenics_barring.predict import DelayModel
    case = plots.read_case(args.runs[0] / "timeseries.h5")
    if case is None:
        print(f"{args.runs[0]}: no readable case in its time series", file=sys.stderr)
        return 2
    model = DelayModel.from_nip(nip.nip_result(case), case)
    rows = []
    try:
        rows = [compare_run(run, model, args.t0, args.t1) for run in args.runs]
    except (ValueError, OSError) as err:
        print(err, file=sys.stderr)
        return 2
    rows.sort(key=lambda r: r["omega"])
    print(f"pair modes of the elastic nip: " + ", ".join(f"{s.imag / (2 * np.pi):.2f} Hz ({name}, upper share "
                                                         f"{share:.2f})" for (s, name), share
                                                         in zip(model.pair_modes(), model.upper_share())))
    print("   omega  mode     N   predicted σ   explicit σ   predicted f   explicit f   sign   R²")
    for row in rows:
        for m in row["modes"]:
            print(f"{row['omega']:8.2f}  {m['name']:7s} {m['N']:3d}  {m['predicted_sigma']:+11.3f}  "
                  f"{m['explicit_sigma']:+11.3f}  {m['predicted_f']:12.2f}  {m['explicit_f']:11.2f}   "
                  f"{'yes' if m['sign_agrees'] else 'NO ':4s} {row['r2']:.5f}")
    agree = sum(m["sign_agrees"] for row in rows for m in row["modes"])
    print(f"sign agreement: {agree} of {2 * len(rows)} (mode, speed) pairs")
    if args.json is not None:
        args.json.write_text(json.dumps({"rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
