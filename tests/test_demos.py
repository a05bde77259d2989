"""The Jupyter demos in demos/: each jupytext script (light format) is in sync with its paired
notebook, and each notebook runs to the end and writes its figures.

The notebooks are executed with nbclient on a kernel of *this* interpreter (the venv): the
system's ``python3`` kernel spec runs /usr/bin/python3, which lacks the venv's packages, so a
kernel spec ``fenics-barring`` (the name the notebooks ask for) pointing to ``sys.executable``
is put first on JUPYTER_PATH for the rest of the test run. Without nbclient/ipykernel the script is run with
the same interpreter instead. Each demo writes under FB_DEMO_OUT (here a temporary directory of
its own); the demos run in the background from the test run's first one-process test on, each on one rank
(coarse mesh) in a slot of the background work (tests/conftest.py, shared with the default runs), and their tests
read them last.
"""

import json
import math
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from tests.conftest import BACKGROUND_SLOTS

jupytext = pytest.importorskip("jupytext")
nbformat = pytest.importorskip("nbformat")

DEMOS_DIR = Path(__file__).resolve().parents[1] / "demos"
KERNEL = "fenics-barring"

#: demo name -> files (relative to FB_DEMO_OUT) it must write, non-empty
OUTPUTS = {
    "01_static_nip": ["run/summary.json", "run/timeseries.h5", "displacement.png", "free_response.png",
                      "nip_comparison.json"],
    "02_default_run": ["run/summary.json", "run/profiles.h5", "displacement.png", "waterfall.png",
                       "surface_harmonics.png", "cover_nip.png", "forced_resonance.json"],
    "03_nip_waves": ["run/profiles.h5", "profile.png", "release_fronts.png", "fronts.json"],
    "04_speed_sweep": ["sweep/omega_140.0/timeseries.h5", "sweep/omega_146.1/timeseries.h5",
                       "sweep/omega_152.0/timeseries.h5", "sweep_amplitude.png", "sweep_analysis.json",
                       "responses.png", "sweep_summary.json"],
    "05_cover_from_dma": ["raw_sets.png", "cover.toml", "cover.png", "predict-40C/stability_map.png", "maps.json",
                          "assess-40C/assessment.json", "assess-40C/report.md"],
    "06_mating_roll": ["mating_roll_windows.png", "windows.json"],
    "07_diameter_ratio": ["ratio_map.png", "checks.png", "ratio_choice.json"],
}


def test_every_demo_is_listed():
    assert sorted(p.stem for p in DEMOS_DIR.glob("[0-9]*.py")) == sorted(OUTPUTS)
    assert sorted(p.stem for p in DEMOS_DIR.glob("[0-9]*.ipynb")) == sorted(OUTPUTS)


def _cells(nb):
    return [(c.cell_type, c.source.strip()) for c in nb.cells]


@pytest.mark.parametrize("name", sorted(OUTPUTS))
def test_notebook_is_in_sync_with_its_script(name):
    """`jupytext --to ipynb demos/NAME.py` has been run after the last edit of the script."""
    script = jupytext.read(DEMOS_DIR / f"{name}.py")
    notebook = nbformat.read(DEMOS_DIR / f"{name}.ipynb", as_version=4)
    assert script.metadata["jupytext"]["formats"] == "ipynb,py:light"
    assert notebook.metadata.get("jupytext", {}).get("formats") == "ipynb,py:light"
    assert notebook.metadata["kernelspec"]["name"] == KERNEL
    assert _cells(notebook) == _cells(script), f"demos/{name}.ipynb differs from demos/{name}.py: " \
        f"run .venv/bin/jupytext --to ipynb demos/{name}.py"
    for cell in notebook.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, "commit the notebook without outputs"


def _venv_kernel(root) -> str | None:
    """The kernel name to execute with (a kernel spec of this interpreter, put first on JUPYTER_PATH for the rest
    of the test run), or None without nbclient/ipykernel."""
    try:
        import ipykernel  # noqa: F401
        import nbclient  # noqa: F401
        from jupyter_client.kernelspec import KernelSpecManager
    except ImportError:
        return None
    spec_dir = root / "kernels" / KERNEL
    spec_dir.mkdir(parents=True)
    (spec_dir / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-Xfrozen_modules=off", "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "Python 3 (fenics_barring .venv, test)", "language": "python",
        "env": {"PYDEVD_DISABLE_FILE_VALIDATION": "1"}}))
    os.environ["JUPYTER_PATH"] = os.pathsep.join(filter(None, [str(root), os.environ.get("JUPYTER_PATH")]))
    spec = KernelSpecManager().get_kernel_spec(KERNEL)
    assert spec.argv[0] == sys.executable, spec.argv  # the notebooks run on the venv's interpreter
    return KERNEL


#: the order the demos start in: the longest first (demo 05 compiles the kernels of its fitted cover
#: and runs an assessment), the others, on the default case's kernels, beside it
ORDER = ("05_cover_from_dma", "02_default_run", "04_speed_sweep", "01_static_nip", "03_nip_waves", "06_mating_roll",
         "07_diameter_ratio")


def _selected_demos(items) -> list[str]:
    """The demos whose test_demo_runs are among ``items``, in :data:`ORDER` (others after them)."""
    names = {item.callspec.params["name"] for item in items
             if getattr(item, "originalname", "") == "test_demo_runs" and hasattr(item, "callspec")}
    return sorted(names, key=lambda name: (ORDER.index(name) if name in ORDER else len(ORDER), name))


async def _notebooks(jobs: dict, kernel: str, slots) -> dict:
    """Execute the notebooks ``jobs`` (name -> (output directory, working directory)), each in one of ``slots`` (a
    threading semaphore; each kernel a process of its own); name -> the executed notebook, or the exception it
    raised."""
    import asyncio
    import contextlib

    from nbclient import NotebookClient

    @contextlib.asynccontextmanager
    async def gate():
        await asyncio.to_thread(slots.acquire)
        try:
            yield
        finally:
            slots.release()

    async def one(name, out, cwd):
        nb = jupytext.read(DEMOS_DIR / f"{name}.py")
        nb.metadata["kernelspec"] = {"name": kernel, "display_name": kernel, "language": "python"}
        client = NotebookClient(nb, kernel_name=kernel, timeout=900, startup_timeout=300,
                                resources={"metadata": {"path": str(cwd)}})
        async with gate():
            try:
                await client.async_execute(env={**os.environ, "FB_DEMO_OUT": str(out)})
            except Exception as err:  # reported by the demo's own test
                return err
            finally:
                nbformat.write(nb, out / f"{name}.executed.ipynb")  # for a look after a failure
        return nb

    done = await asyncio.gather(*(one(name, *dirs) for name, dirs in jobs.items()))
    return dict(zip(jobs, done))


def _scripts(jobs: dict, slots) -> dict:
    """Run the demo scripts ``jobs`` (as :func:`_notebooks`) with this interpreter, each in one of ``slots``; name ->
    None, or the AssertionError with the end of the output of a failed one."""
    env = dict(os.environ, MPLBACKEND="Agg")
    pending, running, results = list(jobs), {}, {}
    while pending or running:
        while pending and slots.acquire(blocking=not running):
            name = pending.pop(0)
            out, cwd = jobs[name]
            running[name] = subprocess.Popen([sys.executable, str(DEMOS_DIR / f"{name}.py")], cwd=cwd,
                                             env={**env, "FB_DEMO_OUT": str(out)}, stdout=subprocess.PIPE,
                                             stderr=subprocess.STDOUT, text=True)
        name = next(iter(running))
        proc = running.pop(name)
        output = proc.communicate(timeout=900)[0]
        slots.release()
        results[name] = None if proc.returncode == 0 else AssertionError(output[-3000:])
    return results


#: the test run's demo runs: a Future of name -> (output directory, executed notebook or None, exception or None)
_RUNS: dict = {}


def start(items, tmp_path_factory) -> None:
    """Start every demo whose test is among ``items`` in a background thread (tests/conftest.py calls this before the
    test run's first one-process test), each on one rank in a slot of the background work."""
    import asyncio
    from concurrent.futures import ThreadPoolExecutor

    if "future" in _RUNS:
        return
    names = _selected_demos(items)
    root = tmp_path_factory.mktemp("demos")
    kernel = _venv_kernel(tmp_path_factory.mktemp("jupyter"))
    jobs = {}
    for name in names:
        (root / name / "out").mkdir(parents=True)
        jobs[name] = (root / name / "out", root / name)

    def run():
        if kernel is None:  # no nbclient/ipykernel: the scripts, with the same interpreter
            return {name: (jobs[name][0], None, err) for name, err in _scripts(jobs, BACKGROUND_SLOTS).items()}
        done = asyncio.run(_notebooks(jobs, kernel, BACKGROUND_SLOTS))
        return {name: (jobs[name][0], None, nb) if isinstance(nb, Exception) else (jobs[name][0], nb, None)
                for name, nb in done.items()}

    pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="demos")
    _RUNS["future"] = pool.submit(run)
    pool.shutdown(wait=False)


@pytest.fixture(scope="module")
def executed(request, tmp_path_factory):
    """name -> (output directory, executed notebook or None, exception or None) of every demo of this test run
    runs (started by :func:`start`, or here if it was not)."""
    start(request.session.items, tmp_path_factory)
    return _RUNS["future"].result()


def prose(name) -> str:
    """The markdown of demo ``name``: its comment lines, without the ``# ``, joined into one line of text."""
    lines = (DEMOS_DIR / f"{name}.py").read_text().splitlines()
    return " ".join(line[2:] for line in lines if line.startswith("# ")).replace("−", "-")


def prose_numbers(name, pattern) -> list[float]:
    """The numbers ``pattern`` (a regex with groups) reads from the demo's prose; the prose must hold it once."""
    (match,) = re.findall(pattern, prose(name))
    return [float(v) for v in (match if isinstance(match, tuple) else (match,))]


NUMBER = r"(-?\d+\.?\d*)"
#: the prose of demos 02, 03 and 05 that their runs are held to (test_demo_runs)
AMPLITUDES = rf"beats \(this run: {NUMBER}, {NUMBER} and {NUMBER} µm at 0.35, 0.45 and 0.55 s\)"
FRONTS = (rf"\(30 %\) travels a little below the Rayleigh/shear speed \(≈ {NUMBER}–{NUMBER} c_d\), its leading part "
          rf"\(10 %\) at ≈ {NUMBER}–{NUMBER} c_d")
ROOTS = (rf"went from {NUMBER} Hz, σ = {NUMBER} 1/s \(30 °C\) to {NUMBER} Hz, σ = {NUMBER} 1/s \(40 °C\)"
         rf".* ω\*_9 moved from {NUMBER} to {NUMBER} rad/s")


def readme_numbers(name) -> str:
    """The row of demo ``name`` in demos/README.md's table."""
    (row,) = [line for line in (DEMOS_DIR / "README.md").read_text().splitlines() if line.startswith(f"| `{name}`")]
    return row.replace("−", "-")


def test_the_prose_numbers_are_found():
    """The sentences test_demo_runs holds against the runs are in the demos (a cheap check of the patterns)."""
    static, freq = prose_numbers("01_static_nip", rf"run gives {NUMBER} µm and {NUMBER} Hz")
    f, N = prose_numbers("02_default_run", rf"this run: {NUMBER} Hz, N = {NUMBER}\)")
    assert N == pytest.approx(f / (146.1 / (2 * math.pi)), abs=0.01)   # the polygon number of the stated f
    sigmas = prose_numbers("04_speed_sweep", rf"this run: σ = {NUMBER}, {NUMBER} and {NUMBER} 1/s")
    lines = prose_numbers("04_speed_sweep", rf"this run: {NUMBER}, {NUMBER} and {NUMBER} µm")
    assert max(sigmas) < 0 and lines[1] == max(lines)   # the prose says: all decay, the line peaks at 146.1
    assert len(prose_numbers("02_default_run", AMPLITUDES)) == 3
    lo30, hi30, lo10, hi10 = prose_numbers("03_nip_waves", FRONTS)
    assert lo30 < hi30 < lo10 < hi10 < 1    # the leading part runs faster than the bulk, both below c_d
    f30, s30, f40, s40, w30, w40 = prose_numbers("05_cover_from_dma", ROOTS)
    assert f40 < f30 and w40 < w30 and max(s30, s40) < 0   # the warmer cover: softer, its resonance lower, stable
    # the polygon number's speed 2π f/9 lies within 1 % of each resonance peak of the band N = 9
    assert 2 * math.pi * f30 / 9 == pytest.approx(w30, rel=0.01) and 2 * math.pi * f40 / 9 == pytest.approx(w40, rel=0.01)


def test_the_demos_readme_quotes_the_demos():
    """demos/README.md's table quotes each demo's own numbers (its prose, held to the runs by test_demo_runs)."""
    static, freq = prose_numbers("01_static_nip", rf"run gives {NUMBER} µm and {NUMBER} Hz")
    assert f"({static:.2f} µm) and nipped vertical eigenfrequency ({freq:.1f} Hz)" in readme_numbers("01_static_nip")
    f, N = prose_numbers("02_default_run", rf"this run: {NUMBER} Hz, N = {NUMBER}\)")
    assert f"dominant frequency {f:.2f} Hz and polygon number N = f/f_r = {N:.2f}" in readme_numbers("02_default_run")
    lo30, hi30, lo10, hi10 = prose_numbers("03_nip_waves", FRONTS)
    c_d = 792.0   # m/s, the coarse cover's dilatational speed the README quotes
    assert f"c_d = {c_d:.0f} m/s" in readme_numbers("03_nip_waves")
    v30, v10 = (float(v) for v in re.findall(rf"≈ {NUMBER} m/s at (?:30|10) %", readme_numbers("03_nip_waves")))
    assert lo30 - 0.01 <= v30 / c_d <= hi30 + 0.01 and lo10 - 0.01 <= v10 / c_d <= hi10 + 0.01
    sigmas = prose_numbers("04_speed_sweep", rf"this run: σ = {NUMBER}, {NUMBER} and {NUMBER} 1/s")
    lines = prose_numbers("04_speed_sweep", rf"this run: {NUMBER}, {NUMBER} and {NUMBER} µm")
    row = readme_numbers("04_speed_sweep")
    assert f"({', '.join(f'{v:.2f}' for v in lines[:2])} and {lines[2]:.2f} µm" in row
    lo, hi = (float(v) for v in re.search(rf"σ = {NUMBER} … {NUMBER} 1/s", row).groups())
    assert round(max(sigmas), 1) == lo and round(min(sigmas), 1) == hi


@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(OUTPUTS))
def test_demo_runs(name, executed):
    out, nb, error = executed[name]
    if error is not None:
        raise error
    for rel in OUTPUTS[name]:
        path = out / rel
        assert path.is_file() and path.stat().st_size > (1000 if path.suffix == ".png" else 0), path
    if nb is not None:
        images = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if "image/png" in o.get("data", {})]
        assert images, "the notebook displayed no figure"
        errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.get("output_type") == "error"]
        assert not errors
    # the physics each demo shows, loosely (coarse mesh)
    if name == "01_static_nip":
        res = json.loads((out / "nip_comparison.json").read_text())
        assert 64.0 < res["explicit"]["static_displacement_um"] < 70.0
        assert 190.0 < res["explicit"]["vertical_frequency_hz"] < 215.0
        assert res["explicit"]["vertical_frequency_hz"] == pytest.approx(
            res["static_placement0"]["vertical_frequency_hz"], rel=0.01)
        static, freq = prose_numbers(name, rf"run gives {NUMBER} µm and {NUMBER} Hz")
        assert static == pytest.approx(res["explicit"]["static_displacement_um"], abs=0.01)
        assert freq == pytest.approx(res["explicit"]["vertical_frequency_hz"], abs=0.05)
    elif name == "02_default_run":
        res = json.loads((out / "forced_resonance.json").read_text())
        assert res["polygon_number"] == pytest.approx(9.0, abs=0.3)
        f, N = prose_numbers(name, rf"this run: {NUMBER} Hz, N = {NUMBER}\)")
        assert f == pytest.approx(res["dominant_frequency_hz"], abs=0.01)
        assert N == pytest.approx(res["polygon_number"], abs=0.01)
        assert prose_numbers(name, AMPLITUDES) == pytest.approx(res["amplitude_um"], abs=0.01)
    elif name == "03_nip_waves":
        res = json.loads((out / "fronts.json").read_text())
        for speed in res["front_speed_by_threshold"].values():
            assert 0.2 * res["c_d"] < speed < 1.1 * res["c_d"]
        lo30, hi30, lo10, hi10 = prose_numbers(name, FRONTS)   # "≈": the two directions' mean, to 0.01 c_d
        assert lo30 - 0.01 <= res["front_speed_by_threshold"]["0.3"] / res["c_d"] <= hi30 + 0.01
        assert lo10 - 0.01 <= res["front_speed_by_threshold"]["0.1"] / res["c_d"] <= hi10 + 0.01
    elif name == "04_speed_sweep":
        res = json.loads((out / "sweep_summary.json").read_text())
        assert [r["omega"] for r in res["runs"]] == [140.0, 146.1, 152.0]
        assert 200.0 < res["fn_hz"] < 220.0
        sigmas = prose_numbers(name, rf"this run: σ = {NUMBER}, {NUMBER} and {NUMBER} 1/s")
        lines = prose_numbers(name, rf"this run: {NUMBER}, {NUMBER} and {NUMBER} µm")
        assert sigmas == pytest.approx([r["sigma_per_s"] for r in res["runs"]], abs=0.01)
        assert lines == pytest.approx([r["forced_line_um"] for r in res["runs"]], abs=0.01)
    elif name == "05_cover_from_dma":
        cold, warm = json.loads((out / "maps.json").read_text())
        assert 195.0 < warm["core_freq_hz"] < cold["core_freq_hz"] < 215.0  # the warmer cover is softer at f_n
        f30, s30, f40, s40, w30, w40 = prose_numbers(name, ROOTS)
        assert [f30, s30, w30] == pytest.approx([cold["core_freq_hz"], cold["core_sigma"], cold["peak_N9"]], abs=0.01)
        assert [f40, s40, w40] == pytest.approx([warm["core_freq_hz"], warm["core_sigma"], warm["peak_N9"]], abs=0.01)
        assert json.loads((out / "assess-40C" / "assessment.json").read_text())["verdict"] == "no barring"
    elif name == "06_mating_roll":
        res = json.loads((out / "windows.json").read_text())
        # the pair's modes: two masses on their supports joined by the static nip stiffness (closed form)
        M, k, m_l, k_l, k_n = (res["two_mass"][key] for key in ("M", "k", "m_l", "k_l", "k_n"))
        tr, det = (k + k_n) / M + (k_l + k_n) / m_l, ((k + k_n) * (k_l + k_n) - k_n ** 2) / (M * m_l)
        w2 = sorted([0.5 * tr - math.sqrt(0.25 * tr ** 2 - det), 0.5 * tr + math.sqrt(0.25 * tr ** 2 - det)])
        assert [m["f_hz"] for m in res["modes"]] == pytest.approx([math.sqrt(w) / (2 * math.pi) for w in w2], rel=1e-9)
        assert [m["shape"] for m in res["modes"]] == ["coupled", "coupled"]
        # the fixed roll's N = 9 window is gone on the support; the mating mode opens N = 12 near 140 rad/s
        assert any(w["N"] == 9 for w in res["windows"]["fixed core"])
        assert not any(w["N"] == 9 for key in ("sprung core", "sprung mating") for w in res["windows"][key])
        assert any(w["N"] == 12 and w["lo"] <= 141.0 <= w["hi"] for w in res["windows"]["sprung mating"])
    elif name == "07_diameter_ratio":
        res = json.loads((out / "ratio_choice.json").read_text())
        # the lever: no ratio's nearest window lies further from the operating speed; the predictor decays there
        assert res["clearance"] == max(res["clearances"]) > 0
        assert all(p["sigma"] < 0 for p in res["predicted_at_best"])
        # the explicit confirmation at the operating speed: equal rolls bar, the best ratio does not
        runs = res["explicit_at_op"]
        assert runs["1.000"]["explicit_sigma"] > 0 > runs[f"{res['best_ratio']:.3f}"]["explicit_sigma"]
