"""The ``export`` sub-command: a study controller as an FMU, or the whole loop as an SSP archive."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from scara_cosim.sim import DEFAULT_DT
from scara_cosim.study import experiment

from scara_cosim.app.cli.arguments import non_negative, positive, writable_file
from scara_cosim.app.cli.assignments import keyed_gain

# register and handle are reached through program.COMMANDS, not through a face: every
# command module has the two, and they are no name a user imports.
__all__: list[str] = []


def _key_gains(parser, key: str, gains) -> dict:
    """The ``--gain KEY:NAME=VALUE`` changes of ``key``; a gain of another key is an error."""
    changes = {}
    for gain_key, name, value in gains:
        if gain_key != key:
            parser.error(f"--gain {gain_key}:{name}: {gain_key!r} is not the exported "
                         f"controller {key!r}")
        changes[name] = value
    return changes


def _spec(parser, key: str, gains):
    from scara_cosim.app.export.fmus import controller_spec  # pythonfmu loads with the exporter only

    try:
        return controller_spec(key, _key_gains(parser, key, gains))
    except ValueError as exc:  # an unknown key, or a gain the controller does not take
        parser.error(f"controller {key!r}: {exc}")


def register(sub) -> None:
    """Add ``export controller`` and ``export ssp`` (docs/export.md) to ``sub``."""
    export = sub.add_parser("export", help="write a controller FMU or the loop as an SSP",
                            description="Export a study controller as an FMI 2.0 "
                                        "co-simulation FMU (pythonfmu), or the closed loop "
                                        "as an SSP 1.0 archive (docs/export.md).")
    what = export.add_subparsers(dest="export_what", required=True)
    fmu = what.add_parser("controller", help="a study controller as an FMU")
    fmu.add_argument("key", metavar="KEY", help="a study key (pd, smcd, smcd-designed, ...) "
                     "or an import path package.module:ClassName")
    fmu.add_argument("--out", type=Path, required=True, metavar="FILE.fmu")
    ssp = what.add_parser("ssp", help="plant, controller and reference FMUs as an SSP")
    ssp.add_argument("--controller", required=True, metavar="KEY",
                     help="the study key or import path of the controller")
    ssp.add_argument("--out", type=Path, required=True, metavar="FILE.ssp")
    ssp.add_argument("--fp", type=positive("--fp"), default=1.0,
                     help="the plant's inertia perturbation factor, below the ceiling where "
                          "M stops being positive definite (default 1)")
    ssp.add_argument("--t-perturb", type=non_negative("--t-perturb"), default=0.0,
                     help="time in s from which --fp acts, at most --t-end (default 0)")
    ssp.add_argument("--t-end", type=positive("--t-end"), default=experiment(1).t_end,
                     help=f"the default experiment's stop time in s (default "
                          f"{experiment(1).t_end:g})")
    for p in (fmu, ssp):
        p.add_argument("--gain", type=keyed_gain, action="append", default=[],
                       metavar="KEY:NAME=VALUE",
                       help="change one of the controller's gains, e.g. pd:kp=60 (repeatable)")
    export.set_defaults(func=handle)


def handle(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Write the FMU or the SSP; print its path."""
    if args.export_what == "controller":
        spec = _spec(parser, args.key, args.gain)
        _checked_out(parser, args.out, ".fmu")
        from scara_cosim.app.export.fmus import export_controller

        print(_whole(args.out, lambda path: export_controller(spec, path)))
        return 0
    _check_perturbation(parser, args)
    spec = _spec(parser, args.controller, args.gain)
    _checked_out(parser, args.out, ".ssp")
    from scara_cosim.app.export.ssp import export_ssp

    print(_whole(args.out, lambda path: export_ssp(
        spec, path, Path(args.fmu), fp=args.fp, t_perturb=args.t_perturb, t_end=args.t_end,
        dt=DEFAULT_DT)))
    return 0


def _check_perturbation(parser, args) -> None:
    """Refuse an FP the plant cannot take (the bound tune specs refuse too) or a
    perturbation that starts outside the experiment."""
    from scara_cosim.model import fp_ceiling

    ceiling = fp_ceiling()
    if args.fp >= ceiling:
        parser.error(f"--fp {args.fp:g} must be below {ceiling:.2f}, the ceiling where M "
                     "stops being positive definite (docs/model.md)")
    if args.t_perturb > args.t_end:
        parser.error(f"--t-perturb {args.t_perturb:g} is after --t-end {args.t_end:g}: the "
                     "perturbation must start within the experiment")


def _whole(out: Path, write) -> Path:
    """``write(path)`` to a hidden neighbour of ``out``, then renamed over it: Ctrl-C or a
    failure midway leaves the earlier file or none, never half an archive."""
    partial = out.with_name(f".{out.stem}.partial{out.suffix}")
    try:
        write(partial)
        os.replace(partial, out)
    finally:
        partial.unlink(missing_ok=True)
    return out


def _checked_out(parser, path: Path, suffix: str) -> None:
    if path.suffix != suffix:
        parser.error(f"--out {str(path)!r} must end with {suffix}")
    writable_file(parser, "--out", path)
