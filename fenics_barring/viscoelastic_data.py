"""Viscoelastic test data: DMA sweeps and relaxation tests read from CSV, master curves, WLF shifts.

File layout (pyvisco's): a row of column names, a row of units, then one row per point::

    f,E_stor,E_loss          t,E_relax           f,E_stor,E_loss,T        T,log_aT
    Hz,MPa,MPa               s,MPa               Hz,MPa,MPa,C             C,-

* frequency domain: ``f`` (Hz) with ``E_stor``, ``E_loss`` (or ``G_stor``, ``G_loss`` for shear);
* time domain: ``t`` (s) with ``E_relax`` (or ``G_relax``);
* a ``T`` column (°C) makes the file raw sets, one per temperature, to be shifted into a master
  curve (:func:`master_curve`); a ``Set`` column (-) groups the rows into sets instead, each at
  its mean T (the temperature drifts a little during a sweep); without ``T`` the file is a master
  curve at one reference temperature;
* a shift-factor file has ``T`` (°C) and ``log_aT`` (log₁₀ a_T, -).

Moduli in Pa, kPa, MPa or GPa (stored in Pa). Conventions (SPEC §3.1): τ_i(T) = a_T τ_i(T_ref); a
test at temperature T and frequency f sees the reference cover at the reduced frequency f a_T
(reduced time t / a_T); WLF log₁₀ a_T = −C1 (T − T_ref)/(C2 + T − T_ref), valid for T − T_ref > −C2.

Every check of the data raises :class:`fenics_barring.errors.InputError` with one line naming
the file, the row or column and what is allowed.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from fenics_barring.errors import InputError
from fenics_barring.material import wlf_log_shift

#: fewest points of a data set (and of each temperature of raw sets)
MIN_POINTS = 5
#: largest loss factor E″/E′ accepted (a larger one is a column mix-up or no solid)
MAX_TAN_DELTA = 10.0
#: modulus units → Pa
MODULUS_UNITS = {"pa": 1.0, "kpa": 1e3, "mpa": 1e6, "gpa": 1e9}
#: largest distance (K) between a requested reference temperature and the set taken as the reference
REF_SET_WITHIN = 0.5
#: R² below which a WLF fit of the shift factors is reported as not fitting
WLF_R2_MIN = 0.99


@dataclass(frozen=True)
class ModulusData:
    """One data file, in SI units.

    Attributes:
        domain: ``"freq"`` (DMA sweep) or ``"time"`` (relaxation test).
        modulus: ``"E"`` (uniaxial) or ``"G"`` (shear).
        x: frequency f (Hz) or time t (s), per point.
        stor, loss: storage and loss modulus (Pa) per point (``"freq"``; loss is empty for ``"time"``).
        relax: relaxation modulus (Pa) per point (``"time"``; empty for ``"freq"``).
        T: test temperature (°C) per point, or ``None`` for a master curve.
        source: the file read.
    """

    domain: str
    modulus: str
    x: np.ndarray
    stor: np.ndarray
    loss: np.ndarray
    relax: np.ndarray
    T: np.ndarray | None
    source: str = ""

    @property
    def values(self) -> np.ndarray:
        """The fitted modulus, E′ (freq) or E(t) (time), Pa."""
        return self.stor if self.domain == "freq" else self.relax

    def take(self, mask) -> "ModulusData":
        """The points selected by ``mask``."""
        def pick(a):
            return a[mask] if a is not None and a.size else a

        return replace(self, x=self.x[mask], stor=pick(self.stor), loss=pick(self.loss), relax=pick(self.relax),
                       T=pick(self.T))


@dataclass(frozen=True)
class ShiftFactors:
    """Shift factors log₁₀ a_T (-) at the temperatures T (°C), relative to ``T_ref`` (°C).

    ``undetermined`` (per T, from :func:`master_curve`): the set did not superpose on its neighbour,
    its shift is the least overlap allowed, not a match (:func:`_pair_shift`).
    """

    T: np.ndarray
    log_aT: np.ndarray
    T_ref: float
    undetermined: np.ndarray | None = None

    @property
    def n_undetermined(self) -> int:
        return 0 if self.undetermined is None else int(np.count_nonzero(self.undetermined))


@dataclass(frozen=True)
class WLF:
    """WLF constants C1 (-), C2 (K) at ``T_ref`` (°C), with the fit's R² on log₁₀ a_T and its RMS (decades)."""

    C1: float
    C2: float
    T_ref: float
    r2: float = 1.0
    rms: float = 0.0

    def log_shift(self, T):
        return wlf_log_shift(T, self.T_ref, self.C1, self.C2)

    @property
    def fits(self) -> bool:
        return self.r2 >= WLF_R2_MIN


# -------------------------------------------------------------------------------- reading
def _read_rows(path: Path):
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            rows = [[c.strip() for c in row] for row in csv.reader(fh)]
    except (OSError, UnicodeDecodeError) as err:
        raise InputError(f"{path}: cannot be read ({err})") from None
    rows = [r for r in rows if any(r)]
    if len(rows) < 2:
        raise InputError(f"{path}: needs a row of column names and a row of units")
    return rows[0], [u.lower() for u in rows[1]], rows[2:]


def _column(path, names, units, rows, name):
    """Column ``name`` as floats; one line naming the row and column on a bad cell."""
    j = names.index(name)
    out = np.empty(len(rows))
    for i, row in enumerate(rows):
        cell = row[j] if j < len(row) else ""
        try:
            out[i] = float(cell)
        except ValueError:
            out[i] = math.nan
        if not math.isfinite(out[i]):
            raise InputError(f"{path}: row {i + 3}, column {name}: {cell!r} is not a number")
    return out, units[j] if j < len(units) else ""


def _positive_column(path, names, units, rows, name, scales, allowed):
    """Column ``name`` in SI: its unit one of ``scales`` (lower-case unit → factor; ``allowed`` spells them
    for the error), every value > 0."""
    values, unit = _column(path, names, units, rows, name)
    if unit not in scales:
        raise InputError(f"{path}: column {name} has the unit {unit!r}; allowed: {allowed}")
    bad = np.flatnonzero(values <= 0)
    if bad.size:
        raise InputError(f"{path}: row {bad[0] + 3}, column {name} = {values[bad[0]]:g} must be > 0")
    return values * scales[unit]


def _temperature_column(path, names, units, rows):
    """Column ``T`` (°C); its unit must be C."""
    T, unit = _column(path, names, units, rows, "T")
    if unit not in ("c", "°c"):
        raise InputError(f"{path}: column T has the unit {unit!r}; allowed: C")
    return T


def read_test_data(path) -> ModulusData:
    """Read a DMA sweep or relaxation test (module docstring); sorted by temperature, then f or t.

    Checks: numeric cells, positive moduli and f or t, at least :data:`MIN_POINTS` points (per
    temperature of raw sets), distinct f or t (per temperature) and E″ <= :data:`MAX_TAN_DELTA` E′.
    """
    path = Path(path)
    names, units, rows = _read_rows(path)
    if "f" in names:
        domain, xname, xunit = "freq", "f", "Hz"
    elif "t" in names:
        domain, xname, xunit = "time", "t", "s"
    else:
        raise InputError(f"{path}: no column f (Hz, a DMA sweep) or t (s, a relaxation test) in {','.join(names)}")
    suffixes = ("stor", "loss") if domain == "freq" else ("relax",)
    modulus = next((m for m in ("E", "G") if all(f"{m}_{s}" in names for s in suffixes)), None)
    if modulus is None:
        wanted = " and ".join(f"E_{s}" for s in suffixes)
        raise InputError(f"{path}: a {xname} column needs {wanted} (or the G_ columns of shear) beside it")
    x = _positive_column(path, names, units, rows, xname, {xunit.lower(): 1.0}, xunit)
    moduli = {s: _positive_column(path, names, units, rows, f"{modulus}_{s}", MODULUS_UNITS, "Pa, kPa, MPa, GPa")
              for s in suffixes}
    T = None
    if "T" in names:
        T = _temperature_column(path, names, units, rows)
        if "Set" in names:
            sets, _ = _column(path, names, units, rows, "Set")
            for label in np.unique(sets):
                T[sets == label] = T[sets == label].mean()
    empty = np.zeros(0)
    data = ModulusData(domain, modulus, x, moduli.get("stor", empty), moduli.get("loss", empty),
                    moduli.get("relax", empty), T, str(path))
    order = np.lexsort((x, T if T is not None else np.zeros_like(x)))
    data = data.take(order)
    _check(data, path, xname)
    return data


def _check(data: ModulusData, path, xname):
    for T in (np.unique(data.T) if data.T is not None else [None]):
        part = data if T is None else data.take(data.T == T)
        where = "" if T is None else f" at T = {T:g} C"
        if part.x.size < MIN_POINTS:
            raise InputError(f"{path}: {part.x.size} points{where}; at least {MIN_POINTS} are needed")
        same = np.flatnonzero(np.diff(part.x) <= 0)
        if same.size:
            raise InputError(f"{path}: {xname} = {part.x[same[0]]:g}{where} appears twice; {xname} must increase "
                             "strictly after sorting")
    if data.domain == "freq":
        tan = data.loss / data.stor
        bad = np.flatnonzero(tan > MAX_TAN_DELTA)
        if bad.size:
            raise InputError(f"{path}: {data.modulus}_loss / {data.modulus}_stor = {tan[bad[0]]:.3g} at "
                             f"{xname} = {data.x[bad[0]]:g}; at most {MAX_TAN_DELTA:g} is allowed")


def read_shift_factors(path, T_ref: float) -> ShiftFactors:
    """Shift factors ``T`` (C), ``log_aT`` (-) from a file, relative to ``T_ref`` (°C)."""
    path = Path(path)
    names, units, rows = _read_rows(path)
    if "T" not in names or "log_aT" not in names:
        raise InputError(f"{path}: a shift-factor file needs the columns T (C) and log_aT (-)")
    T = _temperature_column(path, names, units, rows)
    log_aT, aunit = _column(path, names, units, rows, "log_aT")
    if aunit not in ("-", ""):
        raise InputError(f"{path}: column log_aT has the unit {aunit!r}; allowed: - (log10 of the shift factor)")
    order = np.argsort(T)
    return ShiftFactors(T[order], log_aT[order], float(T_ref))


# -------------------------------------------------------------------------------- master curves
def reduced(data: ModulusData, shifts: ShiftFactors | None) -> ModulusData:
    """The data at the reduced frequency f a_T (reduced time t / a_T), sorted; a master curve as it is."""
    if data.T is None:
        return data
    if shifts is None:
        raise InputError(f"{data.source}: raw sets at several temperatures need shift factors")
    log_aT = np.interp(data.T, shifts.T, shifts.log_aT)
    x = data.x * 10.0 ** (log_aT if data.domain == "freq" else -log_aT)
    out = replace(data, x=x, T=None)
    return out.take(np.argsort(x, kind="stable"))


def _pair_shift(x_ref, y_ref, x_new, y_new):
    """Horizontal shift s (decades) with y_new(x) ≈ y_ref(x + s): least squares over the overlap.

    x in decades (log₁₀ f or t, each ascending), y = log₁₀ modulus (E′ of a sweep, E(t) of a
    relaxation test). The reference set is interpolated linearly; a shift counts only if at least
    half the new set's points (and 3) fall inside the reference range, so that a few points at
    an end cannot decide it. Grid search at 0.01 decade, then a bounded refinement.

    Returns (s, at_edge), ``at_edge`` True when the best shift lies at an end of the shifts allowed
    (the least overlap): the sets do not superpose and the data do not determine s; None if no
    shift gives that overlap.
    """
    from scipy.optimize import minimize_scalar

    need = max(3, (x_new.size + 1) // 2)

    def cost(s):
        inside = (x_new + s >= x_ref[0]) & (x_new + s <= x_ref[-1])
        if inside.sum() < need:
            return math.inf
        return float(np.mean((np.interp(x_new[inside] + s, x_ref, y_ref) - y_new[inside]) ** 2))

    lo, hi = x_ref[0] - x_new[-1], x_ref[-1] - x_new[0]
    grid = np.linspace(lo, hi, int(100 * (hi - lo)) + 2)
    costs = np.array([cost(s) for s in grid])
    allowed = np.flatnonzero(np.isfinite(costs))
    if not allowed.size:
        return None
    k = int(np.argmin(costs))
    at_edge = k - allowed[0] <= 2 or allowed[-1] - k <= 2
    s0, step = grid[k], grid[1] - grid[0]
    res = minimize_scalar(cost, bounds=(s0 - step, s0 + step), method="bounded", options={"xatol": 1e-6})
    return (float(res.x) if res.fun <= costs.min() else float(s0)), bool(at_edge)


def master_curve(data: ModulusData, T_ref: float | None = None) -> tuple[ModulusData, ShiftFactors]:
    """Raw sets → master curve at ``T_ref`` (°C) and the shift factors, by time–temperature superposition.

    ``T_ref`` must be one of the test temperatures, within :data:`REF_SET_WITHIN` (default: the middle
    one, to 0.1 °C); that set has a_T = 1. Going outwards from
    it, each set is shifted horizontally (in log f or log t) onto its neighbour already shifted,
    matching log E′ (log E(t)) over their overlap in least squares (:func:`_pair_shift`); a set whose
    best shift is the least overlap allowed is marked ``undetermined``.
    """
    temps = np.unique(data.T)
    if T_ref is None:
        T_ref = round(float(temps[(temps.size - 1) // 2]), 1)
    i0 = int(np.argmin(np.abs(temps - T_ref)))
    if abs(temps[i0] - T_ref) > REF_SET_WITHIN:
        raise InputError(f"{data.source}: reference temperature {T_ref:g} C is none of the test temperatures "
                         f"({', '.join(f'{t:.4g}' for t in temps)}, within {REF_SET_WITHIN:g} K)")
    sign = 1.0 if data.domain == "freq" else -1.0
    curve = {}
    for T in temps:
        part = data.take(data.T == T)
        curve[T] = (np.log10(part.x), np.log10(part.values))
    log_aT, undetermined = np.zeros(temps.size), np.zeros(temps.size, bool)
    for order in (range(i0 + 1, temps.size), range(i0 - 1, -1, -1)):
        for i in order:
            j = i - 1 if i > i0 else i + 1
            xr, yr = curve[temps[j]]
            xn, yn = curve[temps[i]]
            found = _pair_shift(xr + sign * log_aT[j], yr, xn, yn)
            if found is None:
                raise InputError(f"{data.source}: the set at T = {temps[i]:g} C cannot overlap the set at "
                                 f"{temps[j]:g} C over half its points: no shift can be found")
            log_aT[i] = sign * found[0]
            undetermined[i] = found[1]
    shifts = ShiftFactors(temps, log_aT, float(T_ref), undetermined)
    return reduced(data, shifts), shifts


def fit_wlf(shifts: ShiftFactors) -> WLF:
    """WLF constants C1, C2 at ``shifts.T_ref`` by least squares on log₁₀ a_T.

    Start: the linear form log a_T (C2 + ΔT) = −C1 ΔT; then the nonlinear residual with
    C1, C2 > 0 and C2 > −min ΔT (every shift inside the range where WLF is defined).
    """
    from scipy.optimize import least_squares

    dT, y = shifts.T - shifts.T_ref, shifts.log_aT
    use = dT != 0
    if use.sum() < 2:
        raise InputError("a WLF fit needs shift factors at two or more temperatures besides the reference")
    A = np.column_stack([dT[use], y[use]])
    (c1, c2), *_ = np.linalg.lstsq(A, -y[use] * dT[use], rcond=None)
    c2_min = max(1e-6, -dT.min() * (1.0 + 1e-6))
    x0 = np.array([max(c1, 1e-3), max(c2, 1.5 * c2_min, 1.0)])
    res = least_squares(lambda p: wlf_log_shift(shifts.T, shifts.T_ref, *p) - y, x0,
                        bounds=([1e-6, c2_min], [np.inf, np.inf]))
    c1, c2 = res.x
    resid = wlf_log_shift(shifts.T, shifts.T_ref, c1, c2) - y
    ss = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum(resid**2)) / ss if ss > 0 else 1.0
    return WLF(float(c1), float(c2), shifts.T_ref, r2, float(np.sqrt(np.mean(resid**2))))


def check_temperature(T: float, wlf: WLF):
    """``T`` (°C) must lie where WLF is defined, T > T_ref − C2."""
    if T <= wlf.T_ref - wlf.C2:
        raise InputError(f"temperature {T:g} C must be > T_ref - C2 = {wlf.T_ref - wlf.C2:g} C "
                         "(where the WLF shift is defined)")
