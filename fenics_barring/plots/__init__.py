"""Figures of a run or a sweep (matplotlib, Agg; PNG and PDF) and an off-screen cover render.

One module per figure family: :mod:`~fenics_barring.plots.time_series` (displacement,
waterfall, energy), :mod:`~fenics_barring.plots.surface` (profile, fronts, pattern, pattern
history), :mod:`~fenics_barring.plots.sweep` (amplitude vs speed), :mod:`~fenics_barring.plots.render`
(the cover at the nip) and :mod:`~fenics_barring.plots.common` (reading a run, saving); their
public names are importable from here too.

:func:`plot_dir` (``python -m fenics_barring plot DIR``) draws what a directory supports:

* a run directory (``timeseries.h5``, ``summary.json``, optionally ``profiles.h5``):

  - ``displacement``: core displacement vs time with ω on a second axis, the nipped phase
    on its own scale when the contact is removed, and the vibration amplitude envelope with
    growth fits (paper Figs. 3 and 6);
  - ``waterfall``: short-time amplitude spectra of the displacement (Fig. 4), as a 3-D
    waterfall and as a spectrogram with the lines N f_r(t) of the polygon orders;
  - ``energy``: the energy balance terms (docs/model.md, "Time integration and energy") with the relative error on a
    second axis (Fig. 5);
  - ``profile`` (needs ``profiles.h5``): the cover's radial surface displacement with the
    nip and the nip-wave fronts marked (Fig. 7), and ``fronts`` when successive profiles
    are close enough in time to track the fronts. The profiles hold body-frame
    displacements, which include the core's vertical translation as an n = 1 term; when
    the file has θ it is subtracted (with y from the time series), so the figures show
    the cover's deformation relative to the core;
  - ``pattern`` (needs profiles after contact removal): the polygonal pattern as a line,
    a polar plot and its harmonic content (Fig. 8);
  - ``pattern_history`` (needs a stated cover harmonic of order n and nipped profiles with θ):
    the body-frame n-hump pattern vs time, separated from the travelling nip
    (:func:`plot_pattern_history`);
  - ``cover_nip.png`` (needs ``cover.xdmf`` and pyvista): the last snapshot of the cover at
    the nip, magnified, with the lower cylinder drawn alike (:func:`render_run`);
  - ``analysis.json``: the numbers behind the figures.

* a sweep directory (``sweep.json``, else ``sweep.csv``, else run directories
  ``*/timeseries.h5``): ``sweep_amplitude``, the amplitude vs ω at the chosen times with
  the barring speeds ω_N = 2π f_n / N marked (Fig. 9).

Inputs that are missing are skipped with a one-line info message. Amplitudes are
semi-amplitudes (half peak-to-peak, :func:`fenics_barring.analysis.amplitude_envelope`).
A fitted rate, speed or line is drawn only when its R² is at least
:data:`fenics_barring.analysis.FIT_R2_MIN` (0.9); below it the figure says that the model
does not fit ("no exponential growth or decay of the envelope (R² …)").

Sweep table formats (amplitudes in m, ω in rad/s):
``sweep.json`` = ``{"omega": [...], "amplitude": {"12.0": [...], "15.0": [...]}}``;
``sweep.csv`` = columns ``omega`` and ``amp_<time>s`` (e.g. ``amp_12s``). Without a table
the amplitudes are computed from the run directories with
:func:`fenics_barring.analysis.amplitude_at` at ``times``, ω taken from each run's
``omega`` column at the last of those times.
"""

from __future__ import annotations

import json
import logging
from pathlib import Path

from fenics_barring import analysis
from fenics_barring.errors import InputError
from fenics_barring.plots.common import (ALLOWED_FORMATS, FORMATS, _contact_window, _read, jsonable, pyplot, read_case,
                                         read_profiles, read_series, read_time_series, write_json)
from fenics_barring.plots.render import cover_frame, render_cover, render_run, render_scene
from fenics_barring.plots.surface import (PROFILE_TIME, _remove_core_translation, plot_pattern, plot_pattern_history,
                                          plot_profiles)
from fenics_barring.plots.sweep import SWEEP_TIMES, is_sweep_dir, plot_sweep, read_sweep, run_amplitudes, sweep_fn
from fenics_barring.plots.time_series import ENERGY_TERMS, plot_displacement, plot_energy, plot_waterfall

__all__ = ["ENERGY_TERMS", "FORMATS", "PROFILE_TIME", "SWEEP_TIMES", "cover_frame", "is_sweep_dir",
           "plot_dir", "plot_displacement", "plot_energy", "plot_pattern", "plot_pattern_history", "plot_profiles",
           "plot_run", "plot_sweep", "plot_waterfall", "pyplot", "read_case", "read_profiles", "read_series",
           "read_sweep", "read_time_series", "render_cover", "render_run", "render_scene", "run_amplitudes", "sweep_fn",
           "write_json"]

log = logging.getLogger("fenics_barring")


def _summary_text(cols, case, summary, info):
    """Numbers of the run for analysis.json: dominant frequency and polygon number over the nipped phase."""
    t_a, t_b = _contact_window(case, cols)
    sel = (cols["t"] >= t_a) & (cols["t"] <= t_b)
    if sel.sum() >= 8:
        f = analysis.dominant_frequency(cols["t"][sel], cols["y"][sel], fmin=20.0)
        info["dominant_frequency_hz"] = f
        info["dominant_frequency_window_s"] = [t_a, t_b]
        if "omega" in cols:
            w = float(cols["omega"][sel][-1])
            if w:
                info["polygon_number_at_window_end"] = float(analysis.polygon_number(f, w))
    if summary and "vertical_frequency_hz" in summary:
        info["vertical_frequency_hz"] = summary["vertical_frequency_hz"]


def plot_run(run_dir: Path, out_dir: Path, formats=FORMATS, profile_time=None, window=None,
             fit=None, span=None) -> list[Path]:
    """All figures a run directory supports (see the module docstring)."""
    run_dir = Path(run_dir)
    ts, pf, sm = run_dir / "timeseries.h5", run_dir / "profiles.h5", run_dir / "summary.json"
    paths = []
    info = {"run_dir": str(run_dir)}
    cols = _read(read_time_series, ts) if ts.exists() else None
    case = read_case(ts) if ts.exists() else None
    summary = json.loads(sm.read_text()) if sm.exists() else None
    if cols is None:
        log.info("no timeseries.h5 in %s: skipping the displacement, waterfall and energy plots", run_dir)
    elif cols.get("t") is None or cols["t"].size < 8:
        log.info("timeseries.h5 holds fewer than 8 samples: skipping the time-series plots")
        cols = None
    else:
        _summary_text(cols, case, summary, info)
        paths += plot_displacement(cols, case, out_dir, formats, fit=fit, info=info)
        paths += plot_waterfall(cols, case, out_dir, formats, window=window, span=span, info=info)
        paths += plot_energy(cols, case, out_dir, formats)
    if pf.exists():
        prof = _read(read_profiles, pf)
        _remove_core_translation(prof, cols)
        paths += plot_profiles(prof, cols, case, out_dir, formats, profile_time=profile_time, info=info)
        paths += plot_pattern(prof, cols, case, out_dir, formats, info=info)
        paths += plot_pattern_history(prof, cols, case, out_dir, formats, info=info)
    else:
        log.info("no profiles.h5 in %s: skipping the surface-profile plots (Figs. 7, 8)", run_dir)
    if "png" in formats:
        try:
            paths += render_run(run_dir, out_dir)
        except RuntimeError as err:      # e.g. no OpenGL context on this machine
            log.warning("no cover render: %s", err)
    if paths:
        write_json(out_dir / "analysis.json", jsonable(info))
        log.info("wrote %s", out_dir / "analysis.json")
    return paths


def plot_dir(path: Path, out_dir: Path | None = None, formats=FORMATS, fn: float | None = None,
             times=SWEEP_TIMES, profile_time=None, window=None, fit=None, span=None) -> list[Path]:
    """Plot a run or a sweep directory into ``out_dir`` (default ``path/plots``); the written files.

    ``fn`` (Hz) and ``times`` (s) are for a sweep (:func:`plot_sweep`); ``profile_time``
    (s), ``window`` (s), ``span`` = (t0, t1) s of the waterfall and ``fit`` = (t0, t1) s for
    a run (:func:`plot_profiles`, :func:`plot_waterfall`, :func:`plot_displacement`).

    Raises:
        InputError: ``path`` is not a directory, or holds nothing to plot.
    """
    path = Path(path)
    if not path.is_dir():
        raise InputError(f"{path}: no such run or sweep directory")
    out_dir = Path(out_dir) if out_dir is not None else path / "plots"
    formats = tuple(formats)
    bad = [f for f in formats if f not in ALLOWED_FORMATS]
    if bad or not formats:
        raise InputError(f"--format {','.join(formats)}: choose from {', '.join(ALLOWED_FORMATS)}")
    sweep = is_sweep_dir(path)
    if not sweep and not (path / "timeseries.h5").exists() and not (path / "profiles.h5").exists():
        raise InputError(f"{path} holds no timeseries.h5, profiles.h5 or sweep results")
    out_dir.mkdir(parents=True, exist_ok=True)
    if sweep:
        return plot_sweep(path, out_dir, formats, fn=fn, times=times)
    return plot_run(path, out_dir, formats, profile_time=profile_time, window=window, fit=fit, span=span)
