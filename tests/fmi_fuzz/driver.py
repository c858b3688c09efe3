"""Runs one fuzz sequence: instances, the careful importer's next call or a random one, cleanup."""

from __future__ import annotations

from fmi_fuzz import calls as C
from fmi_fuzz import fmi2_ctypes as F
from fmi_fuzz import states as S
from fmi_fuzz.rules import CT, ERR, EV, INIT, INST, SC, SF, TERM, settable_in
from fmi_fuzz.sequence import CHAOS, MARKERS, Instance, Sequence

__all__ = ["run_sequence"]

_TUNABLES = ("FP", "t_perturb")
_MAX_EVENT_ITERATIONS = 10


def _instantiate(seq: Sequence, kind: str) -> Instance:
    callbacks = F.Callbacks(log=seq.chance(0.9))
    code = F.CO_SIMULATION if kind == "cs" else F.MODEL_EXCHANGE
    logging_on = seq.chance(0.3)
    seq.record(f"fmi2Instantiate({kind}, logging={logging_on}, "
                f"logger={'yes' if callbacks.logs else 'NULL'})")
    handle = seq.lib.instantiate(b"fuzz", code, seq.t.guid, seq.t.resources, callbacks,
                                 logging_on)
    seq.expect(bool(handle), f"fmi2Instantiate({kind}) with valid arguments returned NULL")
    inst = Instance(handle, kind, callbacks, seq.t)
    seq.instances.append(inst)
    return inst


def _bad_instantiations(seq: Sequence):
    """fmi2Instantiate with a wrong GUID, empty or NULL name, bad type or no callbacks."""
    cases = {"wrong GUID": (b"fuzz", F.CO_SIMULATION, b"{00000000-0000-0000-0000-000000000000}"),
             "NULL GUID": (b"fuzz", F.CO_SIMULATION, None),
             "empty name": (b"", F.MODEL_EXCHANGE, seq.t.guid),
             "NULL name": (None, F.CO_SIMULATION, seq.t.guid),
             "fmuType 7": (b"fuzz", 7, seq.t.guid),
             "NULL callbacks": (b"fuzz", F.CO_SIMULATION, seq.t.guid)}
    what = seq.pick(tuple(cases))
    name, code, guid = cases[what]
    callbacks = None if what == "NULL callbacks" else F.Callbacks()
    seq.record(f"fmi2Instantiate({what})")
    handle = seq.lib.instantiate(name, code, guid, seq.t.resources, callbacks)
    if handle:
        seq.lib.fmi2FreeInstance(handle)
    seq.expect(not handle, f"fmi2Instantiate with {what} must return NULL")


def _set_start_values(seq: Sequence, inst: Instance):
    """Valid values for what may be set now, sometimes the distinctive marker values."""
    if seq.chance(0.1):
        # M(q) is not positive definite at this pose: initialisation must fail
        C.set_reals(seq, inst, ["q2", "FP"], [3.1, 300.0])
        return
    if seq.chance(0.35):
        names = [n for n in MARKERS if settable_in(seq.t.by_name[n], inst.state)]
        C.set_reals(seq, inst, names, [MARKERS[n] for n in names])
        return
    names = [v.name for v in seq.t.variables if settable_in(v, inst.state)]
    chosen = [seq.pick(names) for _ in range(seq.rng.randint(1, 3))]
    C.set_reals(seq, inst, chosen, [seq.sensible_value(n) for n in chosen])


def _tunable(seq: Sequence, inst: Instance):
    """A tunable parameter set to a valid value, in whatever state the instance is."""
    name = seq.pick(_TUNABLES)
    C.set_reals(seq, inst, [name], [seq.sensible_value(name)])


def _inputs(seq: Sequence, inst: Instance):
    C.set_reals(seq, inst, ["tau1", "tau2"], [seq.sensible_value("tau1"),
                                              seq.sensible_value("tau2")])


def _indicators_clear(seq: Sequence, inst: Instance):
    """After a completed event iteration no indicator may sit on or below zero."""
    v = inst.values
    if v.get("friction_eps", 0.0) != 0.0 or not (v.get("fc1", 1) > 0 and v.get("fc2", 1) > 0):
        return
    z = C.get_me_array(seq, inst, "fmi2GetEventIndicators", check_n=False)
    if z is None:
        return
    seq.expect(all(value > 0.0 for value in z),
               f"after a completed event iteration at t = {inst.time!r} the event indicators "
               f"are {z}: each must be > 0 until its next crossing")
    inst.indicators = z


def event_iteration(seq: Sequence, inst: Instance):
    for _ in range(_MAX_EVENT_ITERATIONS):
        info = C.new_discrete_states(seq, inst, null=False)
        if info is None:
            return
        if not info.newDiscreteStatesNeeded:
            break
    else:
        seq.fail(f"fmi2NewDiscreteStates still needs more after {_MAX_EVENT_ITERATIONS} calls")
    _indicators_clear(seq, inst)
    C.enter_continuous_time(seq, inst)


def continuous_step(seq: Sequence, inst: Instance):
    """One explicit Euler step, as a simple model-exchange importer makes it."""
    x = C.get_me_array(seq, inst, "fmi2GetContinuousStates", check_n=False)
    dx = C.get_me_array(seq, inst, "fmi2GetDerivatives", check_n=False)
    if x is None or dx is None:
        return
    t_new = inst.time + seq.pick((1e-3, 1e-3, 5e-3, 2e-2))
    time_event = inst.next_event is not None and inst.time < inst.next_event <= t_new
    if time_event:
        t_new = inst.next_event
    dt = t_new - inst.time
    C.set_time(seq, inst, t_new)
    x_new = [a + dt * b for a, b in zip(x, dx)]
    C.set_continuous_states(seq, inst, x_new)
    z = C.get_me_array(seq, inst, "fmi2GetEventIndicators", check_n=False)
    enter = C.completed_integrator_step(seq, inst)
    crossed = (z is not None and inst.indicators is not None and
               any(a > 0.0 >= b for a, b in zip(inst.indicators, z)))
    inst.indicators = z
    if (crossed or time_event or enter) and inst.state == CT:
        C.enter_event_mode(seq, inst)
        if inst.state == EV:
            event_iteration(seq, inst)


def _state_round_trip(seq: Sequence, inst: Instance):
    """Take a state, serialize one, deserialize (maybe damaged) bytes, restore one."""
    for op in (S.get_state, S.serialize, S.deserialize, S.set_state):
        op(seq, inst)


def _progress_table(foreign):
    set_state = (lambda seq, inst: S.set_state(seq, inst, foreign.snapshots)) if foreign \
        else S.set_state
    deserialize = (lambda seq, inst: S.deserialize(seq, inst, foreign.blobs)) if foreign \
        else S.deserialize
    return {
        INST: ((_set_start_values, 35), (C.setup_experiment, 25), (C.enter_initialization, 40)),
        INIT: ((_set_start_values, 25), (_tunable, 10), (C.exit_initialization, 65)),
        SC: ((_inputs, 25), (_tunable, 10), (C.do_step, 45), (S.get_state, 10),
             (S.serialize, 8), (deserialize, 6), (set_state, 6), (_state_round_trip, 8)),
        SF: ((set_state, 40), (C.reset, 20), (C.terminate, 20), (C.step_status, 20),
             (_tunable, 8)),
        EV: ((event_iteration, 75), (_tunable, 10), (_inputs, 10), (S.get_state, 5),
             (S.serialize, 4), (deserialize, 3), (set_state, 3)),
        CT: ((continuous_step, 70), (_inputs, 15), (_tunable, 10), (S.get_state, 5),
             (S.serialize, 4), (deserialize, 3), (set_state, 3), (_state_round_trip, 5)),
        TERM: ((C.reset, 50), (C.get_reals, 20), (set_state, 30), (_tunable, 8)),
        ERR: ((C.reset, 40), (set_state, 40), (C.get_reals, 20), (_tunable, 8)),
        CHAOS: ((C.reset, 60), (C.get_reals, 20), (C.do_step, 20)),
    }


def _random_table(foreign):
    snaps = foreign.snapshots if foreign else ()
    blobs = foreign.blobs if foreign else ()
    return (
        (C.setup_experiment, 10), (C.enter_initialization, 10), (C.exit_initialization, 10),
        (C.terminate, 5), (C.reset, 6), (C.set_debug_logging, 5), (C.set_reals, 30),
        (C.get_reals, 15), (C.other_types, 5), (C.do_step, 20), (C.step_status, 10),
        (C.cancel_step, 3), (C.io_derivatives, 5), (C.enter_event_mode, 8),
        (C.new_discrete_states, 8), (C.enter_continuous_time, 8),
        (C.completed_integrator_step, 6), (C.set_time, 8), (C.set_continuous_states, 8),
        (C.get_me_array, 12), (C.directional_derivative, 10), (C.null_component, 6),
        (S.get_state, 15), (lambda seq, inst: S.set_state(seq, inst, snaps), 15),
        (S.free_state, 6), (S.serialize, 15), (lambda seq, inst: S.deserialize(seq, inst, blobs), 15),
    )


def _weighted(seq: Sequence, table):
    total = sum(w for _, w in table)
    r = seq.rng.random() * total
    for op, w in table:
        r -= w
        if r < 0:
            return op
    return table[-1][0]


def _foreign_instance(seq: Sequence, kind: str) -> Instance:
    """An initialised instance of the other interface, with one state and its bytes."""
    other = _instantiate(seq, "me" if kind == "cs" else "cs")
    seq.judged(other, "fmi2SetupExperiment", "0", None, 0, 0.0, 0.0, 0, 0.0)
    C.set_reals(seq, other, list(MARKERS), list(MARKERS.values()))
    C.enter_initialization(seq, other)
    C.exit_initialization(seq, other)
    S.get_state(seq, other)
    if other.snapshots:
        S.serialize(seq, other)
    return other


def run_sequence(seq: Sequence) -> None:
    """Run the whole sequence for ``seq``'s seed; raises FuzzFailure when a check fails."""
    try:
        if seq.chance(0.15):
            _bad_instantiations(seq)
        kind = "cs" if seq.chance(0.55) else "me"
        inst = _instantiate(seq, kind)
        foreign = _foreign_instance(seq, kind) if seq.chance(0.3) else None
        progress, random_ops = _progress_table(foreign), _random_table(foreign)
        # calm sequences get deep into a run, wild ones try every call in every state
        wild = seq.pick((0.05, 0.15, 0.4))
        for _ in range(seq.rng.randint(10, 80)):
            table = random_ops if seq.chance(wild) else progress[inst.state]
            _weighted(seq, table)(seq, inst)
            seq.note("operations")
    finally:
        for inst in seq.instances:
            S.free_all(seq.lib, inst)
            seq.lib.fmi2FreeInstance(inst.handle)
        seq.instances.clear()
