"""The ``animate`` command: the arm moving, from runs' signal logs, as an HTML page, a GIF or an MP4."""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

from scara_cosim.app.cli.arguments import count, positive, writable_file
from scara_cosim.app.cli.assignments import controller_keys

# register and handle are reached through program.COMMANDS, not through a face.
__all__: list[str] = []

#: The suffixes --out takes (scara_cosim.report.animation.ANIMATION_SUFFIXES, not imported
#: here: the parser of every command is built at start-up, the report layer is not).
SUFFIXES = (".html", ".gif", ".mp4")
_LOG_NAME = re.compile(r"experiment([12])_(.+)\.csv")


def register(sub) -> None:
    """Add ``animate`` to the sub-command set ``sub``."""
    p = sub.add_parser("animate", help="the arm moving, from runs' signal logs",
                       description="Animate the arm of one or several runs side by side, "
                                   "from their CSV signal logs or the folders that hold them.")
    p.add_argument("runs", nargs="+", type=Path, metavar="RUN_OR_DIR",
                   help="a signal log (run --csv) or a folder of experiment or reproduce "
                        "output (its experiment<N>_<key>.csv)")
    p.add_argument("--out", type=Path, required=True, metavar="FILE",
                   help="the animation: .html (a page that plays on its own), .gif or .mp4")
    p.add_argument("--experiment", type=int, choices=(1, 2), default=None,
                   help="which experiment's logs of a folder (default 1 where it has them, "
                        "else 2)")
    p.add_argument("--controllers", type=controller_keys, default=None, metavar="LIST",
                   help="comma-separated keys of a folder's runs to show (default every one)")
    p.add_argument("--fps", type=count("--fps"), default=None, metavar="N",
                   help="frames per second of the playback (default 20)")
    p.add_argument("--duration", type=positive("--duration"), default=None, metavar="S",
                   help="playback length in s over the whole run (default the run's "
                        "length, at most 20 s)")
    p.set_defaults(func=handle)


def _folder_logs(parser, folder: Path, number: int | None, keys) -> list[tuple[Path, str, int]]:
    """(log, key, experiment) of each run of ``folder`` asked for, in file-name order."""
    from scara_cosim.study.specs import study_labels

    order = {key: i for i, key in enumerate(study_labels())}  # the study's order, then others
    found = sorted(((m.group(1), m.group(2), path) for path in folder.glob("experiment*_*.csv")
                    if (m := _LOG_NAME.fullmatch(path.name))),
                   key=lambda e: (e[0], order.get(e[1], len(order)), e[1]))
    if number is None and found:
        number = 1 if any(n == "1" for n, _, _ in found) else 2
    logs = [(path, key, number) for n, key, path in found if int(n) == number]
    if not logs:
        which = f"experiment{number}_*.csv" if number else "experiment1_*.csv or experiment2_*.csv"
        parser.error(f"RUN_OR_DIR {str(folder)!r} holds no signal log ({which})")
    if keys is not None:
        logs = [entry for entry in logs if entry[1] in keys]
    return logs


def _fp_suffix(folder: Path, key: str, number: int) -> str:
    """", FP = x" of experiment 2's run of ``key`` from the experiment2.json beside its log."""
    if number != 2:
        return ""
    try:
        fp = json.loads((folder / "experiment2.json").read_text(encoding="utf-8"))[key]["fp"]
    except (OSError, ValueError, KeyError, TypeError):
        return ""
    return f", FP = {fp:g}" if isinstance(fp, (int, float)) and fp != 1 else ""


def _inputs(parser, args) -> list[tuple[Path, str]]:
    """(signal log, label) of every run to show, in the order given; the parser's error
    for a path that is missing, no CSV or a folder without logs, and for an unknown key."""
    from scara_cosim.study.specs import short_label, study_labels

    labels, picked, out = study_labels(), set(), []
    for given in args.runs:
        if given.is_dir():
            for path, key, number in _folder_logs(parser, given, args.experiment,
                                                  args.controllers):
                picked.add(key)
                label = short_label(labels.get(key, key)) + _fp_suffix(given, key, number)
                out.append((path, label))
        elif given.is_file():
            if given.suffix.lower() != ".csv":
                parser.error(f"RUN_OR_DIR {str(given)!r} is no signal log: give the .csv "
                             "that run --csv, experiment or reproduce wrote, or its folder")
            m = _LOG_NAME.fullmatch(given.name)
            out.append((given, short_label(labels.get(m.group(2), m.group(2)))
                        + _fp_suffix(given.parent, m.group(2), int(m.group(1))) if m
                        else given.stem))
        else:
            parser.error(f"RUN_OR_DIR {str(given)!r}: no such file or folder")
    unknown = [k for k in args.controllers or () if k not in picked]
    if unknown:
        parser.error(f"--controllers: no signal log of {', '.join(map(repr, unknown))} in "
                     "the folders given")
    return _distinct(out)


def _distinct(inputs: list[tuple[Path, str]]) -> list[tuple[Path, str]]:
    """Labels told apart by their folder where two runs share one (a run with and without FP)."""
    names = [label for _, label in inputs]
    return [(path, f"{label} ({path.parent.name or path.parent})" if names.count(label) > 1
             else label) for path, label in inputs]


def handle(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Read the runs' logs, sample them, write the animation; print what was written."""
    suffix = args.out.suffix.lower()
    if suffix not in SUFFIXES:
        parser.error(f"--out {str(args.out)!r}: an animation is written as "
                     f"{', '.join(SUFFIXES)}, not {suffix or 'a name without a suffix'!r}")
    writable_file(parser, "--out", args.out)
    inputs = _inputs(parser, args)

    from scara_cosim.report.animation import write_arm_animation
    from scara_cosim.report.arm_frames import (DEFAULT_FPS, ArmRun, SignalLogError, arm_frames,
                                               read_log_csv)

    try:
        runs = [ArmRun.from_signals(label, read_log_csv(path).__getitem__)
                for path, label in inputs]
    except SignalLogError as exc:
        parser.error(f"RUN_OR_DIR {exc}")
    try:
        frames = arm_frames(runs, args.fps or DEFAULT_FPS, args.duration)
    except ValueError as exc:  # too many frames
        parser.error(f"--fps and --duration: {exc}")
    title = "scara-cosim: " + ", ".join(r.label for r in runs)
    caption = ("The SR-800 arm of each run (base at the origin, links from the model's "
               "parameters), the reference flower (dashed), the point it should be at (red), "
               "the path so far (blue) and the two joint torques (bars on one log scale for all).")
    try:
        write_arm_animation(frames, args.out, title, caption)
    except OSError as exc:
        print(f"scara-cosim: --out {str(args.out)!r} could not be written: "
              f"{exc.strerror or exc}", file=sys.stderr)
        return 1
    size = args.out.stat().st_size
    print(f"wrote {args.out} ({len(runs)} run{'s' * (len(runs) > 1)}, {len(frames.times)} "
          f"frames at {frames.fps} fps, {size / 1024:.0f} KiB)")
    return 0
