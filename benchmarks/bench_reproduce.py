"""Wall time of ``reproduce`` for two or more source trees, interleaved, and whether their numbers agree.

    python benchmarks/bench_reproduce.py --tree OLD --tree NEW [--quick] [--rounds 3]

Each tree is a checkout with its FMU built (``python -m scara_cosim.fmi.build``); each
round runs ``reproduce`` once per tree, in turn, with that tree first on ``PYTHONPATH``
and the tree's own interpreter, ``.venv/bin/python`` (its editable install maps
``scara_cosim.analysis`` to that tree's ``analysis/``), or this one when it has none. The time is the command's own, from start to exit, imports and
cluster start included. One unmeasured run per tree goes first (it fills numba's cache
beside a fresh tree's sources). Then every numeric leaf of the result files of the last
round is compared with the first tree's, timings aside. Run it on an idle machine: it
measures whatever else runs beside it.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RESULT_FILES = ("table1.json", "experiment2.json", "robustness.json", "probes.json",
                "poles.json", "sampled.json", "forensics.json", "uncertainty/summary.json")
#: Keys that hold how long something took or when, not a result.
TIMING_KEYS = frozenset({"wall_time", "run_time", "steps_per_s", "loop", "started",
                         "finished", "elapsed"})


def _leaves(value, path=""):
    if isinstance(value, dict):
        for key, item in value.items():
            if key not in TIMING_KEYS:
                yield from _leaves(item, f"{path}/{key}")
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from _leaves(item, f"{path}[{i}]")
    else:
        yield path, value


def _same(a, b) -> bool:
    both_nan = isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)
    return a == b or both_nan


def added(left: Path, right: Path) -> dict[str, list[str]]:
    """Per result file, the leaves only the second tree writes (a new record, no number
    of the first tree's moved), apart from :func:`differences`."""
    out = {}
    for name in RESULT_FILES:
        if (left / name).exists() and (right / name).exists():
            a = dict(_leaves(json.loads((left / name).read_text(encoding="utf-8"))))
            b = dict(_leaves(json.loads((right / name).read_text(encoding="utf-8"))))
            out[name] = sorted(set(b) - set(a))
    return out


def differences(left: Path, right: Path, *, with_added: bool = True) -> dict[str, list[str]]:
    """Per result file, the leaves whose values differ (or exist on one side only; the
    second tree's new leaves left out when not ``with_added``)."""
    out = {}
    for name in RESULT_FILES:
        if not (left / name).exists() and not (right / name).exists():
            continue
        a = dict(_leaves(json.loads((left / name).read_text(encoding="utf-8"))))
        b = dict(_leaves(json.loads((right / name).read_text(encoding="utf-8"))))
        keys = set(a) | set(b) if with_added else set(a)
        out[name] = [f"{k}: {a.get(k, '<missing>')!r} -> {b.get(k, '<missing>')!r}"
                     for k in sorted(keys)
                     if not _same(a.get(k, "<missing>"), b.get(k, "<missing>"))]
    return out


def run_once(tree: Path, out: Path, quick: bool) -> float:
    """Seconds of one ``reproduce`` of ``tree`` into ``out``, emptied first (a command
    refuses a folder that holds an earlier result)."""
    shutil.rmtree(out, ignore_errors=True)
    env = dict(os.environ, PYTHONPATH=str(tree))
    own = tree / ".venv" / "bin" / "python"
    cmd = [str(own) if own.exists() else sys.executable, "-m", "scara_cosim.app.cli", "reproduce", "--quiet", "--out",
           str(out)] + (["--quick"] if quick else [])
    start = time.perf_counter()
    done = subprocess.run(cmd, cwd=tree, env=env, capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"reproduce of {tree} failed ({done.returncode}):\n{done.stderr}")
    return seconds


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tree", type=Path, action="append", required=True,
                        help="a source tree (repeat; the first is the baseline)")
    parser.add_argument("--quick", action="store_true", help="reproduce --quick")
    parser.add_argument("--rounds", type=int, default=3,
                        help="measured runs per tree (0: only compare the numbers)")
    args = parser.parse_args(argv)
    trees = [t.resolve() for t in args.tree]
    load = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as scratch:
        outs = {t: Path(scratch) / f"out{i}" for i, t in enumerate(trees)}
        for tree in trees:
            run_once(tree, outs[tree], args.quick)
        times: dict[Path, list[float]] = {t: [] for t in trees}
        for r in range(args.rounds):
            for tree in trees:
                times[tree].append(run_once(tree, outs[tree], args.quick))
                print(f"round {r + 1}: {tree}: {times[tree][-1]:.1f} s", flush=True)
        base = trees[0]
        print(f"\nreproduce{' --quick' if args.quick else ''}, {args.rounds} rounds "
              f"(1-minute load {load:.2f} when it started)")
        for tree in trees if args.rounds else ():  # 0 rounds: the comparison alone
            t = times[tree]
            ratio = statistics.median(t) / statistics.median(times[base])
            print(f"{tree}: min {min(t):.1f} s, median {statistics.median(t):.1f} s, "
                  f"{ratio:.3f}x of the first tree's median")
        for tree in trees[1:]:
            new = added(outs[base], outs[tree])
            for name, diff in differences(outs[base], outs[tree], with_added=False).items():
                keys = sorted({k.split("/")[2].split("[")[0] for k in new.get(name, []) if k.count("/") > 1})
                print(f"{tree} vs {base}: {name}: {len(diff)} values differ"
                      + (f"; {len(new[name])} leaves added (keys {', '.join(keys)})"
                         if new.get(name) else ""))
                for line in diff[:10]:
                    print(f"    {line}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
