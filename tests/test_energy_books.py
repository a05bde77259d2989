"""Energy books that close (docs/model.md, "Time integration and energy"): every term of ETOT is
booked by an identity the discrete scheme satisfies, so ETOT does not drift in a rolling run.

* the rotation's share of the internal-force work (kernels.advance_nodes, out[8]) is the
  difference between the scheme's lab-frame work and the stored energy's body-frame work,
  computed independently here;
* coarse mesh, rolling with contact at 146.1 rad/s after a 50 ms ramp: the slope of ETOT over
  [0.1, 0.25] s (START, END) is below 0.05 W with an elastic cover (free mesh, 0.25-s runs) and below
  0.1 W with the paper's cover with the multi-rate Prony update (the perfect round roll of
  tests/test_round.py, whose run it shares; docs/validation.md, "Energy balance"). The
  every-step update is not run here (100 s of the suite): its dissipation is the multi-rate
  run's every-step group with all ten terms in it, and tests/test_fast_path.py holds it equal to
  the reference path's every step. An elastic cover with the
  Green-Lagrange strain keeps the one error that is not bookkeeping, the O(Δu³) per step of
  the trapezoidal work of a nonlinear energy, -0.03 … -0.06 W here because nothing damps the
  high-frequency vibration the contact impacts feed (measured over [0.2, 0.35] s: the trapezoid
  minus ΔΨ is +0.045 W, spread over all steps); its bound is 0.1 W. (At the default safety factor 0.9 that
  undamped cover goes unstable after 0.11 s; docs/validation.md.) The rate form (Jaumann, the
  corotated Kirchhoff stress paired with ψ(ê)) has the same O(Δ³) per step and the same bound:
  measured -0.030 W on that elastic run (Green-Naghdi differs only in the frame's formula).
  The linear strain's own book (the rotation's share, booked in the drive work) is checked on
  the elastic cover; the paper's cover with linear strain is not run here, as the Prony books
  are the same code under every kinematics.
"""

import numpy as np
import pytest

from fenics_barring import kernels
from tests import test_round

#: the window of the ETOT slope and the end of the rolling runs (s). Measured over [0.1, 0.25] s: Green-Lagrange
#: -0.032, Jaumann -0.030, linear 0.000 W (elastic), the paper cover +0.002 W; over [0.2, 0.35] s of 0.35-s runs
#: -0.056, -0.046, 0.000 and +0.002 W, and over [0.2, 0.5] s of 0.5-s runs the same to 0.002 W
START, END = 0.1, 0.25

ELASTIC = ["material.g=[0,0,0,0,0,0,0,0,0,0]", "material.k=[0,0,0,0,0,0,0,0,0,0]"]


def rot(th):
    return np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])


def test_rotation_share_of_the_internal_work():
    """out[8] = Σ (R_n f)·(x^{n+1} - x^{n-1})/2 - Σ f·(u^{n+1} - u^{n-1})/2 over all owned nodes."""
    rng = np.random.default_rng(11)
    n, dt = 40, 1.5e-6
    X = 0.2 * np.column_stack([np.cos(np.linspace(0, 6, n)), np.sin(np.linspace(0, 6, n))])
    thm, th0, th1 = 3.0, 3.0 + 2.2e-4, 3.0 + 4.5e-4
    u0 = rng.normal(0, 5e-5, X.shape)
    x = (X + u0) @ rot(th0).T
    v = rng.normal(0, 30.0, X.shape)
    f = rng.normal(0, 1e4, X.shape)
    mass = rng.uniform(0.01, 0.02, n)
    free, tied = np.arange(n - 5, dtype=np.uint32), np.arange(n - 5, n, dtype=np.uint32)
    xm = x - dt * v
    out = np.zeros(9)
    xs, vs = x.copy(), v.copy()
    kernels.advance_nodes(xs, vs, f, np.cos(th0), np.sin(th0), np.zeros_like(x), dt / mass, mass,
                          *kernels.node_sets(free, np.zeros(n, bool), tied, n), X, dt, np.cos(th1), np.sin(th1), 1e-5,
                          False, 0.0, -0.61, 0.4,
                          False, np.cos(thm), np.sin(thm), out)
    lab = 0.5 * np.sum((f @ rot(th0).T) * (xs - xm))
    body = 0.5 * np.sum(f * ((xs @ rot(th1)) - (xm @ rot(thm))))
    assert out[8] == pytest.approx(lab - body, rel=1e-9)
    assert abs(out[8]) > 1e-6 * abs(lab)  # not trivially zero: f is not an objective force here


def drift(cols):
    sel = (cols["t"] >= START) & (cols["t"] <= END)
    return float(np.polyfit(cols["t"][sel], cols["ETOT"][sel], 1)[0])


FREE = ["mesh.sectors=0", "imperfection.cover_harmonics=[]"]
#: the runs (tests/conftest.py default_runs): name -> (overrides of the default case, end time s)
DEFAULT_RUNS = {
    "books-elastic-linear": ([*FREE, *ELASTIC, "solver.kinematics=linear"], END),
    "books-elastic-gl": ([*FREE, *ELASTIC, "solver.safety_factor=0.5"], END),
    "books-elastic-jaumann": ([*FREE, *ELASTIC, "solver.kinematics=jaumann", "solver.safety_factor=0.5"], END),
    "perfect-sectors": test_round.DEFAULT_RUNS["perfect-sectors"],
}


@pytest.mark.slow
@pytest.mark.parametrize("name, bound", [
    pytest.param(name, bound, marks=pytest.mark.default_runs(name)) for name, bound in (
        ("books-elastic-linear", 0.05), ("books-elastic-gl", 0.1), ("books-elastic-jaumann", 0.1),
        ("perfect-sectors", 0.1))])
def test_etot_does_not_drift_in_a_rolling_run(default_runs, name, bound):
    cols = default_runs(name, *DEFAULT_RUNS[name])
    assert cols["n_contact"][-1] > 0 and cols["EPW"][-1] < 0  # rolling in contact, impacts booked
    assert abs(drift(cols)) < bound, drift(cols)
    if "elastic" not in name:
        # the books are a real check: the cover dissipates hundreds of W
        sel = (cols["t"] >= START) & (cols["t"] <= END)
        assert np.polyfit(cols["t"][sel], cols["ECD"][sel], 1)[0] > 100.0
