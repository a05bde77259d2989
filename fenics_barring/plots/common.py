"""What every figure family of :mod:`fenics_barring.plots` shares: reading a run's files, matplotlib
(Agg), saving, decimating a long series, and the nipped window of a run."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import h5py
import numpy as np

from fenics_barring.analysis.surface import _circumference
from fenics_barring.errors import InputError
from fenics_barring.io import jsonable, read_time_series, write_json  # noqa: F401 (names of the plots package)

log = logging.getLogger("fenics_barring")


#: Default output formats, and every format a figure can be written in.
FORMATS = ("png", "pdf")
ALLOWED_FORMATS = ("png", "pdf", "svg")


def pyplot():
    """matplotlib.pyplot with the Agg backend (no display), as every figure of the package is drawn."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def read_profiles(path: Path) -> dict:
    """``profiles.h5``: t (n_p,) s, s (n_nodes,) m, ur (n_p, n_nodes) m, outer_radius m, omega (n_p,) rad/s.

    ``omega`` and ``theta`` (n_p,) (rad) may be datasets or attributes and are optional
    (None when absent); with θ the nip is at s = R((-π/2 - θ) mod 2π)
    (:func:`fenics_barring.analysis.nip_body_coordinate`).
    """
    with h5py.File(path, "r") as h5:
        out = {name: h5[name][()] for name in ("t", "s", "ur")}
        out["outer_radius"] = float(h5.attrs["outer_radius"]) if "outer_radius" in h5.attrs else None
        out["core_removed"] = bool(h5.attrs.get("core_translation_removed", False))
        for name in ("omega", "theta"):
            if name in h5:
                out[name] = np.atleast_1d(h5[name][()]).astype(float)
            elif name in h5.attrs:
                out[name] = np.atleast_1d(h5.attrs[name]).astype(float)
            else:
                out[name] = None
    out["t"] = np.atleast_1d(out["t"]).astype(float)
    out["ur"] = np.atleast_2d(out["ur"])
    for name in ("omega", "theta"):
        if out[name] is not None and out[name].size != out["t"].size:
            out[name] = None
    order = np.argsort(out["s"])
    out["s"], out["ur"] = out["s"][order], out["ur"][:, order]
    if out["outer_radius"] is None:
        out["circumference"] = _circumference(out["s"])
        out["outer_radius"] = out["circumference"] / (2 * np.pi)
    else:
        out["circumference"] = 2 * np.pi * out["outer_radius"]
    return out


def read_case(path: Path):
    """The :class:`fenics_barring.config.Case` stored in a time series' ``case`` attribute, or None."""
    from fenics_barring import config
    try:
        with h5py.File(path, "r") as h5:
            data = json.loads(h5.attrs["case"])
        return config.case_from_dict(data)
    except Exception as err:  # an old or foreign file: plot without the case
        log.info("could not read the case from %s (%s); plotting without it", path, err)
        return None


def _read(reader, path):
    try:
        return reader(path)
    except (OSError, KeyError) as err:
        raise InputError(f"cannot read {path}: {err}") from None


def read_series(path: Path) -> dict:
    """The columns of a run's ``timeseries.h5``; an InputError naming the file if it cannot be read."""
    return _read(read_time_series, path)


def save_figure(fig, out_stem, formats, dpi: int = 130, bbox_inches=None) -> list[Path]:
    """Write ``fig`` as ``out_stem``.FMT for each of ``formats`` (its directory made if needed), close it, and
    return the paths."""
    out_stem = Path(out_stem)
    out_stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        path = out_stem.with_suffix(f".{fmt}")
        fig.savefig(path, dpi=dpi, bbox_inches=bbox_inches)
        paths.append(path)
    pyplot().close(fig)
    return paths


def _save(fig, out_dir: Path, stem: str, formats) -> list[Path]:
    paths = save_figure(fig, out_dir / stem, formats, dpi=150, bbox_inches="tight")
    for path in paths:
        log.info("wrote %s", path)
    return paths


def _minmax(t: np.ndarray, y: np.ndarray, bins: int = 2000):
    """Decimate for plotting: the min and the max of y in each of ``bins`` time bins, interleaved."""
    if t.size <= 4 * bins:
        return t, y
    n = -(-t.size // bins)  # samples per bin, rounded up: at most ``bins`` bins, the last one partial
    starts = np.arange(0, t.size, n)
    tt = np.repeat(np.add.reduceat(t, starts) / np.diff(np.append(starts, t.size)), 2)
    yy = np.column_stack([np.minimum.reduceat(y, starts), np.maximum.reduceat(y, starts)]).ravel()
    return tt, yy


def _contact_window(case, cols) -> tuple[float, float]:
    """(t_a, t_b) of the nipped phase: after the load ramp, up to contact removal or the end (s)."""
    t = cols["t"]
    if case is None:
        return float(t[0]), float(t[-1])
    t_a = min(case.load.ramp_time, float(t[-1]))
    t_b = float(t[-1])
    if case.contact.removal_time is not None:
        t_b = min(t_b, case.contact.removal_time)
    if t_b <= t_a:
        t_a, t_b = float(t[0]), float(t[-1])
    return t_a, t_b


def _interp_col(cols, name, t):
    return float(np.interp(t, cols["t"], cols[name])) if cols is not None and name in cols else None


def _cd(case):
    return case.material.c_d if case is not None else None
