"""The two-delay predictor against kicked explicit runs of two covered rolls, diameter ratio by ratio and speed by
speed (docs/predictor.md, "Two covered rolls: the explicit check").

One check is a diameter ratio D_l/D_u and a speed ω (rad/s) of a case with a covered mating roll:

* the explicit run (:func:`kicked_run`): the case at that ratio (:func:`ratio_overrides`: the mating roll's radius
  R_l = ratio · R_u, its cover's thickness kept, as :meth:`TwoCovers.from_case` does) made the kicked run of
  ``assess`` (:func:`fenics_barring.assessment.runs.explicit_base`: both covers on round 64-sector meshes, the
  load on in 5 ms, a 1.5 N s kick on the upper core at 15 ms, constant speed, ``END_TIME`` of record), stepped by
  the :class:`~fenics_barring.solver.Solver` on one rank, in-process; its
  ``timeseries.h5`` and ``summary.json`` are a run directory's, so the growth rate is the assessment's own
  (:func:`fenics_barring.assessment.runs.growth`: σ of the upper core's displacement over [0.02 s, end] with its
  standard error and the change over a window ending at 3/4 of the record, in quadrature);
* the predictor (:func:`predicted`): :class:`TwoCovers` of the same case (the same meshes) at that ratio, its σ the
  largest Re s among the coupled mode and the memory roots whose decay time τ/β is shorter than the record (a
  slower imprint is a steady line in the record, not a vibration: docs/predictor.md, "The predictor's error,
  measured"), at ω and at ω f_pred/f_expl, where its resonances sit as the explicit ones do (f: the coupled
  mode's frequency, Hz).

Commands::

    python -m fenics_barring.predict.ratio_check run --case CASE --ratio R --omega W --out RUN_DIR [--set K=V ...]
    python -m fenics_barring.predict.ratio_check compare RUN_DIR [RUN_DIR ...] --json FILE
    python -m fenics_barring.predict.ratio_check plot --map MAP_JSON --checks FILE --out STEM
    python -m fenics_barring.predict.ratio_check digest two_covers.json --command "predict ..." --out FILE

``run`` makes one run (a finished one, with its summary.json, is left alone); ``compare`` sets every run beside
the predictor and writes the table as JSON; ``plot`` draws the map of ``predict --ratio`` (its two_covers.json or
its digest) with the explicit points on it at ω f_pred/f_expl (filled: the explicit run grows, open: it decays;
red: the predictor says grow, blue: decay); ``digest`` keeps of a two_covers.json what a reader of the map needs
(:func:`map_digest`), small enough to commit. The explicit runs vibrate ≈ 11 % above the predictor's core root
(its series of two rigid-circle nips is softer than the covers' common contact: docs/predictor.md §6), so the
comparison that counts is the one at ω f_pred/f_expl.
Units: SI; ω rad/s, σ 1/s, f Hz.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

#: simulated time of a kicked run (s): shorter than the single-cover checks' 0.3 s (docs/predictor.md, §5), and
#: long enough for the estimator's error to stay below the predictor's calibrated 0.3 1/s (§6, "The explicit check")
END_TIME = 0.2
#: the explicit runs' safety factor on the stable step: the over-viscous cover's (docs/cases/map-overviscous-coarse)
SAFETY_FACTOR = 0.7
#: the mating cover's round mesh, as the upper cover's (assessment.runs.explicit_base)
MATING_SECTORS = 64


def ratio_overrides(case, ratio: float) -> list[str]:
    """``--set`` items that give ``case``'s covered mating roll the diameter ratio D_l/D_u = ``ratio``: R_l =
    ratio · R_u, the inner radius R_l less its cover's thickness (m; :func:`two_covers.mating_cover_ring`)."""
    from fenics_barring.predict.two_covers import mating_cover_ring
    radius, thickness = mating_cover_ring(case, ratio)
    return [f"mating_roll.radius={radius!r}", f"mating_roll.inner_radius={radius - thickness!r}"]


def check_overrides(case, ratio: float, omega: float, end_time: float = END_TIME) -> list[str]:
    """The ``--set`` items of the kicked run at ``ratio`` and ``omega`` (rad/s; module docstring)."""
    from fenics_barring.assessment.runs import explicit_base
    return [*explicit_base(case, end_time), f"mating_roll.mesh.sectors={MATING_SECTORS}",
            *ratio_overrides(case, ratio), "rotation.schedule=constant", f"rotation.omega={float(omega)!r}",
            f"solver.safety_factor={SAFETY_FACTOR!r}"]


def check_case(case_ref: str, ratio: float, omega: float, sets=(), end_time: float = END_TIME):
    """The case of the kicked run (:func:`check_overrides` after the user's ``sets``)."""
    from fenics_barring import config
    base = config.load_case(case_ref, list(sets))
    return config.load_case(case_ref, [*sets, *check_overrides(base, ratio, omega, end_time)])


def kicked_run(case, out: Path, ratio: float) -> dict:
    """Step ``case`` (two covered rolls) to its end on one rank and write ``out``/timeseries.h5 and summary.json
    (with ``diameter_ratio``); the summary. A finished run (its summary.json) is read, not run again."""
    from mpi4py import MPI

    from fenics_barring import io
    from fenics_barring.solver import Solver, series, summarize
    out = Path(out)
    if (out / "summary.json").exists():
        return json.loads((out / "summary.json").read_text())
    out.mkdir(parents=True, exist_ok=True)
    solver = Solver(case, MPI.COMM_SELF)
    t0 = time.perf_counter()
    solver.run(case.end_time)
    wall = time.perf_counter() - t0
    cols = series(solver.records)
    io.write_time_series(out / "timeseries.h5", cols, case)
    summary = summarize(solver, cols, wall)
    summary.update({"diameter_ratio": float(ratio), "omega_rad_s": float(case.rotation.omega)})
    io.write_json(out / "summary.json", io.jsonable(summary))
    return summary


def decisive_roots(roots, record: float):
    """The roots a kicked record of ``record`` seconds shows as vibrations: the coupled modes and the memory roots
    whose decay time τ/β (:attr:`Root.decay_time`) is shorter than the record."""
    return [r for r in roots if r.origin in ("core", "mating") or r.decay_time < record]


def predicted(model, omega: float, record: float = END_TIME) -> dict:
    """The predictor at ω (rad/s): sigma, the largest Re s of :func:`decisive_roots` (1/s), its origin and band N,
    and the coupled mode's frequency f (Hz) and σ (1/s)."""
    roots = model.roots(float(omega))
    top = max(decisive_roots(roots, record), key=lambda r: r.growth)
    core = next(r for r in roots if r.origin == "core")
    return {"omega": float(omega), "sigma": top.growth, "origin": top.origin, "N": top.polygon,
            "core_sigma": core.growth, "core_f": core.frequency}


def compare_run(run: Path, models: dict) -> dict:
    """One run's ratio, speed, explicit σ ± error and f beside the predictor at ω and at ω f_pred/f_expl; the model
    of its ratio is built once (``models``: ratio -> :class:`TwoCovers`, filled here)."""
    from fenics_barring import plots
    from fenics_barring.assessment.runs import growth
    from fenics_barring.predict.two_covers import TwoCovers
    summary = json.loads((Path(run) / "summary.json").read_text())
    case = plots.read_case(Path(run) / "timeseries.h5")
    ratio, omega, record = float(summary["diameter_ratio"]), float(case.rotation.omega), float(case.end_time)
    g = growth(Path(run))
    if ratio not in models:
        models[ratio] = TwoCovers.from_case(case)
    at_speed = predicted(models[ratio], omega, record)
    shifted = (predicted(models[ratio], omega * at_speed["core_f"] / g["freq_hz"], record) if g["determined"]
               else None)
    row = {"run": Path(run).name, "ratio": ratio, "omega": omega, "record_s": record, "explicit_sigma": g["sigma"],
           "explicit_err": g["sigma_err"], "explicit_f": g["freq_hz"], "r2": g["r2"], "determined": g["determined"],
           "reason": g["reason"], "energy_error": summary["max_rel_energy_error"], "wall_s": summary["wall_s"],
           "steps": summary["steps"], "nodes": [summary["nodes"], summary["mating_nodes"]], "predicted": at_speed,
           "predicted_at_f_expl": shifted}
    row["sign_agrees"] = bool(g["determined"] and np.sign(g["sigma"]) == np.sign(at_speed["sigma"]))
    row["sign_agrees_at_f_expl"] = bool(shifted is not None and np.sign(g["sigma"]) == np.sign(shifted["sigma"]))
    return row


def summary_lines(rows) -> list[str]:
    """The comparison as a table, one line per run, with the sign agreement and the offsets Δ = predictor −
    explicit."""
    out = ["ratio   omega   explicit σ ± err    f_expl   pred σ (N, origin)        f_pred   Δ      at f_expl   Δ"]
    for r in rows:
        p, q = r["predicted"], r["predicted_at_f_expl"] or {"sigma": math.nan}
        out.append(f"{r['ratio']:5.3f} {r['omega']:7.2f}  {r['explicit_sigma']:+7.3f} ± {r['explicit_err']:5.3f}  "
                   f"{r['explicit_f']:8.2f}  {p['sigma']:+7.3f} ({p['N']:2d}, {p['origin']:>16s})  {p['core_f']:7.2f}"
                   f"  {p['sigma'] - r['explicit_sigma']:+5.2f}  {q['sigma']:+7.3f}  "
                   f"{q['sigma'] - r['explicit_sigma']:+5.2f}")
    det = [r for r in rows if r["determined"]]
    out.append(f"sign agreement: {sum(r['sign_agrees'] for r in det)} of {len(det)} determined runs at ω, "
               f"{sum(r['sign_agrees_at_f_expl'] for r in det)} at ω f_pred/f_expl")
    return out


def map_digest(result: dict, command: str) -> dict:
    """Of ``predict --ratio``'s two_covers.json content: the speeds and ratios, σ of every root (1/s, to 1e-4) and
    its band N, the windows, the core root's frequency per ratio (Hz, the median over the speeds) and the two nips'
    stiffnesses (N/m); with the ``command`` that made it."""
    m = result["map"]
    freq = [float(np.nanmedian([np.nan if v is None else v for v in row])) for row in m["core_freq_hz"]]
    sigma = [[None if v is None else round(v, 4) for v in row] for row in m["sigma"]]
    keep = {k: m[k] for k in ("omega", "ratio", "speed_ratio", "polygon", "windows", "k_upper", "k_mating")}
    return {"case": result["case"], "kind": result["kind"], "command": command,
            "map": {**keep, "sigma": sigma, "core_freq_hz": freq}}


def plot_checks(map_json: Path, rows, out_stem: Path, formats=("png", "pdf")) -> list[Path]:
    """The map of ``predict --ratio`` (its two_covers.json or digest: σ of every root, the windows' contour σ = 0)
    with each explicit check on it at ω f_pred/f_expl, the speed on the map where the predictor's resonances sit as
    the run's do (a grey tick at the run's own ω, joined to it): filled where the run grows, open where it decays,
    red where the predictor says grow there, blue decay; the runs' σ ± error beside each point."""
    from matplotlib.colors import TwoSlopeNorm

    from fenics_barring import plots
    from fenics_barring.plots.common import save_figure
    m = json.loads(Path(map_json).read_text())["map"]
    w, r = np.array(m["omega"]), np.array(m["ratio"])
    sigma = np.array([[np.nan if v is None else v for v in row] for row in m["sigma"]])
    plt = plots.pyplot()
    fig, ax = plt.subplots(figsize=(8.5, 5.2))
    top = max(float(np.nanmax(sigma)), 1e-3)
    norm = TwoSlopeNorm(vmin=max(float(np.nanmin(sigma)), -3.0), vcenter=0.0, vmax=top)
    pc = ax.pcolormesh(w, r, np.clip(sigma, -3.0, None), cmap="RdBu_r", norm=norm, shading="nearest")
    fig.colorbar(pc, ax=ax, label="predictor: max Re s over the roots (1/s)")
    if np.nanmax(sigma) > 0:
        ax.contour(w, r, sigma, levels=[0.0], colors="k", linewidths=0.8)
    for k, row in enumerate(sorted(rows, key=lambda row: (row["ratio"], row["omega"]))):
        q = row["predicted_at_f_expl"] or row["predicted"]
        grows = row["explicit_sigma"] > 0
        color = "tab:red" if q["sigma"] > 0 else "tab:blue"
        ax.plot([row["omega"], q["omega"]], [row["ratio"]] * 2, "-", color="0.5", lw=0.8)
        ax.plot(row["omega"], row["ratio"], "|", color="0.4", ms=8)
        ax.plot(q["omega"], row["ratio"], "o", ms=8, mec="k", mfc=color if grows else "white", mew=1.2)
        ax.annotate(f"{row['explicit_sigma']:+.2f}±{row['explicit_err']:.2f}", (q["omega"], row["ratio"]),
                    xytext=(-20, 7 if k % 2 == 0 else -14), textcoords="offset points", fontsize=7)  # alternate
    ax.set_xlim(w.min(), w.max())
    ax.set_xlabel("ω (rad/s), upper roll: the predictor's speed (explicit runs at ω f_pred/f_expl)")
    ax.set_ylabel("diameter ratio D_l/D_u (-)")
    ax.set_title("two covered rolls: the predictor's windows (black contour) and kicked explicit runs (grey tick: "
                 "the run's ω)\nfilled: explicit grows, open: decays; red/blue: predictor grows/decays at "
                 "ω f_pred/f_expl", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, Path(out_stem), formats)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fenics_barring.predict.ratio_check",
                                     description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="one kicked explicit run of two covered rolls")
    run.add_argument("--case", required=True, help="a case with a covered mating roll")
    run.add_argument("--ratio", type=float, required=True, help="diameter ratio D_l/D_u (-)")
    run.add_argument("--omega", type=float, required=True, help="the upper roll's speed (rad/s)")
    run.add_argument("--end-time", type=float, default=END_TIME, help=f"simulated time (s, default {END_TIME})")
    run.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="case override")
    run.add_argument("--out", type=Path, required=True, help="run directory")
    cmp_ = sub.add_parser("compare", help="finished runs beside the predictor")
    cmp_.add_argument("runs", nargs="+", type=Path)
    cmp_.add_argument("--json", type=Path, required=True, help="write the table here")
    plot = sub.add_parser("plot", help="the map with the explicit checks on it")
    plot.add_argument("--map", type=Path, required=True, help="two_covers.json of predict --ratio")
    plot.add_argument("--checks", type=Path, required=True, help="the JSON of compare")
    plot.add_argument("--out", type=Path, required=True, help="figure stem (writes .png and .pdf)")
    dig = sub.add_parser("digest", help="the part of a two_covers.json a reader of the map needs")
    dig.add_argument("map", type=Path, help="two_covers.json of predict --ratio")
    dig.add_argument("--command", dest="command_line", required=True, help="the predict command that made it")
    dig.add_argument("--out", type=Path, required=True, help="write the digest here")
    args = parser.parse_args(argv)
    from fenics_barring.errors import InputError
    try:
        if args.command == "run":
            if not args.omega > 0 or not args.end_time > 0:
                raise InputError(f"--omega = {args.omega:g} and --end-time = {args.end_time:g} must be > 0")
            case = check_case(args.case, args.ratio, args.omega, args.set, args.end_time)
            summary = kicked_run(case, args.out, args.ratio)
            print(f"{args.out}: {summary['steps']} steps in {summary['wall_s']:.0f} s, energy error "
                  f"{summary['max_rel_energy_error']:.2g}")
        elif args.command == "compare":
            models: dict = {}
            rows = sorted((compare_run(r, models) for r in args.runs), key=lambda r: (r["ratio"], r["omega"]))
            print("\n".join(summary_lines(rows)))
            from fenics_barring import io
            io.write_json(args.json, io.jsonable({"command": "python -m fenics_barring.predict.ratio_check "
                                                             + " ".join(argv if argv is not None else sys.argv[1:]),
                                                  "rows": rows}))
        elif args.command == "digest":
            from fenics_barring import io
            digest = io.jsonable(map_digest(json.loads(args.map.read_text()), args.command_line))
            args.out.write_text(json.dumps(digest, separators=(",", ":")) + "\n")  # one line: the map is 10^4 numbers
        else:
            rows = json.loads(args.checks.read_text())["rows"]
            print(", ".join(str(p) for p in plot_checks(args.map, rows, args.out)))
    except (InputError, ValueError, OSError) as err:
        print(err, file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
