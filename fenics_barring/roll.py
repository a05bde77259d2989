"""A roll's rigid body on its vertical support (docs/model.md, "The system"): the upper roll's core and the mating roll.

Both rolls are the same noun: a rigid body of mass m that translates vertically (y, m, positive up)
on a spring k and a dashpot c to the lab, under the forces the model puts on it (the load and the
cover's pull on the core's tied nodes; the contact's reaction on the mating roll). A cover, when a
roll has one, is the :class:`fenics_barring.solver.Cover` bonded to it; the nip between the two rolls
is :mod:`fenics_barring.contact`.

One central-difference step (docs/model.md, "Time integration and energy"), the dashpot at the mean half-step velocity:

    (m/Δt + c/2) v^{n+½} = (m/Δt - c/2) v^{n-½} + f^n,   y^{n+1} = y^n + Δt v^{n+½},

with f^n every force on the body but the dashpot's, the spring's -k y^n included. Its energy book:
kinetic ½ m_k (v^{n+½})², spring ½ k y^n y^{n+1} (the pair the scheme conserves, sampled at the
step's midpoint as the cover's energies: :meth:`fenics_barring.solver.Solver.step`), dashpot
c v̄² Δt per step with v̄ = (v^{n-½} + v^{n+½})/2, and a force f does the work f v̄ Δt.

Units: everything per unit axial width (kg/m, N/m², N s/m², N/m, J/m), as the cover; the case's full-width
values are divided by the width in :meth:`fenics_barring.config.case.Case.core_per_width` and
:meth:`~fenics_barring.config.case.Case.mating_per_width`.
"""

from __future__ import annotations


class RigidBody:
    """A rigid roll body on its vertical spring-damper: state (y, v) and one central-difference step.

    Args:
        mass: the body's own mass m_k (kg/m), the one of its kinetic energy.
        stiffness, damping: its support spring k (N/m²) and dashpot c (N s/m²).
        carried: mass moved rigidly with it whose kinetic energy is booked elsewhere (kg/m): the upper
            core carries the cover's tied inner-edge nodes, whose energy is the cover's.

    Attributes:
        y: y^n (m, positive up); v: v^{n-½} (m/s); the step's mass m = mass + carried (kg/m).
    """

    def __init__(self, mass: float, stiffness: float, damping: float, carried: float = 0.0):
        self.mass, self.k, self.c = float(mass), float(stiffness), float(damping)
        self.m = float(self.mass + carried)   # Python floats: the step's scalar arithmetic
        self.y, self.v = 0.0, 0.0

    def velocity(self, f: float, dt: float) -> float:
        """v^{n+½} under the force f (N/m: all but the dashpot's, the spring's -k y^n included) over Δt (s)."""
        return (self.v * (self.m / dt - 0.5 * self.c) + f) / (self.m / dt + 0.5 * self.c)

    def kinetic(self, vp: float) -> float:
        """½ m_k v² of the half-step velocity vp (J/m)."""
        return 0.5 * self.mass * vp**2

    def spring_energy(self, y_next: float) -> float:
        """½ k y^n y^{n+1} (J/m)."""
        return 0.5 * self.k * self.y * y_next

    def dashpot(self, vm: float, vp: float, dt: float) -> float:
        """The dashpot's dissipation over the step, c v̄² Δt (J/m)."""
        vbar = 0.5 * (vm + vp)
        return self.c * vbar * vbar * dt
