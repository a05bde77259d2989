"""Energy balance in the lab frame (docs/model.md, "Time integration and energy").

ETOT = EE + ECD + EV + EKE - EW - EPW, all in J for the full axial width, with

* EE  stored energy: cover free energy ∫ψ dA + support spring ½ k y² (and a sprung mating roll's);
* ECD energy dissipated by the cover: its viscoelasticity (Prony terms) and, when the case has it, the
      numerical damping (bulk viscosity, stiffness damping; :mod:`fenics_barring.numerical_damping`), booked
      as the trapezoid ½(σ_vⁿ + σ_v^{n-1}):(Eⁿ - E^{n-1}) of its viscous stress, in ECD rather than a term of
      its own (an undamped run's ECD is the Prony dissipation alone);
* EV  energy dissipated by the support dashpots (the core's, a sprung mating roll's);
* EKE kinetic energy: all cover nodes with their rotation (lab velocities) and the core's
      vertical translation, and a sprung mating roll's (the rolls' rotational inertia is not in the model);
* EW  external work: the load F on the core plus the drive that keeps ω prescribed
      (EW = EW_load + EW_drive, both reported);
* EPW work of the contact forces on the cover and, for a sprung mating roll, of their reaction on it.

Work increments follow the central-difference identity ½m|v⁺|² - ½m|v⁻|² = f·(v⁺+v⁻)Δt/2:
a force f^n applied at step n does the work f^n·v̄^n Δt with v̄^n = (v^{n-½} + v^{n+½})/2.
The drive work is the work of the forces that the rigid core exerts on the tied inner-edge
nodes minus the part that moves the core vertically, i.e. what the drive must supply to
keep θ(t) prescribed; it is computed from the rigid core + tied nodes alone
(:func:`drive_work_increment`), independently of the rest of the cover's energy.
ETOT is reported relative to its value at t = 0 and divided by the largest of
|EE|, |ECD|, |EV|, |EKE|, |EW|, |EPW| (docs/model.md, "Time integration and energy").
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

TERMS = ("EE", "ECD", "EV", "EKE", "EW", "EW_load", "EW_drive", "EPW", "ETOT", "rel_error")


@dataclass
class WorkAccumulators:
    """Path integrals per unit width (J/m), summed on each rank over owned contributions."""

    ECD: float = 0.0
    EV: float = 0.0
    EW_load: float = 0.0
    EW_drive: float = 0.0
    EPW: float = 0.0

    def add(self, dissipation: float, drive: float, contact: float, load: float, dashpot: float) -> None:
        """Book one step's increments (J/m): ECD, EW_drive, EPW, EW_load, EV."""
        self.ECD += dissipation
        self.EW_drive += drive
        self.EPW += contact
        self.EW_load += load
        self.EV += dashpot

    def as_dict(self) -> dict:
        return asdict(self)


def core_increments(F: float, k: float, c: float, y: float, vm: float, vp: float, m_core: float,
                    dt: float) -> tuple[float, float, float]:
    """(load work, dashpot dissipation, core share of the drive work) of one step, per width.

    F, k, c, m_core per unit width; y = y^n (m, positive up); vm, vp = ẏ^{n∓½} (m/s).
    The load pushes down (-F); the dashpot force is c ẏ̄ with ẏ̄ = (vm + vp)/2.
    The drive share is ½ m_core (vp² - vm²) + (F + k y + c ẏ̄) ẏ̄ Δt: with the tied-node sum of
    :func:`fenics_barring.kernels.advance_nodes` it is the work of the core-to-cover forces
    minus the work of their vertical resultant on the core (docs/model.md, "Kinematics").
    """
    vbar = 0.5 * (vm + vp)
    w_load = -F * vbar * dt
    ev = c * vbar * vbar * dt
    drive = 0.5 * m_core * (vp * vp - vm * vm) + (F + k * y + c * vbar) * vbar * dt
    return w_load, ev, drive


def balance(EE: float, ECD: float, EV: float, EKE: float, EW_load: float, EW_drive: float, EPW: float,
            E0: float = 0.0) -> dict:
    """ETOT (relative to the initial total E0) and its relative error; all inputs in J."""
    EW = EW_load + EW_drive
    etot = EE + ECD + EV + EKE - EW - EPW - E0
    scale = max(abs(EE), abs(ECD), abs(EV), abs(EKE), abs(EW), abs(EPW), 1e-300)
    return {"EE": EE, "ECD": ECD, "EV": EV, "EKE": EKE, "EW": EW, "EW_load": EW_load,
            "EW_drive": EW_drive, "EPW": EPW, "ETOT": etot, "rel_error": abs(etot) / scale}
