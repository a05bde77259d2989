"""Case files: TOML → frozen, validated dataclasses.

A case file holds every parameter of a run in SI units (m, s, kg, N, Pa, rad/s); a key
left out takes the paper's value (docs/model.md, "The system"). The sections and keys are the dataclasses of
:mod:`~fenics_barring.config.sections`, one per TOML table, one field per key. Everything is
checked when a dataclass is built, so a bad value fails at load time with one line that names
the dotted field, the value and what is allowed::

    material.nu = 0.6 is outside the allowed range (-1, 0.5)

Command-line overrides (``material.nu=0.3``) are applied to the raw TOML data before
validation, so they pass the same checks.

* :mod:`~fenics_barring.config.sections` — the tables ([geometry], [mesh], [material], [core],
  [load], [rotation], [contact], [mating_roll], [solver], [output], [imperfection]): their keys, defaults,
  units and allowed ranges;
* :mod:`~fenics_barring.config.case` — :class:`Case` (the checks across tables, the per-width
  convention) and reading: :func:`load_case`, :func:`apply_overrides`, :func:`case_from_dict`,
  :func:`shipped_cases`;
* :mod:`~fenics_barring.config.values` — :class:`CaseError` and the checks of one value
  (type, sign, choice) with the message format.

Every public name is importable from here (``config.load_case``).
"""

from fenics_barring.config.case import (CASES_DIR, TOP_LEVEL_KEYS, Case, apply_overrides, case_from_dict, load_case,
                                        shipped_cases)
from fenics_barring.config.sections import (CONTACT_NORMALS, IMPERFECTION_TAPERS, KINEMATICS, MATING_SUPPORTS,
                                            MAX_HARMONIC_ORDER, MAX_IMPERFECTION, MESH_PRESETS, PAPER_PRONY_TAU,
                                            PAPER_PRONY_WEIGHTS, ROTATION_SCHEDULES, SECTIONS, SOLVER_PATHS,
                                            STABLE_STEPS, Contact, Core, Geometry, Imperfection, Load, Material,
                                            MatingMaterial, MatingMesh, MatingRoll, MeshSpec, Output, Rotation, Solver,
                                            SUBSECTIONS)
from fenics_barring.config.values import CaseError

__all__ = ["CASES_DIR", "CONTACT_NORMALS", "Case", "CaseError", "Contact", "Core", "Geometry", "IMPERFECTION_TAPERS",
           "Imperfection", "KINEMATICS", "Load", "MATING_SUPPORTS", "MAX_HARMONIC_ORDER", "MAX_IMPERFECTION",
           "MESH_PRESETS", "Material", "MatingMaterial", "MatingMesh", "MatingRoll", "MeshSpec", "Output",
           "PAPER_PRONY_TAU", "PAPER_PRONY_WEIGHTS", "ROTATION_SCHEDULES", "Rotation", "SECTIONS", "SOLVER_PATHS",
           "STABLE_STEPS", "SUBSECTIONS", "Solver", "TOP_LEVEL_KEYS", "apply_overrides", "case_from_dict",
           "load_case", "shipped_cases"]
