"""A seeded fuzzer of FMI 2.0 call sequences on the FMU's raw C API, with an FMI state-machine oracle.

One sequence (:class:`Sequence`) creates one or two instances, then makes random calls:
mostly the next call a careful importer would make (so the run reaches every state), the
rest any FMI function with random and bad arguments (wrong call order, NaN/inf and
out-of-range values, unknown value references, NULL arrays, huge, tiny and negative
steps, garbage serialized states, tunables set in every state). Each call is checked
against the rules of :mod:`fmi_fuzz.rules` and these invariants:

- every call returns a valid status within ``call_limit`` seconds, and a Discard or
  Error is explained by a log message;
- a call in a state that does not allow it, or with bad arguments, is refused with
  fmi2Error (a refused value may be discarded instead); a valid call is accepted; after
  any fmi2Error the instance obeys the Error state's rules;
- after an OK step or restore, the states and outputs are finite, fmi2DoStep(t, h)
  ends at t + h, and a restored state gives back the values it was taken with;
- a state taken from the other interface, or deserialised from damaged bytes, is refused;
- after a completed event iteration every event indicator is > 0.

The sequence depends only on its seed (and the FMU's answers), so a failure is
reproduced by running its seed again: ``python tests/fmi_fuzz/run.py --seed N -v``.
"""

from __future__ import annotations

import math
import os
import random
import time
from ctypes import c_double

from fmi_fuzz import fmi2_ctypes as F
from fmi_fuzz.rules import CS_ONLY, ERR, INST, ME_ONLY, allowed

__all__ = ["FuzzFailure", "Target", "Snapshot", "Instance", "Sequence", "CHAOS", "MARKERS",
           "STATE_NAMES", "OUTPUT_NAMES"]

CHAOS = "unknown"            # after a restore from randomly altered bytes
STATE_NAMES = ("q1", "q2", "qd1", "qd2")
OUTPUT_NAMES = STATE_NAMES + ("x", "y")
# distinctive valid values, found again in serialized bytes to damage exactly that field
MARKERS = {"FP": 1.2345678901234567, "h_internal": 1.2345678901234567e-4,
           "t_perturb": 0.012345678901234567}
EDGE_VALUES = (math.nan, math.inf, -math.inf, 0.0, -0.0, 5e-324, -5e-324, -1.0, 1e-300,
               1e10, -1e10)
EDGE_STEPS = (0.0, -0.0, -1e-3, 5e-324, 1e-300, 1e-12, 10.0, 1e5, 1e9, 1e308, math.inf,
              -math.inf, math.nan)
EDGE_H_INTERNAL = (1e-6, 1e-9, 1e-12, 1e-300, 5e-324, 0.0, -1.0, 0.5, 10.0, math.nan)
UNKNOWN_VRS = (999, 2**31, 2**32 - 1)


class FuzzFailure(AssertionError):
    """An invariant did not hold; the message names it, the sequence's trace shows how."""


class Target:
    """The FMU under test: its library, GUID, resources URI and variables.

    Parameters
    ----------
    so_path : str
        The FMU's shared object (``binaries/linux64/ScaraSR800.so`` of an extracted FMU).
    guid : str
    resources : str
        ``file://`` URI of the extracted FMU's resources folder.
    variables : sequence of scara_cosim.model.parameters.Variable
        In value-reference order (bounds and causality come from here).
    n_indicators : int
        numberOfEventIndicators of the model description.
    """

    def __init__(self, so_path, guid, resources, variables, n_indicators):
        self.lib = F.Library(str(so_path))
        self.guid = guid.encode()
        self.resources = resources
        self.variables = tuple(variables)
        self.by_name = {v.name: v for v in self.variables}
        self.vr = {v.name: v.value_reference for v in self.variables}
        self.n_indicators = n_indicators


class Snapshot:
    """An fmi2FMUstate and what the oracle knows of it."""

    def __init__(self, ptr, owner, kind, state, time_, values, params, quality="valid"):
        self.ptr, self.owner, self.kind, self.state = ptr, owner, kind, state
        self.time, self.values, self.quality = time_, values, quality
        self.params = dict(params)


class Instance:
    """One FMU instance and the oracle's view of it (state, time, values set)."""

    def __init__(self, handle, kind, callbacks, target: Target):
        self.handle, self.kind, self.callbacks = handle, kind, callbacks
        self.target = target
        self.snapshots: list[Snapshot] = []
        self.blobs: list[tuple[bytes, Snapshot]] = []
        self.reset()

    def reset(self):
        """Forget everything but the snapshots: the instance is as instantiated."""
        self.state = INST
        self.time = 0.0
        self.stop_time = math.inf
        self.values = {v.name: v.start for v in self.target.variables if v.start is not None}
        self.indicators = None
        self.next_event = None


class Sequence:
    """One seeded sequence of FMI calls on fresh instances of ``target``.

    Parameters
    ----------
    target : Target
    seed : int
    call_limit : float
        Seconds one call may take.
    trace_fd : int, optional
        File descriptor that receives each call before it is made (for hang reports).
    """

    def __init__(self, target: Target, seed: int, call_limit: float = 1.0,
                 trace_fd: int | None = None):
        self.t = target
        self.lib = target.lib
        self.rng = random.Random(seed)
        self.seed = seed
        self.call_limit = call_limit
        self.trace_fd = trace_fd
        self.trace: list[str] = []
        self.stats: dict[str, int] = {}
        self.instances: list[Instance] = []

    # -- calling and checking -------------------------------------------------------------

    def note(self, key: str):
        self.stats[key] = self.stats.get(key, 0) + 1

    def enter_state(self, inst: Instance, state: str):
        """Move the oracle's view of ``inst`` to ``state``, counting Error entries and exits."""
        if state == ERR and inst.state != ERR:
            self.note("entered:Error")
        elif inst.state == ERR and state != ERR:
            self.note("left:Error")
        inst.state = state

    def fail(self, message: str):
        raise FuzzFailure(message)

    def expect(self, condition, message: str):
        if not condition:
            self.fail(message)

    def record(self, line: str):
        """Add ``line`` to the trace (and the trace file, for a hang report)."""
        self.trace.append(line)
        if self.trace_fd is not None:
            os.write(self.trace_fd, (line + "\n").encode())

    def call(self, inst: Instance | None, name: str, show: str, *args) -> int:
        """Make one FMI call; check its status, its duration and its log message."""
        who = (f"#{self.instances.index(inst)} [{inst.state}]" if inst in self.instances
               else "NULL")
        self.record(f"{who} {name}({show})")
        self.note("calls")
        log = inst.callbacks.messages if inst is not None else None
        before = len(log) if log is not None else 0
        start = time.perf_counter()
        status = getattr(self.lib, name)(inst.handle if inst else None, *args)
        elapsed = time.perf_counter() - start
        self.trace[-1] += f" -> {F.STATUS_NAMES[status] if 0 <= status < 6 else status}"
        if log is not None and len(log) > before and status >= F.DISCARD:
            self.trace[-1] += f"  | {log[-1][1][:160]}"
        self.note(f"{name}:{F.STATUS_NAMES[status] if 0 <= status < 6 else status}")
        self.expect(F.OK <= status <= F.FATAL,
                    f"{name} returned {status}, not an fmi2Status of a synchronous call")
        self.expect(elapsed <= self.call_limit,
                    f"{name}({show}) took {elapsed:.3f} s, over the {self.call_limit} s limit")
        if inst is not None and status == F.ERROR:
            self.enter_state(inst, ERR)   # FMI 2.0: the run cannot go on with this instance
        if log is not None and status >= F.DISCARD and inst.callbacks.logs:
            new = log[before:]
            self.expect(any(s >= F.DISCARD and text for s, text in new),
                        f"{name} returned {F.STATUS_NAMES[status]} without a log message")
        return status

    def judged(self, inst: Instance, name: str, show: str, problem: str | None, *args,
               accept=(F.OK,), refuse=(F.ERROR,)) -> tuple[int, str]:
        """Call and hold the status to the rules; return (status, verdict).

        ``problem`` names what is wrong with the arguments (None: they are valid); such a
        call must return one of ``refuse``. A valid call in a state that must accept it
        (verdict "required") must return one of ``accept``. Whatever the verdict, a call
        that returns fmi2Error leaves the instance in the Error state (see :meth:`call`).
        """
        verdict = CHAOS if inst.state == CHAOS else allowed(name, inst.kind, inst.state)
        status = self.call(inst, name, show, *args)
        if verdict == "refused" or (problem is not None and verdict != CHAOS):
            why = problem or f"in state {inst.state}"
            if inst.kind == "cs" and verdict == "refused" and name in ME_ONLY:
                why = "on a co-simulation instance"
            elif inst.kind == "me" and verdict == "refused" and name in CS_ONLY:
                why = "on a model-exchange instance"
            if verdict == "refused":
                refuse = (F.ERROR,)
            self.expect(status in refuse, f"{name}({show}) {why} must be refused with "
                                          f"{'/'.join(F.STATUS_NAMES[s] for s in refuse)}, "
                                          f"returned {F.STATUS_NAMES[status]}")
            verdict = "refused"
        elif verdict == "required":
            self.expect(status in accept, f"{name}({show}) is valid in state {inst.state}: "
                                          f"expected "
                                          f"{'/'.join(F.STATUS_NAMES[s] for s in accept)}, "
                                          f"returned {F.STATUS_NAMES[status]}")
        return status, verdict

    def read_reals(self, inst: Instance, names, why: str):
        """GetReal of ``names`` in a state where it must work; check they are finite."""
        vrs = [self.t.vr[n] for n in names]
        out = (c_double * len(vrs))()
        status = self.call(inst, "fmi2GetReal", f"{names}", F.uint_array(vrs), len(vrs), out)
        self.expect(status == F.OK, f"fmi2GetReal{tuple(names)} {why}: returned "
                                    f"{F.STATUS_NAMES[status]}")
        values = tuple(out)
        bad = {n: v for n, v in zip(names, values) if not math.isfinite(v)}
        self.expect(not bad, f"non-finite values {bad} {why}")
        return values

    # -- random arguments -----------------------------------------------------------------

    def pick(self, seq):
        return seq[self.rng.randrange(len(seq))]

    def chance(self, p: float) -> bool:
        return self.rng.random() < p

    def sensible_value(self, name: str) -> float:
        r, var = self.rng, self.t.by_name[name]
        if name in ("tau1", "tau2"):
            return r.uniform(-4.0, 4.0)
        if name in ("q1", "q2"):
            return r.uniform(-3.2, 3.2)
        if name in ("qd1", "qd2"):
            return self.pick((0.0, 0.0, r.uniform(-5.0, 5.0)))
        if name == "FP":
            return r.uniform(0.3, 3.0)
        if name == "t_perturb":
            return r.uniform(0.0, 0.05)
        if name == "friction_eps":
            return self.pick((0.0, 0.0, 0.0, 1e-3, 0.05))
        if name == "h_internal":
            return self.pick((1e-4, 1e-3, 2.5e-4, 1e-5))
        return (var.start or 0.0) * r.uniform(0.5, 1.5)

    def random_value(self, name: str) -> float:
        if self.chance(0.75):
            return self.sensible_value(name)
        if name == "h_internal":
            return self.pick(EDGE_H_INTERNAL)
        if name in ("tau1", "tau2"):
            return self.pick(EDGE_VALUES + (1e308, -1e308))
        return self.pick(EDGE_VALUES)

    def random_vrs(self, names=None, unknown=0.1):
        """1-3 value references, from ``names`` (default: all), sometimes unknown ones."""
        pool = names or [v.name for v in self.t.variables]
        vrs = []
        for _ in range(self.rng.randint(1, 3)):
            vrs.append(self.pick(UNKNOWN_VRS + (len(self.t.variables),)) if self.chance(unknown)
                       else self.t.vr[self.pick(pool)])
        return vrs

    def step_size(self) -> float:
        if self.chance(0.8):
            return 1e-3 if self.chance(0.5) else self.rng.uniform(1e-5, 0.05)
        return self.pick(EDGE_STEPS)
