"""Command ``python -m scara_cosim.build_fmu``: build both FMUs (FMI 2.0 and 3.0) into build/."""

from __future__ import annotations

import argparse
import sys

from .fmu import FMU_FILES, FmuBuildError, build_fmu


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--build-dir", default=None, help="CMake build folder (default build/)")
    parser.add_argument("--quiet", action="store_true", help="print only the FMU paths")
    args = parser.parse_args(argv)
    try:
        path = build_fmu(args.build_dir, quiet=args.quiet)
    except FmuBuildError as exc:
        print(f"scara-cosim: {exc}", file=sys.stderr)
        return 1
    print(path)
    print(path.with_name(FMU_FILES[3]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
