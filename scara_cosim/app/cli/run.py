"""The ``run`` command: one closed-loop run, its result printed and written as asked."""

from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
from pathlib import Path

from scara_cosim.app.cli.arguments import (add_stepper_flag, check_log_memory, non_negative, positive,
                                           refuse_uncompiled, writable_file)
from scara_cosim.app.cli.assignments import assignment, gain
from scara_cosim.app.cli.common import progress, report_errors
from scara_cosim.app.cli.log_variables import add_log_variables_flag, check_log_variables
from scara_cosim.app.cli.maps import add_map_flag, run_map
from scara_cosim.app.cli.tables import wrote
from scara_cosim.control import CONTROLLERS
from scara_cosim.fmi.coupling import COUPLINGS
from scara_cosim.sim import DEFAULT_DIVERGENCE_BOUND, DEFAULT_DT
from scara_cosim.study import experiment

# register and handle are reached through program.COMMANDS, not through a face: every
# command module has the two, and they are no name a user imports.
__all__: list[str] = []


def register(sub) -> None:
    """Add ``run`` to the sub-command set ``sub``."""
    run = sub.add_parser("run", help="one closed-loop run",
                         description="One closed-loop run from rest at q = (0, 0).")
    run.add_argument("--controller", required=True, metavar="NAME",
                     help=f"control law: {', '.join(CONTROLLERS)}, an import path "
                          "package.module:ClassName of a Controller subclass of your own, "
                          "the path of a controller FMU (.fmu, docs/controller-fmus.md), or an "
                          "SSP system (.ssp) whose controller FMU is wired to the plant")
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
                          "FMU's parameter, e.g. kp1=40, mode=1, use_kv=false or law=P "
                          "(repeatable)")
    add_map_flag(run, keyed=False)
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
    run.add_argument("--plot", type=Path, metavar="FILE.png",
                     help="draw the joint angles, joint errors and torques here (PNG)")
    run.add_argument("--quiet", action="store_true", help="no progress line on stderr")
    run.add_argument("--coupling", choices=COUPLINGS, default=None,
                     help="direct: the torque computed at t_k acts from t_k; delayed: from "
                          "t_k+1, as masters that exchange values after each step do "
                          "(default: the controller's own; a controller FMU without direct "
                          "feedthrough is delayed)")
    add_stepper_flag(run)
    add_log_variables_flag(run)
    run.set_defaults(func=handle)


def _plant_values(parser, args) -> tuple[float, float, dict]:
    """FP, t_perturb and the other FMU parameters of ``run --plant``, each checked."""
    if not args.plant:
        return args.fp, args.t_perturb, {}
    from scara_cosim.model import ParameterError
    from scara_cosim.model.parameters import check_parameter

    values = {}
    for name, value in args.plant:
        try:
            values[name] = check_parameter(name, value)
        except ParameterError as exc:
            parser.error(f"--plant {name}={value!r}: {exc}")
    fp, t_perturb = values.pop("FP", args.fp), values.pop("t_perturb", args.t_perturb)
    return fp, t_perturb, values


def handle(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Check the arguments, run, print the one line of the result, write its files."""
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
    if args.plot is not None and args.plot.suffix.lower() != ".png":
        parser.error(f"--plot {str(args.plot)!r}: the figure is written as .png")
    writable_file(parser, "--plot", args.plot)
    with tempfile.TemporaryDirectory(prefix="scara-cosim-ssp-") as scratch:
        return _run(parser, args, _controller(parser, args, Path(scratch)), fp, t_perturb,
                    overrides)


def _controller(parser: argparse.ArgumentParser, args: argparse.Namespace, scratch: Path):
    """The run's controller, or exit 2; for an SSP system (``--controller system.ssp``),
    its controller FMU (unpacked into ``scratch``) under the map its connections make."""
    from scara_cosim.sim.fmu_controller import FmuController, controller_for_run

    if args.controller.lower().endswith(".ssp"):
        from scara_cosim.fmi.ssp_map import extract_ssp_controller, read_ssp_map

        if args.map:
            parser.error(f"--map with --controller {args.controller!r}: the system's "
                         "connections are the controller FMU's map")
        try:
            return FmuController(extract_ssp_controller(args.controller, scratch),
                                 dict(args.gain), name=args.controller,
                                 variable_map=read_ssp_map(args.controller),
                                 log_variables=args.log_variables)
        except ValueError as exc:
            parser.error(str(exc))
    variable_map = run_map(parser, args)
    check_log_variables(parser, args.log_variables, [args.controller])
    try:
        return controller_for_run(args.controller, dict(args.gain), variable_map=variable_map,
                                  log_variables=args.log_variables)
    except ValueError as exc:
        parser.error(str(exc))


def _run(parser: argparse.ArgumentParser, args: argparse.Namespace, controller, fp: float,
         t_perturb: float, overrides: dict) -> int:
    """Simulate ``controller`` as the flags say, print the result, write its files."""
    from scara_cosim.fmi import Plant
    from scara_cosim.sim import simulate

    refuse_uncompiled(parser, args.stepper, [(args.controller, controller)])
    plant = Plant(args.fmu)
    try:
        res = simulate(controller, args.t_end, args.dt, fp=fp, t_perturb=t_perturb,
                       divergence_bound=args.divergence_bound, plant=plant,
                       overrides=overrides or None, stepper=args.stepper, coupling=args.coupling,
                       progress=progress(args, f"run {args.controller}", "steps"))
    except ValueError as exc:  # e.g. --stepper compiled with a law numba cannot compile
        parser.error(str(exc))
    finally:
        plant.close()
    res = dataclasses.replace(res, controller=args.controller)  # an import path as given
    from scara_cosim.sim.result_file import gains_record

    data = {**res.to_dict(), "gains": gains_record(controller), "plant": dict(overrides)}
    _print_result(res, data)
    return _write_files(args, res, data) or report_errors({f"run {res.controller}": res},
                                                          args.debug)


def _print_result(res, data: dict) -> None:
    """The run's status line, then its indexes as a table (docs/cli.md#run)."""
    from scara_cosim.app.cli.tables import figure, print_table

    print(f"{res.controller}: {res.status}"
          + (f" at t={res.t_fail:.6g} s ({res.reason})" if res.t_fail is not None else "")
          + ("" if res.coupling == "direct" else f"; coupling: {res.coupling}"))
    blank = {"x": None, "y": None}  # no indexes when fewer than two samples were logged
    rows = [(name, figure(data.get(key, blank)["x"], scale=scale),
             figure(data.get(key, blank)["y"], scale=scale), unit)
            for name, key, scale, unit in (("ISE", "ise", 1.0, "m^2 s"),
                                           ("ITSE", "itse", 1.0, "m^2 s^2"),
                                           ("peak error", "peak", 1e3, "mm"),
                                           ("RMS error", "rms", 1e3, "mm"))]
    print_table(("index", "x", "y", "unit"), rows)


def _write_files(args, res, data: dict) -> int:
    """0 when --json, --csv and --plot (those asked for) are written, else 1 and one line.

    A diverged run is a result (status in the JSON), not a usage error; a controller whose
    own code failed is a failure, reported by the caller after the files are written.
    """
    from scara_cosim.sim.result_file import write_json

    for flag, path, write in (("--json", args.json, lambda p: write_json(p, data)),
                              ("--csv", args.csv, res.log.to_csv),
                              ("--plot", args.plot, lambda p: _plot(p, res))):
        try:
            if path:
                write(path)
        except OSError as exc:  # e.g. no space left; the files written before it stay
            print(f"scara-cosim: {flag} {str(path)!r} could not be written: "
                  f"{exc.strerror or exc}", file=sys.stderr)
            return 1
    wrote([args.json, args.csv])
    return 0


def _plot(path: Path, res) -> None:
    """``run --plot``: the run's figure (matplotlib loaded only when asked for)."""
    from scara_cosim.report.run_plot import plot_run

    plot_run(res.log, path, f"{res.controller}: {res.status}, FP = {res.fp:g}")
