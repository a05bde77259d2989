"""Two covered rolls in the explicit model: the mating roll's own cover on its core, the balanced node-to-segment
contact of the two surfaces (fenics_barring.surface_contact and its compiled twin), the static nip and the
vertical modes of two identical covers against independent values, the energy books with the contact work,
partition invariance (1 vs 2 ranks, the two surfaces' nip regions on different ranks), and the one-line
refusal of an eccentric covered mating roll.

The pair: two identical rolls, R = 0.1 m with a 5 mm cover (the coarse 64-sector mesh, 1216 nodes each),
10 kg each on the same support (k = 2e8 N/m, c = 100 N s/m), so that the two rolls differ only in the load,
which acts on the upper core. With identical rolls on identical supports a swap of "upper" and "mating" is the
same case: what a swap could change is which surface the contact treats as the master, and the tests check
that the nip seen from either surface is the same, and that the two rolls' motions are the closed-form
two-mass modes."""

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mpi4py import MPI

from fenics_barring import config, energy, kernels, nip, surface_contact
from fenics_barring.config import CaseError
from fenics_barring.solver import Cover, MaterialState, Solver
from tests import two_covers_mpi
from tests.conftest import MPI_ENV
from tests.test_mating_roll import fft_peaks

QUIET = ["output.progress=false", "output.xdmf_interval=0", "output.profile_interval=0",
         "imperfection.cover_harmonics=[]"]
MASS, SPRING = 10.0, 2e8
ROLL = ["geometry.outer_radius=0.1", "geometry.thickness=0.005", f"core.total_mass={MASS}", f"core.stiffness={SPRING}",
        "core.damping=100", "mesh.preset=coarse", "mesh.sectors=64"]
MATE = ["mating_roll.radius=0.1", "mating_roll.inner_radius=0.095", "mating_roll.support=spring",
        f"mating_roll.mass={MASS}", f"mating_roll.stiffness={SPRING}", "mating_roll.damping=100",
        "mating_roll.mesh.preset=coarse", "mating_roll.mesh.sectors=64"]
ELASTIC = ["material.g=[]", "material.k=[]", "material.tau=[]", "solver.kinematics=linear",
           "solver.stiffness_damping=5e-8"]
ELASTIC_MATE = ["mating_roll.material.g=[]", "mating_roll.material.k=[]", "mating_roll.material.tau=[]"]
#: the load: 144 kN puts the static nip at 3 nodes in contact on each surface, in the middle of the 3-node range
#: of the static solve (2 x 40 ... 2 x 115 µm of approach), where the nip force is linear in the approach
LOAD = 144e3
R = 0.1


def surface_ring(X, is_outer):
    """A serial cover's outer nodes in the order of their angle (counter-clockwise)."""
    nodes = np.flatnonzero(is_outer)
    return nodes[np.argsort(np.arctan2(X[nodes, 1], X[nodes, 0]), kind="stable")].astype(np.int64)


@pytest.fixture(scope="module")
def covers():
    case = config.load_case("default", [*QUIET, *ROLL, *MATE])
    upper, lower = Cover(case, MPI.COMM_SELF), Cover(case, MPI.COMM_SELF, mating=True)
    rings = [surface_ring(c.X, c.is_outer) for c in (upper, lower)]
    return upper, lower, rings


def corrections(covers, shift, overlap):
    """Both implementations' corrections with the mating roll's centre at (shift, -2R + overlap) (m)."""
    upper, lower, (ru, rl) = covers
    c = np.array([shift, -2 * R + overlap])
    xu, xl = upper.X.copy(), lower.X + c
    margin = 4.4e-3
    ref = surface_contact.balanced_correction(xu, upper.mass, ru, np.zeros(2), R, xl, lower.mass, rl, c, R, margin)
    bufs = (np.zeros_like(xu), np.zeros_like(xl), *(np.zeros(r.size, dtype=np.int64) for r in (ru, rl, ru, rl)))
    nu, nl, depth = kernels.balanced_correction(xu, upper.mass, ru, 0.0, 0.0, R, xl, lower.mass, rl, c[0], c[1], R,
                                                margin, surface_contact.BALANCE, *bufs)
    return xu, xl, ref, (bufs[0], bufs[1], bufs[4][:nu], bufs[5][:nl], depth)


@pytest.mark.parametrize("shift", [0.0, 0.7e-3])
def test_the_compiled_nip_is_the_readable_one_and_conserves_momentum(covers, shift):
    """Overlapping surfaces, node on node (shift 0) and staggered (0.7 mm, a third of a node spacing): the
    compiled correction is the numpy one to round-off, the two covers' momentum changes Σ m Δx cancel to
    round-off (the pair's forces are equal and opposite), and node on node one correction closes a 20 µm
    overlap to 1e-6 of it (the mesh places its nodes to ~1e-13 m); staggered, it leaves less than 5 % of it
    (the halves of the balanced passes)."""
    upper, lower, rings = covers
    overlap = 20e-6
    xu, xl, ref, fast = corrections(covers, shift, overlap)
    scale = np.abs(ref[0]).max()
    assert scale > 1e-6
    for a, b in zip(ref[:2], fast[:2]):
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-12 * scale)
    assert sorted(ref[2]) == sorted(fast[2]) and sorted(ref[3]) == sorted(fast[3]) and ref[2].size > 0
    assert fast[4] == pytest.approx(ref[4], rel=1e-12) and ref[4] > 0.5 * overlap
    du, dl = ref[:2]
    p = (upper.mass[:, None] * du).sum(0) + (lower.mass[:, None] * dl).sum(0)
    assert np.abs(p).max() <= 1e-12 * (upper.mass @ np.abs(du)).sum()
    (ru, rl) = rings
    after = surface_contact.balanced_correction(xu + du, upper.mass, ru, np.zeros(2), R, xl + dl, lower.mass, rl,
                                                np.array([shift, -2 * R + overlap]), R, 4.4e-3)[4]
    assert after < (1e-6 if shift == 0.0 else 0.05) * ref[4]


def test_two_covered_rolls_refuse_an_eccentric_mating_roll():
    """(Their checkpoints, restarts and fields: tests/test_two_covers_run.py.)"""
    eccentric = config.load_case("default", [*QUIET, *ROLL, *MATE, "imperfection.lower_eccentricity=1e-6"])
    with pytest.raises(CaseError) as err:
        Solver(eccentric, MPI.COMM_SELF)
    assert str(err.value) == ("imperfection.lower_eccentricity = 1e-06 needs a rigid mating roll (a covered one is "
                              "round: leave mating_roll.inner_radius unset or the eccentricity 0)")


@pytest.mark.slow
def test_two_identical_covers_nip_as_each_against_a_flat_and_vibrate_as_two_masses():
    """Elastic covers at rest (linear strain), 144 kN in 5 ms, the upper core kicked at 5.5 ms, 14 ms.

    Independent values, from the static solve of ONE cover against a rigid flat (:class:`fenics_barring.nip.
    StaticCover` with a 1000 m mating radius, node on the nip centre as in the explicit model at rest): two
    identical frictionless covers meet on their plane of symmetry, so each is one cover pressed on a flat, and
    at the nip force F_c the pair's approach is twice the flat's, 2 δ_f(F_c) (within 0.5 %). The two cores'
    motion: their sum moves on the supports alone (the nip's forces cancel), √(k/M)/2π with M the roll's whole
    mass; their difference on the supports and the nip, √((k + k_f)/m_f)/2π with k_f = dF_c/dδ_f the flat's
    tangent stiffness and m_f its modal mass (core and cover; within 0.5 %). The nip seen from each surface:
    the same nodes in contact, the same half-width (1e-6 relative) and equal and opposite forces."""
    from scipy.optimize import brentq

    sets = [*QUIET, *ROLL, *MATE, *ELASTIC, *ELASTIC_MATE, "rotation.schedule=constant", "rotation.omega=0.0",
            "load.ramp_time=0.005", f"load.force={LOAD}", "load.kick_impulse=0.3", "load.kick_time=0.0055",
            "output.interval=1e-5"]
    s = Solver(config.load_case("default", sets), MPI.COMM_SELF)
    assert s.pair.cover.stats["nodes"] == s.cover.stats["nodes"]
    t, y_u, y_l, sides = [], [], [], []
    every = s.output_every()
    while s.t < 0.014:
        s.step()
        if s.n % every == 0:
            t.append(s.t)
            y_u.append(s.y)
            y_l.append(s.pair.y)
            sides.append(s.nip_sides)
    t, y_u, y_l = map(np.array, (t, y_u, y_l))
    sel = t > 0.006
    upper, lower = sides[-1]
    assert upper[0] == lower[0] == 3
    assert lower[1] == pytest.approx(upper[1], rel=1e-6) and upper[1] > 0
    assert lower[2] == pytest.approx(-upper[2], rel=1e-12)
    f_c = -SPRING * y_l[sel].mean()              # the mating roll carries the nip force on its spring
    flat = nip.StaticCover(config.load_case("default", [*QUIET, *ROLL, *ELASTIC, "mating_roll.radius=1000"]))
    p = flat.placement(0.0)
    d_f = brentq(lambda d: p.contact_force(d) - f_c, 0.0, 1e-3, xtol=1e-14)
    assert 40e-6 < d_f < 115e-6                  # inside the static solve's 3-node range
    assert (y_l - y_u)[sel].mean() == pytest.approx(2 * d_f, rel=5e-3)
    h = 0.02 * d_f
    k_f = (p.contact_force(d_f + h) - p.contact_force(d_f - h)) / (2 * h)
    f_sum = math.sqrt(SPRING / MASS) / (2 * math.pi)
    f_diff = math.sqrt((SPRING + k_f) / p.modal_mass(d_f)) / (2 * math.pi)
    assert fft_peaks(t[sel], (y_u + y_l)[sel], count=1)[0] == pytest.approx(f_sum, rel=5e-3)
    assert fft_peaks(t[sel], (y_u - y_l)[sel], count=1)[0] == pytest.approx(f_diff, rel=5e-3)


def copy_state(src: Solver, dst: Solver) -> None:
    """Make ``dst`` continue exactly from ``src``'s state, the mating roll's cover and core included."""
    dst.x[:], dst.v[:] = src.x, src.v
    dst.y, dst.ydot, dst.n, dst.theta_prev = src.y, src.ydot, src.n, src.theta_prev
    for a, b in ((src, dst), (src.pair, dst.pair)):
        m = a.material
        b.material = MaterialState(m.eps.copy(), m.h.copy(), m.v.copy())
    dst.pair.x[:], dst.pair.v[:] = src.pair.x, src.pair.v
    dst.pair.body.y, dst.pair.body.v = src.pair.body.y, src.pair.body.v
    dst.work = energy.WorkAccumulators(**src.work.as_dict())
    dst.E0, dst.records = src.E0, []


@pytest.mark.slow
def test_energy_books_close_with_the_contact_work_between_two_rolling_covers():
    """The paper's viscoelastic cover on both rolls, rolling at 100 rad/s (10 m/s) under 144 kN ramped over
    2 ms, 6 ms: the books close to < 1e-5 relative at every record with the contact work between the covers
    booked (EPW < 0, the inelastic kinematic correction, and not negligible against the books' error); from the
    state at 4 ms the reference path (dolfinx forces, the numpy nip) follows the fast one for 30 steps, energies to
    1e-10 of the books' scale and positions to 1e-10 of the radius."""
    sets = [*QUIET, *ROLL, *MATE, "rotation.schedule=constant", "rotation.omega=100.0", "load.ramp_time=0.002",
            f"load.force={LOAD}", "output.interval=1e-4", "solver.prony_multirate=false"]
    case = config.load_case("default", sets)
    s = Solver(case, MPI.COMM_SELF, path="fast")
    s.run(0.004)
    ref = Solver(case, MPI.COMM_SELF, path="reference", cover=s.cover)
    copy_state(s, ref)
    first = len(s.records)
    for solver in (s, ref):
        for _ in range(30):
            solver.step(record=True)
    books = max(abs(r.energies[key]) for r in ref.records for key in ("EE", "EKE"))   # the books' scale (J)
    for key in ("EE", "EKE", "ECD", "EPW", "EW"):
        a, b = (np.array([r.energies[key] for r in records]) for records in (s.records[first:], ref.records))
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-10 * books, err_msg=key)
    np.testing.assert_allclose(ref.pair.x, s.pair.x, rtol=0, atol=1e-10 * R)
    s.run(0.006)
    e = s.records[-1].energies
    assert max(r.energies["rel_error"] for r in s.records) < 1e-5
    assert e["EPW"] < 0 and abs(e["EPW"]) > 100 * abs(e["ETOT"]) and e["ECD"] > 0
    assert s.records[-1].n_contact >= 3


@pytest.mark.slow
@pytest.mark.parametrize("ratio", [1.0, 1.2])
def test_the_mating_roll_turns_clockwise_at_its_surface_speed(ratio):
    """Rolls of 0.1 and 0.15 m at 100 rad/s, unloaded (no contact), 20 steps: every surface node of each roll moves
    as its rigid rotation, ω ẑ × r for the upper roll and ω_l ẑ × r for the mating one with
    ω_l = -speed_ratio ω R_u/R_l (clockwise: the surfaces at the nip move the same way, +x, the mating one at
    speed_ratio × ω R_u), within 1e-3 (the centrifugal expansion and the half-step's O(ωΔt))."""
    sets = [*QUIET, *ROLL, *MATE, "mating_roll.radius=0.15", "mating_roll.inner_radius=0.145",
            f"mating_roll.speed_ratio={ratio}", "rotation.schedule=constant", "rotation.omega=100.0", "load.force=0"]
    s = Solver(config.load_case("default", sets), MPI.COMM_SELF)
    for _ in range(20):
        s.step()
    omega_l = -ratio * 100.0 * R / 0.15
    rings = [np.flatnonzero(c.is_outer) for c in (s.cover, s.pair.cover)]
    for x, v, ring, w in ((s.x, s.v, rings[0], 100.0), (s.pair.x, s.pair.v, rings[1], omega_l)):
        rigid = w * np.column_stack([-x[ring, 1], x[ring, 0]])
        np.testing.assert_allclose(v[ring], rigid, rtol=0, atol=1e-3 * abs(w) * R)
    top = rings[1][np.argmax(s.pair.x[rings[1], 1])]
    assert s.pair.v[top, 0] == pytest.approx(ratio * 100.0 * R, rel=1e-3)


@pytest.mark.mpi
@pytest.mark.slow
def test_two_covered_rolls_are_partition_invariant():
    """The rolling pair (tests/two_covers_mpi.py, 1000 steps) on 2 ranks, where the upper surface's nip region is
    owned by one rank and the mating surface's by the other, follows the serial run to round-off: the cores'
    displacements, the nip's force, nodes and half-widths (1e-10) and the energies (1e-10 of the books' scale).
    (8 ranks, each nip region over 2 ranks, gave the same to 4e-14 in the displacements, 85 s on 2 cores.)"""
    here = Path(__file__).parent
    path = os.pathsep.join(p for p in (str(here.parent), os.environ.get("PYTHONPATH")) if p)
    proc = subprocess.run(["mpirun", "-n", "2", sys.executable, str(here / "two_covers_mpi.py")], capture_output=True,
                          text=True, timeout=600, env={**os.environ, **MPI_ENV, "PYTHONPATH": path})
    assert proc.returncode == 0, proc.stderr[-2000:]
    two = json.loads(proc.stdout.strip().splitlines()[-1])
    one = two_covers_mpi.history(MPI.COMM_SELF)
    assert two["ranks"] == 2 and len(two["nip_ranks"][0]) == len(two["nip_ranks"][1]) == 1
    assert two["nip_ranks"][0] != two["nip_ranks"][1]
    assert one["n_contact"] == two["n_contact"] and max(one["n_contact"]) >= 3
    books = max(max(np.abs(one[key])) for key in ("EE", "EKE"))
    for key in ("y", "y_l", "contact_force", "half_widths", "EE", "EKE", "ECD", "EPW", "EW", "ETOT"):
        a, b = np.array(one[key]), np.array(two[key])
        scale = books if key.startswith("E") else np.abs(a).max()
        np.testing.assert_allclose(b, a, rtol=0, atol=1e-10 * scale, err_msg=key)
