"""The fuzzer's calls other than FMU states: lifecycle, values, co-simulation and model exchange.

Each function makes one (checked) FMI call with random, often bad, arguments on one
instance of a :class:`fmi_fuzz.sequence.Sequence`, and moves the oracle's state as the FMI 2.0
state machine says when the call is accepted.
"""

from __future__ import annotations

import math
from ctypes import byref, c_char_p, c_double, c_int, c_size_t, c_uint

from fmi_fuzz import fmi2_ctypes as F
from fmi_fuzz.rules import CT, EV, INIT, INST, SC, SF, TERM, settable_in, value_problem
from fmi_fuzz.sequence import CHAOS, OUTPUT_NAMES, Instance, Sequence

__all__ = ["setup_experiment", "enter_initialization", "exit_initialization", "terminate",
           "reset", "set_debug_logging", "set_reals", "get_reals", "other_types",
           "do_step", "step_status", "cancel_step", "io_derivatives", "enter_event_mode",
           "new_discrete_states", "enter_continuous_time", "completed_integrator_step",
           "set_time", "set_continuous_states", "get_me_array", "directional_derivative",
           "null_component"]

_INTEGERS = (c_int, c_uint, c_size_t)


def _required(verdict: str) -> bool:
    return verdict == "required"


def setup_experiment(seq: Sequence, inst: Instance):
    start = seq.pick((0.0, 0.0, 0.0, seq.rng.uniform(-10.0, 10.0), 1e6, math.nan, math.inf))
    stop_defined = seq.chance(0.3)
    stop = start + seq.pick((10.0, 100.0, 0.0, -1.0, math.nan)) if stop_defined else 0.0
    problem = None
    if not math.isfinite(start):
        problem = f"with startTime = {start!r}"
    elif stop_defined and not stop >= start:
        problem = f"with stopTime = {stop!r} before startTime"
    status, verdict = seq.judged(
        inst, "fmi2SetupExperiment",
        f"startTime={start!r}, stopTime={repr(stop) if stop_defined else 'undefined'}", problem,
        0, 0.0, start, int(stop_defined), stop)
    if status == F.OK and _required(verdict):
        inst.time = start
        inst.stop_time = stop if stop_defined else math.inf


def enter_initialization(seq: Sequence, inst: Instance):
    status, verdict = seq.judged(inst, "fmi2EnterInitializationMode", "", None)
    if status == F.OK and _required(verdict):
        inst.state = INIT


def exit_initialization(seq: Sequence, inst: Instance):
    # A valid request the model cannot meet (say M(q) not positive definite) is an error
    # of the instance: it must then be in the Error state.
    status, verdict = seq.judged(inst, "fmi2ExitInitializationMode", "", None,
                                 accept=(F.OK, F.ERROR))
    if status == F.OK and _required(verdict):
        seq.enter_state(inst, SC if inst.kind == "cs" else EV)
        inst.indicators = None


def terminate(seq: Sequence, inst: Instance):
    status, verdict = seq.judged(inst, "fmi2Terminate", "", None)
    if status == F.OK and _required(verdict):
        inst.state = TERM


def reset(seq: Sequence, inst: Instance):
    status, verdict = seq.judged(inst, "fmi2Reset", "", None)
    if status == F.OK and (verdict == "required" or inst.state == CHAOS):
        seq.enter_state(inst, INST)
        inst.reset()


def set_debug_logging(seq: Sequence, inst: Instance):
    known = ("logEvents", "logStatusWarning", "logStatusDiscard", "logStatusError", "logAll")
    names = [seq.pick(known) for _ in range(seq.rng.randint(0, 3))]
    if seq.chance(0.15):
        names.append(seq.pick(("noSuchCategory", "", None)))
    null = names and seq.chance(0.1)
    array = None if null else (c_char_p * max(len(names), 1))(
        *[n.encode() if n is not None else None for n in names])
    problem = "with a NULL categories array" if null else (
        f"with unknown category {names[-1]!r}" if names and names[-1] not in known else None)
    seq.judged(inst, "fmi2SetDebugLogging", f"on={int(seq.rng.random() < 0.5)}, {names}",
               problem, 1, len(names), array)


def _set_problems(seq: Sequence, inst: Instance, vrs, values):
    """(what is wrong, allowed refusals): a bad value may be discarded, a bad call not."""
    wrong, refuse = [], set()
    for vr, value in zip(vrs, values):
        if vr >= len(seq.t.variables):
            wrong.append(f"with unknown value reference {vr}")
            refuse.add(F.ERROR)
            continue
        var = seq.t.variables[vr]
        if inst.state != CHAOS and not settable_in(var, inst.state):
            wrong.append(f"of {var.name} ({var.causality}, {var.variability}) in {inst.state}")
            refuse.add(F.ERROR)
        why = value_problem(var, value)
        if why:
            # FMI 2.0 lets fmi2SetReal discard a value it refuses (or end the run)
            wrong.append(f"with {var.name} = {value!r} ({why})")
            refuse.update((F.DISCARD, F.ERROR))
    return (wrong[0] if wrong else None), tuple(sorted(refuse)) or (F.ERROR,)


def set_reals(seq: Sequence, inst: Instance, names=None, values=None):
    """fmi2SetReal of random variables (or ``names``) to random (or given) values."""
    vrs = [seq.t.vr[n] for n in names] if names else seq.random_vrs()
    if values is None:
        values = [seq.random_value(seq.t.variables[vr].name) if vr < len(seq.t.variables)
                  else 1.0 for vr in vrs]
    null = seq.chance(0.04) and not names
    if null:
        which = seq.pick(("vr", "value"))
        problem, refuse = f"with a NULL {which} array (n = {len(vrs)})", (F.ERROR,)
        args = (None if which == "vr" else F.uint_array(vrs), len(vrs),
                None if which == "value" else F.real_array(values))
    else:
        problem, refuse = _set_problems(seq, inst, vrs, values)
        args = (F.uint_array(vrs), len(vrs), F.real_array(values))
    shown = ", ".join(f"{seq.t.variables[vr].name if vr < len(seq.t.variables) else vr}="
                      f"{v!r}" for vr, v in zip(vrs, values))
    status, verdict = seq.judged(inst, "fmi2SetReal", shown + (" NULL" if null else ""),
                                 problem, *args, refuse=refuse)
    if status == F.OK and _required(verdict) and problem is None:
        for vr, value in zip(vrs, values):
            inst.values[seq.t.variables[vr].name] = value
        inst.indicators = None


def get_reals(seq: Sequence, inst: Instance):
    vrs = seq.random_vrs()
    null = seq.chance(0.04)
    unknown = [vr for vr in vrs if vr >= len(seq.t.variables)]
    problem = ("with a NULL value array" if null else
               f"with unknown value reference {unknown[0]}" if unknown else None)
    out = (c_double * len(vrs))()
    names = [seq.t.variables[vr].name for vr in vrs if vr < len(seq.t.variables)]
    has_der = any(n.startswith("der(") for n in names)
    status, verdict = seq.judged(inst, "fmi2GetReal", f"{vrs}", problem, F.uint_array(vrs),
                                 len(vrs), None if null else out,
                                 accept=(F.OK, F.DISCARD) if has_der else (F.OK,))
    if status == F.OK and _required(verdict) and problem is None:
        bad = {n: v for n, v in zip(names, out) if not math.isfinite(v)}
        seq.expect(not bad, f"fmi2GetReal returned OK with non-finite values {bad}")


def other_types(seq: Sequence, inst: Instance):
    """Integer, Boolean and String access: the FMU has none, so any n > 0 is refused."""
    name = seq.pick(("fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetInteger",
                     "fmi2SetBoolean", "fmi2SetString"))
    n = seq.pick((0, 1, 2))
    ctype = c_char_p if name.endswith("String") else c_int
    values = (ctype * max(n, 1))()
    if n == 0:
        seq.call(inst, name, "n=0", None, 0, None)
        return
    vrs = F.uint_array([seq.rng.randrange(len(seq.t.variables) + 3) for _ in range(n)])
    status = seq.call(inst, name, f"{list(vrs)}", vrs, n, values)
    seq.expect(status == F.ERROR, f"{name} of {list(vrs)}: this FMU has no such variables, "
                                  f"must be refused with fmi2Error, returned {status}")


def do_step(seq: Sequence, inst: Instance, h: float | None = None):
    t = inst.time
    cur = t if seq.chance(0.92) else seq.pick((t + 1.0, t - 0.5, math.nan))
    h = seq.step_size() if h is None else h
    problem = None
    if not (math.isfinite(h) and h > 0.0):
        problem = f"with communicationStepSize = {h!r}"
    elif cur != t:
        problem = f"at currentCommunicationPoint = {cur!r} while the FMU is at {t!r}"
    # a step the FMU cannot make (work limit, a failing model) is discarded; one it must
    # not make (beyond the largest double, past a stopTime) may end the run
    accept = (F.OK, F.WARNING, F.DISCARD, F.ERROR)
    status, verdict = seq.judged(inst, "fmi2DoStep", f"t={cur!r}, h={h!r}", problem,
                                 cur, h, int(seq.chance(0.5)), accept=accept)
    if not _required(verdict) or problem is not None:
        return
    if status <= F.WARNING:
        _after_good_step(seq, inst, cur, h)
    elif status == F.DISCARD:
        _after_discarded_step(seq, inst, cur, h)


def _last_successful_time(seq: Sequence, inst: Instance, why: str) -> float:
    value = c_double()
    status = seq.call(inst, "fmi2GetRealStatus", "fmi2LastSuccessfulTime", 2, byref(value))
    seq.expect(status == F.OK, f"fmi2GetRealStatus(LastSuccessfulTime) {why}: returned "
                               f"{F.STATUS_NAMES[status]}")
    return value.value


def _after_good_step(seq: Sequence, inst: Instance, t: float, h: float):
    end = _last_successful_time(seq, inst, "after an OK fmi2DoStep")
    seq.expect(end == t + h, f"fmi2DoStep(t={t!r}, h={h!r}) returned OK, but the FMU's last "
                             f"successful time is {end!r}, not t + h = {t + h!r}")
    seq.read_reals(inst, OUTPUT_NAMES, "after an OK fmi2DoStep")
    inst.time = t + h


def _after_discarded_step(seq: Sequence, inst: Instance, t: float, h: float):
    inst.state = SF
    end = _last_successful_time(seq, inst, "after a discarded fmi2DoStep")
    seq.expect(t <= end <= t + h, f"fmi2DoStep(t={t!r}, h={h!r}) was discarded, but its "
                                  f"last successful time {end!r} is outside [t, t + h]")
    seq.read_reals(inst, OUTPUT_NAMES, "after a discarded fmi2DoStep (the last good state)")
    inst.time = end


_STATUS_KINDS = {"fmi2GetStatus": (0, c_int), "fmi2GetRealStatus": (2, c_double),
                 "fmi2GetIntegerStatus": (None, c_int), "fmi2GetBooleanStatus": (3, c_int),
                 "fmi2GetStringStatus": (1, c_char_p)}


def step_status(seq: Sequence, inst: Instance):
    name = seq.pick(tuple(_STATUS_KINDS))
    valid_kind, ctype = _STATUS_KINDS[name]
    kind = valid_kind if valid_kind is not None and seq.chance(0.7) else seq.pick((0, 1, 2, 3, 7))
    null = seq.chance(0.05)
    value = ctype()
    problem = ("with a NULL value pointer" if null else
               None if kind == valid_kind else f"of status kind {kind}")
    status, verdict = seq.judged(inst, name, f"kind={kind}{' NULL' if null else ''}", problem,
                                 kind, None if null else byref(value))
    if status != F.OK or not _required(verdict) or problem is not None:
        return
    if name == "fmi2GetRealStatus" and inst.state in (SC, SF):
        seq.expect(value.value == inst.time, f"fmi2LastSuccessfulTime is {value.value!r}, "
                                             f"the last step ended at {inst.time!r}")
    if name == "fmi2GetStatus" and inst.state in (SC, SF):
        expected = F.DISCARD if inst.state == SF else F.OK
        seq.expect(value.value == expected, f"fmi2DoStepStatus in {inst.state} is "
                                            f"{value.value}, expected {expected}")


def cancel_step(seq: Sequence, inst: Instance):
    seq.judged(inst, "fmi2CancelStep", "", "with no asynchronous step running")


def io_derivatives(seq: Sequence, inst: Instance):
    name = seq.pick(("fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives"))
    n = seq.pick((0, 1, 2))
    vrs = F.uint_array([seq.t.vr[seq.pick(("tau1", "q1", "x"))] for _ in range(n)])
    order = (c_int * max(n, 1))(*[1] * n)
    values = (c_double * max(n, 1))()
    if n == 0:
        seq.call(inst, name, "n=0", vrs, 0, order, values)
        return
    status = seq.call(inst, name, f"n={n}", vrs, n, order, values)
    seq.expect(status == F.ERROR, f"{name} with n = {n}: the FMU neither interpolates inputs "
                                  f"nor gives output derivatives, must be refused with "
                                  f"fmi2Error, returned {F.STATUS_NAMES[status]}")


def enter_event_mode(seq: Sequence, inst: Instance):
    status, verdict = seq.judged(inst, "fmi2EnterEventMode", "", None)
    if status == F.OK and _required(verdict):
        inst.state = EV


def new_discrete_states(seq: Sequence, inst: Instance, null=None):
    """One fmi2NewDiscreteStates; returns its event info when it was accepted."""
    null = seq.chance(0.05) if null is None else null
    info = F.EventInfo()
    # a valid event the model cannot resolve is an error (and ends the run)
    status, verdict = seq.judged(inst, "fmi2NewDiscreteStates", "NULL" if null else "",
                                 "with a NULL eventInfo" if null else None,
                                 None if null else byref(info), accept=(F.OK, F.ERROR))
    if not _required(verdict) or null or status != F.OK:
        return None
    inst.next_event = info.nextEventTime if info.nextEventTimeDefined else None
    return info


def enter_continuous_time(seq: Sequence, inst: Instance):
    status, verdict = seq.judged(inst, "fmi2EnterContinuousTimeMode", "", None)
    if status == F.OK and _required(verdict):
        inst.state = CT


def completed_integrator_step(seq: Sequence, inst: Instance) -> bool:
    """fmi2CompletedIntegratorStep; returns whether the FMU asks for event mode."""
    enter, stop = c_int(), c_int()
    null = seq.chance(0.05)
    status, verdict = seq.judged(
        inst, "fmi2CompletedIntegratorStep", "NULL" if null else "",
        "with NULL result pointers" if null else None, 1, None if null else byref(enter),
        None if null else byref(stop))
    return status == F.OK and _required(verdict) and not null and bool(enter.value)


def set_time(seq: Sequence, inst: Instance, value: float | None = None):
    if value is None:
        value = inst.time + seq.pick((1e-3, 0.0, seq.rng.uniform(0.0, 0.1), math.nan,
                                      math.inf))
    problem = None if math.isfinite(value) else f"to {value!r}"
    status, verdict = seq.judged(inst, "fmi2SetTime", repr(value), problem, value)
    if status == F.OK and _required(verdict) and problem is None:
        inst.time = value


def set_continuous_states(seq: Sequence, inst: Instance, x=None):
    n = 4 if x is not None or seq.chance(0.85) else seq.pick((0, 3, 5))
    if x is None:
        x = [seq.random_value(name) for name in ("q1", "q2", "qd1", "qd2")][:n] + [0.0] * (n - 4)
    null = x is not None and n > 0 and seq.chance(0.03)
    problem = ("with a NULL array" if null else f"with nx = {n}" if n != 4 else None)
    refuse = (F.ERROR,)
    if problem is None and not all(math.isfinite(v) for v in x):
        # a solver may retry with other states: FMI 2.0 allows fmi2Discard here
        problem, refuse = f"with non-finite {list(x)}", (F.DISCARD, F.ERROR)
    array = None if null or n == 0 else F.real_array(x[:n])
    status, verdict = seq.judged(inst, "fmi2SetContinuousStates",
                                 f"{list(x[:n])}{' NULL' if null else ''}", problem,
                                 array, n, refuse=refuse)
    if status == F.OK and _required(verdict) and problem is None:
        inst.indicators = None


_ME_ARRAYS = {"fmi2GetDerivatives": (F.OK, F.DISCARD), "fmi2GetEventIndicators": (F.OK, F.DISCARD),
              "fmi2GetContinuousStates": (F.OK,), "fmi2GetNominalsOfContinuousStates": (F.OK,)}


def get_me_array(seq: Sequence, inst: Instance, name: str | None = None, check_n=True):
    """One of the model-exchange array getters; returns the values when they must be valid."""
    name = name or seq.pick(tuple(_ME_ARRAYS))
    right = seq.t.n_indicators if name == "fmi2GetEventIndicators" else 4
    n = right if not check_n or seq.chance(0.85) else seq.pick((0, 1, right + 1, 100))
    null = check_n and n > 0 and seq.chance(0.03)
    out = (c_double * max(n, 1))()
    problem = "with a NULL array" if null else (f"with n = {n}, not {right}" if n != right else None)
    status, verdict = seq.judged(inst, name, f"n={n}{' NULL' if null else ''}", problem,
                                 None if null else out, n, accept=_ME_ARRAYS[name])
    if status != F.OK or not _required(verdict) or problem is not None:
        return None
    values = list(out)[:n]
    seq.expect(all(math.isfinite(v) for v in values),
               f"{name} returned OK with non-finite values {values}")
    return values


def directional_derivative(seq: Sequence, inst: Instance):
    outs = ["der(q1)", "der(qd2)", "x", "y", "q1", "qd2"]
    ins = ["q1", "q2", "qd1", "qd2", "tau1", "tau2"]
    unknown = seq.random_vrs(outs, unknown=0.0)
    known = seq.random_vrs(ins, unknown=0.0)
    problem = None
    if seq.chance(0.1):
        known[0] = seq.t.vr[seq.pick(("FP", "l1", "x"))]
        problem = f"with known {seq.t.variables[known[0]].name}, not a state or an input"
    elif seq.chance(0.05):
        unknown[0] = seq.t.vr[seq.pick(("FP", "tau1"))]
        problem = f"with unknown {seq.t.variables[unknown[0]].name}, not a derivative or output"
    null = problem is None and seq.chance(0.04)
    if null:
        problem = "with a NULL result array"
    seeds = F.real_array([seq.rng.uniform(-1, 1) for _ in known])
    out = (c_double * len(unknown))()
    status, verdict = seq.judged(
        inst, "fmi2GetDirectionalDerivative", f"unknown={unknown}, known={known}", problem,
        F.uint_array(unknown), len(unknown), F.uint_array(known), len(known), seeds,
        None if null else out, accept=(F.OK, F.DISCARD, F.ERROR))
    if status == F.OK and _required(verdict) and problem is None:
        seq.expect(all(math.isfinite(v) for v in out),
                   f"fmi2GetDirectionalDerivative returned OK with {list(out)}")


def null_component(seq: Sequence, inst: Instance):
    """Any function with a NULL instance: refused, never dereferenced."""
    name = seq.pick(F.FUNCTION_NAMES)
    fn = getattr(seq.lib, name)
    args = [0.0 if t is c_double else 0 if t in _INTEGERS else None for t in fn.argtypes[1:]]
    status = seq.call(None, name, "component=NULL", *args)
    seq.expect(status == F.ERROR, f"{name} on a NULL instance must return fmi2Error, "
                                  f"returned {F.STATUS_NAMES[status]}")
