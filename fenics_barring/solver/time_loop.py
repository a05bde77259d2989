"""The explicit time loop (:class:`Solver`): the state of the nodes, of the core and of the mating roll, the
prescribed rotation and the contact's schedule, one central-difference step (docs/model.md, "Time integration and energy") with the energy
books, and the records of a run."""

from __future__ import annotations

import math

import numpy as np
from mpi4py import MPI

from fenics_barring import energy, imperfections, kernels, surface_contact
from fenics_barring.config import CaseError
from fenics_barring.errors import InputError
from fenics_barring.roll import RigidBody
from fenics_barring.solver.cover import Cover, MaterialState
from fenics_barring.solver.force_paths import FastForce, ReferenceForce
from fenics_barring.solver.mating_cover import CoveredRoll
from fenics_barring.solver.nip_surfaces import NipSurface
from fenics_barring.solver.records import Record


class Solver:
    """State and time loop. ``step()`` advances one Δt; ``run(until)`` loops with output."""

    def __init__(self, case, comm: MPI.Comm = MPI.COMM_WORLD, path: str | None = None, cover: Cover | None = None):
        self.case, self.comm = case, comm
        self.cover = cv = cover if cover is not None else Cover(case, comm)
        self.path = path or case.solver.path
        self.force = (FastForce(cv, case.solver.prony_multirate) if self.path == "fast"
                      else ReferenceForce(cv))
        self.schedule = case.rotation.to_schedule()
        self.m_total, self.k, self.c = case.core_per_width()
        self.m_core = float(self.m_total - cv.cover_mass)  # Python floats: the step's scalar arithmetic
        if self.m_core <= 0:
            raise InputError(f"core.total_mass = {case.core.total_mass} must exceed the cover's mass "
                             f"{cv.cover_mass * case.geometry.width:.4g} kg")
        self.core = RigidBody(self.m_core, self.k, self.c, carried=cv.tied_mass)  # with the tied nodes
        sprung = case.mating_per_width()  # the mating roll's body; None: fixed in the lab
        self.mating = RigidBody(*sprung) if sprung is not None and not case.mating_roll.covered else None
        ct = case.contact   # contact is on at t while t < this (-inf: never; inf: to the end)
        self._contact_until = (-math.inf if not ct.enabled else math.inf if ct.removal_time is None
                               else float(ct.removal_time))
        g, imp = case.geometry, case.imperfection
        # the lower cylinder's lab centre, at t^{n+1} during a step (moves with its eccentricity),
        # lowered by `drop` where the imperfect roll would start inside it
        self._speed_ratio = case.mating_roll.speed_ratio
        c0 = imperfections.lower_centre(0.0, imp, g.outer_radius, g.lower_radius, speed_ratio=self._speed_ratio)
        self.drop = comm.allreduce(imperfections.touching_drop(cv.X[cv.is_outer], c0, g.lower_radius), op=MPI.MAX)
        self.centre = np.array(imperfections.lower_centre(0.0, imp, g.outer_radius, g.lower_radius, self.drop,
                                                          speed_ratio=self._speed_ratio))
        #: a covered mating roll (:class:`CoveredRoll`: its cover on its core), None for a rigid one
        self.pair = None
        self.dt = cv.dt
        if case.mating_roll.covered:
            self._start_pair()
        n = cv.spaces.n_local
        self.u = np.zeros((n, 2))
        self.f_lab = np.zeros((n, 2))
        self.out = np.zeros(9)
        # per-step kernel inputs, fixed for the run: Δt/m per local node (s m/kg), the node runs of the
        # node pass, the tied and owned tied nodes as uint32 (unsigned: no negative-index handling),
        # the reduction buffer, the tied nodes' mass moment Σ m X as Python floats
        self._dt_over_mass = self.dt / cv.mass
        self._normal_predicted = case.contact.normal == "predicted"   # the kinematic correction's normal at x*
        self._node_sets = kernels.node_sets(cv.free, cv.is_outer, cv.tied, cv.spaces.n_owned)
        self._tied, self._tied_owned = (a.astype(np.uint32) for a in (cv.tied, cv.tied_owned))
        self._tied_moment = tuple(float(m) for m in cv.tied_moment)
        self._lower_radius = float(case.geometry.lower_radius)
        self._reduce_buf = np.zeros(1)
        self._sched = None
        self.material = MaterialState.zeros(cv.n_cells, cv.prony)
        self.work = energy.WorkAccumulators()
        self.records: list[Record] = []
        self.reset()

    # -- state ---------------------------------------------------------------------------------
    def reset(self) -> None:
        """State at t = 0: u = 0, rigid rotation at ω(0), core and mating roll at rest at y = 0 (touching)."""
        cv = self.cover
        w = float(self.schedule.omega(0.0))
        self.theta_prev = -w * self.dt
        c, s = math.cos(self.theta_prev), math.sin(self.theta_prev)
        self.x = cv.X.copy()
        # central differences need v^{-1/2} = (x^0 - x^{-1})/Δt of the rigid rotation, not ω J X at t = 0
        self.v = (cv.X - cv.X @ np.array([[c, -s], [s, c]]).T) / self.dt
        self.y, self.ydot = 0.0, 0.0
        if self.mating is not None:
            self.mating.y, self.mating.v = 0.0, 0.0
        #: the cover's vertical contact resultant of the last step (N/m, all ranks): its reaction acts on a
        #: sprung mating roll in the next step
        self.nip_force = 0.0
        self.n = 0
        self.material = MaterialState.zeros(cv.n_cells, cv.prony)
        self.work = energy.WorkAccumulators()
        self.E0 = None
        self.records = []
        if self.pair is not None:
            self.pair.reset(self.dt, self.theta_prev)
            #: the last step's nip seen from each surface, upper then mating: (nodes in contact, half-width m,
            #: vertical contact resultant on that cover N/m)
            self.nip_sides = ((0, 0.0, 0.0), (0, 0.0, 0.0))

    def _start_pair(self) -> None:
        """A covered mating roll (:class:`CoveredRoll`): its cover, core and nip surface, and the step both covers
        take, the smaller of their stable steps."""
        case = self.case
        if case.imperfection.lower_eccentricity != 0.0:
            raise CaseError(f"imperfection.lower_eccentricity = {case.imperfection.lower_eccentricity:g} needs a rigid "
                            "mating roll (a covered one is round: leave mating_roll.inner_radius unset or the "
                            "eccentricity 0)")
        self.pair = CoveredRoll(case, self.comm, self.path, self.centre.copy())
        self.mating = self.pair.body
        self.dt = min(self.cover.dt, self.pair.cover.dt)
        self._surfaces = (NipSurface(self.cover, self.comm), NipSurface(self.pair.cover, self.comm))
        # the nip search's reach: two node spacings of the coarser surface beyond the other roll's radius
        radii = (case.geometry.outer_radius, case.geometry.lower_radius)
        self._nip_margin = 2.0 * max(2 * math.pi * r / sf.size for r, sf in zip(radii, self._surfaces))

    @property
    def y(self) -> float:
        """The core's vertical displacement y^n (m, positive up)."""
        return self.core.y

    @y.setter
    def y(self, value: float) -> None:
        self.core.y = value

    @property
    def ydot(self) -> float:
        """The core's half-step velocity ẏ^{n-½} (m/s)."""
        return self.core.v

    @ydot.setter
    def ydot(self, value: float) -> None:
        self.core.v = value

    @property
    def t(self) -> float:
        return self.n * self.dt

    def theta(self, t: float) -> float:
        return float(self.schedule.theta(t))

    def omega(self, t: float) -> float:
        return float(self.schedule.omega(t))

    def contact_active(self, t: float) -> bool:
        """Whether the lower cylinder touches at time t (s): contact.enabled and t < contact.removal_time."""
        return t < self._contact_until

    # -- one step ------------------------------------------------------------------------------
    #: steps per block of precomputed schedule values (θ, load)
    SCHEDULE_BLOCK = 4096

    def _schedule_at(self, n: int) -> tuple[float, float, float, float, float]:
        """(θ(t^n), θ(t^{n+1}), F(t^n) per width, c_x, c_y(t^{n+1})), t^n = n Δt, from blocks of
        vectorised schedule values.

        The same schedule functions as :meth:`theta`, evaluated on arrays of SCHEDULE_BLOCK
        steps at a time instead of twice per step. F is the load ramp (N/m) over the step
        [t^n, t^{n+1}), plus the kick (load.kick_impulse, N s) as a one-step force; c the mating
        roll's centre on its axis at rest (m, :func:`fenics_barring.imperfections.lower_centre`: its
        eccentricity turning at its own speed; a sprung roll's displacement is added in :meth:`step`).
        """
        blk = self._sched
        if blk is None or not blk[0] <= n < blk[0] + self.SCHEDULE_BLOCK:
            t = (n + np.arange(self.SCHEDULE_BLOCK + 1)) * self.dt
            theta = np.asarray(self.schedule.theta(t), dtype=float)
            load = np.asarray(self.case.force_per_width(t), dtype=float) * np.ones_like(t)
            kick = self.case.load
            if kick.kick_impulse > 0:   # the kick: a one-step force over the step holding kick_time
                load[(t <= kick.kick_time) & (kick.kick_time < t + self.dt)] += (
                    kick.kick_impulse / self.case.geometry.width / self.dt)
            g = self.case.geometry
            cx, cy = imperfections.lower_centre(theta, self.case.imperfection, g.outer_radius, g.lower_radius,
                                                self.drop, speed_ratio=self._speed_ratio)
            blk = self._sched = (n, theta.tolist(), load.tolist(), cx.tolist(), cy.tolist())
        i = n - blk[0]
        return blk[1][i], blk[1][i + 1], blk[2][i], blk[3][i + 1], blk[4][i + 1]

    def body_displacement(self) -> np.ndarray:
        """A new (n_local, 2) array of the body-frame displacements u = R(θ)ᵀx - X at the current time (m)."""
        th = self.theta(self.t)
        u = np.empty_like(self.cover.X)
        kernels.body_displacement(self.x, self.cover.X, math.cos(th), math.sin(th), u)
        return u

    def internal_force(self) -> tuple[np.ndarray, float]:
        """Body-frame internal forces (n_local, 2) at the current state; advances the Prony state.

        The array returned by the fast path is its own buffer, overwritten by the next call.
        """
        th = self._schedule_at(self.n)[0]
        kernels.body_displacement(self.x, self.cover.X, math.cos(th), math.sin(th), self.u)
        f, diss = self.force(self.u.reshape(-1), self.material, self.dt if self.n > 0 else 0.0)
        return f.reshape(-1, 2), diss

    def step(self, record: bool = False) -> None:
        """Advance one central-difference step Δt (docs/model.md, "Time integration and energy"); ``record`` samples t^n first.

        Per step on the fast path: one compiled call for the cells (body-frame displacement, the
        slow Prony terms when due in a call of their own, the force pass, the cover's vertical
        force on this rank's tied nodes; :meth:`FastForce.step_forces`), the force's ghost exchange
        with the reduction of that vertical force running during it, the core's scalar update, one
        compiled pass over the nodes (rotation to the lab, central difference, kinematic contact;
        ``f_lab`` holds the lab force). The reference path computes the same through
        :meth:`internal_force` and a blocking reduction. No numpy array is allocated unless ``record``.

        A sprung mating roll takes the same central-difference step as the core under its
        spring and the reaction -F_y of the cover's vertical contact resultant F_y of the previous step
        (the force of the kinematic correction is known only once the node pass has run against the
        roll's position at t^{n+1}, so the reaction is applied one step later); the node pass corrects
        against the circle at c(t^{n+1}) = (c_x, c_y + y_l^{n+1}). The reaction's work -F_y v̄_l Δt joins
        the contact work EPW, the roll's dashpot EV, its kinetic and spring energy EKE and EE: each body's
        books close by its own central-difference identity, whatever the lag. On several ranks F_y is
        summed over the ranks by one more reduction per step.
        """
        if self.pair is not None:
            self._step_pair(record)
            return
        cv, dt, comm = self.cover, self.dt, self.comm
        th0, th1, F, cx, cy = self._schedule_at(self.n)
        c0, s0, c1, s1 = math.cos(th0), math.sin(th0), math.cos(th1), math.sin(th1)
        if self.path == "fast":  # one compiled call for the cells; the reduction during the ghost exchange
            f_body, diss, fy_tied = self.force.step_forces(self.x, c0, s0, self.u, self._tied, self.material,
                                                           dt if self.n > 0 else 0.0,
                                                           self._reduce_buf if comm.size > 1 else None)
        else:
            f_body, diss = self.internal_force()
            fy_tied = kernels.tied_force_y(f_body, self._tied_owned, c0, s0)
            if comm.size > 1:
                buf = self._reduce_buf
                buf[0] = fy_tied
                comm.Allreduce(MPI.IN_PLACE, buf, op=MPI.SUM)
                fy_tied = float(buf[0])
        # rigid core + tied nodes (mass core.m), vertical: m ÿ + [Σ m_t R̈ X_t]_y = -F - k y - c ẏ - Σ f_t,y
        Sx, Sy = self._tied_moment
        cm, sm = math.cos(self.theta_prev), math.sin(self.theta_prev)
        rot = ((s1 - 2 * s0 + sm) * Sx + (c1 - 2 * c0 + cm) * Sy) / dt**2
        core = self.core
        rhs = -F - core.k * core.y - fy_tied - rot
        vm = core.v
        vp = core.velocity(rhs, dt)
        y_new = core.y + dt * vp
        ml = self.mating
        if ml is not None:  # the mating roll under its spring and the reaction of the last step's contact
            vpl = ml.velocity(-ml.k * ml.y - self.nip_force, dt)
            yl_new = ml.y + dt * vpl
            cy = cy + yl_new
        kernels.advance_nodes(self.x, self.v, f_body, c0, s0, self.f_lab, self._dt_over_mass, cv.mass, *self._node_sets,
                              cv.X, dt, c1, s1, y_new,
                              self.contact_active((self.n + 1) * dt), cx, cy,
                              self._lower_radius, self._normal_predicted, cm, sm, self.out)
        w_load, ev, drive_core = energy.core_increments(F, core.k, core.c, core.y, vm, vp, self.m_core, dt)
        root = comm.rank == 0
        o = self.out
        w_tied, w_contact, w_rot = o.item(0), o.item(1), o.item(8)
        mating_energy = None
        if ml is not None:  # the reaction's work (contact work on the mating roll) and its dashpot
            if root:
                w_contact += -self.nip_force * 0.5 * (ml.v + vpl) * dt
                ev += ml.dashpot(ml.v, vpl, dt)
            if record:
                mating_energy = (ml.kinetic(vpl), ml.spring_energy(yl_new))
        # drive work: the core-to-cover forces' share, less the rotation's share of the internal-force work
        inc = (diss, w_tied - w_rot + (drive_core if root else 0.0), w_contact,
               w_load if root else 0.0, ev if root else 0.0)
        if record:
            self._record(f_body, np.array(inc), vm, vp, th0, th1, y_new, mating_energy)
        self.work.add(*inc)
        self.theta_prev = th0
        self.centre[0], self.centre[1] = cx, cy
        core.y, core.v = y_new, vp
        if ml is not None:
            ml.y, ml.v = yl_new, vpl
            fy = o.item(2)
            self.nip_force = comm.allreduce(fy, op=MPI.SUM) if comm.size > 1 else fy
        self.n += 1

    def _step_pair(self, record: bool) -> None:
        """One step of two covered rolls (:meth:`step`'s scheme for each roll, the nip between their surfaces).

        Each cover's cells give its internal forces and its core's pull; each core takes its central-difference
        step; each cover's nodes are predicted without contact (:func:`kernels.advance_nodes`), tied nodes on their
        cores at t^{n+1}; then the balanced node-to-segment correction of :mod:`fenics_barring.surface_contact`
        moves both surfaces' nodes and their velocities. The books: each cover's dissipation in ECD, each core's
        dashpot in EV, each roll's drive and core share in EW_drive (the node pass's rotation share W_rot with the
        correction's part, ½ f_body·(R_nᵀ - R_{n+1}ᵀ) Δx, added), the correction's work Σ f_c·v̄ Δt over both
        covers in EPW; the mating roll's kinetic and stored energies join EKE and EE in the record.
        """
        cv, pr, dt = self.cover, self.pair, self.dt
        th0, th1, F, _, _ = self._schedule_at(self.n)
        q = pr.angle_factor
        angles_u = (th0, th1, self.theta_prev)
        angles_l = (q * th0, q * th1, q * self.theta_prev)
        c0, s0 = math.cos(th0), math.sin(th0)
        step_dt = dt if self.n > 0 else 0.0
        several = self.comm.size > 1
        if self.path == "fast":
            f_body, diss, fy_tied = self.force.step_forces(self.x, c0, s0, self.u, self._tied, self.material, step_dt,
                                                           self._reduce_buf if several else None)
        else:
            f_body, diss = self.internal_force()
            fy_tied = kernels.tied_force_y(f_body, self._tied_owned, c0, s0)
            if several:
                fy_tied = self.comm.allreduce(fy_tied, op=MPI.SUM)
        f_l, diss_l, fy_l = pr.cell_forces(angles_l[0], step_dt)
        Sx, Sy = self._tied_moment
        cm, sm = math.cos(self.theta_prev), math.sin(self.theta_prev)
        c1, s1 = math.cos(th1), math.sin(th1)
        rot = ((s1 - 2 * s0 + sm) * Sx + (c1 - 2 * c0 + cm) * Sy) / dt**2
        core = self.core
        vm = core.v
        vp = core.velocity(-F - core.k * core.y - fy_tied - rot, dt)
        y_new = core.y + dt * vp
        vml, vpl, yl_new = pr.core_step(fy_l, *angles_l)
        v_start, vl_start = self.v.copy(), pr.v.copy()
        kernels.advance_nodes(self.x, self.v, f_body, c0, s0, self.f_lab, self._dt_over_mass, cv.mass,
                              *self._node_sets, cv.X, dt, c1, s1, y_new, False, 0.0, 0.0, 1.0, False, cm, sm,
                              self.out)
        pr.advance_nodes(f_l, *angles_l, yl_new)
        o = self.out
        w_rot = o.item(8) + pr.out.item(8)
        w_contact, sides = 0.0, ((0, 0.0, 0.0), (0, 0.0, 0.0))
        root = self.comm.rank == 0
        o[1:8] = 0.0
        if self.contact_active((self.n + 1) * dt):
            du, dl, xs_u, xs_l, depth = self._nip_correction(y_new, pr.rest_centre + np.array([0.0, yl_new]))
            fy = np.zeros(2)
            for k, (x, v, v0, d, mass, fb, angles, own) in enumerate((
                    (self.x, self.v, v_start, du, cv.mass, f_body, angles_u, cv.spaces.n_owned),
                    (pr.x, pr.v, vl_start, dl, pr.cover.mass, f_l, angles_l, pr.cover.spaces.n_owned))):
                work, fy[k], d_rot = _apply_correction(x, v, v0, d, mass, fb, angles, dt, own)
                w_contact += work
                w_rot += d_rot
            o[1], o[2], o[3], o[7] = w_contact, fy[0], xs_u.size if root else 0, depth
            if xs_u.size:
                o[4], o[5] = xs_u.min(), xs_u.max()
            if self.comm.size > 1:
                self.comm.Allreduce(MPI.IN_PLACE, fy, op=MPI.SUM)
            sides = tuple((xs.size, 0.5 * float(xs.max() - xs.min()) if xs.size else 0.0, float(f))
                          for xs, f in ((xs_u, fy[0]), (xs_l, fy[1])))
        w_load, ev, drive = energy.core_increments(F, core.k, core.c, core.y, vm, vp, self.m_core, dt)
        body = pr.body
        if body is not None:
            _, ev_l, drive_l = energy.core_increments(0.0, body.k, body.c, body.y, vml, vpl, body.mass, dt)
            ev += ev_l
            drive += drive_l
        if not root:   # the cores' shares once, the nodes' sums (owned nodes) on every rank
            w_load = ev = drive = 0.0
        drive += o.item(0) + pr.out.item(0) - w_rot
        inc = (diss + diss_l, drive, w_contact, w_load, ev)
        if record:
            ke_l, ee_l = pr.energies(f_l, angles_l[1], vpl, yl_new)
            W = self.case.geometry.width
            n_l, half_l, f_c = sides[1]
            mating = {"y_mating": pr.y, "ydot_mating": 0.5 * (vml + vpl), "contact_force_mating": W * f_c,
                      "n_contact_mating": n_l, "nip_half_width_mating": half_l, "EKE_mating": W * ke_l,
                      "EE_mating": W * ee_l}
            self._record(f_body, np.array(inc), vm, vp, th0, th1, y_new, (ke_l, ee_l), mating)
        self.work.add(*inc)
        self.theta_prev = th0
        core.y, core.v = y_new, vp
        if body is not None:
            body.y, body.v = yl_new, vpl
        self.centre[:] = pr.rest_centre + np.array([0.0, pr.y])
        self.nip_sides = sides
        self.nip_force = sides[0][2]
        self.n += 1

    def _nip_correction(self, y_new: float, centre_l: np.ndarray):
        """The balanced correction of the two surfaces with the cores at t^{n+1} (upper y_new, the mating roll's
        lab centre ``centre_l``) on the surface nodes near the nip gathered from every rank (:class:`NipSurface`):
        :func:`fenics_barring.surface_contact.balanced_correction` (reference path) or its compiled twin
        :func:`kernels.balanced_correction` (fast path).

        Returns:
            (du, dl, xu, xl, depth): the corrections (n_local, 2) of each cover's nodes (m), the lab x of each
            surface's touching nodes after the correction (all ranks', m) and the deepest penetration (m).
        """
        cv, pr = self.cover, self.pair
        su, sl = self._surfaces
        R_u, margin = float(self.case.geometry.outer_radius), self._nip_margin
        centre_u = np.array([0.0, y_new])
        pu, xu, mu = su.gather(self.x, cv.mass, centre_l, pr.radius + margin)
        pl, xl, ml = sl.gather(pr.x + pr.rest_centre, pr.cover.mass, centre_u, R_u + margin)
        ru, rl = np.arange(pu.size), np.arange(pl.size)
        if self.path != "fast":
            du, dl, tu, tl, depth = surface_contact.balanced_correction(xu, mu, ru, centre_u, R_u, xl, ml, rl,
                                                                         centre_l, pr.radius, margin)
        else:
            du, dl = np.zeros_like(xu), np.zeros_like(xl)
            touch_u, touch_l = np.zeros(pu.size, dtype=np.int64), np.zeros(pl.size, dtype=np.int64)
            nu, nl, depth = kernels.balanced_correction(xu, mu, ru, 0.0, y_new, R_u, xl, ml, rl, float(centre_l[0]),
                                                        float(centre_l[1]), pr.radius, margin,
                                                        surface_contact.BALANCE, du, dl, ru.copy(), rl.copy(),
                                                        touch_u, touch_l)
            tu, tl = touch_u[:nu], touch_l[:nl]
        return (su.scatter(pu, du, cv.spaces.n_local), sl.scatter(pl, dl, pr.cover.spaces.n_local),
                (xu + du)[tu, 0], (xl + dl)[tl, 0], depth)

    def _record(self, f_body, inc, vm, vp, th0, th1, y_new, mating_energy=None, mating=None) -> None:
        """Sample the state of step n: y, forces at t^n; the energies at t^{n+½}, the step's midpoint.

        The energies are the ones the central-difference scheme conserves: kinetic energy of the
        half-step velocities v^{n+½}, stored energy Ψ(u^n) + ½ f^n·(u^{n+1} - u^n) (for a linear
        elastic cover ½ u^n·K u^{n+1}: then the balance closes to round-off whatever vibrates,
        where Ψ(u^n) + ½(KE^{n-½} + KE^{n+½}) would carry an error growing with the energy of the
        high-frequency modes) and spring ½ k y^n y^{n+1}, the work accumulators through step n.
        ``mating_energy``: a sprung mating roll's (kinetic, spring) energy of the step (J/m), added to EKE, EE;
        ``mating``: a covered mating roll's columns of the record (:data:`~fenics_barring.solver.records.
        MATING_COLUMNS`, full width).
        """
        cv, comm, W = self.cover, self.comm, self.case.geometry.width
        ke_plus = kernels.kinetic_energy(self.v, cv.mass, cv.spaces.n_owned)
        psi = self.material.free_energy(cv.prony, cv.area)
        u_next = np.empty_like(self.u)
        kernels.body_displacement(self.x, cv.X, math.cos(th1), math.sin(th1), u_next)
        own = cv.spaces.n_owned
        half_work = 0.5 * float(np.sum(f_body[:own] * (u_next[:own] - self.u[:own])))
        wk = self.work
        local = np.array([ke_plus, psi + half_work, wk.ECD + inc[0], wk.EV + inc[4], wk.EW_load + inc[3],
                          wk.EW_drive + inc[1], wk.EPW + inc[2], self.out[2], self.out[3]])
        tot = comm.allreduce(local, op=MPI.SUM)
        xmin = comm.allreduce(self.out[4], op=MPI.MIN)
        xmax = comm.allreduce(self.out[5], op=MPI.MAX)
        pen = comm.allreduce(self.out[7], op=MPI.MAX)
        vbar = 0.5 * (vm + vp)
        ke = tot[0] + self.core.kinetic(vp)
        ee = tot[1] + self.core.spring_energy(y_new)
        if mating_energy is not None:
            ke, ee = ke + mating_energy[0], ee + mating_energy[1]
        e = energy.balance(W * ee, W * tot[2], W * tot[3], W * ke, W * tot[4], W * tot[5], W * tot[6])
        if self.E0 is None:
            self.E0 = e["ETOT"]
        e = energy.balance(W * ee, W * tot[2], W * tot[3], W * ke, W * tot[4], W * tot[5], W * tot[6], self.E0)
        n_c = int(round(tot[8]))
        self.records.append(Record(self.t, th0, self.omega(self.t), self.y, vbar, W * tot[7], n_c,
                                   0.5 * (xmax - xmin) if n_c > 0 else 0.0, pen, e, mating or {}))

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


def _apply_correction(x, v, v_start, d, mass, f_body, angles, dt, n_owned):
    """Move one cover's nodes by the contact correction d (n, 2) (m) and their velocities by d/Δt.

    Returns the correction's work Σ f_c·(v⁻ + v⁺) Δt/2 with f_c = m d/Δt² (J/m; v⁻ = ``v_start``), its
    vertical resultant Σ f_c,y (N/m) and its share of the rotation's work W_rot (J/m;
    :func:`kernels.advance_nodes`), ½ [(c_n - c_{n+1}) Σ f_body·d + (s_n - s_{n+1}) Σ f_body × d] for the
    cover's angles ``angles`` = (θ^n, θ^{n+1}, θ^{n-1}) (rad). The sums run over the ``n_owned`` owned nodes;
    every local node (ghosts too) moves."""
    th0, th1, _ = angles
    x += d
    v += d / dt
    o = slice(0, n_owned)
    f = mass[o, None] * d[o] / dt**2
    work = 0.5 * dt * float(np.sum(f * (v_start[o] + v[o])))
    fb, do = f_body[o], d[o]
    cross = float(np.sum(fb[:, 0] * do[:, 1] - fb[:, 1] * do[:, 0]))
    d_rot = 0.5 * ((math.cos(th0) - math.cos(th1)) * float(np.sum(fb * do))
                   + (math.sin(th0) - math.sin(th1)) * cross)
    return work, float(f[:, 1].sum()), d_rot
