"""Numerical damping (docs/model.md, "Numerical damping", :mod:`fenics_barring.numerical_damping`): bulk viscosity
and stiffness damping.

* the fast kernel equals the reference path with both on (a rolling start with contact, Prony terms, two
  kinematics), to round-off;
* a homogeneously strained cover, strain E = (φ/2, φ/2, γ) with φ = ε0 (1 - cos ωt), γ = γ0 (1 - cos ωt) over
  one period, dissipates the analytic ∫ σ_v : Ė dt
  = π ω [ρ c_d b1 ε0² Σ A L_e + β ((G0/3 + K0) ε0² + 4 G0 γ0²) Σ A] + (4/3) ρ b2² ε0³ ω² Σ A L_e²
  (the quadratic term in the compression half only);
* the damped step (2/ω_max)(√(1 + ξ²) - ξ) is sharp: below it the damped scheme is stable, just above
  it (still below the undamped 2/ω_max) it blows up;
* a short rolling run with damping on closes its energy books: the error is a small fraction of the
  booked numerical dissipation.
"""

import math

import numpy as np
import pytest

from fenics_barring import config, numerical_damping, stability
from fenics_barring.solver import Cover, FastForce, MaterialState, Solver
from tests.blocks import elastic_free_vibration

COARSE = ["mesh.preset=coarse"]
ELASTIC = ["material.g=[]", "material.k=[]", "material.tau=[]"]
#: a rolling start: the barring speed and the full load from t = 0 (the core moves into the nip)
ROLLING = ["rotation.schedule=constant", "rotation.omega=146.1", "load.ramp_time=0.0", "output.interval=1e-9",
           "output.progress=false"]
DAMPED = ["solver.bulk_viscosity=[0.06, 1.2]", "solver.stiffness_damping=2e-8"]


def _history(solver, steps):
    for _ in range(steps):
        solver.step(record=True)
    return {k: np.array([r.energies[k] if k in r.energies else getattr(r, k) for r in solver.records])
            for k in ("y", "contact_force", "n_contact", "EE", "ECD", "ETOT")}


@pytest.mark.parametrize("kinematics", ["green-lagrange", "jaumann"])
@pytest.mark.slow
def test_fast_equals_reference_with_numerical_damping(kinematics):
    """40 rolling steps with contact, all ten Prony terms (every-step update) and both dampings on."""
    case = config.load_case("default", [*COARSE, *ROLLING, *DAMPED, "solver.prony_multirate=false",
                                        f"solver.kinematics={kinematics}"])
    cover = Cover(case)
    ref = _history(Solver(case, path="reference", cover=cover), 40)
    fast = _history(Solver(case, path="fast", cover=cover), 40)
    assert ref["n_contact"].max() > 0
    for key in ("y", "contact_force", "EE", "ECD"):
        scale = np.abs(ref[key]).max()
        assert scale > 0 and np.abs(fast[key] - ref[key]).max() <= 1e-10 * scale, key


def _analytic_dissipation(cover, eps0, gam0, omega):
    """∫ σ_v : Ė dt over one period of φ = ε0 (1 - cos ωt), γ = γ0 (1 - cos ωt) (J/m), from the formulas."""
    p, rho = cover.prony, cover.case.material.density
    (b1, b2), beta = cover.bulk_viscosity, cover.stiffness_damping
    A, L = cover.area, cover.char_length
    linear = math.pi * omega * (rho * cover.c_d * b1 * eps0**2 * np.sum(A * L)
                                + beta * ((p.G0 / 3 + p.K0) * eps0**2 + 4 * p.G0 * gam0**2) * A.sum())
    quadratic = 4.0 / 3.0 * rho * b2**2 * eps0**3 * omega**2 * np.sum(A * L**2)
    return linear + quadratic, linear, quadratic


@pytest.mark.parametrize("damping", [["solver.bulk_viscosity=[0.06, 0]", "solver.stiffness_damping=2e-8"],
                                     ["solver.bulk_viscosity=[0, 1.2]"]], ids=["b1-beta", "b2"])
def test_homogeneous_strain_cycle_dissipates_the_analytic_energy(damping):
    # the default (Green–Lagrange) strain at 1e-5: its quadratic part changes the dissipation by ~1e-5, below the
    # tolerance, and the kernel is the one every elastic run with numerical damping compiles
    case = config.load_case("default", [*COARSE, *ELASTIC, *damping])
    cover = Cover(case)
    # L_e, the smallest altitude from the packed operator, against the mesh's own from the coordinates
    assert cover.char_length.min() == pytest.approx(cover.stats["min_altitude"], rel=1e-9)
    force = FastForce(cover)
    state = MaterialState.zeros(cover.n_cells, cover.prony)
    n, dt = 1000, cover.dt
    omega = 2 * math.pi / (n * dt)
    eps0, gam0 = 1e-5, 4e-6
    total = 0.0
    for k in range(1, n + 1):
        a = 1.0 - math.cos(omega * k * dt)
        H = np.array([[0.5 * eps0 * a, gam0 * a], [gam0 * a, 0.5 * eps0 * a]])
        _, diss = force((cover.X @ H.T).ravel(), state, dt)
        total += diss
    expected, linear, quadratic = _analytic_dissipation(cover, eps0, gam0, omega)
    assert (quadratic if "[0, 1.2]" in damping[0] else linear) == expected > 0
    assert total == pytest.approx(expected, rel=1e-4)


def test_viscous_stress_resists_the_strain_rate():
    """σ_v : Ė ≥ 0 for random rates; the quadratic term only in compression."""
    rng = np.random.default_rng(2)
    dE = rng.normal(scale=1e-6, size=(200, 3))
    args = (1e-6, 1e9, 3e9, 9000.0, 800.0, 1.5e-3)
    for b1, b2, beta in ((0.06, 0.0, 0.0), (0.0, 1.2, 0.0), (0.0, 0.0, 1e-7)):
        s = numerical_damping.viscous_stress(dE, *args, b1, b2, beta)
        power = s[:, 0] * dE[:, 0] + s[:, 1] * dE[:, 1] + 2 * s[:, 3] * dE[:, 2]
        assert np.all(power >= 0) and power.max() > 0
        if b2 > 0:
            expanding = dE[:, 0] + dE[:, 1] > 0
            assert np.all(s[expanding] == 0) and np.all(s[~expanding, 3] == 0)


@pytest.mark.parametrize("factor, stable", [(0.98, True), (1.03, False)])
@pytest.mark.slow
def test_the_damped_stable_step_is_sharp(factor, stable):
    """ξ = β ω_max/2 = 0.3: the bound is 0.74 of 2/ω_max, and 1.03 of it is unstable although below 2/ω_max."""
    omega_max = Cover(config.load_case("default", [*COARSE, *ELASTIC])).omega_max
    beta = 0.6 / omega_max
    bound = stability.critical_step(omega_max) * numerical_damping.step_factor(0.3)
    assert 1.03 * bound < 0.8 * stability.critical_step(omega_max)
    amplitude, cv = elastic_free_vibration(factor * bound, sets=[f"solver.stiffness_damping={beta}"])
    assert cv.dt_bound == pytest.approx(bound, rel=1e-12)
    assert (amplitude < 1e-8) == stable, amplitude


@pytest.mark.slow
def test_energy_books_close_with_numerical_damping():
    """An elastic cover rolling into the nip: ECD is the numerical damping's alone, and ETOT stays within
    1e-5 of the largest energy and within 0.1 % of the dissipation (ETOT = -ECD if it were not booked)."""
    case = config.load_case("default", [*COARSE, *ELASTIC, *ROLLING, *DAMPED])
    solver = Solver(case)
    h = _history(solver, 2000)
    assert h["n_contact"].max() > 0 and h["ECD"][-1] > 0
    assert np.abs(h["ETOT"]).max() < 1e-3 * h["ECD"][-1]
    assert max(r.energies["rel_error"] for r in solver.records) < 1e-5


# ----------------------------------------------------------------------------- the warnings
def test_a_cover_with_undamped_highest_modes_warns_before_it_starts(caplog):
    """The elastic cover warns (with the remedy's keys); the paper's cover (τ = 10 µs) and a damped one do not."""
    with caplog.at_level("WARNING", logger="fenics_barring"):
        elastic = Cover(config.load_case("default", [*COARSE, *ELASTIC]))
    assert elastic.undamped and numerical_damping.remedy() in elastic.undamped
    assert [r.getMessage() for r in caplog.records if r.levelname == "WARNING"] == [elastic.undamped]
    assert numerical_damping.prony_decay_rate([], [], elastic.omega_max) == 0.0
    assert Cover(config.load_case("default", [*COARSE, *ELASTIC, *numerical_damping.RECOMMENDED])).undamped is None
    paper = config.load_case("default", COARSE).material
    # a fast term decays every high mode at about g/(2τ) (here 0.0291/20 µs = 1455 1/s)
    assert numerical_damping.prony_decay_rate(paper.g, paper.tau, elastic.omega_max) > 1455.0


def _records(etot, ecd, dt=1e-3):
    from fenics_barring.solver import Record
    return [Record(k * dt, 0.0, 150.0, -1e-4, 0.0, 5e4, 10, 0.01, 0.0,
                   {"EE": 10.0, "ECD": d, "EV": 0.0, "EKE": 5000.0, "EW": 0.0, "EPW": 0.0, "ETOT": e,
                    "rel_error": abs(e) / 5000.0}) for k, (e, d) in enumerate(zip(etot, ecd))]


def test_the_guard_names_what_the_books_show():
    from fenics_barring.runner import check_record
    elastic = config.load_case("default", [*COARSE, *ELASTIC])
    growing = np.concatenate([np.zeros(50), -np.geomspace(1e-3, 400.0, 50)])
    hist = _records(growing, np.zeros(100))
    why = check_record(hist[-1], elastic, hist)
    assert "nothing to damp it" in why and numerical_damping.remedy() in why and "ECD = 0 J" in why
    # a cover that dissipates far more than the error: not a missing damping
    paper = config.load_case("default", COARSE)
    hist = _records(growing, np.linspace(0.0, 5e4, 100))
    why = check_record(hist[-1], paper, hist)
    assert "not missing damping" in why and "safety_factor" in why
    # the same books from a cover whose highest modes are undamped (start-up check): missing damping
    assert "nothing to damp it" in check_record(hist[-1], paper, hist, undamped=True)


def test_a_step_above_the_bound_trips_the_guard_naming_the_safety_factor():
    from fenics_barring.runner import check_record
    case = config.load_case("default", [*COARSE, *ELASTIC, *ROLLING, "solver.safety_factor=1.2"])
    solver = Solver(case)
    why = None
    while why is None and solver.n < 3000:
        solver.step(record=True)
        why = check_record(solver.records[-1], case, solver.records)
    assert why is not None and "above the stable bound (solver.safety_factor = 1.2 > 1)" in why


@pytest.mark.parametrize("bad, message", [
    ("solver.bulk_viscosity=[-0.1, 0]", "solver.bulk_viscosity[0] = -0.1 must be >= 0"),
    ("solver.bulk_viscosity=[0.06]",
     "solver.bulk_viscosity = [0.06] must be a list [b1, b2] of two numbers, each >= 0"),
    ("solver.stiffness_damping=-1e-8", "solver.stiffness_damping = -1e-08 must be >= 0"),
])
def test_bad_damping_is_a_one_line_case_error(bad, message):
    with pytest.raises(config.CaseError) as err:
        config.load_case("default", [bad])
    assert str(err.value) == message


@pytest.mark.slow
def test_reference_path_restart_keeps_the_viscous_stress(tmp_path):
    """A damped reference-path run saved after 20 steps and loaded into a new solver continues bit for bit as the
    uninterrupted run: the previous viscous stress (MaterialState.visc) is part of the checkpoint."""
    from fenics_barring import checkpoint
    case = config.load_case("default", [*COARSE, *ROLLING, *DAMPED, "solver.prony_multirate=false"])
    cover = Cover(case)
    whole = Solver(case, path="reference", cover=cover)
    for _ in range(40):
        whole.step(record=True)
    first = Solver(case, path="reference", cover=cover)
    for _ in range(20):
        first.step(record=True)
    assert np.abs(first.material.visc).max() > 0.0
    path = tmp_path / "checkpoint.h5"
    checkpoint.save(path, first, {}, {})
    second = Solver(case, path="reference", cover=cover)
    checkpoint.load(path, second, checkpoint.read_meta(path))
    for _ in range(20):
        second.step(record=True)
    assert np.array_equal(second.x, whole.x) and np.array_equal(second.material.visc, whole.material.visc)
    assert second.records[-1].energies["ECD"] == whole.records[-1].energies["ECD"]
