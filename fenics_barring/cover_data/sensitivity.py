"""How far the predictor's verdict on a case moves within the fitted cover's error.

The fitted series (:class:`fenics_barring.cover_data.command.CoverFit`) put into a case, the
predictor's core root (:mod:`fenics_barring.predict`) at the case's speed, and the same root with
the series perturbed by what the data leave open:

* the weights g_i (and k_i with ``--bulk same``) times 1 ± the fit's largest relative error over
  the data: E′ − E∞ and E″ move by that factor;
* away from the reference temperature, every τ_i times 10^(± the shift law's RMS in decades).

The static nip depends on E0 and ν only (one FE solve, cached by :func:`fenics_barring.nip.nip_result`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: change of the core root's σ (1/s) within the fit's error above which ``material fit`` warns
SIGMA_SENSITIVITY_MAX = 0.1


@dataclass(frozen=True)
class RootSensitivity:
    """The core root at ``omega`` (rad/s) of the fitted cover and of its perturbed series.

    Attributes:
        omega: the case's speed at its end time (rad/s).
        freq, sigma: frequency (Hz) and decay rate σ (1/s) of the core root of the fitted series.
        variants: (what was perturbed, frequency Hz, σ 1/s) per perturbed series.
    """

    omega: float
    freq: float
    sigma: float
    variants: tuple[tuple[str, float, float], ...]

    @property
    def sigma_change(self) -> float:
        """Largest |σ_variant − σ| (1/s)."""
        return max((abs(s - self.sigma) for _, _, s in self.variants), default=0.0)

    @property
    def sensitive(self) -> bool:
        return self.sigma_change > SIGMA_SENSITIVITY_MAX

    def summary(self) -> str:
        """One line: the root, the largest change within the fit's error and its cause."""
        name, f, s = max(self.variants, key=lambda v: abs(v[2] - self.sigma))
        return (f"predictor's core root at {self.omega:g} rad/s: {self.freq:.2f} Hz, sigma = {self.sigma:+.3f} 1/s; "
                f"within the fit's error sigma moves by up to {self.sigma_change:.3g} 1/s ({name}: {f:.2f} Hz, "
                f"sigma = {s:+.3f} 1/s)")


def case_with_cover(case, material: dict):
    """``case`` with its ``[material]`` keys replaced by ``material`` (own τ for the bulk terms dropped)."""
    from fenics_barring import config
    data = case.to_dict()
    data["material"] = {**data["material"], **material}
    data["material"].pop("tau_bulk", None)
    return config.case_from_dict(data)


def _core_root(nip, case, omega):
    from fenics_barring.predict import DelayModel, stability_map
    m = stability_map(DelayModel.from_nip(nip, case), [omega])
    return float(m.core_freq[0]), float(m.core_sigma[0])


def root_sensitivity(fit, case, nip=None, nip_directory=None) -> RootSensitivity:
    """The core root of ``fit``'s cover in ``case`` (a :class:`fenics_barring.config.Case`) at its end speed,
    and with the series perturbed as the module docstring says.

    Args:
        nip: the static nip of the case with the fitted E0 and ν (else computed or read from the cache
            ``nip_directory``).
    """
    from fenics_barring.nip import nip_result

    material = fit.material()
    fitted = case_with_cover(case, material)
    if nip is None:
        nip = nip_result(fitted, directory=nip_directory)
    omega = float(case.rotation.to_schedule().omega(case.end_time))
    freq, sigma = _core_root(nip, fitted, omega)
    g, k, tau = (np.asarray(material[key], float) for key in ("g", "k", "tau"))
    eps = fit.prony.max_error
    perturbed = [(f"weights x (1 {sign} {eps:.3g})", {"g": list(g * (1 + s * eps)), "k": list(k * (1 + s * eps))})
                 for sign, s in (("+", 1.0), ("-", -1.0)) if (g * (1 + s * eps)).sum() < 1.0]
    if fit.log_shift and fit.law is not None and not fit.law.stated:
        perturbed += [(f"tau x 10^({sign}{fit.law.rms:.2g})", {"tau": list(tau * 10.0 ** (s * fit.law.rms))})
                      for sign, s in (("+", 1.0), ("-", -1.0))]
    variants = tuple((name, *_core_root(nip, case_with_cover(fitted, change), omega)) for name, change in perturbed)
    return RootSensitivity(omega, freq, sigma, variants)
