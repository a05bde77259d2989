"""A cover's Prony series from its measurements (``material fit``).

Modules, one job each:

* :mod:`~fenics_barring.cover_data.files`: the data files (DMA sweeps, relaxation tests, shift
  factors), read and checked;
* :mod:`~fenics_barring.cover_data.master_curve`: raw sets at several temperatures shifted into a
  master curve, and the shift laws (WLF, Arrhenius) fitted to their shifts;
* :mod:`~fenics_barring.cover_data.prony`: the Prony series fitted to a master curve;
* :mod:`~fenics_barring.cover_data.sensitivity`: the predictor's core root of the fitted cover in a
  case, and how far it moves within the fit's error;
* :mod:`~fenics_barring.cover_data.command`: the command, the case file and the figure.
"""
