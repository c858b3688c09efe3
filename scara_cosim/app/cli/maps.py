"""The ``--map`` flag of the commands that take a controller FMU: its variables' names and units in the interface's terms."""

from __future__ import annotations

import argparse

from scara_cosim.control import is_fmu_path
from scara_cosim.fmi.map_forms import as_variable_map
from scara_cosim.fmi.variable_map import VariableMap, VariableMapError

# The command modules import these from here; they are no part of a face.
__all__: list[str] = []

_GRAMMAR_HELP = ("entries FMU_INPUT=[FACTOR*]INTERFACE_INPUT[+OFFSET] and "
                 "TORQUE=[FACTOR*]FMU_OUTPUT[+OFFSET], comma-separated (theta1=57.29577951308232*q1,"
                 "tau1=-1*Out1), or an SSP system (.ssd, .ssp) that wires the FMU to the plant "
                 "(docs/controller-fmus.md#names-and-units)")


def add_map_flag(p: argparse.ArgumentParser, keyed: bool) -> None:
    """``--map`` of ``run`` (the one controller's map) or, ``keyed``, of the study commands
    (``[path.fmu:]MAP``, the key needed when several controller FMUs are compared)."""
    p.add_argument("--map", action="append", default=[], metavar="[FMU:]MAP" if keyed else "MAP",
                   help=("a controller FMU's variable map: " if not keyed else
                         "a controller FMU's variable map, after its path and a colon when "
                         "--controllers has several FMUs: ") + _GRAMMAR_HELP + " (repeatable)")


def _joined(parser: argparse.ArgumentParser, texts: list[str], flag: str) -> object:
    """Several ``--map`` texts of one FMU as one map; a file stands alone."""
    files = [t for t in texts if "=" not in t]
    if files and len(texts) > 1:
        parser.error(f"{flag} {files[0]!r} is a file; give it alone, not with {texts}")
    return files[0] if files else ",".join(texts)


def _parsed(parser: argparse.ArgumentParser, value: object, flag: str) -> VariableMap | None:
    try:
        return as_variable_map(value, flag)
    except VariableMapError as exc:
        parser.error(str(exc))


def run_map(parser: argparse.ArgumentParser, args: argparse.Namespace) -> VariableMap | None:
    """``run --map``: the map of ``--controller``, parsed, or exit 2."""
    if not args.map:
        return None
    if not is_fmu_path(args.controller):
        parser.error(f"--map is for a controller FMU; --controller {args.controller!r} is a law, "
                     "whose names are the interface's")
    return _parsed(parser, _joined(parser, args.map, "--map"), "--map")


def _split(text: str) -> tuple[str | None, str]:
    """``path.fmu:MAP`` as (path.fmu, MAP); a text without an FMU's path as (None, text)."""
    at = text.lower().find(".fmu:")
    return (None, text) if at < 0 else (text[:at + 4], text[at + 5:])


def study_maps(parser: argparse.ArgumentParser, args: argparse.Namespace,
               keys: list[str]) -> dict[str, VariableMap]:
    """The study commands' ``--map``: controller FMU key to its map, or exit 2."""
    fmus = [k for k in keys if is_fmu_path(k)]
    texts: dict[str, list[str]] = {}
    for given in args.map:
        key, text = _split(given)
        if key is None:
            if len(fmus) != 1:
                parser.error(f"--map {given!r} names no controller FMU, and --controllers has "
                             f"{len(fmus)} ({fmus}): write --map path.fmu:{given}")
            key = fmus[0]
        if key not in fmus:
            parser.error(f"--map {given!r}: {key!r} is not a controller FMU of --controllers "
                         f"{fmus}")
        texts.setdefault(key, []).append(text)
    return {k: _parsed(parser, _joined(parser, v, f"--map {k}:"), f"--map {k}:")
            for k, v in texts.items()}
