"""Viscoelastic test data files: DMA sweeps, relaxation tests and shift factors read from CSV.

File layout (pyvisco's): a row of column names, a row of units, then one row per point::

    f,E_stor,E_loss          t,E_relax           f,E_stor,E_loss,T        T,log_aT
    Hz,MPa,MPa               s,MPa               Hz,MPa,MPa,C             C,-

* frequency domain: ``f`` (Hz) with ``E_stor``, ``E_loss`` (or ``G_stor``, ``G_loss`` for shear);
* time domain: ``t`` (s) with ``E_relax`` (or ``G_relax``);
* a ``T`` column (°C) makes the file raw sets, one per temperature, to be shifted into a master
  curve (:mod:`fenics_barring.cover_data.master_curve`); a ``Set`` column (-) groups the rows into
  sets instead, each at its mean T (the temperature drifts a little during a sweep); without ``T``
  the file is a master curve at one reference temperature;
* a shift-factor file has ``T`` (°C) and ``log_aT`` (log₁₀ a_T, -).

Moduli in Pa, kPa, MPa or GPa (stored in Pa).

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

#: fewest points of a data set (and of each temperature of raw sets)
MIN_POINTS = 5
#: largest loss factor E″/E′ accepted (a larger one is a column mix-up or no solid)
MAX_TAN_DELTA = 10.0
#: modulus units → Pa
MODULUS_UNITS = {"pa": 1.0, "kpa": 1e3, "mpa": 1e6, "gpa": 1e9}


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

    From :func:`fenics_barring.cover_data.master_curve.master_curve` also, per T: ``std_error``, the
    standard error of log₁₀ a_T (decades), and ``undetermined``, that error is above the limit: the data
    do not fix the shift; and ``rms``, the RMS relative residual of the sets about the master curve.
    """

    T: np.ndarray
    log_aT: np.ndarray
    T_ref: float
    undetermined: np.ndarray | None = None
    std_error: np.ndarray | None = None
    rms: float | None = None

    @property
    def n_undetermined(self) -> int:
        return 0 if self.undetermined is None else int(np.count_nonzero(self.undetermined))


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
