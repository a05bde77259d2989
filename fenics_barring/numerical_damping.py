"""Numerical damping of the cover's highest modes, as explicit codes have it (docs/model.md, "Numerical damping").

Two viscous stresses, added to the cover's stress on both force paths (:class:`fenics_barring.solver.ReferenceForce`,
:func:`fenics_barring.kernels.cover_forces`), with no stored energy: their work is dissipation, booked in ECD.

* Bulk viscosity ``solver.bulk_viscosity = [b1, b2]`` (ABAQUS/Explicit's definition): a hydrostatic stress
  q I resisting the volume rate ε̇_vol = tr Ė, linear q1 = b1 ρ c_d L_e ε̇_vol (always) and quadratic
  q2 = -ρ (b2 L_e ε̇_vol)² in compression only (ε̇_vol < 0); q ε̇_vol ≥ 0. (ABAQUS writes the same as a
  pressure p_bv = -q.)
* Stiffness-proportional (Rayleigh β) damping ``solver.stiffness_damping = β`` (s): σ_d = β C0 : Ė with
  C0 the instantaneous elastic moduli (G0, K0), σ_d : Ė ≥ 0; it damps shear and volume modes alike, a
  mode of frequency ω at the fraction of critical β ω / 2.

Ė per cell is the step's increment of the strain the Prony law acts on, (E^n - E^{n-1})/Δt. L_e is the
cell's smallest altitude (:func:`characteristic_length`), the length whose element frequency 2 c_d/L_e
sets the stable step L_min/c_d (docs/model.md, "Time integration and energy"): with it the linear term damps the highest element mode
at the fraction of critical b1, as in ABAQUS. c_d is the dilatational wave speed of the instantaneous
moduli.

Both reduce the stable step as the explicit codes do, Δt = (2/ω_max)(√(1 + ξ²) - ξ) with
ξ = b1 + β ω_max / 2 (:func:`step_factor`; the quadratic term's share, which grows with the strain
rate, is covered by the safety factor).

:data:`RECOMMENDED` is the damping to apply where a cover's own Prony series does not damp its highest modes
(``assess`` uses it): stiffness damping β = 5e-8 s. Measured on the round coarse mesh with the kicked core
(docs/formulation.md, "Numerical damping", where the table and the commands are): it makes the elastic
cover's kicked runs at 146-158 rad/s decay with their Δt/2 repeats agreeing, where ABAQUS's default bulk
viscosity [0.06, 1.2] leaves +0.27 1/s of growth at 158 rad/s (the modes the kinematic contact feeds are
not only volumetric ones); it changes the paper cover's σ at 146.1 rad/s by 3.9 % and f_n by 0.001 %
(step change included), and it reduces the coarse mesh's stable step by 2.4 % (ξ = 0.024 at ω_max).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fenics_barring.material import Prony

#: the recommended stiffness damping on the coarse mesh (s): ξ = 0.024 at its highest mode
#: (docs/formulation.md, "Numerical damping"); :meth:`StiffnessDamping.for_mesh` scales it to other meshes
RECOMMENDED_BETA = 5e-8
#: the recommended numerical damping, as ``--set`` overrides of a case
RECOMMENDED = [f"solver.stiffness_damping={RECOMMENDED_BETA!r}"]

#: the cover's highest modes count as damped if the Prony series makes them decay at least this fast, 1/s
#: (:func:`prony_decay_rate`: an e-fold within 10 ms, a quarter revolution at 150 rad/s, where the growth
#: rates a run measures are of order 1/s); below it, and with no numerical damping, a run warns
MIN_DECAY_RATE = 100.0


def characteristic_length(geo: np.ndarray) -> np.ndarray:
    """L_e (m) per cell: the triangle's smallest altitude, A / max_a |A ∇N_a| (A ∇N_a = (b_a, d_a)).

    Args:
        geo: (n_cells, 8) the packed per-cell records [b_0, b_1, b_2, d_0, d_1, d_2, 1/A, A] of
            :func:`fenics_barring.kernels.pack_strain_operator`.
    """
    grad = np.hypot(geo[:, 0:3], geo[:, 3:6])
    return geo[:, 7] / grad.max(axis=1)


def bulk_viscous_stress(rate, density: float, c_d: float, L_e, b1: float, b2: float):
    """The bulk-viscous hydrostatic stress q (Pa, tension positive) at the volume rate ε̇_vol = ``rate`` (1/s).

    q = ρ L_e ε̇ (b1 c_d - b2² L_e min(ε̇, 0)): the linear term b1 ρ c_d L_e ε̇ plus, in compression,
    -ρ (b2 L_e ε̇)²; q ε̇ ≥ 0. ``rate`` and ``L_e`` (m) may be arrays.
    """
    rate = np.asarray(rate, dtype=float)
    return density * L_e * rate * (b1 * c_d - b2 * b2 * L_e * np.minimum(rate, 0.0))


def viscous_stress(dE: np.ndarray, dt: float, G0: float, K0: float, density: float, c_d: float, L_e, b1: float,
                   b2: float, beta: float) -> np.ndarray:
    """The numerical damping's viscous stress (n, 4) as (xx, yy, zz, xy), Pa, of the strain increments dE.

    σ_v = β C0 : Ė + q I with Ė = dE/Δt, C0 : Ė = 2 G0 ė + K0 ε̇_vol I (ė deviatoric, zz included) and q the
    bulk viscosity (:func:`bulk_viscous_stress`) of ε̇_vol = tr Ė.

    Args:
        dE: (n, 3) strain increments (xx, yy, xy) of the step (plane strain, zz = 0); dt: the step, s (> 0).
        G0, K0: instantaneous moduli (Pa); density (kg/m³); c_d (m/s); L_e: (n,) or scalar, m.
        b1, b2: bulk viscosity coefficients (-); beta: stiffness-proportional damping, s.
    """
    rate = dE / dt
    vrate = rate[:, 0] + rate[:, 1]
    vol = beta * K0 * vrate + bulk_viscous_stress(vrate, density, c_d, L_e, b1, b2)
    out = np.empty((dE.shape[0], 4))
    out[:, 0] = 2.0 * G0 * beta * (rate[:, 0] - vrate / 3.0) + vol
    out[:, 1] = 2.0 * G0 * beta * (rate[:, 1] - vrate / 3.0) + vol
    out[:, 2] = 2.0 * G0 * beta * (-vrate / 3.0) + vol
    out[:, 3] = 2.0 * G0 * beta * rate[:, 2]
    return out


def viscous_dissipation(sigma_new: np.ndarray, sigma_old: np.ndarray, dE: np.ndarray) -> np.ndarray:
    """Energy (J/m³) per cell booked for one step of a viscous stress: the trapezoid ½(σ^n + σ^{n-1}):ΔE.

    With the stored energy the scheme conserves (Ψ(u^n) + ½ f^n·(u^{n+1} - u^n), docs/formulation.md) this
    closes the balance: the sum over the steps of the viscous forces' work ½ f^n·(u^{n+1} - u^{n-1}) is the
    sum of these plus the last ½ f^n·(u^{n+1} - u^n) (exactly for linear strain, to second order in the step
    otherwise). A single step may book a negative amount (the highest mode alternates from step to step);
    over a cycle it is ≥ 0. σ and dE (n, 3) as (xx, yy, xy) (σ_zz does no work in plane strain).
    """
    s = sigma_new + sigma_old
    return 0.5 * (s[:, 0] * dE[:, 0] + s[:, 1] * dE[:, 1] + 2.0 * s[:, 2] * dE[:, 2])


def damping_ratio(b1: float, beta: float, omega_max: float) -> float:
    """ξ = b1 + β ω_max/2: the fraction of critical damping of the highest mode ω_max (rad/s), β in s."""
    return b1 + 0.5 * beta * omega_max


def step_factor(xi: float) -> float:
    """√(1 + ξ²) - ξ: the damped scheme's stable step as a fraction of the undamped 2/ω_max."""
    return math.sqrt(1.0 + xi * xi) - xi


def prony_decay_rate(g, tau, omega: float) -> float:
    """The decay rate ½ ω G''/G' (1/s) the shear Prony series (G0 = 1; g, tau in -, s) gives a mode of ω (rad/s).

    A term with ω τ_i ≫ 1 contributes g_i/(2 τ_i) whatever ω: the fast terms damp all the high modes alike.
    """
    g, tau = np.asarray(g, dtype=float), np.asarray(tau, dtype=float)
    wt = omega * tau
    loss = float(np.sum(g * wt / (1.0 + wt * wt)))
    storage = 1.0 - float(np.sum(g)) + float(np.sum(g * wt * wt / (1.0 + wt * wt)))
    return 0.5 * omega * loss / storage


def is_on(solver) -> bool:
    """Whether a case's Solver section has any numerical damping."""
    return any(b > 0.0 for b in solver.bulk_viscosity) or solver.stiffness_damping > 0.0


def cover_decay_rate(material, omega: float) -> float:
    """The slower of the decay rates (1/s) the cover's Prony series gives a shear mode and a dilatational mode
    of ω (rad/s): :func:`prony_decay_rate` of the shear series G(t)/G0 and of the P-wave modulus
    (K + 4G/3)(t)/(K0 + 4G0/3), whose weights are the bulk and shear weights in the shares K0 : 4G0/3 (the
    highest element modes are mostly dilatational: at ν = 0.35, K carries 69 % of the P-wave modulus).
    """
    p = Prony.from_material(material)  # τ at the cover's temperature
    M0 = p.K0 + 4.0 * p.G0 / 3.0
    w = np.concatenate([p.k * p.K0 / M0, p.g * (4.0 * p.G0 / 3.0) / M0])
    tau = np.concatenate([p.tau_k, p.tau_g])
    return min(prony_decay_rate(p.g, p.tau_g, omega), prony_decay_rate(w, tau, omega))


def needs_damping(material, omega_max: float) -> bool:
    """Whether the cover's own Prony series leaves its highest modes (ω_max, rad/s) undamped
    (:func:`cover_decay_rate` below :data:`MIN_DECAY_RATE`)."""
    return cover_decay_rate(material, omega_max) < MIN_DECAY_RATE


def undamped_warning(case, omega_max: float, material=None) -> str | None:
    """One line if the cover has nothing damping its highest modes (ω_max, rad/s), else None.

    Nothing damps them if the case has no numerical damping and the Prony series makes a shear or a
    dilatational mode of ω_max decay slower than MIN_DECAY_RATE (:func:`cover_decay_rate`). ``material``: the
    cover's (default the case's ``[material]``; a covered mating roll's is ``case.mating_material``).
    """
    if is_on(case.solver):
        return None
    rate = cover_decay_rate(material if material is not None else case.material, omega_max)
    if rate >= MIN_DECAY_RATE:
        return None
    return (f"the cover's highest modes (ω_max = {omega_max:.4g} rad/s) are undamped: its Prony series makes "
            f"them decay at {rate:.3g} 1/s (below {MIN_DECAY_RATE:g}) and there is no numerical damping, so "
            "high-frequency energy fed by the contact can grow and a growth rate may be numerical; "
            f"remedy: {remedy()}")


@dataclass(frozen=True)
class StiffnessDamping:
    """Stiffness-proportional damping β (s) of a run, as typed configuration (``solver.stiffness_damping``).

    :meth:`for_mesh` scales it with the mesh so that its fraction of critical at the mesh's highest mode is
    the recommended one on every mesh (ω_max ∝ 1/h, h the element size): its effect on the ≈ 200 Hz core mode,
    ½ β ω² of the cover's share of the mode's stiffness, shrinks as the mesh refines.
    """

    beta: float = 0.0

    def __post_init__(self):
        if not (math.isfinite(self.beta) and self.beta >= 0.0):
            raise ValueError(f"stiffness damping β = {self.beta!r} s must be >= 0")

    @classmethod
    def for_mesh(cls, preset: str) -> "StiffnessDamping":
        """:data:`RECOMMENDED_BETA` on the coarse mesh, scaled by the preset's outer element size."""
        from fenics_barring.mesh import PRESETS
        return cls(RECOMMENDED_BETA * PRESETS[preset].size_outer / PRESETS["coarse"].size_outer)

    def overrides(self) -> list[str]:
        """The ``--set`` items of a run command that apply it (none for β = 0)."""
        return [f"solver.stiffness_damping={self.beta!r}"] if self.beta > 0 else []

    def core_bias(self, frequency: float, spring: float, k_nip: float) -> float:
        """The extra decay (1/s, ≥ 0) it gives the core mode of ``frequency`` Hz: ½ β ω² k_n/(k + k_n), the
        cover's share of the mode's stiffness being the nip's k_n (N/m) beside the support spring k (N/m)."""
        w = 2 * math.pi * frequency
        return 0.5 * self.beta * w * w * k_nip / (spring + k_nip)


def remedy() -> str:
    """The command-line options that apply :data:`RECOMMENDED` (shell-quoted)."""
    return " ".join(f"--set '{s}'" for s in RECOMMENDED)
