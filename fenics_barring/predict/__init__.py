"""Barring speeds in seconds: a linear delay model of the nipped roll built from the FE model.

The model (docs/predictor.md derives it and lists its assumptions)::

    M ÿ + c ẏ + k y + f_nip[y] = 0,  f_nip = k_n y(t) − Σ_τ (1/τ) ∫_0^∞ e^{−u/τ} w_τ(ω u) y(t − u) du

y the core's vertical perturbation about the static nip (m), M the modal mass (kg), c, k the
support dashpot and spring, k_n the tangent nip stiffness of the instantaneous moduli
(N/m) and w_τ(Δ) = Σ_{g_i at τ} g_i R_G(Δ) + Σ_{k_i at τ} k_i R_K(Δ) the Prony-weighted
angular autocorrelation of the nip's perturbation strain field (:mod:`fenics_barring.nip`;
R_G(0) + R_K(0) = k_n, periodic in Δ with period 2π). A material element that was in the
nip u seconds ago has turned by ωu; its internal variables still hold e^{−u/τ} of the
strain it saw, and the kernel is the overlap of that strain with the current one. The
part of the kernel around u = 0 is the relaxation during the nip passage (a softer,
lossy nip); the copies around u = mT, T = 2π/ω, are the cover's memory of the previous
revolutions: the regenerative feedback. Between the passages the cover is free of perturbation stress and its imprint
recovers at the retardation rate β_τ/τ (a column in uniaxial strain,
:func:`~fenics_barring.predict.delay_model.retardation_factors`), in the nip it relaxes at 1/τ. The
characteristic equation is (β = 1: the relaxation-only form)

    D(s) = M s² + c s + k + k_n − Σ_τ (1/ωτ) [near_τ + (near_τ + arr_τ) q_τ/(1 − q_τ)] = 0,
    near_τ, arr_τ = ∫_0^Θ e^{∓(s + 1/τ)θ/ω} w_τ(θ) dθ,  q_τ = e^{−(s + β_τ/τ) T}.

An elastic cover has no Prony terms, D = M s² + c s + k + k_n, and only the damped core
roots −c/2M ± iω_n. Each term τ has poles at s = −β_τ/τ + i m ω; D has one root near each
of them (the polygon-m imprint of the cover memory τ, decaying at ≈ β_τ/τ unless the nip
feeds it) and the two roots of the core near ±iω_n. Roots are followed by homotopy
continuation, with complex Newton steps, on the entire function
E_λ(s) = [A(s) − λ B(s)] Π_τ (1 − e^{−(s + β_τ/τ) T}) (A: the roll on its memory-free nip, B:
the memory of earlier revolutions) from λ = 0, where they are the root of A and the poles,
to λ = 1, and grouped by polygon number N = round(Im s / ω), the number of vibration
periods per revolution. σ_N(ω) = max Re s over the roots of band N; a memory root's
regeneration ratio r = 1 + (τ/β) Re s is the share of its own decay that the nip feeds back.

Kernels (``kind``): ``"fe"`` the FE autocorrelation above; ``"rect"`` the same with the
strain pulse replaced by a uniform strain over the contact width 2a (a triangular
autocorrelation of base 2 · 2a/R); ``"sketch"`` the one-revolution point delay
f_nip = k_n [y(t) − ρ y(t − T)], ρ = Σ_i γ_i (1 − e^{−t_n/τ_i}) e^{−(T − t_n)/τ_i},
t_n = 2a/(ωR), γ_i = g_i f_G + k_i (1 − f_G) with f_G the shear share of the nip energy.
Units: SI, forces and stiffnesses for the full width (N, N/m).

* :mod:`~fenics_barring.predict.delay_model` — :class:`DelayModel` (the kernels from the nip,
  the characteristic function, the roots by continuation), :class:`SpeedKernel` (the model at
  one speed), :class:`Root`;
* :mod:`~fenics_barring.predict.roots` — the numerics: :func:`newton`, :func:`continuation`, :func:`unique_roots`,
  :func:`exp_integral`;
* :mod:`~fenics_barring.predict.stability_map` — σ_N(ω) over a range of speeds
  (:func:`stability_map`) and the resonance peaks ω*_N (:func:`resonance_peaks`);
* :mod:`~fenics_barring.predict.two_covers` — :class:`TwoCovers`: both rolls covered, each cover's memory at its
  own roll's revolution delay, the covers in series in the nip (docs/predictor.md, "Two covered rolls");
* :mod:`~fenics_barring.predict.ratio_map` — the two covers over speed and diameter ratio (:func:`ratio_map`,
  :class:`RatioMap` and its windows σ > 0, :func:`plot_ratio_map`, :func:`run_ratio_map`: ``predict --ratio``);
* :mod:`~fenics_barring.predict.report` — :func:`run_predict` (``python -m fenics_barring predict``),
  the table, the figure (:func:`plot_map`), the comparison with explicit runs.

Every public name is importable from here (``predict.DelayModel``).
"""

from fenics_barring.predict.delay_model import KINDS, DelayModel, Root, SpeedKernel
from fenics_barring.predict.ratio_map import RatioMap, plot_ratio_map, ratio_map, run_ratio_map
from fenics_barring.predict.report import explicit_comparison, parse_range, plot_map, run_predict, table_lines
from fenics_barring.predict.roots import continuation, exp_integral, newton, unique_roots
from fenics_barring.predict.stability_map import (ResonancePeak, StabilityMap, peaks_in_range, resonance_peaks,
                                                  stability_map)
from fenics_barring.predict.two_covers import TWO_COVER_KINDS, TwoCovers, chain_determinant, series_stiffness

__all__ = ["DelayModel", "KINDS", "RatioMap", "ResonancePeak", "Root", "SpeedKernel", "StabilityMap",
           "TWO_COVER_KINDS", "TwoCovers", "chain_determinant", "continuation", "exp_integral", "explicit_comparison",
           "newton", "parse_range", "peaks_in_range", "plot_map", "plot_ratio_map", "ratio_map", "resonance_peaks",
           "run_predict", "run_ratio_map", "series_stiffness", "stability_map", "table_lines", "unique_roots"]
