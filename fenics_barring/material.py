"""Generalized Maxwell (Prony series) cover material, plane strain, exact exponential update.

Conventions (docs/model.md, "Material")
---------------------
* Strains and stresses are stored per cell as 4-vectors of *tensor* components
  ``(xx, yy, zz, xy)``; plane strain means ε_zz = 0, but the deviatoric strain
  e = ε - (φ/3) I has e_zz = -φ/3 ≠ 0 and is carried.
* φ = tr ε is the volumetric strain.
* Internal variables: for each Prony term i a deviatoric tensor h_i (stored as its
  ``(xx, yy, xy)`` components; h_i is traceless, so h_zz = -(h_xx + h_yy)) and a
  volumetric scalar v_i, obeying ḣ_i = (e - h_i)/τ_i and v̇_i = (φ - v_i)/τ_i.
* Stress: σ = 2 G0 (e - Σ g_i h_i) + K0 (φ - Σ k_i v_i) I, which gives the relaxation
  moduli G(t) = G0 [1 - Σ g_i (1 - e^{-t/τ_i})] and likewise K(t) (docs/model.md, "Material").
* Free energy density (J/m³): ψ = G∞|e|² + Σ G_i |e - h_i|² + ½ K∞ φ² + Σ ½ K_i (φ - v_i)²,
  with G_i = g_i G0, G∞ = G0 (1 - Σ g_i) and the bulk terms alike;
  |a|² = a:a = a_xx² + a_yy² + a_zz² + 2 a_xy².
* Dissipation rate density (W/m³): Σ 2 G_i τ_i |ḣ_i|² + Σ K_i τ_i v̇_i².

Moduli: G0 = E0 / (2 (1 + ν)), K0 = E0 / (3 (1 - 2ν)) (3D bulk modulus; in plane strain
σ_xx = 2 G0 ε_xx + λ φ with λ = K0 - 2 G0 / 3).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: weights turning the stored (xx, yy, zz, xy) components into the double contraction a:a
TENSOR_NORM_WEIGHTS = np.array([1.0, 1.0, 1.0, 2.0])


def wlf_log_shift(T, T_ref, C1, C2):
    """log₁₀ a_T of the WLF equation, −C1 (T − T_ref) / (C2 + T − T_ref) (docs/model.md, "Covers from test
    data").

    τ_i(T) = a_T τ_i(T_ref): a cover warmer than its reference has a_T < 1 (faster relaxation).
    Temperatures in °C (or K, the difference is what counts), C1 (-) and C2 (K) > 0; valid for
    T − T_ref > −C2 (the caller checks).
    """
    dT = np.asarray(T, float) - T_ref
    return -C1 * dT / (C2 + dT)


def dilatational_speed(G0: float, K0: float, density: float) -> float:
    """c_d = √((K0 + 4 G0/3)/ρ) = √((λ + 2μ)/ρ) (m/s), the plane-strain P-wave speed of the instantaneous
    moduli (Pa, kg/m³)."""
    return float(np.sqrt((K0 + 4.0 * G0 / 3.0) / density))


def shift_factor(material) -> float:
    """a_T of a :class:`fenics_barring.config.Material` at its ``temperature`` (1 without one)."""
    if material.temperature is None or material.temperature == material.reference_temperature:
        return 1.0
    return float(10.0 ** wlf_log_shift(material.temperature, material.reference_temperature,
                                       material.wlf_c1, material.wlf_c2))


@dataclass(frozen=True)
class Prony:
    """Prony series of one material, in the form the update kernels consume.

    Attributes:
        G0, K0: instantaneous shear and bulk moduli (Pa).
        g, tau_g: shear weights (-) and relaxation times (s), one per term.
        k, tau_k: bulk weights (-) and relaxation times (s), one per term.
    """

    G0: float
    K0: float
    g: np.ndarray
    tau_g: np.ndarray
    k: np.ndarray
    tau_k: np.ndarray

    @classmethod
    def from_material(cls, material) -> "Prony":
        """Build from a :class:`fenics_barring.config.Material` (E0, nu, g, k, tau, tau_bulk) at its temperature.

        The case's τ are those at ``material.reference_temperature``; the series here has them
        times a_T (:func:`shift_factor`), the one place where the temperature enters the model.
        """
        E0, nu = material.E0, material.nu
        tau_k = material.tau if material.tau_bulk is None else material.tau_bulk
        a_T = shift_factor(material)
        return cls(G0=E0 / (2.0 * (1.0 + nu)), K0=E0 / (3.0 * (1.0 - 2.0 * nu)),
                   g=np.asarray(material.g, float), tau_g=a_T * np.asarray(material.tau, float),
                   k=np.asarray(material.k, float), tau_k=a_T * np.asarray(tau_k, float))

    @property
    def n_terms(self) -> int:
        return max(len(self.g), len(self.k))

    def shear_modulus(self, t):
        """Relaxation shear modulus G(t) (Pa), docs/model.md, "Material"."""
        t = np.asarray(t, float)[..., None]
        return self.G0 * (1.0 - np.sum(self.g * (1.0 - np.exp(-t / self.tau_g)), axis=-1))

    def bulk_modulus(self, t):
        """Relaxation bulk modulus K(t) (Pa)."""
        t = np.asarray(t, float)[..., None]
        return self.K0 * (1.0 - np.sum(self.k * (1.0 - np.exp(-t / self.tau_k)), axis=-1))


def split(strain: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Deviatoric part (n, 3) as (xx, yy, xy) and volumetric strain φ (n,) of plane strains.

    Args:
        strain: (n, 3) array of (ε_xx, ε_yy, ε_xy) tensor components (ε_zz = 0).
    """
    phi = strain[:, 0] + strain[:, 1]
    dev = strain.copy()
    dev[:, 0] -= phi / 3.0
    dev[:, 1] -= phi / 3.0
    return dev, phi


def _full(dev3: np.ndarray) -> np.ndarray:
    """(…, 3) traceless (xx, yy, xy) → (…, 4) (xx, yy, zz, xy)."""
    return np.stack([dev3[..., 0], dev3[..., 1], -dev3[..., 0] - dev3[..., 1], dev3[..., 2]], axis=-1)


def norm2(dev3: np.ndarray) -> np.ndarray:
    """a:a for traceless tensors given by their (xx, yy, xy) components."""
    return _full(dev3) ** 2 @ TENSOR_NORM_WEIGHTS


def exponential_weights(dt: float, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """a = e^{-Δ/τ} and β = τ(1 - a)/Δ of the exact update for strain linear over Δ (docs/model.md,
    "Material")."""
    a = np.exp(-dt / tau)
    beta = -np.expm1(-dt / tau) * tau / dt
    return a, beta


def update_internal(h: np.ndarray, v: np.ndarray, dev_old, phi_old, dev_new, phi_new,
                    dt: float, prony: Prony) -> tuple[np.ndarray, np.ndarray]:
    """Exact exponential update of the internal variables over one interval dt (s).

    h^{n+1} = a h^n + (β - a) e^n + (1 - β) e^{n+1}, exact when the strain is linear in
    time over the interval. Works on arrays: h (n, m, 3), v (n, m), dev (n, 3), phi (n,).
    Returns new arrays; the inputs are not modified.
    """
    ag, bg = exponential_weights(dt, prony.tau_g)
    ak, bk = exponential_weights(dt, prony.tau_k)
    h_new = (ag[None, :, None] * h + (bg - ag)[None, :, None] * dev_old[:, None, :]
             + (1.0 - bg)[None, :, None] * dev_new[:, None, :])
    v_new = ak[None, :] * v + (bk - ak)[None, :] * phi_old[:, None] + (1.0 - bk)[None, :] * phi_new[:, None]
    return h_new, v_new


def stress(dev: np.ndarray, phi: np.ndarray, h: np.ndarray, v: np.ndarray, prony: Prony) -> np.ndarray:
    """Cauchy stress (n, 4) as (σ_xx, σ_yy, σ_zz, σ_xy) in Pa."""
    sdev = 2.0 * prony.G0 * (dev - np.einsum("m,nmc->nc", prony.g, h))
    p = prony.K0 * (phi - v @ prony.k)
    out = _full(sdev)
    out[:, :3] += p[:, None]
    return out


def free_energy_density(dev, phi, h, v, prony: Prony) -> np.ndarray:
    """ψ (J/m³) per cell."""
    G_inf = prony.G0 * (1.0 - prony.g.sum())
    K_inf = prony.K0 * (1.0 - prony.k.sum())
    psi = G_inf * norm2(dev) + 0.5 * K_inf * phi**2
    psi += np.einsum("m,nm->n", prony.g * prony.G0, norm2(dev[:, None, :] - h))
    psi += 0.5 * np.einsum("m,nm->n", prony.k * prony.K0, (phi[:, None] - v) ** 2)
    return psi


def dissipation_increment(dev_old, phi_old, h_old, v_old, dev_new, phi_new, h_new, v_new,
                          prony: Prony) -> np.ndarray:
    """Energy (J/m³) dissipated per cell by one update of the internal variables, booked exactly.

    The stress work of the step in trapezoidal form, ½(σ^n + σ^{n+1}):(ε^{n+1} - ε^n), equals
    Δψ plus this, to round-off, whatever update took h^n to h^{n+1} (docs/model.md, "Material"):

        D = Σ G_i (a_i^n + a_i^{n+1}):(h_i^{n+1} - h_i^n) + Σ ½K_i (b_i^n + b_i^{n+1})(v_i^{n+1} - v_i^n)

    with a_i = e - h_i, b_i = φ - v_i: the discrete free-energy decrease of the update it
    performs. For Δ ≪ τ_i it is the midpoint rule of Σ 2G_iτ_i|ḣ_i|² + K_iτ_i v̇_i². The central-
    difference scheme books the stress work in that form (its boundary terms stay bounded), so
    the energy balance closes with this ECD (docs/formulation.md).

    Args: deviatoric strains (n, 3) and volumetric strains (n,) before and after, internal
    variables h (n, m_g, 3), v (n, m_k) before and after.
    """
    a = (dev_old[:, None, :] - h_old) + (dev_new[:, None, :] - h_new)
    shear = _full(a) * _full(h_new - h_old) @ TENSOR_NORM_WEIGHTS            # (n, m_g)
    b = (phi_old[:, None] - v_old) + (phi_new[:, None] - v_new)
    return shear @ (prony.g * prony.G0) + (b * (v_new - v_old)) @ (0.5 * prony.k * prony.K0)
