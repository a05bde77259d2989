"""Speed sweeps (paper Fig. 9): one run per rotation speed, the amplitudes at chosen times.

``python -m fenics_barring sweep --case NAME --omega A:B:STEP`` runs the case once per ω in
its own directory ``<out>/omega-<ω>`` with the case's rotation schedule scaled so that its
highest speed is ω (the paper's runs: spin-up in 5 s to ω, then held). Each run is the
ordinary ``run`` command in a child process, so a crash of one run cannot take the sweep
down; the runs go through a :class:`concurrent.futures.Executor`: a local process pool
(``--workers N``) or, with ``--executor mpi``, :class:`mpi4py.futures.MPIPoolExecutor`
(start it as ``mpirun -n 1 python -m fenics_barring sweep ...`` with the workers spawned
by MPI, or under ``mpirun -n K python -m mpi4py.futures -m fenics_barring sweep ...``).

The sweep is resumable: a run with a ``summary.json`` is skipped, one with a checkpoint
continues with ``--restart``, others start afresh. At the end ``sweep.json`` (amplitudes in
m at the chosen times, :func:`fenics_barring.analysis.amplitude_at`; the growth rate σ 1/s,
its standard error, frequency Hz and R² of each run's free vertical vibration, :func:`run_fit`, the
explicit stability map that ``predict --sweep`` draws on the predictor's roots) and
``sweep.csv`` hold the table and ``plots/sweep_amplitude.png|pdf`` the figure.
"""

from __future__ import annotations

import csv
import logging
import os
import subprocess
import sys
from concurrent.futures import Executor, ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from fenics_barring import analysis, config, plots
from fenics_barring.errors import InputError
from fenics_barring.io import write_json

log = logging.getLogger("fenics_barring")


def rotation_overrides(case, omega: float) -> list[str]:
    """``--set`` overrides that scale the case's ω(t) so that its largest value is ``omega`` (rad/s)."""
    rot = case.rotation
    if rot.schedule == "constant":
        return ["rotation.schedule=constant", f"rotation.omega={omega!r}"]
    sched = rot.to_schedule()
    times, values = np.asarray(sched.times, float), np.asarray(sched.values, float)
    peak = float(np.max(values))
    if peak <= 0:
        raise InputError(f"rotation: the case's schedule never turns (max ω = {peak:g}); nothing to scale")
    scaled = values * (omega / peak)
    return ["rotation.schedule=table", f"rotation.times={[float(t) for t in times]!r}",
            f"rotation.omega={[float(w) for w in scaled]!r}"]


def run_name(omega: float) -> str:
    return f"omega-{omega:.2f}"


def run_one(task: dict) -> dict:
    """Run (or continue, or skip) one speed of a sweep in a child process; returns its status.

    ``task``: case (name or path), overrides (list), omega (rad/s), out (directory). Output of
    the run goes to ``<out>/run.log``.
    """
    from fenics_barring import restart

    out = Path(task["out"])
    state = restart.run_state(out)
    if state == "finished":
        return {"omega": task["omega"], "status": "done", "skipped": True}
    cmd = [sys.executable, "-m", "fenics_barring", "run", "--no-plots"]
    if state == "interrupted":
        cmd += ["--restart", str(out)]
        action = "restarted"
    else:
        cmd += ["--case", str(task["case"]), "--out", str(out), "--force"]
        action = "started"
    for item in task["overrides"]:
        cmd += ["--set", item]
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "run.log", "a") as logfile:
        res = subprocess.run(cmd, stdout=logfile, stderr=subprocess.STDOUT, env=_singleton_env())
    status = "done" if res.returncode == 0 else f"failed (exit {res.returncode}, see {out / 'run.log'})"
    return {"omega": task["omega"], "status": status, "action": action}


def _singleton_env() -> dict:
    """The environment without the MPI job's variables, so that a run started from an MPI worker
    initialises MPI on its own (as a singleton) instead of joining the worker's job."""
    keep = ("OMPI_ALLOW_RUN_AS_ROOT", "OMPI_MCA_rmaps_base_oversubscribe")
    return {k: v for k, v in os.environ.items()
            if not (k.startswith(("OMPI_", "PMIX_", "PMI_")) and not k.startswith(keep))}


def make_executor(kind: str, workers: int) -> Executor:
    """A process pool with ``workers`` processes, or an MPI pool (``kind = "mpi"``)."""
    if kind == "mpi":
        from mpi4py.futures import MPIPoolExecutor
        return MPIPoolExecutor(max_workers=workers, main=False)   # workers must not rerun our __main__
    return ProcessPoolExecutor(max_workers=workers)


def run_fit(run: Path) -> dict:
    """σ (1/s) with its standard error, f (Hz), R² of the free vertical vibration of a finished run (NaN if it
    has none to fit).

    A round roll (no stated imperfection) has no source at N f_r: its record is fitted as damped vibrations
    only (:func:`fenics_barring.assessment.growth_rate.estimate`, right at f = N f_r); a roll with stated
    imperfections as a free vibration beside the steady line (:func:`fenics_barring.analysis.free_vibration_fit`,
    whose standard error is not computed: NaN).
    """
    from fenics_barring.assessment import growth_rate
    cols = plots.read_series(run / "timeseries.h5")
    case = plots.read_case(run / "timeseries.h5")
    nan = {"sigma": float("nan"), "sigma_err": float("nan"), "freq_hz": float("nan"), "r2": float("nan")}
    try:
        if case is None:
            raise ValueError("its time series carries no readable case")
        if is_round(case):
            win = analysis.settled_window(case)
            if win is None:
                raise ValueError("the case has no settled loaded phase to fit")
            e = growth_rate.estimate(cols["t"], cols["y"], win[0] + 0.005, win[1])
            return {"sigma": e.sigma, "sigma_err": e.sigma_err, "freq_hz": e.f, "r2": e.r2}
        fit = analysis.free_vibration_fit(cols, case)
    except ValueError as err:
        log.warning("%s: no free-vibration fit (%s)", run, err)
        return nan
    return {**nan, "sigma": fit.sigma, "freq_hz": fit.f, "r2": fit.r2}


def is_round(case) -> bool:
    """Whether the case states no imperfection (no run-out, no cover harmonic, no mating-roll eccentricity)."""
    imp = case.imperfection
    return imp.runout == 0.0 and imp.lower_eccentricity == 0.0 and all(a == 0.0 for _, a, _ in imp.cover_harmonics)


def collect(out_dir: Path, omegas, times) -> dict:
    """The sweep.json content of the finished runs (ω from the sweep's grid): amplitudes (m) at
    ``times`` (s) (:func:`plots.run_amplitudes`) and the free-vibration fit (:func:`run_fit`)."""
    table = {"omega": [], "amplitude": {f"{float(t):g}": [] for t in times}, "sigma": [], "sigma_err": [],
             "freq_hz": [], "fit_r2": [], "runs": []}
    for omega in omegas:
        run = out_dir / run_name(omega)
        if not (run / "summary.json").exists():
            continue
        amps = plots.run_amplitudes(run, times)[1]
        fit = run_fit(run)
        table["omega"].append(float(omega))
        table["runs"].append(run.name)
        for t, a in zip(times, amps):
            table["amplitude"][f"{float(t):g}"].append(float(a))
        table["sigma"].append(fit["sigma"])
        table["sigma_err"].append(fit["sigma_err"])
        table["freq_hz"].append(fit["freq_hz"])
        table["fit_r2"].append(fit["r2"])
    return table


def read_fit(sweep_dir: Path) -> dict:
    """The explicit stability map of a finished sweep: {"label", "omega" (rad/s), "sigma" (1/s),
    "freq_hz", "r2"} arrays sorted by ω, from its sweep.json (:func:`collect`); the label is the
    case's name and the first run's element count.

    Raises:
        InputError: no sweep.json, or one without the free-vibration fit columns.
    """
    import json
    path = Path(sweep_dir) / "sweep.json"
    try:
        data = json.loads(path.read_text())
        cols = {k: np.asarray(data[k], float) for k in ("omega", "sigma", "freq_hz", "fit_r2")}
    except FileNotFoundError:
        raise InputError(f"{path}: no such file (a sweep directory holds one when it has finished)") from None
    except (ValueError, KeyError, TypeError) as err:
        raise InputError(f"{path}: no free-vibration fit in the table ({err}); rerun the sweep to collect it") from None
    order = np.argsort(cols["omega"])
    label = data.get("case", Path(sweep_dir).name)
    for run in data.get("runs", [])[:1]:  # the mesh tells sweeps of one case on two meshes apart
        summary = Path(sweep_dir) / run / "summary.json"
        if summary.exists():
            label = f"{label}, {json.loads(summary.read_text())['elements']} elements"
    return {"label": label, "omega": cols["omega"][order],
            "sigma": cols["sigma"][order], "freq_hz": cols["freq_hz"][order], "r2": cols["fit_r2"][order]}


def write_table(out_dir: Path, table: dict) -> None:
    write_json(out_dir / "sweep.json", table)
    keys = list(table["amplitude"])
    tmp = out_dir / ".sweep.csv.tmp"
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["omega", *[f"amp_{k}s" for k in keys], "sigma", "sigma_err", "freq_hz", "fit_r2", "run"])
        for i, omega in enumerate(table["omega"]):
            w.writerow([f"{omega:.6g}", *[f"{table['amplitude'][k][i]:.6e}" for k in keys],
                        *[f"{table[k][i]:.6g}" for k in ("sigma", "sigma_err", "freq_hz", "fit_r2")],
                        table["runs"][i]])
    tmp.replace(out_dir / "sweep.csv")


def run_sweep(case_ref: str, overrides, omegas, out_dir: Path, times, workers: int = 1,
              executor: str = "process", plot: bool = True) -> dict:
    """Run the sweep (resumably), write sweep.json/.csv and the Fig. 9 plot; returns the table.

    Raises InputError for a bad case or times beyond the case's end time (before any run).
    """
    case = config.load_case(case_ref, overrides)
    times = [float(t) for t in times]
    if max(times) > case.end_time:
        raise InputError(f"--times {max(times):g} s is beyond end_time = {case.end_time:g} s of the case")
    case_path = case.source if case.source is not None else case_ref
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    tasks = [{"case": str(case_path), "omega": float(w), "out": str(out_dir / run_name(w)),
              "overrides": [*overrides, *rotation_overrides(case, float(w))]} for w in omegas]
    failed = []
    with make_executor(executor, workers) as pool:
        futures = [pool.submit(run_one, task) for task in tasks]
        for fut in as_completed(futures):
            res = fut.result()
            log.info("ω = %.2f rad/s: %s%s", res["omega"], res["status"],
                     " (already finished)" if res.get("skipped") else f" ({res.get('action')})")
            if res["status"] != "done":
                failed.append(res)
    table = collect(out_dir, omegas, times)
    table["case"] = case.name
    table["failed"] = [r["omega"] for r in failed]
    write_table(out_dir, table)
    if plot and table["omega"]:
        plots.plot_dir(out_dir, times=times)
    return table


