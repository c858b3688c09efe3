"""``load_results``: any result folder the commands write, or one run JSON, read back into typed records."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from scara_cosim.study.experiments import log_file_name

from scara_cosim.app.results.records import (INDEXES, Analysis, FpSearch, Results,
                                             ResultsError, Run, SweepResults, TunedController,
                                             Tuning)

__all__ = ["load_results", "RESULT_FILES"]

#: The files that tell a folder's kind, in the order they are looked for; a folder with
#: none of them is no result folder.
RESULT_FILES = ("tune.json", "sweep.json", "table1.json", "experiment2.json",
                "robustness.json", "poles.json", "forensics.json")
#: A run file's experiment and the prefix of its CSV logs (the writers' names).
_RUN_FILES = {"table1.json": ("experiment 1", "experiment1"),
              "experiment2.json": ("experiment 2", "experiment2"),
              "probes.json": ("probe", None)}
#: A run file's field of :class:`Results`.
_FIELDS = {"table1.json": "experiment1", "experiment2.json": "experiment2",
           "probes.json": "probes"}
_INDEX_NAMES = tuple(dict.fromkeys(name for name, _ in INDEXES))


def load_results(path: str | Path) -> Results:
    """Read a result folder of any command, or one run JSON, back into typed records.

    Parameters
    ----------
    path : str or Path
        A folder written by ``reproduce``, ``experiment``, ``robustness``, ``analyse``,
        ``forensics``, ``sweep run`` or ``tune``, or one file: a run result (``run
        --json``; a CSV of the same name beside it is read as its signal log), or one
        of the folder's files (``table1.json``, ...), read alone.

    Returns
    -------
    Results
        Its ``kind`` and what the folder holds: runs (:class:`Run`, with their gains,
        plant, status, indexes and signal log), FP searches, the analysis, a sweep's
        rows, a tuning's trials.

    Raises
    ------
    ResultsError
        A path that does not exist, a folder of no known kind, or a damaged file: the
        message names the file and what is wrong.

    See Also
    --------
    scara_cosim.app.results.compare_results : two results side by side.

    Examples
    --------
    >>> import json, pathlib, tempfile
    >>> from scara_cosim.app.results import load_results
    >>> run = {"controller": "pd", "t_end": 2.0, "dt": 0.001, "status": "ok", "fp": 1.0,
    ...        "t_perturb": 0.0, "ise": {"x": 0.01, "y": 0.02},
    ...        "itse": {"x": 0.001, "y": 0.002}, "gains": {"kp": [40.0, 40.0]}}
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "run.json"
    >>> _ = path.write_text(json.dumps(run))
    >>> results = load_results(path)
    >>> results.kind, results.runs["pd"].gains["kp"], results.runs["pd"].index("ise", "y")
    ('run', (40.0, 40.0), 0.02)
    """
    path = Path(path)
    if path.is_file():
        return _one_file(path)
    if not path.is_dir():
        raise ResultsError(f"{path}: no such file or folder")
    kind = _kind(path)
    if kind == "tune":
        return Results(path, kind, tuning=_tuning(path / "tune.json"))
    if kind == "sweep":
        return Results(path, kind, sweep=_sweep(path))
    found = {name: _runs(path / name, *_RUN_FILES[name]) for name in _RUN_FILES
             if (path / name).exists()}
    uncertainty = path / "uncertainty"
    return Results(path, kind, experiment1=found.get("table1.json", {}),
                   experiment2=found.get("experiment2.json", {}),
                   probes=found.get("probes.json", {}),
                   searches=_searches(path / "robustness.json"),
                   analysis=_analysis(path),
                   sweep=_sweep(uncertainty) if (uncertainty / "sweep.json").exists() else None,
                   forensics=_json(path / "forensics.json") if (
                       path / "forensics.json").exists() else None)


def _kind(folder: Path) -> str:
    """What wrote the folder: reproduce when its record says so (an interrupted one has
    no report yet) or a report is beside table1.json, else the files it holds."""
    names = {p.name for p in folder.iterdir()}
    record = folder / ".scara-cosim.json"  # the output folder's record, by command
    if ("report.html" in names and "table1.json" in names) or (
            record.exists() and "reproduce" in _mapping(record, _json(record), "the record")):
        return "reproduce"
    kinds = {"tune.json": "tune", "sweep.json": "sweep", "table1.json": "experiment",
             "experiment2.json": "experiment", "robustness.json": "robustness",
             "poles.json": "analyse", "forensics.json": "forensics"}
    for name in RESULT_FILES:
        if name in names:
            return kinds[name]
    raise ResultsError(f"{folder}: no result of scara-cosim here (none of "
                       f"{', '.join(RESULT_FILES)})")


def _one_file(path: Path) -> Results:
    """A run JSON (with a CSV of its name beside it), or one file of a result folder."""
    if path.name in _RUN_FILES:
        return Results(path, "experiment",
                       **{_FIELDS[path.name]: _runs(path, *_RUN_FILES[path.name])})
    if path.name == "robustness.json":
        return Results(path, "robustness", searches=_searches(path))
    if path.name == "tune.json":
        return Results(path, "tune", tuning=_tuning(path))
    data = _json(path)
    if not (isinstance(data, Mapping) and "status" in data and "controller" in data):
        raise ResultsError(f"{path}: not a result file of scara-cosim (a run result has "
                           "'controller' and 'status'; a folder's files are "
                           f"{', '.join(RESULT_FILES)})")
    csv = path.with_suffix(".csv")
    run = _run(str(data["controller"]), data, "run", path, csv if csv.exists() else None)
    return Results(path, "run", runs={run.key: run})


def _json(path: Path) -> Any:
    """The file's JSON (NaN allowed, as the writers write it), or ResultsError naming it."""
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ResultsError(f"{path}: cannot be read: {exc.strerror or exc}") from None
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ResultsError(f"{path}: not JSON ({exc})") from None


def _mapping(path: Path, data: Any, what: str) -> Mapping:
    if not isinstance(data, Mapping):
        raise ResultsError(f"{path}: {what} is a {type(data).__name__}, not an object")
    return data


def _runs(path: Path, experiment: str, csv_prefix: str | None) -> dict[str, Run]:
    """Every run of a run file, each with its CSV log when the folder has one."""
    data = _mapping(path, _json(path), "the file")
    runs = {}
    for key, entry in data.items():
        log = None
        if csv_prefix is not None:
            # the name the writer recorded; a folder written before it did: the key's
            named = entry.get("log") if isinstance(entry, Mapping) else None
            log = path.parent / (named if isinstance(named, str) and Path(named).name == named
                                 else log_file_name(csv_prefix, key))
        runs[key] = _run(key, entry, experiment, path, log if log and log.exists() else None)
    return runs


def _tuple(value: Any) -> Any:
    return tuple(_tuple(v) for v in value) if isinstance(value, list) else value


def _run(key: str, entry: Any, experiment: str, path: Path, log_path: Path | None) -> Run:
    """One run result (docs/result-files.md#run-result) as a :class:`Run`."""
    entry = _mapping(path, entry, f"entry {key!r}")
    missing = [k for k in ("controller", "status", "t_end", "dt") if k not in entry]
    if missing:
        raise ResultsError(f"{path}: entry {key!r} is not a run result (no "
                           f"{', '.join(repr(k) for k in missing)})")
    for name in _INDEX_NAMES:
        value = entry.get(name)
        if not (value is None or isinstance(value, (int, float, Mapping))):
            raise ResultsError(f"{path}: entry {key!r}: {name} is {value!r}, not a number")
    plant = {"fp": entry.get("fp", 1.0), "t_perturb": entry.get("t_perturb", 0.0),
             **entry.get("plant", {})}
    return Run(key=key, experiment=experiment, controller=str(entry["controller"]),
               gains={k: _tuple(v) for k, v in entry.get("gains", {}).items()}, plant=plant,
               status=str(entry["status"]), reason=entry.get("reason", ""),
               t_fail=entry.get("t_fail"), t_end=entry["t_end"], dt=entry["dt"],
               indexes={n: entry[n] for n in _INDEX_NAMES if n in entry},
               log=_csv(log_path) if log_path is not None else None, data=entry)


def _csv(path: Path):
    """A signal log as a DataFrame, or ResultsError naming the file."""
    import pandas as pd

    try:
        frame = pd.read_csv(path)
    except (OSError, ValueError, pd.errors.ParserError) as exc:
        raise ResultsError(f"{path}: not a signal log ({exc})") from None
    missing = [c for c in ("time", "x", "y", "ex", "ey") if c not in frame.columns]
    if missing:
        raise ResultsError(f"{path}: not a signal log (no column {', '.join(missing)})")
    return frame


def _searches(path: Path) -> dict[str, FpSearch]:
    """robustness.json's searches by key; none when the folder has no such file."""
    import pandas as pd

    if not path.exists():
        return {}
    found = {}
    for key, entry in _mapping(path, _json(path), "the file").items():
        entry = _mapping(path, entry, f"entry {key!r}")
        if "status" not in entry or "controller" not in entry:
            raise ResultsError(f"{path}: entry {key!r} is not an FP search (no 'status' "
                               "or 'controller')")
        found[key] = FpSearch(
            key=key, controller=str(entry["controller"]), status=str(entry["status"]),
            fp_tolerated=entry.get("fp_tolerated"), fp_failed=entry.get("fp_failed"),
            paper_fp=entry.get("paper_fp"),
            gains={k: _tuple(v) for k, v in entry.get("gains", {}).items()},
            evaluations=pd.DataFrame(entry.get("evaluations", []),
                                     columns=["fp", "tolerated", "why", "status", "t_fail",
                                              "max_error"]),
            data=entry)
    return found


def _analysis(folder: Path) -> Analysis | None:
    """poles.json and sampled.json, complex numbers as complex; None without poles.json."""
    import pandas as pd

    if not (folder / "poles.json").exists():
        return None
    poles = _mapping(folder / "poles.json", _json(folder / "poles.json"), "the file")
    sampled = (_mapping(folder / "sampled.json", _json(folder / "sampled.json"), "the file")
               if (folder / "sampled.json").exists() else {})
    try:
        nominal = {key: tuple(tuple(complex(*p) for p in point) for point in entry["poles"])
                   for key, entry in poles.get("nominal", {}).items()}
        limits = sampled.get("limit_table")
        return Analysis(surface=poles.get("surface", {}), nominal_poles=nominal,
                        fp_table=pd.DataFrame(poles.get("fp_table", [])),
                        limit_table=None if limits is None else pd.DataFrame(limits),
                        poles=poles, sampled=sampled)
    except (KeyError, TypeError, ValueError) as exc:
        raise ResultsError(f"{folder / 'poles.json'}: not the analysis's poles "
                           f"({type(exc).__name__}: {exc})") from None


def _sweep(folder: Path) -> SweepResults:
    """A sweep folder: its manifest, summary and table of runs."""
    from scara_cosim.sweep.store import read_runs

    manifest = _mapping(folder / "sweep.json", _json(folder / "sweep.json"), "the manifest")
    summary = (_json(folder / "summary.json") if (folder / "summary.json").exists() else {})
    if not (folder / "runs").is_dir():
        raise ResultsError(f"{folder}: a sweep folder without its table of runs (runs/)")
    try:
        rows = read_runs(folder)
    except (OSError, KeyError, ValueError) as exc:
        raise ResultsError(f"{folder / 'runs'}: the table of runs cannot be read "
                           f"({type(exc).__name__}: {exc})") from None
    return SweepResults(folder, str(manifest.get("name", "")), rows, summary, manifest)


def _tuning(path: Path) -> Tuning:
    """tune.json, each controller's trials as a DataFrame."""
    data = _mapping(path, _json(path), "the file")
    try:
        controllers = {key: _tuned(key, entry) for key, entry in data["controllers"].items()}
        return Tuning(str(data["name"]), str(data["objective"]), int(data["budget"]),
                      controllers, data)
    except (KeyError, TypeError, AttributeError, ValueError) as exc:
        raise ResultsError(f"{path}: not a tuning result ({type(exc).__name__}: {exc})") from None


def _tuned(key: str, entry: Mapping) -> TunedController:
    import pandas as pd

    rows = []
    for trial in entry["trials"]:
        row = {k: trial.get(k) for k in ("number", "value", "status", "feasible",
                                         "robustness", "success")}
        indexes = trial.get("indexes") or {}
        row.update(ise=indexes.get("ise"), itse=indexes.get("itse"))
        for name, value in trial.get("gains", {}).items():
            if isinstance(value, list):
                row.update({f"{name}_{i}": v for i, v in enumerate(value, 1)})
            else:
                row[name] = value
        rows.append(row)
    return TunedController(key, pd.DataFrame(rows), entry.get("best"),
                           tuple(entry.get("pareto", ())), entry.get("paper"))
