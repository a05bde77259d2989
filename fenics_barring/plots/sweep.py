"""The figure of a speed sweep: vibration amplitude vs ω at the sweep times with the barring speeds
ω_N = 2π f_n / N marked (paper Fig. 9), and reading a sweep's table or run directories."""

from __future__ import annotations

import csv
import json
import logging
from pathlib import Path

import numpy as np

from fenics_barring import analysis
from fenics_barring.errors import InputError
from fenics_barring.plots.common import FORMATS, jsonable, pyplot, _read, read_time_series, _save, write_json

log = logging.getLogger("fenics_barring")


#: Paper's sweep amplitude times (Fig. 9), s.
SWEEP_TIMES = (12.0, 15.0)


def _sweep_runs(sweep_dir: Path) -> list[Path]:
    return sorted(p for p in sweep_dir.iterdir() if p.is_dir() and (p / "timeseries.h5").exists())


def run_amplitudes(run: Path, times) -> tuple[float, np.ndarray]:
    """(ω, amplitudes) of one run directory: ω (rad/s) at the last of ``times`` (s) or at the run's
    end, and the vibration semi-amplitudes (m) at ``times`` (:func:`analysis.amplitude_at`; NaN
    where there is none)."""
    cols = _read(read_time_series, Path(run) / "timeseries.h5")
    tq = min(float(max(times)), float(cols["t"][-1]))
    omega = float(np.interp(tq, cols["t"], cols["omega"]))
    try:
        return omega, analysis.amplitude_at(cols["t"], cols["y"], times)
    except ValueError as err:
        log.warning("%s: no amplitude (%s)", run, err)
        return omega, np.full(len(times), np.nan)


def is_sweep_dir(path: Path) -> bool:
    path = Path(path)
    return (path / "sweep.json").exists() or (path / "sweep.csv").exists() or (
        not (path / "timeseries.h5").exists() and bool(_sweep_runs(path)))


def read_sweep(sweep_dir: Path, times=SWEEP_TIMES) -> tuple[np.ndarray, dict, str]:
    """(ω rad/s, {time s: amplitudes m}, source) of a sweep, sorted by ω (see the module docstring)."""
    sweep_dir = Path(sweep_dir)
    js, cs = sweep_dir / "sweep.json", sweep_dir / "sweep.csv"
    if js.exists():
        try:
            data = json.loads(js.read_text())
            omega = np.asarray(data["omega"], float)
            amps = {float(k): np.asarray(v, float) for k, v in data["amplitude"].items()}
        except (ValueError, KeyError, TypeError) as err:
            raise InputError(f"{js}: expected {{'omega': [...], 'amplitude': {{'12.0': [...]}}}} ({err})") from None
        source = str(js)
    elif cs.exists():
        with cs.open(newline="") as fh:
            rows = list(csv.DictReader(fh))
        if not rows or "omega" not in rows[0]:
            raise InputError(f"{cs}: expected a column 'omega' and columns amp_<time>s")
        omega = np.array([float(r["omega"]) for r in rows])
        amps = {}
        for key in rows[0]:
            if key.startswith("amp_") and key.endswith("s"):
                try:
                    tk = float(key[4:-1])
                except ValueError:
                    continue
                amps[tk] = np.array([float(r[key]) if r[key] not in ("", "nan") else np.nan for r in rows])
        source = str(cs)
    else:
        runs = _sweep_runs(sweep_dir)
        omega, rows = [], []
        for run in runs:
            w, a = run_amplitudes(run, times)
            omega.append(w)
            rows.append(a)
        omega = np.asarray(omega)
        rows = np.asarray(rows).reshape(len(runs), len(times))
        amps = {float(tk): rows[:, j] for j, tk in enumerate(times)}
        source = f"{len(runs)} run directories (amplitude_at)"
    if omega.size == 0 or not amps or any(a.shape != omega.shape for a in amps.values()):
        raise InputError(f"{sweep_dir}: the sweep table is empty or its columns differ in length")
    order = np.argsort(omega)
    return omega[order], {k: v[order] for k, v in sorted(amps.items())}, source


def sweep_fn(sweep_dir: Path) -> float | None:
    """Median ``vertical_frequency_hz`` (Hz) over the sweep's run summaries, or None."""
    values = []
    for run in sorted(p for p in Path(sweep_dir).iterdir() if p.is_dir()):
        sm = run / "summary.json"
        if sm.exists():
            try:
                v = json.loads(sm.read_text()).get("vertical_frequency_hz")
            except ValueError:
                continue
            if v:
                values.append(float(v))
    return float(np.median(values)) if values else None


def plot_sweep(sweep_dir: Path, out_dir: Path, formats=FORMATS, fn: float | None = None,
               times=SWEEP_TIMES) -> list[Path]:
    """Amplitude (µm) vs ω (rad/s) at the sweep times with ω_N = 2π f_n / N marked (Fig. 9).

    ``fn`` (Hz) overrides the runs' ``vertical_frequency_hz``; without either the ω_N
    markers are left out.
    """
    plt = pyplot()
    omega, amps, source = read_sweep(sweep_dir, times)
    fig, ax = plt.subplots(figsize=(8, 5))
    for j, (tk, a) in enumerate(amps.items()):
        ax.plot(omega, 1e6 * a, "o-", color=f"C{j}", ms=4, label=f"t = {tk:g} s")
    ax.set_xlabel("ω (rad/s)")
    ax.set_ylabel("vibration amplitude (µm)")
    ax.grid(alpha=0.3)
    if fn is None:
        fn = sweep_fn(sweep_dir)
        src = "runs' vertical_frequency_hz"
    else:
        src = "--fn"
    info = {"source": source, "omega": omega, "amplitude": {str(k): v for k, v in amps.items()}}
    if fn:
        lo, hi = float(omega.min()), float(omega.max())
        margin = 0.05 * max(hi - lo, 1.0)
        n_all = np.arange(1, 200)
        w_n = analysis.resonance_speeds(fn, n_all)
        keep = (w_n >= lo - margin) & (w_n <= hi + margin)
        for n, w in zip(n_all[keep], w_n[keep]):
            ax.axvline(w, color="0.5", ls="--", lw=0.8)
            ax.annotate(f"N={n}", (w, 1), xycoords=("data", "axes fraction"), xytext=(2, -10),
                        textcoords="offset points", fontsize=8, color="0.3")
        ax.set_title(f"Amplitude vs speed; ω_N = 2π f_n / N, f_n = {fn:.4g} Hz ({src})", fontsize=10)
        info.update(fn_hz=fn, omega_N={str(int(n)): float(w) for n, w in zip(n_all[keep], w_n[keep])})
    else:
        log.info("no f_n (no vertical_frequency_hz in the runs' summary.json, no --fn): ω_N not marked")
        ax.set_title("Amplitude vs speed", fontsize=10)
    ax.legend(fontsize=8)
    paths = _save(fig, out_dir, "sweep_amplitude", formats)
    write_json(out_dir / "sweep_analysis.json", jsonable(info))
    return paths
