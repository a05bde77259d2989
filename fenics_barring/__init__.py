"""fenics_barring: explicit FE model of barring in a viscoelastically covered roll.

Units are SI throughout. The 2D plane-strain cover carries quantities per unit axial
width (kg/m, N/m, J/m); the core's lumped mass, spring, dashpot and load are divided by
the width in one place (:func:`fenics_barring.config.Case.core_per_width`) and every
reported force and energy is multiplied back by the width (N, J).
"""

__version__ = "0.1.0"
