"""One tuning study from its spec to tune.json: each controller's trials on one engine, the best gains per controller."""

from __future__ import annotations

from pathlib import Path

from ..engine import Engine
from ..fmi import resolve_fmu
from ..sim.result_file import write_json
from ..study import ControllerSpec
from ..study.context import ProgressFactory, RunContext
from ..study.paper import PAPER_WITHOUT_GAINS
from .report import write_tune_report
from .rerun import rerun_argv
from .search import (STORAGE_NAME, TuneError, Trial, evaluate_gains, fp_search_on_worker,
                     pareto_front, tune_controller)
from .spec import TuneSpec

__all__ = ["RESULT_NAME", "best_trial", "run_tuning"]

#: The study's results under the output folder (docs/tuning.md).
RESULT_NAME = "tune.json"


def best_trial(trials: list[Trial]) -> Trial | None:
    """The feasible trial with the smallest objective among those whose run completed."""
    return min((t for t in trials if t.value is not None and t.feasible),
               key=lambda t: t.value, default=None)


def _one_number(value):
    """A gain as a trial's gains are: one number when it is the same on both joints."""
    if isinstance(value, (int, float)):
        return float(value)
    values = [float(v) for v in value]
    return values[0] if len(set(values)) == 1 else values


def _untuned_gains(spec: TuneSpec, controller: ControllerSpec) -> dict:
    """The values the spec's tuned gains have before tuning, and where they come from: the
    paper, our choice where the paper prints none, or the defaults of a law not the paper's."""
    tuned = {g.name for g in spec.gains[controller.key]}
    gains = {name: _one_number(value) for name, value in controller.build().gains().items()
             if name in tuned}
    if not controller.paper:
        return {"gains": gains, "gains_from": "defaults"}
    return {"gains": gains,
            "gains_from": "ours" if controller.key in PAPER_WITHOUT_GAINS else "paper"}


def _check_folder(out: Path, resume: bool) -> None:
    if (out / STORAGE_NAME).exists() and not resume:
        raise TuneError(f"{out} already holds a tuning study ({STORAGE_NAME}); rerun with "
                        "--resume to continue it, or choose another --out")


def _tolerated_fps(spec: TuneSpec, results: dict, run: RunContext) -> None:
    """The FP search's tolerated FP of the paper's and of the best gains of every
    controller tuned so far, with the spec's torque limits, as one batch on the engine."""
    from ..study.experiments import ship_controller_fmus

    todo = [(key, which) for key, found in results.items() for which in ("paper", "best")
            if found.get(which) is not None and "fp_tolerated" not in found[which]]
    controllers = {s.key: s for s in spec.controllers}
    items = [(controllers[key].controller,
              {**dict(controllers[key].gains), **results[key][which]["gains"]}, spec.quick,
              spec.tau, controllers[key].variable_map) for key, which in todo]
    engine = run.engine
    shipped = ship_controller_fmus(engine, (c.controller for c in spec.controllers))
    found = engine.map(fp_search_on_worker, items, engine.register_fmu(run.fmu), shipped,
                       progress=run.bar("tune: FP searches", "searches"))
    for (key, which), fp in zip(todo, found):
        results[key][which]["fp_tolerated"] = fp


def run_tuning(spec: TuneSpec, out: Path, *, workers: int = 2, scheduler: str | None = None,
               resume: bool = False, budget: int | None = None,
               fmu: str | None = None, progress: ProgressFactory | None = None) -> dict:
    """Tune every controller of ``spec`` in ``out`` and write tune.json; returns its content.

    ``progress(label, unit)`` makes the progress callback of each part: each
    controller's trials (done of the budget), then the FP searches.

    Raises
    ------
    TuneError
        If ``out`` holds a study and ``resume`` is not given (nothing runs).
    """
    out = Path(out)
    _check_folder(out, resume)
    out.mkdir(parents=True, exist_ok=True)
    fmu = str(resolve_fmu(fmu))  # before a cluster starts: a bad FMU fails at once
    results = {}
    with Engine.for_batch(workers, scheduler) as engine:
        run = RunContext.create(engine, fmu=fmu, progress=progress)
        for controller in spec.controllers:
            trials = tune_controller(spec, controller.key, out, engine, fmu, budget,
                                     run.bar(f"tune {controller.key}", "trials"))
            best = best_trial(trials)
            results[controller.key] = {
                "trials": [{**t.__dict__, "feasible": t.feasible} for t in trials],
                "best": None if best is None else {
                    "number": best.number, "gains": best.gains, "value": best.value,
                    "rerun": rerun_argv(spec, controller.key, best.gains)},
                "pareto": [t.number for t in pareto_front(trials)],
                # the untuned gains through the same evaluation, outside the budget
                "paper": None if spec.objective == "surface" else
                {**evaluate_gains(spec, controller.key, {}, engine, fmu),
                 **_untuned_gains(spec, controller)}}
        if spec.objective != "surface":
            _tolerated_fps(spec, results, run)
    data = {"name": spec.name, "objective": spec.objective, "seed": spec.seed,
            "budget": spec.budget if budget is None else budget,
            "tau": None if spec.tau is None else list(spec.tau), "controllers": results}
    write_json(out / RESULT_NAME, data)  # whole or absent, whatever cuts the command
    write_tune_report(out, data)
    return data
