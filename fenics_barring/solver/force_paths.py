"""The two interchangeable internal-force paths: :class:`ReferenceForce` (dolfinx interpolation and
``assemble_vector`` each step, numpy material update: the oracle) and :class:`FastForce` (one fused numba
pass over the cells on the coefficients of the UFL strain operator, optional multi-rate Prony update)."""

from __future__ import annotations

import numpy as np
from dolfinx import la
from mpi4py import MPI

from fenics_barring import kernels, kinematics, material, numerical_damping
from fenics_barring.forms import InternalForceForm
from fenics_barring.solver.cover import Cover, MaterialState


class ReferenceForce:
    """Internal force by dolfinx every step (the oracle): interpolate ∇u, strain, update Prony, assemble ∫P:∇v."""

    def __init__(self, cover: Cover):
        self.form = InternalForceForm(cover.spaces)
        self.prony, self.area, self.kind = cover.prony, cover.area, cover.kinematics
        self.damped, self.L_e, self.c_d = cover.damped, cover.char_length, cover.c_d
        self.density = cover.material.density
        self.bulk_viscosity, self.stiffness_damping = cover.bulk_viscosity, cover.stiffness_damping

    def __call__(self, u_flat: np.ndarray, state: MaterialState, dt: float) -> tuple[np.ndarray, float]:
        """Forces (2 n_local,) N/m in the body frame and dissipation (J/m, owned cells) over dt.

        The strain of the cover's kinematics (:mod:`fenics_barring.kinematics`) drives the Prony
        law; its stress gives the nodal forces through P. dt = 0 evaluates the stress without
        advancing the internal variables. ``state.eps`` holds the strain. A rate form's call is a
        step of its strain path from ``state.Hp`` to this call's H, whatever dt (also dt = 0): it
        advances ``state.eps`` by the corotated increment and sets ``state.Hp`` and ``state.frame``.
        With numerical damping, a call with dt > 0 adds the viscous stress of the strain increment
        E - ``state.eps`` (:func:`fenics_barring.numerical_damping.viscous_stress`), keeps it in
        ``state.visc`` and books its work in the dissipation.
        """
        H = self.form.gradients(u_flat)
        frame = None
        if kinematics.is_rate(self.kind):
            de, frame = kinematics.rate_increment(state.Hp, H, state.frame, self.kind)
            E = state.eps + de
        else:
            E = kinematics.strain(H, self.kind)
        dev, phi = material.split(E)
        diss = 0.0
        visc = None
        if dt > 0.0 and self.damped:
            dE = E - state.eps
            p = self.prony
            visc = numerical_damping.viscous_stress(dE, dt, p.G0, p.K0, self.density, self.c_d, self.L_e,
                                                    *self.bulk_viscosity, self.stiffness_damping)
            diss += float(numerical_damping.viscous_dissipation(visc[:, [0, 1, 3]], state.visc, dE) @ self.area)
            state.visc = visc[:, [0, 1, 3]]
        if dt > 0.0:
            dev0, phi0 = material.split(state.eps)
            h, v = material.update_internal(state.h, state.v, dev0, phi0, dev, phi, dt, self.prony)
            diss += float(material.dissipation_increment(dev0, phi0, state.h, state.v, dev, phi, h, v,
                                                         self.prony) @ self.area)
            state.h, state.v = h, v
        state.eps = E
        if frame is not None:
            state.Hp, state.frame = H, frame
        S = material.stress(dev, phi, state.h, state.v, self.prony)
        if visc is not None:
            S += visc
        return self.form.forces(kinematics.first_piola(H, S[:, [0, 1, 3]], self.kind, frame)), diss


class FastForce:
    """Internal force by one fused numba pass over the cells (:func:`kernels.cover_forces`).

    Same contract as :class:`ReferenceForce`. The discretisation is the UFL one: the kernel
    reads the coefficients of the assembled strain operator B (packed per cell by
    :func:`kernels.pack_strain_operator`, checked against B's structure) and the cell
    areas of the UFL form ∫ τ dx; cells are visited in dolfinx's DG0 order, which dolfinx
    already orders for locality (graph reordering of the mesh), as it does the nodes.

    Storage: the per-cell state lives here in structure-of-arrays form, one row per quantity
    of one array Z (n_rows, n_cells) — strains E (3 rows), the held stress S of the multi-rate
    terms (3), the short group's strain E1 (3), the shear internal variables H (m_g, 3, ·), the
    bulk ones V (m_k, ·) and, for a rate kinematics only, its previous gradient Hp (4: xx, xy,
    yx, yy) and frame (2: cos α, sin α), with numerical damping only its per-cell coefficients (2,
    :func:`kernels.forces._viscous`) and previous viscous stress (3: xx, yy, xy), all views of Z (a total form's
    Z, and so its checkpoint, has no rate rows; an undamped one no damping rows) — and the
    :class:`MaterialState` passed in is *adopted* on first use: its arrays are copied in and replaced
    by views of these (state.h is H.transpose(2, 0, 1), shape (n_cells, m_g, 3); a rate form's state.Hp
    and state.frame, a damped one's state.visc too), so the solver's free energy and the tests read the
    live state. A new state object (e.g. after ``Solver.reset``) is adopted
    afresh. The returned force array is this object's buffer: it is overwritten by the next call.
    With a rate kinematics every call, dt = 0 included, is a step of the strain path from the
    previous call's H (:class:`ReferenceForce`).

    Multi-rate Prony update (docs/model.md, "Material", ``multirate=True``; the rule is :meth:`intervals`): the
    *every-step* terms are advanced in every call; the *short-interval* group (a few steps)
    inside the force pass, by the exact update for strain linear over its interval; the *slow*
    terms (at least MIN_INTERVAL steps) in a separate pass before the force pass, by the exact
    update for strain linear over their interval that also takes the interval's mean strain
    (trapezoidal sum of the steps' strains), so strain oscillations shorter than the interval
    enter as their average rather than as samples (:func:`kernels.slow_update`). Between
    updates the multi-rate terms' stress is held per cell. With ``multirate=False`` every term
    is advanced every call: exactly the reference update. Multi-rate needs a constant Δt. A
    call with dt = 0 advances nothing; before the first advancing call it also marks the
    strain as the multi-rate terms' interval start. Errors against the every-step update:
    docs/performance.md and tests/test_multirate.py.
    """

    #: multi-rate accuracy: m_i Δt ≤ τ_i / RATE_FACTOR
    RATE_FACTOR = 64.0
    #: shortest interval of the slow terms (the separate pass), steps: a term due more often
    #: is cheaper advanced inline with the force pass ...
    MIN_INTERVAL = 16
    #: ... every step or every few steps (the short-interval group), m_i Δt ≤ τ_i / SHORT_RATE_FACTOR
    #: (16 gave the τ = 1e-4 s terms 8 steps at the paper mesh's step and +1.1 % of dissipation over
    #: the every-step update in tests/test_multirate.py, 64 gives 2 steps and +0.19 %)
    SHORT_RATE_FACTOR = 64.0
    #: longest multi-rate interval, steps (a power of 2)
    MAX_INTERVAL = 64
    #: the slow stress S is re-summed from the internal variables every RESUM_INTERVAL steps (a power of 2)
    RESUM_INTERVAL = 4096

    def __init__(self, cover: Cover, multirate: bool = False):
        self.nodes, self.geo = cover.cell_nodes, cover.cell_geo
        self.kin = kinematics.KERNEL_CODE[cover.kinematics]
        self.prony, self.area = cover.prony, cover.area
        self.multirate = bool(multirate)
        p, n = self.prony, cover.spaces.n_cells
        self.g, self.k = np.ascontiguousarray(p.g, dtype=float), np.ascontiguousarray(p.k, dtype=float)
        mg, mk = len(p.g), len(p.k)
        # rows: E (3), S (3), E1 (3), H (3 per shear term), V (1 per bulk term), each with a spare
        # term: the no-op term that stands in for an empty group of terms in the kernel; a rate
        # form's Hp (4) and frame (2) from prow
        self.rate = kinematics.is_rate(cover.kinematics)
        self.hrow, self.vrow = 9, 9 + 3 * (mg + 1)
        self.prow = self.vrow + mk + 1
        # numerical damping only: its coefficients a1, a2 (2) and the previous viscous stress (3) from brow
        self.damped = cover.damped
        self.brow = self.prow + (6 if self.rate else 0)
        self.Z = np.zeros((self.brow + (5 if self.damped else 0), n))
        self.E, self.S, self.E1 = self.Z[0:3], self.Z[3:6], self.Z[6:9]
        self._H = self.Z[self.hrow:self.vrow].reshape(mg + 1, 3, n)
        self._V = self.Z[self.vrow:self.prow]
        self.H, self.V = self._H[:mg], self._V[:mk]
        self.Hp = self.Z[self.prow:self.prow + 4].reshape(2, 2, n) if self.rate else None
        self.frame = self.Z[self.prow + 4:self.prow + 6] if self.rate else None
        self.visc = self.Z[self.brow + 2:self.brow + 5] if self.damped else None
        self._L_e, self._c_d, self._density = cover.char_length, cover.c_d, cover.material.density
        self.bulk_viscosity, self.stiffness_damping = cover.bulk_viscosity, cover.stiffness_damping
        self._bs = 0.0
        self.dS = np.zeros((3, n))  # the held stress's change by this call's slow update
        self.vec = la.vector(cover.spaces.V.dofmap.index_map, 2)
        self.f = self.vec.array
        self._f2d = self.f.reshape(-1, 2)
        self._X = cover.X
        self._u = self._u_flat = None
        self._W = np.zeros(kernels.FORCE_ROWS * kernels.FORCE_BLOCK)  # the force pass's scratch (a block of cells)
        self._comm = cover.spaces.V.mesh.comm
        self.exchange = self._comm.size > 1
        self._state = None
        self._hview = None
        self._dt = None
        self._k = 0
        self._configure(float(getattr(cover, "dt", 0.0)))  # the step the calls are expected to use

    # -- multi-rate schedule -------------------------------------------------------------------
    def intervals(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Update intervals m_i (steps) of the shear and the bulk terms for the step dt (s).

        m_i is the largest power of 2 with m_i dt ≤ τ_i / RATE_FACTOR, at most MAX_INTERVAL
        (1 without multi-rate). A term with m_i < MIN_INTERVAL is advanced inline with the
        force pass instead: every step, or, if the same rule with SHORT_RATE_FACTOR gives it
        an interval of 2 or more, in the short-interval group, whose interval is the smallest
        such interval of its terms, halved until the group is stable (:func:`held_growth` of the
        shear and of the bulk series > 0 halves it; at 1 the group's terms are every-step terms).
        """
        def m_of(tau, factor, cap):
            m = np.ones(len(tau), dtype=np.int64)
            if self.multirate and dt > 0:
                for i, t in enumerate(tau):
                    while 2 * m[i] <= cap and 2 * m[i] * dt <= t / factor:
                        m[i] *= 2
            return m
        out = []
        for tau in (self.prony.tau_g, self.prony.tau_k):
            m = m_of(tau, self.RATE_FACTOR, self.MAX_INTERVAL)
            short = m_of(tau, self.SHORT_RATE_FACTOR, self.MIN_INTERVAL // 2)
            m[m < self.MIN_INTERVAL] = short[m < self.MIN_INTERVAL]
            out.append(m)
        mg, mk = out
        short = np.concatenate([m[(m > 1) & (m < self.MIN_INTERVAL)] for m in out])
        if short.size:
            m1 = int(short.min())
            p = self.prony
            while m1 > 1 and any(held_growth(w, t / dt, m, m1) > 0.0
                                 for w, t, m in ((p.g, p.tau_g, mg), (p.k, p.tau_k, mk))):
                m1 //= 2
            for m in out:
                m[(m > 1) & (m < self.MIN_INTERVAL)] = m1
        return mg, mk

    def _configure(self, dt: float) -> None:
        """Update intervals, coefficients and kernel arguments for the step dt (s)."""
        p = self.prony
        mg, mk = self.intervals(dt)
        slow = lambda m: m >= self.MIN_INTERVAL  # noqa: E731
        levels = sorted(set(mg[slow(mg)].tolist()) | set(mk[slow(mk)].tolist()))
        short_m = sorted(set(mg[(mg > 1) & ~slow(mg)].tolist()) | set(mk[(mk > 1) & ~slow(mk)].tolist()))
        self.m1 = short_m[0] if short_m else 0
        n = self.E.shape[1]
        self.levels = np.array(levels, dtype=np.int64)
        self.El = np.zeros((len(levels), 3, n))
        self.IL = np.zeros((len(levels), 3, n))
        self.Ei = np.zeros((3, n)) if levels else np.zeros((3, 0))
        self._scratch = np.zeros((13, kernels.SLOW_BLOCK))
        lev = {m: i for i, m in enumerate(levels)}

        # the kernels' dissipation weights d: G_i (shear), ½K_i (bulk)
        def linear_coef(tau, weight, modulus, m):  # (a, β - a, 1 - β, d) over m steps
            if dt <= 0:
                return np.zeros((len(tau), 4))
            a, beta = material.exponential_weights(m * dt, tau)
            return np.column_stack([a, beta - a, 1.0 - beta, modulus * weight])

        def slow_coef(tau, weight, modulus, m):  # (a, 1 - a, κ, d) over m steps
            a, beta = material.exponential_weights(m * dt, tau)
            return np.column_stack([a, 1.0 - a, 0.5 * (1.0 + a) - beta, modulus * weight])

        i64 = lambda a: np.asarray(a, dtype=np.int64).reshape(-1)  # noqa: E731
        c4 = lambda rows: np.ascontiguousarray(np.array(rows, dtype=float).reshape(-1, 4))  # noqa: E731

        def group(sel, c, w, spare):  # kernel tuples of the terms sel; the no-op spare term if none
            idx = [int(i) for i in np.flatnonzero(sel)]
            if not idx:
                return (spare,), (0.0,), ((1.0, 0.0, 0.0, 0.0),)
            return tuple(idx), tuple(float(w[i]) for i in idx), tuple(tuple(float(x) for x in c[i]) for i in idx)

        l0g = group(mg == 1, linear_coef(p.tau_g, p.g, p.G0, 1), p.g, len(p.g))
        l0k = group(mk == 1, linear_coef(p.tau_k, p.k, 0.5 * p.K0, 1), p.k, len(p.k))
        m1 = max(self.m1, 1)
        l1g = group((mg > 1) & ~slow(mg), linear_coef(p.tau_g, p.g, p.G0, m1), p.g, len(p.g))
        l1k = group((mk > 1) & ~slow(mk), linear_coef(p.tau_k, p.k, 0.5 * p.K0, m1), p.k, len(p.k))
        self.slow_g, self.slow_k = i64(np.flatnonzero(slow(mg))), i64(np.flatnonzero(slow(mk)))
        # the terms held in S: slow and short-interval ones
        self.held_g, self.held_k = i64(np.flatnonzero(mg > 1)), i64(np.flatnonzero(mk > 1))
        cg = {m: slow_coef(p.tau_g, p.g, p.G0, m) for m in levels}
        ck = {m: slow_coef(p.tau_k, p.k, 0.5 * p.K0, m) for m in levels}
        # the strain sum of the slow terms: every step, or per short-interval update (one trapezoid)
        acc_each = len(levels) > 0 and not self.m1
        acc1 = 0.5 * self.m1 if levels and self.m1 else 0.0
        self._idle = (*l0g, *l0k, False, *l1g, *l1k, False, False, 0.0, self.Ei)
        self._every = (*l0g, *l0k, True, *l1g, *l1k, False, acc_each, acc1, self.Ei)
        self._every_due1 = (*l0g, *l0k, True, *l1g, *l1k, True, acc_each, acc1, self.Ei)
        # slow_update arguments by the number of trailing zero bits of (call count - 1)
        self._slow = []
        top = levels[-1] if levels else 1
        for tz in range(max(int(top), self.RESUM_INTERVAL).bit_length() if levels else 0):
            due = [m for m in levels if m <= 2**tz]
            g_terms = [[int(i) for i in self.slow_g if mg[i] == m] for m in due]
            k_terms = [[int(i) for i in self.slow_k if mk[i] == m] for m in due]
            self._slow.append((
                self.g, self.k, self.area, i64([lev[m] for m in due]), np.array([1.0 / m for m in due]),
                i64(np.cumsum([0] + [len(t) for t in g_terms])), i64(sum(g_terms, [])),
                c4([cg[m][i] for m, t in zip(due, g_terms) for i in t]),
                i64(np.cumsum([0] + [len(t) for t in k_terms])), i64(sum(k_terms, [])),
                c4([ck[m][i] for m, t in zip(due, k_terms) for i in t]),
                self.El, self.Ei, self.IL, len(due) == len(levels), 2**tz >= self.RESUM_INTERVAL,
                self.held_g, self.held_k, self._scratch, self.dS) if due else None)
        if self.damped:  # kernels.forces._viscous: a1 = ρ L_e b1 c_d/Δt, a2 = ρ (b2 L_e/Δt)², bs = β/Δt
            b1, b2 = self.bulk_viscosity
            inv = 1.0 / dt if dt > 0 else 0.0
            self.Z[self.brow] = self._density * self._L_e * b1 * self._c_d * inv
            self.Z[self.brow + 1] = self._density * (b2 * self._L_e * inv) ** 2
            self._bs = self.stiffness_damping * inv
        self._dt = dt
        self._restart_intervals()

    def _restart_intervals(self) -> None:
        """Start every multi-rate interval at the current state: S from H, V; E1 = El = E; Ei = IL = 0."""
        p = self.prony
        self._k = 0
        self.S[:] = 0.0
        for i in self.held_g:
            self.S -= 2.0 * p.G0 * self.g[i] * self.H[i]
        for i in self.held_k:
            self.S[:2] -= p.K0 * self.k[i] * self.V[i]
        self.E1[:] = self.E
        self.El[:] = self.E
        self.Ei[:] = 0.0
        self.IL[:] = 0.0

    def _adopt(self, state: MaterialState) -> None:
        self.E[:] = state.eps.T
        self.H[:] = np.transpose(state.h, (1, 2, 0))
        self.V[:] = state.v.T
        state.eps, state.h, state.v = self.E.T, self.H.transpose(2, 0, 1), self.V.T
        if self.rate:
            self.Hp[:] = np.transpose(state.Hp, (1, 2, 0))
            self.frame[:] = state.frame.T
            state.Hp, state.frame = self.Hp.transpose(2, 0, 1), self.frame.T
        if self.damped:
            self.visc[:] = state.visc.T
            state.visc = self.visc.T
        self._state, self._hview = state, state.h
        self._restart_intervals()

    def _begin(self, state: MaterialState, dt: float):
        """Before the force pass of a call: adopt ``state``, count the call, run the slow update that is due.

        Returns the :func:`kernels.cover_forces` flags and terms of this call, the slow update's
        dissipation (J/m) and whether there was one (``cross``).
        """
        if state is not self._state or state.h is not self._hview:
            self._adopt(state)
        if dt <= 0.0:
            return self._idle, 0.0, False
        if dt != self._dt:
            if len(self.levels) and self._k > 0:
                raise ValueError("the multi-rate Prony update needs a constant time step")
            self._configure(dt)
        self._k += 1
        diss = 0.0
        j = self._k - 1  # the slow levels are advanced to t^{n-1}, before the step's force
        cross = False
        if j > 0 and self._slow:
            args = self._slow[min((j & -j).bit_length() - 1, len(self._slow) - 1)]
            if args is not None:
                p = self.prony
                diss += kernels.slow_update(self.Z, self.hrow, self.vrow, p.G0, p.K0, *args)
                cross = True
        return (self._every_due1 if self.m1 and self._k % self.m1 == 0 else self._every), diss, cross

    def _end(self, dt: float) -> None:
        """After the force pass: a dt = 0 call before the first advancing one starts the intervals at E."""
        if dt <= 0.0 and self._k == 0:
            self.El[:] = self.E
            self.E1[:] = self.E

    def __call__(self, u_flat: np.ndarray, state: MaterialState, dt: float) -> tuple[np.ndarray, float]:
        every, diss, cross = self._begin(state, dt)
        p = self.prony
        diss += kernels.cover_forces(self.nodes, self.geo, u_flat, self.Z, self.hrow, self.vrow, self.prow, p.G0, p.K0,
                                     self.kin, *every, self.dS, cross, self.brow, self.damped, self._bs, self._W,
                                     self.f)
        self._end(dt)
        if self.exchange:
            self.vec.scatter_reverse(la.ScatterMode.add)
            self.vec.scatter_forward()
        return self.f, diss

    def step_forces(self, x: np.ndarray, c: float, s: float, u: np.ndarray, tied: np.ndarray, state: MaterialState,
                    dt: float, reduce_buf: np.ndarray | None = None) -> tuple[np.ndarray, float, float]:
        """The cell part of a solver step: u = R(θ)ᵀx - X into ``u``, then as ``self(u, state, dt)``.

        One compiled call (:func:`kernels.cover_step`) does the body-frame displacement, the force
        pass and the vertical lab force fy of this rank's cells on the local ``tied`` nodes (owned and
        ghost, uint32), before the ghost exchange; with ``reduce_buf`` (float64[1], several ranks) fy is
        summed over the ranks by an ``Iallreduce`` that runs during the exchange.

        Returns:
            (f, diss, fy): forces (n_local, 2) N/m in the body frame (this object's buffer), dissipation
            (J/m, this rank's cells), fy (N/m; the sum over the ranks with ``reduce_buf``).
        """
        every, diss, cross = self._begin(state, dt)
        if u is not self._u:
            self._u, self._u_flat = u, u.reshape(-1)
        p = self.prony
        d, fy = kernels.cover_step(x, self._X, c, s, u, self._u_flat, tied, self._f2d, self.nodes, self.geo, self.Z,
                                   self.hrow, self.vrow, self.prow, p.G0, p.K0, self.kin, *every, self.dS, cross,
                                   self.brow, self.damped, self._bs, self._W, self.f)
        self._end(dt)
        if self.exchange:
            req = None
            if reduce_buf is not None:
                reduce_buf[0] = fy
                req = self._comm.Iallreduce(MPI.IN_PLACE, reduce_buf, op=MPI.SUM)
            self.vec.scatter_reverse(la.ScatterMode.add)
            self.vec.scatter_forward()
            if req is not None:
                req.Wait()
                fy = float(reduce_buf[0])
        return self._f2d, diss + d, fy

    def nbytes(self) -> int:
        """Bytes of the per-cell and per-node arrays this path keeps (kernel data, Prony state, forces)."""
        return sum(a.nbytes for a in (self.nodes, self.geo, self.Z, self.El, self.Ei, self.IL, self.dS, self.f,
                                      self._W))


#: the mode frequencies ωΔt at which :func:`held_growth` checks the short-interval group: every mode of a
#: stable step, 0 < ωΔt < 2
HELD_OMEGAS = np.linspace(0.005, 1.995, 399)


def held_growth(weight: np.ndarray, tau_steps: np.ndarray, m: np.ndarray, m1: int,
                omegas: np.ndarray = HELD_OMEGAS) -> float:
    """Largest growth per step (1/step; ≤ 0 stable) of a mode of the central-difference scheme with the
    Prony terms ``weight`` (relaxation times ``tau_steps`` in steps) on the schedule m (1: every step, m1:
    the short-interval group; the slow terms, m ≥ MIN_INTERVAL, are left out), over the ωΔt ``omegas``.

    The model: one mode of a cover of this series (shear or bulk alone; a mixed mode's growth is, to
    first order in the weights, the energy-weighted mean of the two), x'' = -ω² (x - Σ g_i h_i),
    ḣ_i = (x - h_i)/τ_i, x advanced by central differences, h_i by the exact update for x linear over
    its interval: the every-step terms from x^{n-1} to x^n before the force at step n, the short group
    from x^{n-m1} to x^n at the steps n = j m1, its h held in between (as :class:`FastForce`). The
    growth is ln ρ / m1 of the spectral radius ρ of the map over m1 steps.

    Why a held term can destabilise: the short group sees the strain only at every m1-th step, so a
    mode with ωΔt above 2 sin(π/(2 m1)) (its phase per step above π/m1) is aliased to a slow oscillation
    that its h follows and that, held m1 steps, feeds the mode with a lagging force — an anti-damping
    of about g/τ per step, linear in the weight; the every-step terms damp those modes by a like amount
    of their own weights. One term with g = k = 0.5 at τ = 133 Δt (the short group at m1 = 2) grows at
    +1.14e-3 per step at ωΔt = 1.8 (every step: -1.88e-3 at all ωΔt), measured +1.13e-3 per step on the
    coarse mesh's highest modes (ωΔt = 1.8, /work/runs/multirate/probe.py 0.5 133: NaN in 9000 steps);
    the paper cover's short term (g = 0.029 at τ = 182 Δt) is outweighed by its every-step term (g =
    0.029 at τ = 18 Δt): -4.4e-5. The slow terms take their interval's mean strain
    (:func:`kernels.slow_update`), which averages the aliased oscillation out: one term with g = k = 0.5
    at m = 16 (τ = 1536 Δt) did not grow on the coarse mesh in 20 000 steps.
    """
    W = np.asarray(omegas, dtype=float)
    every, held = m == 1, (m > 1) & (m < FastForce.MIN_INTERVAL)
    gs = np.concatenate([weight[every], weight[held]])
    if not held.any():
        return -np.inf
    n_e, n = int(every.sum()), 2 + len(gs)
    a1, b1 = material.exponential_weights(1.0, tau_steps[every])
    am, bm = material.exponential_weights(float(m1), tau_steps[held])
    X = np.broadcast_to(np.eye(n), (len(W), n, n)).copy()  # X[:, :, j]: the state from the basis vector j
    x0 = X[:, 0].copy()  # the strain at the short group's last update
    for _ in range(m1):
        x, xp, h = X[:, 0], X[:, 1], X[:, 2:]
        xn = 2.0 * x - xp - (W**2)[:, None] * (x - np.einsum("i,wij->wj", gs, h))
        h[:, :n_e] = a1[:, None] * h[:, :n_e] + (b1 - a1)[:, None] * x[:, None] + (1.0 - b1)[:, None] * xn[:, None]
        X[:, 1], X[:, 0] = x, xn
    h = X[:, 2 + n_e:]
    h[:] = am[:, None] * h + (bm - am)[:, None] * x0[:, None] + (1.0 - bm)[:, None] * X[:, 0][:, None]
    rho = np.abs(np.linalg.eigvals(X)).max()
    return float(np.log(rho) / m1)
