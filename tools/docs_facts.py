"""What the docs' prose states that the code knows: numbers and key lists checked, tables generated.

A *fact* is a phrase of the docs (a regular expression whose groups hold the values) and
the text the code gives for those groups now; every occurrence on every page must say it
(a page that words it otherwise is not held to it: the docs may be rewritten freely). A
*region* is a block between ``<!-- begin NAME -->`` and ``<!-- end NAME -->`` that the code
writes whole. ``python tools/docs_facts.py --write`` rewrites the regions and
docs/results.md (from the run stored in docs/results.json); tests/test_docs_facts.py fails
while a fact is wrong or a region is stale.
"""

from __future__ import annotations

import argparse
import dataclasses
import importlib
import inspect
import re
import subprocess
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script from anywhere
    sys.path.insert(0, str(ROOT))

__all__ = ["Fact", "FACTS", "REGIONS", "pages", "check_facts", "check_regions", "write_regions",
           "write_results_page", "main"]

_NUMBER_WORDS = {2: "two", 3: "three", 4: "four", 5: "five", 6: "six", 7: "seven", 8: "eight",
                 10: "ten"}


@dataclasses.dataclass(frozen=True)
class Fact:
    """A phrase of the docs and what the code says its groups hold."""

    name: str
    pattern: str
    expected: Callable[[], tuple[str, ...]]


def _start_gap() -> tuple[str, ...]:
    import numpy as np

    from scara_cosim.model import FlowerTrajectory, forward_kinematics, nominal_parameters

    start = forward_kinematics(np.zeros(2), nominal_parameters())
    first = FlowerTrajectory().task_space(np.zeros(1))[0][0]
    return (f"{float(np.hypot(*(np.ravel(start) - first))):.3f}",)


def _keys(quoted: bool, keys: Sequence[str], last: str = ", ") -> str:
    items = [f"`{k}`" if quoted else k for k in keys]
    return ", ".join(items[:-1]) + last + items[-1] if len(items) > 1 else "".join(items)


def _study_keys() -> list[str]:
    from scara_cosim.study import study_specs

    return [s.key for s in study_specs()]


def _variants() -> list[str]:
    from scara_cosim.study import study_specs

    return [s.key for s in study_specs() if not s.paper]


def _registry() -> list[str]:
    from scara_cosim.control import CONTROLLERS

    return list(CONTROLLERS)


def _uncertainty():
    from scara_cosim.sweep import STUDIES_DIR, load_spec

    return load_spec(STUDIES_DIR / "uncertainty.toml")


def _default(func: Callable, name: str) -> object:
    return inspect.signature(func).parameters[name].default


def _g(value: float) -> str:
    return f"{value:g}"


def _code(face: str, name: str, show: Callable[[object], str] = _g) -> Callable[[], tuple]:
    """The fact ``module.name`` holds, written as the docs write it (``show``)."""
    return lambda: (show(getattr(importlib.import_module(face), name)),)


def _default_of(face: str, func: str, parameter: str) -> Callable[[], tuple]:
    """The fact a default argument holds: ``parameter`` of ``face.func``."""
    return lambda: (_g(_default(getattr(importlib.import_module(face), func), parameter)),)


def _exp(number: int, field: str) -> str:
    from scara_cosim.study import EXPERIMENTS

    return _g(getattr(EXPERIMENTS[number], field))


def _spread() -> tuple[str, ...]:
    ranges = {(dict(u.params)["low"], dict(u.params)["high"]) for u in _uncertainty().uncertain
              if u.distribution == "uniform"}
    (low, high), = ranges  # one spread for every coefficient, or the sentence is wrong
    assert abs((1 - low) - (high - 1)) < 1e-12, (low, high)
    return (_g(round((high - 1) * 100, 9)),)


def _success_cm() -> tuple[str, ...]:
    return (_g(round(_uncertainty().max_error * 100, 9)),)


FACTS: tuple[Fact, ...] = (
    Fact("the start pose's distance from the flower",
         r"(\d+\.\d+) m from the flower's first\s+point", _start_gap),
    Fact("experiment 1's length", r"Experiment 1 is (\d+) s", lambda: (_exp(1, "t_end"),)),
    Fact("experiment 2's length", r"Experiment 2 is (\d+) s", lambda: (_exp(2, "t_end"),)),
    Fact("experiment 2's perturbation", r"FP acting on\s+the plant from (\d+) s",
         lambda: (_exp(2, "t_perturb"),)),
    Fact("both lengths",
         r"experiments are (\d+) s and (\d+) s long|the paper's (\d+) s / (\d+) s",
         lambda: (_exp(1, "t_end"), _exp(2, "t_end"))),
    Fact("the quick runs' factor", r"shortens (?:the runs|both) (\w+)fold",
         _code("scara_cosim.study.experiments", "QUICK_SCALE", lambda v: _NUMBER_WORDS[round(1 / v)])),
    Fact("the progress line's interval", r"a plain line every (\d+) s",
         _default_of("scara_cosim.engine", "RunProgress", "interval")),
    Fact("the CSV logs' thinning", r"`DIR/experiment<N>_<controller>.csv` \(every (\d+)th",
         _default_of("scara_cosim.study.experiments", "write_logs", "every")),
    Fact("the tolerated error", r"tolerated[_-]error`? \(default ([\d.]+) m\)",
         _code("scara_cosim.study.experiments", "TOLERATED_ERROR")),
    Fact("the FP search's tolerance", r"narrower than `--tol`\s+\(default ([\d.]+)\)",
         _code("scara_cosim.study.robustness", "FP_SEARCH_TOL")),
    Fact("the reference's columns", r"the (\d+) (?:columns of `COLUMNS`|reference columns)",
         _code("scara_cosim.model", "COLUMNS", lambda v: str(len(v)))),
    Fact("the default linearisation points", r"Without `points` it\s+uses (\d+) points",
         _default_of("analysis", "linearisation_points", "n")),
    Fact("the compiled loop's threshold", r"repay loading numba \(([\d,]+) steps",
         _code("scara_cosim.sim.steppers", "AUTO_COMPILED_STEPS", lambda v: f"{v:,}")),
    Fact("the uncertainty study's spread", r"coefficients\s+uncertain by \+-(\d+) %", _spread),
    Fact("the uncertainty study's success", r"probability of tracking\s+within (\d+) cm",
         _success_cm),
)


def _controller_table() -> str:
    from scara_cosim.control import CONTROLLERS

    rows = ["| name | class | arguments (defaults: see [the model page](model.md)) |",
            "|---|---|---|"]
    for name, cls in CONTROLLERS.items():
        args = ", ".join(f"`{p}`" for p in inspect.signature(cls).parameters)
        rows.append(f"| `{name}` | `{cls.__name__}` | {args} |")
    return "\n".join(rows)


def _variable_table() -> str:
    """docs/fmu.md's table of the FMU's variables, as fmu_src/generate_sources.py writes it."""
    done = subprocess.run([sys.executable, str(ROOT / "fmu_src" / "generate_sources.py"),
                           str(ROOT / "scara_cosim" / "plant_variables.toml"), str(ROOT / "build"),
                           "--markdown"], capture_output=True, text=True, check=True)
    return done.stdout


def _controller_interface_table() -> str:
    """docs/controller-fmus.md's table of the variables a controller FMU exchanges."""
    from scara_cosim.model import plant_variables
    from scara_cosim.model.controller_interface import (CONTROLLER_OUTPUT_NAMES, MEASURED_NAMES,
                                                        REFERENCE_NAMES)

    about = {v.name: v.description for v in plant_variables()}
    rows = ["| variable | causality | what it is | a Python controller's |", "|---|---|---|---|"]
    for i, name in enumerate(MEASURED_NAMES):
        noise = " (with a sweep's sensor noise)" if i < 4 else ""
        rows.append(f"| `{name}` | input | {about[name].split(' (')[0]}{noise} | `y[{i}]` |")
    for i, name in enumerate(REFERENCE_NAMES):
        rows.append(f"| `{name}` | input | the reference's column `{name}` | `r[{i}]` |")
    for name in CONTROLLER_OUTPUT_NAMES:
        rows.append(f"| `{name}` | output | {about[name]} | its `torque()` |")
    return "\n".join(rows)


#: Region name -> (the pages that hold it, the text the code writes there). A region on
#: lines of its own is a block (a table); one inside a sentence is a list of keys.
REGIONS: dict[str, tuple[tuple[str, ...], Callable[[], str]]] = {
    "controllers": (("docs/api.md",), _controller_table),
    "variables": (("docs/fmu.md",), _variable_table),
    "controller-interface": (("docs/controller-fmus.md",), _controller_interface_table),
    "registry-names": (("docs/cli.md",), lambda: _keys(True, _registry())),
    "study-keys": (("docs/result-files.md",), lambda: _keys(True, _study_keys())),
    "study-variants": (("docs/api.md", "docs/cli.md", "docs/quickstart.md"),
                       lambda: _keys(True, _variants(), " and ")),
}

_REGION = re.compile(r"<!-- begin (\S+) -->(.*?)<!-- end \1 -->", re.S)


def _filled(content: str, text: str) -> str:
    """``text`` laid out as the region was: on lines of its own, or inline."""
    return f"\n{text.strip()}\n" if content.startswith("\n") else text.strip()


def pages(root: Path = ROOT) -> dict[str, str]:
    """Every docs page and the README, by name relative to ``root``."""
    files = sorted((root / "docs").glob("*.md")) + [root / "README.md"]
    return {str(p.relative_to(root)): p.read_text(encoding="utf-8") for p in files}


def _line(text: str, offset: int) -> int:
    return text.count("\n", 0, offset) + 1


def check_facts(texts: dict[str, str], facts: Sequence[Fact] = FACTS) -> list[str]:
    """Every occurrence of a fact that says something else than the code."""
    problems = []
    for fact in facts:
        expected = fact.expected()
        for page, text in texts.items():
            for match in re.finditer(fact.pattern, text):
                found = tuple(g for g in match.groups() if g is not None)
                normal = tuple(re.sub(r"\s+", " ", g) for g in found)
                if normal != tuple(re.sub(r"\s+", " ", e) for e in expected):
                    problems.append(f"{page}:{_line(text, match.start())}: {fact.name} is "
                                    f"{', '.join(normal)} in the docs, {', '.join(expected)} "
                                    "in the code")
    return problems


def _same(a: str, b: str) -> bool:
    return re.sub(r"\s+", " ", a).strip() == re.sub(r"\s+", " ", b).strip()


def check_regions(texts: dict[str, str]) -> list[str]:
    """Every generated region that is stale, missing or of no known name."""
    problems = []
    for page, text in texts.items():
        for match in _REGION.finditer(text):
            name = match.group(1)
            if name not in REGIONS:
                problems.append(f"{page}:{_line(text, match.start())}: unknown region {name!r}")
            elif not _same(match.group(2), REGIONS[name][1]()):
                problems.append(f"{page}:{_line(text, match.start())}: region {name!r} is stale "
                                "(python tools/docs_facts.py --write)")
    for name, (holders, _) in REGIONS.items():
        problems += [f"{page} lost its region {name!r}" for page in holders
                     if f"<!-- begin {name} -->" not in texts.get(page, "")]
    return problems


def write_regions(root: Path = ROOT) -> list[Path]:
    """Rewrite every region with the code's text; return the pages that changed."""
    changed = []
    for page in sorted({page for holders, _ in REGIONS.values() for page in holders}):
        path = root / page
        if not path.exists():  # check_regions names a page that lost its region
            continue
        text = path.read_text(encoding="utf-8")

        def fill(match: re.Match) -> str:
            name, content = match.group(1), match.group(2)
            if name not in REGIONS or _same(content, REGIONS[name][1]()):
                return match.group(0)
            return (f"<!-- begin {name} -->{_filled(content, REGIONS[name][1]())}"
                    f"<!-- end {name} -->")

        new = _REGION.sub(fill, text)
        if new != text:
            path.write_text(new, encoding="utf-8")
            changed.append(path)
    return changed


def write_results_page(root: Path = ROOT) -> list[Path]:
    """docs/results.md rendered again from the run stored beside it (docs/results.json), as
    ``reproduce --docs`` wrote it: a changed report section reaches the page without a
    new run. Returns the page when it changed."""
    import json

    from scara_cosim.app.report_page.sections import docs_page

    page, stored = root / "docs" / "results.md", root / "docs" / "results.json"
    if not stored.exists():
        return []
    text = docs_page(json.loads(stored.read_text(encoding="utf-8")))
    if page.exists() and page.read_text(encoding="utf-8") == text:
        return []
    page.write_text(text, encoding="utf-8")
    return [page]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true",
                        help="rewrite the generated regions and docs/results.md")
    args = parser.parse_args(argv)
    if args.write:
        for path in write_regions() + write_results_page():
            print(f"rewrote {path.relative_to(ROOT)}")
    problems = check_regions(pages()) + check_facts(pages())
    for line in problems:
        print(line, file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main())
