"""The two covered rolls over speed and diameter ratio (:func:`ratio_map`, :class:`RatioMap`): the growth rates in
the (ω, D_l/D_u) plane, the windows σ > 0, the figure (:func:`plot_ratio_map`) and the command
(:func:`run_ratio_map`, ``python -m fenics_barring predict --ratio A:B:STEP`` for a case with a covered mating
roll).

Each ratio D_l/D_u = R_l/R_u is a mating roll of radius R_l = ratio · R_u with the case's cover thickness,
material, mesh, mass and support (:meth:`TwoCovers.from_case`): both static nips are solved again (nip.py,
cached), and the mating roll turns at ω_l = s_r ω/ratio. The upper cover's memory resonates where N ω = ω_c
(ω_c = Im s of a coupled mode), at speeds that barely move with the ratio; the mating cover's where M ω_l = ω_c,
i.e. ω = ratio · ω_c/(M s_r): lines through the origin of the plane.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fenics_barring.predict.two_covers import TwoCovers

log = logging.getLogger("fenics_barring")


@dataclass
class RatioMap:
    """Growth rates over speeds and diameter ratios.

    Attributes:
        omega: (n_ω,) upper roll's speeds (rad/s). ratio: (n_r,) diameter ratios D_l/D_u (-).
        speed_ratio: the case's surface-speed ratio s_r (-): ω_l = s_r ω/ratio.
        sigma: (n_r, n_ω) max Re s over every root (1/s). polygon: (n_r, n_ω) N = round(Im s/ω) of that root.
        origin: (n_r, n_ω) its origin (``"core"``, ``"mating"``, ``"memory tau=…"``, ``"mating memory tau=…"``).
        sigma_modes: (n_r, n_ω) max Re s of the two coupled modes (1/s).
        mode_freq: (n_r, n_ω) Im s/2π of the ``"core"`` root (Hz).
        regeneration_upper, regeneration_mating: (n_r, n_ω) max 1 + τ Re s over the upper and the mating cover's
            memory roots (-; ≥ 1: the imprint grows).
        k_upper, k_mating: (n_r,) the two covers' static nip stiffnesses (N/m).
    """

    omega: np.ndarray
    ratio: np.ndarray
    speed_ratio: float
    sigma: np.ndarray
    polygon: np.ndarray
    origin: list
    sigma_modes: np.ndarray
    mode_freq: np.ndarray
    regeneration_upper: np.ndarray
    regeneration_mating: np.ndarray
    k_upper: np.ndarray
    k_mating: np.ndarray

    def windows(self) -> list[list[tuple[float, float]]]:
        """Per ratio, the speed intervals (ω_lo, ω_hi) (rad/s) with σ > 0, the edges at the linear interpolation of
        σ's zero crossing (a map edge where σ > 0 there)."""
        out = []
        for row in np.nan_to_num(self.sigma, nan=-np.inf):  # a speed without roots is no window
            spans, lo = [], None
            for j, sg in enumerate(row):
                if sg > 0 and lo is None:
                    lo = self.omega[0] if j == 0 else _zero(self.omega[j - 1], self.omega[j], row[j - 1], sg)
                if sg <= 0 and lo is not None:
                    spans.append((float(lo), float(_zero(self.omega[j - 1], self.omega[j], row[j - 1], sg))))
                    lo = None
            if lo is not None:
                spans.append((float(lo), float(self.omega[-1])))
            out.append(spans)
        return out

    def to_dict(self) -> dict:
        nan = lambda a: [[None if not np.isfinite(x) else float(x) for x in row] for row in a]  # noqa: E731
        return {"omega": self.omega.tolist(), "ratio": self.ratio.tolist(), "speed_ratio": self.speed_ratio,
                "sigma": nan(self.sigma), "polygon": self.polygon.tolist(), "origin": self.origin,
                "sigma_modes": nan(self.sigma_modes), "core_freq_hz": nan(self.mode_freq),
                "regeneration_upper": nan(self.regeneration_upper),
                "regeneration_mating": nan(self.regeneration_mating),
                "k_upper": self.k_upper.tolist(), "k_mating": self.k_mating.tolist(),
                "windows": [[list(w) for w in row] for row in self.windows()]}


def _zero(x0, x1, y0, y1):
    """The zero of the line through (x0, y0), (x1, y1); the finite side's x where the other y is −inf."""
    if not np.isfinite(y0):
        return x1
    if not np.isfinite(y1):
        return x0
    return x0 - y0 * (x1 - x0) / (y1 - y0)


def ratio_map(case, omegas, ratios, kind: str = "fe", placements: int = 16, use_cache: bool = True, cache_dir=None,
              n_max: int | None = None, sigma_min: float = -200.0) -> RatioMap:
    """The roots of :class:`TwoCovers` at every speed ``omegas`` (rad/s) for every diameter ratio ``ratios`` (-)."""
    omegas, ratios = np.asarray(omegas, float), np.asarray(ratios, float)
    shape = (ratios.size, omegas.size)
    sig, smode, freq, ru, rl = (np.full(shape, np.nan) for _ in range(5))
    pol = np.zeros(shape, int)
    org = [[""] * omegas.size for _ in ratios]
    ku, kl = np.zeros(ratios.size), np.zeros(ratios.size)
    for i, ratio in enumerate(ratios):
        t0 = time.perf_counter()
        model = TwoCovers.from_case(case, kind, placements, use_cache, cache_dir, diameter_ratio=float(ratio))
        ku[i], kl[i] = model.upper.k_n, model.lower.k_n
        for j, om in enumerate(omegas):
            roots = model.roots(float(om), n_max, sigma_min)
            top = max(roots, key=lambda r: r.growth, default=None)
            if top is not None:
                sig[i, j], pol[i, j], org[i][j] = top.growth, top.polygon, top.origin
            modes = [r for r in roots if r.origin in ("core", "mating")]
            smode[i, j] = max((r.growth for r in modes), default=np.nan)
            freq[i, j] = next((r.frequency for r in modes if r.origin == "core"), np.nan)
            ru[i, j] = max((r.regeneration for r in roots if r.origin.startswith("memory")), default=np.nan)
            rl[i, j] = max((r.regeneration for r in roots if r.origin.startswith("mating memory")), default=np.nan)
        log.info("D_l/D_u = %.3f: %d speeds in %.1f s (%d of %d ratios)", ratio, omegas.size, time.perf_counter() - t0,
                 i + 1, ratios.size)
    return RatioMap(omegas, ratios, case.mating_roll.speed_ratio, sig, pol, org, smode, freq, ru, rl, ku, kl)


def plot_ratio_map(m: RatioMap, out_stem: Path, formats=("png", "pdf"), title: str = "") -> list[Path]:
    """The (ω, D_l/D_u) plane (matplotlib Agg): the coupled modes' growth rate (colour, red > 0) with the contour
    σ = 0 of the max over every root (the windows), and the larger regeneration ratio of the two covers' memories;
    the resonances N ω = ω_c of the upper cover (dashed) and M ω_l = ω_c of the mating cover (dotted),
    ω_c = 2π × the core root's frequency."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import TwoSlopeNorm

    fig, (ax, axr) = plt.subplots(1, 2, figsize=(11, 4.8), sharey=True)
    top = max(float(np.nanmax(m.sigma_modes)), 1e-3)
    norm = TwoSlopeNorm(vmin=min(float(np.nanmin(m.sigma_modes)), -1e-3), vcenter=0.0, vmax=top)
    pc = ax.pcolormesh(m.omega, m.ratio, m.sigma_modes, cmap="RdBu_r", norm=norm, shading="nearest")
    fig.colorbar(pc, ax=ax, label="coupled modes' max Re s (1/s)")
    if np.nanmax(m.sigma) > 0 and m.omega.size > 1 and m.ratio.size > 1:
        ax.contour(m.omega, m.ratio, m.sigma, levels=[0.0], colors="k", linewidths=1.0)
    reg = np.fmax(m.regeneration_upper, m.regeneration_mating)
    pr = axr.pcolormesh(m.omega, m.ratio, reg, cmap="viridis", shading="nearest")
    fig.colorbar(pr, ax=axr, label="max regeneration r = 1 + τ Re s (-)")
    wc = 2 * math.pi * np.nanmedian(m.mode_freq, axis=1)  # per ratio
    lo, hi = m.omega.min(), m.omega.max()
    for a in (ax, axr):
        for N in range(1, int(np.nanmax(wc) / lo) + 2):
            w = wc / N
            inside = np.flatnonzero((w >= lo) & (w <= hi))
            if inside.size:
                a.plot(w, m.ratio, "--", color="w" if a is axr else "k", lw=0.7)
                a.annotate(f"N={N}", (w[inside[-1]], m.ratio[inside[-1]]), fontsize=7, color="tab:red")
        for M in range(1, int(np.nanmax(wc * m.ratio) / (m.speed_ratio * lo)) + 2):
            w = m.ratio * wc / (M * m.speed_ratio)
            inside = np.flatnonzero((w >= lo) & (w <= hi))
            if inside.size:
                a.plot(w, m.ratio, ":", color="w" if a is axr else "k", lw=0.9)
                a.annotate(f"M={M}", (w[inside[-1]], m.ratio[inside[-1]]), fontsize=6, color="tab:orange")
        a.set_xlim(lo, hi)
        a.set_xlabel("ω (rad/s), upper roll")
    ax.set_ylabel("diameter ratio D_l/D_u (-)")
    ax.set_title("windows: max Re s over all roots > 0 inside the black contour", fontsize=9)
    axr.set_title("dashed: N ω = ω_c (upper cover), dotted: M ω_l = ω_c (mating cover)", fontsize=9)
    fig.suptitle(title or "two covered rolls: delay-model predictor", fontsize=10)
    fig.tight_layout()
    from fenics_barring.plots.common import save_figure
    return save_figure(fig, out_stem, formats)


def run_ratio_map(case, omegas, ratios, out_dir: Path, kind: str = "fe", placements: int = 16,
                  n_max: int | None = None, use_cache: bool = True, formats=("png", "pdf"), cache_dir=None) -> dict:
    """The command: :func:`ratio_map`, a table per ratio (nips, core root, max σ, windows), two_covers.json and
    two_covers_map.png/pdf in ``out_dir``; returns the JSON's content (the map and the wall time, s)."""
    from fenics_barring.io import jsonable, write_json
    t0 = time.perf_counter()
    m = ratio_map(case, omegas, ratios, kind, placements, use_cache, cache_dir, n_max)
    wall = time.perf_counter() - t0
    log.info("%7s %11s %11s %9s %10s %11s %5s  %s", "D_l/D_u", "k_u (N/m)", "k_l (N/m)", "core Hz", "modes σ",
             "max σ", "N", "windows σ > 0 (rad/s)")
    for i, ratio in enumerate(m.ratio):
        j = int(np.nanargmax(m.sigma[i]))
        spans = ", ".join(f"{a:.1f}-{b:.1f}" for a, b in m.windows()[i]) or "none"
        log.info("%7.3f %11.4g %11.4g %9.2f %10.3f %11.4g %5d  %s (max at %.1f rad/s, %s)", ratio, m.k_upper[i],
                 m.k_mating[i], np.nanmedian(m.mode_freq[i]), np.nanmax(m.sigma_modes[i]), m.sigma[i, j],
                 m.polygon[i, j], spans, m.omega[j], m.origin[i][j])
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = plot_ratio_map(m, out_dir / "two_covers_map", formats,
                           title=f"case {case.name}, two covered rolls ({kind} kernel): the predictor's map")
    result = {"case": case.name, "kind": kind, "map": m.to_dict(), "timing_s": {"map": wall}}
    write_json(out_dir / "two_covers.json", jsonable(result))
    log.info("%d ratios x %d speeds in %.1f s; wrote %s and %s", m.ratio.size, m.omega.size, wall,
             out_dir / "two_covers.json", ", ".join(str(p) for p in paths))
    return result
