"""The off-screen render of the cover at the nip (pyvista): the snapshot in the lab frame relative
to the core, radial displacements magnified, with the lower cylinder drawn alike."""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path

import numpy as np

from fenics_barring.plots.common import _read, read_case

log = logging.getLogger("fenics_barring")


def _nice(x: float) -> float:
    """The largest of 1, 2, 5 × 10^k not above ``x`` (> 0); 1 for x ≤ 1."""
    if x <= 1.0:
        return 1.0
    k = 10.0 ** math.floor(math.log10(x))
    return max(m * k for m in (1.0, 2.0, 5.0) if m * k <= x)


def cover_frame(snapshot: dict, case) -> dict:
    """The :func:`render_cover` arguments of one XDMF snapshot (:func:`fenics_barring.io.read_snapshot`), lab frame.

    θ is the rotation carrying ``X' + displacement_body`` onto ``X' + displacement_lab``
    (exact: the two differ by R(θ) only; X' the snapshot's reference positions, imperfect if
    the case states imperfections), the core centre o the mean lab offset of the inner-edge
    nodes, which move with the core. The drawing's reference is the *nominal* ring X
    (:func:`fenics_barring.imperfections.nominal_geometry`), so the stated out-of-roundness
    and run-out are magnified with the motion and the nip dent of an imperfect roll touches the
    drawn lower cylinder instead of crossing it by (M - 1) times the imperfection.

    Returns ``mesh_points`` o + R(θ)X (m), ``triangles``, ``displacement`` x - o - R(θ)X (m,
    relative to the core's rigid motion, the imperfection included), ``cell_values`` the von
    Mises stress (Pa), ``centre`` o, ``lower`` (c_x, c_y, R_l) of the lower cylinder at the
    snapshot's time (m: its drop and eccentricity, as the solver moves it), ``t`` (s) and
    ``theta`` (rad, in (-π, π]).
    """
    from fenics_barring import imperfections
    g, imp = case.geometry, case.imperfection
    Xp = snapshot["points"][:, :2]
    X = imperfections.nominal_geometry(Xp, imp, g.inner_radius, g.outer_radius)
    p, q = Xp + snapshot["displacement_body"], Xp + snapshot["displacement_lab"]
    th = math.atan2(float(np.sum(p[:, 0] * q[:, 1] - p[:, 1] * q[:, 0])), float(np.sum(p * q)))
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    r = np.linalg.norm(X, axis=1)
    inner = r < g.inner_radius * (1.0 + 1e-9)
    o = (q - Xp @ rot.T)[inner].mean(axis=0)
    ref = X @ rot.T + o
    ratio = case.mating_roll.speed_ratio
    c0 = imperfections.lower_centre(0.0, imp, g.outer_radius, g.lower_radius, speed_ratio=ratio)
    drop = imperfections.touching_drop(Xp[r > g.outer_radius * (1.0 - 1e-9)], c0, g.lower_radius)
    theta_t = float(case.rotation.to_schedule().theta(snapshot["t"]))
    lower = imperfections.lower_centre(theta_t, imp, g.outer_radius, g.lower_radius, drop, speed_ratio=ratio)
    return {"mesh_points": ref, "triangles": snapshot["triangles"], "displacement": q - ref,
            "cell_values": snapshot["von_mises"], "centre": tuple(o), "lower": (*lower, g.lower_radius),
            "t": snapshot["t"], "theta": th}


def render_run(run_dir: Path, out_dir: Path, t: float | None = None, magnify: float | None = None) -> list[Path]:
    """``cover_nip.png``: the cover at the nip in the snapshot of ``cover.xdmf`` nearest ``t`` s (default: the last).

    The radial displacement relative to the core is magnified ``magnify`` times (default: the
    largest outer-surface value drawn as a third of the cover thickness, rounded down to
    1, 2, 5 × 10^k), the lower cylinder drawn at the same magnification (:func:`render_cover`),
    coloured by von Mises stress (MPa). Skipped, with an info line, without ``cover.xdmf``,
    ``timeseries.h5`` (the case) or pyvista, and for two covered rolls (the render holds one cover).
    """
    import importlib.util
    from fenics_barring import io
    run_dir = Path(run_dir)
    index, ts = run_dir / "cover.xdmf", run_dir / "timeseries.h5"
    if not index.exists() or not ts.exists():
        log.info("no cover.xdmf or timeseries.h5 in %s: skipping the cover render", run_dir)
        return []
    if importlib.util.find_spec("pyvista") is None:
        log.info("pyvista is not installed: skipping the cover render")
        return []
    case = read_case(ts)
    if case.mating_roll.covered:
        log.info("two covered rolls: the render draws one cover against a rigid circle, skipped; open cover.xdmf and "
                 "mating_cover.xdmf together in ParaView (docs/usage.md)")
        return []
    frame = cover_frame(_read(io.read_snapshot, index) if t is None else io.read_snapshot(index, t), case)
    g = case.geometry
    if magnify is None:
        rel = frame["mesh_points"] - frame["centre"]
        outer = np.linalg.norm(rel, axis=1) > g.outer_radius - 1e-9
        u_r = np.einsum("ij,ij->i", frame["displacement"][outer], rel[outer]) / g.outer_radius
        magnify = _nice(g.thickness / 3.0 / max(np.abs(u_r).max(), 1e-300))
    focus = (frame["centre"][0], frame["centre"][1] - g.outer_radius, 3.0 * g.thickness)
    title = f"t = {frame['t']:.4g} s, rotation {frame['theta']:.4g} rad"
    path = render_cover(frame["mesh_points"], frame["triangles"], frame["displacement"], frame["cell_values"],
                        Path(out_dir) / "cover_nip.png", magnify=magnify, centre=frame["centre"],
                        lower=frame["lower"], focus=focus, title=title, window_size=(1200, 900))
    log.info("wrote %s", path)
    return [path]


def render_cover(mesh_points, triangles, displacement, cell_values, path, magnify: float = 1.0,
                 centre=(0.0, 0.0), scalar_name: str = "von Mises stress (MPa)", scale: float = 1e-6,
                 cmap: str = "viridis", focus=None, window_size=(1600, 1200), show_edges: bool = False,
                 show_reference: bool = True, lower=None, title: str = "", isolate: bool | None = None) -> Path:
    """Render the deformed cover off screen to a PNG, coloured by a cell quantity (pyvista).

    Args:
        mesh_points: reference node coordinates (n, 2) or (n, 3), m, placed on the core
            centre ``centre``.
        triangles: (m, 3) node indices of the cells.
        displacement: nodal displacement (n, 2) or (n, 3), m, relative to the core's rigid
            motion (then the core does not stretch under the magnification).
        cell_values: one value per cell (m,), e.g. von Mises stress in Pa
            (:func:`fenics_barring.analysis.von_mises_plane_strain`); multiplied by ``scale``
            for the colour bar (default Pa → MPa).
        path: PNG file to write.
        magnify: M, the factor on each node's change of distance from ``centre`` (m); angles
            about ``centre`` are drawn true (:func:`render_scene`).
        lower: None or (c_x, c_y, R_l) m, the lower cylinder at its true place, drawn with
            the same map (a distance r from ``centre`` at R + M (r - R), R the outer radius):
            the magnified nip dent then touches it and does not cross it, and a gap is
            drawn M times its size.
        focus: None (whole cover) or (x, y, half_height) m: a zoomed parallel view, e.g. on the nip.
        show_reference: also draw the undeformed boundary (thin grey lines).
        title: a first line of the caption (the caption names the magnification and the units).
        isolate: render in a child Python process. Default: when dolfinx is already
            imported, because VTK's wheel then aborts (std::bad_alloc in std::regex while
            laying out the colour bar: its C++ template instances clash with those loaded
            with dolfinx). Importing pyvista before dolfinx avoids the clash in-process.
    Returns:
        ``path``.
    """
    X = np.asarray(mesh_points, float)
    U = np.asarray(displacement, float)
    tri = np.asarray(triangles, np.int64)
    vals = np.asarray(cell_values, float)
    if X.ndim != 2 or X.shape[1] not in (2, 3) or U.shape[0] != X.shape[0]:
        raise ValueError("mesh_points and displacement must be (n, 2|3) with the same n")
    if tri.ndim != 2 or tri.shape[1] != 3 or vals.shape != (tri.shape[0],):
        raise ValueError("triangles must be (m, 3) and cell_values (m,)")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    options = dict(magnify=float(magnify), centre=[float(c) for c in centre], scalar_name=scalar_name,
                   scale=float(scale), cmap=cmap, focus=None if focus is None else [float(v) for v in focus],
                   window_size=[int(v) for v in window_size], show_edges=bool(show_edges),
                   show_reference=bool(show_reference), lower=None if lower is None else [float(v) for v in lower],
                   title=str(title))
    if isolate is None:
        import sys
        isolate = "dolfinx" in sys.modules
    if not isolate:
        _render(X[:, :2], tri, U[:, :2], vals, path, **options)
        return path
    import subprocess
    import sys
    import tempfile
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "cover.npz"
        np.savez(data, X=X[:, :2], tri=tri, U=U[:, :2], vals=vals, options=json.dumps(options))
        code = "import sys; from fenics_barring.plots.render import _render_npz; _render_npz(sys.argv[1], sys.argv[2])"
        res = subprocess.run([sys.executable, "-c", code, str(data), str(path)], capture_output=True, text=True)
    if res.returncode != 0 or not path.exists():
        tail = (res.stderr.strip().splitlines() or ["no output"])[-1]
        raise RuntimeError(f"render_cover: the rendering process failed ({tail})")
    return path


def _render_npz(data, path):
    """Child-process entry of :func:`render_cover`."""
    d = np.load(data)
    _render(d["X"], d["tri"], d["U"], d["vals"], Path(path), **json.loads(str(d["options"])))


def render_scene(X2, tri, U2, magnify: float, centre, lower=None, samples: int = 65537) -> dict:
    """The geometry :func:`render_cover` hands to the plotter (m, 2-D), without VTK.

    The drawing maps a point at distance r from ``centre`` o, of reference distance r_0, to
    distance r_0 + M (r - r_0) on the same ray (M = ``magnify``): radial changes magnified,
    angles about the core true. ``points`` (n, 2): the nodes x = X + U so drawn, r_0 = |X - o|;
    ``outline`` (k, 2, 2) the reference boundary edges, ``surface`` (k, 2, 2) the same edges
    drawn; ``lower`` None or (p, 2) the near side of the lower cylinder (c_x, c_y, R_l) drawn
    with the same map and r_0 = R, the largest |X - o| (the outer surface), sampled at
    ``samples`` points of its circle, where drawn within R of the outer surface. The map is
    monotone along each ray, so an outer node outside the cylinder (contact gap ≥ 0) is
    drawn outside the drawn cylinder, on any magnification.
    """
    o = np.asarray(centre, float)
    r0 = np.linalg.norm(X2 - o, axis=1)
    rel = X2 + U2 - o
    r = np.linalg.norm(rel, axis=1)
    x = o + ((r0 + magnify * (r - r0)) / np.maximum(r, 1e-300))[:, None] * rel
    edges = np.sort(tri[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
    uniq, count = np.unique(edges, axis=0, return_counts=True)
    boundary = uniq[count == 1]
    drawn = None
    if lower is not None:
        c, rl = np.asarray(lower[:2], float), float(lower[2])
        R = r0.max()
        towards = math.atan2(*(o - c)[::-1])
        psi = towards + np.linspace(-np.pi, np.pi, samples)
        pts = c + rl * np.column_stack([np.cos(psi), np.sin(psi)]) - o
        rp = np.linalg.norm(pts, axis=1)
        rd = R + magnify * (rp - R)
        near = (np.cos(psi - towards) > 0) & (rd > 0) & (rd <= 2 * R)
        drawn = o + (rd / rp)[near, None] * pts[near]
    return {"points": x, "outline": X2[boundary], "surface": x[boundary], "lower": drawn}


def _render(X2, tri, U2, vals, path, magnify, centre, scalar_name, scale, cmap, focus, window_size, show_edges,
            show_reference, lower, title):
    import pyvista as pv
    try:
        from vtkmodules.vtkCommonCore import vtkLogger
        vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
    except Exception:  # an older VTK: keep its messages
        pass
    pv.OFF_SCREEN = True
    scene = render_scene(X2, tri, U2, magnify, centre, lower)

    def flat(p, z=0.0):
        return np.column_stack([p, np.full(p.shape[0], z)])

    faces = np.hstack([np.full((tri.shape[0], 1), 3, np.int64), tri]).ravel()
    mesh = pv.PolyData(flat(scene["points"]), faces)
    mesh.cell_data[scalar_name] = scale * vals
    plotter = pv.Plotter(off_screen=True, window_size=list(window_size))
    plotter.set_background("white")
    plotter.add_mesh(mesh, scalars=scalar_name, preference="cell", cmap=cmap, show_edges=show_edges,
                     scalar_bar_args={"title": scalar_name, "color": "black"})
    if show_reference:
        ref = scene["outline"]
        plotter.add_mesh(pv.line_segments_from_points(flat(ref.reshape(-1, 2), 1e-6)), color="gray", line_width=1)
    caption = f"radial displacement relative to the core × {magnify:g}"
    if scene["lower"] is not None and len(scene["lower"]) > 1:
        plotter.add_mesh(pv.lines_from_points(flat(scene["lower"], 2e-6)), color="black", line_width=2)
        caption += f"; lower cylinder (R = {1e3 * lower[2]:g} mm) likewise"
    if focus is not None:
        fx, fy, half = focus
        length = _nice(1e3 * half / 2) / 1e3                   # a scale bar of 1, 2, 5 × 10^k mm
        left, height = fx - 1.2 * half, fy - 0.55 * half
        plotter.add_ruler((left, height, 0.0), (left + length, height, 0.0), title="mm", scale=1e3,
                          number_labels=3, label_color="black", tick_color="black")
        caption += "; scale bar in mm (along the surface)"
    plotter.add_text("\n".join(filter(None, [title, caption])), font_size=10, color="black")
    plotter.view_xy()
    plotter.enable_parallel_projection()
    if focus is not None:
        cam = plotter.camera
        cam.focal_point = (fx, fy, 0.0)
        cam.position = (fx, fy, 1.0)
        cam.up = (0.0, 1.0, 0.0)
        cam.parallel_scale = half
    plotter.screenshot(str(path))
    plotter.close()
