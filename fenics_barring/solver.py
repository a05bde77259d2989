"""Explicit central-difference solver of the rolling cover (paper Eqs. 3-5, SPEC §2-§5).

Formulation
-----------
The cover's strain is measured in the frame rotating with the core (SPEC §2): with the
prescribed θ(t), node i has lab position x_i = R(θ)(X_i + u_i), and its body-frame
displacement u_i = R(θ)ᵀ x_i - X_i enters the small-strain viscoelastic law exactly.
The state advanced by the central-difference scheme is the lab position x and the lab
half-step velocity v of every node; the internal force R(θ) f_int(u) is the only force on
a free node besides contact. Centrifugal, Coriolis and Euler effects are therefore those
of the exact rotation R(θ^n) at every step rather than added terms: the scheme is the
body-frame equation of motion m(ü + 2Ω×u̇ + Ω̇×(X+u) + Ω×(Ω×(X+u))) = Rᵀf_c - f_int
with its kinematics integrated in the lab, where central differences conserve kinetic
energy and angular momentum exactly for impulsive forces such as kinematic contact
(see docs/formulation.md and the rotation tests V4).

* Inner-edge nodes are tied to the rigid core: x = R(θ) X + (0, y_c).
* The core translates vertically (y_c positive up) on a spring-damper, under the load
  -F(t) (pushing down), with the cover's internal force on the tied nodes.
* Outer-surface nodes contact the rigid lower cylinder (contact.py).

Everything is per unit axial width inside (see Case.core_per_width); outputs are
multiplied by the width (N, J).

Two interchangeable internal-force paths: ``reference`` (dolfinx interpolation and
``assemble_vector`` each step, numpy material update: the oracle) and ``fast`` (one fused
numba kernel on the CSR of the UFL strain operator). Everything else is shared.
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from dolfinx import fem, la
from mpi4py import MPI

from fenics_barring import analysis, energy, kernels, material
from fenics_barring.contact import lower_centre
from fenics_barring.forms import (InternalForceForm, Spaces, StrainOperator, ghost_accumulate,
                                  lumped_mass)
from fenics_barring.mesh import INNER_EDGE, OUTER_SURFACE, load_mesh, mesh_stats, stable_dt_estimate

log = logging.getLogger("fenics_barring")


@dataclass
class MaterialState:
    """Per owned cell: strain (ε_xx, ε_yy, ε_xy) of the last evaluation, h (n, m_g, 3), v (n, m_k)."""

    eps: np.ndarray
    h: np.ndarray
    v: np.ndarray

    @classmethod
    def zeros(cls, n_cells: int, prony: material.Prony) -> "MaterialState":
        return cls(np.zeros((n_cells, 3)), np.zeros((n_cells, len(prony.g), 3)),
                   np.zeros((n_cells, len(prony.k))))

    def free_energy(self, prony: material.Prony, area: np.ndarray) -> float:
        """Σ ψ A over the owned cells (J/m)."""
        dev, phi = material.split(self.eps)
        return float(material.free_energy_density(dev, phi, self.h, self.v, prony) @ area)


class Cover:
    """The discrete cover, built once per run: mesh, spaces, operators, node sets, mass, dt."""

    def __init__(self, case, comm: MPI.Comm = MPI.COMM_WORLD):
        self.case, self.comm = case, comm
        self.mesh_data = load_mesh(case.mesh_params(), comm)
        self.stats = mesh_stats(self.mesh_data)
        self.spaces = sp = Spaces(self.mesh_data.mesh)
        mat = case.material
        self.prony = material.Prony.from_material(mat)
        self.X = sp.node_coordinates()
        self.mass = lumped_mass(sp, mat.density)
        self.area = sp.cell_areas()
        ft = self.mesh_data.facet_tags
        V = sp.V
        self.mesh_data.mesh.topology.create_connectivity(1, 2)
        self.tied = np.sort(fem.locate_dofs_topological(V, 1, ft.find(INNER_EDGE))).astype(np.int64)
        outer = np.sort(fem.locate_dofs_topological(V, 1, ft.find(OUTER_SURFACE))).astype(np.int64)
        self.is_outer = np.zeros(sp.n_local, dtype=np.bool_)
        self.is_outer[outer] = True
        free = np.ones(sp.n_local, dtype=np.bool_)
        free[self.tied] = False
        self.free = np.flatnonzero(free).astype(np.int64)
        owned = lambda idx: idx[idx < sp.n_owned]  # noqa: E731
        self.tied_owned = owned(self.tied)
        self.cover_mass = comm.allreduce(float(self.mass[: sp.n_owned].sum()), op=MPI.SUM)
        self.tied_mass = comm.allreduce(float(self.mass[self.tied_owned].sum()), op=MPI.SUM)
        self.tied_moment = comm.allreduce(self.mass[self.tied_owned] @ self.X[self.tied_owned], op=MPI.SUM)
        self.dt_estimate = stable_dt_estimate(self.stats["min_altitude"], mat.E0, mat.nu, mat.density)
        self.dt = case.solver.safety_factor * self.dt_estimate

    @property
    def n_cells(self) -> int:
        return self.spaces.n_cells


class ReferenceForce:
    """Internal force by dolfinx every step (the oracle): interpolate ε, update Prony, assemble."""

    def __init__(self, cover: Cover):
        self.form = InternalForceForm(cover.spaces)
        self.prony, self.area = cover.prony, cover.area

    def __call__(self, u_flat: np.ndarray, state: MaterialState, dt: float) -> tuple[np.ndarray, float]:
        """Forces (2 n_local,) N/m in the body frame and dissipation (J/m, owned cells) over dt.

        dt = 0 evaluates the stress without advancing the internal variables.
        """
        eps = self.form.strains(u_flat)
        dev, phi = material.split(eps)
        diss = 0.0
        if dt > 0.0:
            dev0, phi0 = material.split(state.eps)
            h, v = material.update_internal(state.h, state.v, dev0, phi0, dev, phi, dt, self.prony)
            diss = float(material.dissipation_increment(state.h, h, state.v, v, dt, self.prony) @ self.area)
            state.h, state.v = h, v
        state.eps = eps
        sig = material.stress(dev, phi, state.h, state.v, self.prony)
        return self.form.forces(sig[:, [0, 1, 3]]), diss


class FastForce:
    """Internal force by the fused numba kernel on the CSR of the UFL strain operator."""

    def __init__(self, cover: Cover):
        self.B = StrainOperator(cover.spaces)
        self.prony, self.area = cover.prony, cover.area
        self.vec = la.create_petsc_vector(cover.spaces.V.dofmap.index_map, 2)
        p = self.prony
        self.update = np.ones(len(p.g) + len(p.k), dtype=np.bool_)
        self._coef_dt = None

    def _coefficients(self, dt: float):
        if self._coef_dt != dt:
            p = self.prony
            ag, bg = material.exponential_weights(dt, p.tau_g) if dt > 0 else (np.ones(len(p.g)),) * 2
            ak, bk = material.exponential_weights(dt, p.tau_k) if dt > 0 else (np.ones(len(p.k)),) * 2
            inv = 1.0 / dt if dt > 0 else 0.0
            self._coef = (ag, bg - ag, 1.0 - bg, ak, bk - ak, 1.0 - bk,
                          2.0 * p.G0 * p.g * p.tau_g * inv, p.K0 * p.k * p.tau_k * inv)
            self._coef_dt = dt
        return self._coef

    def __call__(self, u_flat: np.ndarray, state: MaterialState, dt: float) -> tuple[np.ndarray, float]:
        p, B = self.prony, self.B
        with self.vec.localForm() as loc:
            f = loc.array
            diss = kernels.cell_forces(B.indptr, B.indices, B.data, self.area, u_flat, state.eps, state.h,
                                       state.v, p.G0, p.K0, p.g, p.k, *self._coefficients(dt), self.update, f)
        ghost_accumulate(self.vec)
        with self.vec.localForm() as loc:
            return loc.array.copy(), diss


@dataclass
class Record:
    """One time-series sample (full-width units: N, J)."""

    t: float
    theta: float
    omega: float
    y: float
    ydot: float
    contact_force: float
    n_contact: int
    nip_half_width: float
    penetration: float
    energies: dict = field(default_factory=dict)


class Solver:
    """State and time loop. ``step()`` advances one Δt; ``run(until)`` loops with output."""

    def __init__(self, case, comm: MPI.Comm = MPI.COMM_WORLD, path: str | None = None, cover: Cover | None = None):
        self.case, self.comm = case, comm
        self.cover = cv = cover if cover is not None else Cover(case, comm)
        self.path = path or case.solver.path
        self.force = FastForce(cv) if self.path == "fast" else ReferenceForce(cv)
        self.schedule = case.rotation.to_schedule()
        self.m_total, self.k, self.c = case.core_per_width()
        self.m_core = self.m_total - cv.cover_mass
        if self.m_core <= 0:
            from fenics_barring.errors import InputError
            raise InputError(f"core.total_mass = {case.core.total_mass} must exceed the cover's mass "
                             f"{cv.cover_mass * case.geometry.width:.4g} kg")
        self.m_rigid = self.m_core + cv.tied_mass
        self.centre = lower_centre(case.geometry.outer_radius, case.geometry.lower_radius)
        self.dt = cv.dt
        n = cv.spaces.n_local
        self.u = np.zeros((n, 2))
        self.f_lab = np.zeros((n, 2))
        self.out = np.zeros(8)
        self.material = MaterialState.zeros(cv.n_cells, cv.prony)
        self.work = energy.WorkAccumulators()
        self.records: list[Record] = []
        self.reset()

    # -- state ---------------------------------------------------------------------------------
    def reset(self) -> None:
        """State at t = 0: u = 0, rigid rotation at ω(0), core at rest at y = 0 (touching the lower cylinder)."""
        cv = self.cover
        w = float(self.schedule.omega(0.0))
        self.theta_prev = -w * self.dt
        c, s = math.cos(self.theta_prev), math.sin(self.theta_prev)
        self.x = cv.X.copy()
        # central differences need v^{-1/2} = (x^0 - x^{-1})/Δt of the rigid rotation, not ω J X at t = 0
        self.v = (cv.X - cv.X @ np.array([[c, -s], [s, c]]).T) / self.dt
        self.y, self.ydot = 0.0, 0.0
        self.n = 0
        self.material = MaterialState.zeros(cv.n_cells, cv.prony)
        self.work = energy.WorkAccumulators()
        self.E0 = None
        self.records = []

    @property
    def t(self) -> float:
        return self.n * self.dt

    def theta(self, t: float) -> float:
        return float(self.schedule.theta(t))

    def omega(self, t: float) -> float:
        return float(self.schedule.omega(t))

    def load(self, t: float) -> float:
        """Load per width (N/m) applied over the step [t, t + Δt): the ramp, plus the kick as a one-step force."""
        ld = self.case.load
        F = self.case.force_per_width(t)
        if ld.kick_impulse > 0 and t <= ld.kick_time < t + self.dt:
            F += ld.kick_impulse / self.case.geometry.width / self.dt
        return F

    def contact_active(self, t: float) -> bool:
        ct = self.case.contact
        return bool(ct.enabled and (ct.removal_time is None or t < ct.removal_time))

    # -- one step ------------------------------------------------------------------------------
    def internal_force(self) -> tuple[np.ndarray, float]:
        """Body-frame internal forces (n_local, 2) at the current state; advances the Prony state."""
        th = self.theta(self.t)
        kernels.body_displacement(self.x, self.cover.X, math.cos(th), math.sin(th), self.u)
        f, diss = self.force(self.u.ravel(), self.material, self.dt if self.n > 0 else 0.0)
        return f.reshape(-1, 2), diss

    def step(self, record: bool = False) -> None:
        cv, dt, comm = self.cover, self.dt, self.comm
        t0, t1 = self.t, self.t + dt
        th0, th1 = self.theta(t0), self.theta(t1)
        c0, s0, c1, s1 = math.cos(th0), math.sin(th0), math.cos(th1), math.sin(th1)
        if record:
            ke_minus = kernels.kinetic_energy(self.v, cv.mass, cv.spaces.n_owned)
        f_body, diss = self.internal_force()
        kernels.lab_forces(f_body, c0, s0, self.f_lab)
        fy_tied = comm.allreduce(float(self.f_lab[cv.tied_owned, 1].sum()), op=MPI.SUM)
        # rigid core + tied nodes, vertical: m_rigid ÿ + [Σ m_t R̈ X_t]_y = -F - k y - c ẏ - Σ f_t,y
        Sx, Sy = cv.tied_moment
        cm, sm = math.cos(self.theta_prev), math.sin(self.theta_prev)
        rot = ((s1 - 2 * s0 + sm) * Sx + (c1 - 2 * c0 + cm) * Sy) / dt**2
        F = self.load(t0)
        rhs = -F - self.k * self.y - fy_tied - rot
        vm = self.ydot
        vp = (vm * (self.m_rigid / dt - 0.5 * self.c) + rhs) / (self.m_rigid / dt + 0.5 * self.c)
        y_new = self.y + dt * vp
        kernels.advance_nodes(self.x, self.v, self.f_lab, cv.mass, cv.free, cv.is_outer, cv.tied, cv.X,
                              cv.spaces.n_owned, dt, c1, s1, y_new, self.contact_active(t1),
                              self.centre[0], self.centre[1], self.case.geometry.lower_radius, self.out)
        w_load, ev, drive_core = energy.core_increments(F, self.k, self.c, self.y, vm, vp, self.m_core, dt)
        root = comm.rank == 0
        inc = np.array([diss, self.out[0] + (drive_core if root else 0.0), self.out[1],
                        w_load if root else 0.0, ev if root else 0.0])
        if record:
            self._record(f_body, ke_minus, inc, vm, vp, th0)
        wk = self.work
        wk.ECD += inc[0]
        wk.EW_drive += inc[1]
        wk.EPW += inc[2]
        wk.EW_load += inc[3]
        wk.EV += inc[4]
        self.theta_prev = th0
        self.y, self.ydot = y_new, vp
        self.n += 1

    def _record(self, f_body, ke_minus, inc, vm, vp, th0) -> None:
        """Sample the state at t^n (energies at integer steps: KE^n = ½(KE^{n-½} + KE^{n+½}))."""
        cv, comm, W = self.cover, self.comm, self.case.geometry.width
        ke_plus = kernels.kinetic_energy(self.v, cv.mass, cv.spaces.n_owned)
        psi = self.material.free_energy(cv.prony, cv.area)
        wk = self.work
        local = np.array([0.5 * (ke_minus + ke_plus), psi, wk.ECD + inc[0], wk.EV + 0.5 * inc[4],
                          wk.EW_load + 0.5 * inc[3], wk.EW_drive + 0.5 * inc[1], wk.EPW + 0.5 * inc[2],
                          self.out[2], self.out[3]])
        tot = comm.allreduce(local, op=MPI.SUM)
        xmin = comm.allreduce(self.out[4], op=MPI.MIN)
        xmax = comm.allreduce(self.out[5], op=MPI.MAX)
        pen = comm.allreduce(self.out[7], op=MPI.MAX)
        vbar = 0.5 * (vm + vp)
        ke = tot[0] + 0.5 * self.m_core * vbar**2
        ee = tot[1] + 0.5 * self.k * self.y**2
        e = energy.balance(W * ee, W * tot[2], W * tot[3], W * ke, W * tot[4], W * tot[5], W * tot[6])
        if self.E0 is None:
            self.E0 = e["ETOT"]
        e = energy.balance(W * ee, W * tot[2], W * tot[3], W * ke, W * tot[4], W * tot[5], W * tot[6], self.E0)
        n_c = int(round(tot[8]))
        self.records.append(Record(self.t, th0, self.omega(self.t), self.y, vbar, W * tot[7], n_c,
                                   0.5 * (xmax - xmin) if n_c > 0 else 0.0, pen, e))

    # -- loop ------------------------------------------------------------------------------------
    def output_every(self) -> int:
        return max(1, int(round(self.case.output.interval / self.dt)))

    def run(self, until: float, callback=None) -> None:
        """Step until t ≥ until, recording every output interval; callback(solver) after each record."""
        every = self.output_every()
        n_end = int(math.ceil(until / self.dt - 1e-9))
        while self.n < n_end:
            rec = self.n % every == 0
            self.step(record=rec)
            if rec and callback is not None:
                callback(self)


def series(records: list[Record]) -> dict[str, np.ndarray]:
    """Columns of the time series (SI, full width)."""
    cols = {name: np.array([getattr(r, name) for r in records], dtype=float)
            for name in ("t", "theta", "omega", "y", "ydot", "contact_force", "n_contact",
                         "nip_half_width", "penetration")}
    for key in energy.TERMS:
        cols[key] = np.array([r.energies[key] for r in records], dtype=float)
    return cols


def summarize(solver: Solver, cols: dict, wall_s: float) -> dict:
    """The run's summary.json content."""
    cv, case = solver.cover, solver.case
    scale = np.max(np.abs(np.vstack([cols[k] for k in ("EE", "ECD", "EV", "EKE", "EW", "EPW")])), axis=0)
    ok = scale >= 1e-3 * scale.max() if scale.size else scale
    summary = {
        "case": case.name, "path": solver.path,
        "elements": cv.stats["elements"], "nodes": cv.stats["nodes"], "ranks": solver.comm.size,
        "dt": solver.dt, "dt_estimate": cv.dt_estimate, "safety_factor": case.solver.safety_factor,
        "steps": solver.n, "wall_s": wall_s, "final_time": solver.t,
        "ns_per_element_step": 1e9 * wall_s * solver.comm.size / max(solver.n * cv.stats["elements"], 1),
        "max_rel_energy_error": float(np.max(cols["rel_error"][ok])) if np.any(ok) else 0.0,
        "cover_mass_kg": cv.cover_mass * case.geometry.width,
    }
    summary.update(analysis.settled_load_summary(cols, case))
    return summary


def run_case(case, out_dir: Path, comm: MPI.Comm = MPI.COMM_WORLD) -> dict:
    """Run a case: time series (HDF5) and summary.json in out_dir; returns the summary."""
    from fenics_barring import io
    out_dir = Path(out_dir)
    t_start = time.perf_counter()
    solver = Solver(case, comm)
    cv = solver.cover
    log.info("mesh: %d elements, %d nodes, %d ranks", cv.stats["elements"], cv.stats["nodes"], comm.size)
    log.info("stable step L_min/c_d = %.4g s (L_min = %.4g m, c_d = %.1f m/s); dt = %.4g s (safety %.2f)",
             cv.dt_estimate, cv.stats["min_altitude"], case.material.c_d, solver.dt, case.solver.safety_factor)
    progress = io.Progress(case.end_time, solver.dt, comm, enabled=case.output.progress)
    t_loop = time.perf_counter()
    solver.run(case.end_time, callback=progress.update)
    progress.close()
    wall = time.perf_counter() - t_loop
    cols = series(solver.records)
    summary = summarize(solver, cols, wall)
    summary["setup_s"] = t_loop - t_start
    if comm.rank == 0:
        out_dir.mkdir(parents=True, exist_ok=True)
        io.write_time_series(out_dir / "timeseries.h5", cols, case)
        io.write_json(out_dir / "summary.json", summary)
        log.info("summary: %s", json.dumps(summary))
    comm.barrier()
    return summary
