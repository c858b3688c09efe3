"""The one rule of an output folder: one writer at a time, and an earlier result kept unless --resume continues it or --force replaces it."""

from __future__ import annotations

import argparse
import contextlib
import fnmatch
import json
import os
import pickle
import shutil
import signal
import sys
import threading
from collections.abc import Callable, Iterable
from pathlib import Path

__all__ = ["LOCK_NAME", "RECORD_NAME", "RESUME_DIR", "COMMAND_FILES", "FolderError",
           "OutputFolder", "add_folder_flags", "claim_folder", "release_folders",
           "interrupted_line", "command_arguments", "one_phase_folder", "finish_phase",
           "CommandSession", "answer_ctrl_c_while_loading"]

LOCK_NAME = ".scara-cosim.lock"  # held (flock, through filelock) for a command's whole run
OWNER_NAME = ".scara-cosim.owner"  # "PID command" of the holder, for the refusal's line
RECORD_NAME = ".scara-cosim.json"  # per command: its arguments, finished phases, complete
RESUME_DIR = ".scara-cosim-resume"  # what a finished phase computed, for --resume

_EXPERIMENT = {1: ("table1.json", "experiment1_*.csv", "fig3_tracking.png", "fig4_errors.png",
                   "arm_animation.html"),
               2: ("experiment2.json", "experiment2_*.csv", "fig5_tracking_perturbed.png",
                   "fig6_errors_perturbed.png")}
_ANALYSE = ("poles.json", "sampled.json", "analysis.md", "pole_map.png", "pole_migration.png",
            "max_real_vs_fp.png", "sampled_radius_vs_dt.png", "margins_vs_fp.png",
            "joint_loop.png")
_FORENSICS = ("forensics.json", "forensics_residuals.png")
#: The files (glob patterns; a folder counts whole) each command writes into its folder
#: (docs/result-files.md): any of them there is an earlier result.
COMMAND_FILES = {
    "experiment 1": _EXPERIMENT[1], "experiment 2": _EXPERIMENT[2],
    "robustness": ("robustness.json",), "analyse": _ANALYSE, "forensics": _FORENSICS,
    "reproduce": (_EXPERIMENT[1] + _EXPERIMENT[2] + _ANALYSE + _FORENSICS
                  + ("robustness.json", "fp_search.png", "probes.json", "uncertainty",
                     "uncertainty_success.png", "uncertainty_ise_ecdf.png", "report.md",
                     "report.html")),
    "sweep run": ("runs", "sweep.json", "spec.toml", "summary.json", "report.html",
                  "success.png", "ise_ecdf.png"),
    "tune": ("tune.json", "study.db", "study.db-journal", "report.html", "pareto.png"),
}
#: Arguments that change where or how loudly a command runs, not what it computes.
_NOT_RESULTS = {"command", "out", "resume", "force", "quiet", "workers", "scheduler", "stepper",
                "debug",
                "loop"}  # "loop": the step engine's flag in folders written before --stepper


class FolderError(Exception):
    """A folder another process writes (``busy``), or holding an earlier result."""

    def __init__(self, message: str, busy: bool = False) -> None:
        super().__init__(message)
        self.busy = busy


def add_folder_flags(p: argparse.ArgumentParser, resume_help: str | None = None) -> None:
    """``--resume`` and ``--force``, which exclude each other (docs/cli.md)."""
    both = p.add_mutually_exclusive_group()
    both.add_argument("--resume", action="store_true",
                      help=resume_help or "continue the earlier result in the folder: what "
                                          "is complete is kept, the rest runs")
    both.add_argument("--force", action="store_true",
                      help="replace the earlier result in the folder: this command's "
                           "earlier files are removed first")


def command_arguments(args: argparse.Namespace) -> dict:
    """What a result depends on among ``args``, as JSON data (a resume must match it)."""
    kept = {k: v for k, v in vars(args).items()
            if k not in _NOT_RESULTS and not k.endswith("_parser") and not callable(v)}
    return json.loads(json.dumps(kept, default=str, sort_keys=True))


def _valid(path: Path) -> bool:
    """The file is whole: JSON parses, PNG ends with its IEND chunk, text ends its line."""
    try:
        if path.is_dir():
            return True
        data = path.read_bytes()
    except OSError:
        return False
    if path.suffix == ".json":
        try:
            json.loads(data)
        except ValueError:
            return False
        return True
    if path.suffix == ".png":
        return data.startswith(b"\x89PNG") and data[-12:-4] == b"\x00\x00\x00\x00IEND"
    return bool(data) and (path.suffix not in (".csv", ".md") or data.endswith(b"\n"))


class OutputFolder:
    """The folder of one command's run: locked, checked, and what its phases finished.

    Use :func:`claim_folder` from a command; :meth:`close` releases it.
    """

    def __init__(self, path: Path, command: str, arguments: dict | None = None, *,
                 resume: bool = False, force: bool = False, phases: int | None = None,
                 check_arguments: bool = True) -> None:
        self.path, self.command, self.arguments = Path(path).absolute(), command, arguments
        self.resume, self.force, self.phases = resume, force, phases
        self.check_arguments = check_arguments
        self.note: Callable[[], str] | None = None  # the command's "what is finished"
        self.finished: list[str] = []  # phases finished (or kept) by this run
        self._guard = threading.Lock()  # phases end on two threads in a reproduction
        self._lock = None

    # -- the lock ---------------------------------------------------------------------
    def open(self) -> OutputFolder:
        """Create and lock the folder, then apply the rule (FolderError: refused)."""
        from filelock import FileLock, Timeout

        self.path.mkdir(parents=True, exist_ok=True)
        lock = FileLock(self.path / LOCK_NAME, timeout=0)
        try:
            lock.acquire()
        except Timeout:
            raise FolderError(f"{self.path} is being written by {self._holder()}; wait "
                              "for it to end or choose another --out", busy=True) from None
        self._lock = lock
        try:
            (self.path / OWNER_NAME).write_text(f"{os.getpid()} {self.command}\n")
            self._apply_rule()
        except BaseException:
            self.close()
            raise
        return self

    def _holder(self) -> str:
        try:
            pid, _, command = (self.path / OWNER_NAME).read_text().strip().partition(" ")
        except OSError:
            return "another process"
        return f"process {pid} (`scara-cosim {command}`)" if pid else "another process"

    def close(self) -> None:
        """Release the lock (a killed process's lock is released by the system)."""
        if self._lock is not None:
            with contextlib.suppress(OSError):
                (self.path / OWNER_NAME).unlink()
            self._lock.release()
            self._lock = None

    # -- the rule ---------------------------------------------------------------------
    def earlier(self) -> list[str]:
        """Names of this command's files in the folder now."""
        names = sorted(p.name for p in self.path.iterdir())
        return [n for n in names
                if any(fnmatch.fnmatchcase(n, pat) for pat in COMMAND_FILES[self.command])]

    def _apply_rule(self) -> None:
        found = self.earlier()
        if found and not (self.resume or self.force):
            shown = ", ".join(found[:3]) + (", ..." if len(found) > 3 else "")
            raise FolderError(f"--out {str(self.path)!r} holds an earlier result of "
                              f"`{self.command}` ({shown}); rerun with --resume to "
                              "continue it or --force to replace it")
        if self.force:
            self._remove(found)
        elif self.resume and self.check_arguments:
            self._check_same_arguments()

    def _remove(self, names: Iterable[str]) -> None:
        for name in names:
            target = self.path / name
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            else:
                target.unlink(missing_ok=True)
        for stale in self.path.glob(".*.tmp"):  # a write_json cut short
            stale.unlink(missing_ok=True)
        shutil.rmtree(self.path / RESUME_DIR, ignore_errors=True)
        record = self._read_record()
        record.pop(self.command, None)
        self._write_record(record)

    def _check_same_arguments(self) -> None:
        before = self._read_record().get(self.command, {}).get("arguments")
        if before is None or self.arguments is None or before == self.arguments:
            return
        changed = sorted(k for k in set(before) | set(self.arguments)
                         if before.get(k) != self.arguments.get(k))
        raise FolderError(f"--resume: {self.path} holds `{self.command}` run with other "
                          f"arguments ({', '.join(changed)} differ); use --force to "
                          "replace it, or the same arguments")

    # -- the record of finished phases -------------------------------------------------
    def _read_record(self) -> dict:
        try:
            data = json.loads((self.path / RECORD_NAME).read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return {}
        return data if isinstance(data, dict) else {}

    def _write_record(self, record: dict) -> None:
        from scara_cosim.sim.result_file import write_json

        write_json(self.path / RECORD_NAME, record)

    def _entry(self, record: dict) -> dict:
        entry = record.setdefault(self.command, {})
        if entry.get("arguments") != self.arguments:  # a new (or --force) run
            entry.clear()
        entry.update(arguments=self.arguments)
        entry.setdefault("phases", {})
        entry.setdefault("complete", False)
        return entry

    def start(self) -> None:
        """A new run (not ``--resume``) forgets what an earlier one of the command finished.

        Nothing is written before a phase ends: a command that fails at once (a scheduler
        that cannot be reached) leaves no record behind.
        """
        with self._guard:
            record = self._read_record()
            entry = record.get(self.command)
            if entry is None or (self.resume and entry.get("arguments") == self.arguments):
                return
            if self.resume:
                entry.clear()
            else:
                record.pop(self.command)
            self._write_record(record)

    def complete_before(self) -> bool:
        """With --resume: the earlier run of these arguments finished and its files are whole."""
        if not self.resume:
            return False
        entry = self._read_record().get(self.command, {})
        files = [f for names in entry.get("phases", {}).values() for f in names]
        return bool(entry.get("complete")) and all(_valid(self.path / f) for f in files)

    def kept(self, phase: str):
        """With --resume: what ``phase`` computed in the earlier run, when it finished and
        every file it wrote is whole; else None (the phase runs again)."""
        if not self.resume:
            return None
        files = self._read_record().get(self.command, {}).get("phases", {}).get(phase)
        saved = self.path / RESUME_DIR / f"{self.command}-{phase}.pickle"
        if files is None or not all(_valid(self.path / f) for f in files):
            return None
        try:
            value = pickle.loads(saved.read_bytes())
        except Exception:  # missing or cut short: the phase runs again
            return None
        with self._guard:
            self.finished.append(phase)
        return value

    def done(self, phase: str, files: Iterable, value=None) -> None:
        """``phase`` finished: its files (paths in the folder) and what it computed."""
        names = sorted({Path(f).name for f in files})
        if value is not None:
            saved = self.path / RESUME_DIR / f"{self.command}-{phase}.pickle"
            saved.parent.mkdir(exist_ok=True)
            tmp = saved.with_name(f".{saved.name}.tmp")
            tmp.write_bytes(pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL))
            os.replace(tmp, saved)
        with self._guard:
            record = self._read_record()
            self._entry(record)["phases"][phase] = names
            self._write_record(record)
            self.finished.append(phase)

    def complete(self) -> None:
        """The command finished: the record says so, the saved phases are dropped."""
        with self._guard:
            record = self._read_record()
            self._entry(record)["complete"] = True
            self._write_record(record)
        shutil.rmtree(self.path / RESUME_DIR, ignore_errors=True)

    def interrupted_line(self) -> str:
        """What Ctrl-C leaves in the folder and how to go on, in one line."""
        where = f"{self.path}{os.sep}"
        if self.note is not None:
            with contextlib.suppress(Exception):
                return f"interrupted: {self.note()} in {where}; rerun with --resume to continue"
        if self.phases and self.phases > 1:
            return (f"interrupted: {len(self.finished)} of {self.phases} phases written to "
                    f"{where}; rerun with --resume to continue")
        if self.earlier():
            return (f"interrupted: `{self.command}` did not finish; its files in {where} are "
                    "incomplete: rerun with --resume to run it again (or --force)")
        return f"interrupted: nothing written to {where}; rerun to start again"


_claims: list[OutputFolder] = []


def claim_folder(parser: argparse.ArgumentParser, args: argparse.Namespace, command: str,
                 **options) -> OutputFolder:
    """Lock ``args.out`` for ``command`` and apply the rule, or exit in one line: 1 for a
    folder another process writes (naming it), 2 for an earlier result refused."""
    folder = OutputFolder(args.out, command, command_arguments(args),
                          resume=getattr(args, "resume", False),
                          force=getattr(args, "force", False), **options)
    try:
        folder.open()
    except FolderError as exc:
        parser.exit(1 if exc.busy else 2, f"{parser.prog}: error: {exc}\n")
    except OSError as exc:
        parser.exit(2, f"{parser.prog}: error: --out {str(folder.path)!r} is not a writable "
                       f"folder: {exc.strerror or exc}\n")
    _claims.append(folder)
    return folder


def one_phase_folder(parser: argparse.ArgumentParser, args: argparse.Namespace, command: str,
                     **options) -> OutputFolder | None:
    """:func:`claim_folder`, and the run started in its record; None when ``--resume``
    finds the command's result complete already (said in one line: nothing runs)."""
    folder = claim_folder(parser, args, command, **options)
    if folder.complete_before():
        print(f"scara-cosim: {folder.path} holds the complete result of `{command}` with "
              "these arguments already; nothing ran (--force runs it again)", file=sys.stderr)
        return None
    if folder.phases is None:
        folder.start()  # a command of phases (reproduce) starts its record itself
    return folder


def finish_phase(folder: OutputFolder, files) -> None:
    """A one-phase command's files are written: its folder's record says it is complete."""
    folder.done(folder.command, files)
    folder.complete()


def release_folders() -> None:
    """Release every folder claimed in this process (main() calls it on its way out)."""
    while _claims:
        _claims.pop().close()


def interrupted_line() -> str:
    """The one line of a command that Ctrl-C stopped."""
    if _claims:
        try:
            return f"scara-cosim: {_claims[-1].interrupted_line()}"
        except Exception:  # a folder that went away meanwhile: say less, never fail here
            return f"scara-cosim: interrupted: see {_claims[-1].path}"
    return "scara-cosim: interrupted; nothing was written"


class CommandSession:
    """One command's run: Ctrl-C ends it with one line and exit 130 (:attr:`code`), and
    every folder it claimed is released whatever happens.

    ``standalone``: the process ends with the command (the console script), so a late
    Ctrl-C is ignored rather than breaking the exit handlers; a caller of ``main()``
    gets its own SIGINT handler back.
    """

    def __init__(self, standalone: bool) -> None:
        self.standalone, self.code, self._previous = standalone, None, None

    def __enter__(self) -> CommandSession:
        from scara_cosim.engine.interrupts import install_sigint_handler, interrupt_requested

        interrupt_requested.clear()  # main() may run more than once in a process (tests)
        self._previous = install_sigint_handler()
        return self

    def __exit__(self, kind, error, trace) -> bool:
        interrupted = kind is not None and issubclass(kind, KeyboardInterrupt)
        if interrupted:
            # the engines, the drawing process and the phases closed on the way here
            print(interrupted_line(), file=sys.stderr)
            self.code = 130
        release_folders()
        if self._previous is not None:
            signal.signal(signal.SIGINT, signal.SIG_IGN if self.standalone else self._previous)
        return interrupted


def _interrupted_while_loading(signum, frame) -> None:
    """Ctrl-C before main() can answer it: nothing ran yet, so one line and exit 130."""
    os.write(2, b"scara-cosim: interrupted; nothing was written\n")
    os._exit(130)


def answer_ctrl_c_while_loading(module: str) -> None:
    """In the command line's own process (the console script, ``python -m``), Ctrl-C
    while the CLI's modules load is one line too, not a traceback.

    A process spawned by it (a Dask worker re-importing the parent's main module with
    its argv) ignores SIGINT already and keeps doing so.
    """
    import multiprocessing

    own = module == "__main__" or Path(sys.argv[0]).name == "scara-cosim"
    if own and multiprocessing.parent_process() is None \
            and signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _interrupted_while_loading)
