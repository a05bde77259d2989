"""The numbers of docs/validation.md "The paper's own setup on the paper mesh" from its run directories.

``line`` follows the core's N = 9 line at constant speed: in 0.25-s windows every 0.5 s from T0 to
T1 (s) it fits y ≈ c0 + c1 t + a cos(2π f t) + b sin(2π f t) at f = 9 f_r of the window's mean speed
and prints the semi-amplitude √(a² + b²) (µm) and the window's mean y (µm); then the half
peak-to-peak at the same times (:func:`fenics_barring.analysis.amplitude_at`, 4 periods) and, for
both, the exponential rate σ (1/s) and linear rate (µm/s) with their standard errors
(:func:`fenics_barring.analysis.fit_growth`).
``pattern`` prints, for every surface profile of a run that lifted the nip, the mean radial
displacement (µm) and the largest harmonics of orders 1–30 (nm; fenics_barring.analysis.harmonic_content).

    python docs/cases/paper_run.py line results/fig6-paper-jaumann 6.0 19.0
    python docs/cases/paper_run.py pattern results/fig6-paper-jaumann-lift19.54
"""

from __future__ import annotations

import argparse
from pathlib import Path

import h5py
import numpy as np

from fenics_barring import analysis

WINDOW, EVERY = 0.25, 0.5  # s


def nine_line(t: np.ndarray, y: np.ndarray, omega: np.ndarray, start: float) -> tuple[float, float]:
    """(semi-amplitude at 9 f_r, mean y) (m) of y over [start, start + WINDOW)."""
    sel = (t >= start) & (t < start + WINDOW)
    f = 9.0 * omega[sel].mean() / (2.0 * np.pi)
    s = t[sel] - start
    A = np.column_stack([np.ones_like(s), s, np.cos(2 * np.pi * f * s), np.sin(2 * np.pi * f * s)])
    c = np.linalg.lstsq(A, y[sel], rcond=None)[0]
    return float(np.hypot(c[2], c[3])), float(y[sel].mean())


def rates(times: np.ndarray, amplitudes: np.ndarray) -> str:
    g = analysis.fit_growth(times, amplitudes)
    return (f"sigma {g.sigma:+.4f} ± {g.sigma_stderr:.4f} 1/s, "
            f"linear {g.rate_linear * 1e6:+.4f} ± {g.rate_linear_stderr * 1e6:.4f} µm/s")


def line(run: str, t0: float, t1: float) -> None:
    with h5py.File(f"{run}/timeseries.h5", "r") as h5:
        t, y, omega = h5["t"][()], h5["y"][()], h5["omega"][()]
    starts = np.arange(t0, t1 + 1e-9, EVERY)
    starts = starts[starts + WINDOW <= t[-1]]
    fits = np.array([nine_line(t, y, omega, a) for a in starts])
    for a, (amp, mean) in zip(starts, fits):
        print(f"{a:6.2f}-{a + WINDOW:5.2f} s  9 f_r line {amp * 1e6:6.3f} µm  mean y {mean * 1e6:9.3f} µm")
    print(f"9 f_r line, {len(starts)} windows: {rates(starts + 0.5 * WINDOW, fits[:, 0])}")
    half = analysis.amplitude_at(t, y, starts)
    ok = np.isfinite(half)
    print("half peak-to-peak (µm):", " ".join(f"{v * 1e6:.3f}" for v in half[ok]))
    print(f"half peak-to-peak, {ok.sum()} times: {rates(starts[ok], half[ok])}")


def pattern(run: str) -> None:
    with h5py.File(f"{run}/profiles.h5", "r") as h5:
        s, t, ur = h5["s"][()], h5["t"][()], h5["ur"][()]
    for k in range(len(t)):
        h = analysis.harmonic_content(s, ur[k], nmax=30)
        top = np.argsort(h.amplitudes)[::-1][:5]
        print(f"t {t[k]:8.4f} s  mean {h.mean * 1e6:8.4f} µm  " +
              ", ".join(f"n{h.orders[i]} {h.amplitudes[i] * 1e9:.2f} nm" for i in top))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    p = sub.add_parser("line", help="the core's N = 9 line over [T0, T1] s")
    p.add_argument("run")
    p.add_argument("t0", type=float)
    p.add_argument("t1", type=float)
    p = sub.add_parser("pattern", help="the surface harmonics of every profile")
    p.add_argument("run")
    args = ap.parse_args()
    needed = Path(args.run) / ("timeseries.h5" if args.what == "line" else "profiles.h5")
    if not needed.is_file():
        ap.error(f"run: {needed} not found (a run directory of `python -m fenics_barring run`)")
    if args.what == "pattern":
        pattern(args.run)
    elif args.t0 < args.t1:
        line(args.run, args.t0, args.t1)
    else:
        ap.error(f"t0 = {args.t0} must be below t1 = {args.t1} (s)")


if __name__ == "__main__":
    main()
