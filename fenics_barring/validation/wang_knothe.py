"""Two covered rolls in steady rolling against a half-space code: Wang & Knothe's viscoelastic cylinders.

``python -m fenics_barring.validation.wang_knothe --case docs/cases/wang-knothe.toml --cases 1,2,3,4,6 --out DIR``
runs the explicit model (two covered rolls through the :class:`~fenics_barring.solver.Solver`, serial) once per
case of :data:`REFERENCE`, measures the steady nip and writes ``wang-knothe.json`` (the measured points, added to
those already there), ``comparison.json`` (each point beside the reference values) and the figure
``wang-knothe-pressure.png``; ``--cases ""`` runs nothing and writes the last two from the stored points
(``--table`` and ``--figure`` put them elsewhere). A stored point is replaced by a new one of the same case and
surface mesh size: a variant of another kind (``--set`` of the strain or the geometry) needs its own ``--out``.

The reference
-------------
G. Wang & K. Knothe's two identical viscoelastic cylinders (J. Appl. Mech. 60, 1993), as the half-space code
CONTACT (E. Vollebregt, Apache-2.0) sets them up in its example ``examples/visc_cylindr.inp`` and reports them in
``examples/visc_cylindr.ref_out``; its user guide, "Viscoelastic materials", defines the material. Two cylinders
of radius 100 mm (R* = 50 mm), polyamide PA6, pressed together by 600 N/mm and rolling at 1000 mm/s. The
material is a standard linear solid of constant ν = 0.4 given by the glassy (instantaneous) shear modulus
G_g = 1143 N/mm², the spring ratio f_g = (E_g − E_r)/E_r = 1 and the creep (retardation) time τ_c: the creep
compliance C(t) = C_g + (C_r − C_g)(1 − e^{−t/τ_c}), C_r/C_g = 1 + f_g, the relaxed modulus G_r = G_g/(1 + f_g)
= 571.5 N/mm². Cases 1–4: τ_c = 0, 9 ms, 45 ms, 2 s; cases 5 and 6: elastic with G_r and G_g. CONTACT solves
the steady half-space problem by collocation on 99 elements of 0.16 mm centred at x = −7.92 … 7.92 mm; its
output gives, per case, the peak pressure PMAX and the elements in contact, from which the contact's two ends
follow to ± half an element (the true end lies between the centres of the last element in and the first out).
CONTACT's case also carries a tangential force (F_x = −0.6 μ F_n): for two bodies of one material the normal
problem does not depend on the tangential one, so its pressures are those of the frictionless model. Its rolling
is in +x: the material enters the contact at its leading edge, x > 0.

The mapping onto the model's cover (one Prony term, docs/model.md, "Material", :func:`prony_from_contact`):
E0 = 2 G_g (1 + ν) = 3200.4 N/mm², g = k = f_g/(1 + f_g) = 0.5 (shear and bulk alike: constant ν), and
τ = τ_c/(1 + f_g): the relaxation time of the standard linear solid is its retardation time times E_r/E_g.

Independent values written here
-------------------------------
* Hertz for two cylinders (:func:`hertz`): 1/E* = (1 − ν₁²)/E₁ + (1 − ν₂²)/E₂, R* = R₁R₂/(R₁ + R₂),
  a = √(4 P R*/(π E*)), p0 = 2 P/(π a): 4.478 mm and 85.30 N/mm² with G_g, 6.333 mm and 60.32 N/mm² with G_r.
* The steady viscoelastic half-space contact of the same pair (:func:`half_space`): the project's
  boundary-element solution of :mod:`fenics_barring.validation.rolling_resistance` (no code shared with the
  explicit model) with the pair's compliances J = 2 (1 − ν²)/E (two bodies of one material) and the relaxation
  length V τ_c. It gives the pressure distribution, hence the pressure's centroid, which CONTACT's output does
  not print; it is checked against CONTACT's PMAX and ends first (tests/test_wang_knothe.py).

What the explicit model yields and how
--------------------------------------
Each roll: the cover bonded to a rigid core (docs/cases/wang-knothe.toml: cores of 40 mm radius under 60 mm
of cover, 9.5 relaxed half-widths), the mating roll's core fixed, the upper core under the load with a dashpot
that settles its vertical mode, both turning at 10 rad/s without slip (the upper roll counter-clockwise: the
surfaces move in +x in the nip, the material enters at x < 0). The shift of a quantity toward the inlet is
reported as +: −x in the model, +x in CONTACT. The contact force on a surface node is read from the solver's
state around each sampled step, f_c = m (v⁺ − v⁻)/Δt + f (f the lab internal force of the step, which the
node pass leaves in ``f_lab``; the surface correction is the only other force on an outer node), on both
surfaces. Per sampled step and surface: the nodal pressure p_i = |f_i|/ℓ_i with ℓ_i the tributary length
(half the distance between the node's two neighbours on the deformed surface); the contact's ends, the
outermost loaded nodes moved out by half their tributary length (unbiased over the nodes' passage); the vertical
resultant P and the pressure's centroid ⟨x⟩ = Σ f_y x / Σ f_y; the spread half-width a_σ = 2 √(⟨x²⟩ − ⟨x⟩²)
(Hertz's a for the semi-ellipse). The nodal pressures of every sample are averaged in bins of half the surface
element size over the lab x (the nodes pass through every bin): the time-averaged profile, whose maximum is the
peak pressure compared and whose ends :func:`fitted_ends` locates. The means are over the window and over both
surfaces; the two halves of the window are kept (a steady-state check).
Forces per unit width (N/m).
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

#: CONTACT's collocation grid of examples/visc_cylindr.inp: the first element's centre and the element size (m)
GRID_X1, GRID_DX = -7.92e-3, 0.16e-3
#: the example's load (N/m), speed (m/s), radii (m), Poisson's ratio and glassy shear modulus (Pa)
LOAD, SPEED, RADIUS, NU, G_GLASSY, F_G = 600e3, 1.0, 0.1, 0.4, 1143e6, 1.0


@dataclass(frozen=True)
class ContactCase:
    """One case of CONTACT's examples/visc_cylindr.ref_out: the input (τ_c in s, None for an elastic case; the
    shear modulus G in Pa, the spring ratio f_g) and the output: PMAX (Pa) and the first and last element in
    contact (1-based, on :data:`GRID_X1`, :data:`GRID_DX`)."""

    number: int
    tau_c: float | None
    shear_modulus: float
    f_g: float
    pmax: float
    first: int
    last: int

    @property
    def label(self) -> str:
        if self.tau_c is None:
            return f"elastic, G = {self.shear_modulus / 1e6:g} N/mm²"
        return f"τ_c = {self.tau_c * 1e3:g} ms" if 0 < self.tau_c < 1 else f"τ_c = {self.tau_c:g} s"

    def element_x(self, i: int) -> float:
        """The centre of element i (1-based, m, CONTACT's x: the inlet at +x)."""
        return GRID_X1 + (i - 1) * GRID_DX

    @property
    def ends(self) -> tuple[float, float]:
        """The contact's trailing and leading ends (m, + toward the inlet), ± GRID_DX/2 each."""
        return self.element_x(self.first) - GRID_DX / 2, self.element_x(self.last) + GRID_DX / 2

    @property
    def half_width(self) -> float:
        lo, hi = self.ends
        return (hi - lo) / 2

    @property
    def centre_shift(self) -> float:
        """The contact's midpoint (m, + toward the inlet)."""
        lo, hi = self.ends
        return (hi + lo) / 2


#: CONTACT's results for the six cases of examples/visc_cylindr.inp, from examples/visc_cylindr.ref_out
#: (PMAX in N/mm², "FORM OF THE CONTACT" for the elements in contact), written here in SI
REFERENCE = (
    ContactCase(1, 0.0, G_GLASSY, F_G, 60.32e6, 11, 90),
    ContactCase(2, 0.009, G_GLASSY, F_G, 78.74e6, 26, 87),
    ContactCase(3, 0.045, G_GLASSY, F_G, 84.72e6, 26, 82),
    ContactCase(4, 2.0, G_GLASSY, F_G, 85.31e6, 23, 78),
    ContactCase(5, None, 571.5e6, 0.0, 60.32e6, 11, 90),
    ContactCase(6, None, G_GLASSY, 0.0, 85.29e6, 23, 78),
)


def reference(number: int) -> ContactCase:
    for c in REFERENCE:
        if c.number == number:
            return c
    raise InputError(f"case {number} is not one of CONTACT's visc_cylindr cases 1 … {len(REFERENCE)}")


def prony_from_contact(shear_modulus: float, nu: float, f_g: float, tau_c: float) -> tuple[float, float, float]:
    """(E0 Pa, g = k, τ s) of the model's one-term Prony cover for CONTACT's standard linear solid of glassy shear
    modulus ``shear_modulus`` (Pa), Poisson's ratio ``nu``, spring ratio f_g = (E_g − E_r)/E_r and creep time
    τ_c (s): E0 = 2 G_g (1 + ν), g = f_g/(1 + f_g) (so that E0 (1 − g) = E_g/(1 + f_g) = E_r), τ = τ_c/(1 + f_g)
    (the relaxation time; the retardation time of E(t) = E0 [1 − g (1 − e^{−t/τ})] is τ/(1 − g) = τ_c)."""
    return 2.0 * shear_modulus * (1.0 + nu), f_g / (1.0 + f_g), tau_c / (1.0 + f_g)


def pair_modulus(E1: float, nu1: float, E2: float, nu2: float) -> float:
    """E* (Pa) of two bodies in plane strain: 1/E* = (1 − ν₁²)/E₁ + (1 − ν₂²)/E₂."""
    return 1.0 / ((1.0 - nu1**2) / E1 + (1.0 - nu2**2) / E2)


def hertz(load: float, r1: float, r2: float, E1: float, nu1: float, E2: float, nu2: float) -> tuple[float, float]:
    """(a m, p0 Pa): the plane-strain Hertz half-width √(4 P R*/(π E*)) and peak pressure 2 P/(π a) of two
    cylinders of radii r1, r2 (m) under the line load ``load`` (N/m)."""
    a = rr.hertz_half_width(load, rr.effective_radius(r1, r2), pair_modulus(E1, nu1, E2, nu2))
    return a, 2.0 * load / (math.pi * a)


def elastic_moduli(case: ContactCase) -> tuple[float, float]:
    """(E_glassy, E_relaxed) (Pa) of a case's material; equal for an elastic case."""
    E = 2.0 * case.shear_modulus * (1.0 + NU)
    return E, E / (1.0 + case.f_g)


def half_space(case: ContactCase, cells: int = 800, half_span: float = 8e-3) -> rr.SteadyContact:
    """The steady half-space contact of the two cylinders of ``case`` (the boundary-element solution of
    :mod:`~fenics_barring.validation.rolling_resistance`, material entering at x < 0): the pair's compliances
    J = 2 (1 − ν²)/E glassy and relaxed, the relaxation length V τ_c (0: relaxed; an elastic case: one J)."""
    Eg, Er = elastic_moduli(case)
    j0, j_inf = 2 * (1 - NU**2) / Eg, 2 * (1 - NU**2) / Er
    ell = 0.0 if case.tau_c is None else SPEED * case.tau_c
    return rr.solve_contact(LOAD, rr.effective_radius(RADIUS, RADIUS), j0, j_inf, ell, half_span, cells)


def half_space_summary(case: ContactCase, cells: int = 800) -> dict:
    """The half-space solution's peak pressure (Pa), ends, half-width, midpoint and centroid (m, + toward the
    inlet) and spread half-width (m)."""
    s = half_space(case, cells)
    lo, hi = s.ends
    f_lo, f_hi = fitted_ends(-s.x[::-1], s.pressure[::-1])
    return {"pmax": float(s.pressure.max()), "ends": [-hi, -lo], "half_width": (hi - lo) / 2,
            "centre_shift": -(hi + lo) / 2, "centroid_shift": -s.centroid, "spread_half_width": s.spread_half_width,
            "fitted_half_width": (f_hi - f_lo) / 2, "fitted_centre_shift": (f_hi + f_lo) / 2}


# ------------------------------------------------------------------------------------------- the explicit model
def material_overrides(case: ContactCase) -> list[str]:
    """``section.key=value`` strings giving both covers ``case``'s material; τ_c = 0 is the relaxed elastic
    cover (its steady rolling is the elastic one with G_r: CONTACT's cases 1 and 5 are one problem)."""
    Eg, Er = elastic_moduli(case)
    if case.tau_c is None or case.tau_c == 0.0:
        E = Eg if case.tau_c is None else Er
        mat = {"E0": E, "g": "[]", "k": "[]", "tau": "[]"}
    else:
        E0, g, tau = prony_from_contact(case.shear_modulus, NU, case.f_g, case.tau_c)
        mat = {"E0": E0, "g": f"[{g!r}]", "k": f"[{g!r}]", "tau": f"[{tau!r}]"}
    return [f"{sec}.{key}={val!r}" if not isinstance(val, str) else f"{sec}.{key}={val}"
            for sec in ("material", "mating_roll.material") for key, val in mat.items()]


class NipSampler:
    """The contact forces on both surfaces' nodes, sampled around a step (the module's docstring)."""

    def __init__(self, solver, bin_width: float, span: float = 10e-3):
        if solver.comm.size > 1:
            raise InputError("the Wang & Knothe comparison runs serially (one MPI rank)")
        if solver.pair is None:
            raise InputError("mating_roll.inner_radius must be set: the comparison needs two covered rolls")
        self.solver = solver
        self.sides = []
        for cv, shift in ((solver.cover, None), (solver.pair.cover, solver.pair.rest_centre)):
            outer = np.flatnonzero(cv.is_outer).astype(np.int64)
            ring = outer[np.argsort(np.arctan2(cv.X[outer, 1], cv.X[outer, 0]), kind="stable")]
            self.sides.append((ring, cv.mass[ring][:, None]))
        self.edges = np.arange(-span, span + 0.5 * bin_width, bin_width)
        self.p_sum = np.zeros(self.edges.size - 1)
        self.count = np.zeros(self.edges.size - 1)
        self.rows = []

    def _states(self):
        s, pr = self.solver, self.solver.pair
        return ((s.x, s.v, s.f_lab, np.zeros(2)), (pr.x, pr.v, pr.f_lab, pr.rest_centre))

    def sample_step(self) -> None:
        """Step the solver once and sample the nip of that step."""
        before = [v[ring].copy() for (ring, _), (_, v, _, _) in zip(self.sides, self._states())]
        s = self.solver
        s.step()
        dt = s.dt
        row = []
        for (ring, m), v0, (x, v, f_lab, shift) in zip(self.sides, before, self._states()):
            f = m * (v[ring] - v0) / dt + f_lab[ring]
            mag = np.linalg.norm(f, axis=1)
            on = np.flatnonzero(mag > 1e-9 * max(mag.max(), 1.0))
            if on.size == 0:
                row.append([0.0] * 8)
                continue
            pos = x[ring] + shift
            prev, nxt = pos[(on - 1) % ring.size], pos[(on + 1) % ring.size]
            trib = 0.5 * np.linalg.norm(nxt - prev, axis=1)
            xs, fy = pos[on, 0], np.abs(f[on, 1])
            p = mag[on] / trib
            k = np.searchsorted(self.edges, xs) - 1
            ok = (k >= 0) & (k < self.p_sum.size)
            np.add.at(self.p_sum, k[ok], p[ok])
            np.add.at(self.count, k[ok], 1.0)
            P = float(fy.sum())
            xbar = float(np.sum(fy * xs) / P)
            var = float(np.sum(fy * xs**2) / P) - xbar**2
            lo, hi = xs.min() - 0.5 * trib[np.argmin(xs)], xs.max() + 0.5 * trib[np.argmax(xs)]
            row.append([P, xbar, 2.0 * math.sqrt(max(var, 0.0)), lo, hi, float(on.size), float(p.max()),
                        float(np.abs(f[on, 0]).sum())])
        self.rows.append(row)

    def profile(self) -> tuple[np.ndarray, np.ndarray]:
        """(bin centres m, mean nodal pressure Pa) of the bins that hold samples."""
        c = 0.5 * (self.edges[1:] + self.edges[:-1])
        has = self.count > 0
        return c[has], self.p_sum[has] / self.count[has]

    def summary(self, rows=None) -> dict:
        """Means over the samples and both surfaces, shifts + toward the inlet (−x)."""
        r = np.asarray(self.rows if rows is None else rows)   # (samples, 2 surfaces, 8)
        mean = r.mean(axis=0)                                  # per surface
        both = mean.mean(axis=0)
        P, xbar, spread, lo, hi, n, pnode, fx = both
        return {"P": P, "P_surfaces": mean[:, 0].tolist(), "P_std": float(r[:, :, 0].std()),
                "centroid_shift": -xbar, "spread_half_width": spread, "ends": [-hi, -lo],
                "half_width": (hi - lo) / 2, "centre_shift": -(hi + lo) / 2, "n_contact": n,
                "nodal_pmax_mean": pnode, "Fx_abs": fx, "samples": int(r.shape[0])}


def fitted_ends(x: np.ndarray, p: np.ndarray, lo: float = 0.2, hi: float = 0.8) -> tuple[float, float]:
    """The contact's two ends (m, in the order of ``x``) from a pressure profile p(x) (Pa, x increasing): on each
    side of the peak, the points with lo < p/p_max < hi, a quadratic in x fitted to p² there, and its root
    beyond them. Exact for a semi-ellipse (p² is a quadratic), and for any smooth contact to the order of the
    profile's departure from p ∝ √(distance to the end) over that range; finer than the nodes' spacing."""
    x, p = np.asarray(x, float), np.asarray(p, float)
    k = int(np.argmax(p))
    ends = []
    for side, sign in ((slice(None, k + 1), -1.0), (slice(k, None), 1.0)):
        xs, ps = x[side], p[side] / p[k]
        sel = (ps > lo) & (ps < hi)
        if sel.sum() < 3:
            raise ValueError(f"{int(sel.sum())} profile points between {lo} and {hi} of the peak: "
                             "too few to fit an end")
        c = np.polyfit(xs[sel], ps[sel] ** 2, 2)
        roots = np.roots(c)
        roots = roots[np.isreal(roots)].real
        far = xs[sel].min() if sign < 0 else xs[sel].max()
        beyond = roots[(roots - far) * sign >= 0]
        if beyond.size == 0:
            raise ValueError("the fitted p² has no root beyond the fitted points")
        ends.append(float(beyond[np.argmin(np.abs(beyond - far))]))
    return ends[0], ends[1]


def run_point(case_path, overrides, ref: ContactCase, settle: float, window: float, every: int = 4,
              comm=MPI.COMM_WORLD) -> dict:
    """One steady rolling of ``ref``'s material: the load ramp, ``settle`` s more, then the window of
    ``window`` s sampled on every ``every``-th step."""
    from fenics_barring.solver import Solver
    base = load_case(case_path, overrides)
    t_s = base.load.ramp_time + settle
    case = load_case(case_path, list(overrides) + material_overrides(ref) + [f"end_time={t_s + window!r}"])
    t0 = time.perf_counter()
    solver = Solver(case, comm)
    t_build = time.perf_counter() - t0
    sampler = NipSampler(solver, 0.5 * case.mesh_params().size_outer)   # the nodes pass through every bin
    n_from, n_to = int(math.ceil(t_s / solver.dt)), int(math.ceil((t_s + window) / solver.dt))
    trace_every = max(1, int(round(1e-3 / solver.dt)))
    trace = []    # (t s, core y m, the nip's vertical resultant on the upper cover N/m), every ≈ 1 ms
    while solver.n < n_from:
        solver.step()
        if solver.n % trace_every == 0:
            trace.append((solver.t, solver.y, solver.nip_sides[0][2]))
    y_start = solver.y
    while solver.n < n_to:
        if (solver.n - n_from) % every:
            solver.step()
        else:
            sampler.sample_step()
    if not np.all(np.isfinite(np.asarray(sampler.rows))):
        raise RuntimeError(f"the run went unstable before t = {solver.t:.6g} s (non-finite contact forces)")
    half = len(sampler.rows) // 2
    res = sampler.summary()
    res["halves"] = [sampler.summary(sampler.rows[:half]), sampler.summary(sampler.rows[half:])]
    x, p = sampler.profile()
    try:
        lo, hi = fitted_ends(-x[::-1], p[::-1])    # + toward the inlet
    except ValueError as err:                      # too coarse a profile: the run's other measures stand
        print(f"case {ref.number}: no fitted ends ({err})", file=sys.stderr)
        lo = hi = math.nan
    res.update(case=ref.number, profile_x=(-x).tolist(), profile_p=p.tolist(), pmax=float(p.max()),
               fitted_ends=[lo, hi], fitted_half_width=(hi - lo) / 2, fitted_centre_shift=(hi + lo) / 2,
               window=[t_s, t_s + window], dt=solver.dt, steps=solver.n,
               size_outer=float(case.mesh_params().size_outer),
               elements=solver.cover.stats["elements"] + solver.pair.cover.stats["elements"],
               core_drift=solver.y - y_start, core_y=solver.y, trace=trace, build_s=t_build,
               wall_s=time.perf_counter() - t0)
    return res


def compare(points: list[dict]) -> list[dict]:
    """Each measured point beside CONTACT's values, the half-space solution's and (elastic) Hertz's."""
    rows = []
    for p in points:
        ref = reference(p["case"])
        hs = half_space_summary(ref)
        scale = math.sqrt(LOAD / p["P"])     # the measured load's deviation, to first order (Hertz: a, p ∝ √P)
        row = {"case": ref.number, "label": ref.label, "size_outer": p["size_outer"], "P": p["P"],
               "model": {"half_width": p["half_width"] * scale, "centre_shift": p["centre_shift"],
                         "fitted_half_width": p["fitted_half_width"] * scale,
                         "fitted_centre_shift": p["fitted_centre_shift"],
                         "pmax": p["pmax"] * scale, "centroid_shift": p["centroid_shift"],
                         "spread_half_width": p["spread_half_width"] * scale},
               "contact": {"half_width": ref.half_width, "centre_shift": ref.centre_shift, "pmax": ref.pmax,
                           "resolution": GRID_DX / 2},
               "half_space": hs}
        if ref.tau_c is None or ref.tau_c == 0.0:
            E = elastic_moduli(ref)[0 if ref.tau_c is None else 1]
            a, p0 = hertz(LOAD, RADIUS, RADIUS, E, NU, E, NU)
            row["hertz"] = {"half_width": a, "pmax": p0}
        rows.append(row)
    return rows


def figure(points: list[dict], out: Path) -> None:
    """p/p0 against x/a_h (+ toward the inlet, CONTACT's normalisation by the relaxed Hertz values), the elastic
    cases on the left, the viscoelastic ones on the right: the half-space solution's lines, the model's binned
    nodal pressures (its finest surface mesh per case), CONTACT's PMAX (dotted) and ends (bars)."""
    from fenics_barring.plots.common import pyplot, save_figure
    plt = pyplot()
    Eg, Er = elastic_moduli(REFERENCE[0])
    a_h, p0 = hertz(LOAD, RADIUS, RADIUS, Er, NU, Er, NU)
    finest = {}
    for p in points:
        if p["case"] not in finest or p["size_outer"] < finest[p["case"]]["size_outer"]:
            finest[p["case"]] = p
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    panels = ((axes[0], "elastic", (1, 5, 6)), (axes[1], "viscoelastic, f_g = 1", (2, 3, 4)))
    for ax, title, numbers in panels:
        for i, num in enumerate(n for n in numbers if n in finest):
            ref, col, pt = reference(num), f"C{i}", finest[num]
            s = half_space(ref)
            ax.plot(-s.x / a_h, s.pressure / p0, "-", color=col, lw=1.2,
                    label=f"case {num}, {ref.label}: half-space (BEM)")
            ax.plot(np.asarray(pt["profile_x"]) / a_h, np.asarray(pt["profile_p"]) / p0, "o", ms=2.2, color=col,
                    label=f"explicit model, {pt['size_outer'] * 1e3:g} mm surface mesh")
            lo, hi = ref.ends
            ax.plot([lo / a_h, hi / a_h], [0.0, 0.0], "|", ms=12, mew=1.5, color=col)
            ax.plot([lo / a_h, hi / a_h], [ref.pmax / p0] * 2, ":", color=col, lw=1)
        ax.set_xlabel("x / a_h  (+: toward the inlet)")
        ax.set_title(title, fontsize=9)
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=6.5, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2)
    axes[0].set_ylabel("p / p0")
    axes[0].set_ylim(-0.05, 1.5)
    fig.suptitle(f"two PA6 cylinders, 600 N/mm, 1 m/s; a_h = {a_h * 1e3:.2f} mm, p0 = {p0 / 1e6:.1f} N/mm² "
                 "(Hertz, G_r); CONTACT: ends |, PMAX dotted", fontsize=9)
    save_figure(fig, out, ("png",), dpi=130, bbox_inches="tight")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m fenics_barring.validation.wang_knothe",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("--case", default="docs/cases/wang-knothe.toml")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE")
    ap.add_argument("--cases", default="1,2,3,4,6",
                    help="comma-separated CONTACT case numbers 1-6 (1 and 5 are one run: the relaxed elastic cover)")
    ap.add_argument("--settle", type=float, default=0.12, help="time after the load ramp before the window, s")
    ap.add_argument("--window", type=float, default=0.01, help="the sampled window, s")
    ap.add_argument("--out", type=Path, required=True, help="directory for wang-knothe.json (points are appended)")
    ap.add_argument("--figure", type=Path, default=None, help="figure stem (default OUT/wang-knothe-pressure)")
    ap.add_argument("--table", type=Path, default=None, help="the comparison's JSON (default OUT/comparison.json)")
    args = ap.parse_args(argv)
    try:
        numbers = [int(s) for s in args.cases.split(",") if s.strip()]
    except ValueError:
        print(f"--cases = {args.cases!r} must be comma-separated case numbers 1 … {len(REFERENCE)}", file=sys.stderr)
        return 2
    for name in ("settle", "window"):
        if not getattr(args, name) > 0:
            print(f"--{name} = {getattr(args, name)!r} must be > 0 (s)", file=sys.stderr)
            return 2
    try:
        refs = [reference(n) for n in numbers]
        args.out.mkdir(parents=True, exist_ok=True)
        store = args.out / "wang-knothe.json"
        points = json.loads(store.read_text())["points"] if store.exists() else []
        for ref in refs:
            p = run_point(args.case, args.set, ref, args.settle, args.window)
            points = [q for q in points if (q["case"], q["size_outer"]) != (p["case"], p["size_outer"])] + [p]
            store.write_text(json.dumps({"points": points}, indent=1))
            print(f"case {ref.number} ({ref.label}): P = {p['P']:.5g} N/m, a = {p['half_width'] * 1e3:.3f} mm, "
                  f"pmax = {p['pmax'] / 1e6:.2f} MPa, centroid shift {p['centroid_shift'] * 1e3:+.3f} mm, "
                  f"dt {p['dt']:.3g} s, {p['steps']} steps, wall {p['wall_s']:.0f} s", flush=True)
    except InputError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    rows = compare(points)
    table = args.table or args.out / "comparison.json"
    table.parent.mkdir(parents=True, exist_ok=True)
    table.write_text(json.dumps({"rows": rows}, indent=1) + "\n")
    for r in sorted(rows, key=lambda r: (r["case"], r["size_outer"])):
        m, c, h = r["model"], r["contact"], r["half_space"]
        print(f"case {r['case']} h={r['size_outer'] * 1e3:g} mm: a {m['fitted_half_width'] * 1e3:.3f} (CONTACT "
              f"{c['half_width'] * 1e3:.2f} ± 0.08, half-space {h['fitted_half_width'] * 1e3:.3f}) mm; pmax "
              f"{m['pmax'] / 1e6:.2f} ({c['pmax'] / 1e6:.2f}) MPa; centre {m['fitted_centre_shift'] * 1e3:+.3f} "
              f"({c['centre_shift'] * 1e3:+.2f}, {h['fitted_centre_shift'] * 1e3:+.3f}) mm; centroid "
              f"{m['centroid_shift'] * 1e3:+.3f} (half-space {h['centroid_shift'] * 1e3:+.3f}) mm; a_sigma "
              f"{m['spread_half_width'] * 1e3:.3f} ({h['spread_half_width'] * 1e3:.3f}) mm")
    figure(points, args.figure or args.out / "wang-knothe-pressure")
    return 0


if __name__ == "__main__":
    sys.exit(main())
