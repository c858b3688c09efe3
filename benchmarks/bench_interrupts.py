"""Ctrl-C at random times for each command: tracebacks, unreadable files, and resumes equal to an uninterrupted run.

    python benchmarks/bench_interrupts.py --quick [--tries 10] [--commands reproduce,sweep]

Each try starts the command in a session of its own, sends SIGINT to its whole process
group (as a terminal's Ctrl-C does) after a random delay within the uninterrupted run's
wall time, and checks: exit 130 (or 0 when the command had finished), one line on
stderr and no traceback from any process, no process of the session left, every JSON
file of the folder readable. Then `--resume` (where the command has it) must complete
with JSON results equal to the uninterrupted run's, times and dates aside.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CLI = [sys.executable, "-m", "scara_cosim.app.cli"]
#: Keys whose values differ from run to run by nature (times, dates, the host's load).
#: A small tuning study: the PD's kp, a few trials of quick runs.
TUNE_SPEC = """name = "bench interrupts"
controllers = ["pd"]
budget = 6
seed = 3
batch = 3
quick = true

[gains.pd.kp]
low = 10.0
high = 400.0
scale = "log"
"""
VOLATILE = {"wall_time", "date", "commit", "started", "finished", "updated", "created",
            "last_session", "rate", "seconds", "elapsed", "numba_time", "time", "folder",
            "run_time"}


def commands(quick: bool) -> dict[str, list[str]]:
    """The commands, each with ``{out}`` for its folder."""
    q = ["--quick"] if quick else []
    return {
        "run": ["run", "--controller", "pd", "--t-end", "60" if quick else "130",
                "--stepper", "python", "--json", "{out}/run.json"],
        "experiment": ["experiment", "1", "--out", "{out}", *q],
        "robustness": ["robustness", "--out", "{out}", "--controllers", "pd,id", *q],
        "analyse": ["analyse", "--out", "{out}", *q],
        "reproduce": ["reproduce", "--out", "{out}", "--quiet", *q],
        "sweep": ["sweep", "run", "uncertainty", "--out", "{out}", "--quiet", *q],
        "forensics": ["forensics", "--out", "{out}", "--rows", "pd", "--quiet", *q],
        "tune": ["tune", "{tune_spec}", "--out", "{out}", "--quiet", "--budget",
                 "6" if quick else "20"],
        "export": ["export", "controller", "pd", "--out", "{out}/pd.fmu"],
    }


def session_processes(sid: int) -> list[str]:
    """Processes still in session ``sid`` (the command's own, workers included)."""
    out = subprocess.run(["ps", "-eo", "pid,sid,args"], capture_output=True, text=True).stdout
    return [line for line in out.splitlines()[1:]  # a zombie has ended already
            if line.split(None, 2)[1:2] == [str(sid)] and "<defunct>" not in line]


def strip(data):
    """``data`` without the volatile keys, for comparing two runs' results.

    Optuna's trial numbers (tune.json's ``number``, ``pareto``) are volatile too: a trial
    a Ctrl-C left running is failed on resume and asked again under a new number.
    """
    if isinstance(data, dict):
        return {k: strip(v) for k, v in data.items()
                if k not in VOLATILE and k not in ("number", "pareto")}
    if isinstance(data, list):
        return [strip(v) for v in data]
    return data


def json_files(folder: Path) -> dict[str, object]:
    """Every JSON result file under ``folder`` (hidden ones aside), parsed; raises if one
    is unreadable."""
    found = {}
    for path in sorted(folder.rglob("*.json")):
        rel = path.relative_to(folder)
        if any(part.startswith(".") for part in rel.parts):
            continue
        found[str(rel)] = json.loads(path.read_text(encoding="utf-8"))
    return found


def first_difference(a, b, where: str = "") -> str | None:
    """The path of the first value that differs between two JSON documents."""
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b), key=str):
            found = first_difference(a.get(key), b.get(key), f"{where}/{key}")
            if found:
                return found
        return None
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            found = first_difference(x, y, f"{where}[{i}]")
            if found:
                return found
        return None
    return None if a == b else f"{where}: {str(a)[:60]} != {str(b)[:60]}"


def differences(a: dict, b: dict) -> list[str]:
    """The result files that differ between two folders' :func:`json_files`, each with
    its first difference."""
    names = sorted(set(a) | set(b))
    return [f"{n} ({first_difference(strip(a.get(n)), strip(b.get(n)))})" for n in names
            if strip(a.get(n)) != strip(b.get(n))]


def launch(argv: list[str], delay: float | None, timeout: float = 900) -> dict:
    """Run ``argv`` in a session of its own; Ctrl-C its process group after ``delay`` s."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    start = time.perf_counter()
    proc = subprocess.Popen(CLI + argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, env=env, cwd=ROOT)
    if delay is not None:
        try:
            proc.wait(delay)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGINT)
    out, err = proc.communicate(timeout=timeout)
    seconds = time.perf_counter() - start
    end = time.monotonic() + 15  # the cluster's last processes end just after the main one
    while session_processes(proc.pid) and time.monotonic() < end:
        time.sleep(0.2)
    return {"code": proc.returncode, "stderr": err, "stdout": out, "seconds": seconds,
            "left": session_processes(proc.pid)}


def check(result: dict) -> list[str]:
    """What is wrong with an interrupted (or finished) command's ending."""
    problems = []
    if result["code"] not in (0, 130):
        problems.append(f"exit {result['code']}")
    if "Traceback" in result["stderr"]:
        problems.append("traceback")
    if result["code"] == 130 and len(result["stderr"].strip().splitlines()[-1:]) != 1:
        problems.append("no interrupt line")
    if result["left"]:
        problems.append(f"{len(result['left'])} processes left")
    return problems


def bench(name: str, template: list[str], tries: int, work: Path, rng: random.Random) -> dict:
    """Interrupt ``name`` ``tries`` times; resume each; compare with an uninterrupted run."""
    spec = work / "tune.toml"
    spec.write_text(TUNE_SPEC, encoding="utf-8")

    def fill(out: Path) -> list[str]:
        return [a.replace("{out}", str(out)).replace("{tune_spec}", str(spec))
                for a in template]

    clean = work / f"{name}-clean"
    clean.mkdir()
    reference = launch(fill(clean), None)
    expected = json_files(clean)
    stats = {"tries": 0, "interrupted": 0, "finished_first": 0, "tracebacks": 0,
             "unreadable": 0, "resumed": 0, "resume_equal": 0, "problems": []}
    resumable = "--out" in template and name not in ("run", "export")
    for i in range(tries):
        out = work / f"{name}-{i}"
        out.mkdir()
        delay = rng.uniform(0.5, reference["seconds"])
        result = launch(fill(out), delay)
        stats["tries"] += 1
        stats["interrupted" if result["code"] == 130 else "finished_first"] += 1
        stats["tracebacks"] += result["stderr"].count("Traceback")
        problems = check(result)
        try:
            json_files(out)
        except ValueError:
            stats["unreadable"] += 1
            problems.append("unreadable JSON")
        if resumable and result["code"] == 130:
            again = launch(fill(out) + ["--resume"], None)
            problems += [f"resume: {p}" for p in check(again)]
            stats["resumed"] += again["code"] in (0, 1)
            changed = differences(expected, json_files(out))
            stats["resume_equal"] += not changed
            problems += [f"resume differs in {', '.join(changed)}"] if changed else []
        if problems:
            stats["problems"].append({"try": i, "delay": delay, "problems": problems,
                                      "stderr": result["stderr"][-300:]})
        shutil.rmtree(out, ignore_errors=True)
    return stats


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="the commands' --quick sizes")
    p.add_argument("--tries", type=int, default=10, help="interrupts per command (10)")
    p.add_argument("--commands", default=None, help="comma-separated subset")
    p.add_argument("--seed", type=int, default=29)
    args = p.parse_args()
    table = commands(args.quick)
    names = args.commands.split(",") if args.commands else list(table)
    rng = random.Random(args.seed)
    report = {}
    with tempfile.TemporaryDirectory(prefix="bench-interrupts-") as tmp:
        for name in names:
            report[name] = bench(name, table[name], args.tries, Path(tmp), rng)
            s = report[name]
            print(f"{name}: {s['tries']} tries, {s['interrupted']} interrupted, "
                  f"{s['finished_first']} finished first; {s['tracebacks']} tracebacks, "
                  f"{s['unreadable']} unreadable; resumes {s['resume_equal']} equal of "
                  f"{s['resumed']}; {len(s['problems'])} with problems", flush=True)
            for found in s["problems"]:  # at once: a long run stopped midway keeps them
                print(f"  {name} try {found['try']} (Ctrl-C at {found['delay']:.1f} s): "
                      f"{'; '.join(found['problems'])}; stderr: {found['stderr']!r}",
                      flush=True)
    return 0 if all(not s["problems"] for s in report.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
