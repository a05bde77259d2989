"""Checks of the model against independent solutions (docs/validation.md).

:mod:`.rolling_resistance`: the steady rolling of a rigid cylinder on a viscoelastic (standard linear
solid) half-space, Hunter's problem, solved by a boundary-element method of its own; :mod:`.hunter`:
the explicit model's rolling resistance against it (``python -m fenics_barring.validation.hunter``).
"""
