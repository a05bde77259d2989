"""The command line, run as ``python -m fenics_barring`` in a temporary directory."""

import json
import logging
import sys
import types

import pytest

from fenics_barring import cli
from fenics_barring.errors import InputError


def assert_one_line_error(result, *fragments):
    """Exit status 2 and exactly one ``error: ...`` line on stderr, containing ``fragments``."""
    assert result.returncode == 2, result.stderr
    assert "Traceback" not in result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    for fragment in fragments:
        assert fragment in lines[0]


def test_cases(run_cli):
    result = run_cli(["cases"])
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    assert [line.split()[0] for line in lines] == ["default", "paper-fig3", "paper-fig3-sectors", "paper-fig6",
                                                 "paper-fig6-sectors"]
    assert "end_time=1 " in lines[0] and "mesh=coarse" in lines[0] and "forced N = 9 resonance" in lines[0]
    assert "end_time=60.5" in lines[1] and "mesh=paper" in lines[1]


@pytest.mark.slow
def test_info(run_cli):
    result = run_cli(["info"])
    assert result.returncode == 0, result.stderr
    for name in ("dolfinx", "petsc4py", "mpi4py", "gmsh", "numpy", "numba", "python"):
        assert f"{name}: " in result.stdout
    assert "dolfinx: 0.5." in result.stdout
    assert "MPI ranks: 1" in result.stdout.splitlines()


@pytest.mark.mpi
def test_info_under_mpirun_prints_once(run_cli):
    result = run_cli(["info"], nranks=2)
    assert result.returncode == 0, result.stderr
    assert result.stdout.count("dolfinx: ") == 1
    assert "MPI ranks: 2" in result.stdout.splitlines()


@pytest.mark.slow
def test_missing_case_is_one_line_and_creates_nothing(run_cli, tmp_path):
    result = run_cli(["run", "--case", "nonexistent"])
    assert_one_line_error(result, "case 'nonexistent' not found",
                          "default, paper-fig3, paper-fig3-sectors, paper-fig6, paper-fig6-sectors")
    assert list(tmp_path.iterdir()) == []


def test_invalid_override_is_one_line_and_creates_nothing(run_cli, tmp_path):
    result = run_cli(["run", "--set", "material.nu=0.7"])
    assert_one_line_error(result, "material.nu = 0.7", "(-1, 0.5)")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_malformed_toml_names_the_line(run_cli, tmp_path):
    (tmp_path / "bad.toml").write_text('name = "bad"\n\n[material]\nnu = \n')
    result = run_cli(["run", "--case", "bad.toml"])
    assert_one_line_error(result, "bad.toml: invalid TOML at line 4")
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize("args, fragment", [
    (["run", "--set", "material.nu"], "expected section.key=value"), (["run", "--bogus"], "--bogus"),
    (["frobnicate"], "frobnicate"), (["predict", "--format", "png,foo"], "list of png, pdf, svg"),
    (["plot", ".", "--format", ""], "list of png, pdf, svg"), (["predict", "--modes", "-1"], "integer >= 0")])
@pytest.mark.slow
def test_argparse_errors_exit_2_with_usage(run_cli, args, fragment):
    result = run_cli(args)
    assert result.returncode == 2
    assert result.stderr.startswith("usage: ") and "Traceback" not in result.stderr and fragment in result.stderr


def test_refuses_to_overwrite_a_finished_run(run_cli, tmp_path):
    out = tmp_path / "results" / "mine"
    out.mkdir(parents=True)
    (out / "summary.json").write_text("{}")
    result = run_cli(["run", "--out", str(out)])
    assert_one_line_error(result, "holds a finished run; use --force to overwrite")
    assert (out / "summary.json").read_text() == "{}"


@pytest.mark.slow
def test_mesh(run_cli, tmp_path):
    pytest.importorskip("fenics_barring.mesh")
    result = run_cli(["mesh", "--preset", "coarse"])
    assert result.returncode == 0, result.stderr
    for label in ("elements: ", "nodes: ", "element size: min", "smallest altitude: ", "stable time step estimate: "):
        assert label in result.stdout
    assert (tmp_path / "meshes" / "coarse.xdmf").is_file()


def test_mesh_unknown_preset(run_cli):
    assert_one_line_error(run_cli(["mesh", "--preset", "fine"]), 'mesh.preset = "fine"', '"coarse"')


# --- run, in-process with a stand-in solver ---------------------------------------------------------


@pytest.fixture
def fake_solver(monkeypatch, tmp_path):
    """Stand in for fenics_barring.runner (run raises InputError if ``.fail``); cwd = tmp_path."""
    calls = []

    def run(start, comm):
        case, out_dir = start.case, start.out_dir
        calls.append((case, out_dir))
        out_dir.mkdir(parents=True, exist_ok=True)
        if fake.fail:
            raise InputError("solver.something = 1 is not allowed")
        (out_dir / "summary.json").write_text(json.dumps({"steps": 3}))
        return {"steps": 3, "series": [1, 2, 3]}

    fake = types.SimpleNamespace(fail=False, calls=calls)
    monkeypatch.setitem(sys.modules, "fenics_barring.runner", types.SimpleNamespace(run=run))
    monkeypatch.chdir(tmp_path)
    root = logging.getLogger()
    handlers, level = root.handlers[:], root.level
    yield fake
    root.handlers[:] = handlers
    root.setLevel(level)


def test_run_calls_the_solver(fake_solver, tmp_path, capsys):
    assert cli.main(["run", "--set", "end_time=0.01"]) == 0
    (case, out_dir), = fake_solver.calls
    assert case.name == "default" and case.end_time == 0.01 and str(out_dir) == "results/default"
    assert "steps: 3" in capsys.readouterr().out
    # the default directory never overwrites an earlier run: the next free results/default-k instead
    assert cli.main(["run", "--set", "end_time=0.01"]) == 0
    assert str(fake_solver.calls[-1][1]) == "results/default-2"
    (tmp_path / "results" / "default-3").mkdir()   # taken, even without a run in it
    (tmp_path / "results" / "default-2" / "summary.json").unlink()
    (tmp_path / "results" / "default-2" / "checkpoint.h5").write_text("")  # an interrupted run
    assert cli.main(["run", "--set", "end_time=0.01"]) == 0
    assert str(fake_solver.calls[-1][1]) == "results/default-4"
    assert cli.main(["run", "--set", "end_time=0.01", "--force"]) == 0
    assert str(fake_solver.calls[-1][1]) == "results/default"
    assert cli.main(["run", "--set", "end_time=0.01", "--out", "results/default"]) == 2  # a finished run in the way


def test_no_arguments_runs_the_default_case(fake_solver):
    assert cli.main([]) == 0
    (case, out_dir), = fake_solver.calls
    assert case.name == "default"


def test_input_error_from_the_solver_removes_a_new_output_dir(fake_solver, tmp_path, capsys):
    fake_solver.fail = True
    assert cli.main(["run", "--out", "new"]) == 2
    assert capsys.readouterr().err == "error: solver.something = 1 is not allowed\n"
    assert not (tmp_path / "new").exists()
    (tmp_path / "old").mkdir()
    assert cli.main(["run", "--out", "old"]) == 2
    assert (tmp_path / "old").is_dir()


@pytest.mark.parametrize("verbose", [False, True])
def test_compiler_commands_are_debug_detail(fake_solver, capsys, verbose):
    """cffi lowers the root logger's level while it compiles FFCx's forms and logs the compiler's commands on it
    (distutils): they show only with -v, as debug lines; the package's own lines and other warnings always."""
    cli.setup_logging(types.SimpleNamespace(rank=0), verbose=verbose)
    root = logging.getLogger()
    level = root.level
    root.setLevel(logging.NOTSET)                     # as cffi's compile does
    root.info("x86_64-linux-gnu-gcc -shared libffcx_forms_0.o")
    root.setLevel(level)
    logging.getLogger("fenics_barring").info("mesh: 4736 elements")
    logging.getLogger("py.warnings").warning("a library's warning")
    out, err = capsys.readouterr()
    assert ("x86_64-linux-gnu-gcc" in out) == verbose
    assert "mesh: 4736 elements" in out and "warning: a library's warning" in err


def test_closing_summary_prints_each_entry_once_and_no_long_list():
    """The roundness spectrum (40 lines per kind) is summarised by its largest line and that line's order."""
    import re
    n = list(range(1, 41))
    compliance = [1e-17 * (k % 7) for k in n]
    compliance[22] = 5e-15   # n = 23
    roundness = {"harmonics": n, "period": 64, "nip_compliance": compliance, "outer_radius": [0.0] * 40,
                 "mass": [1e-18] * 40, "max_nip_compliance": max(compliance), "max_nip_compliance_n": 23,
                 "max_outer_radius": 0.0, "max_outer_radius_n": 1, "max_mass": 1e-18, "max_mass_n": 1}
    summary = {"case": "default", "steps": 537635, "wall_s": 41.2345678, "restarted_at": None,
               "settled_window_s": [0.2375, 1.0], "roundness": roundness, "samples": [0.5] * 25,
               "imperfection": {"cover_harmonics": [[9, 1e-7, 0.0]], "taper": "linear"}}
    lines = cli.summary_lines(summary)
    keys = [line.split(":")[0] for line in lines]
    assert sorted(keys) == sorted(k for k, v in summary.items() if v is not None)
    for line in lines:
        assert len(re.findall(r"[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?", line)) <= cli.SUMMARY_LIST_MAX + 4, line
    text = "\n".join(lines)
    assert "steps: 537635" in text and "wall_s: 41.23" in text
    assert "nip compliance 5e-15 at n = 23" in text and "mesh period 64" in text
    assert "samples: 25 values" in text
    assert "settled_window_s: [0.2375, 1]" in text
