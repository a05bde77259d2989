"""The rigid core on its spring-damper (docs/model.md, "Kinematics"): a kicked free response against the analytic
one."""

import math

import numpy as np

from fenics_barring import config
from fenics_barring.solver import Solver


def test_kick_gives_the_free_response_of_the_mass_on_its_spring():
    """No contact, no load, no rotation: the impulse I at t0 moves the whole roll (mass M) on the
    support spring k and dashpot c: y = -I/(M ω_d) e^{-ζ ω_n (t - t0)} sin(ω_d (t - t0)).
    The cover's own modes are kHz, far above ω_n/2π = 48 Hz, so the roll moves as one body."""
    I, t0 = 1.5, 0.001
    case = config.load_case("default", [
        "rotation.schedule=constant", "rotation.omega=0.0", "load.force=0", f"load.kick_impulse={I}",
        f"load.kick_time={t0}", "contact.enabled=false", "end_time=0.03", "output.xdmf_interval=0",
        "output.profile_interval=0", "output.progress=false", "material.g=[]", "material.k=[]", "material.tau=[]"])
    solver = Solver(case)
    solver.run(case.end_time)
    t = np.array([r.t for r in solver.records])
    y = np.array([r.y for r in solver.records])
    M, k, c = case.core.total_mass, case.core.stiffness, case.core.damping
    wn = math.sqrt(k / M)
    zeta = c / (2 * math.sqrt(k * M))
    wd = wn * math.sqrt(1 - zeta**2)
    s = np.clip(t - t0, 0.0, None)
    expected = -I / (M * wd) * np.exp(-zeta * wn * s) * np.sin(wd * s)
    amp = I / (M * wn)
    assert np.max(np.abs(y)) > 0.9 * amp                     # the kick acted
    np.testing.assert_allclose(y, expected, rtol=0, atol=0.02 * amp)
