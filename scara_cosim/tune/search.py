"""The tuning search: Optuna's ask-and-tell, trials evaluated in batches of experiment-1 runs on the engine, the study kept in SQLite under the output folder."""

from __future__ import annotations

import dataclasses
import math
import statistics
from collections.abc import Callable
from pathlib import Path

from ..engine import Engine
from ..study import ExperimentRun, ToleranceCriterion, experiment
from ..study.experiments import TOLERATED_ERROR
from .spec import GainRange, TuneSpec, law_gains

__all__ = ["STORAGE_NAME", "CONSTRAINT_NAMES", "TuneError", "Trial", "RunOutcome", "distributions",
           "trial_tasks", "constraint_values", "trial_value", "surface_value",
           "robustness_value", "success_points", "tune_controller",
           "pareto_front", "evaluate_gains", "indexes", "fp_search_on_worker"]

#: The Optuna storage under the output folder: every trial, finished or not.
STORAGE_NAME = "study.db"
#: The names of a trial's constraint values, in :func:`constraint_values`' order.
CONSTRAINT_NAMES = ("fp_tolerated", "success")


class TuneError(ValueError):
    """A tuning that cannot start: a folder that holds another study without --resume."""


@dataclasses.dataclass(frozen=True)
class Trial:
    """One finished trial: its gains, the objective, the run's status."""

    number: int
    gains: dict
    value: float | None
    status: str
    constraints: list = dataclasses.field(default_factory=list)
    robustness: float | None = None    # the second objective of a two-objective study
    success: float | None = None       # P(success) over the uncertainty spec's runs
    indexes: dict = dataclasses.field(default_factory=dict)   # experiment 1's ise, itse

    @property
    def feasible(self) -> bool:
        """Every constraint met (Optuna's convention: each value <= 0)."""
        return all(c <= 0.0 for c in self.constraints)


@dataclasses.dataclass(frozen=True)
class RunOutcome:
    """What a trial keeps of one run. It is made on the worker, so the run's signal log
    (tens of MB for experiment 2) never crosses to the client."""

    status: str
    ise: float | None       # experiment 1's ISE_x + ISE_y; None if the run did not complete
    itse: float | None
    tolerated: bool | None  # experiment 2 (a run with a perturbation): the FP search's verdict
    max_error: float = math.nan   # its largest error norm after the perturbation

    @classmethod
    def of(cls, result) -> RunOutcome:
        """The outcome of a finished run (:class:`~scara_cosim.sim.RunResult`)."""
        m = result.metrics
        complete = result.status == "ok" and m is not None
        tolerated, max_error = None, math.nan
        if result.t_perturb > 0.0:
            tolerated, _, max_error = ToleranceCriterion().judge(result, result.t_perturb)
        return cls(result.status, float(m.ise_x + m.ise_y) if complete else None,
                   float(m.itse_x + m.itse_y) if complete else None, tolerated,
                   float(max_error))


def distributions(gains: tuple[GainRange, ...]) -> dict:
    """Optuna's distribution of each tuned gain."""
    import optuna

    return {name: optuna.distributions.FloatDistribution(g.low, g.high, log=g.scale == "log")
            for g in gains for name in g.sampled}


def trial_tasks(spec: TuneSpec, key: str, params: dict, fmu: str) -> list[ExperimentRun]:
    """The runs that evaluate one trial: experiment 1 with the trial's gains, and
    experiment 2 at the constraint's FP when the spec has one."""
    controller = next(s for s in spec.controllers if s.key == key)
    gains = {**dict(controller.gains), **params}
    one = experiment(1, spec.quick)
    mapped = controller.variable_map
    tasks = [ExperimentRun(controller.controller, one.t_end, gains=gains, fmu=fmu,
                           variable_map=mapped)]
    if spec.fp_tolerated is not None:
        two = experiment(2, spec.quick)
        tasks.append(ExperimentRun(controller.controller, two.t_end, fp=spec.fp_tolerated,
                                   t_perturb=two.t_perturb, gains=gains, fmu=fmu,
                                   variable_map=mapped))
    return tasks


def _fp_constraint(outcome: RunOutcome) -> float:
    max_error = outcome.max_error
    if not math.isfinite(max_error) or (not outcome.tolerated and max_error < TOLERATED_ERROR):
        return 1.0
    return max_error / TOLERATED_ERROR - 1.0


def constraint_values(spec: TuneSpec, results, success: float | None = None) -> list[float]:
    """Optuna's constraint values of a trial (<= 0: met), in :data:`CONSTRAINT_NAMES`'
    order for those the spec has. The FP constraint: the error norm after the perturbation
    over the tolerated error, minus 1 (1 when the run is not tolerated for another
    reason). The success constraint: the required probability minus the trial's."""
    measure = {"fp_tolerated": lambda: _fp_constraint(results[1]),
               "success": lambda: spec.success[1] - success}
    return [measure[name]() for name in _constraint_names(spec)]


def _constraint_names(spec: TuneSpec) -> list[str]:
    """The spec's constraints, in :data:`CONSTRAINT_NAMES`' order."""
    present = {"fp_tolerated": spec.fp_tolerated is not None, "success": spec.success is not None}
    return [name for name in CONSTRAINT_NAMES if present[name]]


def _objective(spec: TuneSpec, outcomes: list[RunOutcome], uncertain: tuple | None):
    """The objective of a trial's runs (``uncertain``: P(success), median ISE); None when
    it cannot be had."""
    if spec.objective == "median_ise":
        return uncertain[1] if math.isfinite(uncertain[1]) else None
    return trial_value(spec, outcomes[0])


def success_points(spec: TuneSpec, key: str, params: dict) -> tuple:
    """The uncertainty spec's runs of ``key`` with the trial's gains: its setup and points."""
    from ..sweep import SweepSetup, plan_runs

    mapped = next(s for s in spec.controllers if s.key == key).variable_map
    sweep = dataclasses.replace(spec.success[0], controllers=(key,),
                                gains=((key, tuple(params.items())),), gain_grid=(),
                                maps=((key, mapped),) if mapped else ())
    return SweepSetup.from_spec(sweep), tuple(plan_runs(sweep))


def _success_on_worker(item, handle) -> tuple[bool, float]:
    """(succeeded, ISE_x + ISE_y, infinite for a run that did not complete) of one run."""
    from ..sweep.execute import run_point

    setup, point = item
    row = run_point(setup, point, handle.context())
    complete = row["ise_x"] is not None and row["status"] in ("ok", "off-track")
    return row["status"] == "ok", (row["ise_x"] + row["ise_y"]) if complete else math.inf


def trial_value(spec: TuneSpec, outcome: RunOutcome) -> float | None:
    """The objective of a finished run; None when it did not complete."""
    value = outcome.ise if spec.objective == "ise" else outcome.itse
    return value if value is not None and math.isfinite(value) else None


def surface_value(spec: TuneSpec, key: str, params: dict) -> float:
    """The surface objective: relative squared distance of joint 1's (zeta, omega_n) from
    the target."""
    from scara_cosim.analysis import analyse_surface, surface_gains

    controller = next(s for s in spec.controllers if s.key == key).with_gains(**params)
    found = analyse_surface(**surface_gains(controller.build()))
    zeta, omega_n = spec.target
    return ((found.zeta - zeta) / zeta) ** 2 + ((found.omega_n - omega_n) / omega_n) ** 2


def _sampler(spec: TuneSpec, asked: int):
    """The sampler for the next batch, seeded by the spec's seed and the trials asked so
    far: the trials are a function of the study's history alone, so a study resumed after
    a kill proposes new gains, not the first ones again, and the same ones an unbroken
    study would have."""
    import numpy as np
    import optuna

    seed = int(np.random.SeedSequence([spec.seed, asked]).generate_state(1)[0])
    if spec.sampler == "cmaes":
        return optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    if spec.sampler == "nsga2":
        return optuna.samplers.NSGAIISampler(seed=seed, population_size=max(4, spec.batch))
    return optuna.samplers.TPESampler(seed=seed, n_startup_trials=min(10, spec.budget))


def _study(spec: TuneSpec, key: str, storage: str):
    import optuna

    directions = ["minimize"] * (2 if spec.sampler == "nsga2" else 1)
    return optuna.create_study(study_name=key, storage=storage, sampler=_sampler(spec, 0),
                               directions=directions, load_if_exists=True)


def _finished(study) -> list:
    import optuna

    done = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.FAIL)
    return [t for t in study.trials if t.state in done]


def _saturation(limits: tuple[float, float] | None, dt: float):
    """The sweeps' torque clipping to ``limits``, as a wrapper of a built law; None
    without limits."""
    from ..sweep.measurement import MeasuredController

    if limits is None:
        return None
    return lambda law: MeasuredController(law, dt, None, limits)


def _outcome_on_worker(item, fmu, controller_fmus) -> RunOutcome:
    from ..study import run_task
    from ..study.experiments import located_controller

    task, limits = item
    return RunOutcome.of(run_task(task, fmu.context().plant(),
                                  located_controller(controller_fmus, task.controller),
                                  saturate=_saturation(limits, task.dt)))


def _run(tasks: list[ExperimentRun], limits, engine: Engine, fmu: str) -> list[RunOutcome]:
    """The outcomes of a batch of runs on the engine, saturated when the spec limits the
    torques."""
    from ..study.experiments import ship_controller_fmus

    shipped = ship_controller_fmus(engine, (t.controller for t in tasks))
    return engine.map(_outcome_on_worker, [(t, limits) for t in tasks],
                      engine.register_fmu(fmu), shipped)


def _success_rates(spec: TuneSpec, key: str, gains: list[dict], engine: Engine,
                   fmu: str) -> list:
    """Each asked trial's (fraction of successful uncertainty runs, median ISE over them),
    None without the constraint; every trial's runs as one batch on the engine."""
    if spec.success is None:
        return [None] * len(gains)
    groups = [success_points(spec, key, params) for params in gains]
    items = [(setup, point) for setup, points in groups for point in points]
    found = iter(engine.map(_success_on_worker, items, engine.register_fmu(fmu)))
    out = []
    for _, points in groups:
        runs = [next(found) for _ in points]
        out.append((sum(ok for ok, _ in runs) / len(runs),
                    float(statistics.median(ise for _, ise in runs))))
    return out


def indexes(outcome: RunOutcome) -> dict:
    """Experiment 1's ISE and ITSE (x + y) of a trial's run; None when it did not complete."""
    return {"ise": outcome.ise, "itse": outcome.itse}


def fp_search_on_worker(item, fmu, controller_fmus) -> float | None:
    """The FP search (docs/experiments.md) of one controller's gains on a worker, with
    its torques clipped to the limits when there are some."""
    from ..sim import DEFAULT_DT
    from ..study import search_fp
    from ..study.experiments import located_controller

    controller, gains, quick, limits, variable_map = item
    two = experiment(2, quick)
    return search_fp(controller, gains=gains, t_perturb=two.t_perturb, t_end=two.t_end,
                     variable_map=variable_map,
                     fmu=fmu.context().fmu, saturate=_saturation(limits, DEFAULT_DT),
                     located=located_controller(controller_fmus, controller)).fp_tolerated


def robustness_value(outcomes: list[RunOutcome]) -> float | None:
    """The second objective of a two-objective study: experiment 2's largest error norm
    after the perturbation over the tolerated error (None when it did not complete)."""
    max_error = outcomes[1].max_error
    return max_error / TOLERATED_ERROR if math.isfinite(max_error) else None


def _recover_stale(study) -> None:
    """Fail the trials a killed session left running and ask their gains again; they are
    recorded first, so a kill now loses none of them."""
    import optuna

    stale = study.get_trials(states=(optuna.trial.TrialState.RUNNING,))
    if stale:
        study.set_user_attr("stale", study.user_attrs.get("stale", []) + [t.number for t in stale])
    for trial in stale:
        study.tell(trial.number, state=optuna.trial.TrialState.FAIL)
        study.enqueue_trial(trial.params, skip_if_exists=False)


def _tell(study, spec: TuneSpec, trial, results, uncertain: tuple | None) -> None:
    """Tell one trial its objective(s) and constraints, or that its run failed;
    ``uncertain`` is (P(success), median ISE) over the uncertainty runs, if made."""
    import optuna

    success = None if uncertain is None else uncertain[0]
    constraints = constraint_values(spec, results, success)
    if uncertain is not None:
        trial.set_user_attr("success", success)
        trial.set_user_attr("median_ise", uncertain[1])
    trial.set_user_attr("constraints", constraints)
    for name, value in zip(_constraint_names(spec), constraints):  # the samplers read them
        trial.set_constraint(name, value)
    trial.set_user_attr("status", results[0].status)
    trial.set_user_attr("indexes", indexes(results[0]))
    values = [_objective(spec, results, uncertain)]
    if spec.sampler == "nsga2":
        values.append(robustness_value(results))
    if any(v is None for v in values):
        study.tell(trial, state=optuna.trial.TrialState.FAIL)
    else:
        study.tell(trial, values if len(values) > 1 else values[0])


def tune_controller(spec: TuneSpec, key: str, out: Path, engine: Engine, fmu: str,
                    budget: int | None = None,
                    progress: Callable[[int, int], None] | None = None) -> list[Trial]:
    """Run ``key``'s trials until ``budget`` (the spec's by default) have finished;
    ``progress(trials done, budget)`` after each batch (and once before the first).

    Trials a killed session left running are failed and asked again, so a resumed study
    reruns no finished trial. Each batch of :attr:`TuneSpec.batch` trials runs on the
    engine at once; the results are told in the order asked, so the trials do not depend
    on where or in which order the runs finished.
    """
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    study = _study(spec, key, f"sqlite:///{(out / STORAGE_NAME).absolute()}")
    _recover_stale(study)
    budget = spec.budget if budget is None else budget
    space = distributions(spec.gains[key])
    while len(_evaluated(study)) < budget:
        if progress is not None:
            progress(len(_evaluated(study)), budget)
        n = min(spec.batch, budget - len(_evaluated(study)))
        waiting = len(study.get_trials(states=(optuna.trial.TrialState.WAITING,)))
        # the stale trials (failed on resume, asked again) are not counted: a study resumed
        # after a kill or a Ctrl-C then proposes the gains an unbroken one would have
        stale = len(study.user_attrs.get("stale", []))
        study.sampler = _sampler(spec, len(study.trials) - waiting - stale)
        asked = [study.ask(space) for _ in range(n)]
        if spec.objective == "surface":  # no run: the closed-form check of the optimiser
            for trial in asked:
                trial.set_user_attr("status", "ok")
                study.tell(trial, surface_value(spec, key,
                                                law_gains(spec.gains[key], trial.params)))
            continue
        gains = [law_gains(spec.gains[key], t.params) for t in asked]
        tasks = [trial_tasks(spec, key, g, fmu) for g in gains]
        flat = iter(_run([task for group in tasks for task in group], spec.tau, engine, fmu))
        rates = _success_rates(spec, key, gains, engine, fmu)
        for trial, group, rate in zip(asked, tasks, rates):
            _tell(study, spec, trial, [next(flat) for _ in group], rate)
    if progress is not None:
        progress(min(len(_evaluated(study)), budget), budget)
    return [Trial(t.number, law_gains(spec.gains[key], t.params),
                  None if t.values is None else t.values[0],
                  t.user_attrs["status"], list(t.user_attrs.get("constraints", [])),
                  None if t.values is None or len(t.values) < 2 else t.values[1],
                  t.user_attrs.get("success"), t.user_attrs.get("indexes", {}))
            for t in _evaluated(study)]


def pareto_front(trials: list[Trial]) -> list[Trial]:
    """The feasible trials that no other feasible trial beats on both objectives (tracking
    and robustness), in trial order."""
    found = [t for t in trials if t.feasible and t.value is not None and t.robustness is not None]
    return [t for t in found
            if not any(o.value <= t.value and o.robustness <= t.robustness
                       and (o.value, o.robustness) != (t.value, t.robustness) for o in found)]


def _evaluated(study) -> list:
    """The trials that count toward the budget: those whose run ended and was told. A
    trial a killed session left running is failed on resume and asked again; it is
    recorded in the study's ``stale`` list (a kill between a run's end and its tell leaves
    a status on a trial that was never told)."""
    stale = set(study.user_attrs.get("stale", []))
    return [t for t in _finished(study) if "status" in t.user_attrs and t.number not in stale]


def evaluate_gains(spec: TuneSpec, key: str, params: dict, engine: Engine, fmu: str) -> dict:
    """Everything a trial measures, for gains outside the study (the paper's: ``{}``): the
    objective, the robustness, P(success), the constraint values and feasibility."""
    results = _run(trial_tasks(spec, key, params, fmu), spec.tau, engine, fmu)
    uncertain = _success_rates(spec, key, [params], engine, fmu)[0]
    success = None if uncertain is None else uncertain[0]
    constraints = constraint_values(spec, results, success)
    return {"gains": params, "value": _objective(spec, results, uncertain),
            "status": results[0].status, **indexes(results[0]),
            "robustness": robustness_value(results) if len(results) > 1 else None,
            "success": success, "constraints": constraints,
            "feasible": all(c <= 0.0 for c in constraints)}
