"""The forced vibration of a case's stated imperfections, through the predictor's dynamic nip (SI units).

Beside the verdict (which is about the round roll's own roots), ``assess`` states what a stated
out-of-roundness drives: the steady core vibration per harmonic over the range, and one explicit check
at the explicit model's resonance (:mod:`fenics_barring.assessment.command`).
"""

from __future__ import annotations

import numpy as np

from fenics_barring import imperfections


def forced_response(model, imperfection, omegas, upper_radius: float, lower_radius: float) -> list[dict]:
    """Steady core vibration (m) that each stated imperfection harmonic drives, over ``omegas`` (rad/s).

    The core on the predictor's dynamic nip K_n(s) (:meth:`DelayModel.nip_stiffness`, memory of earlier
    revolutions included) driven by the nip interference δ_imp = Re Σ D_ν e^{iνθ}
    (:func:`fenics_barring.imperfections.interference_harmonics`): M ÿ + c ẏ + k y + K_n[y − δ_imp] = 0,
    so Y_ν = K_n(iνω) D_ν / D(iνω). On an elastic nip (K_n = k_n) this is
    :func:`fenics_barring.imperfections.forced_response`. Returns per harmonic: nu, amplitude_in (|D_ν|, m),
    omega (list, rad/s), amplitude (list of |Y_ν|, m), and the peak (omega_peak, amplitude_peak).
    """
    out = []
    for nu, D in imperfections.interference_harmonics(imperfection, upper_radius, lower_radius):
        amp = []
        for om in omegas:
            s = np.array([1j * nu * om])
            sk = model.speed(float(om))
            P = model.mass * s**2 + model.damping * s + model.spring
            Dv = sk.D(s)
            amp.append(float(abs((Dv - P)[0] * D / Dv[0])))
        k = int(np.argmax(amp))
        out.append({"nu": float(nu), "amplitude_in": float(abs(D)), "omega": [float(w) for w in omegas],
                    "amplitude": amp, "omega_peak": float(omegas[k]), "amplitude_peak": amp[k]})
    return out
