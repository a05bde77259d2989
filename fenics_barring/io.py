"""Run outputs: summary.json, the HDF5 time series, progress on rank 0.

Files are written to a temporary name and renamed, so a reader never sees a half-written file.
"""

from __future__ import annotations

import json
import logging
import os
import sys
import time
from pathlib import Path

import h5py
import numpy as np

log = logging.getLogger("fenics_barring")

#: units of the time-series columns
UNITS = {"t": "s", "theta": "rad", "omega": "rad/s", "y": "m (core, positive up)", "ydot": "m/s",
         "contact_force": "N (vertical, on the cover)", "n_contact": "-", "nip_half_width": "m",
         "penetration": "m (largest, before correction)", "EE": "J", "ECD": "J", "EV": "J", "EKE": "J",
         "EW": "J", "EW_load": "J", "EW_drive": "J", "EPW": "J", "ETOT": "J", "rel_error": "-"}


def _atomic(path: Path):
    path = Path(path)
    return path, path.with_name(f".{path.name}.tmp{os.getpid()}")


def write_json(path: Path, data: dict) -> None:
    path, tmp = _atomic(path)
    tmp.write_text(json.dumps(data, indent=2, sort_keys=True) + "\n")
    os.replace(tmp, path)


def write_time_series(path: Path, cols: dict, case) -> None:
    """One dataset per column (with a ``units`` attribute); the case as a JSON attribute."""
    path, tmp = _atomic(path)
    with h5py.File(tmp, "w") as h5:
        for name, data in cols.items():
            ds = h5.create_dataset(name, data=np.asarray(data))
            ds.attrs["units"] = UNITS.get(name, "")
        h5.attrs["case"] = json.dumps(case.to_dict())
    os.replace(tmp, path)


def read_time_series(path: Path) -> dict[str, np.ndarray]:
    with h5py.File(path, "r") as h5:
        return {name: h5[name][()] for name in h5.keys()}


class Progress:
    """Progress lines on rank 0: simulated time, steps/s, ETA and the current energy error."""

    def __init__(self, end_time: float, dt: float, comm, enabled: bool = True, every_s: float = 10.0):
        self.end, self.dt = end_time, dt
        self.enabled = enabled and comm.rank == 0
        self.every = every_s
        self.t0 = self.last = time.perf_counter()
        self.tty = sys.stderr.isatty()

    def update(self, solver) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.last < self.every and solver.t < self.end - solver.dt:
            return
        self.last = now
        rate = solver.n / max(now - self.t0, 1e-9)
        eta = (self.end - solver.t) / self.dt / max(rate, 1e-9)
        err = solver.records[-1].energies["rel_error"] if solver.records else 0.0
        log.info("t = %.4f / %.4f s  %.0f steps/s  ETA %.0f s  energy error %.2e", solver.t, self.end, rate,
                 eta, err)

    def close(self) -> None:
        pass
