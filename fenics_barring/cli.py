"""Command line: ``python -m fenics_barring [run|mesh|cases|info|bench|plot|predict|sweep|assess|material|line] ...``.

Without arguments it runs the shipped ``default`` case. Messages go through
:mod:`logging` and are printed by MPI rank 0 only, so ``mpirun -n 8`` prints them once:
information to stdout, warnings and errors to stderr. Bad input (an invalid case, an
unknown preset, a bad flag value) is reported as one line and exits with status 2.
"""

import argparse
import logging
import platform
import shutil
import sys
from pathlib import Path

from mpi4py import MPI

from fenics_barring import config
from fenics_barring.cover_data import command as cover_command
from fenics_barring.errors import InputError, RunStopped, on_root

logger = logging.getLogger("fenics_barring")

#: Exit status for bad input, as argparse uses for bad flags.
EXIT_INPUT_ERROR = 2


class RankZeroFilter(logging.Filter):
    """Drop every log record on MPI ranks other than 0."""

    def __init__(self, rank):
        super().__init__()
        self.rank = rank

    def filter(self, record):
        return self.rank == 0


class ForeignDetailFilter(logging.Filter):
    """Demote another library's record below WARNING to DEBUG, and let it through only with ``verbose``.

    Such records reach the handlers although the root logger's level is WARNING: cffi, compiling FFCx's
    forms on a first run, lowers it for the compile and logs the compiler's commands through distutils on the
    root logger. They are the log's debug detail (``-v``), not the run's output.
    """

    def __init__(self, verbose: bool):
        super().__init__()
        self.verbose = bool(verbose)

    def filter(self, record):
        if record.levelno >= logging.WARNING or record.name.split(".")[0] == logger.name:
            return True
        record.levelno, record.levelname = logging.DEBUG, logging.getLevelName(logging.DEBUG)
        return self.verbose


class _LevelPrefixFormatter(logging.Formatter):
    """``error: message``, ``warning: message``."""

    def format(self, record):
        return f"{record.levelname.lower()}: {super().format(record)}"


def setup_logging(comm, verbose=False):
    """Log to stdout (below WARNING) and stderr (WARNING and above), on rank 0 of ``comm`` only.

    The package's loggers log at INFO, or DEBUG with ``verbose``; other libraries at WARNING, and what they log
    below it (FFCx's compiler commands on a first run) only with ``verbose``, as DEBUG (:class:`ForeignDetailFilter`).
    """
    rank_filter = RankZeroFilter(comm.rank)
    out = logging.StreamHandler(sys.stdout)
    out.addFilter(ForeignDetailFilter(verbose))
    out.addFilter(lambda record: record.levelno < logging.WARNING)
    err = logging.StreamHandler(sys.stderr)
    err.setLevel(logging.WARNING)
    err.setFormatter(_LevelPrefixFormatter("%(message)s"))
    for handler in (out, err):
        handler.addFilter(rank_filter)
    logging.basicConfig(level=logging.WARNING, format="%(message)s", handlers=[out, err], force=True)
    logger.setLevel(logging.DEBUG if verbose else logging.INFO)


def _positive_int(text):
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def _formats(text):
    """argparse type of ``--format``: a comma-separated list of figure formats (plots.common.ALLOWED_FORMATS)."""
    from fenics_barring.plots.common import ALLOWED_FORMATS  # lazy: only commands that draw take --format
    formats = [f.strip().lower() for f in text.split(",") if f.strip()]
    if not formats or any(f not in ALLOWED_FORMATS for f in formats):
        raise argparse.ArgumentTypeError(f"expected a comma-separated list of {', '.join(ALLOWED_FORMATS)}, "
                                         f"got {text!r}")
    return formats


def _non_negative_int(text):
    """argparse type: an integer >= 0."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return value


def _key_value(text):
    """argparse type of ``--set``: ``section.key=value``."""
    key, sep, _ = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected section.key=value, got {text!r}")
    return text


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are printed by MPI rank 0 only (all ranks exit 2)."""

    def error(self, message):
        if MPI.COMM_WORLD.rank != 0:
            self.exit(EXIT_INPUT_ERROR)
        super().error(message)


def build_parser():
    """The argument parser with the subcommands ``run``, ``mesh``, ``cases``, ``info``, ``bench``, ``plot``,
    ``predict``, ``sweep``, ``assess``, ``material`` and ``line``."""
    verbose = _Parser(add_help=False)
    verbose.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                         help="log debug messages")
    parser = _Parser(prog="python -m fenics_barring", parents=[verbose], description=(
        "Explicit FE model of barring in a viscoelastically covered roll. Without a command: run --case default."))
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser("run", parents=[verbose], help="run a case")
    run.add_argument("--case", metavar="NAME|PATH",
                     help="a shipped case (see `cases`) or a TOML case file (default: default; with --restart: "
                          "the checkpoint's case)")
    run.add_argument("--set", action="append", default=[], type=_key_value, metavar="KEY=VALUE",
                     help="override a case value, e.g. --set material.nu=0.3 (repeatable)")
    run.add_argument("--out", type=Path, metavar="DIR",
                     help="output directory (default: results/<case name>, or the first free results/<case name>-2, "
                          "-3, ... if that holds a run); with --restart: branch the run into DIR, leaving RUN_DIR as "
                          "it is")
    run.add_argument("--force", action="store_true",
                     help="overwrite a run in the output directory (default: results/<case name> itself)")
    run.add_argument("--restart", type=Path, metavar="RUN_DIR",
                     help="continue the run in RUN_DIR from its checkpoint (its case; --set may change end_time, "
                          "and contact.removal_time between times after the checkpoint)")
    run.add_argument("--no-plots", action="store_true", help="do not draw the figures (plots/) after the run")

    mesh = sub.add_parser("mesh", parents=[verbose], help="build a cover mesh, write it as XDMF, print its statistics")
    which = mesh.add_mutually_exclusive_group(required=True)
    which.add_argument("--preset", metavar="NAME", help=f"mesh preset: {', '.join(config.MESH_PRESETS)}")
    which.add_argument("--case", metavar="NAME|PATH", help="take the mesh (and material) of a case")
    mesh.add_argument("--set", action="append", default=[], type=_key_value, metavar="KEY=VALUE",
                      help="override a value, e.g. --set mesh.sectors=64 (a round, sector-periodic mesh; repeatable)")
    mesh.add_argument("--out", type=Path, metavar="FILE",
                      help="XDMF file (default: meshes/<preset or case name>.xdmf)")
    mesh.add_argument("--no-roundness", action="store_true",
                      help="do not compute the out-of-roundness spectrum (a sparse solve per outer node)")

    sub.add_parser("cases", parents=[verbose], help="list the shipped cases")
    sub.add_parser("info", parents=[verbose], help="print library versions and the MPI rank count")

    bench = sub.add_parser("bench", parents=[verbose],
                           help="time the fast step against the naive dolfinx loop on one mesh")
    bench.add_argument("--preset", default="paper", choices=config.MESH_PRESETS,
                       help="mesh preset (default: %(default)s)")
    bench.add_argument("--steps", type=_positive_int, default=8192, metavar="N",
                       help="time steps of the fast path (default: %(default)s)")
    bench.add_argument("--baseline-steps", type=_positive_int, default=100, metavar="N",
                       help="time steps of the naive dolfinx loop (default: %(default)s)")
    bench.add_argument("--set", action="append", default=[], type=_key_value, metavar="KEY=VALUE",
                       help="override a value of the benchmark case, e.g. --set solver.prony_multirate=false")
    bench.add_argument("--json", type=Path, metavar="FILE", help="also write the figures as JSON")

    plot = sub.add_parser("plot", parents=[verbose], help="draw the figures of a run or a sweep directory")
    plot.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a run directory or a sweep directory")
    plot.add_argument("--out", type=Path, metavar="DIR", help="output directory (default: RUN_DIR/plots)")
    plot.add_argument("--fn", type=float, metavar="HZ",
                      help="vertical eigenfrequency for the ω_N marks of a sweep (default: the runs' summaries)")
    plot.add_argument("--format", type=_formats, default="png,pdf", metavar="LIST",
                      help="file formats: png, pdf, svg (default: %(default)s)")
    plot.add_argument("--times", type=float, nargs="+", default=[12.0, 15.0], metavar="S",
                      help="sweep amplitude times when computed from the runs (default: 12 15)")
    plot.add_argument("--profile-time", type=float, metavar="S",
                      help="time of the surface profile drawn with the nip waves (default: nipped, nearest 6 s)")
    plot.add_argument("--window", type=float, metavar="S", help="waterfall segment length (default: min(1 s, span/4))")
    plot.add_argument("--span", type=float, nargs=2, metavar=("T0", "T1"),
                      help="waterfall time interval, s (default: the nipped phase after the load ramp)")
    plot.add_argument("--fit", type=float, nargs=2, metavar=("T0", "T1"),
                      help="growth-fit window (default: the settled nipped phase if ω is constant there)")
    _add_line_parser(sub, verbose)
    _add_predict_parser(sub, verbose)
    _add_sweep_parser(sub, verbose)
    cover_command.add_parser(sub, [verbose])
    _add_assess_parser(sub, verbose)
    return parser


def _unused_run_dir(base: Path) -> Path:
    """``base`` unless it holds a run (finished or interrupted), else the first free ``base-2``, ``base-3``, …:
    the default output directory of ``run`` never overwrites or takes over an earlier run."""
    from fenics_barring.restart import run_state

    held = run_state(base)
    if held is None:
        return base
    k = 2
    while base.with_name(f"{base.name}-{k}").exists():
        k += 1
    out = base.with_name(f"{base.name}-{k}")
    state = "a finished run" if held == "finished" else f"an interrupted run (continue it with run --restart {base})"
    logger.info("%s holds %s; writing %s", base, state, out)
    return out


#: Lists of at most this many numbers are printed whole in the closing summary; longer ones summarised.
SUMMARY_LIST_MAX = 10


def _summary_value(value) -> str:
    """One summary value as text: floats to 4 significant digits, short lists whole, long ones summarised."""
    if isinstance(value, bool) or value is None or isinstance(value, (str, int)):
        return str(value)
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)):
        flat = [v for v in value if isinstance(v, (int, float)) and not isinstance(v, bool)]
        if len(flat) == len(value) and len(value) > SUMMARY_LIST_MAX:
            k = max(range(len(flat)), key=lambda i: abs(flat[i]))
            return f"{len(flat)} values, largest |value| {abs(flat[k]):.3g} at index {k}"
        return "[" + ", ".join(_summary_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_summary_value(v)}" for k, v in value.items()) + "}"
    return str(value)


def summary_lines(summary: dict) -> list[str]:
    """The closing lines of a run: ``key: value`` for each entry of its summary.json, once.

    Floats are printed to 4 significant digits, no list longer than :data:`SUMMARY_LIST_MAX`
    numbers. The mesh's out-of-roundness spectrum (``roundness``, lines n = 1 ... 40,
    :func:`fenics_barring.roundness.spectrum`) is summarised by its largest line of each kind
    that the mesh's period does not force, and that line's order n; ``None`` entries are left out.
    """
    lines = []
    for key, value in summary.items():
        if value is None:
            continue
        if key == "roundness" and isinstance(value, dict) and "max_nip_compliance" in value:
            period = value.get("period", 1)
            excl = f" (n not a multiple of the mesh period {period})" if period > 1 else ""
            lines.append(f"roundness: largest relative lines{excl}: nip compliance "
                         f"{value['max_nip_compliance']:.3g} at n = {value['max_nip_compliance_n']}, outer radius "
                         f"{value['max_outer_radius']:.3g} at n = {value['max_outer_radius_n']}, lumped mass "
                         f"{value['max_mass']:.3g} at n = {value['max_mass_n']}")
        else:
            lines.append(f"{key}: {_summary_value(value)}")
    return lines


def cmd_run(args, comm):
    """Load the case (or the checkpoint's: fenics_barring.restart decides), check the output directory, run."""
    from fenics_barring import restart

    if args.restart is not None:
        case = config.load_case(args.case, args.set) if args.case is not None else None
        start = restart.resume(comm, args.restart, args.out, case=case, overrides=args.set)
    else:
        case = config.load_case(args.case or "default", args.set)
        out_dir = args.out
        if out_dir is None:
            out_dir = Path("results") / case.name
            if not args.force:
                out_dir = on_root(comm, lambda: _unused_run_dir(out_dir))
        start = restart.fresh(case, out_dir)
    out_dir, case = start.out_dir, start.case
    existed = on_root(comm, out_dir.exists)
    restart.check_destination(comm, start, force=args.force)
    comm.Barrier()

    from fenics_barring.runner import run  # lazy: the solver pulls in dolfinx and numba

    logger.info("case %s (%s) -> %s%s", case.name, case.source, out_dir, start.describe())
    try:
        summary = run(start, comm)
    except InputError:
        # run raises InputError collectively (on every rank), so the barrier is safe.
        comm.Barrier()
        if start.writes_new_dir and not existed and comm.rank == 0:
            shutil.rmtree(out_dir, ignore_errors=True)
        raise
    except RunStopped as stopped:
        logger.error("%s", stopped)
        return stopped.status
    for line in summary_lines(summary):
        logger.info("%s", line)
    if not args.no_plots and comm.rank == 0 and (out_dir / "timeseries.h5").exists():
        from fenics_barring import plots
        written = plots.plot_dir(out_dir)
        logger.info("%d figures in %s", len(written), out_dir / "plots")
    logger.info("results in %s", out_dir)
    return 0


def _mesh_label(params):
    """Short suffix naming a mesh variant: ``-sectors64``, ``-structured``, or nothing."""
    return ("-structured" if params.structured else "") + (f"-sectors{params.sectors}" if params.sectors else "")


def cmd_mesh(args, comm):
    """Build a mesh from a preset or a case, write it as XDMF, print its statistics and its roundness."""
    if args.case is not None:
        case = config.load_case(args.case, args.set)
        default_name = case.name
    else:
        case = config.case_from_dict(config.apply_overrides({"mesh": {"preset": args.preset}}, args.set))
        default_name = args.preset + _mesh_label(case.mesh_params())
    params, material = case.mesh_params(), case.material

    from fenics_barring import mesh  # lazy: gmsh and dolfinx

    path = args.out if args.out is not None else Path("meshes") / f"{default_name}.xdmf"
    cm = mesh.load_mesh(params, comm)
    if comm.rank == 0:
        path.parent.mkdir(parents=True, exist_ok=True)
    comm.Barrier()
    mesh.write_xdmf(cm, path)
    stats = mesh.mesh_stats(cm)
    dt = mesh.stable_dt_estimate(stats["min_altitude"], material.E0, material.nu, material.density)
    logger.info("%s", params)
    logger.info("elements: %d", stats["elements"])
    logger.info("nodes: %d", stats["nodes"])
    logger.info("outer nodes: %d, inner nodes: %d", stats["outer_nodes"], stats["inner_nodes"])
    logger.info("element size: min %.4g mm, max %.4g mm", 1e3 * stats["h_min"], 1e3 * stats["h_max"])
    logger.info("smallest altitude: %.4g mm", 1e3 * stats["min_altitude"])
    logger.info("stable time step estimate: %.4g s (c_d = %.4g m/s, E0 = %.4g Pa, nu = %g, density = %g kg/m^3)",
                dt, material.c_d, material.E0, material.nu, material.density)
    if not args.no_roundness:
        from fenics_barring import roundness

        spec = on_root(comm, lambda: roundness.spectrum(params, material.E0, material.nu))
        for line in roundness.format_table(spec):
            logger.info("%s", line)
        static = spec["mean_nip_compliance"] * case.load.force / case.geometry.width
        logger.info(" its static nip deflection under load.force = %.4g N: %.4g um (elastic E0, fixed load width)",
                    case.load.force, 1e6 * static)
    logger.info("wrote %s", path)
    return 0


def cmd_cases(args, comm):
    """List the shipped cases: name, end time, mesh preset, description."""
    for name in config.shipped_cases():
        case = config.load_case(name)
        preset = case.mesh.preset + (" (modified)" if case.mesh.overrides() else "")
        logger.info("%-12s end_time=%-6g s  mesh=%-8s %s", name, case.end_time, preset, case.description)
    return 0


def _version(module_name):
    try:
        module = __import__(module_name)
    except ImportError:
        return "not installed"
    return getattr(module, "__version__", "unknown")


def cmd_bench(args, comm):
    """Benchmark the fast step against the naive dolfinx loop (fenics_barring.bench)."""
    config.load_case("default", args.set)  # bad overrides fail here, with the usual one-line message
    from fenics_barring import bench  # lazy: the solver pulls in dolfinx and numba

    bench.main(args.preset, args.steps, args.baseline_steps, args.json, args.set, comm)
    return 0


def cmd_info(args, comm):
    """Print the versions of the libraries the model runs on and the MPI rank count."""
    for name in ("dolfinx", "petsc4py", "mpi4py", "gmsh", "numpy", "numba"):
        logger.info("%s: %s", name, _version(name))
    logger.info("python: %s", platform.python_version())
    logger.info("MPI: %s", MPI.Get_library_version().splitlines()[0].split(",")[0])
    logger.info("MPI ranks: %d", comm.size)
    return 0


def cmd_plot(args, comm):
    """Draw the figures of a run or sweep directory (on rank 0 only)."""
    if comm.rank != 0:
        return 0
    from fenics_barring import plots  # lazy: matplotlib

    paths = plots.plot_dir(args.run_dir, args.out, args.format, fn=args.fn, times=args.times,
                           profile_time=args.profile_time, window=args.window, fit=args.fit, span=args.span)
    if not paths:
        raise InputError(f"{args.run_dir}: nothing could be plotted")
    logger.info("%d files in %s", len(paths), paths[0].parent)
    return 0


def _speed_range_options(parser, omega_default, omega_help):
    """--case, --set and --omega of the commands over a range of speeds (predict, sweep, assess); ``omega_default``
    None makes --omega required."""
    parser.add_argument("--case", default="default", metavar="NAME|PATH",
                        help="a shipped case or a TOML case file (default: %(default)s)")
    parser.add_argument("--set", action="append", default=[], type=_key_value, metavar="KEY=VALUE",
                        help="override a case value (repeatable)")
    if omega_default is None:
        parser.add_argument("--omega", required=True, metavar="A:B:STEP", help=omega_help)
    else:
        parser.add_argument("--omega", default=omega_default, metavar="A:B:STEP",
                            help=f"{omega_help} (default: %(default)s)")


def _pool_options(parser, workers_help):
    """--workers and --executor of the commands that run several runs (sweep, assess)."""
    parser.add_argument("--workers", type=_positive_int, default=1, metavar="N",
                        help=f"{workers_help} (default: %(default)s)")
    parser.add_argument("--executor", default="process", choices=("process", "mpi"),
                        help="local process pool, or mpi4py.futures.MPIPoolExecutor (default: %(default)s)")


def _petsc_on_this_rank_only():
    """Initialise PETSc on ``MPI.COMM_SELF`` (before anything imports ``petsc4py.PETSc``).

    The commands that drive a pool (sweep, assess) do all their PETSc work on rank 0, on COMM_SELF (the
    predictor's nip). PETSc's own initialisation is collective on its world, by default COMM_WORLD: under
    ``mpirun -n K python -m mpi4py.futures -m fenics_barring ...`` ranks 1 … K-1 are the pool's workers, which
    never initialise PETSc, and rank 0 would wait for them for ever. A no-op if PETSc is already initialised.
    """
    import petsc4py
    petsc4py.init(comm=MPI.COMM_SELF)


def _add_predict_parser(sub, verbose):
    """The ``predict`` subcommand: barring speeds from the delay model on the FE nip (fenics_barring.predict)."""
    predict = sub.add_parser("predict", parents=[verbose],
                             help="predict barring speeds in seconds: delay-model stability map on the FE nip")
    _speed_range_options(predict, "120:180:1", "speeds ω in rad/s, A to B inclusive")
    predict.add_argument("--kernel", default="fe", choices=("fe", "rect", "sketch"),
                         help="memory kernel: FE strain autocorrelation, uniform strain over the contact "
                              "width, or the one-revolution point delay (default: %(default)s)")
    predict.add_argument("--placements", type=_positive_int, default=16, metavar="N",
                         help="nip positions averaged over one surface-node spacing (default: %(default)s)")
    predict.add_argument("--nmax", type=_positive_int, metavar="N", help="highest polygon number (default: auto)")
    predict.add_argument("--no-refine", action="store_true", help="do not locate the resonance peaks ω*_N")
    predict.add_argument("--no-cache", action="store_true", help="recompute the static nip even if cached")
    predict.add_argument("--cache-dir", type=Path, metavar="DIR",
                         help="nip cache directory (default: ~/.cache/fenics_barring/nip)")
    predict.add_argument("--modes", type=_non_negative_int, default=0, metavar="NEV",
                         help="also compute NEV eigenmodes of the cover on its rigid core (SLEPc) and their "
                              "critical speeds (default: none)")
    predict.add_argument("--sweep", type=Path, action="append", default=[], metavar="DIR",
                         help="a finished sweep directory whose runs' fitted growth rates and frequencies are "
                              "drawn on the map and compared with the core root (repeatable)")
    predict.add_argument("--format", type=_formats, default="png,pdf", metavar="LIST",
                         help="plot formats: png, pdf, svg (default: %(default)s)")
    predict.add_argument("--ratio", metavar="A:B:STEP",
                         help="two covered rolls (a case with mating_roll.inner_radius): the map over speed and the "
                              "diameter ratio D_l/D_u, A to B inclusive (default for such a case: its own ratio)")
    predict.add_argument("--out", type=Path, metavar="DIR", help="output directory (default: results/predict-<case>)")


def _case_and_speeds(args):
    """The case of ``--case``/``--set`` and the speeds of ``--omega A:B:STEP`` (rad/s)."""
    case = config.load_case(args.case, args.set)
    from fenics_barring.predict import parse_range

    try:
        return case, parse_range(args.omega)
    except ValueError as err:
        raise InputError(str(err)) from None


def cmd_predict(args, comm):
    """Nip stiffness (static FE solve, cached), delay-model stability map, table, plot and JSON (rank 0 only)."""
    case, omegas = _case_and_speeds(args)
    from fenics_barring import predict  # lazy: dolfinx, scipy, matplotlib

    if comm.rank != 0:
        return 0
    out_dir = args.out if args.out is not None else Path("results") / f"predict-{case.name}"
    if args.ratio is not None or case.mating_roll.covered:
        return _predict_two_covers(args, case, omegas, out_dir)
    from fenics_barring import sweep
    explicit = [sweep.read_fit(d) for d in args.sweep]
    predict.run_predict(case, omegas, out_dir, kind=args.kernel, placements=args.placements, n_max=args.nmax,
                        use_cache=not args.no_cache, formats=args.format, cache_dir=args.cache_dir,
                        refine=not args.no_refine, modes=args.modes, explicit=explicit)
    return 0


def _predict_two_covers(args, case, omegas, out_dir):
    """``predict`` for two covered rolls: the (ω, D_l/D_u) map of fenics_barring.predict.ratio_map."""
    import numpy as np

    from fenics_barring.predict import parse_range
    from fenics_barring.predict.ratio_map import run_ratio_map
    from fenics_barring.predict.two_covers import TWO_COVER_KINDS

    if not case.mating_roll.covered:
        raise InputError("--ratio needs a covered mating roll (set mating_roll.inner_radius)")
    if args.kernel not in TWO_COVER_KINDS:
        raise InputError(f"--kernel {args.kernel}: two covered rolls take one of {', '.join(TWO_COVER_KINDS)}")
    for flag, given in (("--modes", args.modes), ("--sweep", args.sweep)):
        if given:
            raise InputError(f"{flag} is for one cover only (this case has a covered mating roll)")
    own = case.geometry.lower_radius / case.geometry.outer_radius
    try:
        ratios = parse_range(args.ratio, "--ratio", "D_l/D_u") if args.ratio is not None else np.array([own])
    except ValueError as err:
        raise InputError(str(err)) from None
    run_ratio_map(case, omegas, ratios, out_dir, kind=args.kernel, placements=args.placements, n_max=args.nmax,
                  use_cache=not args.no_cache, formats=args.format, cache_dir=args.cache_dir)
    return 0


def _add_sweep_parser(sub, verbose):
    """The ``sweep`` subcommand: one run per speed, amplitudes at chosen times (fenics_barring.sweep)."""
    sweep = sub.add_parser("sweep", parents=[verbose], help="run a case at several speeds (Fig. 9), resumable")
    _speed_range_options(sweep, None,
                         "speeds ω in rad/s, A to B inclusive; the case's ω(t) is scaled to peak at each")
    _pool_options(sweep, "runs at a time")
    sweep.add_argument("--times", type=float, nargs="+", metavar="S",
                       help="amplitude times, s (default: 12 15 as the paper, or 0.6 and 0.9 of end_time "
                            "if the case ends sooner)")
    sweep.add_argument("--out", type=Path, metavar="DIR", help="sweep directory (default: results/sweep-<case>)")


def cmd_sweep(args, comm):
    """Run the sweep on rank 0 (each run is its own process); resumable."""
    _petsc_on_this_rank_only()
    case, omegas = _case_and_speeds(args)
    from fenics_barring import sweep

    if args.times is not None:
        times = args.times
    elif case.end_time >= 15.0:
        times = [12.0, 15.0]
    else:
        times = [0.6 * case.end_time, 0.9 * case.end_time]
    if comm.rank != 0:
        return 0
    out_dir = args.out if args.out is not None else Path("results") / f"sweep-{case.name}"
    table = sweep.run_sweep(args.case, args.set, omegas, out_dir, times, workers=args.workers,
                            executor=args.executor)
    for i, omega in enumerate(table["omega"]):
        amps = "  ".join(f"{1e6 * table['amplitude'][k][i]:8.3f} um at {k} s" for k in table["amplitude"])
        logger.info("omega %7.2f rad/s  %s", omega, amps)
    if table["failed"]:
        logger.error("%d runs failed (omega = %s); run the same command again to retry them",
                     len(table["failed"]), ", ".join(f"{w:g}" for w in table["failed"]))
        return 1
    logger.info("sweep table in %s", out_dir / "sweep.json")
    return 0


COMMANDS = {"run": cmd_run, "mesh": cmd_mesh, "cases": cmd_cases, "info": cmd_info, "bench": cmd_bench,
            "plot": cmd_plot}
COMMANDS["predict"] = cmd_predict
COMMANDS["sweep"] = cmd_sweep
COMMANDS["material"] = cover_command.cmd_material


def _add_assess_parser(sub, verbose):
    """The ``assess`` subcommand: will this roll bar? (fenics_barring.assessment, docs/assess.md)."""
    from fenics_barring.assessment import runs, scan
    assess = sub.add_parser("assess", parents=[verbose],
                            help="verdict on barring: every band's resonance scanned by explicit runs, "
                                 "mesh-checked, classes by size, margins; resumable")
    _speed_range_options(assess, "130:165:1", "speed range ω in rad/s, A to B inclusive")
    _pool_options(assess, "explicit runs at a time")
    assess.add_argument("--end-time", type=float, default=runs.END_TIME, metavar="S",
                        help="simulated time of each explicit run, s (default: %(default)s)")
    assess.add_argument("--scan-step", type=float, default=scan.STEP, metavar="RAD_S",
                        help=f"step of each band's scan, rad/s, at most {scan.MAX_STEP:g} (default: %(default)s)")
    assess.add_argument("--scan-halfwidth", type=float, default=scan.HALFWIDTH, metavar="RAD_S",
                        help="each band is scanned over its resonance speed ± this, rad/s (default: %(default)s)")
    assess.add_argument("--out", type=Path, required=True, metavar="DIR", help="assessment directory")


def cmd_assess(args, comm):
    """Check the case and the options, then run the assessment on rank 0 (each run is its own process)."""
    _petsc_on_this_rank_only()
    case, omegas = _case_and_speeds(args)
    from fenics_barring.assessment import command

    command.prepare(args.case, args.set, omegas, args.end_time, args.scan_step, args.scan_halfwidth)
    if comm.rank != 0:
        return 0
    argv = ["--case", args.case, *[x for item in args.set for x in ("--set", item)], "--omega", args.omega,
            "--workers", str(args.workers), "--executor", args.executor, "--end-time", f"{args.end_time:g}",
            "--scan-step", f"{args.scan_step:g}", "--scan-halfwidth", f"{args.scan_halfwidth:g}",
            "--out", str(args.out)]
    command.run_assess(args.case, args.set, omegas, args.out, workers=args.workers, executor=args.executor,
                       end_time=args.end_time, step=args.scan_step, halfwidth=args.scan_halfwidth, argv=argv)
    return 0


COMMANDS["assess"] = cmd_assess


def _add_line_parser(sub, verbose):
    """The ``line`` subcommand: the core's N f_r line over a run, window by window (fenics_barring.forced_line)."""
    line = sub.add_parser("line", parents=[verbose],
                          help="the core's N f_r line of a run, window by window, and its growth rates")
    line.add_argument("run_dir", type=Path, metavar="RUN_DIR", help="a run directory (its timeseries.h5)")
    line.add_argument("--order", type=_positive_int, default=9, metavar="N",
                      help="the line's order N (lobes of the pattern; default: %(default)s)")
    line.add_argument("--from", dest="t0", type=float, metavar="T0",
                      help="first window start, s (default: the record's start); with --free: the fit's start")
    line.add_argument("--to", dest="t1", type=float, metavar="T1",
                      help="last window start, s (default: the end of the record less a window); with --free: the "
                           "fit's end (default: the record's end)")
    line.add_argument("--window", type=float, default=0.25, metavar="S", help="window length, s (default: %(default)s)")
    line.add_argument("--every", type=float, default=0.5, metavar="S", help="window spacing, s (default: %(default)s)")
    line.add_argument("--free", action="store_true",
                      help="instead of windows, fit a damped free vibration plus the steady line over T0-T1 (a record "
                           "too short for the free vibration to have decayed)")
    line.add_argument("--subtract", type=Path, metavar="RUN_DIR",
                      help="with --free: subtract this run's core displacement first (e.g. the roll without the "
                           "imperfection)")
    line.add_argument("--json", type=Path, metavar="FILE",
                      help="also write the windows and the rates (or the fit) as JSON")


def cmd_line(args, comm):
    """Print the N f_r line of a run's core displacement, window by window, and its growth (rank 0)."""
    if comm.rank != 0:
        return 0
    from fenics_barring import forced_line, io, plots

    def record(run_dir, what):
        path = run_dir / "timeseries.h5"
        if not path.is_file():
            raise InputError(f"{what}: {path} not found (a run directory of `run`)")
        cols = plots.read_series(path)
        missing = [name for name in ("t", "y", "omega") if name not in cols]
        if missing:
            raise InputError(f"{what}: {path} has no column {', '.join(missing)} (a time series of `run`)")
        return cols

    cols = record(args.run_dir, "RUN_DIR")
    if args.subtract is not None and not args.free:
        raise InputError("--subtract: allowed only with --free")
    if args.free:
        ref = record(args.subtract, "--subtract") if args.subtract is not None else None
        fit = forced_line.free_and_line(cols["t"], cols["y"], cols["omega"], order=args.order, t0=args.t0, t1=args.t1,
                                        reference=None if ref is None else (ref["t"], ref["y"]))
        for text in forced_line.report_free(fit, args.order):
            logger.info("%s", text)
        if args.json is not None:
            io.write_json(args.json, {"order": args.order, **io.jsonable(fit.to_dict())})
        return 0
    history = forced_line.line_history(cols["t"], cols["y"], cols["omega"], order=args.order, t0=args.t0,
                                       t1=args.t1, window=args.window, every=args.every)
    for text in forced_line.report(history):
        logger.info("%s", text)
    if args.json is not None:
        io.write_json(args.json, {"order": history.order, "window_s": history.window,
                                  "starts_s": history.starts.tolist(), "frequency_hz": history.frequency.tolist(),
                                  "amplitude_m": history.amplitude.tolist(), "mean_m": history.mean.tolist(),
                                  "half_peak_to_peak_m": history.half_peak_to_peak.tolist(),
                                  "growth": history.growth.to_dict(), "half_growth": history.half_growth.to_dict()})
    return 0


COMMANDS["line"] = cmd_line


def main(argv=None):
    """Parse ``argv`` (default: ``sys.argv[1:]``), run the command, return the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        args = parser.parse_args([*argv, "run"])
    comm = MPI.COMM_WORLD
    setup_logging(comm, getattr(args, "verbose", False))
    try:
        return COMMANDS[args.command](args, comm)
    except InputError as err:
        logger.error("%s", err)
        return EXIT_INPUT_ERROR
