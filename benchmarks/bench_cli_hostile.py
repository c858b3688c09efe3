"""Benchmark: thousands of hostile argument vectors for every sub-command; prints the cases tried and the tracebacks found.

Two passes over the parser's own flags (tests/support/hostile_cli.py):

1. every flag and positional of every sub-command alone, with each hostile value, the
   other required arguments sensible (a deterministic grid);
2. Hypothesis' random vectors of several flags at once, and now and then a hostile
   ``$SCARA_COSIM_FMU`` (``--cases``, default 5,000).

Each case is ``main(argv)`` in this process, the commands' long work replaced as in the
suite. A problem is a traceback, an exit code other than 0, 1, 2 or 130, more than three
lines on stderr or a case longer than 30 s; each distinct one is printed with a vector
that shows it. The tests' version (tests/test_cli_hostile.py) tries some hundreds.

    PYTHONPATH=$PWD .venv/bin/python benchmarks/bench_cli_hostile.py [--cases 5000] [--seed 1]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import seed as hypothesis_seed  # noqa: E402

from support import hostile_cli as hostile  # noqa: E402  (the cases live with the tests)


class Tally:
    """Cases tried, tracebacks and other problems, one example vector per distinct one."""

    def __init__(self) -> None:
        self.cases = self.tracebacks = self.problems = 0
        self.codes: dict[object, int] = {}
        self.examples: dict[tuple, tuple[list[str], str | None]] = {}

    def add(self, verdict: hostile.Verdict, env: str | None) -> None:
        self.cases += 1
        self.codes[verdict.code] = self.codes.get(verdict.code, 0) + 1
        problem = verdict.problem()
        if problem is None:
            return
        self.problems += 1
        self.tracebacks += problem.startswith("traceback")
        words = tuple(a for a in verdict.argv[:2] if not a.startswith("-"))
        self.examples.setdefault((words, problem[:160]), (verdict.argv, env))


def _grid(places: hostile.Places, tally: Tally) -> None:
    """Each flag and positional alone, with every hostile value."""
    for words, parser in sorted(hostile.commands().items()):
        positionals = [a for a in parser._actions if not a.option_strings]
        optionals = [a for a in parser._actions if a.option_strings and a.dest != "help"]
        base = list(words) + [hostile._sensible(a, places, words) for a in positionals]
        for action in optionals:
            if action.required:
                base += [action.option_strings[0], hostile._sensible(action, places, words)]
        targets = positionals + [a for a in optionals if a.nargs != 0]
        for action in targets:
            for value in hostile.NUMBERS + hostile.TEXTS + places.paths():
                if action in positionals:
                    argv = list(base)
                    argv[len(words) + positionals.index(action)] = value
                else:
                    argv = base + [action.option_strings[0], value]
                tally.add(hostile.run_case(argv, None, places.root), None)
    for env in places.paths():
        argv = ["run", "--controller", "pd", "--t-end", "0.01", "--quiet"]
        tally.add(hostile.run_case(argv, env, places.root), env)


def _random(places: hostile.Places, tally: Tally, cases: int, seed: int) -> None:
    @hypothesis_seed(seed)
    @settings(max_examples=cases, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(hostile.hostile_case(places))
    def case(drawn):
        argv, env = drawn
        tally.add(hostile.run_case(argv, env, places.root), env)

    case()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=5000, help="random vectors (default 5000)")
    parser.add_argument("--seed", type=int, default=1, help="Hypothesis' seed (default 1)")
    parser.add_argument("--no-grid", action="store_true", help="skip the single-flag grid")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory(prefix="hostile-") as folder:
        places = hostile.Places(Path(folder))
        for label, run in ((("grid", None) if args.no_grid else ("grid", _grid)),
                           ("random", lambda p, t: _random(p, t, args.cases, args.seed))):
            if run is None:
                continue
            tally, start = Tally(), time.perf_counter()
            run(places, tally)
            codes = ", ".join(f"{c}: {n}" for c, n in sorted(tally.codes.items(), key=str))
            print(f"{label}: {tally.cases} cases in {time.perf_counter() - start:.1f} s; "
                  f"{tally.tracebacks} tracebacks, {tally.problems} problems in all; "
                  f"exit codes {codes}")
            for (words, problem), (argv, env) in tally.examples.items():
                print(f"  {' '.join(words)}: {problem}\n    argv {argv}"
                      + (f"\n    SCARA_COSIM_FMU={env}" if env else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
