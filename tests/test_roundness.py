"""Tests of fenics_barring.roundness: the out-of-roundness spectrum of free, sector and structured meshes,
and its response to an imposed cos(nφ) harmonic of the outer radius (against analytic values)."""

import dataclasses
import json

import numpy as np
import pytest

from fenics_barring import roundness as rd
from fenics_barring.mesh import PRESETS, mesh_file

E0, NU = 3.5166e9, 0.35
M = 64
COARSE = PRESETS["coarse"]
COARSE_SECTORS = dataclasses.replace(COARSE, sectors=M)
COARSE_STRUCTURED = dataclasses.replace(COARSE, structured=True)
ROUND_OFF = 1e-12  # relative line amplitudes of an exactly periodic mesh are ~1e-15


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("meshes")


@pytest.fixture(scope="module")
def spectra(cache_dir):
    """Spectra of the coarse free, sector and structured meshes."""
    return {name: rd.spectrum(p, E0, NU, cache_dir=cache_dir)
            for name, p in (("free", COARSE), ("sectors", COARSE_SECTORS), ("structured", COARSE_STRUCTURED))}


@pytest.fixture(scope="module")
def sector_arrays(cache_dir):
    return rd.mesh_arrays(mesh_file(COARSE_SECTORS, cache_dir))


def perturbed(x, inner_radius, thickness, amplitude, n):
    """Nodes moved radially by amplitude cos(nφ) (ρ - r)/t: the outer radius becomes R + amplitude cos(nφ),
    the inner edge stays (the taper of docs/model.md, "Roundness and imperfections")."""
    rho = np.linalg.norm(x, axis=1)
    phi = np.arctan2(x[:, 1], x[:, 0])
    shift = amplitude * np.cos(n * phi) * (rho - inner_radius) / thickness
    return x * ((rho + shift) / rho)[:, None]


# ----------------------------------------------------------------------------- building blocks
def test_point_and_curve_lines_analytic():
    rng = np.random.default_rng(0)
    phi = 2 * np.pi * np.arange(720) / 720
    eps = 1e-3
    weights = 2.0 * (1 + eps * np.cos(7 * phi + 0.3))
    lines = rd.point_lines(phi, weights, 20)
    assert lines[6] == pytest.approx(eps, rel=1e-10)
    assert np.delete(lines, 6).max() < 1e-13
    # a closed curve linear between random nodes: lines from exact integrals of the linear interpolant
    nodes = np.sort(rng.uniform(-np.pi, np.pi, 3000))
    lines = rd.curve_lines(nodes, 0.21 * (1 + eps * np.cos(9 * nodes)), 20)
    assert lines[8] == pytest.approx(eps, rel=2e-3)
    assert np.delete(lines, 8).max() < 2e-3 * eps
    assert rd.sampled_lines(1.0 + eps * np.cos(5 * phi), 10)[4] == pytest.approx(eps, rel=1e-12)


def test_hertz_loads_resultant_and_shape():
    phi = np.sort(np.random.default_rng(1).uniform(-np.pi, np.pi, 2000))
    centres = np.array([0.0, 1.0, np.pi - 1e-3, -2.5])
    R, a = 0.21, 3e-3
    W = rd.hertz_loads(phi, centres, R, a)
    np.testing.assert_allclose(W.sum(axis=0), 1.0, rtol=1e-12)
    assert W.min() >= 0.0
    for j, c in enumerate(centres):
        s = R * np.angle(np.exp(1j * (phi - c)))
        assert np.all(W[np.abs(s) > a + 2 * R * np.diff(phi).max(), j] == 0.0)
        assert abs(np.sum(W[:, j] * s)) < 1e-3 * a  # centred at c
    # fine uniform nodes: nodal load ≈ p(s) ds with p = 2/(π a) √(1 - (s/a)²)
    phi = 2 * np.pi * np.arange(200000) / 200000 - np.pi
    W = rd.hertz_loads(phi, np.array([0.0]), R, a)[:, 0]
    s = R * phi
    p = 2 / (np.pi * a) * np.sqrt(np.clip(1 - (s / a) ** 2, 0, None))
    ds = R * 2 * np.pi / 200000
    away = np.abs(np.abs(s) - a) > 2 * ds     # the square root's infinite slope at |s| = a
    np.testing.assert_allclose(W[away], p[away] * ds, rtol=0, atol=1e-3 * p.max() * ds)


def test_plane_strain_stiffness_energy_and_rigid_motion(sector_arrays):
    x, cells, _, _ = sector_arrays
    K = rd.plane_strain_stiffness(x, cells, E0, NU)
    # rigid motions carry no force
    for u in (np.tile([1.0, 0.0], len(x)), np.tile([0.0, 1.0], len(x)), np.stack([-x[:, 1], x[:, 0]], 1).ravel()):
        assert np.abs(K @ u).max() < 1e-9 * np.abs(K).max() * np.abs(u).max()
    # uniform strain eps_xx = e: energy ½ uᵀKu = ½ (λ + 2μ) e² × area (plane strain)
    e = 1e-4
    u = np.stack([e * x[:, 0], 0 * x[:, 1]], 1).ravel()
    lam, mu = E0 * NU / ((1 + NU) * (1 - 2 * NU)), E0 / (2 * (1 + NU))
    area = np.abs(rd.triangle_areas(x, cells)).sum()
    assert 0.5 * u @ (K @ u) == pytest.approx(0.5 * (lam + 2 * mu) * e**2 * area, rel=1e-10)


# ----------------------------------------------------------------------------- meshes
@pytest.mark.slow
def test_sector_and_structured_meshes_are_round(spectra):
    for name in ("sectors", "structured"):
        spec = spectra[name]
        assert spec["period"] == (M if name == "sectors" else 300)
        assert spec["samples"] % spec["period"] == 0
        for key in ("max_nip_compliance", "max_mass", "max_outer_radius"):
            assert spec[key] < ROUND_OFF, (name, key, spec[key])
    json.dumps(spectra)  # JSON-able, as the run summary stores it


def test_free_mesh_is_not_round(spectra):
    free = spectra["free"]
    assert free["period"] == 1 and free["sectors"] == 0
    # the stiffness of its irregular triangles varies around the circumference; its masses a little
    assert free["max_nip_compliance"] > 1e-4 and free["nip_compliance"][8] > 1e-5
    assert free["max_mass"] > 1e-6
    assert free["max_outer_radius"] < ROUND_OFF  # its outer nodes are on the circle all the same
    # the mean compliance does not depend on how round the mesh is (same sizes, same cover)
    assert free["mean_nip_compliance"] == pytest.approx(spectra["sectors"]["mean_nip_compliance"], rel=0.01)


@pytest.mark.slow
def test_imposed_harmonic_is_found(sector_arrays):
    """R(φ) = R + a cos(9φ) on the sector mesh: the outer-radius line is a/R, the mass line
    2 R a / (R² - r²) (the area between r and R(φ)), and the compliance line is linear in a and equal
    to a × d ln C / d t measured with the same taper uniform around the circumference."""
    x, cells, inner, outer = sector_arrays
    R, r, t = COARSE.outer_radius, COARSE.inner_radius, COARSE.thickness
    n, a = 9, 20e-6
    lines = {}
    for amp in (a, 2 * a):
        xp = perturbed(x, r, t, amp, n)
        lines[amp] = rd.spectrum_of_arrays(xp, cells, inner, outer, E0, NU, period=M, n_max=20)
    spec = lines[a]
    assert spec["outer_radius"][n - 1] == pytest.approx(a / R, rel=2e-3)
    assert spec["mass"][n - 1] == pytest.approx(2 * R * a / (R**2 - r**2), rel=5e-3)
    c9 = spec["nip_compliance"][n - 1]
    others = np.delete(spec["nip_compliance"], [n - 1, 2 * n - 1])  # the a² term shows at 2n
    assert others.max() < 1e-3 * c9
    assert lines[2 * a]["nip_compliance"][n - 1] == pytest.approx(2 * c9, rel=1e-2)
    # the uniform version of the same mapping, ± a: d ln C / d a by central difference
    angles = np.array([0.0])
    c_plus, c_minus = (rd.nip_compliance(perturbed(x, r, t, s, 0), cells, inner, outer, E0, NU, angles)[0]
                       for s in (a, -a))
    c_mean = spec["mean_nip_compliance"]
    expected = (c_plus - c_minus) / 2 / c_mean      # line of C(t + a cos 9φ) for a slow harmonic
    assert expected > 0 and c9 == pytest.approx(expected, rel=0.05)


def test_a_stored_spectrum_is_the_computed_one_and_is_not_computed_again(spectra, cache_dir, monkeypatch):
    """The second call reads the spectrum stored beside the mesh file: equal to the first, without a solve; another
    E (or a damaged file) is computed afresh, and C ∝ 1/E."""
    def no_solve(*args, **kwargs):
        raise AssertionError("computed again")

    with monkeypatch.context() as m:
        m.setattr(rd, "nip_compliance", no_solve)
        assert rd.spectrum(COARSE_SECTORS, E0, NU, cache_dir=cache_dir) == spectra["sectors"]
        with pytest.raises(AssertionError, match="computed again"):
            rd.spectrum(COARSE_SECTORS, 2 * E0, NU, cache_dir=cache_dir)
    stored = rd._stored_spectrum_path(mesh_file(COARSE_SECTORS, cache_dir), E0, NU, rd.N_MAX, rd.NIP_HALF_WIDTH, None)
    assert json.loads(stored.read_text()) == spectra["sectors"]
    stored.write_text("{not json")
    again = rd.spectrum(COARSE_SECTORS, E0, NU, cache_dir=cache_dir)
    assert again == spectra["sectors"] and json.loads(stored.read_text()) == again
    stiffer = rd.spectrum(COARSE_SECTORS, 2 * E0, NU, cache_dir=cache_dir)
    assert stiffer["mean_nip_compliance"] == pytest.approx(0.5 * again["mean_nip_compliance"], rel=1e-9)


def test_format_table(spectra):
    text = "\n".join(rd.format_table(spectra["sectors"]))
    assert "nip compliance" in text and "n not a multiple of 64" in text
    row9 = next(line for line in text.splitlines() if line.split()[:1] == ["9"])
    assert float(row9.split()[1]) == pytest.approx(spectra["sectors"]["nip_compliance"][8], rel=1e-3)


def test_rotational_period_and_samples():
    assert rd.rotational_period(COARSE) == 1
    assert rd.rotational_period(COARSE_SECTORS) == M
    assert rd.rotational_period(COARSE_STRUCTURED) == 300          # 600 nodes per circle
    assert rd.sample_count(M) == 4096 and rd.sample_count(300) == 4200 and rd.sample_count(1) == 4096


@pytest.mark.slow
def test_cli_mesh_prints_spectrum(run_cli, tmp_path):
    result = run_cli(["mesh", "--preset", "coarse", "--set", "mesh.sectors=64"])
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "meshes" / "coarse-sectors64.xdmf").is_file()
    line = next(s for s in result.stdout.splitlines() if s.startswith(" max over n = 1..40"))
    values = [float(w.rstrip(",")) for w in line.split() if w[0].isdigit() and "e-" in w]
    assert len(values) == 3 and max(values) < ROUND_OFF, line
    assert "static nip deflection" in result.stdout


def test_cli_mesh_bad_sectors(run_cli):
    result = run_cli(["mesh", "--preset", "coarse", "--set", "mesh.sectors=3", "--no-roundness"])
    assert result.returncode == 2
    assert result.stderr.strip().count("\n") == 0 and "mesh.sectors = 3" in result.stderr
