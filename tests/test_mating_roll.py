"""The mating roll on its own support: its case table, the paths, the checkpoint, and its limits.

* ``[mating_roll]``: bad values are one-line errors naming the key; ``mating_roll.radius`` is the older
  ``geometry.lower_radius``;
* fast == reference with a sprung mating roll over 40 rolling steps (1e-10), on 1 and 2 ranks, and the
  2-rank history equals the serial one (the contact resultant summed over the ranks);
* a checkpoint written mid-run restarts bit for bit (the roll's y_l, v_l and the pending nip force);
* a very heavy mating roll converges to the fixed one, the difference falling as 1/m;
* the two nipped vertical modes of the pair match the closed-form two-degree-of-freedom frequencies of
  two masses on their supports joined by the static nip stiffness k_n (elastic cover at rest).
"""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI

from fenics_barring import checkpoint, config
from fenics_barring.config import CaseError
from fenics_barring.solver import Cover, Solver, series
from tests import mating_roll_mpi
from tests.conftest import MPI_ENV

HERE = Path(__file__).parent
QUIET = ["output.progress=false", "output.xdmf_interval=0", "output.profile_interval=0"]
SPRUNG = mating_roll_mpi.SPRUNG


# ----------------------------------------------------------------------------- the case table
@pytest.mark.parametrize("sets, message", [
    (["mating_roll.support=floating"], 'mating_roll.support = "floating" must be one of "fixed", "spring"'),
    (["mating_roll.support=spring", "mating_roll.stiffness=1e8"],
     'mating_roll.support = "spring" needs mating_roll.mass (> 0)'),
    (["mating_roll.support=spring", "mating_roll.mass=500"],
     'mating_roll.support = "spring" needs mating_roll.stiffness (> 0)'),
    (["mating_roll.support=spring", "mating_roll.mass=-1", "mating_roll.stiffness=1e8"],
     "mating_roll.mass = -1.0 must be > 0"),
    ([*SPRUNG[:3], "mating_roll.damping=-5"], "mating_roll.damping = -5.0 must be >= 0"),
    (["mating_roll.mass=500"], 'mating_roll.mass = 500.0 needs mating_roll.support = "spring" '
                               "(a fixed mating roll has no mass or support)"),
    (["mating_roll.speed_ratio=0"], "mating_roll.speed_ratio = 0.0 must be > 0"),
    (["mating_roll.radius=-0.4"], "mating_roll.radius = -0.4 must be > 0"),
    (["mating_roll.radius=0.3", "geometry.lower_radius=0.5"],
     "mating_roll.radius = 0.3 and geometry.lower_radius = 0.5 differ: give the mating roll's radius once"),
    (["mating_roll.stifness=1"], "unknown key 'mating_roll.stifness' in override 'mating_roll.stifness=1' "
                                 "(did you mean 'mating_roll.stiffness'?)"),
])
def test_bad_mating_roll_values_are_one_line_errors(sets, message):
    with pytest.raises(CaseError) as err:
        config.load_case("default", sets)
    assert str(err.value) == message


def test_mating_roll_radius_is_the_older_lower_radius_key():
    """``mating_roll.radius`` sets the radius the model reads; older files' ``geometry.lower_radius`` still
    does; a fixed mating roll of the default radius writes no ``mating_roll`` table (older data compare equal)."""
    assert config.load_case("default", ["mating_roll.radius=0.3"]).geometry.lower_radius == 0.3
    assert config.load_case("default", ["geometry.lower_radius=0.3"]).geometry.lower_radius == 0.3
    case = config.load_case("default")
    assert "mating_roll" not in case.to_dict() and case.mating_per_width() is None
    sprung = config.load_case("default", SPRUNG)
    W = sprung.geometry.width
    assert sprung.mating_per_width() == (800.0 / W, 4e8 / W, 2e3 / W)
    assert config.case_from_dict(sprung.to_dict()) == sprung


# ----------------------------------------------------------------------------- the two paths
def check_paths_agree(result: dict) -> None:
    ref, fast = result["history"]["reference"], result["history"]["fast"]
    assert result["warm_y_l"] < -1e-8, "the mating roll must have moved into the nip"
    assert max(np.abs(np.diff(ref["y_l"]))) > 0, "the mating roll must move during the compared steps"
    energy = max(np.abs(ref[key]).max() for key in ("EE", "EKE"))   # the books' scale (J)
    for key in ("y", "y_l", "contact_force", "EE", "EKE", "EV", "EPW"):
        x, y = np.array(fast[key]), np.array(ref[key])
        scale = energy if key.startswith("E") else np.abs(y).max()
        assert np.abs(x - y).max() <= 1e-10 * scale, key
    assert result["displacement_rel"] <= 1e-10


@pytest.fixture(scope="module")
def serial():
    return mating_roll_mpi.compare(MPI.COMM_SELF)


def test_fast_equals_reference_with_a_sprung_mating_roll(serial):
    check_paths_agree(serial)


@pytest.mark.mpi
@pytest.mark.slow
def test_fast_equals_reference_with_a_sprung_mating_roll_on_two_ranks(serial):
    """On 2 ranks the paths agree as in serial, and the mating roll's history equals the serial one: the
    reaction on it is the contact resultant summed over the ranks."""
    # the script imports the package of this checkout (its own directory, not the repository's, is on sys.path)
    path = os.pathsep.join(p for p in (str(HERE.parent), os.environ.get("PYTHONPATH")) if p)
    proc = subprocess.run(["mpirun", "-n", "2", sys.executable, str(HERE / "mating_roll_mpi.py")], capture_output=True,
                          text=True, timeout=600, env={**os.environ, **MPI_ENV, "PYTHONPATH": path})
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["ranks"] == 2
    check_paths_agree(result)
    two, one = np.array(result["history"]["fast"]["y_l"]), np.array(serial["history"]["fast"]["y_l"])
    np.testing.assert_allclose(two, one, rtol=1e-10, atol=0)


# ----------------------------------------------------------------------------- checkpoint
def test_checkpoint_with_a_sprung_mating_roll_restarts_bit_for_bit(tmp_path):
    """Run 600 steps; a checkpoint at step 300 restored into a new solver gives the same state bit for bit. The
    books close with the moving roll (its kinetic, spring and dashpot energy and the reaction's work booked)."""
    case = config.load_case("default", [*QUIET, "load.ramp_time=0.0", "output.interval=1e-4", *SPRUNG])
    cover = Cover(case, MPI.COMM_SELF)
    a = Solver(case, MPI.COMM_SELF, cover=cover)
    for _ in range(300):
        a.step(record=a.n % 50 == 0)
    path = tmp_path / "checkpoint.h5"
    checkpoint.save(path, a, series(a.records), {})
    for _ in range(300):
        a.step(record=a.n % 50 == 0)
    b = Solver(case, MPI.COMM_SELF, cover=cover)
    b.records = []
    checkpoint.load(path, b, checkpoint.read_meta(path))
    assert b.mating.y != 0.0 and b.nip_force != 0.0
    for _ in range(300):
        b.step(record=b.n % 50 == 0)
    assert (b.mating.y, b.mating.v, b.nip_force, b.y, b.ydot) == (a.mating.y, a.mating.v, a.nip_force, a.y, a.ydot)
    np.testing.assert_array_equal(b.x, a.x)
    assert b.records[-1].energies == a.records[-1].energies
    e = a.records[-1].energies
    assert e["EV"] > 1e3 * abs(e["ETOT"]) and max(r.energies["rel_error"] for r in a.records) < 1e-8


# ----------------------------------------------------------------------------- limits
def core_history(sets, end_time=0.01):
    """The core's displacement every 1e-4 s (m) and the mating roll's last displacement (m)."""
    case = config.load_case("default", [*QUIET, "load.ramp_time=0.002", "output.interval=1e-4", *sets])
    s = Solver(case, MPI.COMM_SELF)
    s.run(end_time)
    return np.array([r.y for r in s.records]), (s.mating.y if s.mating is not None else 0.0)


@pytest.mark.slow
def test_a_heavy_mating_roll_converges_to_the_fixed_one():
    """A mating roll of 1e6 x the upper roll's mass (572 kg) on the upper roll's support moves by less than
    F t²/(2 m) ≈ 4e-9 m in 10 ms (its spring's period is 20 s): the core's history is the fixed roll's to
    1e-4 of its amplitude (~70 µm), and a 1e3 x lighter one is 1e3 x further away (the difference falls as 1/m)."""
    fixed, _ = core_history([])
    diffs = []
    for factor in (1e3, 1e6):
        y, y_l = core_history(["mating_roll.support=spring", f"mating_roll.mass={572.0 * factor}",
                               "mating_roll.stiffness=51.8e6", "mating_roll.damping=84"])
        assert 0 > y_l > -50e3 * 0.01**2 / (572.0 * factor)   # within the free-mass bound F t²/(2m)
        diffs.append(np.abs(y - fixed).max() / np.abs(fixed).max())
    assert diffs[1] < 1e-4
    assert diffs[0] / diffs[1] == pytest.approx(1e3, rel=0.1)


def two_dof_frequencies(m_u, k_u, m_l, k_l, k_n):
    """The two vertical eigenfrequencies (Hz) of masses m_u, m_l (kg) on springs k_u, k_l (N/m) to the lab,
    joined by the nip spring k_n (N/m): ω² of det(K - ω² M) = 0."""
    a, b, c = m_u * m_l, -(m_u * (k_l + k_n) + m_l * (k_u + k_n)), (k_u + k_n) * (k_l + k_n) - k_n**2
    disc = math.sqrt(b * b - 4 * a * c)
    return tuple(math.sqrt(w2) / (2 * math.pi) for w2 in ((-b - disc) / (2 * a), (-b + disc) / (2 * a)))


def fft_peaks(t, y, count=2, fmin=50.0):
    """The ``count`` largest spectral peaks (Hz) of y(t): Hann window, zero-padded x64, parabolic refinement."""
    y = (y - y.mean()) * np.hanning(y.size)
    n = 64 * y.size
    spec = np.abs(np.fft.rfft(y, n))
    f = np.fft.rfftfreq(n, t[1] - t[0])
    peaks = [i for i in range(1, spec.size - 1) if spec[i] > spec[i - 1] and spec[i] >= spec[i + 1] and f[i] > fmin]
    peaks = sorted(sorted(peaks, key=lambda i: -spec[i])[:count])
    out = []
    for i in peaks:
        a, b, c = np.log(spec[i - 1:i + 2])
        out.append(f[i] + 0.5 * (a - c) / (a - 2 * b + c) * (f[1] - f[0]))
    return out


@pytest.mark.slow
def test_two_nipped_modes_of_the_pair_match_the_two_degree_of_freedom_frequencies():
    """Elastic cover at rest (linear strain), 50 kN in 20 ms (a slow ramp: small oscillations about the static
    state, where the nip is linear), the core kicked at 21 ms, the mating roll (400 kg on 1.2e9 N/m): the FFT
    peaks of the core's and the roll's free response over [22, 65] ms are the closed-form two-mass frequencies
    within 1 %. The closed form's k_n is the static solve's (:class:`fenics_barring.nip.
    StaticCover`, the explicit model's own nip at θ = 0) tangent at the nip force the pair carries statically,
    F_c + k_u (δ + F_c/k_l) = F; m_u its modal mass (core and cover)."""
    from scipy.optimize import brentq

    from fenics_barring import nip
    m_l, k_l = 400.0, 1.2e9
    sets = [*QUIET, "material.g=[]", "material.k=[]", "material.tau=[]", "imperfection.cover_harmonics=[]",
            "solver.kinematics=linear", "rotation.schedule=constant", "rotation.omega=0.0", "load.ramp_time=0.02",
            "load.kick_impulse=1.5", "load.kick_time=0.021", "output.interval=2e-5", "mating_roll.support=spring",
            f"mating_roll.mass={m_l}", f"mating_roll.stiffness={k_l}"]
    case = config.load_case("default", sets)
    p0 = nip.StaticCover(case).placement(0.0)
    F, k_u = case.load.force, case.core.stiffness
    delta = brentq(lambda d: p0.contact_force(d) + k_u * (d + p0.contact_force(d) / k_l) - F, 0.0, 1e-3, xtol=1e-14)
    assert p0.deflection(F) == pytest.approx(delta, rel=1e-9)  # the static solve's own load of the pair
    h = 0.02 * delta
    k_n = (p0.contact_force(delta + h) - p0.contact_force(delta - h)) / (2 * h)
    expected = two_dof_frequencies(p0.modal_mass(delta), k_u, m_l, k_l, k_n)
    assert expected[1] - expected[0] > 100.0              # two separate peaks in a 43 ms window
    s = Solver(case, MPI.COMM_SELF)
    t, y_u, y_l = [], [], []
    every = s.output_every()
    while s.t < 0.065:
        if s.n % every == 0:
            t.append(s.t)
            y_u.append(s.y)
            y_l.append(s.mating.y)
        s.step()
    t, y_u, y_l = map(np.array, (t, y_u, y_l))
    sel = t >= 0.022
    # the static state: the mating roll carries the nip force on its spring
    assert -y_l[sel].mean() == pytest.approx(p0.contact_force(delta) / k_l, rel=0.01)
    for y in (y_u, y_l):
        measured = fft_peaks(t[sel], y[sel])
        np.testing.assert_allclose(measured, expected, rtol=0.01)


# ----------------------------------------------------------------------------- the predictor for the pair
def companion_roots(masses, dampers, springs, k_n):
    """The rates s (1/s, Im s > 0) of two masses on dashpots and springs to the lab joined by k_n: the eigenvalues
    of the first-order form [[0, I], [-M⁻¹K, -M⁻¹C]] (an independent linear-algebra solution)."""
    M, C = np.diag(masses), np.diag(dampers)
    K = np.array([[springs[0] + k_n, -k_n], [-k_n, springs[1] + k_n]])
    Mi = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Mi @ K, -Mi @ C]])
    ev = np.linalg.eigvals(A)
    ev = ev[ev.imag > 0]
    return ev[np.argsort(ev.imag)]


@pytest.mark.parametrize("kind", ["fe", "sketch"])
def test_pair_roots_of_an_elastic_nip_are_the_damped_two_mass_modes(kind):
    """No memory (an elastic cover): the predictor's roots of the pair are the two damped modes of the two
    masses on their supports joined by k_n, each named for the body that carries more of its kinetic energy."""
    from fenics_barring.predict import DelayModel
    model = DelayModel(mass=572.0, damping=84.0, spring=51.8e6, k_n=9.7e8, kind=kind, mating=(400.0, 2e3, 1.2e9),
                       rho_fixed=0.0 if kind == "sketch" else None)
    roots = sorted(model.roots(146.1, n_max=30), key=lambda r: r.s.imag)
    expected = companion_roots([572.0, 400.0], [84.0, 2e3], [51.8e6, 1.2e9], 9.7e8)
    assert len([r for r in roots if r.origin in ("core", "mating")]) == 2
    pair = np.array([r.s for r in roots if r.origin in ("core", "mating")])
    np.testing.assert_allclose(pair, expected, rtol=1e-9)
    assert {r.origin for r in roots if r.origin in ("core", "mating")} == {"core", "mating"}
    assert model.natural_frequency == pytest.approx(max(expected.imag) / (2 * math.pi), rel=1e-3)


def test_pair_with_a_heavy_mating_roll_is_the_roll_on_a_fixed_one():
    """With the cover's memory (a synthetic kernel), a mating roll 1e6 and 1e9 x the upper roll's mass, spring and
    dashpot (its own mode is the upper support's, 48 Hz, far from the nipped one) leaves the roll's roots, core and
    memory, in every band as on a fixed one, the difference falling with the mass."""
    from tests.test_predict import synthetic_model
    single = synthetic_model()
    ref = {(r.origin, r.polygon): r.s for r in single.roots(146.1, n_max=12)}
    diffs = []
    for factor in (1e6, 1e9):
        pair = synthetic_model()
        pair.mating = (572.0 * factor, 84.0 * factor, 51.8e6 * factor)
        got = {(r.origin, r.polygon): r.s for r in pair.roots(146.1, n_max=12) if r.origin != "mating"}
        assert set(got) == set(ref)
        diffs.append(max(abs(got[key] - ref[key]) for key in ref))
    assert diffs[1] < 1e-5
    assert diffs[0] / diffs[1] == pytest.approx(1e3, rel=0.01)


def test_the_mating_rolls_eccentricity_turns_at_its_own_speed():
    """With the speed ratio s the eccentricity vector turns at s ω R_u/R_l: the centre, the nip interference and
    its harmonic all follow θ_l = φ_l − s θ R_u/R_l."""
    from fenics_barring import imperfections as imp
    R, RL, e, phase, ratio = 0.21, 0.35, 1e-6, 0.3, 1.1
    ecc = config.Imperfection(lower_eccentricity=e, lower_phase=phase)
    theta = np.linspace(0.0, 20.0, 50)
    angle = phase - ratio * theta * R / RL
    cx, cy = imp.lower_centre(theta, ecc, R, RL, speed_ratio=ratio)
    np.testing.assert_allclose(cx, e * np.cos(angle), rtol=0, atol=1e-18)
    np.testing.assert_allclose(cy + (R + RL), e * np.sin(angle), rtol=0, atol=1e-15)
    np.testing.assert_allclose(imp.nip_interference(theta, ecc, R, RL, speed_ratio=ratio), e * np.sin(angle),
                               rtol=0, atol=1e-18)
    [(nu, D)] = imp.interference_harmonics(ecc, R, RL, speed_ratio=ratio)
    assert nu == pytest.approx(ratio * R / RL, rel=1e-15)
    np.testing.assert_allclose((D * np.exp(1j * nu * theta)).real, e * np.sin(angle), rtol=0, atol=1e-18)


def test_pair_modes_are_named_by_their_kinetic_energy_share():
    """A heavy mating roll (2000 kg on 3.16e9 N/m, its own mode 200 Hz) under the 572-kg roll: the upper roll has
    the larger amplitude in both modes (Y_l/Y_u = (k_u + k_n − ω² M)/k_n, the first row of (K − ω² M) Y = 0), so
    the names go by kinetic-energy share M Y_u²/(M Y_u² + m_l Y_l²), which adds up to 1 over the two modes: one
    "core", one "mating", at the closed-form two-mass frequencies."""
    from fenics_barring.predict import DelayModel
    M, k_u, k_n, m_l, k_l = 572.0, 51.8e6, 9.6e8, 2000.0, 3.158e9
    model = DelayModel(mass=M, damping=84.0, spring=k_u, k_n=k_n, kind="sketch", mating=(m_l, 200.0, k_l),
                       rho_fixed=0.0)
    expected = two_dof_frequencies(M, k_u, m_l, k_l, k_n)
    ratios = [(k_u + k_n - M * (2 * math.pi * f) ** 2) / k_n for f in expected]
    assert all(abs(r) < 1 for r in ratios)                      # the upper roll moves more in both
    shares = [M / (M + m_l * r * r) for r in ratios]
    np.testing.assert_allclose(model.upper_share(), shares, rtol=1e-12)
    assert sum(model.upper_share()) == pytest.approx(1.0, rel=1e-12)
    modes = model.pair_modes()
    np.testing.assert_allclose([s.imag / (2 * math.pi) for s, _ in modes], expected, rtol=1e-12)
    assert [label for _, label in modes] == ["core" if x > 0.5 else "mating" for x in shares] == ["core", "mating"]
