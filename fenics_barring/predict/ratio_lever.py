"""The diameter ratio as a design lever: how far the nearest barring window lies from the operating speed
(:func:`clearance`), for each ratio of a map over speed and D_l/D_u, and the ratio that puts it furthest away
(:func:`best_ratio`).

A window is a speed interval (ω_lo, ω_hi) (rad/s) in which a root grows (σ > 0; :meth:`RatioMap.windows`). The
clearance of the operating speed ω_op from a ratio's windows is the distance from ω_op to the nearest of them,
min over the windows of max(ω_lo − ω_op, ω_op − ω_hi, 0) (rad/s): 0 where ω_op lies inside one, +inf where the
ratio has none in the map's range (a window beyond the range is not seen: the range must reach far enough on both
sides of ω_op for the clearance to mean what it says). The operating speed may differ from ratio to ratio: the
speed on the map of one explicit speed, where the predictor's frequency is off by a factor that depends on the
ratio (demo 07). Pure functions of the windows.
"""

from __future__ import annotations

import math

import numpy as np


def clearance(windows, omega_op: float) -> float:
    """The distance (rad/s) from ``omega_op`` to the nearest of ``windows`` [(ω_lo, ω_hi), ...] (module docstring)."""
    return min((max(lo - omega_op, omega_op - hi, 0.0) for lo, hi in windows), default=math.inf)


def clearances(windows_per_ratio, omega_op) -> np.ndarray:
    """:func:`clearance` of every ratio's windows (rad/s); ``omega_op`` one speed or one per ratio (rad/s)."""
    speeds = np.broadcast_to(np.asarray(omega_op, float), (len(windows_per_ratio),))
    return np.array([clearance(w, float(op)) for w, op in zip(windows_per_ratio, speeds)], float)


def best_ratio(ratios, windows_per_ratio, omega_op) -> tuple[float, float]:
    """(the ratio whose nearest window lies furthest from ``omega_op`` (one speed or one per ratio, rad/s), that
    clearance in rad/s); ties go to the ratio closest to 1 (the smallest change of a pair of equal rolls).
    ValueError for no ratios."""
    ratios = np.asarray(ratios, float)
    if ratios.size == 0 or ratios.size != len(windows_per_ratio):
        raise ValueError(f"{ratios.size} ratios for {len(windows_per_ratio)} rows of windows")
    c = clearances(windows_per_ratio, omega_op)
    best = np.flatnonzero(c == c.max())
    i = best[np.argmin(np.abs(ratios[best] - 1.0))]
    return float(ratios[i]), float(c[i])
