"""The tuning search: Optuna's ask-and-tell, trials evaluated in batches of experiment-1 runs on the engine, the study kept in SQLite under the output folder."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

from ..engine import Engine
from ..study import TOLERATED_ERROR, ExperimentRun, ToleranceCriterion, experiment, run_tasks
from .spec import GainRange, TuneSpec

__all__ = ["STORAGE_NAME", "CONSTRAINT_NAMES", "TuneError", "Trial", "distributions", "trial_tasks",
           "constraint_values", "trial_value", "surface_value", "tune_controller"]

#: The Optuna storage under the output folder: every trial, finished or not.
STORAGE_NAME = "study.db"
#: The names of a trial's constraint values, in :func:`constraint_values`' order.
CONSTRAINT_NAMES = ("fp_tolerated",)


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

    @property
    def feasible(self) -> bool:
        """Every constraint met (Optuna's convention: each value <= 0)."""
        return all(c <= 0.0 for c in self.constraints)


def distributions(gains: tuple[GainRange, ...]) -> dict:
    """Optuna's distribution of each tuned gain."""
    import optuna

    return {g.name: optuna.distributions.FloatDistribution(g.low, g.high, log=g.scale == "log")
            for g in gains}


def trial_tasks(spec: TuneSpec, key: str, params: dict, fmu: str) -> list[ExperimentRun]:
    """The runs that evaluate one trial: experiment 1 with the trial's gains, and
    experiment 2 at the constraint's FP when the spec has one."""
    controller = next(s for s in spec.controllers if s.key == key)
    gains = {**dict(controller.gains), **params}
    one = experiment(1, spec.quick)
    tasks = [ExperimentRun(controller.controller, one.t_end, gains=gains, fmu=fmu)]
    if spec.fp_tolerated is not None:
        two = experiment(2, spec.quick)
        tasks.append(ExperimentRun(controller.controller, two.t_end, fp=spec.fp_tolerated,
                                   t_perturb=two.t_perturb, gains=gains, fmu=fmu))
    return tasks


def constraint_values(spec: TuneSpec, results) -> list[float]:
    """Optuna's constraint values of a trial (<= 0: met): for the FP constraint, the error
    norm after the perturbation over the tolerated error, minus 1 (1 when the run is not
    tolerated for another reason)."""
    if spec.fp_tolerated is None:
        return []
    result = results[1]
    tolerated, _, max_error = ToleranceCriterion().judge(result, result.t_perturb)
    if not math.isfinite(max_error) or (not tolerated and max_error < TOLERATED_ERROR):
        return [1.0]
    return [max_error / TOLERATED_ERROR - 1.0]


def trial_value(spec: TuneSpec, result) -> float | None:
    """The objective of a finished run; None when it did not complete."""
    if result.status != "ok" or result.metrics is None:
        return None
    m = result.metrics
    value = (m.ise_x + m.ise_y) if spec.objective == "ise" else (m.itse_x + m.itse_y)
    return float(value) if math.isfinite(value) else None


def surface_value(spec: TuneSpec, key: str, params: dict) -> float:
    """The surface objective: relative squared distance of joint 1's (zeta, omega_n) from
    the target."""
    from analysis import analyse_surface, surface_gains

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
    return optuna.samplers.TPESampler(seed=seed, n_startup_trials=min(10, spec.budget))


def _study(spec: TuneSpec, key: str, storage: str):
    import optuna

    sampler = _sampler(spec, 0)
    return optuna.create_study(study_name=key, storage=storage, sampler=sampler,
                               direction="minimize", load_if_exists=True)


def _finished(study) -> list:
    import optuna

    done = (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.FAIL)
    return [t for t in study.trials if t.state in done]


def tune_controller(spec: TuneSpec, key: str, out: Path, engine: Engine, fmu: str,
                    budget: int | None = None) -> list[Trial]:
    """Run ``key``'s trials until ``budget`` (the spec's by default) have finished.

    Trials a killed session left running are failed and asked again, so a resumed study
    reruns no finished trial. Each batch of :attr:`TuneSpec.batch` trials runs on the
    engine at once; the results are told in the order asked, so the trials do not depend
    on where or in which order the runs finished.
    """
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = f"sqlite:///{(out / STORAGE_NAME).absolute()}"
    study = _study(spec, key, storage)
    stale = study.get_trials(states=(optuna.trial.TrialState.RUNNING,))
    if stale:  # a killed session's: recorded first, so a kill now loses none of them
        study.set_user_attr("stale", study.user_attrs.get("stale", []) + [t.number for t in stale])
    for trial in stale:
        study.tell(trial.number, state=optuna.trial.TrialState.FAIL)
        study.enqueue_trial(trial.params, skip_if_exists=False)
    budget = spec.budget if budget is None else budget
    space = distributions(spec.gains[key])
    while len(_evaluated(study)) < budget:
        n = min(spec.batch, budget - len(_evaluated(study)))
        waiting = len(study.get_trials(states=(optuna.trial.TrialState.WAITING,)))
        study.sampler = _sampler(spec, len(study.trials) - waiting)
        asked = [study.ask(space) for _ in range(n)]
        if spec.objective == "surface":  # no run: the closed-form check of the optimiser
            for trial in asked:
                trial.set_user_attr("status", "ok")
                study.tell(trial, surface_value(spec, key, trial.params))
            continue
        tasks = [trial_tasks(spec, key, t.params, fmu) for t in asked]
        flat = iter(run_tasks([task for group in tasks for task in group], engine=engine))
        for trial, group in zip(asked, tasks):
            results = [next(flat) for _ in group]
            result = results[0]
            constraints = constraint_values(spec, results)
            trial.set_user_attr("constraints", constraints)
            for name, value in zip(CONSTRAINT_NAMES, constraints):  # the samplers read them
                trial.set_constraint(name, value)
            trial.set_user_attr("status", result.status)
            value = trial_value(spec, result)
            if value is None:
                study.tell(trial, state=optuna.trial.TrialState.FAIL)
            else:
                study.tell(trial, value)
    return [Trial(t.number, dict(t.params), t.value, t.user_attrs["status"],
                  list(t.user_attrs.get("constraints", [])))
            for t in _evaluated(study)]


def _evaluated(study) -> list:
    """The trials that count toward the budget: those whose run ended and was told. A
    trial a killed session left running is failed on resume and asked again; it is
    recorded in the study's ``stale`` list (a kill between a run's end and its tell leaves
    a status on a trial that was never told)."""
    stale = set(study.user_attrs.get("stale", []))
    return [t for t in _finished(study) if "status" in t.user_attrs and t.number not in stale]
