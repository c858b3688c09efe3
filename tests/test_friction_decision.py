"""Property test of the FMU's stick/slip decision against the exactly solved problem."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from references.friction_lcp import Problem, exact_decision, margins, random_states, tie_tolerance
from scara_cosim.model.parameters import plant_variables

SOURCE = Path(__file__).parent / "support" / "friction_decision.c"
CFLAGS = ("-O2", "-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror")
N_STATES = 30_000
SEED = 20261220
FIELDS = ("fc1", "fc2", "M11_0", "M11_c2", "M12_0", "M12_c2", "M22_0", "FP")
OK, NOT_POSITIVE_DEFINITE = 0, 1


def compile_decision_program(sources: Path, out_dir: Path) -> Path:
    """Build tests/support/friction_decision.c with the physics sources shipped in an FMU."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler on PATH")
    exe = out_dir / "friction_decision"
    units = [sources / n for n in ("sr800_physics.c", "sr800_integrator.c", "sr800_variables.c")]
    proc = subprocess.run([cc, *CFLAGS, f"-I{sources}", "-o", str(exe), str(SOURCE),
                           *map(str, units), "-lm"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return exe


def _parse(line: str) -> dict:
    parts = line.split()
    values = [float.fromhex(p) for p in parts[4:]]
    return {"entry": parts[0], "status": int(parts[1]), "modes": (int(parts[2]), int(parts[3])),
            "g": values[0:2], "hold": values[2:4], "qdd": values[4:6],
            "M": values[6:9], "r": values[9:11]}


def decide_all(exe: Path, cases) -> list[tuple[dict, dict]]:
    lines = []
    for params, x, tau, modes in cases:
        numbers = [params[k] for k in FIELDS] + list(x) + list(tau)
        lines.append(" ".join(float(v).hex() for v in numbers) + f" {modes[0]} {modes[1]}")
    proc = subprocess.run([str(exe)], input="\n".join(lines) + "\n", capture_output=True,
                          text=True, check=True, timeout=120)
    out = [_parse(line) for line in proc.stdout.splitlines()]
    assert len(out) == 2 * len(lines)
    return list(zip(out[0::2], out[1::2]))


def check_decision(case, outcome) -> str | None:
    """What is wrong with one decision, or None: the property the FMU must have."""
    params, x, _tau, modes = case
    if outcome["status"] != OK:
        if outcome["status"] == NOT_POSITIVE_DEFINITE:
            return None  # M lost positive definiteness: the one legitimate refusal
        return f"status {outcome['status']}"
    decided = (x[2] == 0.0, x[3] == 0.0)
    m11, m12, m22 = outcome["M"]
    p = Problem(m11, m12, m22, tuple(outcome["r"]), (params["fc1"], params["fc2"]), decided,
                tuple(modes))
    tol = tie_tolerance(p)
    if min(outcome["g"]) < 0.0:
        return f"a switching function is negative right after the decision: {outcome['g']}"
    worst = min(margins(p, outcome["modes"]))
    if worst < -tol:
        return f"modes {outcome['modes']} violate stick/slip complementarity by {float(-worst):.3g}"
    exact = exact_decision(p)
    if exact.modes != outcome["modes"] and exact.margin >= tol:
        return f"modes {outcome['modes']}, exact solution {exact.modes} (margin {exact.margin:.3g})"
    return None


@pytest.fixture(scope="module")
def decision_program(fmu_files, tmp_path_factory):
    return compile_decision_program(Path(fmu_files.unzipdir) / "sources",
                                    tmp_path_factory.mktemp("friction_decision"))


@pytest.fixture(scope="module")
def nominal():
    return {v.name: v.start for v in plant_variables() if v.start is not None}


def test_every_decision_is_consistent_and_the_exact_one(decision_program, nominal):
    cases = list(random_states(N_STATES, SEED, nominal))
    outcomes = decide_all(decision_program, cases)
    failures, refused = [], 0
    for case, (cs, me) in zip(cases, outcomes):
        if (cs["status"], cs["modes"], cs["g"]) != (me["status"], me["modes"], me["g"]):
            failures.append(f"co-simulation {cs['modes']} and model exchange {me['modes']} differ")
            continue
        refused += cs["status"] == NOT_POSITIVE_DEFINITE
        problem = check_decision(case, cs)
        if problem is not None:
            failures.append(f"{problem} at {case}")
    assert not failures, f"{len(failures)} of {N_STATES} decisions wrong, e.g.\n" + \
        "\n".join(failures[:5])
    assert refused < N_STATES // 10, "the random states should mostly have M positive definite"


def test_the_states_reach_ties_and_every_kind_of_decision(decision_program, nominal):
    """The generator is worth its name: it produces rounding ties and all mode pairs."""
    cases = list(random_states(3_000, SEED + 1, nominal))
    outcomes = decide_all(decision_program, cases)
    kinds, ties = set(), 0
    for case, (cs, _me) in zip(cases, outcomes):
        if cs["status"] != OK:
            continue
        kinds.add(cs["modes"])
        m11, m12, m22 = cs["M"]
        p = Problem(m11, m12, m22, tuple(cs["r"]), (case[0]["fc1"], case[0]["fc2"]),
                    (case[1][2] == 0.0, case[1][3] == 0.0), tuple(case[3]))
        ties += exact_decision(p).margin < tie_tolerance(p)
    assert len(kinds) == 9
    assert ties > 300


def test_the_checker_rejects_a_decision_its_indicator_contradicts(nominal):
    """A stuck joint whose holding torque exceeds fc by an ulp: the old rule's failure."""
    params = {**nominal, "FP": 1.0}
    fc1 = params["fc1"]
    hold = fc1 * (1 + 2.0 ** -52)
    case = (params, [0.0, 0.3, 0.0, 0.0], [hold, 0.0], [0, 0])
    outcome = {"status": OK, "modes": (0, 0), "g": [fc1 - hold, params["fc2"]],
               "M": [1.8, 0.1, 0.9], "r": [hold, 0.0]}
    assert "negative right after" in check_decision(case, outcome)
    outcome["g"] = [0.0, params["fc2"]]
    assert "complementarity" not in (check_decision(case, outcome) or "")  # a tie: either way
    outcome["modes"], outcome["r"] = (1, 0), [0.5 * fc1, 0.0]
    assert "violate" in check_decision(case, outcome)


def test_the_model_page_states_the_numbers_of_this_test_and_the_guard():
    root = Path(__file__).resolve().parents[1]
    page = " ".join((root / "docs" / "model.md").read_text(encoding="utf-8").split())
    integrator = (root / "fmu_src" / "model" / "sr800_integrator.c").read_text(encoding="utf-8")
    guard = re.search(r"#define MAX_SWITCHES_AT_ONE_TIME (\d+)", integrator).group(1)
    assert f"The bound of {guard} decisions at one instant" in page
    assert f"the rule on {N_STATES:,} random states" in page
