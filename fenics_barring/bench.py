"""Benchmark of the explicit step: the fast path against the naive dolfinx loop (docs/performance.md).

``python -m fenics_barring bench [--preset paper] [--steps N] [--json FILE]`` builds the
mesh, then runs the full rolling-contact model — all Prony terms, rotation at the barring
speed, kinematic contact under the full load, energy bookkeeping and the time-series
records every ``output.interval`` — for N steps with the fast path, and for a few steps
with the naive loop on the same mesh, in the same process:

* **fast**: the compiled element kernel on the UFL strain operator (one compiled call per step and
  rank for the cells: body-frame displacement, vectorised material update, forces), multi-rate
  Prony update, time step a safety factor below 2/ω_max (power iteration);
* **naive**: :class:`fenics_barring.solver.ReferenceForce` — dolfinx interpolation of the
  strain, the numpy Prony update of every term every step, ``assemble_vector`` of the
  internal force every step — with the paper's step L_min/c_d (docs/model.md, "Time integration and energy"). The rest of the
  step (nodes, contact, core, energy) is the shared code.

Both paths use the case's kinematics (``solver.kinematics``, default Green-Lagrange; the
linear strain with ``--set solver.kinematics=linear``). Reported: the kinematics, elements,
nodes, ranks, dt, ns per element per step (wall time × ranks /
(steps × elements), i.e. core-nanoseconds), wall minutes per simulated second, the same
for the naive loop, the speedup (ratio of minutes per simulated second; the per-step
ratio is given too) and the bytes per element of the fast path's arrays. Timings are
wall-clock, the slowest rank's, after a few warm-up steps (numba and FFCx compilation
excluded). Never run as a timed test: the machine's load shows in the numbers.
"""

from __future__ import annotations

import json
import logging
import resource
import time
from pathlib import Path

from mpi4py import MPI

from fenics_barring import config

log = logging.getLogger("fenics_barring")

#: The benchmark's model on top of the shipped ``default`` case: full barring speed and full
#: load from t = 0 (the core settles into the nip within the first milliseconds).
BENCH_OVERRIDES = ("rotation.schedule=constant", "rotation.omega=146.1", "load.ramp_time=0.0",
                   "output.progress=false", "output.xdmf_interval=0.0")

#: ABAQUS/Explicit on 8 domains, the paper's figure: 5 h of wall time per simulated second.
PAPER_MINUTES_PER_SIMULATED_SECOND = 300.0

WARMUP_STEPS = 3


def bench_case(preset: str = "paper", overrides=()) -> config.Case:
    """The benchmark's case on the mesh ``preset``, with extra ``section.key=value`` overrides."""
    return config.load_case("default", [*BENCH_OVERRIDES, f"mesh.preset={preset}", *overrides])


def _time_steps(solver, steps: int, comm: MPI.Comm) -> float:
    """Wall seconds (slowest rank) of ``steps`` steps, recording every output interval as ``run`` does."""
    every = solver.output_every()
    for _ in range(WARMUP_STEPS):
        solver.step(record=solver.n % every == 0)
    comm.Barrier()
    t0 = time.perf_counter()
    n_end = solver.n + steps
    while solver.n < n_end:
        solver.step(record=solver.n % every == 0)
    wall = time.perf_counter() - t0
    return comm.allreduce(wall, op=MPI.MAX)


def _fast_bytes(solver) -> int:
    """Bytes of the arrays the fast step reads or writes on this rank: cells (kernel data, Prony
    state) and nodes (positions, velocities, displacements, forces, masses, index sets)."""
    cv = solver.cover
    nodal = (solver.x, solver.v, solver.u, solver.f_lab, cv.X, cv.mass, cv.free, cv.tied, cv.is_outer)
    return solver.force.nbytes() + sum(a.nbytes for a in nodal)


def run_benchmark(preset: str = "paper", steps: int = 8192, baseline_steps: int = 100, overrides=(),
                  comm: MPI.Comm = MPI.COMM_WORLD) -> dict:
    """Run the fast path and the naive loop on one mesh; returns the figures (same on every rank)."""
    from fenics_barring.solver import Cover, Solver  # lazy: dolfinx, numba

    fast_case = bench_case(preset, overrides)
    t_setup = time.perf_counter()
    cover = Cover(fast_case, comm)
    fast = Solver(fast_case, comm, cover=cover)
    setup = comm.allreduce(time.perf_counter() - t_setup, op=MPI.MAX)
    stats, ranks = cover.stats, comm.size
    log.info("bench: mesh %s, %d elements, %d nodes, %d ranks (set-up %.1f s)", preset, stats["elements"],
             stats["nodes"], ranks, setup)
    wall = _time_steps(fast, steps, comm)
    step_s = wall / steps
    n_bytes = comm.allreduce(_fast_bytes(fast), op=MPI.SUM)
    energy_error = max((r.energies["rel_error"] for r in fast.records[1:]), default=0.0)
    n_contact = fast.records[-1].n_contact if fast.records else 0
    intervals = [int(m) for m in fast.force.intervals(fast.dt)[0]]
    del fast

    naive_case = bench_case(preset, [*overrides, "solver.path=reference", "solver.prony_multirate=false",
                                     "solver.stable_step=altitude"])
    naive_cover = Cover(naive_case, comm)
    naive = Solver(naive_case, comm, cover=naive_cover)
    naive_wall = _time_steps(naive, baseline_steps, comm)
    naive_step_s = naive_wall / baseline_steps
    del naive

    minutes = step_s / cover.dt / 60.0
    naive_minutes = naive_step_s / naive_cover.dt / 60.0
    elements = stats["elements"]
    result = {
        "preset": preset, "kinematics": fast_case.solver.kinematics,
        "elements": elements, "nodes": stats["nodes"], "ranks": ranks,
        "dt": cover.dt, "dt_power": cover.dt_power, "dt_altitude": cover.dt_estimate,
        "safety_factor": fast_case.solver.safety_factor, "steps": steps,
        "step_us": 1e6 * step_s,
        "ns_per_element_step": 1e9 * step_s * ranks / elements,
        "minutes_per_simulated_second": minutes,
        "baseline_dt": naive_cover.dt, "baseline_steps": baseline_steps, "baseline_step_us": 1e6 * naive_step_s,
        "baseline_ns_per_element_step": 1e9 * naive_step_s * ranks / elements,
        "baseline_minutes_per_simulated_second": naive_minutes,
        "speedup": naive_minutes / minutes,
        "speedup_per_step": naive_step_s / step_s,
        "paper_minutes_per_simulated_second": PAPER_MINUTES_PER_SIMULATED_SECOND,
        "speedup_vs_paper": PAPER_MINUTES_PER_SIMULATED_SECOND / minutes,
        "bytes_per_element": n_bytes / elements,
        "max_rss_mb": comm.allreduce(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, op=MPI.MAX),
        "prony_multirate": fast_case.solver.prony_multirate,
        "multirate_intervals": intervals,
        "energy_error": energy_error, "contact_nodes": n_contact,
    }
    return result


def report(result: dict) -> None:
    """Log the benchmark's table (rank 0)."""
    r = result
    log.info("kinematics: %s", r["kinematics"])
    log.info("elements: %d", r["elements"])
    log.info("nodes: %d", r["nodes"])
    log.info("ranks: %d", r["ranks"])
    log.info("dt: %.4g s (2/ω_max = %.4g s, L_min/c_d = %.4g s, safety %.2f); naive loop dt: %.4g s",
             r["dt"], r["dt_power"] or float("nan"), r["dt_altitude"], r["safety_factor"], r["baseline_dt"])
    log.info("multi-rate Prony intervals (steps): %s", r["multirate_intervals"])
    log.info("fast step: %.1f us/step, %.2f ns per element per step (x ranks), %.2f min per simulated second",
             r["step_us"], r["ns_per_element_step"], r["minutes_per_simulated_second"])
    log.info("naive dolfinx loop: %.1f us/step, %.1f ns per element per step, %.1f min per simulated second",
             r["baseline_step_us"], r["baseline_ns_per_element_step"], r["baseline_minutes_per_simulated_second"])
    log.info("speedup: %.1fx per simulated second (%.1fx per step); paper (ABAQUS, 8 domains): %.0f min per "
             "simulated second, %.1fx", r["speedup"], r["speedup_per_step"], r["paper_minutes_per_simulated_second"],
             r["speedup_vs_paper"])
    log.info("memory: %.0f bytes per element (fast-path arrays); peak RSS %.0f MB per rank",
             r["bytes_per_element"], r["max_rss_mb"])
    log.info("energy error over the fast run: %.2e (%d nodes in contact at the end)", r["energy_error"],
             r["contact_nodes"])


def main(preset: str, steps: int, baseline_steps: int, json_file: Path | None, overrides=(),
         comm: MPI.Comm = MPI.COMM_WORLD) -> dict:
    """The ``bench`` command: run, log the table, write the JSON file (rank 0)."""
    result = run_benchmark(preset, steps, baseline_steps, overrides, comm)
    report(result)
    if json_file is not None and comm.rank == 0:
        json_file = Path(json_file)
        json_file.parent.mkdir(parents=True, exist_ok=True)
        json_file.write_text(json.dumps(result, indent=2) + "\n")
        log.info("wrote %s", json_file)
    return result
