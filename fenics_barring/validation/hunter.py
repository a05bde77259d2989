"""The explicit model's steady rolling resistance against Hunter's half-space solution.

``python -m fenics_barring.validation.hunter --case docs/cases/hunter-sls.toml --zeta 0.1,1,10 --out DIR``
runs the case once per speed parameter ζ = V τ/a∞ (τ set from it: ``material.tau = [ζ a∞/V]``) and once
per elastic limit (``--elastic``: no Prony term, E0 and E∞ = E0 (1 − g)), measures the steady contact
and writes ``hunter.json`` (the measured points, added to those already there), ``comparison.json`` (each
point beside the independent solution, :mod:`fenics_barring.validation.rolling_resistance`) and the
figure ``hunter-rolling-resistance.png``.

What the model yields and how
-----------------------------
The mating roll is rigid, fixed and frictionless: every contact force on the cover points through
its centre c. The imposed rotation must supply the torque that balances the contact forces' torque
about the core's centre, T = −Σ (x_i − x_core) × f_i (N m/m, per unit width); in steady rolling its
power T ω is the power the cover dissipates. T/R_u is the rolling-resistance force of Hunter's flat
problem with the effective radius R* = R_u R_l/(R_u + R_l) (for a pressure p(x) on the nip,
T = (R_u/R*) ∫ p x dx to first order in x/R), the quantity compared. The contact force on a node
is read from the solver's state around each sampled step, f_c = m (v⁺ − v⁻)/Δt + f (f the lab
internal force of the step, which the node pass leaves in ``Solver.f_lab``; the kinematic
correction is the only other force on an outer node): nothing in the solver is changed.
Also measured: the vertical resultant P, the pressure's centroid and spread half-width
a_σ = 2 √(⟨x²⟩ − ⟨x⟩²) (lab x of the nodes), the dissipation rate of the cover (ECD) and of the
contact (−EPW) over V. Forces per unit width (N/m), as the model carries them (docs/model.md).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mpi4py import MPI

from fenics_barring.config import load_case
from fenics_barring.errors import InputError
from fenics_barring.validation import rolling_resistance as rr


@dataclass(frozen=True)
class Geometry:
    """The case's nip in Hunter's terms (SI, per unit width)."""

    roll_radius: float      # R_u (m)
    radius: float           # R* (m)
    load: float             # P (N/m)
    speed: float            # V = ω R_u (m/s)
    E0: float
    nu: float
    g: float                # the Prony weight (0: elastic)

    @property
    def a_inf(self) -> float:
        """Hertz half-width under the relaxed modulus E0 (1 − g) (m)."""
        return rr.hertz_half_width(self.load, self.radius, self.E0 * (1.0 - self.g) / (1.0 - self.nu**2))

    @property
    def a0(self) -> float:
        """Hertz half-width under the instantaneous modulus E0 (m)."""
        return rr.hertz_half_width(self.load, self.radius, self.E0 / (1.0 - self.nu**2))


def nip_geometry(case) -> Geometry:
    """:class:`Geometry` of a case with one Prony term (g = k, one τ) or none."""
    m, g = case.material, case.material.g
    if len(g) > 1 or tuple(m.k) != tuple(g):
        raise InputError(f"material.g = {list(g)} must be one weight equal to material.k for Hunter's solid")
    if case.mating_roll.support != "fixed":
        raise InputError(f'mating_roll.support = "{case.mating_roll.support}" must be "fixed": the torque is read '
                         "as a fixed roll's reaction")
    if case.rotation.schedule != "constant":
        raise InputError(f'rotation.schedule = "{case.rotation.schedule}" must be "constant" for a steady rolling')
    geo = case.geometry
    return Geometry(geo.outer_radius, rr.effective_radius(geo.outer_radius, geo.lower_radius),
                    case.load.force / geo.width, float(case.rotation.omega) * geo.outer_radius,
                    m.E0, m.nu, float(g[0]) if g else 0.0)


def measure(solver, t_from: float, t_to: float, every: int = 4) -> dict:
    """Step ``solver`` to ``t_to`` and average the contact over [t_from, t_to] on every ``every``-th step.

    Returns the means of P (N/m), the torque T of the module's docstring (N m/m), F_x on the cover
    (N/m), the centroid ⟨x⟩ and spread half-width a_σ (m), the nodes in contact, their x extent's half,
    and the dissipation rates of the cover and of the contact (W/m), each also for the window's two halves
    (a steady-state check)."""
    cv, comm, dt = solver.cover, solver.comm, solver.dt
    outer = np.flatnonzero(cv.is_outer[: cv.spaces.n_owned]).astype(np.int64)
    m = cv.mass[outer][:, None]
    n_from, n_to = int(math.ceil(t_from / dt)), int(math.ceil(t_to / dt))
    while solver.n < n_from:
        solver.step()
    work0 = _works(solver)
    sums = np.zeros((2, 8))   # per half: samples, P, T, Fx, Σf x, Σf x², n_contact, extent
    n_mid = (n_from + n_to) // 2
    radius = solver.case.geometry.lower_radius
    while solver.n < n_to:
        if (solver.n - n_from) % every:
            solver.step()
            if solver.n == n_mid:
                work_mid = _works(solver)
            continue
        x0, v0 = solver.x[outer].copy(), solver.v[outer].copy()
        yc = solver.y
        solver.step()
        if solver.n == n_mid:
            work_mid = _works(solver)
        f = m * (solver.v[outer] - v0) / dt + solver.f_lab[outer]
        on = np.linalg.norm(solver.x[outer] - solver.centre, axis=1) - radius < 1e-12  # corrected: on the circle
        f, xc = f[on], x0[on]
        # torque about the core centre (0, y) of the contact forces on the cover
        torque = float(np.sum(xc[:, 0] * f[:, 1] - (xc[:, 1] - yc) * f[:, 0]))
        lo, hi = (xc[:, 0].min(), xc[:, 0].max()) if on.any() else (math.inf, -math.inf)
        row = np.array([1.0, f[:, 1].sum(), torque, f[:, 0].sum(), np.sum(f[:, 1] * xc[:, 0]),
                        np.sum(f[:, 1] * xc[:, 0] ** 2), on.sum(), 0.0])
        if comm.size > 1:
            row = comm.allreduce(row, op=MPI.SUM)
            lo, hi = comm.allreduce(lo, op=MPI.MIN), comm.allreduce(hi, op=MPI.MAX)
        row[0] = 1.0   # one sample, whatever the ranks
        row[7] = (hi - lo) / 2 if hi >= lo else 0.0
        sums[0 if solver.n <= n_mid else 1] += row
    work1 = _works(solver)
    if not (np.all(np.isfinite(sums)) and math.isfinite(work1[0])):
        raise RuntimeError(f"the run went unstable before t = {solver.t:.6g} s (non-finite contact forces)")
    halves = [_means(s) for s in sums]
    out = _means(sums.sum(axis=0))
    span = (n_to - n_from) * dt
    for key, (w0, w1) in (("cover", (work0[0], work1[0])), ("contact", (-work0[1], -work1[1]))):
        out[f"dissipation_{key}"] = (w1 - w0) / span
    halves[0]["dissipation_cover"] = (work_mid[0] - work0[0]) / (span / 2)
    halves[1]["dissipation_cover"] = (work1[0] - work_mid[0]) / (span / 2)
    out["halves"] = halves
    return out


def _works(solver) -> tuple[float, float]:
    """(ECD, EPW) per unit width (J/m), summed over the ranks."""
    w = np.array([solver.work.ECD, solver.work.EPW])
    return tuple(solver.comm.allreduce(w, op=MPI.SUM)) if solver.comm.size > 1 else tuple(w)


def _means(s: np.ndarray) -> dict:
    n, P, T, Fx, m1, m2, nc, ext = s
    xbar = m1 / P
    return {"P": P / n, "torque": T / n, "Fx": Fx / n, "centroid": xbar,
            "spread_half_width": 2.0 * math.sqrt(max(m2 / P - xbar**2, 0.0)),
            "n_contact": nc / n, "extent_half_width": ext / n}


def run_point(case_path, overrides, zeta: float | None, elastic: str | None, settle_tau: float = 3.0,
              settle_min: float = 7e-3, window: float = 5e-3, comm=MPI.COMM_WORLD) -> dict:
    """One steady rolling: at ζ = V τ/a∞ (``zeta``), or elastic (``elastic`` = "instantaneous": E0, or
    "relaxed": E0 (1 − g)). The window [t_s, t_s + window] starts after the load ramp, ``settle_min`` and
    ``settle_tau`` retardation times τ/(1 − g)."""
    from fenics_barring.solver import Solver
    base = load_case(case_path, overrides)
    geo = nip_geometry(base)
    if geo.g == 0.0:
        raise InputError("material.g must hold the one Prony weight of Hunter's solid")
    extra = []
    if zeta is not None:
        tau = zeta * geo.a_inf / geo.speed
        extra = [f"material.tau=[{tau!r}]"]
        settle = max(settle_min, settle_tau * tau / (1.0 - geo.g))
    else:
        E = geo.E0 if elastic == "instantaneous" else geo.E0 * (1.0 - geo.g)
        extra = ["material.g=[]", "material.k=[]", "material.tau=[]", f"material.E0={E!r}"]
        settle = settle_min
    t_s = base.load.ramp_time + settle
    extra.append(f"end_time={t_s + window!r}")
    case = load_case(case_path, list(overrides) + extra)
    t0 = time.perf_counter()
    solver = Solver(case, comm)
    t_build = time.perf_counter() - t0
    res = measure(solver, t_s, t_s + window)
    res.update(zeta=zeta, elastic=elastic, window=[t_s, t_s + window], dt=solver.dt, steps=solver.n,
               elements=solver.cover.stats["elements"], build_s=t_build, wall_s=time.perf_counter() - t0,
               ranks=comm.size)
    res["resistance"] = -res["torque"] / geo.roll_radius
    res["resistance_dissipation"] = res["dissipation_cover"] / geo.speed
    return res


def compare(geo: Geometry, points: list[dict], floor: float = 0.0, cells: int = 400) -> list[dict]:
    """Each point beside Hunter's solution at its ζ: F R*/(P a∞) of both (the model's less the elastic
    ``floor``, N/m), a_σ of both; the elastic points against Hertz."""
    rows = []
    for p in points:
        a_inf = rr.hertz_half_width(p["P"], geo.radius, geo.E0 * (1 - geo.g) / (1 - geo.nu**2))
        scale = p["P"] * a_inf / geo.radius
        row = {"zeta": p["zeta"], "elastic": p["elastic"], "P": p["P"],
               "model": (p["resistance"] - floor) / scale, "model_raw": p["resistance"] / scale,
               "model_dissipation": p["resistance_dissipation"] / scale,
               "model_spread": p["spread_half_width"] / a_inf, "wall_s": p["wall_s"]}
        if p["zeta"] is not None:
            c = rr.resistance_curve(np.array([p["zeta"]]), geo.g, cells)
            row["hunter"] = float(c["resistance"][0])
            row["hunter_spread"] = float(c["spread_half_width"][0])
        else:
            row["hunter"] = 0.0
            row["hunter_spread"] = 1.0 if p["elastic"] == "relaxed" else math.sqrt(1 - geo.g)  # Hertz
        rows.append(row)
    return rows


def sampled_peak(zeta: np.ndarray, value: np.ndarray) -> tuple[float, float]:
    """(ζ, value) at the maximum of the parabola in ln ζ through the largest sample and its two neighbours;
    (nan, nan) when the largest sample is an end point."""
    order = np.argsort(zeta)
    z, v = np.log(np.asarray(zeta, float)[order]), np.asarray(value, float)[order]
    i = int(np.argmax(v))
    if not 0 < i < len(v) - 1:
        return math.nan, math.nan
    c2, c1, c0 = np.polyfit(z[i - 1:i + 2], v[i - 1:i + 2], 2)
    zp = -c1 / (2 * c2)
    return math.exp(zp), c0 + c1 * zp + c2 * zp**2


def figure(geo: Geometry, rows: list[dict], out: Path, cells: int = 400) -> None:
    """F R*/(P a∞) against ζ: Hunter's curve and the model's points."""
    from fenics_barring.plots.common import pyplot, save_figure
    plt = pyplot()
    z = np.geomspace(0.03, 30, 80)
    c = rr.resistance_curve(z, geo.g, cells)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogx(z, c["resistance"], "k-", label=f"Hunter's half-space, g = {geo.g:g} (BEM)")
    pts = [r for r in rows if r["zeta"] is not None]
    ax.semilogx([r["zeta"] for r in pts], [r["model"] for r in pts], "o", color="C3",
                label="explicit model, contact torque / R_u")
    ax.semilogx([r["zeta"] for r in pts], [r["model_dissipation"] for r in pts], "x", color="C0",
                label="explicit model, cover dissipation / V")
    ax.set_xlabel("V τ / a∞")
    ax.set_ylabel("F R* / (P a∞)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    save_figure(fig, out, ("png",), dpi=130, bbox_inches="tight")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fenics_barring.validation.hunter", description=__doc__.split("\n")[0])
    ap.add_argument("--case", default="docs/cases/hunter-sls.toml")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    ap.add_argument("--zeta", default="", help="comma-separated V τ/a∞ values")
    ap.add_argument("--elastic", action="store_true", help="also the two elastic limits (E0 and E∞)")
    ap.add_argument("--settle", type=float, default=7e-3,
                    help="least settling time after the load ramp, s (default 7e-3; also 3 retardation times)")
    ap.add_argument("--out", type=Path, required=True, help="directory for hunter.json (points are appended)")
    ap.add_argument("--figure", type=Path, default=None, help="figure stem (default OUT/hunter-rolling-resistance)")
    args = ap.parse_args(argv)
    try:
        zetas = [float(s) for s in args.zeta.split(",") if s.strip()]
    except ValueError:
        print(f"--zeta = {args.zeta!r} must be comma-separated numbers > 0", file=sys.stderr)
        return 2
    if any(not z > 0 for z in zetas):
        print(f"--zeta = {args.zeta!r} must be comma-separated numbers > 0", file=sys.stderr)
        return 2
    if not args.settle >= 0:
        print(f"--settle = {args.settle!r} must be >= 0 (s)", file=sys.stderr)
        return 2
    comm = MPI.COMM_WORLD
    try:
        geo = nip_geometry(load_case(args.case, args.set))
        args.out.mkdir(parents=True, exist_ok=True)
        store = args.out / "hunter.json"
        points = json.loads(store.read_text())["points"] if store.exists() else []
        todo = [(None, e) for e in (("instantaneous", "relaxed") if args.elastic else ())] + [(z, None) for z in zetas]
        for zeta, elastic in todo:
            p = run_point(args.case, args.set, zeta, elastic, settle_min=args.settle, comm=comm)
            points = [q for q in points if (q["zeta"], q["elastic"]) != (zeta, elastic)] + [p]
            if comm.rank == 0:
                print(f"zeta={zeta} elastic={elastic}: F={p['resistance']:.5g} N/m, P={p['P']:.5g} N/m, "
                      f"a_sigma={p['spread_half_width'] * 1e3:.4f} mm, wall {p['wall_s']:.0f} s", flush=True)
                store.write_text(json.dumps({"points": points}, indent=1))
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if comm.rank == 0:
        floor = [q["resistance"] for q in points if q["elastic"] == "instantaneous"]
        rows = compare(geo, points, floor[0] if floor else 0.0)
        (args.out / "comparison.json").write_text(json.dumps({"floor_N_per_m": floor[0] if floor else 0.0,
                                                              "rows": rows}, indent=1))
        for r in sorted(rows, key=lambda r: (r["zeta"] is not None, r["zeta"] or 0)):
            print(f"zeta={r['zeta']} {r['elastic'] or ''}: model {r['model']:.4f} (raw {r['model_raw']:.4f}, "
                  f"dissipation {r['model_dissipation']:.4f}) hunter {r['hunter']:.4f}; a_sigma/a_inf model "
                  f"{r['model_spread']:.4f} hunter {r['hunter_spread']:.4f}")
        pts = [r for r in rows if r["zeta"] is not None]
        if len(pts) >= 3:
            z = np.array([r["zeta"] for r in pts])
            zm, vm = sampled_peak(z, np.array([r["model"] for r in pts]))
            zh, vh = sampled_peak(z, np.array([r["hunter"] for r in pts]))
            zc, vc = rr.curve_peak(geo.g)
            print(f"peak: model {vm:.4f} at zeta {zm:.4f}; Hunter on the same points {vh:.4f} at {zh:.4f}, "
                  f"continuous {vc:.4f} at {zc:.4f}")
            worst = max(pts, key=lambda r: abs(r["model"] / r["hunter"] - 1))
            print(f"largest relative difference {worst['model'] / worst['hunter'] - 1:+.4f} at zeta {worst['zeta']}")
        figure(geo, rows, args.figure or args.out / "hunter-rolling-resistance")
    return 0


if __name__ == "__main__":
    sys.exit(main())
