"""fenics_barring.plots and the ``plot`` command on synthetic run and sweep directories."""

import json
import subprocess
import sys

import h5py
import numpy as np
import pytest

from fenics_barring import analysis, config, io, plots
from fenics_barring.errors import InputError

R = 0.21
L = 2 * np.pi * R
OMEGA = 146.1
FN = 210.0
C_D = 792.0
REMOVAL = 0.4  # s


def make_case():
    return config.load_case("default", [f"contact.removal_time={REMOVAL}"])


def write_run(run_dir, omega=OMEGA, growth=3.0, end=0.5, dt=1e-4, profiles=True, fn=FN):
    """A run directory like run_case writes: timeseries.h5, summary.json, and profiles.h5."""
    case = make_case()
    run_dir.mkdir(parents=True, exist_ok=True)
    t = np.arange(0.0, end, dt)
    ramp = np.clip(t / case.load.ramp_time, 0.0, 1.0)
    w = omega * ramp
    nipped = t < REMOVAL
    y = -70e-6 * ramp * nipped + 1e-7 * np.exp(growth * t) * np.sin(2 * np.pi * FN * t)
    ee = 1.7 * ramp**2 * nipped + 1e-3 * np.sin(2 * np.pi * FN * t) ** 2
    ecd = 0.05 * t
    ew = ee + ecd
    cols = {"t": t, "theta": np.cumsum(w) * dt, "omega": w, "y": y, "ydot": np.gradient(y, t),
            "contact_force": 50e3 * ramp * nipped, "n_contact": np.where(nipped, 20, 0),
            "nip_half_width": np.where(nipped, 3.2e-3, 0.0), "penetration": np.zeros_like(t),
            "EE": ee, "ECD": ecd, "EV": 1e-4 * t, "EKE": 1e-3 * np.cos(2 * np.pi * FN * t) ** 2,
            "EW": ew, "EW_load": ew, "EW_drive": 0 * t, "EPW": -1e-4 * t, "ETOT": 1e-5 * np.sin(t),
            "rel_error": 1e-4 * (1 + np.sin(t))}
    io.write_time_series(run_dir / "timeseries.h5", cols, case)
    summary = {"case": case.name, "final_time": float(t[-1]), "max_rel_energy_error": 2e-4}
    if fn is not None:
        summary["vertical_frequency_hz"] = fn
    io.write_json(run_dir / "summary.json", summary)
    if profiles:
        write_profiles(run_dir / "profiles.h5", lambda tq: np.interp(tq, t, y))
    return case


def write_profiles(path, core_y):
    """A burst of nipped profiles around 0.3 s with nip waves at ±c_d, and two after contact removal.

    Body-frame displacements as fenics_barring.io.ProfileWriter writes them: they include
    the core's translation core_y(t) (m), which the plots subtract again.
    """
    rng = np.random.default_rng(0)
    n = 1200
    s = np.sort(np.mod(np.arange(n) * L / n + rng.uniform(-0.2, 0.2, n) * L / n, L))
    per = lambda x: (x + 0.5 * L) % L - 0.5 * L  # noqa: E731
    t_burst = 0.3 + np.arange(6) * 2e-5
    rows = []
    for t in t_burst:
        s_nip = 0.5 - OMEGA * R * (t - 0.3)
        u = 3e-6 - 60e-6 * np.exp(-(per(s - s_nip) / 3e-3) ** 2)
        u += 2e-6 * np.exp(-(per(s - 0.5 - C_D * (t - 0.29995)) / 2e-3) ** 2)
        u -= 1.5e-6 * np.exp(-(per(s - 0.5 + C_D * (t - 0.29995)) / 2e-3) ** 2)
        rows.append(u)
    t_after = np.array([0.42, 0.49])
    for t in t_after:
        rows.append(3.5e-6 - 0.1e-6 * (t - 0.42) + 1e-6 * np.cos(9 * s / R) + 0.05e-6 * rng.normal(size=n))
    times = np.concatenate([t_burst, t_after])
    omega = np.where(times < REMOVAL, OMEGA, 0.0)
    # θ that puts the nip (s = R((-π/2 - θ) mod 2π)) where the profiles have it
    theta = -0.5 * np.pi - (0.5 - OMEGA * R * (times - 0.3)) / R
    rows = np.array(rows) + analysis.core_translation_radial(s, theta, core_y(times), R)
    with h5py.File(path, "w") as h5:  # the layout of fenics_barring.io.ProfileWriter
        h5["t"] = times
        h5["s"] = s
        h5["ur"] = np.array(rows)
        h5["omega"] = omega
        h5["theta"] = theta
        h5.attrs["outer_radius"] = R


def run_plot(*args):
    return subprocess.run([sys.executable, "-m", "fenics_barring", "plot", *map(str, args)],
                          capture_output=True, text=True, timeout=120)


def assert_files(out_dir, stems, formats=("png", "pdf")):
    for stem in stems:
        for fmt in formats:
            path = out_dir / f"{stem}.{fmt}"
            assert path.exists() and path.stat().st_size > 1000, path


@pytest.mark.slow
def test_plot_run_directory(tmp_path):
    run = tmp_path / "run"
    write_run(run)
    result = run_plot(run)
    assert result.returncode == 0, result.stderr
    out = run / "plots"
    assert_files(out, ["displacement", "waterfall", "energy", "profile", "fronts", "pattern"])
    info = json.loads((out / "analysis.json").read_text())
    assert info["dominant_frequency_hz"] == pytest.approx(FN, abs=1.0)
    assert info["pattern"][0]["dominant"] == 9
    assert info["pattern"][0]["amplitudes_um"][0] < 0.05  # the core's translation (n = 1) was subtracted
    assert info["profile"]["nipped"] and info["profile"]["nip_s"] == pytest.approx(0.5, abs=0.01)
    speeds = info["profile"]["front_speeds"]
    for d in ("1", "-1"):
        assert speeds[d]["speed_material"] == pytest.approx(C_D, rel=0.03)
    assert "wrote" in result.stdout


@pytest.mark.slow
def test_plot_without_profiles_skips_with_a_message(tmp_path):
    run = tmp_path / "run"
    write_run(run, profiles=False, end=0.3)
    out = tmp_path / "figs"
    paths = plots.plot_dir(run, out, formats=["png"])
    names = {p.name for p in paths}
    assert names == {"displacement.png", "waterfall.png", "energy.png"}


@pytest.mark.slow
def test_plot_sweep_json_and_fn_marks(tmp_path):
    sweep = tmp_path / "sweep"
    omegas = [140.0, 143.0, 146.1, 149.0, 152.0]
    for w in omegas:
        write_run(sweep / f"omega_{w:.2f}", omega=w, profiles=False, end=0.1, dt=5e-4)
    amp = {"12.0": [1e-6, 2e-6, 8e-6, 2.5e-6, 1e-6], "15.0": [1.5e-6, 3e-6, 12e-6, 3e-6, 1.2e-6]}
    (sweep / "sweep.json").write_text(json.dumps({"omega": omegas, "amplitude": amp}))
    result = run_plot(sweep, "--out", tmp_path / "out")
    assert result.returncode == 0, result.stderr
    assert_files(tmp_path / "out", ["sweep_amplitude"])
    info = json.loads((tmp_path / "out" / "sweep_analysis.json").read_text())
    assert info["fn_hz"] == FN and "9" in info["omega_N"]
    assert info["omega_N"]["9"] == pytest.approx(2 * np.pi * FN / 9)


def test_plot_sweep_from_run_directories(tmp_path):
    sweep = tmp_path / "sweep"
    for w, g in ((140.0, 1.0), (146.1, 5.0), (152.0, 1.5)):
        write_run(sweep / f"omega_{w:.2f}", omega=w, growth=g, profiles=False, end=0.5, fn=None)
    paths = plots.plot_dir(sweep, tmp_path / "out", formats=["png"], times=[0.2, 0.3], fn=205.0)
    assert [p.name for p in paths] == ["sweep_amplitude.png"]
    omega, amps, source = plots.read_sweep(sweep, times=[0.2, 0.3])
    assert omega == pytest.approx([140.0, 146.1, 152.0]) and "run directories" in source
    assert amps[0.3][1] == pytest.approx(1e-7 * np.exp(5.0 * 0.3), rel=0.05)


def test_plot_sweep_csv(tmp_path):
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    (sweep / "sweep.csv").write_text("omega,amp_12s,amp_15s\n146.1,8e-6,1.2e-5\n140,1e-6,2e-6\n")
    omega, amps, _ = plots.read_sweep(sweep)
    assert omega.tolist() == [140.0, 146.1] and amps[15.0].tolist() == [2e-6, 1.2e-5]
    paths = plots.plot_dir(sweep, None, formats=["png"], fn=210.0)
    assert paths[0] == sweep / "plots" / "sweep_amplitude.png"


def test_missing_directory_is_one_line_error(tmp_path):
    result = run_plot(tmp_path / "nope")
    assert result.returncode == 2
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "no such run or sweep directory" in lines[0]


def test_empty_directory_is_one_line_error(tmp_path):
    with pytest.raises(InputError, match="holds no timeseries.h5"):
        plots.plot_dir(tmp_path)


def annulus(r_in=0.203, r_out=0.21, n_theta=180, n_r=3):
    """A structured annulus triangulation: points (n, 2) and triangles (m, 3)."""
    th = np.linspace(0, 2 * np.pi, n_theta, endpoint=False)
    r = np.linspace(r_in, r_out, n_r)
    pts = np.array([(ri * np.cos(t), ri * np.sin(t)) for ri in r for t in th])
    tris = []
    for i in range(n_r - 1):
        for j in range(n_theta):
            a, b = i * n_theta + j, i * n_theta + (j + 1) % n_theta
            c, d = a + n_theta, b + n_theta
            tris += [(a, b, d), (a, d, c)]
    return pts, np.array(tris)


@pytest.mark.slow
def test_render_cover(tmp_path):
    pts, tris = annulus()
    theta = np.arctan2(pts[:, 1], pts[:, 0])
    e_r = pts / np.linalg.norm(pts, axis=1)[:, None]
    disp = (5e-6 * np.cos(9 * theta))[:, None] * e_r
    centroids = pts[tris].mean(axis=1)
    vm = 1e6 * (1 + np.cos(9 * np.arctan2(centroids[:, 1], centroids[:, 0])))
    path = plots.render_cover(pts, tris, disp, vm, tmp_path / "cover.png", magnify=500, window_size=(400, 300))
    assert path.exists() and path.stat().st_size > 1000
    zoom = plots.render_cover(pts, tris, disp, vm, tmp_path / "nip.png", magnify=500, focus=(0.0, -0.21, 0.01),
                              lower=(0.0, -0.61, 0.4), title="synthetic", window_size=(400, 300))
    assert zoom.stat().st_size > 1000
    # in a child process, as when dolfinx is already imported (VTK would abort in-process)
    child = plots.render_cover(pts, tris, disp, vm, tmp_path / "child.png", magnify=500, window_size=(400, 300),
                               lower=(0.0, -0.61, 0.4), isolate=True)
    assert child.stat().st_size > 1000
    with pytest.raises(ValueError):
        plots.render_cover(pts, tris, disp, vm[:-1], tmp_path / "bad.png")


def nipped_annulus(delta=60e-6, R=0.21, R_l=0.4):
    """An annulus on a core lowered by ``delta`` (m) onto the lower cylinder, its outer nodes
    that would lie inside the cylinder moved along their ray from the core centre onto it
    (contact gap 0, as the kinematic contact leaves them). Returns X (on the core), triangles,
    U, the core centre and the cylinder (c_x, c_y, R_l)."""
    pts, tris = annulus(r_out=R, n_theta=2000)
    o = np.array([0.0, -delta])
    c = np.array([0.0, -(R + R_l)])
    X = pts + o
    x = X.copy()
    e = pts / np.linalg.norm(pts, axis=1)[:, None]
    b = e @ (o - c)
    inside = np.linalg.norm(X - c, axis=1) < R_l
    x[inside] = o + (-b[inside] - np.sqrt(b[inside] ** 2 - (o - c) @ (o - c) + R_l**2))[:, None] * e[inside]
    assert inside.sum() >= 5
    return X, tris, x - X, o, (*c, R_l)


def assert_dent_clear(scene, centre, lower):
    """On the geometry handed to the plotter: every drawn boundary node lies on the core's side
    of the drawn lower cylinder (along its ray from the core centre) and some touch it."""
    o = np.asarray(centre)
    curve = scene["lower"] - o
    phi_c, r_c = np.arctan2(curve[:, 1], curve[:, 0]), np.linalg.norm(curve, axis=1)
    order = np.argsort(phi_c)
    nodes = np.unique(scene["surface"].reshape(-1, 2), axis=0) - o
    phi, r = np.arctan2(nodes[:, 1], nodes[:, 0]), np.linalg.norm(nodes, axis=1)
    seen = (phi > phi_c.min()) & (phi < phi_c.max())
    assert seen.sum() >= 5
    room = np.interp(phi[seen], phi_c[order], r_c[order]) - r[seen]   # drawn gap along the ray, m
    assert room.min() >= -1e-9, f"the drawn dent crosses the drawn cylinder by {-room.min():.3g} m"
    assert room.min() < 1e-6                                          # and touches it
    # the check can fail: a circle of radius R_l moved up to touch the drawn dent (a cylinder drawn
    # at M times its approach, not mapped like the cover) is crossed on both sides of the nip
    c, R_l = np.asarray(lower[:2]), lower[2]
    down = (c - o) / np.linalg.norm(c - o)
    bottom = np.argmax(nodes @ down / r)                                # the node on the ray towards c
    moved = r[bottom] + R_l
    assert np.linalg.norm(nodes - moved * down, axis=1).min() < R_l - 1e-5


def test_render_draws_the_lower_cylinder_as_magnified_as_the_dent():
    X, tris, U, o, lower = nipped_annulus()
    scene = plots.render_scene(X, tris, U, 100.0, o, lower)
    assert_dent_clear(scene, o, lower)
    # the drawn nip dent is 100 times the true one
    bottom = np.argmin(X[:, 1])
    assert np.linalg.norm(scene["points"][bottom] - o) == pytest.approx(0.21 - 100 * 60e-6, abs=1e-9)
    # a gap is drawn magnified too: the cylinder 10 µm below the undeformed roll is drawn 1 mm below
    far = plots.render_scene(X - o, tris, 0 * U, 100.0, (0.0, 0.0), (0.0, -(0.21 + 0.4 + 1e-5), 0.4))
    assert far["lower"][:, 1].max() == pytest.approx(-0.21 - 1e-3, abs=1e-8)



def test_render_of_an_imperfect_roll_magnifies_the_imperfection_with_the_dent():
    """A 5 µm 9-hump cover with a hump in the nip, nipped: the frame built from its snapshot
    draws the dent touching, not crossing, the drawn cylinder; drawn about the imperfect
    reference (the imperfection not magnified) it would cross it by about (M - 1) a."""
    from fenics_barring import imperfections
    a, M, delta = 5e-6, 100.0, 40e-6
    case = config.load_case("default", [f"imperfection.cover_harmonics=[[9, {a}, {np.pi / 2}]]"])
    g = case.geometry
    pts, tris = annulus(r_in=g.inner_radius, r_out=g.outer_radius, n_theta=2000)
    Xp = imperfections.reference_geometry(pts, case.imperfection, g.inner_radius, g.outer_radius)
    c0 = imperfections.lower_centre(0.0, case.imperfection, g.outer_radius, g.lower_radius)
    drop = imperfections.touching_drop(Xp[np.hypot(*pts.T) > g.outer_radius - 1e-9], c0, g.lower_radius)
    assert drop == pytest.approx(a, rel=1e-3)            # the hump points down: the cylinder is lowered by a
    o, c = np.array([0.0, -delta]), np.array([0.0, -(g.outer_radius + g.lower_radius) - drop])
    x = Xp + o
    e = (x - o) / np.linalg.norm(x - o, axis=1)[:, None]
    b = e @ (o - c)
    inside = np.linalg.norm(x - c, axis=1) < g.lower_radius
    assert inside.sum() >= 5
    x[inside] = o + (-b[inside] - np.sqrt(b[inside] ** 2 - (o - c) @ (o - c) + g.lower_radius**2))[:, None] * e[inside]
    snapshot = {"points": Xp, "triangles": tris, "displacement_body": x - Xp, "displacement_lab": x - Xp,
                "von_mises": np.zeros(len(tris)), "t": 0.0}
    frame = plots.cover_frame(snapshot, case)
    np.testing.assert_allclose(frame["centre"], o, rtol=0, atol=1e-15)
    np.testing.assert_allclose(frame["lower"], (*c, g.lower_radius), rtol=0, atol=1e-12)
    scene = plots.render_scene(frame["mesh_points"], tris, frame["displacement"], M, frame["centre"], frame["lower"])
    assert_dent_clear(scene, frame["centre"], frame["lower"])
    old = plots.render_scene(Xp + o, tris, x - Xp - o, M, o, frame["lower"])
    with pytest.raises(AssertionError, match="crosses the drawn cylinder by"):
        assert_dent_clear(old, o, frame["lower"])

def test_displacement_plot_zooms_on_the_nipped_phase(tmp_path, monkeypatch):
    """After the contact removal the core drops about 1 mm: the nipped µm vibration gets its own panel."""
    case = write_run(tmp_path / "run", profiles=False)
    cols = io.read_time_series(tmp_path / "run" / "timeseries.h5")
    cols["y"] = cols["y"] - 1e-3 * (cols["t"] >= REMOVAL)
    figures = []
    monkeypatch.setattr(plots.time_series, "_save", lambda fig, *args: figures.append(fig) or [])
    plots.plot_displacement(cols, case, tmp_path, formats=("png",))
    axes = {ax.get_ylabel(): ax for ax in figures[0].axes}
    zoom, full = axes["nipped phase (µm)"], axes["core vertical displacement (µm)"]
    nipped = 1e6 * cols["y"][(cols["t"] >= case.load.ramp_time) & (cols["t"] < REMOVAL)]
    lo, hi = zoom.get_ylim()
    assert lo <= nipped.min() and nipped.max() <= hi and hi - lo < 2 * np.ptp(nipped)
    assert np.ptp(full.get_ylim()) > 10 * (hi - lo)
    # no removal within the run: no extra panel
    figures.clear()
    plots.plot_displacement({k: v[cols["t"] < REMOVAL] for k, v in cols.items()}, case, tmp_path, formats=("png",))
    assert "nipped phase (µm)" not in {ax.get_ylabel() for ax in figures[0].axes}


def test_a_profile_just_before_contact_removal_counts_as_nipped():
    """Profiles are taken one step after their record: the nearest sample decides, not the next one."""
    from fenics_barring.plots.surface import _nip_present
    cols = {"t": np.array([0.0, 1e-4, 2e-4]), "n_contact": np.array([5.0, 5.0, 0.0])}
    prof = {"t": np.array([1e-4 + 1.666e-6, 2e-4 + 1.666e-6])}
    assert _nip_present(prof, 0, cols, None) and not _nip_present(prof, 1, cols, None)


def test_plot_decimation_keeps_the_whole_record():
    """The min/max decimation of a long series covers its whole time span (the last partial bin too)."""
    from fenics_barring.plots.common import _minmax
    t = np.linspace(0.0, 1.0, 9957)
    y = np.sin(200 * t)
    tt, yy = _minmax(t, y, bins=2000)
    assert tt.size <= 2 * 2000 and tt[-1] > 0.999 and tt[0] < 1e-3
    assert yy.max() == y.max() and yy.min() == y.min()


@pytest.mark.slow
def test_pattern_history_separates_a_growing_pattern_from_the_nip(tmp_path):
    """Nipped profiles every 10 ms: a 9-hump pattern growing at 0.5 µm/s against the stated
    harmonic's phase, under a travelling 60 µm nip dent whose own 9th harmonic is larger."""
    run = tmp_path / "run"
    write_run(run, profiles=False, end=0.5)
    case = make_case()
    times = np.arange(0.06, REMOVAL, 0.01)
    n = 3000
    s = np.arange(n) * L / n
    per = lambda x: (x + 0.5 * L) % L - 0.5 * L  # noqa: E731
    theta = OMEGA * times
    s_nip = analysis.nip_body_coordinate(theta, R, L)
    rows = [-0.5e-6 * tk * np.cos(9 * s / R) - 60e-6 * np.exp(-(per(s - sn) / 3e-3) ** 2)
            for tk, sn in zip(times, s_nip)]
    with h5py.File(run / "profiles.h5", "w") as h5:
        h5["t"], h5["s"], h5["ur"], h5["theta"] = times, s, np.array(rows), theta
        h5["omega"] = np.full(times.size, OMEGA)
        h5.attrs["outer_radius"] = R
        h5.attrs["core_translation_removed"] = True
    out = tmp_path / "figs"
    paths = plots.plot_dir(run, out, formats=["png"])
    assert out / "pattern_history.png" in paths
    info = json.loads((out / "analysis.json").read_text())["pattern_history"]
    assert info["order"] == 9 and case.imperfection.cover_harmonics[0][0] == 9
    fit = info["growth_fit"]
    assert fit["rate_linear"] == pytest.approx(0.5e-6, rel=0.02) and fit["r2_linear"] > 0.999
    along = np.array(info["along_stated_um"])
    t = np.array(info["t_s"])
    np.testing.assert_allclose(along, -0.5 * t, atol=0.005)   # against the stated harmonic: negative


def _amplitude_panel_labels(cols, tmp_path, monkeypatch):
    """The legend entries of the amplitude panel of plot_displacement for the time series ``cols``."""
    figures = []
    monkeypatch.setattr(plots.time_series, "_save", lambda fig, *args: figures.append(fig) or [])
    plots.plot_displacement(cols, make_case(), tmp_path, formats=("png",))
    panel = next(ax for ax in figures[0].axes if ax.get_ylabel() == "amplitude (µm)")
    return [text.get_text() for text in panel.get_legend().get_texts()]


def _nipped_series(vibration):
    """A nipped record of the default case (ramp 0.05 s, contact removed at REMOVAL): y = static + vibration(t)."""
    t = np.arange(0.0, REMOVAL, 1e-4)
    ramp = np.clip(t / 0.05, 0.0, 1.0)
    return {"t": t, "y": -70e-6 * ramp + vibration(t), "omega": OMEGA * ramp}


def test_a_growth_rate_is_drawn_only_where_it_fits(tmp_path, monkeypatch):
    """An exponentially growing vibration: its rate is drawn; noise of constant level: the figure says that
    nothing grows exponentially, and no rate is drawn (R² below analysis.FIT_R2_MIN)."""
    sigma = 4.0
    rng = np.random.default_rng(1)
    growing = _nipped_series(lambda t: 1e-7 * np.exp(sigma * t) * np.sin(2 * np.pi * FN * t))
    labels = _amplitude_panel_labels(growing, tmp_path, monkeypatch)
    drawn = [label for label in labels if label.startswith("exp: σ = ")]
    assert len(drawn) == 1, labels
    assert float(drawn[0].split("=")[1].split()[0]) == pytest.approx(sigma, rel=0.05)
    assert not any("no exponential growth" in label for label in labels)

    # narrow-band noise: a 210 Hz vibration with a random amplitude and phase every 20 ms
    segment = lambda t: (t / 0.02).astype(int)  # noqa: E731
    amp, phase = np.abs(rng.normal(size=40)), rng.uniform(0, 2 * np.pi, 40)
    noise = _nipped_series(lambda t: 1e-6 * amp[segment(t)] * np.sin(2 * np.pi * FN * t + phase[segment(t)]))
    labels = _amplitude_panel_labels(noise, tmp_path, monkeypatch)
    assert not any(label.startswith(("exp: σ", "linear:", "free vibration")) for label in labels), labels
    assert any("no exponential growth" in label and f"< {analysis.FIT_R2_MIN:g}" in label for label in labels)
    assert any("no damped free vibration + steady 9 f_r line fits" in label for label in labels)


def test_a_steady_forced_line_beside_a_decaying_free_vibration_is_drawn_with_both_numbers(tmp_path, monkeypatch):
    """The default run's kind of record: a free vibration 3 Hz below 9 f_r decaying at 1.7 1/s beside a steady
    3 µm line at 9 f_r. Its beating envelope grows nowhere; the fit names the line's amplitude and σ."""
    f9 = 9 * OMEGA / (2 * np.pi)
    cols = _nipped_series(lambda t: 2e-6 * np.exp(-1.7 * t) * np.cos(2 * np.pi * (f9 - 3.0) * t)
                          + 3e-6 * np.sin(2 * np.pi * f9 * t))
    labels = _amplitude_panel_labels(cols, tmp_path, monkeypatch)
    steady, = [label for label in labels if label.startswith("steady 9 f_r line")]
    assert float(steady.split(":")[1].split()[0]) == pytest.approx(3.0, rel=0.01)
    free, = [label for label in labels if label.startswith("free vibration")]
    assert float(free.split("σ =")[1].split()[0]) == pytest.approx(-1.7, rel=0.02)
    assert not any(label.startswith(("exp: σ", "linear:")) for label in labels), labels  # the beat is no growth


def test_fit_threshold():
    assert analysis.fits(analysis.FIT_R2_MIN) and analysis.fits(1.0)
    assert not analysis.fits(analysis.FIT_R2_MIN - 0.01) and not analysis.fits(float("nan"))


def test_the_rising_stretch_of_a_beat_is_not_drawn_as_growth(tmp_path, monkeypatch):
    """A free vibration 0.8 Hz below a steady 9 f_r line, from a beat minimum on: over the 0.24 s window the
    envelope rises smoothly (its growth fits reach the threshold), but the record is a decaying free
    vibration beside a steady line, and the figure draws no growth rate."""
    f9, df, t_min = 9 * OMEGA / (2 * np.pi), 0.8, 0.14
    phase = np.pi - 2 * np.pi * df * t_min
    cols = _nipped_series(lambda t: 1.5e-6 * np.exp(-1.0 * t) * np.cos(2 * np.pi * (f9 - df) * t + phase)
                          + 3e-6 * np.cos(2 * np.pi * f9 * t))
    labels = _amplitude_panel_labels(cols, tmp_path, monkeypatch)
    assert not any(label.startswith(("exp: σ", "linear:")) for label in labels), labels
    assert any("exponential fit of the envelope" in label and "not drawn" in label for label in labels), labels
    free, = [label for label in labels if label.startswith("free vibration")]
    assert float(free.split("σ =")[1].split()[0]) == pytest.approx(-1.0, rel=0.02)


def test_the_pattern_names_the_largest_order_from_2_beside_the_core_offset_and_node_noise(tmp_path):
    """The paper-mesh lift: 0.4 nm of nine humps under a 3.7 nm n = 1 offset (the core's swing) and ±10 nm of
    node-to-node scatter. The figure names n = 9 (in nm), not the n = 1 of the largest coefficient."""
    n = 2000
    s = np.arange(n) * L / n
    ur = 0.19e-6 + 0.4e-9 * np.cos(9 * s / R) + 3.7e-9 * np.cos(s / R) + 10e-9 * (-1.0) ** np.arange(n)
    times = np.array([REMOVAL + 0.02, REMOVAL + 0.05])
    prof = {"t": times, "s": s, "ur": np.array([ur, ur]), "circumference": L, "outer_radius": R,
            "theta": None, "omega": None, "core_removed": True}
    info = {}
    (path,) = plots.plot_pattern(prof, None, make_case(), tmp_path, formats=("png",), info=info)
    assert path.stat().st_size > 1000
    for p in info["pattern"]:
        assert p["dominant"] == 1 and p["largest_from_2"] == 9
        assert p["amplitudes_um"][8] == pytest.approx(0.4e-3, rel=0.02)


def test_the_pattern_after_unloading_leaves_out_the_release(tmp_path):
    """A profile 1 ms after the contact removal still holds the released nip dent (a 40 µm spike over every
    harmonic); the Fig. 8 pattern is taken from the profiles after it, whose 9 lobes it shows."""
    n = 2000
    s = np.arange(n) * L / n
    lobes = 1e-6 * np.cos(9 * s / R)
    spike = 40e-6 * np.exp(-((s - 0.5) / 3e-3) ** 2)
    times = np.array([REMOVAL + 1e-3, REMOVAL + 0.02, REMOVAL + 0.05])
    prof = {"t": times, "s": s, "ur": np.array([lobes + spike, lobes, lobes]), "circumference": L, "outer_radius": R,
            "theta": None, "omega": None, "core_removed": True}
    info = {}
    plots.plot_pattern(prof, None, make_case(), tmp_path, formats=("png",), info=info)
    assert [p["time_s"] for p in info["pattern"]] == pytest.approx(list(times[1:]))
    assert all(p["dominant"] == 9 for p in info["pattern"])
