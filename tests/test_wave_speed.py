"""V5: a dilatational pulse travels at c_d = sqrt((λ + 2μ)/ρ) (docs/model.md, "Checks")."""

import numpy as np
import pytest
from dolfinx import mesh
from mpi4py import MPI

from fenics_barring import material
from fenics_barring.forms import lumped_mass
from fenics_barring.solver import FastForce, MaterialState
from tests.blocks import cover_of

E0, NU, RHO = 3.5166e9, 0.35, 9000.0


@pytest.mark.skipif(MPI.COMM_WORLD.size > 1, reason="serial")
def test_pulse_travels_at_dilatational_speed():
    """A uniaxial-strain bar (u_y = 0 everywhere) of the cover material, P1 with lumped mass and
    central differences: an initial velocity pulse splits into two fronts moving at ±c_d."""
    L, H = 0.12, 1.5e-3
    msh = mesh.create_rectangle(MPI.COMM_WORLD, [np.array([-L / 2, 0.0]), np.array([L / 2, H])], [240, 3])
    empty = np.array([])
    prony = material.Prony(G0=E0 / (2 * (1 + NU)), K0=E0 / (3 * (1 - 2 * NU)), g=empty, tau_g=empty, k=empty,
                           tau_k=empty)
    cover = cover_of(msh, "linear", prony=prony)
    sp = cover.spaces
    force = FastForce(cover)
    state = MaterialState.zeros(sp.n_cells, prony)
    m = lumped_mass(sp, RHO)
    X = sp.node_coordinates()
    lam = E0 * NU / ((1 + NU) * (1 - 2 * NU))
    c_d = np.sqrt((lam + E0 / (1 + NU)) / RHO)
    h = L / 240
    dt = 0.5 * h / c_d
    u = np.zeros_like(X)
    v = np.zeros_like(X)
    width = 4e-3
    v[:, 0] = np.exp(-(X[:, 0] / width) ** 2)       # velocity pulse (m/s), centred at x = 0
    times, fronts = [], []
    for n in range(int(0.04 / c_d / dt)):
        f, _ = force(u.ravel(), state, dt)
        v[:, 0] -= dt * f.reshape(-1, 2)[:, 0] / m
        u[:, 0] += dt * v[:, 0]
        if n % 10 == 0 and n * dt * c_d > 0.01:
            right = X[:, 0] > 0
            k = np.argmax(np.abs(v[right, 0]))
            times.append((n + 0.5) * dt)
            fronts.append(X[right, 0][k])
    speed = np.polyfit(times, fronts, 1)[0]
    assert speed == pytest.approx(c_d, rel=0.03)
    # ≈ 792 m/s for the scaled density: docs/model.md, "Time integration and energy"
    assert c_d == pytest.approx(792.0, rel=2e-3)
