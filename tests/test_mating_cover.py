"""A covered mating roll's configuration and mesh: ``mating_roll.inner_radius`` with the ``[mating_roll.material]``
and ``[mating_roll.mesh]`` tables (their keys and rules are ``[material]``'s and ``[mesh]``'s, their messages
name the nested table), the round sector mesh of its cover, and the static nip refusing it with one line (it
solves one cover against a rigid mating roll)."""

import math

import numpy as np
import pytest
from mpi4py import MPI

from fenics_barring import config
from fenics_barring.config import CaseError

COVERED = ["mating_roll.inner_radius=0.393"]

CASE_FILE = """
name = "two-covers"
[mating_roll]
radius = 0.3
inner_radius = 0.29
[mating_roll.material]
E0 = 1.2e9
nu = 0.45
density = 1200.0
g = [0.4]
k = [0.1]
tau = [0.01]
[mating_roll.mesh]
preset = "coarse"
sectors = 64
"""


def test_a_covered_mating_roll_is_read_written_and_overridden(tmp_path):
    path = tmp_path / "two-covers.toml"
    path.write_text(CASE_FILE)
    case = config.load_case(path)
    assert case.mating_roll.covered and case.geometry.lower_radius == 0.3
    m = case.mating_material
    assert (m.E0, m.nu, m.density, m.g, m.k, m.tau, m.tau_bulk) == (1.2e9, 0.45, 1200.0, (0.4,), (0.1,), (0.01,),
                                                                     (0.01,))
    assert case.material == config.Material()          # the upper cover keeps its own (the paper's) series
    params = case.mating_mesh_params()
    assert (params.outer_radius, params.sectors) == (0.3, 64)
    assert params.thickness == pytest.approx(0.01, rel=1e-12)
    data = case.to_dict()
    assert data["mating_roll"]["material"]["g"] == [0.4] and data["mating_roll"]["mesh"]["sectors"] == 64
    assert config.case_from_dict(data) == case
    over = config.load_case(path, ["mating_roll.material.nu=0.4", "mating_roll.mesh.preset=medium"])
    assert over.mating_material.nu == 0.4 and over.mating_mesh.preset == "medium" and over.mating_material.g == (0.4,)


def test_a_cover_without_its_tables_takes_the_defaults_and_a_rigid_roll_has_none():
    case = config.load_case("default", COVERED)
    assert case.mating_material == config.MatingMaterial() and case.mating_mesh == config.MatingMesh()
    assert case.mating_material.g == config.Material().g
    for sets in ([], ["mating_roll.support=spring", "mating_roll.mass=800", "mating_roll.stiffness=4e8"]):
        rigid = config.load_case("default", sets)
        assert rigid.mating_material is None and rigid.mating_mesh is None and rigid.mating_mesh_params() is None
        assert "material" not in rigid.to_dict().get("mating_roll", {})
    assert "mating_roll" not in config.load_case("default").to_dict()


@pytest.mark.parametrize("sets, message", [
    (["mating_roll.inner_radius=-1"], "mating_roll.inner_radius = -1.0 must be > 0"),
    (["mating_roll.inner_radius=0.5"], "mating_roll.inner_radius = 0.5 must be < the mating roll's radius 0.4"),
    (["mating_roll.material.nu=0.3"], "[mating_roll.material] needs mating_roll.inner_radius "
                                      "(a rigid mating roll has no cover)"),
    (["mating_roll.mesh.preset=coarse"], "[mating_roll.mesh] needs mating_roll.inner_radius "
                                         "(a rigid mating roll has no cover)"),
    ([*COVERED, "mating_roll.material.nu=0.6"], "mating_roll.material.nu = 0.6 is outside the allowed range (-1, 0.5)"),
    ([*COVERED, "mating_roll.material.g=[0.7, 0.4]", "mating_roll.material.k=[0.1, 0.1]",
      "mating_roll.material.tau=[1e-3, 1e-2]"], "mating_roll.material.prony: sum of g = 1.1 must be < 1"),
    ([*COVERED, "mating_roll.material.tau=[1.0]"],
     "mating_roll.material.g has 10 entries but mating_roll.material.tau has 1: they must have the same length"),
    ([*COVERED, "mating_roll.mesh.preset=fine"],
     'mating_roll.mesh.preset = "fine" must be one of "paper", "medium", "coarse"'),
    ([*COVERED, "mating_roll.mesh.sectors=3"],
     "mating_roll.mesh.sectors = 3 must be 0 (a free mesh) or an integer >= 8"),
    ([*COVERED, "mating_roll.mesh.size_outer=0.01"],
     "mating_roll.mesh.size_outer = 0.01 must not exceed the mating roll's cover thickness 0.007 "
     "(radius - inner_radius)"),
    (["mating_roll.material.nux=0.3"], "unknown key 'mating_roll.material.nux' in override "
                                       "'mating_roll.material.nux=0.3' (did you mean 'mating_roll.material.nu'?)"),
    (["mating_roll.cover.nu=0.3"], "override 'mating_roll.cover.nu=0.3' must have the form section.key=value or "
                                   "key=value"),
])
def test_bad_mating_cover_values_are_one_line_errors(sets, message):
    with pytest.raises(CaseError) as err:
        config.load_case("default", sets)
    assert str(err.value) == message


@pytest.mark.parametrize("text, message", [
    ("[mating_roll]\ninner_radius = 0.39\n[mating_roll.material]\nnux = 0.3\n",
     "unknown key 'mating_roll.material.nux' in case file {path} (did you mean 'mating_roll.material.nu'?)"),
    ("[mating_roll]\ninner_radius = 0.39\nmaterial = 3\n",
     "mating_roll.material = 3 must be a table ([mating_roll.material])"),
    ("[mating_roll]\nmaterail = 3\n", "unknown key 'mating_roll.materail' in case file {path} "
                                      "(did you mean 'mating_roll.material'?)"),
])
def test_bad_mating_cover_tables_in_a_file(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(CaseError) as err:
        config.load_case(path)
    assert str(err.value) == message.format(path=path)


def test_the_static_nip_refuses_a_covered_mating_roll():
    """The explicit model and the run command take two covers (tests/test_two_covered_rolls.py,
    tests/test_two_covers_run.py); the static nip refuses a covered mating roll with one line."""
    from fenics_barring import nip
    case = config.load_case("default", COVERED)
    with pytest.raises(CaseError) as err:
        nip.nip_result(case, use_cache=False)
    assert str(err.value) == ("mating_roll.inner_radius = 0.393: the static nip runs a rigid mating roll only "
                              "(leave mating_roll.inner_radius unset)")


def test_the_mating_cover_mesh_is_a_round_ring_of_identical_sectors(tmp_path):
    """The coarse preset on the mating roll (R_l = 0.4 m, 7 mm cover, 64 sectors): its outer nodes lie on R_l and
    its inner ones on the inner radius (to round-off), its area is the annulus's less the chords' segments
    (relative 1e-4 for the 2-mm edges on 0.4 m), and the node set is invariant under a rotation by one sector."""
    from fenics_barring import mesh
    case = config.load_case("default", [*COVERED, "mating_roll.mesh.sectors=64"])
    params = case.mating_mesh_params()
    cm = mesh.load_mesh(params, MPI.COMM_SELF, cache_dir=tmp_path)
    x = cm.mesh.geometry.x[:, :2]
    r = np.hypot(x[:, 0], x[:, 1])
    outer, inner = mesh.tagged_vertices(cm, mesh.OUTER_SURFACE), mesh.tagged_vertices(cm, mesh.INNER_EDGE)
    np.testing.assert_allclose(r[outer], 0.4, rtol=0, atol=1e-12)
    np.testing.assert_allclose(r[inner], 0.393, rtol=0, atol=1e-12)
    assert r.min() == pytest.approx(0.393, abs=1e-12) and r.max() == pytest.approx(0.4, abs=1e-12)
    stats = mesh.mesh_stats(cm)
    assert stats["area"] == pytest.approx(math.pi * (0.4**2 - 0.393**2), rel=1e-4)
    a = 2 * math.pi / 64
    turned = x @ np.array([[math.cos(a), math.sin(a)], [-math.sin(a), math.cos(a)]])
    key = lambda p: np.round(p / 1e-9).astype(np.int64)  # noqa: E731  (1 nm grid)
    assert set(map(tuple, key(turned))) == set(map(tuple, key(x)))


@pytest.mark.slow
def test_material_fit_writes_the_mating_rolls_cover(tmp_path, capsys):
    """``material fit --section mating_roll.material`` writes the same Prony series as ``[material]`` into the
    mating roll's table: a case file that adds ``inner_radius`` reads it as the mating cover's, the upper cover
    keeping the paper's."""
    from fenics_barring import cli
    from tests.test_material_fit import EXAMPLE
    files = {}
    for section in ("material", "mating_roll.material"):
        files[section] = tmp_path / f"{section}.toml"
        status = cli.main(["material", "fit", str(EXAMPLE), "--nu", "0.35", "--reference-temperature", "30",
                           "--section", section, "--out", str(files[section])])
        assert status == 0, capsys.readouterr().err
    text = files["mating_roll.material"].read_text()
    assert "[mating_roll.material]" in text and "\n[material]" not in text
    path = tmp_path / "two-covers.toml"
    path.write_text(text + "\n[mating_roll]\ninner_radius = 0.39\n")
    case = config.load_case(path)
    upper = config.load_case(files["material"]).material
    assert case.material == config.Material()
    for key in ("E0", "nu", "g", "k", "tau", "tau_bulk", "reference_temperature", "temperature", "wlf_c1", "wlf_c2"):
        assert getattr(case.mating_material, key) == getattr(upper, key), key
