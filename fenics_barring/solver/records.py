"""The time series of a run (:class:`Record`, one sample; :func:`series`, the columns, and back) and
its summary (:func:`summarize`, summary.json)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from fenics_barring import analysis, energy

if TYPE_CHECKING:
    from fenics_barring.solver.time_loop import Solver


@dataclass
class Record:
    """One time-series sample (full-width units: N, J)."""

    t: float
    theta: float
    omega: float
    y: float
    ydot: float
    contact_force: float
    n_contact: int
    nip_half_width: float
    penetration: float
    energies: dict = field(default_factory=dict)
    #: a covered mating roll's columns (:data:`MATING_COLUMNS`), empty for a rigid one
    mating: dict = field(default_factory=dict)


#: the time-series columns of a :class:`Record`'s scalar fields (its energies follow: energy.TERMS)
RECORD_COLUMNS = ("t", "theta", "omega", "y", "ydot", "contact_force", "n_contact", "nip_half_width", "penetration")
#: the time-series columns of a covered mating roll (two covers in contact), after the energies: its core's
#: displacement y_l^n (m, positive up; 0 on a fixed support) and half-step mean velocity (m/s), the nip seen from
#: its surface (the vertical contact force on its cover, N; its nodes in contact; their half-extent, m) and its
#: kinetic and stored energy (cover and core, J), which the books' EKE and EE include
MATING_COLUMNS = ("y_mating", "ydot_mating", "contact_force_mating", "n_contact_mating", "nip_half_width_mating",
                  "EKE_mating", "EE_mating")


def series(records: list[Record]) -> dict[str, np.ndarray]:
    """Columns of the time series (SI, full width)."""
    cols = {name: np.array([getattr(r, name) for r in records], dtype=float) for name in RECORD_COLUMNS}
    for key in energy.TERMS:
        cols[key] = np.array([r.energies[key] for r in records], dtype=float)
    if records and records[0].mating:
        for key in MATING_COLUMNS:
            cols[key] = np.array([r.mating[key] for r in records], dtype=float)
    return cols


def records_from_series(cols: dict) -> list[Record]:
    """The records of :func:`series` columns (a checkpoint's time series) back as :class:`Record` objects."""
    names = RECORD_COLUMNS
    mating = MATING_COLUMNS if MATING_COLUMNS[0] in cols else ()
    rows = zip(*(cols[name].tolist() for name in (*names, *energy.TERMS, *mating)))
    out = []
    n_terms = len(names) + len(energy.TERMS)
    for row in rows:
        fields = dict(zip(names, row))
        fields["n_contact"] = int(fields["n_contact"])
        extra = dict(zip(mating, row[n_terms:]))
        if extra:
            extra["n_contact_mating"] = int(extra["n_contact_mating"])
        out.append(Record(**fields, energies=dict(zip(energy.TERMS, row[len(names):n_terms])), mating=extra))
    return out


def summarize(solver: Solver, cols: dict, wall_s: float, steps_run: int | None = None) -> dict:
    """The run's summary.json content; ``steps_run``: the steps timed by ``wall_s`` (default: all).

    With a covered mating roll also its cover's ``mating_elements``, ``mating_nodes``, ``mating_dt_estimate`` (s)
    and ``mating_cover_mass_kg``, and over the settled window its core's ``mating_static_displacement_um`` (the
    mean downward displacement, µm, as the upper core's ``static_displacement_um``) and the nip's half-width on its surface, ``mating_nip_half_width_mm``;
    ``ns_per_element_step`` then counts both covers' elements."""
    cv, case, pair = solver.cover, solver.case, solver.pair
    scale = np.max(np.abs(np.vstack([cols[k] for k in ("EE", "ECD", "EV", "EKE", "EW", "EPW")])), axis=0)
    ok = scale >= 1e-3 * scale.max() if scale.size else scale
    elements = cv.stats["elements"] + (pair.cover.stats["elements"] if pair is not None else 0)
    summary = {
        "case": case.name, "path": solver.path,
        "elements": cv.stats["elements"], "nodes": cv.stats["nodes"], "ranks": solver.comm.size,
        "dt": solver.dt, "dt_estimate": cv.dt_estimate, "safety_factor": case.solver.safety_factor,
        "steps": solver.n, "wall_s": wall_s, "final_time": solver.t,
        "ns_per_element_step": 1e9 * wall_s * solver.comm.size / max(
            (solver.n if steps_run is None else steps_run) * elements, 1),
        "max_rel_energy_error": float(np.max(cols["rel_error"][ok])) if np.any(ok) else 0.0,
        "cover_mass_kg": cv.cover_mass * case.geometry.width,
    }
    if pair is not None:
        summary.update({"mating_elements": pair.cover.stats["elements"], "mating_nodes": pair.cover.stats["nodes"],
                        "mating_dt_estimate": pair.cover.dt_estimate,
                        "mating_cover_mass_kg": pair.cover.cover_mass * case.geometry.width})
    summary.update(analysis.settled_load_summary(cols, case))
    if pair is not None and "settled_window_s" in summary and "y_mating" in cols:
        lo, hi = summary["settled_window_s"]
        sel = (cols["t"] >= lo) & (cols["t"] <= hi)
        summary["mating_static_displacement_um"] = float(-1e6 * np.mean(cols["y_mating"][sel]))
        summary["mating_nip_half_width_mm"] = float(1e3 * np.mean(cols["nip_half_width_mating"][sel]))
    return summary
