"""``material fit``: a cover's ``[material]`` section from a DMA sweep or a relaxation test.

Data file → (raw sets: master curve and shift factors, :mod:`fenics_barring.viscoelastic_data`)
→ Prony series (:mod:`fenics_barring.prony_fit`) → a TOML case file holding the ``[material]``
section, and a figure of the data against the fit.

What the section holds (SPEC §3.1):

* E0 and g from the measured modulus: uniaxial data give E0 directly; shear data give G0 and
  E0 = 2 (1 + ν) G0. ν is an input (``--nu``), not measured.
* k = g: with one measured modulus the bulk weights are taken equal to the shear ones, as the
  paper takes them, with the same τ (no bulk data are read).
* tau at the reference temperature; ``reference_temperature``, ``wlf_c1``, ``wlf_c2`` (fitted to
  the shift factors, or stated) and ``temperature`` (the operating temperature, default the
  reference): the model then relaxes with τ_i a_T.
"""

from __future__ import annotations

import logging
import math
import textwrap
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fenics_barring import viscoelastic_data as vd
from fenics_barring.errors import InputError
from fenics_barring.prony_fit import WEIGHTINGS, PronyFit, fit_prony, relaxation_modulus, storage_loss

log = logging.getLogger(__name__)


@dataclass
class CoverFit:
    """Everything ``material fit`` found: the master curve, its shifts and WLF fit, the Prony fit."""

    data: vd.ModulusData
    master: vd.ModulusData
    shifts: vd.ShiftFactors | None
    wlf: vd.WLF | None
    wlf_stated: bool
    prony: PronyFit
    nu: float
    T_ref: float | None
    temperature: float | None

    @property
    def E0(self) -> float:
        """Instantaneous Young's modulus (Pa): measured, or 2 (1 + ν) G0 from shear data."""
        return self.prony.M0 if self.data.modulus == "E" else 2.0 * (1.0 + self.nu) * self.prony.M0

    def material(self) -> dict:
        """The ``[material]`` keys (SI units, °C)."""
        out = {"E0": self.E0, "nu": self.nu, "g": list(self.prony.g), "k": list(self.prony.g),
               "tau": list(self.prony.tau)}
        if self.T_ref is not None:
            out["reference_temperature"] = self.T_ref
            out["temperature"] = self.temperature if self.temperature is not None else self.T_ref
        if self.wlf is not None:
            out["wlf_c1"], out["wlf_c2"] = self.wlf.C1, self.wlf.C2
        return out


def fit_cover(path, nu: float, T_ref: float | None = None, temperature: float | None = None,
              wlf: tuple[float, float] | None = None, shift_file=None, tolerance: float = 0.005,
              per_decade: int = 2, weighting: str = "relative") -> CoverFit:
    """Read ``path``, build the master curve at ``T_ref`` (°C) if the file holds raw sets, fit the Prony series.

    Args:
        nu: Poisson's ratio of the cover (an input: a DMA sweep measures one modulus).
        T_ref: reference temperature (°C): of a master-curve file, or the set raw sets are shifted to
            (default the middle one).
        temperature: operating temperature (°C) written as ``material.temperature`` (default T_ref).
        wlf: stated WLF constants (C1, C2) at T_ref; else fitted to the shift factors (raw sets or
            ``shift_file``).
        shift_file: shift factors (T, log_aT) of a master-curve file, relative to T_ref.
        tolerance, per_decade, weighting: of :func:`fenics_barring.prony_fit.fit_prony`.
    """
    if not -1.0 < nu < 0.5:
        raise InputError(f"--nu = {nu:g} is outside the allowed range (-1, 0.5)")
    if not 0.0 < tolerance < 1.0:
        raise InputError(f"--tolerance = {tolerance:g} must be in (0, 1)")
    data = vd.read_test_data(path)
    shifts = None
    if data.T is not None:
        if shift_file is not None:
            raise InputError(f"--shift-factors is for a master curve; {path} holds raw sets (column T), whose shift "
                             "factors are found from the sets")
        master, shifts = vd.master_curve(data, T_ref)
        T_ref = shifts.T_ref
    else:
        master = data
        if shift_file is not None:
            if T_ref is None:
                raise InputError("--shift-factors needs --reference-temperature (the master curve's temperature)")
            shifts = vd.read_shift_factors(shift_file, T_ref)
    if (temperature is not None or wlf is not None) and T_ref is None:
        raise InputError("--temperature and --wlf need --reference-temperature for a master curve")
    stated = wlf is not None
    if stated:
        for name, value in zip(("C1", "C2"), wlf):
            if not value > 0:
                raise InputError(f"--wlf {name} = {value:g} must be > 0")
        law = vd.WLF(float(wlf[0]), float(wlf[1]), float(T_ref))
    else:
        law = vd.fit_wlf(shifts) if shifts is not None else None
    if temperature is not None and temperature != T_ref:
        if law is None:
            raise InputError(f"--temperature {temperature:g} differs from the reference {T_ref:g} C: WLF constants "
                             "are needed (--wlf C1 C2, raw sets or --shift-factors)")
        vd.check_temperature(temperature, law)
    prony = fit_prony(master, tolerance=tolerance, per_decade=per_decade, weighting=weighting)
    return CoverFit(data, master, shifts, law, stated, prony, nu, T_ref, temperature)


def undetermined_note(shifts: vd.ShiftFactors) -> str:
    """One line on the sets whose shift the data do not determine."""
    temps = ", ".join(f"{T:.4g}" for T in shifts.T[shifts.undetermined])
    return (f"The sets at {temps} C do not superpose on their neighbours: their shift is the least overlap "
            "allowed (half a set), not a match; the master curve and WLF there are not reliable.")


# ------------------------------------------------------------------------------------ output
def _toml_value(value) -> str:
    """A number to 10 significant digits (TOML reads ``1e-05`` and ``3516600000`` alike), a list four a line."""
    if isinstance(value, (list, tuple)):
        rows = [", ".join(f"{float(v):.10g}" for v in value[i:i + 4]) for i in range(0, len(value), 4)]
        return "[\n    " + ",\n    ".join(rows) + ",\n]"
    return f"{float(value):.10g}"


#: the tables ``material fit`` writes a cover into: the upper roll's, or a covered mating roll's
SECTIONS = ("material", "mating_roll.material")


def cover_toml(fit: CoverFit, source: str, section: str = "material") -> str:
    """The case file text: a comment block on where the cover comes from and how well it fits, then the cover's
    table, ``[material]`` or ``[mating_roll.material]`` (``section``, one of :data:`SECTIONS`)."""
    p = fit.prony
    span = fit.master.x
    kind = {"freq": ("f", "Hz", "reduced frequency"), "time": ("t", "s", "reduced time")}[fit.data.domain]
    sets = ("a master curve" if fit.data.T is None else
            f"raw sets at {np.unique(fit.data.T).size} temperatures, shifted to {fit.T_ref:g} C")
    lines = [f"# Cover fitted by `python -m fenics_barring material fit` from {source}",
             f"# ({sets}, {span.size} points, {kind[2]} {kind[0]} = {span.min():.3g} ... {span.max():.3g} {kind[1]}).",
             f"# Prony series: {p.n_terms} terms (from {p.n_start}); relative error of the fit over the data: "
             f"RMS {100 * p.rms:.3g} %, max {100 * p.max_error:.3g} %.",
             f"# Measured modulus {fit.data.modulus}; nu = {fit.nu:g} is an input, not measured; "
             "k = g (one modulus measured: the bulk weights are the shear ones, as the paper takes them)."]
    if not p.plateau:
        lines.append(f"# The data do not reach a plateau at the slow end: E_inf = {fit.E0 * (1 - p.g.sum()):.4g} Pa "
                     "(the long-time stiffness) is not fixed by them.")
    if fit.shifts is not None and fit.shifts.n_undetermined:
        lines.append(f"# {undetermined_note(fit.shifts)}")
    if fit.wlf is not None:
        how = "stated" if fit.wlf_stated else f"fitted to the shift factors, R^2 = {fit.wlf.r2:.4f}"
        lines.append(f"# WLF C1 = {fit.wlf.C1:.5g}, C2 = {fit.wlf.C2:.5g} K at {fit.T_ref:g} C ({how}).")
        if not fit.wlf_stated and not fit.wlf.fits:
            lines.append(f"# The WLF fit is poor (R^2 < {vd.WLF_R2_MIN}): a_T away from the measured temperatures "
                         "is not reliable.")
    lines = [wrapped for line in lines for wrapped in textwrap.wrap(line, 118, subsequent_indent="# ")]
    lines += ["", f"[{section}]"]
    lines += [f"{key} = {_toml_value(value)}" for key, value in fit.material().items()]
    return "\n".join(lines) + "\n"


def plot_fit(fit: CoverFit, path: Path):
    """Storage and loss modulus, tan δ against frequency (data and fit) and the shift factors; error in the title."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p, m, unit = fit.prony, fit.master, 1e6
    fig, axes = plt.subplots(2, 2, figsize=(11, 8))
    (a_st, a_lo), (a_tan, a_sh) = axes
    if m.domain == "freq":
        f = np.geomspace(m.x.min(), m.x.max(), 400)
        a_st.loglog(m.x, m.stor / unit, "o", ms=3, label="data")
        a_lo.loglog(m.x, m.loss / unit, "o", ms=3, label="data")
        a_tan.semilogx(m.x, m.loss / m.stor, "o", ms=3, label="data")
    else:
        f = np.geomspace(1.0 / (2 * math.pi * m.x.max()), 1.0 / (2 * math.pi * m.x.min()), 400)
        a_st.loglog(1.0 / (2 * math.pi * m.x), m.relax / unit, "o", ms=3, label="E(t) data at f = 1/(2πt)")
    st, lo = storage_loss(p.M0, p.g, p.tau, 2 * math.pi * f)
    a_st.loglog(f, st / unit, "-", label="Prony fit")
    if m.domain == "time":
        a_st.loglog(1.0 / (2 * math.pi * m.x), relaxation_modulus(p.M0, p.g, p.tau, m.x) / unit, "--",
                    label="fit E(t)")
    a_lo.loglog(f, lo / unit, "-", label="Prony fit")
    a_tan.semilogx(f, lo / st, "-", label="Prony fit")
    M = fit.data.modulus
    stor_name = f"{M}′ (MPa)" if m.domain == "freq" else f"{M}(t) at t = 1/(2πf), {M}′ (MPa)"
    for ax, name in ((a_st, stor_name), (a_lo, f"{M}″ (MPa)"), (a_tan, "tan δ")):
        ax.set_xlabel("frequency (Hz)" if fit.data.T is None else f"reduced frequency f a_T at {fit.T_ref:g} °C (Hz)")
        ax.set_ylabel(name)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    if fit.shifts is not None:
        a_sh.plot(fit.shifts.T, fit.shifts.log_aT, "o", label="shift factors")
        if fit.shifts.n_undetermined:
            bad = fit.shifts.undetermined
            a_sh.plot(fit.shifts.T[bad], fit.shifts.log_aT[bad], "x", color="C3", ms=10,
                      label="not superposing: shift not determined")
    if fit.wlf is not None:
        lo_T = max(fit.wlf.T_ref - 0.9 * fit.wlf.C2, (fit.shifts.T.min() if fit.shifts is not None else fit.T_ref) - 20)
        hi_T = (fit.shifts.T.max() if fit.shifts is not None else fit.T_ref) + 20
        T = np.linspace(lo_T, hi_T, 200)
        if fit.wlf_stated or fit.wlf.fits:
            label = (f"WLF C1 = {fit.wlf.C1:.4g}, C2 = {fit.wlf.C2:.4g} K"
                     + (" (stated)" if fit.wlf_stated else f", R² = {fit.wlf.r2:.4f}"))
        else:
            label = f"WLF does not fit the shifts (R² = {fit.wlf.r2:.3f} < {vd.WLF_R2_MIN})"
        a_sh.plot(T, fit.wlf.log_shift(T), "-", label=label)
    if fit.temperature is not None and fit.wlf is not None:
        a_sh.axvline(fit.temperature, color="k", ls=":", label=f"operating {fit.temperature:g} °C")
    if fit.shifts is None and fit.wlf is None:
        a_sh.text(0.5, 0.5, "master curve at one temperature:\nno shift factors", ha="center", va="center",
                  transform=a_sh.transAxes)
    a_sh.set_xlabel("temperature (°C)")
    a_sh.set_ylabel("log₁₀ a_T")
    a_sh.grid(True, alpha=0.3)
    if a_sh.get_legend_handles_labels()[0]:
        a_sh.legend(fontsize=8)
    fig.suptitle(f"{Path(fit.data.source).name}: {p.n_terms}-term Prony fit, relative error RMS "
                 f"{100 * p.rms:.2g} %, max {100 * p.max_error:.2g} %" +
                 (f" (T_ref = {fit.T_ref:g} °C)" if fit.T_ref is not None else ""))
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


# ------------------------------------------------------------------------------------ command
def add_parser(sub, parents):
    """``material fit DATA --out COVER.toml``."""
    material = sub.add_parser("material", parents=parents, help="covers from measurements: Prony series fits")
    verbs = material.add_subparsers(dest="material_command", metavar="VERB", required=True)
    fit = verbs.add_parser("fit", parents=parents,
                           help="fit a Prony series to a DMA sweep or relaxation test (pyvisco's CSV layouts)")
    fit.add_argument("data", type=Path, metavar="DATA",
                     help="CSV: a row of names (f,E_stor,E_loss | t,E_relax; G_ for shear; T for raw sets), a row "
                          "of units (Hz|s, Pa|kPa|MPa|GPa, C)")
    fit.add_argument("--out", type=Path, required=True, metavar="COVER.toml", help="case file with [material]")
    fit.add_argument("--section", default="material", choices=SECTIONS,
                     help="the table the cover is written into: the upper roll's, or a covered mating roll's "
                          "(default: %(default)s)")
    fit.add_argument("--nu", type=float, required=True, help="Poisson's ratio of the cover (an input, not measured)")
    fit.add_argument("--reference-temperature", type=float, metavar="C",
                     help="temperature of a master curve, or the set raw sets are shifted to (default: the middle)")
    fit.add_argument("--temperature", type=float, metavar="C",
                     help="operating temperature written as material.temperature (default: the reference)")
    fit.add_argument("--wlf", type=float, nargs=2, metavar=("C1", "C2"),
                     help="stated WLF constants at the reference (default: fitted to the shift factors)")
    fit.add_argument("--shift-factors", type=Path, metavar="CSV", help="shift factors T,log_aT of a master curve")
    fit.add_argument("--tolerance", type=float, default=0.005,
                     help="largest and RMS error the term reduction may reach, relative to each point (to the "
                          "largest modulus with --weighting modulus), or 1.1 x the full fit's if larger "
                          "(default: %(default)s)")
    fit.add_argument("--per-decade", type=int, default=2, choices=(1, 2, 3, 4),
                     help="relaxation times per decade before the reduction (default: %(default)s)")
    fit.add_argument("--weighting", default="relative", choices=WEIGHTINGS,
                     help="residuals relative to each point, or in units of the largest modulus as pyvisco and "
                          "ANSYS (default: %(default)s)")
    fit.add_argument("--figure", type=Path, metavar="FILE", help="figure of the fit (default: COVER.png)")


def cmd_material(args, comm):
    """Fit, then write the case file and the figure (rank 0 only); nothing is written on bad input."""
    if comm.rank != 0:
        return 0
    fit = fit_cover(args.data, args.nu, args.reference_temperature, args.temperature, args.wlf, args.shift_factors,
                    args.tolerance, args.per_decade, args.weighting)
    from fenics_barring import config
    section = getattr(args, "section", "material")
    text = cover_toml(fit, args.data.name, section)
    data = tomllib.loads(text)  # the written section passes the case checks
    if section == "material":
        config.case_from_dict(data)
    else:
        config.MatingMaterial(**data["mating_roll"]["material"])
    figure = args.figure if args.figure is not None else args.out.with_suffix(".png")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    plot_fit(fit, figure)
    args.out.write_text(text)
    p = fit.prony
    log.info("%s: %d-term Prony series (from %d), relative error RMS %.3g %%, max %.3g %%", args.data, p.n_terms,
             p.n_start, 100 * p.rms, 100 * p.max_error)
    if fit.shifts is not None and fit.shifts.n_undetermined:
        log.warning("%s", undetermined_note(fit.shifts))
    if not p.plateau:
        log.warning("the data do not reach a plateau at the slow end: the equilibrium modulus is not fixed by them")
    if fit.wlf is not None:
        log.info("WLF C1 = %.5g, C2 = %.5g K at %g C%s", fit.wlf.C1, fit.wlf.C2, fit.T_ref,
                 " (stated)" if fit.wlf_stated else f", R^2 = {fit.wlf.r2:.4f}")
    log.info("wrote %s and %s", args.out, figure)
    return 0
