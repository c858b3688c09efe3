"""Two results side by side: per group, controller and index the values of A and B and the difference in %."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

from scara_cosim.app.report_page.formatting import num, percent_difference
from scara_cosim.app.results.records import INDEXES, Results, ResultsError, Run

__all__ = ["Comparison", "compare_results", "index_label", "gains_text"]

#: What a comparison is made of, in the order of the page; groups of runs first.
RUN_GROUPS = ("experiment 1", "experiment 2", "probe", "run")


def index_label(name: str, component: str | None) -> str:
    """An index as the tables name it: "ISE x", "peak_norm", "effort tau1"."""
    short = name.upper() if name in ("ise", "itse", "iae", "itae") else name
    return short if component is None else f"{short} {component}"


@dataclasses.dataclass(frozen=True, eq=False)
class Comparison:
    """What ``compare`` shows of two results.

    Attributes
    ----------
    a, b : Results
        The two results, as read.
    rows : tuple of dict
        One per group, controller and index both have: ``group``, ``key``, ``index``,
        ``a``, ``b`` and ``difference_percent`` (100 (b - a) / a; None when either is
        missing or a is 0).
    only_in_a, only_in_b : mapping of str to tuple of str
        Group to the keys that only one of them has.
    runs : mapping
        Group to key to {"a", "b"}: each side's ``status`` and ``gains`` (None on the
        side without the run).
    overlays : mapping
        Group to key to the pair of signal logs (A's, B's) where both sides have one.
    """

    a: Results
    b: Results
    rows: tuple[dict, ...]
    only_in_a: Mapping[str, tuple[str, ...]]
    only_in_b: Mapping[str, tuple[str, ...]]
    runs: Mapping[str, Mapping[str, Mapping[str, Any]]]
    overlays: Mapping[str, Mapping[str, tuple]]

    def to_dict(self) -> dict:
        """compare.json (docs/result-files.md#comparejson)."""
        groups = {}
        for row in self.rows:
            groups.setdefault(row["group"], []).append(
                {k: v for k, v in row.items() if k != "group"})
        return {"a": {"path": str(self.a.path), "kind": self.a.kind},
                "b": {"path": str(self.b.path), "kind": self.b.kind},
                "compared": groups,
                "only_in_a": {g: list(k) for g, k in self.only_in_a.items() if k},
                "only_in_b": {g: list(k) for g, k in self.only_in_b.items() if k},
                "runs": {g: {k: dict(v) for k, v in runs.items()}
                         for g, runs in self.runs.items()}}

    def lines(self) -> list[str]:
        """The terminal's table: one line per group, controller and index, aligned, then
        the controllers only one side has."""
        table = [("group", "controller", "index", "A", "B", "B vs A")]
        table += [(r["group"], r["key"], r["index"], num(r["a"]), num(r["b"]),
                   percent_difference(r["b"], r["a"])) for r in self.rows]
        widths = [max(len(row[i]) for row in table) for i in range(6)]
        out = ["  ".join(c.ljust(w) if i < 3 else c.rjust(w)
                         for i, (c, w) in enumerate(zip(row, widths))).rstrip()
               for row in table]
        for group, runs in self.runs.items():
            for key, sides in runs.items():
                a, b = sides["a"], sides["b"]
                # a file written before result files recorded gains has none to differ
                if a and b and a["gains"] and b["gains"] and a["gains"] != b["gains"]:
                    out.append(f"{group}: {key}: gains: A {gains_text(a)}; B {gains_text(b)}")
                if a and b and a["status"] != b["status"]:
                    out.append(f"{group}: {key}: status A {a['status']}, B {b['status']}")
        for side, only in (("A", self.only_in_a), ("B", self.only_in_b)):
            out += [f"{group}: only in {side}: {', '.join(keys)}"
                    for group, keys in only.items() if keys]
        return out


def gains_text(side: dict | None) -> str:
    """One side's gains in words: "kp = (40, 40), kv = (10, 10)"; "-" without the run."""
    if side is None:
        return "-"
    gains = side["gains"]
    if not gains:
        return "(not recorded)"
    return ", ".join(f"{k} = {_gain(v)}" for k, v in gains.items())


def _gain(value) -> str:
    """A gain as the page writes it: a pair as (joint 1, joint 2), 4 significant digits."""
    if isinstance(value, list):
        return "(" + ", ".join(_gain(v) for v in value) + ")"
    return num(value) if isinstance(value, (int, float)) else str(value)


def _difference(a: float | None, b: float | None) -> float | None:
    if a is None or b is None or a == 0 or not (math.isfinite(a) and math.isfinite(b)):
        return None
    return 100.0 * (b - a) / a


def _run_values(run: Run) -> dict[str, float | None]:
    return {index_label(n, c): run.index(n, c) for n, c in INDEXES
            if n in run.indexes}


def _values(res: Results) -> dict[str, dict[str, dict[str, float | None]]]:
    """Group to key to index to value: everything of ``res`` a comparison reads."""
    out: dict[str, dict] = {g: {k: _run_values(r) for k, r in runs.items()}
                            for g, runs in res.run_groups().items()}
    if res.searches:
        out["FP search"] = {k: {"tolerated FP": s.fp_tolerated, "failed FP": s.fp_failed}
                            for k, s in res.searches.items()}
    if res.analysis is not None and len(res.analysis.fp_table):
        out["linear analysis"] = {
            row["controller"]: {"linear FP limit": row.get("linear_limit"),
                                "linear FP stable": row.get("linear_fp_stable")}
            for row in res.analysis.poles.get("fp_table", [])}
    if res.sweep is not None and res.sweep.summary.get("controllers"):
        out["sweep"] = {c["key"]: {"P(success)": c["p_success"],
                                   "ISE median": c["ise"]["median"], "ISE p90": c["ise"]["p90"]}
                        for c in res.sweep.summary["controllers"]}
    if res.tuning is not None:
        out["tune"] = {k: {"best objective": (t.best or {}).get("value"),
                           "best tolerated FP": (t.best or {}).get("fp_tolerated")}
                       for k, t in res.tuning.controllers.items()}
    return out


#: A group in the words of "A holds ...".
_HOLDS = {"probe": "probes", "run": "a run", "FP search": "the FP search",
          "linear analysis": "the linear analysis", "sweep": "a sweep", "tune": "a tuning"}


def _listed(groups: Mapping) -> str:
    return ", ".join(_HOLDS.get(g, g) for g in groups) or "nothing comparable"


def _pair_single_runs(a: dict, b: dict) -> None:
    """Two run files of different controllers are still one run against the other."""
    runs_a, runs_b = a.get("run", {}), b.get("run", {})
    if len(runs_a) == 1 and len(runs_b) == 1 and runs_a.keys() != runs_b.keys():
        (ka, va), (kb, vb) = next(iter(runs_a.items())), next(iter(runs_b.items()))
        a["run"], b["run"] = {f"{ka} / {kb}": va}, {f"{ka} / {kb}": vb}


def compare_results(a: Results, b: Results) -> Comparison:
    """A against B: every index of every controller both have, per group of results.

    Raises
    ------
    ResultsError
        When A and B have no group in common (e.g. a sweep against an experiment).
    """
    values_a, values_b = _values(a), _values(b)
    _pair_single_runs(values_a, values_b)
    common = [g for g in values_a if g in values_b]
    if not common:
        raise ResultsError(
            f"nothing to compare: {a.path} ({a.kind}) holds {_listed(values_a)}, {b.path} "
            f"({b.kind}) holds {_listed(values_b)}")
    rows, only_a, only_b = [], {}, {}
    for group in common:
        ga, gb = values_a[group], values_b[group]
        only_a[group] = tuple(k for k in ga if k not in gb)
        only_b[group] = tuple(k for k in gb if k not in ga)
        for key in (k for k in ga if k in gb):
            for index in dict.fromkeys([*ga[key], *gb[key]]):
                va, vb = ga[key].get(index), gb[key].get(index)
                rows.append({"group": group, "key": key, "index": index, "a": va, "b": vb,
                             "difference_percent": _difference(va, vb)})
    runs, overlays = _runs_side_by_side(a, b, common)
    return Comparison(a, b, tuple(rows), only_a, only_b, runs, overlays)


def _runs_side_by_side(a: Results, b: Results, common: list[str]) -> tuple[dict, dict]:
    """Each run's status and gains on both sides, and the log pairs to overlay."""
    groups_a, groups_b = a.run_groups(), b.run_groups()
    runs: dict = {}
    overlays: dict = {}
    for group in (g for g in RUN_GROUPS if g in common):
        ra, rb = dict(groups_a[group]), dict(groups_b[group])
        if group == "run" and len(ra) == len(rb) == 1 and ra.keys() != rb.keys():
            key = f"{next(iter(ra))} / {next(iter(rb))}"
            ra, rb = {key: next(iter(ra.values()))}, {key: next(iter(rb.values()))}
        side = {k: {"a": _side(ra.get(k)), "b": _side(rb.get(k))}
                for k in dict.fromkeys([*ra, *rb])}
        runs[group] = side
        pairs = {k: (ra[k].log, rb[k].log) for k in ra
                 if k in rb and ra[k].log is not None and rb[k].log is not None}
        if pairs:
            overlays[group] = pairs
    return runs, overlays


def _side(run: Run | None) -> dict | None:
    if run is None:
        return None
    return {"status": run.status, "gains": {k: list(v) if isinstance(v, tuple) else v
                                            for k, v in run.gains.items()}}
