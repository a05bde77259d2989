"""Kinematic contact (docs/model.md, "Contact"): the compiled node step against the readable formulas of contact.py."""

import numpy as np
import pytest

from fenics_barring import contact, kernels

R_UPPER, R_LOWER, DT = 0.21, 0.4, 1.5e-6


@pytest.mark.parametrize("y_l", [0.0, -50e-6])
@pytest.mark.parametrize("normal", ["start", "predicted"])
def test_compiled_contact_equals_the_readable_correction(normal, y_l):
    """Surface nodes sliding at 30 m/s over the nip, some pushed into the lower cylinder: the
    compiled step lands them where contact.correct puts them, with v⁺ += s n/Δt, the force
    m s n/Δt², its work f·v̄Δt and no node left inside the circle; the force is along the
    normal the option names (at x^n, or at x*: there s = -g, the gap). With the mating roll
    moved down by 50 µm (y_l) the circle is where it is and the vertical resultant is the
    (negative of the) reaction on that roll."""
    rng = np.random.default_rng(3)
    centre = contact.lower_centre(R_UPPER, R_LOWER, y_l)
    assert centre[1] == -(R_UPPER + R_LOWER) + y_l
    phi = -np.pi / 2 + np.linspace(-0.03, 0.03, 25)
    x = np.column_stack([np.cos(phi), np.sin(phi)]) * (R_UPPER + rng.uniform(-20e-6, 5e-6, phi.size))[:, None]
    x[:, 1] -= 70e-6 - y_l                                  # the roll pressed 70 µm into the nip
    v = 30.0 * np.column_stack([-np.sin(phi), np.cos(phi)]) + rng.normal(0, 0.05, x.shape)
    f_body = rng.normal(0, 2e4, x.shape)                   # N/m: internal force, pushing in or out
    mass = rng.uniform(0.01, 0.02, phi.size)                # kg/m
    n = phi.size
    x0, v0 = x.copy(), v.copy()
    out = np.zeros(9)
    kernels.advance_nodes(x, v, f_body, 1.0, 0.0, np.zeros_like(x), DT / mass, mass,
                          *kernels.node_sets(np.arange(n), np.ones(n, bool), np.arange(0), n), x0.copy(), DT, 1.0,
                          0.0, 0.0, True, centre[0], centre[1], R_LOWER,
                          normal == "predicted", 1.0, 0.0, out)
    v_pred = v0 - DT * f_body / mass[:, None]
    x_pred = x0 + DT * v_pred
    x_ref, shift, active = contact.correct(x0, x_pred, centre, R_LOWER, normal)
    assert 3 <= active.sum() < n                            # some nodes penetrate, some do not
    np.testing.assert_allclose(x, x_ref, rtol=0, atol=1e-15)
    np.testing.assert_allclose(v, v_pred + shift / DT, rtol=0, atol=1e-9)
    assert np.linalg.norm(x[active] - centre, axis=1) == pytest.approx(R_LOWER, abs=1e-15)
    f_c = contact.contact_force(mass, shift, DT)
    assert out[3] == active.sum()
    assert out[2] == pytest.approx(f_c[:, 1].sum(), rel=1e-12)
    assert contact.reaction(f_c) == pytest.approx(-out[2], rel=1e-12)
    assert contact.reaction(f_c) < 0                        # the cover pushes the mating roll down
    assert out[1] == pytest.approx(0.5 * DT * np.sum(f_c * (v + v0)), rel=1e-9, abs=1e-12)
    # the force is along the chosen normal: no tangential (frictional) part
    base = x0 if normal == "start" else x_pred
    nrm = (base - centre) / np.linalg.norm(base - centre, axis=1)[:, None]
    tangential = f_c - np.sum(f_c * nrm, axis=1)[:, None] * nrm
    assert np.abs(tangential).max() < 1e-9 * np.abs(f_c).max()
    gap = np.linalg.norm(x_pred - centre, axis=1) - R_LOWER
    s_len = np.linalg.norm(shift, axis=1)[active]
    if normal == "predicted":
        np.testing.assert_allclose(s_len, -gap[active], rtol=0, atol=1e-15)   # docs/model.md, "Contact": s = -g
    else:
        assert np.abs(s_len + gap[active]).max() > 1e-14                      # s = -g only to first order
