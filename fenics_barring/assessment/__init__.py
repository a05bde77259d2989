"""Will this roll bar? ``python -m fenics_barring assess`` (docs/assess.md): a verdict that stands on the
explicit model.

The steps, one module each:

* :mod:`~fenics_barring.assessment.scan` — which speeds run: every band N whose explicit resonance
  ω_N = 2π f_n/N lies in the range is scanned, every predicted window too, the case's own speed always;
* :mod:`~fenics_barring.assessment.runs` — the explicit runs: what each is, where it lives, the pool;
* :mod:`~fenics_barring.assessment.growth_rate` — σ of a kicked record with its standard error, right at
  f = N f_r;
* :mod:`~fenics_barring.assessment.rules` — classes by size (grows / decays / marginal / unresolved), the
  verdict, the predictor's windows;
* :mod:`~fenics_barring.assessment.margins` — speed, temperature and loss margins;
* :mod:`~fenics_barring.assessment.forced` — the forced vibration of stated imperfections;
* :mod:`~fenics_barring.assessment.report` — report.md and the figure;
* :mod:`~fenics_barring.assessment.command` — :func:`run_assess`, the sequence of those steps.
"""
