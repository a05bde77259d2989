"""The explicit runs of an assessment: what each is, where it lives, how it is run and what it measured.

Every run is the ordinary ``run`` command in a child process (:func:`fenics_barring.sweep.run_one`, through
a process or MPI pool): a finished run (``summary.json``) is skipped, an interrupted one continues from its
checkpoint, so the same ``assess`` command again resumes. The run of a speed (:func:`explicit_base`): the
case made round (``mesh.sectors``, 64 unless the case has sectors), its imperfections removed, the load on
in 5 ms, the core kicked with 1.5 N s at 15 ms, constant speed, time series only; its growth rate is
:func:`fenics_barring.assessment.growth_rate.estimate` over [:data:`FIT_START`, end].

Run directories (:func:`run_dir`, the one place they are named): ``DIR/runs/<mesh>-omega-<ω>[-<tag>]``, the
tag ``half`` for the half step, ``margin-<F>`` for a loss-margin confirmation, ``forced`` for the forced check.
"""

from __future__ import annotations

import json
import logging
import math
import shlex
import time
from concurrent.futures import as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fenics_barring import config, sweep

log = logging.getLogger("fenics_barring")

#: the fit window starts this long after the start of the record (s): 5 ms after the kick at 15 ms
FIT_START = 0.02
#: σ is estimated a second time over the window ending at this fraction of the record: its change is part of
#: σ's uncertainty (the over-viscous cover at 146 rad/s: +1.68 over 0.3 s, +1.58 over 0.23 s, +1.81 over 0.4 s)
WINDOW_CHECK = 0.75
#: the runs' record interval (s)
RECORD_INTERVAL = 1e-4
#: the shortest run (s): 20 ms of record from FIT_START (the estimator's least window) to the last record, which
#: falls up to one record interval before the run's end
MIN_END_TIME = FIT_START + 0.02 + RECORD_INTERVAL
#: simulated time of every explicit run (s)
END_TIME = 0.3
#: simulated time of the forced-response check (s): 1.5 decay times of the paper cover's |σ| ≈ 1.5 1/s, so
#: that the fit tells the steady ν f_r line from the free vibration at the same frequency by its envelope
FORCED_END_TIME = 1.0


def explicit_base(case, end_time: float) -> list[str]:
    """``--set`` overrides that make ``case`` the round, kicked explicit run of a speed (module docstring); a covered
    mating roll's mesh made round too, on the upper cover's preset (the mesh check refines both together)."""
    sectors = case.mesh.sectors if case.mesh.sectors else 64
    mating = ([f"mating_roll.mesh.sectors={case.mating_mesh.sectors or 64}",
               f"mating_roll.mesh.preset={case.mesh.preset}"] if case.mating_roll.covered else [])
    return [f"mesh.sectors={sectors}", *mating, "imperfection.runout=0.0", "imperfection.cover_harmonics=[]",
            "imperfection.lower_eccentricity=0.0", "load.ramp_time=0.005", "load.kick_impulse=1.5",
            "load.kick_time=0.015", f"end_time={end_time!r}", f"output.interval={RECORD_INTERVAL!r}", "output.xdmf_interval=0.0",
            "output.profile_interval=0.0", "output.profile_times=[]", "output.progress=false"]


def finer_preset(preset: str) -> str | None:
    """The next finer mesh preset (coarse → medium → paper), None for the finest."""
    order = list(config.MESH_PRESETS)  # finest first
    i = order.index(preset)
    return order[i - 1] if i > 0 else None


@dataclass(frozen=True)
class Run:
    """One explicit run: its speed ω (rad/s), mesh preset, safety factor, numerical damping
    (:class:`fenics_barring.numerical_damping.StiffnessDamping`), extra ``--set`` items and tag."""

    omega: float
    mesh: str
    safety_factor: float
    damping: object
    extra: tuple = ()
    tag: str = ""
    end_time: float | None = None

    def overrides(self, base: list[str]) -> list[str]:
        """The run's ``--set`` items after the assessment's ``base``."""
        out = [*base, *self.damping.overrides(), "rotation.schedule=constant", f"rotation.omega={float(self.omega)!r}",
               f"solver.safety_factor={self.safety_factor!r}", f"mesh.preset={self.mesh}", *self.extra]
        return out + ([f"end_time={self.end_time!r}"] if self.end_time is not None else [])


def run_dir(out: Path, run: Run) -> Path:
    """DIR/runs/<mesh>-omega-<ω>[-<tag>] (module docstring)."""
    return Path(out) / "runs" / (f"{run.mesh}-omega-{run.omega:.2f}" + (f"-{run.tag}" if run.tag else ""))


def command(case_ref: str, overrides, out: Path) -> str:
    """The ``run`` command that makes one run by itself."""
    return shlex.join(["python", "-m", "fenics_barring", "run", "--case", str(case_ref), "--out", str(out),
                       *[x for item in overrides for x in ("--set", item)]])


@dataclass
class Batch:
    """Runs to execute together; ``commands`` collects each one's own command by directory name."""

    case_ref: str
    base: list
    out: Path
    tasks: list = field(default_factory=list)
    commands: dict = field(default_factory=dict)

    def add(self, run: Run) -> Path:
        d = run_dir(self.out, run)
        items = run.overrides(self.base)
        if all(t["out"] != str(d) for t in self.tasks):
            self.tasks.append({"case": self.case_ref, "omega": float(run.omega), "out": str(d), "overrides": items})
        self.commands[d.name] = command(self.case_ref, items, d)
        return d

    def execute(self, workers: int, executor: str, stage: str) -> None:
        """Run the batch through the pool, logging one line per finished run (rank 0), then empty it."""
        if not self.tasks:
            return
        t0 = time.perf_counter()
        log.info("%s: %d explicit runs (finished ones are skipped)", stage, len(self.tasks))
        with sweep.make_executor(executor, workers) as pool:
            futures = {pool.submit(sweep.run_one, t): t for t in self.tasks}
            for k, fut in enumerate(as_completed(futures), 1):
                res, task = fut.result(), futures[fut]
                how = "already finished" if res.get("skipped") else res.get("action", "")
                log.info("[%s %d/%d, %.0f s] %s: %s (%s)", stage, k, len(self.tasks), time.perf_counter() - t0,
                         Path(task["out"]).name, res["status"], how)
        self.tasks = []


def pair_frequencies(run: Path, guesses) -> list[float]:
    """The explicit frequencies (Hz, ascending) of the pair's coupled modes in a finished run: both fitted at once
    to the core's displacement over [FIT_START, end] (:func:`fenics_barring.analysis.free_modes.fit_free_modes`)
    from ``guesses`` (Hz, the predictor's). Raises ValueError (OSError) for a run without a record to fit."""
    from fenics_barring import plots
    from fenics_barring.analysis.free_modes import fit_free_modes
    cols = plots.read_series(run / "timeseries.h5")
    t = np.asarray(cols["t"], float)
    fit = fit_free_modes(t, np.asarray(cols["y"], float), guesses, FIT_START, float(t[-1]))
    return [m.f for m in fit.modes]


def growth(run: Path, pair: list[dict] | None = None) -> dict:
    """The growth-rate estimate of a finished run: sigma; sigma_err, the estimate's standard error (fit_err) and
    the change of σ when the window ends at WINDOW_CHECK of the record (window_change) in quadrature; freq_hz,
    r2, determined, reason, modes, energy_error (NaN and determined False for a run that did not finish or has
    no record to fit).

    ``pair``: the pair's coupled modes [{"name", "f" (Hz)}, ...] ascending in f (a mating roll on its own
    support): each is estimated (:func:`fenics_barring.assessment.growth_rate.estimate_modes`), listed in
    ``pair_modes`` with its name and the keys above, and the run's sigma is the largest of them with its error
    (``sigma_mode`` names it); the run is determined only where every mode is.
    """
    from fenics_barring import plots
    from fenics_barring.assessment import growth_rate
    nan = {"sigma": math.nan, "sigma_err": math.nan, "freq_hz": math.nan, "r2": math.nan, "determined": False,
           "modes": [], "energy_error": math.nan}
    if not (run / "summary.json").exists():
        return {**nan, "reason": "the run did not finish"}
    summary = json.loads((run / "summary.json").read_text())
    energy = summary.get("max_rel_energy_error", math.nan)
    cols = plots.read_series(run / "timeseries.h5")
    t, y = np.asarray(cols["t"], float), np.asarray(cols["y"], float)
    t_short = FIT_START + WINDOW_CHECK * (float(t[-1]) - FIT_START)
    if pair is None:
        def fits(t1):
            return [growth_rate.estimate(t, y, FIT_START, t1)]
    else:
        def fits(t1):
            return growth_rate.estimate_modes(t, y, [m["f"] for m in pair], FIT_START, t1)
    try:
        full = fits(float(t[-1]))
    except ValueError as err:
        return {**nan, "reason": str(err), "energy_error": energy}
    # the record's σ is one number only as far as the window does not move it (a window too short to fit: 0)
    try:
        short = fits(t_short)
    except ValueError:
        short = [None] * len(full)
    each = [_one(e, s, energy) for e, s in zip(full, short)]
    if pair is None:
        return each[0]
    for m, d in zip(pair, each):
        d["name"] = m["name"]
    top = max(each, key=lambda d: d["sigma"])
    bad = [f"{d['name']} mode: {d['reason']}" for d in each if not d["determined"]]
    return {**top, "determined": not bad, "reason": "; ".join(bad), "sigma_mode": top["name"],
            "pair_modes": [{k: d[k] for k in ("name", "sigma", "sigma_err", "fit_err", "window_change", "freq_hz",
                                              "r2", "determined", "reason")} for d in each]}


def _one(e, short, energy) -> dict:
    """growth()'s keys of one estimate ``e`` beside its estimate over the shorter window (None: not fitted)."""
    window_change = abs(short.sigma - e.sigma) if short is not None and short.determined else 0.0
    return {"sigma": e.sigma, "sigma_err": math.hypot(e.sigma_err, window_change), "fit_err": e.sigma_err,
            "window_change": window_change, "freq_hz": e.f, "r2": e.r2, "determined": e.determined,
            "reason": e.reason, "modes": [{"sigma": m.sigma, "sigma_err": m.sigma_err, "f": m.f,
                                           "amplitude": m.amplitude} for m in e.modes],
            "window": [e.t0, e.t1], "energy_error": energy}
