"""Shared test helpers."""

import logging
import os
import shutil
import subprocess
import sys
import threading
import time

import pytest

@pytest.fixture(autouse=True)
def _root_logging_restored():
    """Each test leaves the root logger's handlers as it found them: ``cli.main`` called in-process installs
    handlers on the test's captured stdout/stderr, which are closed once that test ends."""
    root = logging.getLogger()
    handlers, level = root.handlers[:], root.level
    yield
    root.handlers[:] = handlers
    root.setLevel(level)


#: Environment for mpirun: Open MPI refuses root without these and, for 8 ranks on
#: 2 cores, needs oversubscription allowed.
MPI_ENV = {
    "OMPI_ALLOW_RUN_AS_ROOT": "1",
    "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1",
    "OMPI_MCA_rmaps_base_oversubscribe": "1",
}


#: the background work's processes at a time, the default runs' and the demos' together: with the one-process test
#: beside them three processes share the two cores (five, with two of each, cost each explicit run ≈ 18 % more CPU
#: time than two: the caches the kernels are blocked for are shared)
BACKGROUND_SLOTS = threading.BoundedSemaphore(2)

#: tests run before all others: on a fresh clone this one's run (one process) is the one that compiles the time
#: loop's kernels, so that it checks numba's compile paths without compiling them a second time
#: (tests/test_checkpoint.py); tests/prewarm.py's other shapes compile beside it
FIRST = ("tests/test_checkpoint.py::test_kill9_then_restart_has_no_gap_or_duplicate",)
#: the runs the test run's tests marked ``default_runs`` (name -> (overrides, end time s)), and their DefaultRuns
_DEFAULT_RUN_SPECS = pytest.StashKey[dict]()
_DEFAULT_RUNS = pytest.StashKey["DefaultRuns"]()
#: whether the background work (the default runs, the demos) has been started
_BACKGROUND_STARTED = pytest.StashKey[bool]()
#: whether the kernels of tests/prewarm.py are still to be compiled (a test run with tests under mpirun)
_PREWARM_DUE = pytest.StashKey[bool]()
#: tests/prewarm.py's processes under way: shape name -> Popen
_PREWARM_PROCS = pytest.StashKey[dict]()
#: an item's place in the test run: FIRST 0, the tests under mpirun (marked ``mpi``) 1, the others 2, the readers
#: of the background work (the default runs, the demos) 3
_RANK = pytest.StashKey[int]()


def _reads_demos(item) -> bool:
    """Whether ``item`` reads a demo run in the background (tests/test_demos.py)."""
    return getattr(item, "originalname", "") == "test_demo_runs"


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config, items):
    """FIRST first; then the tests under mpirun (marked ``mpi``) while nothing else runs: an MPI rank that loses its
    core stalls every rank (docs/performance.md); then the other tests, beside the long work started in the
    background when the first of them starts (:func:`pytest_runtest_setup`: the default runs and the demos); last,
    the tests that read that work: the demos' and those marked ``default_runs(NAME, ...)`` (the module's
    ``DEFAULT_RUNS[NAME]``: overrides, end time). The tests whose runs go through a pool of workers (the pool
    assessment's, the sweeps') are among the others: the killed pool job's grace time, when its cores would be idle,
    goes to the background work. A module fixture shared by tests of two groups is made once per group."""
    def rank(item):
        if item.nodeid in FIRST:
            return 0
        if item.get_closest_marker("default_runs") or _reads_demos(item):
            return 3
        return 1 if item.get_closest_marker("mpi") else 2

    for item in items:
        item.stash[_RANK] = rank(item)
    items.sort(key=lambda item: item.stash[_RANK])  # a stable sort: within each group the order stays
    specs = {}
    for item in items:
        for mark in item.iter_markers("default_runs"):
            for name in mark.args:
                specs[name] = item.module.DEFAULT_RUNS[name]
    config.stash[_DEFAULT_RUN_SPECS] = specs
    config.stash[_PREWARM_DUE] = any(item.stash[_RANK] == 1 for item in items)


@pytest.fixture
def run_cli(tmp_path):
    """``run_cli(args, nranks=None, cwd=None, timeout=600)``: run ``python -m fenics_barring *args``.

    Runs in ``cwd`` (default: the test's ``tmp_path``), under ``mpirun -n nranks`` if
    ``nranks`` is given (skipping the test when mpirun is missing), and returns the
    :class:`subprocess.CompletedProcess` with text ``stdout`` and ``stderr``.
    """

    def run(args, nranks=None, cwd=None, timeout=600):
        command = [sys.executable, "-m", "fenics_barring", *map(str, args)]
        env = dict(os.environ)
        if nranks is not None:
            mpirun = shutil.which("mpirun")
            if mpirun is None:
                pytest.skip("mpirun not found")
            command = [mpirun, "-n", str(nranks), *command]
            env.update(MPI_ENV)
        return subprocess.run(command, cwd=cwd or tmp_path, env=env, capture_output=True, text=True,
                              timeout=timeout)

    return run


@pytest.fixture(scope="session")
def tiny_assessment(tmp_path_factory):
    """The test run's one real assessment, killed and resumed through an MPI pool world
    (:func:`tests.pool_assessment.killed_and_resumed`): a :class:`~tests.pool_assessment.PoolAssessment`."""
    if shutil.which("mpirun") is None:
        pytest.skip("mpirun not found")
    from tests.pool_assessment import killed_and_resumed
    return killed_and_resumed(tmp_path_factory.mktemp("pool-assessment"))


@pytest.fixture(scope="session")
def nip_cache(tmp_path_factory):
    """Directory of the static-nip cache of the test run: each FE nip (fenics_barring.nip) is solved once."""
    return tmp_path_factory.mktemp("nip-cache")


class DefaultRuns:
    """Runs of the shipped ``default`` case with overrides, each once per test run, serial (one rank each), each in
    one of ``slots`` (shared with the demos: :data:`BACKGROUND_SLOTS`), cached by name: :meth:`start` queues a
    run, calling the object waits for it.

    Every run's energy error must stay below 1e-3 (docs/model.md, "Checks" V8). The runs go on in the background
    while the one-process tests run (:meth:`pump`, started by :func:`pytest_runtest_setup`), so that the machine's
    two cores stay busy.
    """

    QUIET = ["output.xdmf_interval=0", "output.profile_interval=0", "output.progress=false",
             "output.checkpoint_interval=0"]

    def __init__(self, root, slots=BACKGROUND_SLOTS):
        self.root, self.slots = root, slots
        self.specs, self.queue, self.running, self.done = {}, [], {}, {}
        self._lock = threading.Lock()
        self._pump = None

    def start(self, name, sets, end_time):
        """Queue the run ``name`` (the case with ``sets``, to ``end_time`` s) unless it is queued or done."""
        spec = (tuple(sets), float(end_time))
        with self._lock:
            assert self.specs.setdefault(name, spec) == spec, f"run {name!r} asked for with other overrides"
            if name not in self.done and name not in self.running and name not in self.queue:
                self.queue.append(name)
            self._advance()

    def pump(self):
        """Keep a run going in every free slot, in a background thread, until the queue is empty."""
        def work():
            while True:
                with self._lock:
                    self._advance()
                    if not self.queue and not self.running:
                        return
                time.sleep(0.5)

        if self._pump is None:
            self._pump = threading.Thread(target=work, name="default-runs", daemon=True)
            self._pump.start()

    def __call__(self, name, sets, end_time):
        """The time series of the run ``name`` (started now if it was not queued)."""
        from fenics_barring import io

        self.start(name, sets, end_time)
        while True:
            with self._lock:
                self._advance()
                if name in self.done:
                    status, out = self.done[name]
                    break
            time.sleep(0.2)
        assert status == 0, (out / "run.log").read_text()[-2000:]
        cols = io.read_time_series(out / "timeseries.h5")
        assert cols["rel_error"].max() < 1e-3, name
        return cols

    def _advance(self):
        """Book the finished runs and start queued ones (with the lock held)."""
        for n in [n for n, (proc, _) in self.running.items() if proc.poll() is not None]:
            proc, log = self.running.pop(n)
            log.close()
            self.done[n] = (proc.returncode, self.root / n)
            self.slots.release()
        while self.queue and self.slots.acquire(blocking=False):
            name = self.queue.pop(0)
            sets, end_time = self.specs[name]
            out = self.root / name
            out.mkdir(parents=True)
            args = [a for s in [*self.QUIET, f"end_time={end_time}", *sets] for a in ("--set", s)]
            log = open(out / "run.log", "w")
            proc = subprocess.Popen([sys.executable, "-m", "fenics_barring", "run", "--case", "default", *args,
                                     "--out", str(out), "--force", "--no-plots"], stdout=log,
                                    stderr=subprocess.STDOUT)
            self.running[name] = (proc, log)

    def close(self):
        with self._lock:
            self.queue.clear()
            for proc, log in self.running.values():
                proc.kill()
                proc.wait()
                log.close()
                self.slots.release()
            self.running.clear()


def _default_runs(config) -> DefaultRuns:
    """The test run's :class:`DefaultRuns`, with every run its tests marked ``default_runs`` queued
    (the longest first)."""
    runs = config.stash.get(_DEFAULT_RUNS, None)
    if runs is None:
        runs = config.stash[_DEFAULT_RUNS] = DefaultRuns(config._tmp_path_factory.mktemp("default-runs"))
        specs = config.stash.get(_DEFAULT_RUN_SPECS, {})
        for name, (sets, end_time) in sorted(specs.items(), key=lambda kv: -kv[1][1]):
            runs.start(name, sets, end_time)
    return runs


def _start_prewarm(config, names) -> None:
    """Start compiling the kernels of tests/prewarm.py's shapes ``names`` (those not under way), one process each."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    procs = config.stash.setdefault(_PREWARM_PROCS, {})
    for name in names:
        if name not in procs:
            procs[name] = subprocess.Popen([sys.executable, "-m", "tests.prewarm", name], cwd=root,
                                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _prewarm(config) -> None:
    """Compile the kernels of every shape of tests/prewarm.py, one process each, side by side (each once: not again
    by every process that reaches them before numba's cache has them), and wait for them; a failure is the test's
    error."""
    from tests import prewarm
    config.stash[_PREWARM_DUE] = False
    _start_prewarm(config, prewarm.SHAPES)
    procs = config.stash[_PREWARM_PROCS]
    output = {name: proc.communicate()[0] for name, proc in procs.items()}
    failed = {name: output[name][-2000:] for name, proc in procs.items() if proc.returncode != 0}
    if failed:
        raise RuntimeError(f"tests/prewarm.py failed: {failed}")


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    """In a test run that has tests under mpirun: with FIRST (rank 0, :func:`pytest_collection_modifyitems`), start
    compiling the kernels of tests/prewarm.py's shapes that do not share FIRST's (``prewarm.BESIDE_FIRST``); before
    the first test after it, the others, and wait for all. Before the first test that runs beside the background
    work (rank 2 or more), start the long work that later tests only read: the ``default_runs`` and the demos
    (tests/test_demos.py)."""
    config = item.config
    if config.stash.get(_PREWARM_DUE, False):
        from tests import prewarm
        if item.stash.get(_RANK, 2) == 0:
            _start_prewarm(config, prewarm.BESIDE_FIRST)
        else:
            _prewarm(config)
    if config.stash.get(_BACKGROUND_STARTED, False) or item.stash.get(_RANK, 2) < 2:
        return
    config.stash[_BACKGROUND_STARTED] = True
    if any(_reads_demos(i) for i in item.session.items):  # first: the longest demo takes the first slot
        from tests import test_demos
        test_demos.start(item.session.items, config._tmp_path_factory)
    if config.stash.get(_DEFAULT_RUN_SPECS, {}):
        _default_runs(config).pump()


def pytest_sessionfinish(session):
    runs = session.config.stash.get(_DEFAULT_RUNS, None)
    if runs is not None:
        runs.close()


@pytest.fixture(scope="session")
def default_runs(pytestconfig):
    """``default_runs(name, sets, end_time)``: the time series of the shipped ``default`` case with the
    overrides ``sets`` to ``end_time`` s (no field output), run once per test run (:class:`DefaultRuns`).
    Every run that its tests marked ``default_runs`` name is queued at once."""
    return _default_runs(pytestconfig)
