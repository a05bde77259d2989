"""fenics_barring.io.Progress: log lines without a terminal, a tqdm bar with one, silence off rank 0."""

import io as stdio
import logging
import sys
from types import SimpleNamespace

import pytest

from fenics_barring import io


class FakeSolver:
    """What Progress reads of a Solver: t, n, dt and records[-1].energies["rel_error"]."""

    def __init__(self, dt=1e-3, n=0):
        self.dt, self.n, self.records = dt, n, []

    @property
    def t(self):
        return self.n * self.dt

    def advance(self, steps, rel_error=1.5e-5):
        self.n += steps
        self.records.append(SimpleNamespace(energies={"rel_error": rel_error}))


class FakeTTY(stdio.StringIO):
    def isatty(self):
        return True


RANK0, RANK1 = SimpleNamespace(rank=0, size=2), SimpleNamespace(rank=1, size=2)


def progress_lines(caplog):
    return [r.getMessage() for r in caplog.records if r.getMessage().startswith("t = ")]


def test_log_lines_without_a_terminal(caplog, monkeypatch):
    monkeypatch.setattr(sys, "stderr", stdio.StringIO())            # not a TTY
    caplog.set_level(logging.INFO, logger="fenics_barring")
    solver = FakeSolver(dt=1e-3)
    p = io.Progress(0.1, solver.dt, RANK0, every_s=0.0)              # a line at every update
    assert not p.tty
    for _ in range(10):
        solver.advance(10)
        p.update(solver)
    p.close()
    p.close()                                                        # idempotent
    lines = progress_lines(caplog)
    assert len(lines) == 10
    assert lines[-1].startswith("t = 0.1000 / 0.1000 s") and "energy error 1.50e-05" in lines[-1]
    assert "ETA 0 s" in lines[-1]
    assert p.bar is None and sys.stderr.getvalue() == ""            # no bar drawn


def test_log_lines_are_throttled(caplog, monkeypatch):
    monkeypatch.setattr(sys, "stderr", stdio.StringIO())
    caplog.set_level(logging.INFO, logger="fenics_barring")
    solver = FakeSolver(dt=1e-3)
    p = io.Progress(1.0, solver.dt, RANK0, every_s=3600.0)
    for _ in range(50):
        solver.advance(10)
        p.update(solver)
    assert progress_lines(caplog) == []                              # nothing before every_s ...
    solver.advance(500)
    p.update(solver)                                                 # ... except the final line
    assert len(progress_lines(caplog)) == 1
    p.close()


def test_steps_per_second_count_from_the_first_update(caplog, monkeypatch):
    """A run restarted from a checkpoint at n = 10 000 must not count those steps as done now."""
    monkeypatch.setattr(sys, "stderr", stdio.StringIO())
    caplog.set_level(logging.INFO, logger="fenics_barring")
    clock = iter([0.0, 100.0, 101.0, 102.0])                       # perf_counter(): init, 1st, 2nd, 3rd update
    monkeypatch.setattr(io.time, "perf_counter", lambda: next(clock))
    solver = FakeSolver(dt=1e-3, n=10_000)
    p = io.Progress(20.0, solver.dt, RANK0, every_s=0.0)
    p.update(solver)                                                 # first: records n0, t0
    solver.advance(500)
    p.update(solver)                                                 # 500 steps in 1 s
    solver.advance(500)
    p.update(solver)                                                 # 1000 steps in 2 s
    p.close()
    assert p.n0 == 10_000 and p.t_first == pytest.approx(10.0)
    lines = progress_lines(caplog)
    assert "  500 steps/s" in lines[-1] and "  500 steps/s" in lines[-2]
    assert "ETA 18 s" in lines[-1]                                   # (20 - 11) s / 1 ms / 500 steps/s


def test_no_rate_and_no_eta_before_a_step_is_timed(caplog, monkeypatch):
    """The line at t = 0 says "starting", never "0 steps/s" or "ETA nan"; a start-up longer than every_s (the
    kernels' compilation) does not draw that line at once."""
    monkeypatch.setattr(sys, "stderr", stdio.StringIO())
    caplog.set_level(logging.INFO, logger="fenics_barring")
    clock = iter([0.0, 30.0, 31.0, 45.0])                          # init, 1st update after 30 s of start-up, ...
    monkeypatch.setattr(io.time, "perf_counter", lambda: next(clock))
    solver = FakeSolver(dt=1e-3)
    p = io.Progress(1.0, solver.dt, RANK0, every_s=10.0)
    p.update(solver)                                                 # t = 0: nothing yet
    solver.advance(100)
    p.update(solver)                                                 # 1 s later: within every_s
    assert progress_lines(caplog) == []
    solver.advance(100)
    p.update(solver)                                                 # 15 s after the first update: a line
    lines = progress_lines(caplog)
    assert len(lines) == 1 and "  13 steps/s" in lines[0] and "ETA 60 s" in lines[0]
    caplog.clear()
    monkeypatch.setattr(io.time, "perf_counter", lambda: 50.0)
    zero = io.Progress(1.0, 1e-3, RANK0, every_s=0.0)
    zero.update(FakeSolver(dt=1e-3))                                 # a line at every update, the first at t = 0
    (line,) = progress_lines(caplog)
    assert line.startswith("t = 0.0000 / 1.0000 s  starting") and "nan" not in line and "steps/s" not in line


def test_tqdm_bar_on_a_terminal(caplog, monkeypatch):
    tty = FakeTTY()
    monkeypatch.setattr(sys, "stderr", tty)
    caplog.set_level(logging.INFO, logger="fenics_barring")
    solver = FakeSolver(dt=1e-3, n=200)                              # restarted at t = 0.2 s
    p = io.Progress(1.0, solver.dt, RANK0)
    assert p.tty and p.bar is None                                   # the bar opens at the first update
    solver.advance(10, rel_error=2.5e-6)
    p.update(solver)
    bar = p.bar
    assert bar is not None and not bar.disable
    assert bar.total == pytest.approx(1.0) and bar.n == pytest.approx(0.21)
    for _ in range(100):                                             # cheap: throttled, at most a few redraws
        solver.advance(1, rel_error=2.5e-6)
        p.update(solver)
    solver.n = 1000
    p.update(solver)                                                 # the last record is always drawn
    assert bar.n == pytest.approx(1.0)
    p.close()
    assert bar.disable and p.bar is None                             # closed
    p.close()                                                        # idempotent
    p.update(solver)                                                 # and inert after close
    out = tty.getvalue()
    assert "simulated" in out and "1.0000/1 s" in out and "100%" in out
    assert "steps/s" in out and "energy error 2.5e-06" in out
    assert out.count("\r") <= 6                                      # 100 updates, a handful of redraws
    assert progress_lines(caplog) == []                              # no log lines with a bar


def test_close_draws_the_final_state(caplog, monkeypatch):
    """The last record comes up to one interval before the end; close() shows where the solver stopped."""
    caplog.set_level(logging.INFO, logger="fenics_barring")
    tty = FakeTTY()
    monkeypatch.setattr(sys, "stderr", tty)
    solver = FakeSolver(dt=1e-3)
    p = io.Progress(0.1, solver.dt, RANK0)
    for _ in range(9):
        solver.advance(10)
        p.update(solver)                       # last record at 0.09 s
    solver.n = 100                             # the loop ran on to the end without a record
    bar = p.bar
    p.close()
    assert bar.n == pytest.approx(0.1) and "0.1000/0.1 s 100%" in tty.getvalue()
    monkeypatch.setattr(sys, "stderr", stdio.StringIO())
    solver = FakeSolver(dt=1e-3)
    p = io.Progress(0.1, solver.dt, RANK0, every_s=3600.0)
    for _ in range(9):
        solver.advance(10)
        p.update(solver)
    solver.n = 100
    p.close()
    p.close()
    lines = progress_lines(caplog)
    assert len(lines) == 1 and lines[0].startswith("t = 0.1000 / 0.1000 s") and "ETA 0 s" in lines[0]


def test_bar_closed_after_an_exception(monkeypatch):
    monkeypatch.setattr(sys, "stderr", FakeTTY())
    solver = FakeSolver()
    p = io.Progress(1.0, solver.dt, RANK0)
    with pytest.raises(RuntimeError):
        try:
            solver.advance(5)
            p.update(solver)
            raise RuntimeError("diverged")
        finally:
            bar = p.bar
            p.close()
    assert bar.disable and p.bar is None


def test_other_ranks_and_disabled_are_silent(caplog, monkeypatch):
    tty = FakeTTY()
    monkeypatch.setattr(sys, "stderr", tty)
    caplog.set_level(logging.DEBUG, logger="fenics_barring")
    for p in (io.Progress(0.01, 1e-3, RANK1, every_s=0.0), io.Progress(0.01, 1e-3, RANK0, enabled=False, every_s=0.0)):
        solver = FakeSolver()
        for _ in range(10):
            solver.advance(1)
            p.update(solver)
        p.close()
        p.close()
        assert p.bar is None and not p.tty
    assert tty.getvalue() == "" and caplog.records == []
