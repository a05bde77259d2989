"""A covered mating roll in the time loop (:class:`CoveredRoll`): its own :class:`~fenics_barring.solver.Cover`
bonded to its rigid core (:class:`fenics_barring.roll.RigidBody` on its support, or fixed in the lab), turning
against the upper roll without slip, and the state the central-difference step advances.

Frame and angle. The mating roll's nodes are held relative to its centre at rest, ``rest_centre``
(0, -(R_u + R_l) - drop) in the lab: a node's lab position is x + rest_centre, and its tied inner-edge nodes sit at
x = R(θ_l) X + (0, y_l), the upper roll's formula with the mating roll's angle and vertical displacement. The
surfaces roll without slip (or at ``mating_roll.speed_ratio`` s of the upper roll's surface speed): the upper
roll turns counter-clockwise by θ, so the mating roll turns clockwise, θ_l = -s θ R_u / R_l.

Its core: mass ``mating_roll.mass`` (the whole roll, cover included, as ``core.total_mass``) less the cover's,
carrying the tied nodes, on the vertical spring-damper ``mating_roll.stiffness``, ``damping`` under the cover's
pull on the tied nodes (the nip's force reaches it through the cover); ``support = "fixed"`` holds it at y_l = 0.
Units: per unit axial width, as the upper roll (:mod:`fenics_barring.roll`).
"""

from __future__ import annotations

import math

import numpy as np
from mpi4py import MPI

from fenics_barring import kernels
from fenics_barring.errors import InputError
from fenics_barring.roll import RigidBody
from fenics_barring.solver.cover import Cover, MaterialState
from fenics_barring.solver.force_paths import FastForce, ReferenceForce


class CoveredRoll:
    """The covered mating roll's cover, force path, material state, nodes (x, v) and core.

    Args:
        case: a case with a covered mating roll.
        path: ``"fast"`` or ``"reference"``, the upper cover's internal-force path.
        rest_centre: (2,) lab position of the roll's centre at rest (m).
    """

    def __init__(self, case, comm: MPI.Comm, path: str, rest_centre: np.ndarray):
        self.case, self.comm = case, comm
        self.cover = cv = Cover(case, comm, mating=True)
        self.force = (FastForce(cv, case.solver.prony_multirate) if path == "fast" else ReferenceForce(cv))
        g, mr = case.geometry, case.mating_roll
        #: θ_l / θ: clockwise at the upper roll's surface speed times the speed ratio
        self.angle_factor = -mr.speed_ratio * g.outer_radius / g.lower_radius
        self.radius = float(g.lower_radius)
        self.rest_centre = np.asarray(rest_centre, dtype=float)
        sprung = case.mating_per_width()
        if sprung is None:
            self.body = None
        else:
            m_total, k, c = sprung
            m_core = m_total - cv.cover_mass
            if m_core <= 0:
                raise InputError(f"mating_roll.mass = {mr.mass} must exceed its cover's mass "
                                 f"{cv.cover_mass * g.width:.4g} kg")
            self.body = RigidBody(m_core, k, c, carried=cv.tied_mass)
        self._node_sets = kernels.node_sets(cv.free, cv.is_outer, cv.tied, cv.spaces.n_owned)
        self._tied, self._tied_owned = (a.astype(np.uint32) for a in (cv.tied, cv.tied_owned))
        self._tied_moment = tuple(float(m) for m in cv.tied_moment)
        n = cv.spaces.n_local
        self.u = np.zeros((n, 2))
        self.f_lab = np.zeros((n, 2))
        self.out = np.zeros(9)
        self._reduce_buf = np.zeros(1)
        self.dt = None

    def reset(self, dt: float, theta_prev: float) -> None:
        """State at t = 0 for the step dt (s): u = 0, the rigid rotation of the upper roll's θ^{-1} = ``theta_prev``
        (rad) turned to this roll's angle, the core at rest at y_l = 0."""
        cv = self.cover
        self.dt = dt
        self._dt_over_mass = dt / cv.mass
        th = self.angle_factor * theta_prev
        c, s = math.cos(th), math.sin(th)
        self.x = cv.X.copy()
        self.v = (cv.X - cv.X @ np.array([[c, -s], [s, c]]).T) / dt
        if self.body is not None:
            self.body.y, self.body.v = 0.0, 0.0
        self.material = MaterialState.zeros(cv.n_cells, cv.prony)

    @property
    def y(self) -> float:
        """The core's vertical displacement y_l^n (m, positive up; 0 on a fixed support)."""
        return self.body.y if self.body is not None else 0.0

    def cell_forces(self, theta: float, dt: float) -> tuple[np.ndarray, float, float]:
        """(f_body (n_local, 2) N/m, dissipation J/m of this rank's cells, the tied nodes' vertical lab force N/m
        summed over the ranks) at the roll's angle θ_l (rad); advances the Prony state over dt (s; 0: evaluate
        only)."""
        c, s = math.cos(theta), math.sin(theta)
        several = self.comm.size > 1
        if isinstance(self.force, FastForce):
            return self.force.step_forces(self.x, c, s, self.u, self._tied, self.material, dt,
                                          self._reduce_buf if several else None)
        kernels.body_displacement(self.x, self.cover.X, c, s, self.u)
        f, diss = self.force(self.u.reshape(-1), self.material, dt)
        f = f.reshape(-1, 2)
        fy = kernels.tied_force_y(f, self._tied_owned, c, s)
        return f, diss, self.comm.allreduce(fy, op=MPI.SUM) if several else fy

    def core_step(self, fy_tied: float, th0: float, th1: float, thm: float) -> tuple[float, float, float]:
        """(v_l^{n-½}, v_l^{n+½}, y_l^{n+1}) of the core under its spring and the cover's pull ``fy_tied`` (N/m),
        the tied nodes' rotation θ_l^{n-1}, θ_l^n, θ_l^{n+1} = thm, th0, th1 (rad) included; (0, 0, 0) fixed."""
        body = self.body
        if body is None:
            return 0.0, 0.0, 0.0
        Sx, Sy = self._tied_moment
        rot = ((math.sin(th1) - 2 * math.sin(th0) + math.sin(thm)) * Sx
               + (math.cos(th1) - 2 * math.cos(th0) + math.cos(thm)) * Sy) / self.dt**2
        vp = body.velocity(-body.k * body.y - fy_tied - rot, self.dt)
        return body.v, vp, body.y + self.dt * vp

    def advance_nodes(self, f_body: np.ndarray, th0: float, th1: float, thm: float, y_new: float) -> None:
        """The node pass without contact (:func:`kernels.advance_nodes`): free nodes predicted, tied ones on the
        core at θ_l^{n+1} = th1, y_l^{n+1} = y_new; ``out`` gets the kernel's sums."""
        cv = self.cover
        kernels.advance_nodes(self.x, self.v, f_body, math.cos(th0), math.sin(th0), self.f_lab, self._dt_over_mass,
                              cv.mass, *self._node_sets, cv.X, self.dt, math.cos(th1), math.sin(th1), y_new, False,
                              0.0, 0.0, 1.0, False, math.cos(thm), math.sin(thm), self.out)

    def body_displacement(self, theta: float) -> np.ndarray:
        """A new (n_local, 2) array of the body-frame displacements u = R(θ_l)ᵀx - X (m) at the upper roll's angle
        ``theta`` (rad), θ_l = ``angle_factor`` θ."""
        th = self.angle_factor * theta
        u = np.empty_like(self.cover.X)
        kernels.body_displacement(self.x, self.cover.X, math.cos(th), math.sin(th), u)
        return u

    def energies(self, f_body: np.ndarray, th1: float, vp: float, y_new: float) -> tuple[float, float]:
        """(kinetic, stored) energy of the roll at the step's midpoint (J/m, the sum over the ranks), as the upper
        roll's (:meth:`fenics_barring.solver.Solver._record`): its nodes' ½ m |v^{n+½}|² and its core's, Ψ(u^n) +
        ½ f^n·(u^{n+1} - u^n) and ½ k y^n y^{n+1}."""
        cv = self.cover
        own = cv.spaces.n_owned
        ke = kernels.kinetic_energy(self.v, cv.mass, own)
        u_next = np.empty_like(self.u)
        kernels.body_displacement(self.x, cv.X, math.cos(th1), math.sin(th1), u_next)
        ee = (self.material.free_energy(cv.prony, cv.area)
              + 0.5 * float(np.sum(f_body[:own] * (u_next[:own] - self.u[:own]))))
        if self.comm.size > 1:
            ke, ee = self.comm.allreduce(np.array([ke, ee]), op=MPI.SUM)
        if self.body is not None:
            ke += self.body.kinetic(vp)
            ee += self.body.spring_energy(y_new)
        return ke, ee
