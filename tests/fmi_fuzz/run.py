"""Runs the FMI call-sequence fuzzer in child processes, each watched for crashes and hangs.

As a script it is the child: ``python tests/fmi_fuzz/run.py --fmu-dir DIR --seeds A:B``
runs seeds A..B-1 and writes one JSON line per event on stdout. ``--seed N -v`` runs one
seed and prints its calls, which is how a reported failure is reproduced. Without
``--fmu-dir`` it uses the extracted build/ScaraSR800.fmu.

From Python, :func:`run_fuzz` splits a seed range over worker processes. A child that
dies of a signal, exits with a sanitizer's code, or makes no progress within the hang
limit fails the sequence it was running, whose calls up to the hang are reported; the
remaining seeds go to a fresh child.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import selectors
import signal
import subprocess
import sys
import tempfile
import threading
import time
import xml.etree.ElementTree as ET
from pathlib import Path

__all__ = ["FuzzReport", "run_fuzz", "load_target", "main"]

HERE = Path(__file__).resolve().parent
SANITIZER_EXIT_CODES = {86: "AddressSanitizer", 87: "UndefinedBehaviorSanitizer"}


def load_target(fmu_dir):
    """A :class:`fmi_fuzz.sequence.Target` for an extracted FMU folder."""
    from fmi_fuzz.sequence import Target
    from scara_cosim.model.parameters import plant_variables

    fmu_dir = Path(fmu_dir)
    root = ET.parse(fmu_dir / "modelDescription.xml").getroot()
    names = [sv.get("name") for sv in root.iter("ScalarVariable")]
    variables = plant_variables()
    if names != [v.name for v in variables]:
        raise RuntimeError(f"{fmu_dir} does not have the variables of plant_variables.toml")
    identifier = root.find("CoSimulation").get("modelIdentifier")
    so = fmu_dir / "binaries" / "linux64" / f"{identifier}.so"
    return Target(so, root.get("guid"), (fmu_dir / "resources").as_uri(), variables,
                  int(root.get("numberOfEventIndicators", "0")))


def _child(args) -> int:
    from fmi_fuzz.driver import run_sequence
    from fmi_fuzz.sequence import FuzzFailure, Sequence

    target = load_target(args.fmu_dir)
    first, last = (int(x) for x in args.seeds.split(":"))
    fd = os.open(args.trace_file, os.O_WRONLY | os.O_CREAT | os.O_TRUNC) \
        if args.trace_file else None
    failures = 0
    for seed in range(first, last):
        print(json.dumps({"start": seed}), flush=True)
        if fd is not None:
            os.ftruncate(fd, 0)
            os.lseek(fd, 0, os.SEEK_SET)
        seq = Sequence(target, seed, args.call_limit, fd)
        try:
            run_sequence(seq)
        except FuzzFailure as err:
            failures += 1
            print(json.dumps({"fail": seed, "message": str(err), "trace": seq.trace}),
                  flush=True)
        print(json.dumps({"done": seed, "stats": seq.stats}), flush=True)
        if args.verbose:
            print("\n".join(seq.trace), file=sys.stderr)
        if failures >= args.max_failures:
            break
    print(json.dumps({"end": True}), flush=True)
    return 0


@dataclasses.dataclass
class FuzzReport:
    """What a fuzz run found: failures (seed, message, calls) and counts of what it did."""

    sequences: int = 0
    failures: list = dataclasses.field(default_factory=list)
    stats: dict = dataclasses.field(default_factory=dict)
    elapsed: float = 0.0

    def describe(self, limit: int = 3) -> str:
        """The first ``limit`` failures with their calls, and how to rerun each."""
        out = [f"{len(self.failures)} of {self.sequences} sequences failed"]
        for f in self.failures[:limit]:
            out.append(f"--- seed {f['seed']}: {f['message']}")
            out.extend("    " + line for line in f["trace"][-40:])
            out.append(f"    rerun: python tests/fmi_fuzz/run.py --seed {f['seed']} -v")
        return "\n".join(out)


def _lines(fd, hang_limit):
    """The child's stdout lines; yields None once it says nothing for ``hang_limit`` s."""
    sel = selectors.DefaultSelector()
    sel.register(fd, selectors.EVENT_READ)
    pending = b""
    while True:
        # read the raw pipe and split it here: a buffered reader would hold lines that
        # select() no longer sees, and a live child would look hung
        if not sel.select(timeout=hang_limit):
            yield None
            return
        chunk = os.read(fd, 1 << 16)
        if not chunk:
            return
        *lines, pending = (pending + chunk).split(b"\n")
        yield from lines


def _record_event(line: bytes, report, lock, current):
    """Add one JSON event of the child to ``report``; return the seed it is running."""
    try:
        event = json.loads(line)
    except json.JSONDecodeError:
        return current    # not the fuzzer's (a library printing on stdout)
    with lock:
        if "start" in event:
            report.sequences += 1
            return event["start"]
        if "fail" in event:
            report.failures.append({"seed": event["fail"], "message": event["message"],
                                    "trace": event["trace"]})
        elif "done" in event:
            for key, n in event["stats"].items():
                report.stats[key] = report.stats.get(key, 0) + n
        elif "end" in event:
            return None
    return current


def _watch(cmd, env, hang_limit, trace_file, report, lock):
    """Run one child; return the seed after the last one it finished (or None if done)."""
    # stderr (sanitizer reports) goes to a file: a full pipe would stall the child
    err_file = tempfile.TemporaryFile(mode="w+")
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=err_file, env=env,
                            start_new_session=True)
    current, hung = None, False
    for line in _lines(proc.stdout.fileno(), hang_limit):
        if line is None:
            hung = True
            os.killpg(proc.pid, signal.SIGKILL)
            break
        current = _record_event(line, report, lock, current)
    code = proc.wait()
    err_file.seek(0)
    stderr = err_file.read()
    err_file.close()
    if current is None and code == 0:
        return None
    trace = Path(trace_file).read_text(errors="replace").splitlines()
    if hung:
        message = f"no answer within {hang_limit} s (the last call hangs)"
    elif code < 0:
        message = f"the child died of signal {signal.Signals(-code).name}"
    else:
        message = f"the child exited with {code}"
        message += f" ({SANITIZER_EXIT_CODES[code]} report)" if code in SANITIZER_EXIT_CODES else ""
    with lock:
        report.failures.append({"seed": current, "message": message,
                                "trace": trace + stderr.splitlines()[:15]})  # the report's head
    return current + 1 if current is not None else None


def _worker(first, last, base_cmd, env, hang_limit, report, lock, max_failures):
    with tempfile.TemporaryDirectory(prefix="fmi_fuzz_") as tmp:
        trace = os.path.join(tmp, "trace")
        while first is not None and first < last and len(report.failures) < max_failures:
            cmd = base_cmd + ["--seeds", f"{first}:{last}", "--trace-file", trace]
            first = _watch(cmd, env, hang_limit, trace, report, lock)


def run_fuzz(fmu_dir, n_sequences: int, first_seed: int = 0, workers: int = 2,
             call_limit: float = 1.0, hang_limit: float = 20.0, env=None, wrapper=(),
             max_failures: int = 20) -> FuzzReport:
    """Fuzz the extracted FMU in ``fmu_dir`` with seeds first_seed .. + n_sequences.

    Parameters
    ----------
    fmu_dir : path
        Extracted FMU (modelDescription.xml and binaries/).
    n_sequences, first_seed : int
    workers : int
        Child processes run side by side.
    call_limit : float
        Seconds one FMI call may take (checked in the child).
    hang_limit : float
        Seconds without progress after which a child is killed as hung.
    env : mapping, optional
        Environment of the children (sanitizer options, LD_PRELOAD).
    wrapper : sequence of str
        Command put before the Python interpreter (none by default).
    max_failures : int
        Stop once this many sequences failed.

    Returns
    -------
    FuzzReport
    """
    report, lock = FuzzReport(), threading.Lock()
    base = [*wrapper, sys.executable, str(HERE / "run.py"), "--fmu-dir", str(fmu_dir),
            "--call-limit", repr(call_limit), "--max-failures", str(max_failures)]
    env = dict(os.environ if env is None else env)
    env["PYTHONPATH"] = os.pathsep.join([str(HERE.parent), env.get("PYTHONPATH", "")])
    bounds = [first_seed + n_sequences * k // workers for k in range(workers + 1)]
    start = time.perf_counter()
    threads = [threading.Thread(target=_worker, args=(bounds[k], bounds[k + 1], base, env,
                                                      hang_limit, report, lock, max_failures))
               for k in range(workers)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    report.elapsed = time.perf_counter() - start
    report.failures.sort(key=lambda f: (f["seed"] is None, f["seed"]))
    return report


def _default_fmu_dir() -> str:
    from fmpy import extract
    from scara_cosim.fmi.build import fmu_path

    return extract(str(fmu_path()))


def main(argv=None) -> int:
    """The child's command line (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu-dir", help="extracted FMU (default: build/ScaraSR800.fmu)")
    parser.add_argument("--seeds", help="A:B runs seeds A..B-1")
    parser.add_argument("--seed", type=int, help="run this one seed")
    parser.add_argument("--call-limit", type=float, default=1.0)
    parser.add_argument("--trace-file")
    parser.add_argument("--max-failures", type=int, default=20)
    parser.add_argument("-v", "--verbose", action="store_true", help="print every call")
    args = parser.parse_args(argv)
    if args.seed is not None:
        args.seeds = f"{args.seed}:{args.seed + 1}"
    if args.seeds is None:
        parser.error("give --seeds A:B or --seed N")
    args.fmu_dir = args.fmu_dir or _default_fmu_dir()
    return _child(args)


if __name__ == "__main__":
    sys.path[0] = str(HERE.parent)  # tests/, which holds the package fmi_fuzz
    sys.exit(main())
