"""A run of a case: the time loop with its outputs, checkpoints, signals and instability guard.

:func:`run` (:func:`run_case` for a new run) builds the model, steps it to the case's end time and
writes into the run directory:

* ``timeseries.h5`` (at every checkpoint and at the end) and ``summary.json`` (at the end:
  its presence marks a finished run);
* ``cover.xdmf``: an index over the XDMF segments ``fields/cover.<k>.xdmf`` (one per
  checkpoint interval; the index names only closed segments, so every snapshot it lists
  is complete on disk after a crash), and for a covered mating roll ``mating_cover.xdmf``
  over ``fields/mating_cover.<k>.xdmf`` alike; ``profiles.h5`` (the upper cover's,
  rewritten after each profile);
* ``checkpoint.h5`` (:mod:`fenics_barring.checkpoint`) every ``output.checkpoint_interval``
  wall seconds, on SIGTERM/SIGINT (then the run stops with :class:`RunStopped`) and at the end.

:func:`run` starts as a :class:`fenics_barring.restart.Start` says: afresh, or continuing a
checkpoint (in its own directory, or as a branch in another); :mod:`fenics_barring.restart`
takes those decisions. A continued run follows the uninterrupted one on the same number of
ranks bit for bit; on another number (a run moved to a bigger machine) to round-off, the state
redistributed by node and cell (:mod:`fenics_barring.checkpoint`).
The guard (:func:`check_record`) stops a run whose core displacement or energy error is
not finite or beyond the case's bounds, keeping the last checkpoint.
"""

from __future__ import annotations

import json
import logging
import math
import signal
import time
from pathlib import Path

import numpy as np
from mpi4py import MPI

from fenics_barring import checkpoint, io, restart, roundness
from fenics_barring.errors import InputError, RunStopped, on_root
from fenics_barring.solver import Solver, records_from_series, series, summarize

log = logging.getLogger("fenics_barring")

#: exit status of a run stopped by the instability guard
EXIT_UNSTABLE = 4
#: exit status of a run that could not write its results (disk full, permissions)
EXIT_WRITE_ERROR = 5
#: the energy error is judged once the energies exceed this, J (at t = 0 they are round-off)
ENERGY_FLOOR = 1e-6


def check_record(record, case, history=None, undamped: bool = False) -> str | None:
    """Why the last sample says the run has gone unstable (one line), or None if it has not.

    Checks: finite core displacement y and total energy; |y| ≤ solver.max_displacement;
    relative energy error ≤ solver.max_energy_error once the energies exceed ENERGY_FLOOR.
    The line ends with the likely cause that the run's own books show (:func:`likely_cause` of
    ``history``, the run's records, and ``undamped``: the cover's highest modes have nothing to
    damp them, :func:`fenics_barring.numerical_damping.undamped_warning`).
    """
    sv, e = case.solver, record.energies
    t = f"at t = {record.t:.6g} s"
    if not (math.isfinite(record.y) and math.isfinite(e["ETOT"]) and math.isfinite(e["rel_error"])):
        return (f"instability {t}: the core displacement or the energy is not finite (NaN); "
                f"{likely_cause(history or [record], case, undamped)}")
    if abs(record.y) > sv.max_displacement:
        return (f"instability {t}: core displacement |y| = {abs(record.y):.4g} m exceeds solver.max_displacement "
                f"= {sv.max_displacement:g} m; {likely_cause(history or [record], case, undamped)}")
    scale = max(abs(e[k]) for k in ("EE", "ECD", "EV", "EKE", "EW", "EPW"))
    if scale > ENERGY_FLOOR and e["rel_error"] > sv.max_energy_error:
        return (f"instability {t}: relative energy error {e['rel_error']:.3g} exceeds solver.max_energy_error "
                f"= {sv.max_energy_error:g}; {likely_cause(history or [record], case, undamped)}")
    return None


def likely_cause(history, case, undamped: bool = False) -> str:
    """The likely cause of an instability as the run's books show it (one clause, with the remedy's keys).

    * solver.safety_factor > 1: the step is above the stable bound;
    * the energy error ETOT grew with no dissipation booked against it (ECD below 1 % of |ETOT|) and no
      numerical damping, or the cover's highest modes are ``undamped``: high-frequency energy growing with
      nothing to damp it (remedy: :data:`fenics_barring.numerical_damping.RECOMMENDED`);
    * otherwise the cover dissipates, so the error is not missing damping: a step too large for the
      mesh or bad material input.

    The books quoted are the last finite record's ETOT and ECD (J) and the time over which |ETOT| grew
    from a tenth of that value.
    """
    from fenics_barring import numerical_damping

    sv = case.solver
    if sv.safety_factor > 1.0:
        return (f"likely cause: the time step is above the stable bound (solver.safety_factor = {sv.safety_factor:g} "
                "> 1): set solver.safety_factor to at most 1 (default 0.9)")
    books = [r for r in history if math.isfinite(r.energies["ETOT"]) and math.isfinite(r.energies["ECD"])]
    if not books:
        return ("likely cause: a time step too large (lower solver.safety_factor) or bad material input "
                "(check material.E0, nu, density and the Prony series)")
    last = books[-1]
    err, diss = last.energies["ETOT"], last.energies["ECD"]
    since = next((r.t for r in books if abs(r.energies["ETOT"]) >= 0.1 * abs(err)), last.t)
    shown = (f"the books at t = {last.t:.4g} s: energy error ETOT = {err:.3g} J (|ETOT| grew tenfold over the "
             f"last {last.t - since:.3g} s) against cover dissipation ECD = {diss:.3g} J")
    damped = numerical_damping.is_on(sv)
    if undamped or (not damped and abs(diss) <= 0.01 * abs(err)):
        return (f"likely cause: high-frequency energy growing with nothing to damp it ({shown}); "
                f"remedy: {numerical_damping.remedy()}")
    return (f"likely cause ({shown}{', numerical damping on' if damped else ''}): not missing damping, but a time "
            f"step too large for the mesh (lower solver.safety_factor = {sv.safety_factor:g}) or bad material input "
            "(check material.E0, nu, density and the Prony series)")


def _prepare_dir(out_dir: Path) -> None:
    """Create the run directory and check that it is writable (rank 0); InputError otherwise."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        probe = out_dir / ".write-test"
        probe.write_text("")
        probe.unlink()
    except OSError as err:
        raise InputError(f"cannot write to the output directory {out_dir}: {err.strerror or err}") from None


class _Fields:
    """The XDMF segments ``fields/<name>.<k>.xdmf`` of one roll of a run and their index ``<name>.xdmf``
    (collective; ``roll``: :func:`fenics_barring.io.rolls`, ``cover`` for the upper roll, ``mating_cover`` for a
    covered mating roll).

    Segment ``segment`` is open for writing; the ones before it are closed and indexed.
    Segments from ``segment`` on left by an earlier, killed run are deleted first.
    """

    def __init__(self, out_dir: Path, roll, segment: int):
        self.out_dir, self.roll, self.segment = out_dir, roll, segment
        self.dir = out_dir / "fields"
        if roll.comm.rank == 0:
            self.dir.mkdir(exist_ok=True)
            for path in self.dir.glob(f"{roll.name}.*"):
                k = path.name.split(".")[1]
                if k.isdigit() and int(k) >= segment:
                    path.unlink()
        self.index()
        self.writer = None
        self.open()

    def _path(self, k: int) -> Path:
        return self.dir / f"{self.roll.name}.{k}.xdmf"

    def open(self) -> None:
        self.writer = io.FieldWriter(self._path(self.segment), self.roll)

    def write(self) -> None:
        self.writer.write(self.roll)

    def close(self) -> int:
        """Close the open segment (if any); returns the number of closed segments."""
        if self.writer is not None:
            self.writer.close()
            self.writer = None
            self.segment += 1
        return self.segment

    def index(self) -> None:
        """Rewrite ``<name>.xdmf`` over the closed segments."""
        on_root(self.roll.comm, lambda: io.write_xdmf_index(
            self.out_dir / f"{self.roll.name}.xdmf", [self._path(k) for k in range(self.segment)]), catch=OSError)


class _Run:
    """The time loop's companions: output writers, checkpoint cadence, signals, guard (collective)."""

    def __init__(self, solver, out_dir: Path, extra: dict, restart: bool):
        case, comm = solver.case, solver.comm
        self.solver, self.case, self.comm, self.out_dir = solver, case, comm, out_dir
        self.ck_path = out_dir / checkpoint.NAME
        out = case.output
        self.sample_dt = solver.output_every() * solver.dt
        self.xdmf_times = io.OutputTimes(out.xdmf_interval, (), case.end_time) if out.xdmf_interval > 0 else None
        self.fields = ([_Fields(out_dir, roll, extra.get("xdmf_segments", 0)) for roll in io.rolls(solver)]
                       if self.xdmf_times else [])
        self.profile_times = (io.OutputTimes(out.profile_interval, out.profile_times, case.end_time)
                              if out.profile_interval > 0 or out.profile_times else None)
        self.profiles = (io.ProfileWriter(out_dir / "profiles.h5", solver, until=solver.t if restart else None)
                         if self.profile_times else None)
        for times, key in ((self.xdmf_times, "xdmf_next"), (self.profile_times, "profile_next")):
            if times is not None:
                times.next = extra.get(key, 0)
        self.progress = io.Progress(case.end_time, solver.dt, comm, enabled=out.progress)
        self.signal = 0
        self.flags = np.zeros(2)
        self.last_checkpoint = time.perf_counter()

    def save_checkpoint(self, final: bool = False) -> None:
        """Close the XDMF segment, write the time series and the checkpoint, index the segments."""
        s, comm = self.solver, self.comm
        cols = series(s.records)
        cursors = {"xdmf_next": self.xdmf_times.next if self.xdmf_times else 0,
                   "profile_next": self.profile_times.next if self.profile_times else 0,
                   "xdmf_segments": [f.close() for f in self.fields][0] if self.fields else 0}
        on_root(comm, lambda: io.write_time_series(self.out_dir / "timeseries.h5", cols, self.case), catch=OSError)
        checkpoint.save(self.ck_path, s, cols, cursors)
        for f in self.fields:
            f.index()
            if not final:
                f.open()
        self.last_checkpoint = time.perf_counter()
        log.info("checkpoint at t = %.6g s (step %d) in %s", s.t, s.n, self.ck_path)

    def on_signal(self, signum, frame) -> None:
        self.signal = signum

    def on_record(self, s) -> None:
        """After each sample: progress, guard, XDMF and profiles when due, checkpoint when due or signalled."""
        self.progress.update(s)
        why = check_record(s.records[-1], self.case, s.records, s.cover.undamped is not None)
        if why:
            kept = f"; the last checkpoint ({self.ck_path}) is kept" if self.ck_path.exists() else ""
            raise RunStopped(why + kept, EXIT_UNSTABLE)
        if self.xdmf_times and self.xdmf_times.due(s.t, self.sample_dt):
            for f in self.fields:
                f.write()
        if self.profile_times and self.profile_times.due(s.t, self.sample_dt):
            self.profiles.write(s)
        interval = self.case.output.checkpoint_interval
        self.flags[0] = self.signal
        self.flags[1] = float(self.comm.rank == 0 and interval > 0
                              and time.perf_counter() - self.last_checkpoint >= interval)
        self.comm.Allreduce(MPI.IN_PLACE, self.flags, op=MPI.MAX)   # rank 0's clock, any rank's signal
        if self.flags[0] or self.flags[1]:
            self.save_checkpoint()
        if self.flags[0]:
            signum = int(self.flags[0])
            raise RunStopped(f"interrupted by {signal.Signals(signum).name} at t = {s.t:.6g} s; checkpoint written, "
                             f"continue with `run --restart {self.out_dir}`", 128 + signum)

    def loop(self) -> None:
        """Step to the end time with SIGTERM/SIGINT caught, then write the final checkpoint."""
        handlers = {}
        for sig in (signal.SIGTERM, signal.SIGINT):
            try:
                handlers[sig] = signal.signal(sig, self.on_signal)
            except ValueError:            # not the main thread: no signal handling
                pass
        try:
            self.solver.run(self.case.end_time, callback=self.on_record)
            self.save_checkpoint(final=True)
        except OSError as err:
            raise RunStopped(f"cannot write the results in {self.out_dir}: {err}; results up to the last "
                             "checkpoint are kept", EXIT_WRITE_ERROR) from None
        finally:
            self.progress.close()
            for f in self.fields:
                f.close()
            for sig, handler in handlers.items():
                signal.signal(sig, handler)


def operating_point(case) -> dict:
    """The speed and load of ``case`` in SI and in the units of the trade, for the log and summary.json.

    ``omega_rad_s`` is the largest speed of the rotation schedule up to ``end_time``; ``surface_speed_m_min``
    the roll's surface speed there, ω R (m/min); ``load_kn`` the load on the core (kN) and
    ``line_load_kn_per_m`` that load over the roll's width (kN/m); with a covered mating roll also its speed there,
    ``mating_omega_rad_s`` = s_r ω R_u/R_l (rad/s, clockwise).
    """
    sched = case.rotation.to_schedule()
    inside = sched.times[sched.times <= case.end_time]
    omega = float(max(sched.omega(np.append(inside, case.end_time))))
    geo = case.geometry
    point = {"omega_rad_s": omega, "surface_speed_m_min": 60.0 * omega * geo.outer_radius,
             "load_kn": case.load.force / 1e3, "line_load_kn_per_m": case.load.force / geo.width / 1e3}
    if case.mating_roll.covered:
        point["mating_omega_rad_s"] = case.mating_roll.speed_ratio * omega * geo.outer_radius / geo.lower_radius
    return point


def run(start: restart.Start, comm: MPI.Comm = MPI.COMM_WORLD) -> dict:
    """Run as ``start`` says (a new run, a restart or a branch: :mod:`fenics_barring.restart`); returns the summary.

    Raises:
        InputError: unusable output directory or checkpoint (before anything is written).
        RunStopped: SIGTERM/SIGINT (checkpoint written), instability (the last checkpoint
            kept), or a failed write (earlier results kept); every rank raises it.
    """
    case, out_dir = start.case, start.out_dir
    on_root(comm, lambda: _prepare_dir(out_dir))
    restart.begin(comm, start)
    t_start = time.perf_counter()
    solver = Solver(case, comm)
    cv = solver.cover
    log.info("mesh: %d elements, %d nodes, %d ranks", cv.stats["elements"], cv.stats["nodes"], comm.size)
    log.info("%s", case.material.temperature_summary())
    point = operating_point(case)
    log.info("speed up to %.4g rad/s (surface speed %.0f m/min), load %.4g kN (line load %.4g kN/m)",
             point["omega_rad_s"], point["surface_speed_m_min"], point["load_kn"], point["line_load_kn_per_m"])
    if solver.pair is not None:
        mc, mr = solver.pair.cover, case.mating_roll
        log.info("covered mating roll: R_l = %.4g m, cover %.4g m thick, %s, up to %.4g rad/s (clockwise); mesh: %d "
                 "elements, %d nodes; %s", case.geometry.lower_radius, case.geometry.lower_radius - mr.inner_radius,
                 f"sprung ({mr.mass:g} kg on {mr.stiffness:g} N/m)" if mr.sprung else "fixed",
                 point["mating_omega_rad_s"], mc.stats["elements"], mc.stats["nodes"],
                 case.mating_material.temperature_summary())
        log.info("stable step of the mating cover L_min/c_d = %.4g s (L_min = %.4g m, c_d = %.1f m/s)",
                 mc.dt_estimate, mc.stats["min_altitude"], case.mating_material.c_d)
    log.info("stable step L_min/c_d = %.4g s (L_min = %.4g m, c_d = %.1f m/s); dt = %.4g s (safety %.2f)",
             cv.dt_estimate, cv.stats["min_altitude"], case.material.c_d, solver.dt, case.solver.safety_factor)
    cols, extra = restart.restore(start, solver)
    if cols is not None:
        solver.records = records_from_series(cols)
    restart.clear_stale(comm, start)
    loop = _Run(solver, out_dir, extra, start.restart)
    t_loop, n_start = time.perf_counter(), solver.n
    loop.loop()
    wall = time.perf_counter() - t_loop
    cols = series(solver.records)
    summary = summarize(solver, cols, wall, steps_run=solver.n - n_start)
    summary["setup_s"] = t_loop - t_start
    summary["restarted_at"] = start.t
    summary["branched_from"] = str(start.source) if start.branch else None
    # how round the (nominal) mesh is: the forcing the mesh adds to the stated imperfections
    summary["roundness"] = on_root(comm, lambda: roundness.spectrum(case.mesh_params(), case.material.E0,
                                                                     case.material.nu))
    summary["imperfection"] = case.to_dict().get("imperfection", {})
    summary.update(point)
    try:
        on_root(comm, lambda: io.write_json(out_dir / "summary.json", summary), catch=OSError)
    except OSError as err:
        raise RunStopped(f"cannot write {out_dir / 'summary.json'}: {err}", EXIT_WRITE_ERROR) from None
    log.debug("summary.json: %s", json.dumps(summary))
    return summary


def run_case(case, out_dir: Path, comm: MPI.Comm = MPI.COMM_WORLD) -> dict:
    """A new run of ``case`` into ``out_dir`` (:func:`run` of :func:`fenics_barring.restart.fresh`); the summary."""
    return run(restart.fresh(case, Path(out_dir)), comm)
