"""Compiled (numba) kernels of the explicit step. Each has a readable twin elsewhere:

* :mod:`~fenics_barring.kernels.forces` — the cell pass: :func:`cover_forces` fuses displacement
  gradient → strain (linear, Green-Lagrange, or the corotated strain increment of a rate form) →
  Prony update → stress → nodal force in one pass over the cells, on the coefficients of the UFL
  strain operator B packed per cell by :func:`pack_strain_operator`
  (:class:`fenics_barring.forms.StrainOperator`). Its oracle is
  :class:`fenics_barring.forms.InternalForceForm` + :mod:`fenics_barring.kinematics` +
  :mod:`fenics_barring.material`; :func:`cover_step` adds :func:`body_displacement` before it and
  :func:`tied_force_y` after it;
* :mod:`~fenics_barring.kernels.slow_terms` — :func:`slow_update`, the multi-rate update of the
  slow Prony terms (docs/model.md, "Material");
* :mod:`~fenics_barring.kernels.nodes` — :func:`advance_nodes`, the node part of the
  central-difference step with kinematic contact (docs/model.md, "Contact"), over the node runs of
  :func:`node_sets`; :mod:`fenics_barring.contact` holds the formulas;
* :mod:`~fenics_barring.kernels.surfaces` — :func:`balanced_correction`, the contact of two covered rolls'
  surfaces (docs/model.md, "Two covered rolls"); :mod:`fenics_barring.surface_contact` holds the formulas;
* :mod:`~fenics_barring.kernels.energies` — :func:`free_energy`,
  :func:`fenics_barring.material.free_energy_density` summed over the cells, and :func:`kinetic_energy`;
* :mod:`~fenics_barring.kernels.jit` — the decorators (strict floating point) and the LLVM options,
  and why the loops and the per-cell formulas are compiled as they are.

Rotation convention: R(θ) = [[c, -s], [s, c]] with c = cos θ, s = sin θ maps body-frame
vectors to the lab; lab position x = R(θ)(X + u).

Every public name is importable from here (``kernels.cover_step``).
"""

from fenics_barring.kernels.energies import free_energy, kinetic_energy
from fenics_barring.kernels.forces import (FORCE_BLOCK, FORCE_ROWS, body_displacement, cover_forces, cover_step,
                                           pack_strain_operator, tied_force_y)
from fenics_barring.kernels.nodes import advance_nodes, node_sets
from fenics_barring.kernels.slow_terms import SLOW_BLOCK, slow_update
from fenics_barring.kernels.surfaces import balanced_correction

__all__ = ["FORCE_BLOCK", "FORCE_ROWS", "SLOW_BLOCK", "advance_nodes", "balanced_correction", "body_displacement", "cover_forces",
           "cover_step", "free_energy", "kinetic_energy", "node_sets", "pack_strain_operator", "slow_update",
           "tied_force_y"]
