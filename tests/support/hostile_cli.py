"""Hostile argument vectors for every sub-command, built from the CLI's own parser, and one case's verdict.

Shared by tests/test_cli_hostile.py (some hundreds of cases) and
benchmarks/bench_cli_hostile.py (thousands). A case is an argument vector whose flags are
the parser's own (walked from ``build_parser()``), each given a hostile value: NaN, inf,
-1, 0, 1e308, empty, a folder, a missing or unwritable path, a file that is not what the
flag wants. It runs ``main(argv)`` with the work each command starts (a study, a sweep,
an export, a long run) replaced by :class:`Reached`, so that a case that passes every
check ends at once (exit 0) instead of running for minutes; a run of at most
:data:`REAL_STEPS` steps in the Python loop runs for real, results written.

Run as ``python -m support.hostile_cli ARG...`` (from tests/), it is one case in a
process of its own: the real exit path, the same guards.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

from hypothesis import strategies as st

ROOT = Path(__file__).resolve().parents[2]
#: The longest run a case makes for real (the Python loop does some 1e5 steps a second).
REAL_STEPS = 20_000
#: Exit codes a command may end with: done, failed, usage, interrupted.
EXIT_CODES = (0, 1, 2, 130)
NUMBERS = ("nan", "inf", "-inf", "-1", "0", "1e308", "-1e308", "1e-308", "1e-12", "0.001",
           "0.01", "0.5", "3", "1e7", "2.5e9", "0x10", "1_000")
TEXTS = ("", " ", "-", "x", "pd", "=", "kp=nan", "kp=1e308", "pd:kp=inf", ",", "a:b:c=1",
         "kp=1,2,3", "é", "x" * 300, "pd,pd", "pd,", "tcp://127.0.0.1:1", "FP=nan",
         "t_perturb=1e9", "fc1=-1", "nobody.fmu", "os:system")


_UNSET = object()


#: Flags whose value names a file or folder (besides those of type Path).
_NAMES_A_FILE = ("spec", "controller", "controllers", "key", "scheduler")


class Reached(BaseException):
    """A command passed its checks and was about to start its work (a BaseException:
    no handler of the CLI catches it)."""


@dataclass
class Places:
    """The files and folders hostile values name, made once in ``root``."""

    root: Path

    def __post_init__(self) -> None:
        r = self.root
        (r / "folder").mkdir(exist_ok=True)
        (r / "plain").write_text("a plain file\n")
        (r / "notes.fmu").write_text("not an FMU\n")
        (r / "junk.toml").write_text("name = [\n")
        (r / "list.json").write_text("[1, 2]\n")
        (r / "junk.json").write_text("{\"a\": \n")
        (r / "tuned").mkdir(exist_ok=True)
        (r / "tuned" / "tune.json").write_text("[]\n")
        for name, target in (("to-null", "/dev/null"), ("dangling", str(r / "gone")),
                             ("loop", str(r / "loop"))):
            if not os.path.lexists(r / name):
                os.symlink(target, r / name)

    def paths(self) -> tuple[str, ...]:
        r = self.root
        return (str(r / "folder"), str(r / "missing" / "deeper" / "x"), str(r / "plain" / "x"),
                str(r / "plain"), str(r / "notes.fmu"), str(r / "junk.toml"),
                str(r / "list.json"), str(r / "junk.json"), str(r / "tuned"),
                str(r / "to-null"), str(r / "dangling"), str(r / "loop"), "/", "/proc/x",
                str(r / "new.json"), str(r / "new.fmu"), str(r / "new.ssp"), ".")


def commands() -> dict[tuple[str, ...], argparse.ArgumentParser]:
    """Every leaf sub-command of ``build_parser()``: its words and its parser."""
    from scara_cosim.app.cli import build_parser

    found: dict[tuple[str, ...], argparse.ArgumentParser] = {}

    def walk(words, parser):
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs:
            found[words] = parser
        for sub in subs:
            for name, child in sub.choices.items():
                walk(words + (name,), child)

    walk((), build_parser())
    return found


def _sensible(action: argparse.Action, places: Places, words) -> str:
    """A value that passes this flag's own check, so that the others are reached."""
    dest = action.dest
    if dest == "out":
        suffix = {"controller": "x.fmu", "ssp": "x.ssp"}.get(words[-1])
        return str(places.root / "outs" / (suffix or "dir"))
    return {"controller": "pd", "controllers": "pd", "key": "pd", "t_end": "0.01",
            "dt": "0.001", "workers": "1", "number": "1", "rows": "pd", "budget": "1",
            "spec": str(ROOT / "scara_cosim" / "studies" / "uncertainty.toml"),
            "gain": "kp=40" if words == ("run",) else "pd:kp=40", "plant": "fc1=1.1",
            "fmi": "2", "tol": "5", "chunk_size": "1"}.get(dest, "1")


def _value(draw, action: argparse.Action, places: Places, words) -> str:
    """Most often a value the flag takes (so that the vector gets past the parser to the
    handlers' checks and the runs), else a hostile one."""
    if draw(st.integers(0, 9)) < 5:
        if action.choices and draw(st.booleans()):
            return draw(st.sampled_from([str(c) for c in action.choices]))
        return _sensible(action, places, words)
    pools = [NUMBERS, TEXTS, places.paths()]
    if action.type is Path or action.dest in _NAMES_A_FILE:
        pools = [TEXTS, places.paths(), places.paths(), places.paths()]
    return draw(st.sampled_from(draw(st.sampled_from(pools))))


@st.composite
def argv_for(draw, places: Places, words: tuple[str, ...], parser) -> list[str]:
    """One hostile argument vector of the sub-command ``words``."""
    positionals = [a for a in parser._actions if not a.option_strings]
    optionals = [a for a in parser._actions if a.option_strings and a.dest != "help"]
    argv = list(words)
    for action in positionals:
        if draw(st.integers(0, 9)):  # now and then left out
            argv.append(_value(draw, action, places, words))
    chosen = [a for a in optionals if a.required and draw(st.integers(0, 9))]
    chosen += draw(st.lists(st.sampled_from(optionals), max_size=4)) if optionals else []
    for action in chosen:
        argv.append(draw(st.sampled_from(action.option_strings)))
        if action.nargs != 0:
            argv.append(_value(draw, action, places, words))
    if not draw(st.integers(0, 49)):
        argv.append(draw(st.sampled_from(["--help", "-h", "--", "--no-such-flag"])))
    return argv


@st.composite
def hostile_case(draw, places: Places) -> tuple[list[str], str | None]:
    """An argument vector of any sub-command, and a ``$SCARA_COSIM_FMU`` (None: unset)."""
    table = commands()
    words = draw(st.sampled_from(sorted(table)))
    env = None
    if not draw(st.integers(0, 19)):
        env = draw(st.sampled_from(places.paths()))
    return draw(argv_for(places, words, table[words])), env


def _reach(*_args, **_kwargs):
    raise Reached


def _bounded_simulate(real):
    def simulate(controller, t_end, dt=0.001, **kwargs):
        if kwargs.get("stepper") == "compiled" or not t_end / dt <= REAL_STEPS:
            raise Reached  # numba's start-up or a long run: its checks passed
        return real(controller, t_end, dt, **{**kwargs, "stepper": "python"})
    return simulate


def _orchestration():
    """The reproduce pipeline's module, or when it is not loaded yet a stand-in of it
    (loading it takes seconds: scipy, python-control), left in sys.modules only for the
    guard's time."""
    import types

    name = "scara_cosim.app.reproduction.phases"
    if name in sys.modules and not getattr(sys.modules[name], "_stand_in", False):
        return sys.modules[name]
    stand_in = types.ModuleType(name)
    stand_in._stand_in = True
    stand_in.PHASES = ("phase",) * 8  # the command claims its folder with their number
    sys.modules[name] = stand_in
    return stand_in


def _drop_stand_in() -> None:
    module = sys.modules.get("scara_cosim.app.reproduction.phases")
    if getattr(module, "_stand_in", False):
        del sys.modules["scara_cosim.app.reproduction.phases"]


@contextlib.contextmanager
def guarded():
    """The CLI with every command's work replaced by :class:`Reached` (short runs real)."""
    import scara_cosim.analysis as analysis
    import scara_cosim.app.export.fmus as export_fmu
    import scara_cosim.app.export.ssp as ssp_archive
    import scara_cosim.engine as engine
    import scara_cosim.sim as sim
    import scara_cosim.study as study
    import scara_cosim.sweep as sweep
    import scara_cosim.tune as tune

    patches = [(study, "run_experiment", _reach), (study, "search_all", _reach),
               (analysis, "run_analysis", _reach), (_orchestration(), "run_reproduction", _reach),
               (sweep, "run_sweep", _reach), (tune, "run_tuning", _reach),
               (export_fmu, "export_controller", _reach), (ssp_archive, "export_ssp", _reach),
               (engine.Engine, "for_batch", staticmethod(_reach)),
               (sim, "simulate", _bounded_simulate(sim.simulate))]
    saved = [(owner, name, owner.__dict__.get(name, _UNSET)) for owner, name, _ in patches]
    for owner, name, value in patches:
        setattr(owner, name, value)
    try:
        yield
    finally:
        for owner, name, value in saved:
            if value is _UNSET:  # a lazy face's name not loaded before: loaded again on use
                delattr(owner, name)
            else:
                setattr(owner, name, value)
        _drop_stand_in()


@dataclass
class Verdict:
    """What one case gave, and whether it keeps the rule (:meth:`problem`)."""

    argv: list[str]
    code: object
    stderr: str
    seconds: float
    crash: str | None = None  # the exception that escaped main, if one did

    def problem(self, time_limit: float = 30.0) -> str | None:
        lines = self.stderr.splitlines()
        if self.crash or "Traceback" in self.stderr:
            return f"traceback: {self.crash or lines[-1]}"
        if self.code not in EXIT_CODES:
            return f"exit code {self.code!r}"
        if len(lines) > 3:
            return f"{len(lines)} lines on stderr: {lines[:4]}"
        if self.seconds > time_limit:
            return f"{self.seconds:.1f} s"
        return None


def run_case(argv: list[str], env: str | None, cwd: Path) -> Verdict:
    """``main(argv)`` in this process, stderr captured, under :func:`guarded`."""
    import traceback

    from scara_cosim.app.cli import main

    err, out = io.StringIO(), io.StringIO()
    old_env, old_cwd = os.environ.get("SCARA_COSIM_FMU"), os.getcwd()
    start = time.perf_counter()
    crash = None
    try:
        os.chdir(cwd)
        _set_env(env)
        with guarded(), contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            try:
                code = main(argv)
            except SystemExit as exc:
                code = 0 if exc.code is None else exc.code
            except Reached:
                code = 0
            except Exception as exc:  # the bug the search looks for
                code, crash = None, "".join(traceback.format_exception_only(exc)).strip()
    finally:
        _set_env(old_env)
        os.chdir(old_cwd)
    return Verdict(argv, code, err.getvalue(), time.perf_counter() - start, crash)


def _set_env(value: str | None) -> None:
    if value is None:
        os.environ.pop("SCARA_COSIM_FMU", None)
    else:
        os.environ["SCARA_COSIM_FMU"] = value


def main_guarded(argv: list[str]) -> int:
    """One case in this process as the shell runs it: exit code from main, 0 for Reached."""
    from scara_cosim.app.cli import main

    with guarded():
        try:
            return main(argv)
        except Reached:
            return 0


if __name__ == "__main__":
    sys.exit(main_guarded(sys.argv[1:]))
