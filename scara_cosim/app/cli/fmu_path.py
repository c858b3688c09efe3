"""The ``fmu-path`` command: print where the FMU the other commands simulate is."""

from __future__ import annotations

import argparse

from scara_cosim.fmi.build import FMU_FILES

# register and handle are reached through program.COMMANDS, not through a face: every
# command module has the two, and they are no name a user imports.
__all__: list[str] = []


def register(sub) -> None:
    """Add ``fmu-path`` to the sub-command set ``sub``."""
    fmu = sub.add_parser(
        "fmu-path", help="print where the FMU in use is",
        description="Print the path of the FMU the other commands simulate: $SCARA_COSIM_FMU "
                    "when set, else the FMU installed with the package, or in a checkout "
                    "build/'s (built first when missing or stale).")
    fmu.add_argument("--fmi", type=int, choices=tuple(FMU_FILES), default=2,
                     help="FMI version of the default FMU (default 2)")
    fmu.set_defaults(func=handle)


def handle(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Print the FMU's path: main resolved it, of the version ``--fmi`` asks for."""
    print(args.fmu)
    return 0
