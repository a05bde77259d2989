"""Case files, overrides, validation messages and the prescribed schedules."""

import dataclasses
import math
import re
from pathlib import Path

import numpy as np
import pytest

from fenics_barring import config, schedule
from fenics_barring.config import CaseError, case_from_dict, load_case, shipped_cases
from fenics_barring.errors import InputError
from fenics_barring.schedule import PiecewiseLinear, RotationSchedule


def write_case(tmp_path, text, name="case.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


# --- shipped cases ---------------------------------------------------------------------------


PAPER_CASES = ["paper-fig3", "paper-fig3-sectors", "paper-fig6", "paper-fig6-sectors"]
DOCS_CASES = Path(__file__).resolve().parents[1] / "docs" / "cases"


def test_shipped_cases_are_the_documented_ones():
    assert list(shipped_cases()) == ["default", *PAPER_CASES]


@pytest.mark.parametrize("name", ["default", *PAPER_CASES])
def test_shipped_case_loads_and_round_trips(name):
    case = load_case(name)
    assert case.name == name
    assert case.source == shipped_cases()[name]
    assert case.description and "\n" not in case.description
    assert case_from_dict(case.to_dict(), source=case.source) == case
    # The paper's values (docs/model.md, "The system") everywhere except where the case changes them.
    assert case.geometry == config.Geometry(0.21, 0.007, 0.15, 0.4)
    assert case.material == config.Material()
    assert case.core == config.Core(572.0, 51.8e6, 84.0)
    assert case.load.force == 50e3


#: the cases whose ``description`` test_description_states_what_the_case_runs reads
DESCRIBED = ["default", *PAPER_CASES, *sorted(str(p) for p in DOCS_CASES.glob("*.toml"))]


@pytest.mark.parametrize("name", DESCRIBED)
def test_description_states_what_the_case_runs(name):
    """The one line `cases` prints says the case's mesh, speed, imperfection and contact removal, and a polygon
    number it names is the one of its speed: N = f_n/f_r with the reference nip's f_n = √((k + k_n)/M)/2π
    (docs/model.md, "Reference values": k + k_n ≈ 9.85e8 N/m) for the case's mass M."""
    case = load_case(name)
    text = case.description
    assert ("round" in text) == bool(case.mesh.sectors), text   # None: the preset's, a free mesh
    assert f"{case.mesh.preset} mesh" in text or "mesh" not in text, text
    omega = case.rotation.to_schedule()
    top = max(omega.omega(t) for t in np.linspace(0.0, case.end_time, 2001))
    for value in re.findall(r"([\d.]+) rad/s", text):
        assert float(value) == pytest.approx(top), text
    f_n = math.sqrt(9.85e8 / case.core.total_mass) / (2 * math.pi)
    for n in re.findall(r"N = (\d+)", text):
        assert int(n) == round(f_n / (top / (2 * math.pi))), text
    lobes = re.findall(r"([\d.]+) um 9-lobe", text)
    if lobes or "9-lobe" in text:
        (order, amplitude, _), = case.imperfection.cover_harmonics
        assert order == 9 and all(float(a) * 1e-6 == pytest.approx(amplitude) for a in lobes), text
    else:
        assert not case.imperfection.cover_harmonics, text
    for value in re.findall(r"contact removed at ([\d.]+) s", text):
        assert float(value) == case.contact.removal_time, text
    assert "barring" not in text or "the paper's" in text, text   # barring: the self-excited vibration only


def test_default_case():
    case = load_case("default")
    assert case.mesh.preset == "coarse"
    assert 0.5 <= case.end_time <= 2.0          # minutes on the coarse mesh
    assert case.load.ramp_time == 0.05
    omega = case.rotation.to_schedule()
    assert omega.omega(0.05) == omega.omega(case.end_time) == 146.1
    assert case.output.xdmf_interval > 0 and case.output.profile_interval > 0
    # round by construction, forced by a stated imperfection (docs/roundness.md)
    assert case.mesh.sectors == 64 and case.imperfection.cover_harmonics == ((9, 1e-7, 0.0),)


def test_paper_cases():
    fig3, fig6 = load_case("paper-fig3"), load_case("paper-fig6")
    assert fig3.mesh.preset == fig6.mesh.preset == "paper"
    assert fig3.load.ramp_time == fig6.load.ramp_time == 2.0
    assert fig3.end_time == 60.5 and fig3.contact.removal_time is None
    assert fig6.contact.removal_time == 60.0 and fig6.end_time > 61.0
    assert fig3.rotation.to_schedule().omega(55.0) == pytest.approx(146.1)
    assert fig6.rotation.to_schedule().omega(62.0) == 0.0
    for name in ("paper-fig3", "paper-fig6"):  # the sector variants differ only in the mesh
        free, round_ = load_case(name).to_dict(), load_case(name + "-sectors").to_dict()
        assert round_["mesh"].pop("sectors") == 64 and free["mesh"].pop("sectors", 0) == 0
        for d in (free, round_):
            d.pop("name"), d.pop("description")
        assert free == round_


def test_material_moduli():
    m = config.Material()
    assert m.G0 == pytest.approx(3.5166e9 / 2.7)
    assert m.K0 == pytest.approx(3.5166e9 / 0.9)
    assert m.lam + 2.0 * m.G0 / 3.0 == pytest.approx(m.K0)
    assert m.c_d == pytest.approx(792.0, abs=0.5)  # docs/model.md, "Time integration and energy"
    assert m.tau_bulk == m.tau


def test_core_per_width():
    case = load_case("default")
    mass, stiffness, damping = case.core_per_width()
    assert mass == pytest.approx(572.0 / 0.15)
    assert stiffness == pytest.approx(51.8e6 / 0.15)
    assert damping == pytest.approx(84.0 / 0.15)
    assert case.force_per_width(1.0) == pytest.approx(50e3 / 0.15)


def test_mesh_presets_match_the_mesh_module():
    mesh = pytest.importorskip("fenics_barring.mesh")
    assert tuple(mesh.PRESETS) == config.MESH_PRESETS
    params = load_case("default", ["mesh.size_outer=0.002", "geometry.thickness=0.006"]).mesh_params()
    assert params == dataclasses.replace(mesh.PRESETS["coarse"], thickness=0.006, size_outer=0.002, sectors=64)


# --- overrides ---------------------------------------------------------------------------------


def test_overrides_are_applied():
    case = load_case("default", ["material.nu=0.3", "rotation.omega=[0,100]", "contact.removal_time=1.5",
                                 "mesh.preset=medium", "end_time=0.25", 'description="x y"'])
    assert case.material.nu == 0.3
    assert case.rotation.omega == (0.0, 100.0)
    assert case.contact.removal_time == 1.5
    assert case.mesh.preset == "medium"
    assert case.end_time == 0.25 and case.description == "x y"
    assert load_case("default", ['mesh.preset="paper"']).mesh.preset == "paper"


def test_schedule_override_drops_the_files_table():
    rotation = load_case("default", ["rotation.schedule=constant", "rotation.omega=120"]).rotation
    assert rotation.times is None and rotation.omega == 120.0
    assert load_case("default", ["rotation.schedule=paper-fig3"]).rotation.to_schedule().omega(55.0) == 146.1


def test_overrides_are_validated():
    with pytest.raises(CaseError, match=r"^material\.nu = 0\.7 is outside the allowed range \(-1, 0\.5\)$"):
        load_case("default", ["material.nu=0.7"])


@pytest.mark.parametrize("override, message", [
    ("materal.nu=0.3", "unknown key 'materal' in override 'materal.nu=0.3' (did you mean 'material'?)"),
    ("material.nuu=0.3", "unknown key 'material.nuu' in override 'material.nuu=0.3' (did you mean 'material.nu'?)"),
    ("end_tim=1", "unknown key 'end_tim' in override 'end_tim=1' (did you mean 'end_time'?)"),
    ("material=1", "override 'material=1': 'material' is a table; set its keys as material.KEY=VALUE"),
    ("material.nu", "override 'material.nu' must have the form section.key=value or key=value"),
])
def test_bad_override_keys(override, message):
    with pytest.raises(CaseError) as err:
        load_case("default", [override])
    assert str(err.value) == message


# --- validation messages -------------------------------------------------------------------------


@pytest.mark.parametrize("overrides, message", [
    (["material.nu=0.5"], "material.nu = 0.5 is outside the allowed range (-1, 0.5)"),
    (["material.nu=-1.2"], "material.nu = -1.2 is outside the allowed range (-1, 0.5)"),
    (["material.g=[0.5, 0.7]", "material.tau=[1, 10]"], "material.prony: sum of g = 1.2 must be < 1"),
    (["material.k=[0.5, 0.5]", "material.tau_bulk=[1, 10]"], "material.prony: sum of k = 1 must be < 1"),
    (["material.g=[0.1, -0.1]", "material.tau=[1, 10]"], "material.g[1] = -0.1 must be >= 0"),
    (["material.g=[0.1]"], "material.g has 1 entries but material.tau has 10: they must have the same length"),
    (["material.tau=[1, 2, 3, 4, 5, 6, 7, 8, 9, 0]"], "material.tau[9] = 0.0 must be > 0"),
    (["geometry.thickness=-0.001"], "geometry.thickness = -0.001 must be > 0"),
    (["geometry.thickness=0.3"], "geometry.thickness = 0.3 must be < geometry.outer_radius = 0.21"),
    (["mesh.size_inner=-0.001"], "mesh.size_inner = -0.001 must be > 0"),
    (["mesh.size_outer=0.01"], "mesh.size_outer = 0.01 must not exceed geometry.thickness = 0.007"),
    (["mesh.preset=fine"], 'mesh.preset = "fine" must be one of "paper", "medium", "coarse"'),
    (["mesh.layers=2.5"], "mesh.layers = 2.5 must be an integer"),
    (["solver.safety_factor=2.5"], "solver.safety_factor = 2.5 is outside the allowed range (0, 2]"),
    (["solver.max_energy_error=0"], "solver.max_energy_error = 0.0 is outside the allowed range (0, 1]"),
    (["output.checkpoint_interval=-1"], "output.checkpoint_interval = -1.0 must be >= 0"),
    (["solver.path=slow"], 'solver.path = "slow" must be one of "fast", "reference"'),
    (["contact.normal=closest"], 'contact.normal = "closest" must be one of "start", "predicted"'),
    (["solver.prony_multirate=1"], "solver.prony_multirate = 1 must be true or false"),
    (["output.interval=0"], "output.interval = 0.0 must be > 0"),
    (["load.force=-1"], "load.force = -1.0 must be >= 0"),
    (["core.total_mass=10"], "core.total_mass = 10.0 must exceed the cover's mass 12.26 kg "
                             "(material.density x cover area x geometry.width)"),
    (["end_time=nan"], "end_time = nan must be a finite number"),
    (["name=a/b"], "name = \"a/b\" must be a non-empty name without '/', '\\' or spaces"),
    (["rotation.times=[0, 1, 1]"], "rotation.times = [0.0, 1.0, 1.0] must be strictly increasing, starting at 0"),
    (["rotation.omega=100"], 'rotation.omega = 100.0 must be a list of 2 numbers (one per entry of rotation.times) '
                             'for schedule "table"'),
    (["rotation.schedule=paper-fig6", "rotation.omega=1"], 'rotation.omega is not used by schedule "paper-fig6": '
                                                            'remove it'),
    (["rotation.schedule=spin"], 'rotation.schedule = "spin" must be one of "table", "constant", "paper-fig3", '
                                 '"paper-fig6"'),
])
def test_invalid_values(overrides, message):
    with pytest.raises(CaseError) as err:
        load_case("default", overrides)
    assert str(err.value) == message


def test_case_error_is_a_one_line_input_error():
    with pytest.raises(InputError) as err:
        load_case("default", ["material.nu=0.6"])
    assert isinstance(err.value, ValueError) and "\n" not in str(err.value)


def test_bad_values_in_a_file(tmp_path):
    path = write_case(tmp_path, "[material]\nnu = 0.6\n")
    with pytest.raises(CaseError, match=r"^material\.nu = 0\.6 is outside the allowed range \(-1, 0\.5\)$"):
        load_case(path)


def test_a_file_takes_defaults_and_its_stem_as_name(tmp_path):
    case = load_case(str(write_case(tmp_path, "end_time = 0.1\n", name="short.toml")))
    assert case.name == "short" and case.end_time == 0.1
    assert case.material == config.Material() and case.rotation.to_schedule().omega(5.0) == 146.1


@pytest.mark.parametrize("text, message", [
    ("[materal]\nnu = 0.3\n", "unknown key 'materal' in case file {path} (did you mean 'material'?)"),
    ("[material]\nnux = 0.3\n", "unknown key 'material.nux' in case file {path} (did you mean 'material.nu'?)"),
    ("zzz = 1\n", "unknown key 'zzz' in case file {path} (allowed: name, description, end_time, geometry, "
                     "mesh, material, core, load, rotation, contact, mating_roll, solver, output, imperfection)"),
    ("material = 1\n", "material = 1 must be a table ([material])"),
])
def test_unknown_keys_in_a_file(tmp_path, text, message):
    path = write_case(tmp_path, text)
    with pytest.raises(CaseError) as err:
        load_case(path)
    assert str(err.value) == message.format(path=path)


def test_missing_case():
    with pytest.raises(CaseError) as err:
        load_case("foo")
    assert str(err.value) == ("case 'foo' not found: not a shipped case (default, paper-fig3, paper-fig3-sectors, "
                              "paper-fig6, paper-fig6-sectors) nor a file")


@pytest.mark.parametrize("text, line", [
    ('name = "x"\n\n[material]\nnu = 0.3\nE0 = \n', 5),
    ('name = "x"\n[material]\nnu = [0.3,\n', 3),  # error at the end of the document
    ('[material]\nnu = 0.3\n[material]\n', 3),
])
def test_malformed_toml_names_the_line(tmp_path, text, line):
    path = write_case(tmp_path, text)
    with pytest.raises(CaseError, match=rf"^{path}: invalid TOML at line {line}: \S"):
        load_case(path)


# --- schedules -------------------------------------------------------------------------------------


def test_paper_fig3_schedule():
    s = RotationSchedule.named("paper-fig3")
    assert s.theta(5.0) == pytest.approx(250.0)  # 0.5 · 20 · 5²
    assert s.theta(30.0) == pytest.approx(250.0 + 100.0 * 25.0 + 0.5 * 0.922 * 25.0**2)
    theta55 = 250.0 + 100.0 * 50.0 + 0.5 * 0.922 * 50.0**2
    assert s.theta(60.0) == pytest.approx(theta55 + 146.1 * 5.0)
    assert s.omega(30.0) == pytest.approx(100.0 + 0.922 * 25.0)
    assert s.alpha(2.0) == pytest.approx(20.0)
    assert s.alpha(30.0) == pytest.approx(0.922)
    assert s.alpha(56.0) == 0.0 and s.omega(1e3) == pytest.approx(146.1)


def test_paper_fig6_schedule():
    s = RotationSchedule.named("paper-fig6")
    assert s.omega(30.0) == 146.1 and s.omega(60.5) == pytest.approx(73.05) and s.omega(70.0) == 0.0
    assert s.alpha(60.5) == pytest.approx(-146.1)
    full = 0.5 * 146.1 * 5.0 + 146.1 * 55.0 + 0.5 * 146.1 * 1.0
    assert s.theta(61.0) == pytest.approx(full) and s.theta(65.0) == pytest.approx(full)


def test_constant_schedule():
    s = RotationSchedule.constant()
    assert s.omega(3.0) == 146.1 and s.alpha(3.0) == 0.0
    assert s.theta(2.0) == pytest.approx(292.2)


def test_schedules_are_vectorised_and_scalar_in_scalar_out():
    s = RotationSchedule([0.0, 1.0, 3.0], [2.0, 4.0, 0.0])
    t = np.array([0.0, 0.5, 1.0, 2.0, 3.0, 4.0])
    np.testing.assert_allclose(s.omega(t), [2.0, 3.0, 4.0, 2.0, 0.0, 0.0])
    np.testing.assert_allclose(s.alpha(t), [2.0, 2.0, -2.0, -2.0, 0.0, 0.0])
    np.testing.assert_allclose(s.theta(t), [0.0, 1.25, 3.0, 6.0, 7.0, 7.0])
    assert isinstance(s.theta(0.5), float)


def test_integral_is_exact():
    rng = np.random.default_rng(1)
    times = np.concatenate(([0.0], np.cumsum(rng.uniform(0.1, 1.0, 6))))
    f = PiecewiseLinear(times, rng.normal(size=7))
    t = np.linspace(0.0, times[-1] + 1.0, 20001)
    v = f.value(t)
    trapezoid = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(t))))
    np.testing.assert_allclose(f.integral(t), trapezoid, atol=1e-6)


@pytest.mark.parametrize("times, values", [([1.0, 2.0], [0.0, 1.0]), ([0.0, 1.0, 1.0], [0, 1, 2]),
                                           ([0.0, 1.0], [0.0]), ([], [])])
def test_piecewise_linear_rejects_bad_tables(times, values):
    with pytest.raises(ValueError):
        PiecewiseLinear(times, values)


def test_load_ramp():
    assert schedule.load(1.0, 50e3, 2.0) == 25e3
    np.testing.assert_allclose(schedule.load(np.array([0.0, 2.0, 5.0]), 50e3, 2.0), [0.0, 50e3, 50e3])
    assert schedule.load(0.0, 50e3, 0.0) == 50e3
    assert load_case("default").load.force_at(0.025) == pytest.approx(25e3)
    assert math.isclose(load_case("paper-fig3").load.force_at(1.0), 25e3)


# --- [imperfection] -------------------------------------------------------------------------------


def test_imperfection_defaults_to_a_perfect_roll():
    case = load_case("paper-fig6")
    assert case.imperfection == config.Imperfection() and case.imperfection.is_perfect
    assert "imperfection" not in case.to_dict()      # old case data (checkpoints) compare equal


def test_imperfection_overrides_and_round_trip():
    case = load_case("default", ["imperfection.runout=5e-6", "imperfection.runout_phase=0.5",
                                 "imperfection.cover_harmonics=[[9, 2e-6, 1.0], [3, -1e-6, 0]]",
                                 "imperfection.taper=none", "imperfection.lower_eccentricity=3e-6",
                                 "imperfection.lower_phase=-1"])
    imp = case.imperfection
    assert imp.runout == 5e-6 and imp.runout_phase == 0.5 and imp.taper == "none"
    assert imp.cover_harmonics == ((9, 2e-6, 1.0), (3, -1e-6, 0.0))
    assert type(imp.cover_harmonics[1][0]) is int and type(imp.cover_harmonics[1][2]) is float
    assert imp.lower_eccentricity == 3e-6 and imp.lower_phase == -1.0 and not imp.is_perfect
    data = case.to_dict()
    assert data["imperfection"]["cover_harmonics"] == [[9, 2e-6, 1.0], [3, -1e-6, 0.0]]
    assert case_from_dict(data, source=case.source) == case


def test_imperfection_in_a_file(tmp_path):
    path = write_case(tmp_path, "[imperfection]\nrunout = 1e-5\ncover_harmonics = [[9, 1e-6, 0.0]]\n")
    imp = load_case(path).imperfection
    assert imp.runout == 1e-5 and imp.cover_harmonics == ((9, 1e-6, 0.0),) and imp.taper == "linear"


@pytest.mark.parametrize("overrides, message", [
    (["imperfection.runout=-1e-6"], "imperfection.runout = -1e-06 must be >= 0"),
    (["imperfection.runout=0.001"], "imperfection.runout = 0.001 must be < 0.1 x geometry.thickness = 0.0007"),
    (["imperfection.lower_eccentricity=0.01"], "imperfection.lower_eccentricity = 0.01 must be < "
                                               "0.1 x geometry.thickness = 0.0007"),
    (["imperfection.runout_phase=90"], "imperfection.runout_phase = 90.0 is outside the allowed range "
                                       "[-2π, 2π] (rad)"),
    (["imperfection.lower_phase=nan"], "imperfection.lower_phase = nan must be a finite number"),
    (["imperfection.taper=cubic"], 'imperfection.taper = "cubic" must be one of "linear", "none"'),
    (["imperfection.cover_harmonics=3"], "imperfection.cover_harmonics = 3 must be a list of "
                                         "[n, amplitude, phase] lists"),
    (["imperfection.cover_harmonics=[[2, 1e-6]]"], "imperfection.cover_harmonics[0] = [2, 1e-06] must be a list "
                                                   "[n, amplitude (m), phase (rad)]"),
    (["imperfection.cover_harmonics=[[9.5, 1e-6, 0]]"], "imperfection.cover_harmonics[0][0] = 9.5 must be an "
                                                        "integer"),
    (["imperfection.cover_harmonics=[[1, 1e-6, 0], [1001, 1e-6, 0]]"],
     "imperfection.cover_harmonics[1][0] = 1001 (the order n) is outside the allowed range 1..1000"),
    (["imperfection.cover_harmonics=[[2, 1e-6, 0], [2, 1e-6, 1]]"],
     "imperfection.cover_harmonics[1][0] = 2: order n = 2 is given twice"),
    (["imperfection.cover_harmonics=[[2, \"a\", 0]]"], 'imperfection.cover_harmonics[0][1] = "a" must be a finite '
                                                      'number'),
    (["imperfection.cover_harmonics=[[2, 1e-6, 7]]"], "imperfection.cover_harmonics[0][2] = 7.0 is outside the "
                                                      "allowed range [-2π, 2π] (rad)"),
    (["imperfection.cover_harmonics=[[2, -1e-3, 0]]"], "imperfection.cover_harmonics[0][1] = -0.001 must be "
                                                       "smaller in magnitude than 0.1 x geometry.thickness = 0.0007"),
    (["imperfection.cover_harmonics=[[2, 4e-4, 0], [3, -4e-4, 0]]"],
     "imperfection.cover_harmonics: sum of |amplitude| = 0.0008 must be < 0.1 x geometry.thickness = 0.0007"),
    (["geometry.thickness=0.01", "imperfection.runout=0.0008"], None),     # the bound follows the thickness
    (["imperfection.runot=1e-6"], "unknown key 'imperfection.runot' in override 'imperfection.runot=1e-6' "
                                  "(did you mean 'imperfection.runout'?)"),
])
def test_invalid_imperfections(overrides, message):
    if message is None:
        assert load_case("default", overrides).imperfection.runout == 0.0008
        return
    with pytest.raises(CaseError) as err:
        load_case("default", overrides)
    assert str(err.value) == message and "\n" not in message
