"""``delaymap survey``, ``delaymap report`` and ``delaymap verify``: thin layers over
:func:`run_survey`, :func:`delaymap.report.write_report` and
:func:`delaymap.verify.verify_store`.

Flags override the config file (or the embedded default); they go through the same validation,
so an error names the spec field (``grid.tau``) and exits 2 with one line.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from .choices import EXECUTORS, PRESETS
from .errors import bad_value
from .outdir import is_store, regular_or_absent

# Exit status after a signal stopped the survey (as a shell reports SIGINT).
EXIT_INTERRUPTED = 130


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``survey`` and ``report`` subcommands."""
    p = subparsers.add_parser(
        "survey", help="run or resume a parameter survey",
        description="Run (or resume, if DIR holds the same survey) a (tau, alpha, m) survey. "
                    "Without CONFIG the embedded default survey runs.",
    )
    p.add_argument("config", nargs="?", type=Path,
                   help="survey spec (TOML), or a survey store's directory to resume it")
    p.add_argument("--preset", choices=sorted(PRESETS), help="a shipped spec instead of CONFIG")
    g = p.add_argument_group("grid (override the spec)")
    tau = g.add_mutually_exclusive_group()
    tau.add_argument("--tau", nargs=3, metavar=("START", "STOP", "NUM"),
                     help="delays [time]: NUM values from START to STOP")
    tau.add_argument("--tau-values", nargs="+", type=float, metavar="TAU", help="delays [time]")
    g.add_argument("--alpha", nargs="+", type=float, help="dissipation coefficients")
    g.add_argument("--m", nargs="+", type=float, help="|M| values [angular momentum]")
    g.add_argument("--inertia", nargs=3, type=float, action="append", metavar=("I1", "I2", "I3"),
                   help="principal moments (repeat for several triples)")
    g.add_argument("--eps", nargs="+", type=float, help="initial perturbation [rad]")
    g.add_argument("--psi", nargs="+", type=float, help="perturbation direction [rad]")
    g.add_argument("--histories", type=int, metavar="N",
                   help="also N constant histories drawn uniformly on the sphere per grid "
                        "point (basins; sets [grid] histories = {sphere = N}; 0: none)")
    g.add_argument("--history-seed", type=int, metavar="S",
                   help="seed of the sphere-drawn histories (default 0; with --histories)")
    i = p.add_argument_group("integration (override the spec)")
    i.add_argument("--T", type=float, help="final time [time]")
    i.add_argument("--h", type=float, help="largest step [time]")
    i.add_argument("--T-max", type=float, dest="T_max",
                   help="run members whose fate is not final at T on, until two successive "
                        "blocks agree, up to this time (sets [integration] T_max; default "
                        "16 T; = T: off)")
    i.add_argument("--dtype", help="float64 or float32")
    i.add_argument("--arch", help="cpu, cuda, vulkan or metal")
    i.add_argument("--lyapunov", action=argparse.BooleanOptionalAction, default=None,
                   help="also the two largest Lyapunov exponents per member (float64 only; "
                        "sets [features] lyapunov; --no-lyapunov turns them off, e.g. for "
                        "--dtype float32 on the default preset)")
    r = p.add_argument_group("run")
    r.add_argument("--chunk-size", type=int, help="most members per chunk")
    r.add_argument("--out", help="survey directory (default: the spec's run.out)")
    r.add_argument("--refine", type=int, metavar="K",
                   help="after the grid, K rounds of bisection in tau of every boundary "
                        "(sets [run] refine = K; 0 ... 10)")
    r.add_argument("--continuation", metavar="DIRECTION",
                   help="after the grid, follow every row's attractors along tau: up, down, "
                        "both or off (sets [run] continuation)")
    r.add_argument("--continuation-stride", type=int, metavar="K",
                   help="follow every K-th delay of the grid (sets [run] "
                        "continuation_stride; default 1)")
    r.add_argument("--executor", choices=EXECUTORS, default="local",
                   help="local (this process, default) or dask")
    r.add_argument("--scheduler", help="Dask scheduler address, e.g. tcp://host:8786")
    r.add_argument("--workers", type=int, help="LocalCluster worker processes (dask)")
    r.add_argument("--max-memory", help="memory budget per chunk, e.g. 4GB (default: half the "
                   "available RAM over the chunks running at once)")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--no-report", action="store_true", help="skip the report at the end")
    p.set_defaults(func=run_survey_command)

    rp = subparsers.add_parser("report", help="write the report of a survey directory",
                               description="Write DIR/report.md, its CSV tables and figures.")
    rp.add_argument("dir", type=Path, help="survey directory")
    rp.set_defaults(func=run_report_command)

    vp = subparsers.add_parser(
        "verify", help="report the state of a survey store without changing it",
        description="Verify DIR's manifest (checksum, config hash) and every chunk against "
                    "its record. Exit 0: complete and verified; 1: incomplete or damaged "
                    "(resume repairs it); 2: refused.")
    vp.add_argument("dir", type=Path, help="survey directory")
    vp.set_defaults(func=run_verify_command)


def overrides_from_args(args: argparse.Namespace) -> dict[str, dict[str, Any]]:
    """The spec fields set by flags, as {section: {key: value}}."""
    out: dict[str, dict[str, Any]] = {"grid": {}, "initial": {}, "integration": {}, "run": {},
                                      "features": {}}
    if args.tau is not None:
        start, stop, num = args.tau
        out["grid"]["tau"] = {"start": _num(start, "--tau START"),
                              "stop": _num(stop, "--tau STOP"), "num": _int(num, "--tau NUM")}
    elif args.tau_values is not None:
        out["grid"]["tau"] = args.tau_values
    for key, section in (("alpha", "grid"), ("m", "grid"), ("eps", "initial"),
                         ("psi", "initial")):
        if getattr(args, key) is not None:
            out[section][key] = getattr(args, key)
    if args.inertia is not None:
        out["grid"]["inertia"] = args.inertia
    for key in ("T", "h", "dtype", "arch", "T_max"):
        if getattr(args, key) is not None:
            out["integration"][key] = getattr(args, key)
    if args.lyapunov is not None:
        out["features"]["lyapunov"] = bool(args.lyapunov)
    if args.chunk_size is not None:
        out["run"]["chunk_size"] = args.chunk_size
    if args.refine is not None:
        out["run"]["refine"] = args.refine
    if args.continuation is not None:
        out["run"]["continuation"] = args.continuation
    if args.continuation_stride is not None:
        out["run"]["continuation_stride"] = args.continuation_stride
    if args.history_seed is not None and args.histories is None:
        raise bad_value("--history-seed", args.history_seed, "given with --histories N")
    if args.histories is not None:
        out["grid"]["histories"] = {"sphere": args.histories,
                                    "seed": 0 if args.history_seed is None
                                    else args.history_seed}
    return {k: v for k, v in out.items() if v}


def run_survey_command(args: argparse.Namespace) -> int:
    from .report import ReportInterrupted
    from .spec import load_spec
    from .survey import SurveyInterrupted, run_survey

    config, out = store_config(args.config), args.out
    spec = load_spec(config, overrides_from_args(args), preset=args.preset)
    if out is None and config is not None and is_store(config.parent):
        out = str(config.parent)  # a store's own spec resumes that store, wherever it is now
    if out is None and spec.out is None and config is not None:
        out = str(Path("results") / config.stem)
    try:
        path = run_survey(
            spec, out, executor=args.executor, scheduler=args.scheduler, workers=args.workers,
            max_memory=args.max_memory, progress=not args.no_progress,
            report=not args.no_report,
        )
    except (SurveyInterrupted, ReportInterrupted) as exc:
        print(f"delaymap: {exc}", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(path)
    return 0


def store_config(config: Path | None) -> Path | None:
    """The spec file CONFIG names: CONFIG itself, or DIR/survey.toml when CONFIG is a survey
    store's directory (refused naming it when that holds none); checked to be a regular file
    (a FIFO would block the read)."""
    if config is None:
        return None
    if config.is_dir():
        if not is_store(config):
            raise bad_value("config", str(config), "a spec file (TOML) or a survey store's "
                            "directory (this directory holds no delaymap store)")
        from .store import SPEC_FILE

        config = config / SPEC_FILE
    if not regular_or_absent(config, "config"):
        raise bad_value("config", str(config), "an existing, readable TOML spec file")
    return config


def run_report_command(args: argparse.Namespace) -> int:
    from .report import ReportInterrupted, write_report
    from .store import MANIFEST, SurveyStore

    if SurveyStore(args.dir).read_manifest() is None:
        raise bad_value("DIR", str(args.dir), f"a survey directory (with {MANIFEST})")
    try:
        print(write_report(args.dir))
    except ReportInterrupted as exc:
        print(f"delaymap: {exc}", file=sys.stderr)
        return EXIT_INTERRUPTED
    return 0


def run_verify_command(args: argparse.Namespace) -> int:
    from .verify import verify_store

    lines, code = verify_store(args.dir)
    print("\n".join(lines))
    return code


def _num(text: str, name: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise bad_value(name, text, "a number") from None


def _int(text: str, name: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise bad_value(name, text, "an integer") from None
