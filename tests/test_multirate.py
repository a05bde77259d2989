"""Multi-rate Prony update (docs/model.md, "Material", "Checks" V2): the slow terms updated every m_i steps.

Stated tolerances (measured values in docs/performance.md), against the every-step update (on the homogeneous
block: the reference path, an independent implementation; rolling: the fast path's every-step update):

* linear strain history: the slow terms' internal variables equal the every-step ones to
  round-off at the updates (the update is exact for strain linear over its interval);
* a homogeneous block under a ramp with 1.5 kHz, 2 kHz and 23 Hz strain oscillations at the
  paper mesh's step, 11 ms: stress within 1e-3 of the largest stress at every step,
  dissipated energy (booked exactly: the work done less the free energy) within 3e-3
  (measured 3.0e-4 and 1.9e-3: the held stress lags, so the multi-rate update dissipates more);
* a rolling run on the coarse mesh: energy error below 1e-3 (as without multi-rate), core
  displacement history within 1e-3 of the every-step run's largest displacement.
"""

import numpy as np
import pytest
from dolfinx import mesh
from mpi4py import MPI

from fenics_barring import config, material
from fenics_barring.solver import Cover, FastForce, MaterialState, ReferenceForce, Solver, series
from fenics_barring.solver.force_paths import held_growth
from tests.blocks import cover_of
from tests.test_material import PAPER_TAU

DT = 5.486e-7  # the paper mesh's step (0.9 x 2/ω_max)


@pytest.fixture(scope="module")
def block():
    """A 1 mm square of 8 triangles (serial): homogeneous strain states."""
    msh = mesh.create_rectangle(MPI.COMM_SELF, [np.array([0.0, 0.0]), np.array([1e-3, 1e-3])], [2, 2])
    return cover_of(msh, dt=DT)


def drive(block, strain_of_t, steps, multirate, dt=DT):
    """Impose the homogeneous strain history; return stresses (steps, 4), total dissipation, h after each step and
    the force: the fast path's multi-rate update, or (``multirate`` False) the reference path's every-step one."""
    force = FastForce(block, multirate=True) if multirate else ReferenceForce(block)
    state = MaterialState.zeros(block.spaces.n_cells, block.prony)
    sig, hs, diss = [], [], 0.0
    for n in range(steps):
        A = strain_of_t(n * dt)
        _, d = force((block.X @ A.T).ravel(), state, dt if n else 0.0)
        diss += d
        dev, phi = material.split(state.eps)
        sig.append(material.stress(dev, phi, state.h, state.v, block.prony)[0].copy())
        hs.append(state.h[0].copy())
    return np.array(sig), diss, np.array(hs), force


def test_intervals_follow_the_stated_rule(block):
    ff = FastForce(block, multirate=True)
    mg, mk = ff.intervals(DT)
    np.testing.assert_array_equal(mg, [1, 2, 16, 64, 64, 64, 64, 64, 64, 64])
    np.testing.assert_array_equal(mg, mk)
    for m, tau in zip(mg, PAPER_TAU):
        assert m & (m - 1) == 0 and m <= ff.MAX_INTERVAL
        if m >= ff.MIN_INTERVAL:  # slow terms: the largest such power of 2
            assert m * DT <= tau / ff.RATE_FACTOR
            assert 2 * m > ff.MAX_INTERVAL or 2 * m * DT > tau / ff.RATE_FACTOR
        elif m > 1:  # the short-interval group
            assert m * DT <= tau / ff.SHORT_RATE_FACTOR and 2 * m * DT > tau / ff.RATE_FACTOR
    assert ff.m1 == 2 and list(ff.slow_g) == list(range(2, 10)) and list(ff.held_g) == list(range(1, 10))
    assert (FastForce(block, multirate=False).intervals(DT)[0] == 1).all()


def test_linear_strain_gives_the_every_step_internal_variables(block):
    """The multi-rate updates are exact for strain linear in time: at each update a term's h
    equals the every-step h at the same time, to round-off."""
    rate = np.array([[2.0, 0.7], [0.7, -1.1]])  # 1/s
    steps = 2 * 64 + 2
    _, _, h_every, _ = drive(block, lambda t: rate * t, steps, multirate=False)
    _, _, h_multi, ff = drive(block, lambda t: rate * t, steps, multirate=True)
    tol = dict(rtol=1e-12, atol=1e-12 * np.abs(h_every).max())
    np.testing.assert_allclose(h_multi[:, 0], h_every[:, 0], rtol=1e-13, atol=0)  # every-step term
    for k in (8, 16, 64, 128):  # the short-interval term (m = 8) is advanced in calls k = 8 j, to step k
        np.testing.assert_allclose(h_multi[k][1], h_every[k][1], **tol)
    slow = ff.slow_g
    for k in (65, 129):  # call k = 64 j + 1 advances the slow terms (m = 16, 64) to step 64 j
        np.testing.assert_allclose(h_multi[k][slow], h_every[k - 1][slow], **tol)
    assert np.abs(h_multi[66][slow] - h_every[66][slow]).max() > 1e-3 * np.abs(h_every[66][slow]).max()


def rolling_strain(t):
    ramp = min(t / 2e-3, 1.0)
    exx = 1e-3 * ramp + 2e-4 * np.sin(2 * np.pi * 2000 * t)
    eyy = -5e-4 * ramp + 1e-4 * np.sin(2 * np.pi * 23.25 * t + 0.3)
    gxy = 3e-4 * np.sin(2 * np.pi * 1500 * t) + 1e-4 * ramp
    return np.array([[exx, 0.5 * gxy], [0.5 * gxy, eyy]])


@pytest.mark.slow
def test_stress_and_dissipation_errors_are_within_the_stated_bounds(block):
    steps = 20000
    sig_e, diss_e, _, _ = drive(block, rolling_strain, steps, multirate=False)
    sig_m, diss_m, _, _ = drive(block, rolling_strain, steps, multirate=True)
    err = np.abs(sig_m - sig_e).max() / np.abs(sig_e).max()
    assert 1e-7 < err < 1e-3, err
    assert diss_m == pytest.approx(diss_e, rel=3e-3)


def test_the_time_step_must_stay_constant(block):
    ff = FastForce(block, multirate=True)
    state = MaterialState.zeros(block.spaces.n_cells, block.prony)
    u = np.zeros(2 * block.spaces.n_local)
    ff(u, state, DT)
    with pytest.raises(ValueError, match="constant time step"):
        ff(u, state, 2 * DT)


@pytest.mark.slow
def test_rolling_run_energy_error_and_history():
    """Coarse mesh, load and speed ramped in 5 ms, 10 ms of rolling contact, all 10 terms."""
    base = ["mesh.preset=coarse", "end_time=0.01", "load.ramp_time=0.005", "rotation.times=[0.0, 0.005]",
            "output.interval=5e-5", "output.progress=false"]
    cover = None
    runs = {}
    for flag in ("false", "true"):
        case = config.load_case("default", [*base, f"solver.prony_multirate={flag}"])
        cover = cover or Cover(case)
        solver = Solver(case, cover=cover)
        solver.run(case.end_time)
        runs[flag] = series(solver.records)
    every, multi = runs["false"], runs["true"]
    for cols in (every, multi):
        assert cols["rel_error"][1:].max() < 1e-3
        assert cols["n_contact"].max() > 0
    y_scale = np.abs(every["y"]).max()
    assert np.abs(multi["y"] - every["y"]).max() < 1e-3 * y_scale
    assert multi["ECD"][-1] == pytest.approx(every["ECD"][-1], rel=1e-2)


def test_held_growth_is_the_aliasing_band_of_the_short_interval():
    """One held term (no every-step term): a mode with ωΔt below 2 sin(π/(2 m1)) (phase per step below π/m1) is
    damped, one just above it is aliased to a slow oscillation and grows, at about g/τ per step (linear in g)."""
    g, tau = np.array([0.5]), np.array([133.0])
    for m1 in (2, 4):
        edge = 2.0 * np.sin(np.pi / (2 * m1))
        below = np.linspace(0.05, edge - 0.02, 40)
        assert held_growth(g, tau, np.array([m1]), m1, below) < 0.0
        grow = held_growth(g, tau, np.array([m1]), m1, [edge + 0.05])
        assert grow > 0.0
        half = held_growth(0.5 * g, tau, np.array([m1]), m1, [edge + 0.05])
        assert half == pytest.approx(0.5 * grow, rel=0.05)
        assert 0.1 * g[0] / tau[0] < held_growth(g, tau, np.array([m1]), m1) < 2.0 * g[0] / tau[0]


def test_heavy_short_interval_term_is_advanced_every_step(block):
    """g = k = 0.5 at τ = 133 Δt would be the short group at m1 = 2 (unstable: held_growth > 0): it is advanced
    every step; the paper cover's light short term keeps m1 = 2 (test_intervals_follow_the_stated_rule)."""
    sls = material.Prony(G0=block.prony.G0, K0=block.prony.K0, g=np.array([0.5]), tau_g=np.array([133 * DT]),
                         k=np.array([0.5]), tau_k=np.array([133 * DT]))
    assert held_growth(sls.g, sls.tau_g / DT, np.array([2]), 2) > 0.0
    ff = FastForce(cover_of(block.spaces.V.mesh, prony=sls, dt=DT), multirate=True)
    assert ff.m1 == 0 and list(ff.intervals(DT)[0]) == [1]


@pytest.mark.slow
def test_heavy_sls_cover_free_vibration_stays_bounded():
    """The smallest unstable setup before the fix: the coarse mesh's free vibration from a 1 nm random start with
    one term g = k = 0.5 at τ = 133 Δt, multi-rate on. Held at m1 = 2 its highest modes grew at 1.1e-3 per
    step (a factor ~ 1e3 in 6000 steps, NaN by 9000); advanced every step they decay at 1.9e-3 per step."""
    sets = ["mesh.preset=coarse", "material.g=[0.5]", "material.k=[0.5]"]
    dt = Cover(config.load_case("default", [*sets, "material.tau=[1.0]"])).dt
    cv = Cover(config.load_case("default", [*sets, f"material.tau=[{133 * dt}]"]))
    force = FastForce(cv, multirate=True)
    state = MaterialState.zeros(cv.n_cells, cv.prony)
    u = np.random.default_rng(11).normal(scale=1e-9, size=(cv.spaces.n_local, 2))
    u[cv.tied] = 0.0
    start = np.abs(u).max()
    v, m = np.zeros_like(u), cv.mass[:, None]
    for _ in range(6000):
        f, _ = force(u.ravel(), state, cv.dt)
        v -= cv.dt * f.reshape(-1, 2) / m
        v[cv.tied] = 0.0
        u += cv.dt * v
    assert np.abs(u).max() < start
