"""Command-line interface ``scara-cosim``: runs, the paper's experiments, FP search, analysis, reproduction, the FMU in use."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from collections.abc import Sequence
from pathlib import Path

from scara_cosim.app.output_folder import (CommandSession, add_folder_flags, answer_ctrl_c_while_loading,
                            finish_phase, one_phase_folder)

answer_ctrl_c_while_loading(__name__)  # before the imports below, a second or so
# Only what the parsers and main() name is imported here; each handler imports what it
# runs, so that one sub-command never pays for another's libraries (Dask, scipy,
# python-control, matplotlib, pandas: tests/test_startup.py checks that `run` and
# `--help` load none of them).
from scara_cosim.analysis import FULL_SIZES, QUICK_SIZES
from scara_cosim.control import CONTROLLERS, ControllerError
from scara_cosim.engine import ClusterLost, EngineError, TaskFailed
from scara_cosim.fmi import FMU_FILES, FmuBuildError, PlantError, fmu_path  # every run loads fmi
from scara_cosim.fmi import COUPLINGS
from scara_cosim.sim import DEFAULT_DIVERGENCE_BOUND, DEFAULT_DT
from scara_cosim.study import (FP_SEARCH_TOL, QUICK_SCALE, TOLERATED_ERROR, experiment,
                               study_labels, study_specs)

from scara_cosim.app.cli.assignments import assignment, controller_keys, gain, keyed_gain
from scara_cosim.app.cli.arguments import (CliParser, add_cluster_flags, add_engine_flags, add_stepper_flag,
                        check_log_memory, fp_tolerance, non_negative, own_usage, positive,
                        positive_list, read_robustness, read_tuned, refuse_uncompiled,
                        writable_dir, writable_file)
from scara_cosim.app.cli.export import add_export_parser, cmd_export
from scara_cosim.app.cli.forensics import add_forensics, cmd_forensics
from scara_cosim.app.cli.sweep import add_sweep_parser, run_sweep_command
from scara_cosim.app.cli.tune import add_tune_parser, run_tune_command

__all__ = ["main", "build_parser"]


def _progress(args: argparse.Namespace, label: str, unit: str = "runs"):
    """The one progress line of every command (plain lines when stderr is no terminal)."""
    from scara_cosim.engine import RunProgress

    return RunProgress(label, quiet=args.quiet, unit=unit, failures=False)


def _plant_values(parser, args) -> tuple[float, float, dict]:
    """FP, t_perturb and the other FMU parameters of ``run --plant``, each checked."""
    if not args.plant:
        return args.fp, args.t_perturb, {}
    from scara_cosim.model import ParameterError, check_parameter

    values = {}
    for name, value in args.plant:
        try:
            values[name] = check_parameter(name, value)
        except ParameterError as exc:
            parser.error(f"--plant {name}={value!r}: {exc}")
    fp, t_perturb = values.pop("FP", args.fp), values.pop("t_perturb", args.t_perturb)
    return fp, t_perturb, values


def _study_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--controllers", type=controller_keys, default=None, metavar="LIST",
                   help=f"comma-separated keys of the study (default all: "
                        f"{', '.join(study_labels())}), import paths "
                        "package.module:ClassName of controllers of your own, or paths of "
                        "controller FMUs (.fmu, docs/controller-fmus.md)")
    p.add_argument("--gain", type=keyed_gain, action="append", default=[],
                   metavar="KEY:NAME=VALUE",
                   help="change one controller's gain, e.g. pd:kp=60, pd:kp=60,30, "
                        "my_laws:JointPID:ki=5 or ctrl.fmu:kp1=60 (a controller FMU's "
                        "parameter) (repeatable); the row is then no longer the paper's")


_QUICK_HELP = f"runs {round(1 / QUICK_SCALE)} times shorter"


def _tolerated_error_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument("--tolerated-error", type=positive("--tolerated-error"),
                   default=TOLERATED_ERROR,
                   help="error norm in m a tolerated run stays below "
                        f"(default {TOLERATED_ERROR:g})")


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    add_engine_flags(p, "; 1 runs everything in this process")
    add_folder_flags(p)


def _add_run(sub) -> None:
    run = sub.add_parser("run", help="one closed-loop run",
                         description="One closed-loop run from rest at q = (0, 0).")
    run.add_argument("--controller", required=True, metavar="NAME",
                     help=f"control law: {', '.join(CONTROLLERS)}, an import path "
                          "package.module:ClassName of a Controller subclass of your own, or "
                          "the path of a controller FMU (.fmu, docs/controller-fmus.md)")
    run.add_argument("--t-end", type=positive("--t-end"), default=experiment(1).t_end,
                     help=f"run length in s (default {experiment(1).t_end:g}, experiment 1)")
    run.add_argument("--dt", type=positive("--dt"), default=DEFAULT_DT,
                     help=f"communication step in s (default {DEFAULT_DT:g})")
    run.add_argument("--fp", type=positive("--fp"), default=1.0,
                     help="inertia perturbation factor on the plant (default 1)")
    run.add_argument("--t-perturb", type=non_negative("--t-perturb"), default=0.0,
                     help="time in s from which --fp acts, at most --t-end (default 0)")
    run.add_argument("--gain", type=gain, action="append", default=[], metavar="NAME=VALUE",
                     help="controller argument, e.g. kp=40 or kp=40,20, or a controller "
                          "FMU's parameter, e.g. kp1=40 (repeatable)")
    run.add_argument("--divergence-bound", type=positive("--divergence-bound"),
                     default=DEFAULT_DIVERGENCE_BOUND,
                     help="tracking-error norm in m counted as divergence (default "
                          f"{DEFAULT_DIVERGENCE_BOUND:g})")
    run.add_argument("--plant", type=assignment("--plant"), action="append", default=[],
                     metavar="NAME=VALUE",
                     help="an FMU parameter of the plant by its FMU name, absolute value, e.g. "
                          "fc1=1.1 (repeatable); the controller keeps the nominal model")
    run.add_argument("--json", type=Path, metavar="FILE", help="write the run result here")
    run.add_argument("--csv", type=Path, metavar="FILE", help="write the signal log here")
    run.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    run.add_argument("--coupling", choices=COUPLINGS, default=None,
                     help="direct: the torque computed at t_k acts from t_k; delayed: from "
                          "t_k+1, as masters that exchange values after each step do "
                          "(default: the controller's own; a controller FMU without direct "
                          "feedthrough is delayed)")
    add_stepper_flag(run)


def _add_experiment(sub) -> None:
    exp = sub.add_parser("experiment", help="experiment 1 or 2 for every controller")
    one, two = experiment(1), experiment(2)
    exp.add_argument("number", type=int, choices=(1, 2), help=f"1: {one.t_end:g} s nominal; "
                     f"2: {two.t_end:g} s, FP from {two.t_perturb:g} s")
    exp.add_argument("--fp", type=positive("--fp"), default=None,
                     help="experiment 2's FP for all controllers (default: the paper's "
                          "value per controller)")
    exp.add_argument("--out", type=Path, required=True, help="output folder")
    exp.add_argument("--quick", action="store_true", help=_QUICK_HELP)
    _study_flags(exp)
    _common(exp)


def _add_robustness(sub) -> None:
    rob = sub.add_parser("robustness", help="largest tolerated FP per controller")
    rob.add_argument("--out", type=Path, required=True, help="output folder")
    rob.add_argument("--tol", type=fp_tolerance("--tol"), default=FP_SEARCH_TOL,
                     help=f"bisection tolerance in FP (default {FP_SEARCH_TOL:g})")
    _tolerated_error_flag(rob)
    rob.add_argument("--quick", action="store_true", help=_QUICK_HELP)
    _study_flags(rob)
    _common(rob)


def _add_analyse(sub) -> None:
    ana = sub.add_parser("analyse", help="sliding surface and linearised closed-loop poles",
                         description="python-control analysis: SMCD surface roots, "
                                     "frozen-time poles along the flower, poles against FP.")
    ana.add_argument("--out", type=Path, required=True, help="output folder")
    quick, full = QUICK_SIZES, FULL_SIZES
    ana.add_argument("--quick", action="store_true",
                     help=f"{quick['n_points']} points, {quick['n_fp']} FP values, tolerance "
                          f"{quick['tol']:g} (instead of {full['n_points']}, {full['n_fp']}, "
                          f"{full['tol']:g})")
    ana.add_argument("--robustness", type=Path, metavar="FILE",
                     help="robustness.json of a time-domain FP search, joined into the table")
    ana.add_argument("--dt", type=positive_list("--dt"), default=(DEFAULT_DT,),
                     metavar="DT[,DT...]",
                     help="sample times of the sampled-loop analysis, s: discrete poles and "
                          "margins at each; the first is the run's, for the margins against "
                          f"FP, the FP limit and the checks by runs (default {DEFAULT_DT:g})")
    _study_flags(ana)
    add_cluster_flags(ana, "; 1 analyses every loop in this process")
    ana.add_argument("--quiet", action="store_true", help="print nothing")
    add_folder_flags(ana)


def _add_reproduce(sub) -> None:
    rep = sub.add_parser(
        "reproduce", help="everything: experiments, FP search, analysis, report",
        description="Experiment 1 and 2, the largest-tolerated-FP search, the probes behind "
                    "each difference from the paper, the linear analysis, and report.md / "
                    "report.html (self-contained) with every figure.")
    rep.add_argument("--out", type=Path, required=True, help="output folder")
    one, two = experiment(1, quick=True), experiment(2, quick=True)
    rep.add_argument("--quick", action="store_true",
                     help=f"{one.t_end:g} s / {two.t_end:g} s runs (perturbation at "
                          f"{two.t_perturb:g} s) and a coarser analysis: the whole pipeline "
                          "in a few minutes")
    rep.add_argument("--tol", type=fp_tolerance("--tol"), default=FP_SEARCH_TOL,
                     help=f"FP search tolerance (default {FP_SEARCH_TOL:g})")
    _tolerated_error_flag(rep)
    _study_flags(rep)
    rep.add_argument("--docs", type=Path, metavar="FILE",
                     help="also write the report's text and tables (no figures) to FILE, "
                          "e.g. docs/results.md")
    rep.add_argument("--tuned", type=Path, metavar="DIR",
                     help="the output folder of a `tune` study: its tune.json adds a fair "
                          "comparison section to the report (no tuning runs here)")
    _common(rep)


def _add_fmu_path(sub) -> None:
    fmu = sub.add_parser(
        "fmu-path", help="print where the FMU in use is",
        description="Print the path of the FMU the other commands simulate: $SCARA_COSIM_FMU "
                    "when set, else the FMU installed with the package, or in a checkout "
                    "build/'s (built first when missing or stale).")
    fmu.add_argument("--fmi", type=int, choices=tuple(FMU_FILES), default=2,
                     help="FMI version of the default FMU (default 2)")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``scara-cosim`` (all sub-commands)."""
    parser = CliParser(
        prog="scara-cosim",
        description="Co-simulate the Bosch SR-800 SCARA FMU with the paper's controllers.")
    sub = parser.add_subparsers(dest="command", required=True)
    for add in (_add_run, _add_experiment, _add_robustness, _add_analyse, _add_reproduce,
                add_sweep_parser, add_tune_parser, add_forensics, _add_fmu_path,
                lambda s: add_export_parser(s, keyed_gain)):
        add(sub)
    own_usage(parser)
    return parser


def _cmd_run(parser, args) -> int:
    from scara_cosim.fmi import Plant
    from scara_cosim.sim import build_controller, simulate, write_json

    if args.t_end < args.dt:
        parser.error(f"--t-end {args.t_end!r} must be >= --dt {args.dt!r}")
    check_log_memory(parser, f"--t-end {args.t_end:g} with --dt {args.dt:g}", args.t_end,
                     args.dt)
    fp, t_perturb, overrides = _plant_values(parser, args)
    if t_perturb > args.t_end:
        parser.error(f"--t-perturb {t_perturb:g} is after --t-end {args.t_end:g}: the "
                     "perturbation must start within the run")
    writable_file(parser, "--json", args.json)
    writable_file(parser, "--csv", args.csv)
    try:
        controller = build_controller(args.controller, dict(args.gain))
    except ValueError as exc:
        parser.error(str(exc))
    refuse_uncompiled(parser, args.stepper, [(args.controller, controller)])
    plant = Plant(args.fmu)
    try:
        res = simulate(controller, args.t_end, args.dt, fp=fp, t_perturb=t_perturb,
                       divergence_bound=args.divergence_bound, plant=plant,
                       overrides=overrides or None, stepper=args.stepper, coupling=args.coupling,
                       progress=_progress(args, f"run {args.controller}", "steps"))
    except ValueError as exc:  # e.g. --stepper compiled with a law numba cannot compile
        parser.error(str(exc))
    finally:
        plant.close()
    res = dataclasses.replace(res, controller=args.controller)  # an import path as given
    data = res.to_dict()
    blank = {"x": None, "y": None}  # no indexes when fewer than two samples were logged
    ise, itse = data.get("ise", blank), data.get("itse", blank)
    print(f"{res.controller}: {res.status}"
          + (f" at t={res.t_fail:.6g} s ({res.reason})" if res.t_fail is not None else "")
          + f"; ISE x={ise['x']} y={ise['y']}; ITSE x={itse['x']} y={itse['y']}"
          + ("" if res.coupling == "direct" else f"; coupling: {res.coupling}"))
    for flag, path, write in (("--json", args.json, lambda p: write_json(p, data)),
                              ("--csv", args.csv, res.log.to_csv)):
        try:
            if path:
                write(path)
        except OSError as exc:  # e.g. no space left; the files written before it stay
            print(f"scara-cosim: {flag} {str(path)!r} could not be written: "
                  f"{exc.strerror or exc}", file=sys.stderr)
            return 1
    # a diverged run is a result (status in the JSON), not a usage error; a controller
    # whose own code failed is a failure
    return _report_errors({f"run {res.controller}": res})


def _cmd_experiment(parser, args) -> int:
    from scara_cosim.sim import write_json
    from scara_cosim.study import results_as_dicts, run_experiment

    from scara_cosim.app.reproduction.outputs import write_experiment_outputs  # matplotlib only when drawing

    out = writable_dir(parser, args.out)
    specs = _study(parser, args)
    folder = one_phase_folder(parser, args, f"experiment {args.number}")
    if folder is None:
        return 0
    results = run_experiment(args.number, specs, fp=args.fp, quick=args.quick,
                             workers=args.workers, scheduler=args.scheduler, fmu=args.fmu,
                             progress=_progress(args, f"experiment {args.number}"),
                             stepper=args.stepper)
    name = "table1.json" if args.number == 1 else "experiment2.json"
    files = write_experiment_outputs(args.number, results, out, args.quick,
                                     {s.key: s.label for s in specs})
    finish_phase(folder, [write_json(out / name, results_as_dicts(results)), *files.values()])
    for n, r in results.items():
        print(f"{n}: {r.status}" + (f" t_fail={r.t_fail:.6g}" if r.t_fail is not None else ""))
    return _report_errors(results)


def _report_failures(what: str, failed: dict[str, str]) -> int:
    """1 and one line on stderr per controller whose ``what`` failed (``failed`` maps its
    key to the rest of the line); else 0. Everything that ended was written."""
    for key, why in failed.items():
        print(f"scara-cosim: the {what} of {key}{why}", file=sys.stderr)
    return 1 if failed else 0


def _report_errors(results) -> int:
    """1 and one line on stderr per run whose controller raised (all were written); else 0."""
    failed = {n: r for n, r in results.items() if r.status == "error"}
    for n, r in failed.items():
        print(f"scara-cosim: {n}: {r.reason} at t={r.t_fail:.6g} s", file=sys.stderr)
    return 1 if failed else 0


def _search(args, controllers):
    from scara_cosim.study import ToleranceCriterion, search_all

    exp = experiment(2, args.quick)
    return search_all(controllers, workers=args.workers, scheduler=args.scheduler,
                      tol=args.tol, fmu=args.fmu,
                      criterion=ToleranceCriterion(args.tolerated_error),
                      t_perturb=exp.t_perturb, t_end=exp.t_end, stepper=args.stepper,
                      progress=_progress(args, "FP search", "searches"))


def _cmd_robustness(parser, args) -> int:
    from scara_cosim.sim import write_json

    out = writable_dir(parser, args.out)
    specs = _study(parser, args)
    folder = one_phase_folder(parser, args, "robustness")
    if folder is None:
        return 0
    searches = _search(args, specs)
    # every search that ended is written, beside an entry for each one that did not
    finish_phase(folder, [write_json(out / "robustness.json",
                                  {n: s.to_dict() for n, s in searches.items()})])
    failed = {}
    for n, s in searches.items():
        if s.status != "ok":
            failed[n] = f" failed: {s.reason}"
            continue
        print(f"{n}: tolerated FP {s.fp_tolerated} (first failing {s.fp_failed}); "
              f"paper {s.paper_fp}")
        # a run ended by the controller's own error (not a divergence) is a failure
        own = next((e.why for e in s.evaluations if e.status == "error"), None)
        if own is not None:
            failed[n] = f": {own}"
    return _report_failures("FP search", failed)


def _study(parser, args):
    changes: dict[str, dict] = {}
    for key, name, value in args.gain:
        changes.setdefault(key, {})[name] = value
    try:
        specs = study_specs(args.controllers, changes)
    except ValueError as exc:
        parser.error(str(exc))
    refuse_uncompiled(parser, getattr(args, "stepper", "auto"), ((s.key, s.build()) for s in specs))
    return specs


def _cmd_analyse(parser, args) -> int:
    from scara_cosim.analysis import engine_mapper, write_analysis
    from scara_cosim.engine import Engine

    t_check = experiment(1, args.quick).t_end  # the check runs' length (docs/cli.md)
    check_log_memory(parser, f"--dt {args.dt[0]:g} (the check runs of {t_check:g} s)", t_check,
                     args.dt[0], args.workers)
    out = writable_dir(parser, args.out)
    rob = read_robustness(parser, args.robustness)
    specs = _study(parser, args)
    folder = one_phase_folder(parser, args, "analyse")
    if folder is None:
        return 0
    with Engine.for_batch(args.workers, args.scheduler) as engine:
        data = write_analysis(out, quick=args.quick, controllers=specs, robustness=rob,
                              fmu=args.fmu, mapper=engine_mapper(engine, args.fmu),
                              dts=args.dt)
    finish_phase(folder, [out / name for name in data["files"].values()])
    if not args.quiet:
        print(f"wrote {', '.join(data['files'].values())}")
        for key, why in data["not_analysed"].items():
            print(f"left out of the linear analysis: {key}: {why}")
    # a loop whose analysis failed costs its own results; the others are written
    failed = {**data["failed"], **data["sampled"]["failed"]}
    return _report_failures("analysis", {k: f" failed: {w}" for k, w in failed.items()})


def _cmd_reproduce(parser, args) -> int:
    from scara_cosim.study import ToleranceCriterion

    from scara_cosim.app.reproduction.phases import PHASES, run_reproduction

    out = writable_dir(parser, args.out)
    writable_file(parser, "--docs", args.docs)
    specs = _study(parser, args)
    tuned = read_tuned(parser, args.tuned)
    folder = one_phase_folder(parser, args, "reproduce", phases=len(PHASES))
    if folder is None:
        return 0
    rep = run_reproduction(out, folder=folder, quick=args.quick, workers=args.workers,
                           scheduler=args.scheduler, specs=specs, tol=args.tol,
                           criterion=ToleranceCriterion(args.tolerated_error), fmu=args.fmu,
                           progress=lambda label, unit="runs": _progress(args, label, unit),
                           quiet=args.quiet, docs=args.docs, stepper=args.stepper, tuned=tuned)
    # the report is written with every phase that ended; a search that did not is a failure
    return _report_failures("FP search",
                            {k: f" failed: {w}" for k, w in rep.failed_searches.items()})


def _cmd_forensics(parser, args) -> int:
    args.out = writable_dir(parser, args.out)
    folder = one_phase_folder(parser, args, "forensics")
    if folder is None:
        return 0
    code, files = cmd_forensics(parser, args,
                                lambda label, unit="runs": _progress(args, label, unit))
    finish_phase(folder, files)
    return code


def _cmd_fmu_path(parser, args) -> int:
    print(args.fmu)  # main resolved it, of the version --fmi asks for
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit code (2 for bad arguments, 1 for a plant that fails
    outside a run's own steps, e.g. at initialisation; 0 also for a diverged run)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    with CommandSession(standalone=argv is None) as session:
        # the FMU resolved (built if needed) once, not per worker; fmu-path may ask FMI 3.0
        try:
            args.fmu = str(fmu_path(fmi_version=getattr(args, "fmi", 2)))
        except FmuBuildError as exc:
            print(f"scara-cosim: {exc}", file=sys.stderr)
            return 2
        return _dispatch(parser, args)
    return session.code  # Ctrl-C: its one line is written


def _dispatch(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """The sub-command's handler, its known failures each one line."""
    handlers = {"run": _cmd_run, "experiment": _cmd_experiment, "robustness": _cmd_robustness,
                "analyse": _cmd_analyse, "reproduce": _cmd_reproduce, "sweep": run_sweep_command,
                "tune": run_tune_command, "forensics": _cmd_forensics, "fmu-path": _cmd_fmu_path,
                "export": cmd_export}
    try:
        return handlers[args.command](args.usage_parser, args)
    except ControllerError as exc:
        # Names are checked before any run starts; this is a worker process that could not
        # import a controller the parent could.
        parser.exit(2, f"{parser.prog}: error: {exc}\n")
    except (TaskFailed, ClusterLost) as exc:  # a task failed for good, or the cluster did
        print(f"scara-cosim: {exc}", file=sys.stderr)
        return 1
    except EngineError as exc:  # no cluster at --scheduler
        print(f"scara-cosim: {exc}", file=sys.stderr)
        return 2
    except PlantError as exc:  # e.g. an FP at which M is not positive definite at t = 0
        print(f"scara-cosim: the plant failed: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:  # a result file that could not be written (no space left, ...)
        print(f"scara-cosim: {exc.filename or 'a file'}: {exc.strerror or exc}",
              file=sys.stderr)
        return 1

