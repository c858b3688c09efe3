"""Runs controller FMUs briefly through the compiled loop in one process (for valgrind): `python compiled_controller_runs.py T_END FMU...`."""

import sys


def main(argv: list[str]) -> int:
    """One compiled run of ``T_END`` s per FMU; prints ``<fmu> <status> <loop>`` each."""
    from scara_cosim.sim import FmuController, simulate

    t_end, paths = float(argv[0]), argv[1:]
    for path in paths:
        result = simulate(FmuController(path), t_end, stepper="compiled")
        print(path, result.status, result.stepper, flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
