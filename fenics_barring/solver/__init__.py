"""Explicit central-difference solver of the rolling cover (docs/model.md, "Time integration and energy").

Formulation
-----------
The cover's strain is measured in the frame rotating with the core (docs/model.md, "Kinematics"): with the
prescribed θ(t), node i has lab position x_i = R(θ)(X_i + u_i), and its body-frame
displacement u_i = R(θ)ᵀ x_i - X_i gives the strain of ``solver.kinematics``
(:mod:`fenics_barring.kinematics`: Green-Lagrange, objective, or linear) that drives the
viscoelastic law. The reference geometry X is the stated imperfect one
(:mod:`fenics_barring.imperfections`), and the energies of a record are those the scheme
conserves, at the step's midpoint (docs/formulation.md).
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
* Outer-surface nodes contact the rigid lower cylinder (contact.py), or, for a covered mating roll, that
  roll's cover, each surface's nodes against the other's segments (surface_contact.py).

Everything is per unit axial width inside (see Case.core_per_width); outputs are
multiplied by the width (N, J).

Two interchangeable internal-force paths: ``reference`` (dolfinx interpolation and
``assemble_vector`` each step, numpy material update: the oracle) and ``fast`` (one fused
numba pass over the cells on the coefficients of the UFL strain operator, optional multi-rate
Prony update; :class:`FastForce`). Everything else is shared. The time step is a safety factor
below 2/ω_max of M⁻¹K (power iteration at start-up, :mod:`fenics_barring.stability`) or below
L_min/c_d, that bound reduced by the case's numerical damping, if any (bulk viscosity, stiffness
damping: :mod:`fenics_barring.numerical_damping`, a viscous stress on both paths); a cover whose
highest modes nothing damps is named in a warning at start-up.

* :mod:`~fenics_barring.solver.cover` — the discrete cover built once per run (:class:`Cover`: mesh, spaces,
  strain operator, node sets, lumped mass, stable step, numerical damping) and the per-cell state
  (:class:`MaterialState`);
* :mod:`~fenics_barring.solver.force_paths` — the internal force: :class:`ReferenceForce`, :class:`FastForce`;
* :mod:`~fenics_barring.solver.time_loop` — :class:`Solver`: the state, the schedule, the step, the run;
* :mod:`~fenics_barring.solver.mating_cover` — :class:`CoveredRoll`: a covered mating roll's cover, core and state;
* :mod:`~fenics_barring.solver.nip_surfaces` — :class:`NipSurface`: a cover's surface near the nip on every rank;
* :mod:`~fenics_barring.solver.records` — the time series (:class:`Record`, :func:`series`,
  :func:`records_from_series`) and the run's summary (:func:`summarize`).

Every public name is importable from here (``from fenics_barring.solver import Solver``).
"""

from fenics_barring.solver.cover import Cover, MaterialState
from fenics_barring.solver.force_paths import FastForce, ReferenceForce
from fenics_barring.solver.records import RECORD_COLUMNS, Record, records_from_series, series, summarize
from fenics_barring.solver.time_loop import Solver

__all__ = ["Cover", "FastForce", "MaterialState", "RECORD_COLUMNS", "Record", "ReferenceForce", "Solver",
           "records_from_series", "series", "summarize"]
