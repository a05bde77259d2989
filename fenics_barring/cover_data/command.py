"""``material fit``: a cover's ``[material]`` section from a DMA sweep or a relaxation test.

Data file → (raw sets: master curve and shift factors, :mod:`fenics_barring.cover_data.master_curve`)
→ Prony series (:mod:`fenics_barring.cover_data.prony`) → a TOML case file holding the ``[material]``
section, and a figure of the data against the fit.

What the section holds:

* E0 and g from the measured modulus: uniaxial data give E0 directly; shear data give G0 and
  E0 = 2 (1 + ν) G0. ν is an input (``--nu``), not measured.
* k, the bulk weights (one modulus is measured, no bulk data are read), by ``--bulk``:
  ``same``, k = g with the same τ (ν constant in time, as the paper takes its cover), or
  ``elastic``, k = 0 (a bulk modulus that does not relax, K∞ = K0).
* tau at the reference temperature; ``reference_temperature``, ``wlf_c1``, ``wlf_c2`` (a WLF or
  Arrhenius law fitted to the shift factors and accepted by its RMS in decades, or stated) and
  ``temperature`` (the operating temperature, default the reference): the model then relaxes
  with τ_i a_T.
"""

from __future__ import annotations

import logging
import math
import textwrap
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fenics_barring.cover_data import files
from fenics_barring.cover_data import master_curve as mc
from fenics_barring.cover_data.prony import WEIGHTINGS, PronyFit, fit_prony, relaxation_modulus, storage_loss
from fenics_barring.cover_data.sensitivity import SIGMA_SENSITIVITY_MAX, root_sensitivity
from fenics_barring.errors import InputError

log = logging.getLogger(__name__)

#: the bulk weights written: the shear ones (k = g), or none (K∞ = K0)
BULK_CHOICES = ("same", "elastic")
#: K∞/K0 below which ``--bulk same`` is reported as a bulk relaxation no polymer has
BULK_INF_MIN = 0.1


@dataclass
class CoverFit:
    """Everything ``material fit`` found: the master curve, its shifts and shift law, the Prony fit.

    ``law`` is None without shift factors or stated constants; a fitted law that is not accepted
    (:attr:`fenics_barring.cover_data.master_curve.ShiftLaw.accepted`) is reported, not written.
    """

    data: files.ModulusData
    master: files.ModulusData
    shifts: files.ShiftFactors | None
    law: mc.ShiftLaw | None
    prony: PronyFit
    nu: float
    T_ref: float | None
    temperature: float | None
    bulk: str = "same"
    law_note: str = ""

    @property
    def E0(self) -> float:
        """Instantaneous Young's modulus (Pa): measured, or 2 (1 + ν) G0 from shear data."""
        return self.prony.M0 if self.data.modulus == "E" else 2.0 * (1.0 + self.nu) * self.prony.M0

    def material(self) -> dict:
        """The ``[material]`` keys (SI units, °C)."""
        k = list(self.prony.g) if self.bulk == "same" else [0.0] * self.prony.n_terms
        out = {"E0": self.E0, "nu": self.nu, "g": list(self.prony.g), "k": k, "tau": list(self.prony.tau)}
        if self.T_ref is not None:
            out["reference_temperature"] = self.T_ref
            out["temperature"] = self.temperature if self.temperature is not None else self.T_ref
        if self.law is not None and self.law.accepted:
            out["wlf_c1"], out["wlf_c2"] = self.law.C1, self.law.C2
        return out

    @property
    def log_shift(self) -> float:
        """log₁₀ a_T (-) at the operating temperature: 0 at the reference or without an accepted law."""
        if self.temperature is None or self.temperature == self.T_ref or self.law is None or not self.law.accepted:
            return 0.0
        return float(self.law.log_shift(self.temperature))

    def extrapolated_terms(self) -> tuple[float, float, np.ndarray]:
        """The data's span at the operating temperature and the terms of the series beyond it.

        Returns (lo, hi, beyond): frequencies f (Hz, f / a_T of the master curve's) or times t (s, t a_T)
        the data cover at the operating temperature, and a mask of the terms whose corner 1/(2π τ_i a_T)
        (or τ_i a_T) lies outside that span: they are extrapolated, not measured.
        """
        a = 10.0 ** self.log_shift
        lo, hi = self.master.x.min(), self.master.x.max()
        if self.data.domain == "freq":
            lo, hi = lo / a, hi / a
            corner = 1.0 / (2 * math.pi * self.prony.tau * a)
        else:
            lo, hi = lo * a, hi * a
            corner = self.prony.tau * a
        return float(lo), float(hi), (corner < lo) | (corner > hi)

    def extrapolation_note(self) -> str:
        """One line: the data's span at the operating temperature, and the terms beyond it with their weights."""
        lo, hi, beyond = self.extrapolated_terms()
        a = 10.0 ** self.log_shift
        where = (f"at the operating {self.temperature:g} C (a_T = {a:.4g})" if self.log_shift
                 else "at the reference temperature" if self.T_ref is not None else "")
        unit = "Hz" if self.data.domain == "freq" else "s"
        text = f"The data cover {lo:.3g} ... {hi:.3g} {unit} {where}".rstrip()
        if not beyond.any():
            return text + "; every term of the series lies within them"
        def listed(mask):
            return ", ".join(f"{t * a:.3g} s (g = {g:.3g})" for t, g in zip(self.prony.tau[mask], self.prony.g[mask]))

        if self.data.T is not None:  # raw sets: the instrument's own range, the rest is the other sets' shifted
            f = self.prony.tau * a if self.data.domain == "time" else 1.0 / (2 * math.pi * self.prony.tau * a)
            shifted = ~beyond & ((f < self.data.x.min()) | (f > self.data.x.max()))
            if shifted.any():
                text += (f"; beyond the instrument's {self.data.x.min():.3g} ... {self.data.x.max():.3g} {unit}, "
                         f"the terms tau a_T = {listed(shifted)} rest on the shift of the other sets")
        if not beyond.any():
            return text + "; no term lies beyond the data"
        return (f"{text}; the terms tau a_T = {listed(beyond)} lie beyond the data (their weights sum to "
                f"{self.prony.g[beyond].sum():.3g}): extrapolated, not measured")

    def bulk_note(self) -> str:
        """A line when k = g makes the bulk modulus relax below :data:`BULK_INF_MIN` K0, else ''."""
        K_inf = 1.0 - float(self.prony.g.sum())
        if self.bulk != "same" or K_inf >= BULK_INF_MIN:
            return ""
        return (f"k = g puts the long-time bulk modulus at K_inf = {K_inf:.2g} K0, a bulk relaxation no polymer "
                "has; --bulk elastic (K_inf = K0) bounds it from the other side")


def fit_cover(path, nu: float, T_ref: float | None = None, temperature: float | None = None,
              wlf: tuple[float, float] | None = None, shift_file=None, tolerance: float = 0.005,
              per_decade: int = 2, weighting: str = "relative", shift_law: str = "wlf",
              shift_rms: float = mc.SHIFT_RMS_MAX, bulk: str = "same") -> CoverFit:
    """Read ``path``, build the master curve at ``T_ref`` (°C) if the file holds raw sets, fit the Prony series.

    Args:
        nu: Poisson's ratio of the cover (an input: a DMA sweep measures one modulus).
        T_ref: reference temperature (°C): of a master-curve file, or the set raw sets are shifted to
            (default the middle one).
        temperature: operating temperature (°C) written as ``material.temperature`` (default T_ref).
        wlf: stated WLF constants (C1, C2) at T_ref; else ``shift_law`` fitted to the shift factors (raw
            sets or ``shift_file``), accepted when its RMS is at most ``shift_rms`` (decades).
        shift_file: shift factors (T, log_aT) of a master-curve file, relative to T_ref.
        tolerance, per_decade, weighting: of :func:`fenics_barring.cover_data.prony.fit_prony`.
        bulk: one of :data:`BULK_CHOICES`.

    Raises:
        InputError: bad data or arguments; an operating temperature other than T_ref with a shift law
            that is not accepted.
    """
    if not -1.0 < nu < 0.5:
        raise InputError(f"--nu = {nu:g} is outside the allowed range (-1, 0.5)")
    if not 0.0 < tolerance < 1.0:
        raise InputError(f"--tolerance = {tolerance:g} must be in (0, 1)")
    if not shift_rms > 0:
        raise InputError(f"--shift-rms = {shift_rms:g} must be > 0 (decades)")
    if bulk not in BULK_CHOICES:
        raise InputError(f"--bulk {bulk!r}; allowed: {', '.join(BULK_CHOICES)}")
    data = files.read_test_data(path)
    shifts = None
    if data.T is not None:
        if shift_file is not None:
            raise InputError(f"--shift-factors is for a master curve; {path} holds raw sets (column T), whose shift "
                             "factors are found from the sets")
        master, shifts = mc.master_curve(data, T_ref)
        T_ref = shifts.T_ref
    else:
        master = data
        if shift_file is not None:
            if T_ref is None:
                raise InputError("--shift-factors needs --reference-temperature (the master curve's temperature)")
            shifts = files.read_shift_factors(shift_file, T_ref)
    if (temperature is not None or wlf is not None) and T_ref is None:
        raise InputError("--temperature and --wlf need --reference-temperature for a master curve")
    if wlf is not None:
        for name, value in zip(("C1", "C2"), wlf):
            if not value > 0:
                raise InputError(f"--wlf {name} = {value:g} must be > 0")
    law, law_note = None, ""
    if wlf is not None:
        law = mc.ShiftLaw("wlf", float(wlf[0]), float(wlf[1]), float(T_ref), stated=True)
    elif shifts is not None:
        try:
            law = mc.fit_shift_law(shifts, shift_law, shift_rms)
        except InputError as err:  # too few determined shifts: reported, an error only where a_T is needed
            law_note = str(err)
    if temperature is not None and temperature != T_ref:
        if law is None:
            why = f"; {law_note}" if law_note else ""
            raise InputError(f"--temperature {temperature:g} differs from the reference {T_ref:g} C: WLF constants "
                             f"are needed (--wlf C1 C2, raw sets or --shift-factors){why}")
        if not law.accepted:
            raise InputError(f"--temperature {temperature:g} C needs a shift law: {law.summary()}; raise --shift-rms, "
                             "try --shift-law, or state --wlf C1 C2")
        mc.check_temperature(temperature, law)
    prony = fit_prony(master, tolerance=tolerance, per_decade=per_decade, weighting=weighting)
    return CoverFit(data, master, shifts, law, prony, nu, T_ref, temperature, bulk, law_note)


def undetermined_note(shifts: files.ShiftFactors) -> str:
    """One line on the sets whose shift the data do not determine."""
    temps = ", ".join(f"{T:.4g}" for T in shifts.T[shifts.undetermined])
    return (f"The shifts of the sets at {temps} C are not determined by the data (uncertainty > "
            f"{mc.UNDETERMINED_SE:g} decade: a gap between sets, or curves that do not superpose); the shift "
            "law is fitted without them, and the master curve there is not reliable.")


# ------------------------------------------------------------------------------------ output
def _toml_value(value) -> str:
    """A number to 10 significant digits (TOML reads ``1e-05`` and ``3516600000`` alike), a list four a line."""
    if isinstance(value, (list, tuple)):
        rows = [", ".join(f"{float(v):.10g}" for v in value[i:i + 4]) for i in range(0, len(value), 4)]
        return "[\n    " + ",\n    ".join(rows) + ",\n]"
    return f"{float(value):.10g}"


#: the tables ``material fit`` writes a cover into: the upper roll's, or a covered mating roll's
SECTIONS = ("material", "mating_roll.material")


def cover_toml(fit: CoverFit, source: str, sensitivity=None, section: str = "material") -> str:
    """The case file text: a comment block on where the cover comes from and how well it fits, then the cover's
    table, ``[material]`` or ``[mating_roll.material]`` (``section``, one of :data:`SECTIONS`).

    ``sensitivity``: a :class:`fenics_barring.cover_data.sensitivity.RootSensitivity` to report, or None.
    """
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
             + ("k = g (--bulk same: one modulus measured, the bulk weights are the shear ones, as the paper takes "
                "them)." if fit.bulk == "same" else "k = 0 (--bulk elastic: the bulk modulus does not relax, "
                "K_inf = K0).")]
    lines.append(f"# {fit.extrapolation_note()}.")
    if fit.bulk_note():
        lines.append(f"# {fit.bulk_note()}.")
    if not p.plateau:
        lines.append(f"# The data do not reach a plateau at the slow end: E_inf = {fit.E0 * (1 - p.g.sum()):.4g} Pa "
                     "(the long-time stiffness) is not fixed by them.")
    if fit.shifts is not None and fit.shifts.n_undetermined:
        lines.append(f"# {undetermined_note(fit.shifts)}")
    if fit.shifts is not None and fit.shifts.rms is not None:
        lines.append(f"# Master curve: the sets about it RMS {100 * fit.shifts.rms:.3g} % (E' and E'' together); "
                     f"largest shift uncertainty {fit.shifts.std_error.max():.2g} decade.")
    if fit.law is not None:
        lines.append(f"# {fit.law.summary()}.")
        if not fit.law.accepted:
            lines.append("# The shift law is not written: a_T away from the reference is not reliable.")
    if fit.law_note:
        lines.append(f"# No shift law: {fit.law_note}.")
    if sensitivity is not None:
        lines.append(f"# In the case given, the {sensitivity.summary()}.")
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
        err = fit.shifts.std_error
        a_sh.errorbar(fit.shifts.T, fit.shifts.log_aT, yerr=err, fmt="o", ms=4, capsize=2, label="shift factors")
        if fit.shifts.n_undetermined:
            bad = fit.shifts.undetermined
            a_sh.plot(fit.shifts.T[bad], fit.shifts.log_aT[bad], "x", color="C3", ms=10,
                      label=f"not determined (> {mc.UNDETERMINED_SE:g} decade)")
    law = fit.law
    if law is not None:
        lo_T = max(law.T_ref - 0.9 * law.C2, (fit.shifts.T.min() if fit.shifts is not None else fit.T_ref) - 20)
        hi_T = (fit.shifts.T.max() if fit.shifts is not None else fit.T_ref) + 20
        T = np.linspace(lo_T, hi_T, 200)
        name = "Arrhenius" if law.law == "arrhenius" else "WLF"
        label = (f"{name} C1 = {law.C1:.4g}, C2 = {law.C2:.4g} K" + (" (stated)" if law.stated else
                 f", RMS {law.rms:.2g} decade" + ("" if law.accepted else f" > {law.rms_limit:g}: rejected")))
        a_sh.plot(T, law.log_shift(T), "-" if law.accepted else ":", label=label)
    if fit.temperature is not None and law is not None:
        a_sh.axvline(fit.temperature, color="k", ls=":", label=f"operating {fit.temperature:g} °C")
    if fit.shifts is None and law is None:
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
                     help="stated WLF constants at the reference (default: --shift-law fitted to the shift factors)")
    fit.add_argument("--shift-law", default="wlf", choices=mc.SHIFT_LAWS,
                     help="law fitted to the determined shift factors; arrhenius for covers measured below T_g "
                          "(default: %(default)s)")
    fit.add_argument("--shift-rms", type=float, default=mc.SHIFT_RMS_MAX, metavar="DECADES",
                     help="largest RMS of the law about the shift factors for it to be accepted (default: "
                          "%(default)s)")
    fit.add_argument("--bulk", default="same", choices=BULK_CHOICES,
                     help="bulk weights: k = g (same) or k = 0, a bulk modulus that does not relax (elastic) "
                          "(default: %(default)s)")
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
    fit.add_argument("--case", metavar="NAME|PATH",
                     help="a case to put the cover in: the predictor's core root at its speed, and how far its "
                          f"sigma moves within the fit's error (a warning above {SIGMA_SENSITIVITY_MAX:g} 1/s; one "
                          "static FE nip, cached)")
    fit.add_argument("--cache-dir", type=Path, metavar="DIR",
                     help="directory of the cached static nips of --case (default: ~/.cache/fenics_barring/nip)")


def cmd_material(args, comm):
    """Fit, then write the case file and the figure (rank 0 only); nothing is written on bad input."""
    if comm.rank != 0:
        return 0
    from fenics_barring import config
    if args.cache_dir is not None and args.case is None:
        raise InputError("--cache-dir is the directory of --case's static nips; give --case NAME|PATH with it")
    case = config.load_case(args.case) if args.case is not None else None  # a bad case stops before the fit
    fit = fit_cover(args.data, args.nu, args.reference_temperature, args.temperature, args.wlf, args.shift_factors,
                    args.tolerance, args.per_decade, args.weighting, args.shift_law, args.shift_rms, args.bulk)
    sensitivity = None
    if case is not None:
        sensitivity = root_sensitivity(fit, case, nip_directory=args.cache_dir)
    text = cover_toml(fit, args.data.name, sensitivity, args.section)
    data = tomllib.loads(text)  # the written section passes the case checks
    if args.section == "material":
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
    log.info("%s", fit.extrapolation_note())
    if fit.bulk_note():
        log.warning("%s", fit.bulk_note())
    if not p.plateau:
        log.warning("the data do not reach a plateau at the slow end: the equilibrium modulus is not fixed by them")
    if fit.law is not None:
        (log.info if fit.law.accepted else log.warning)("%s", fit.law.summary())
    if fit.law_note:
        log.warning("no shift law: %s", fit.law_note)
    if sensitivity is not None:
        (log.warning if sensitivity.sensitive else log.info)("%s%s", sensitivity.summary(), (
            f": more than {SIGMA_SENSITIVITY_MAX:g} 1/s, the verdict rests on the data's error" if sensitivity.sensitive
            else ""))
    log.info("wrote %s and %s", args.out, figure)
    return 0
