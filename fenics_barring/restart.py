"""Where a run starts: afresh, from its own checkpoint (a restart) or from another run's (a branch).

Every decision about continuing a run is taken here, once, and recorded in a :class:`Start`;
the command line builds one (:func:`fresh` or :func:`resume`, then :func:`check_destination`),
:mod:`fenics_barring.runner` follows it (:func:`begin`, :func:`restore`, :func:`clear_stale`),
and :mod:`fenics_barring.checkpoint` only reads and writes the file.

* **A restart** (``run --restart RUN``) continues RUN's checkpoint in RUN: the checkpoint's
  case, with ``--set`` changing only what does not alter the history up to the checkpoint
  (:data:`MAY_CHANGE`; :data:`AFTER_CHECKPOINT` between times after it), or a case given
  with ``--case`` that must match it the same way; its end time must lie beyond the checkpoint.
* **A branch** (``run --restart RUN --out NEW``) does the same into NEW, which starts as a
  copy of RUN up to its checkpoint (:func:`begin`); RUN is left as it is. NEW must not hold a
  run (unless ``--force``), as for a new run.
* **A new run** must not meet a run in its directory: a finished one needs ``--force``, an
  interrupted one ``--restart`` (or ``--force``); a new run's directory loses any old
  checkpoint, and a continued one its ``summary.json`` until it ends (:func:`clear_stale`).
"""

from __future__ import annotations

import logging
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from fenics_barring import __version__, checkpoint, config
from fenics_barring.errors import InputError, on_root

log = logging.getLogger("fenics_barring")

#: the file whose presence marks a finished run
SUMMARY = "summary.json"
#: case keys a restart may change: they do not alter the state's history
MAY_CHANGE = {("end_time",), ("output", "progress"), ("output", "checkpoint_interval")}
#: case keys (times, s; None: never) a restart may change if the old and the new value both lie after the
#: checkpoint's time t: the history up to t is then the same (the nip is on at the times < removal_time)
AFTER_CHECKPOINT = {("contact", "removal_time")}


@dataclass(frozen=True)
class Start:
    """How a run starts.

    Attributes:
        case: the case to run (for a continued run: the checkpoint's, as changed by the user).
        out_dir: the run directory written.
        source: the run directory whose checkpoint is continued (None: a new run).
        meta: that checkpoint's attributes (:func:`fenics_barring.checkpoint.read_meta`), the same on every rank.
        branch: ``source`` is another directory than ``out_dir`` (it stays as it is).
    """

    case: config.Case
    out_dir: Path
    source: Path | None = None
    meta: dict | None = None
    branch: bool = False

    @property
    def restart(self) -> bool:
        """The run continues a checkpoint (in place or as a branch)."""
        return self.source is not None

    @property
    def t(self) -> float | None:
        """The checkpoint's time (s), or None for a new run."""
        return float(self.meta["t"]) if self.meta is not None else None

    @property
    def writes_new_dir(self) -> bool:
        """The run fills a directory of its own (a new run or a branch), not the one it continues."""
        return self.source is None or self.branch

    def describe(self) -> str:
        """`` (branch of SRC)``, `` (restart)`` or nothing: how the run's first log line names it."""
        return f" (branch of {self.source})" if self.branch else " (restart)" if self.restart else ""


def run_state(directory: Path) -> str | None:
    """What ``directory`` holds: ``"finished"`` (a summary), ``"interrupted"`` (a checkpoint, no summary) or None."""
    directory = Path(directory)
    if (directory / SUMMARY).exists():
        return "finished"
    if (directory / checkpoint.NAME).exists():
        return "interrupted"
    return None


def fresh(case, out_dir: Path) -> Start:
    """A new run of ``case`` into ``out_dir``."""
    return Start(case=case, out_dir=Path(out_dir))


def resume(comm, source: Path, out_dir: Path | None = None, case=None, overrides=()) -> Start:
    """Continue the run in ``source`` from its checkpoint, in place or (``out_dir`` another directory) as a branch.

    The case is ``case`` if given, else the checkpoint's with ``overrides`` (``KEY=VALUE``) applied.
    Collective; the checkpoint's attributes are read on rank 0.

    Raises:
        CheckpointError: no usable checkpoint (or one this rank count cannot read), or a case that does not
            match it (:func:`case_difference`).
        InputError: the checkpoint already lies at or past the case's end time (nothing to do).
    """
    source = Path(source)
    out_dir = source if out_dir is None else Path(out_dir)
    branch = on_root(comm, lambda: out_dir.resolve() != source.resolve())
    path = source / checkpoint.NAME
    meta = on_root(comm, lambda: checkpoint.read_meta(path))
    checkpoint.check_rank_count(path, meta, comm.size)
    if case is None:
        case = config.case_from_dict(config.apply_overrides(meta["case"], list(overrides)), source=None)
    t = float(meta["t"])
    if case.end_time <= t:
        raise InputError(f"{source}: the checkpoint is at t = {t:.6g} s, past end_time = {case.end_time:g} s; "
                         "nothing to do (raise it with --set end_time=...)")
    # keys the checkpoint's case does not carry take their defaults: the behaviour it ran with
    saved = config.case_from_dict(meta["case"]).to_dict()
    diff = case_difference(saved, case.to_dict(), t=t)
    if diff:
        raise checkpoint.CheckpointError(f"{path}: the case does not match the checkpoint: {diff}")
    if meta["version"] != __version__:
        log.warning("checkpoint written by fenics_barring %s, this is %s", meta["version"], __version__)
    return Start(case=case, out_dir=out_dir, source=source, meta=meta, branch=branch)


def case_difference(saved: dict, given: dict, t: float | None = None) -> str | None:
    """The first case value that differs between the checkpoint's and the given case, as a message, or None.

    Keys in MAY_CHANGE may differ; keys in AFTER_CHECKPOINT may differ if both values lie after the
    checkpoint's time ``t`` (s; without it they must be equal).
    """
    def after(value):
        return value is None or float(value) > t

    def walk(a, b, prefix=()):
        for key in sorted(set(a) | set(b)):
            here = (*prefix, key)
            if here in MAY_CHANGE:
                continue
            va, vb = a.get(key), b.get(key)
            if isinstance(va, dict) and isinstance(vb, dict):
                found = walk(va, vb, here)
                if found:
                    return found
            elif va != vb:
                name = ".".join(here)
                if here in AFTER_CHECKPOINT and t is not None:
                    if after(va) and after(vb):
                        continue
                    return (f"{name} = {vb!r} but the checkpoint was written with {va!r}; a restart may change it "
                            f"only between times after the checkpoint's t = {t:.6g} s (or none)")
                return f"{name} = {vb!r} but the checkpoint was written with {va!r}"
        return None
    return walk(saved, given)


def check_destination(comm, start: Start, force: bool = False) -> None:
    """Refuse to start a new run or a branch in a directory that holds a run, unless ``force``.

    With ``force`` a finished run's summary is deleted first (a run that fails then must not look
    finished). A restart in place continues its own directory and is not checked. Collective.

    Raises:
        InputError: the directory holds a finished run, or an interrupted one (continue it with --restart).
    """
    if not start.writes_new_dir:
        return
    out_dir = start.out_dir
    state = on_root(comm, lambda: run_state(out_dir))
    if state == "finished" and not force:
        raise InputError(f"{out_dir} holds a finished run; use --force to overwrite")
    if state == "interrupted" and not force:
        raise InputError(f"{out_dir} holds an interrupted run; continue it with --restart {out_dir} or start over "
                         "with --force")
    if state == "finished" and comm.rank == 0:
        (out_dir / SUMMARY).unlink()


def begin(comm, start: Start) -> None:
    """A branch: fill its (existing, writable) directory with the source run up to the checkpoint. Collective."""
    if start.branch:
        on_root(comm, lambda: copy_run(start.source, start.out_dir, int(start.meta["extra"].get("xdmf_segments", 0))))


def copy_run(source: Path, out_dir: Path, segments: int) -> None:
    """Rank 0: start ``out_dir`` as ``source`` up to its checkpoint, leaving ``source`` as it is.

    Copies the checkpoint, the time series and the profiles (a restart keeps those up to the
    checkpoint's time), and links (or copies) the closed XDMF segments 0 … ``segments`` - 1 with
    their HDF5 files (of the upper cover, ``cover.<k>``, and of a covered mating roll, ``mating_cover.<k>``) (never rewritten, so a hard link shares them safely). InputError if a file
    cannot be read or written.
    """
    try:
        for name in (checkpoint.NAME, "timeseries.h5", "profiles.h5"):
            if (source / name).exists():
                shutil.copyfile(source / name, out_dir / name)
        if segments:
            (out_dir / "fields").mkdir(exist_ok=True)
        for k in range(segments):
            segment = [*(source / "fields").glob(f"cover.{k}.*"), *(source / "fields").glob(f"mating_cover.{k}.*")]
            for path in segment:
                target = out_dir / "fields" / path.name
                target.unlink(missing_ok=True)
                try:
                    os.link(path, target)
                except OSError:
                    shutil.copyfile(path, target)
    except OSError as err:
        raise InputError(f"cannot branch {source} into {out_dir}: {err.strerror or err} "
                         f"({getattr(err, 'filename', None) or out_dir})") from None


def restore(start: Start, solver) -> tuple[dict | None, dict]:
    """Put the checkpoint's state into ``solver`` (built for ``start.case``; collective).

    Returns (the time-series columns up to the checkpoint, the output cursors ``extra``), or
    (None, {}) for a new run.
    """
    if not start.restart:
        return None, {}
    path = start.out_dir / checkpoint.NAME
    cols, extra = checkpoint.load(path, solver, start.meta)
    comm = solver.comm
    written = start.meta["ranks"]
    moved = "" if written == comm.size else f"; written on {written} ranks, continued on {comm.size}"
    log.info("restarted from %s at t = %.6g s (step %d%s)", path, solver.t, solver.n, moved)
    return cols, extra


def clear_stale(comm, start: Start) -> None:
    """Delete what would misdescribe the run about to step: the summary (the run is not finished until it
    ends) and, for a new run, an old checkpoint. Rank 0; an OSError is raised on every rank."""
    names = (SUMMARY,) + (() if start.restart else (checkpoint.NAME,))
    on_root(comm, lambda: [(start.out_dir / name).unlink(missing_ok=True) for name in names], catch=OSError)
