"""The fuzzer's FMU-state calls: get, set, free, serialize and deserialize, with damaged bytes.

Serialized bytes are damaged in ways the FMU must notice (wrong size, foreign or random
bytes, a parameter set out of its range or to NaN in place) and in ways it may not
(random bit flips): a restore from those is allowed, but the oracle then stops
predicting the state (``CHAOS``) and only the no-crash, no-hang checks remain.
Parameters are found in the bytes without knowing the layout: the sequence sets them
to distinctive marker values, which appear in the bytes exactly where they are stored.
"""

from __future__ import annotations

import ctypes
import math
import struct
from ctypes import byref, c_size_t, c_void_p

from fmi_fuzz import fmi2_ctypes as F
from fmi_fuzz.rules import CT, EV, INIT, REQUIRED, SC, SF, TERM, value_problem
from fmi_fuzz.sequence import CHAOS, MARKERS, STATE_NAMES, Instance, Sequence, Snapshot

__all__ = ["get_state", "set_state", "free_state", "serialize", "deserialize", "free_all"]

_VALUE_STATES = (INIT, SC, SF, EV, CT, TERM)
_BAD_VALUES = {"FP": (0.0, -1.0, math.nan, math.inf, -0.0),
               "h_internal": (0.0, -1e-4, math.nan, math.inf, 1e-300, 5e-324),
               "t_perturb": (math.nan, math.inf, -math.inf)}


def _values(seq: Sequence, inst: Instance, why: str):
    if inst.state in _VALUE_STATES:
        return seq.read_reals(inst, STATE_NAMES, why)
    return None


def get_state(seq: Sequence, inst: Instance):
    if seq.chance(0.04):
        seq.judged(inst, "fmi2GetFMUstate", "NULL", "with a NULL FMUstate pointer", None)
        return
    reuse = inst.snapshots and seq.chance(0.2)
    old = seq.pick(inst.snapshots) if reuse else None
    ptr = c_void_p(old.ptr.value) if reuse else c_void_p()
    status, verdict = seq.judged(inst, "fmi2GetFMUstate", "reuse" if reuse else "new", None,
                                 byref(ptr))
    if status != F.OK or verdict == "refused":
        return
    seq.expect(bool(ptr.value), "fmi2GetFMUstate returned OK and a NULL state")
    if reuse:
        inst.snapshots.remove(old)
    values = _values(seq, inst, "after fmi2GetFMUstate") if verdict == "required" else None
    inst.snapshots.append(Snapshot(ptr, inst, inst.kind, inst.state, inst.time, values,
                                   inst.values))


def _choose_snapshot(seq: Sequence, inst: Instance, foreign) -> Snapshot | None:
    pool = list(inst.snapshots)
    if foreign and seq.chance(0.3):
        pool = list(foreign)
    return seq.pick(pool) if pool else None


def set_state(seq: Sequence, inst: Instance, foreign=()):
    snap = _choose_snapshot(seq, inst, foreign)
    if snap is None or seq.chance(0.05):
        _set_random_bytes(seq, inst)
        return
    problem = None
    if snap.kind != inst.kind:
        problem = f"with a state of a {snap.kind} instance into a {inst.kind} instance"
    elif snap.quality.startswith("damaged"):
        problem = f"with a state deserialized from {snap.quality}"
    may = inst.state in REQUIRED["fmi2SetFMUstate"]
    status, verdict = seq.judged(inst, "fmi2SetFMUstate",
                                 f"{snap.kind} state of t={snap.time!r} ({snap.quality})",
                                 problem, snap.ptr)
    if problem is not None and status == F.ERROR and may:
        seq.note("refused:foreign state" if snap.kind != inst.kind else "refused:damaged state")
    if status != F.OK or verdict == "refused" or problem is not None:
        return
    if snap.quality != "valid" or snap.state == CHAOS:
        seq.enter_state(inst, CHAOS)   # restored from altered bytes: the oracle cannot tell
        return
    _restored(seq, inst, snap)


def _restored(seq: Sequence, inst: Instance, snap: Snapshot):
    seq.enter_state(inst, snap.state)
    inst.time = snap.time
    inst.values = dict(snap.params)
    inst.indicators = inst.next_event = None
    if snap.values is not None and inst.state in _VALUE_STATES:
        now = seq.read_reals(inst, STATE_NAMES, "after fmi2SetFMUstate")
        seq.expect(now == snap.values, f"fmi2SetFMUstate gave back {now}, the state was "
                                       f"taken with {snap.values}")


def _set_random_bytes(seq: Sequence, inst: Instance):
    size = _state_size(seq, inst)
    if size is None:
        return
    junk = ctypes.create_string_buffer(bytes(seq.rng.randrange(256) for _ in range(size)), size)
    seq.judged(inst, "fmi2SetFMUstate", f"{size} random bytes", "with random bytes as a state",
               ctypes.cast(junk, c_void_p))


def _state_size(seq: Sequence, inst: Instance):
    if not inst.snapshots:
        return None
    size = c_size_t()
    status = seq.call(inst, "fmi2SerializedFMUstateSize", "", inst.snapshots[0].ptr,
                      byref(size))
    return size.value if status == F.OK and 0 < size.value < 1 << 20 else None


def free_state(seq: Sequence, inst: Instance):
    if seq.chance(0.05):
        seq.judged(inst, "fmi2FreeFMUstate", "NULL", "with a NULL FMUstate pointer", None)
        return
    if not inst.snapshots:
        empty = c_void_p()
        seq.call(inst, "fmi2FreeFMUstate", "*state=NULL", byref(empty))
        return
    snap = seq.pick(inst.snapshots)
    status, verdict = seq.judged(inst, "fmi2FreeFMUstate", f"state of t={snap.time!r}", None,
                                 byref(snap.ptr))
    if status == F.OK and verdict != "refused":
        seq.expect(not snap.ptr.value, "fmi2FreeFMUstate returned OK but left the pointer set")
        inst.snapshots.remove(snap)


def serialize(seq: Sequence, inst: Instance):
    if not inst.snapshots:
        return
    snap = seq.pick(inst.snapshots)
    size = c_size_t()
    null_size = seq.chance(0.04)
    status, verdict = seq.judged(inst, "fmi2SerializedFMUstateSize", "NULL" if null_size else "",
                                 "with a NULL size pointer" if null_size else None, snap.ptr,
                                 None if null_size else byref(size))
    if status != F.OK or verdict == "refused" or null_size:
        return
    n = size.value
    seq.expect(0 < n < 1 << 20, f"fmi2SerializedFMUstateSize gave {n} bytes")
    short = seq.chance(0.05)
    buf = ctypes.create_string_buffer(n)
    status, verdict = seq.judged(inst, "fmi2SerializeFMUstate", f"{n - short} bytes",
                                 "into a buffer one byte short" if short else None, snap.ptr,
                                 buf, n - short)
    if status == F.OK and verdict != "refused" and not short:
        inst.blobs.append((buf.raw, snap))


def _damage(seq: Sequence, blob: bytes):
    """Replace one marker parameter by an invalid value; None if the blob has no marker."""
    present = [name for name, mark in MARKERS.items() if struct.pack("=d", mark) in blob]
    if not present:
        return None
    name = seq.pick(present)
    var = seq.t.by_name[name]
    bad = [v for v in _BAD_VALUES[name] if value_problem(var, v)]
    value = seq.pick(bad)
    seq.note(f"damaged:{name}")
    return (blob.replace(struct.pack("=d", MARKERS[name]), struct.pack("=d", value)),
            f"damaged bytes ({name} = {value!r}: {value_problem(var, value)})")


def _mutate(seq: Sequence, blob: bytes):
    """(bytes, quality, problem): quality of what a deserialization may produce."""
    kind = seq.pick(("as is", "as is", "as is", "truncated", "empty", "random", "zeros",
                     "flipped", "extended"))
    if seq.chance(0.4):
        kind = "damaged"
    if kind == "damaged":
        damaged = _damage(seq, blob)
        if damaged is not None:
            return damaged[0], damaged[1], None
        kind = "flipped"
    if kind == "truncated":
        return blob[:seq.rng.randrange(len(blob))], "garbage", "from truncated bytes"
    if kind == "empty":
        return b"", "garbage", "from 0 bytes"
    if kind == "random":
        return bytes(seq.rng.randrange(256) for _ in blob), "garbage", "from random bytes"
    if kind == "zeros":
        return bytes(len(blob)), "garbage", "from zero bytes"
    if kind == "flipped":
        data = bytearray(blob)
        for _ in range(seq.rng.randint(1, 4)):
            data[seq.rng.randrange(len(data))] ^= 1 << seq.rng.randrange(8)
        return bytes(data), "unknown", None
    if kind == "extended":
        return blob + bytes(8), "unknown", None
    return blob, "valid", None


def deserialize(seq: Sequence, inst: Instance, foreign_blobs=()):
    pool = list(inst.blobs) + (list(foreign_blobs) if seq.chance(0.3) else [])
    if not pool:
        return
    blob, source = seq.pick(pool)
    data, quality, problem = _mutate(seq, blob)
    if quality == "valid" and source.quality != "valid":
        quality = source.quality
    null = seq.chance(0.03)
    if null:
        problem = "with a NULL FMUstate pointer"
    reuse = inst.snapshots and seq.chance(0.2) and not null
    target = seq.pick(inst.snapshots) if reuse else None
    ptr = c_void_p(target.ptr.value) if reuse else c_void_p()
    buf = ctypes.create_string_buffer(data, max(len(data), 1))
    accept = (F.OK,) if quality == "valid" and source.kind == inst.kind else (F.OK, F.ERROR)
    may = inst.state in REQUIRED["fmi2DeSerializeFMUstate"]
    status, verdict = seq.judged(inst, "fmi2DeSerializeFMUstate",
                                 f"{len(data)} bytes, {quality}", problem, buf, len(data),
                                 None if null else byref(ptr), accept=accept)
    if status == F.ERROR and may and problem is None and (
            quality.startswith("damaged") or source.kind != inst.kind):
        seq.note("refused:foreign state" if source.kind != inst.kind else "refused:damaged state")
    if status != F.OK or verdict == "refused" or problem is not None:
        return
    seq.expect(bool(ptr.value), "fmi2DeSerializeFMUstate returned OK and a NULL state")
    if reuse:
        inst.snapshots.remove(target)
    state = CHAOS if quality == "unknown" else source.state
    if quality.startswith("damaged"):
        seq.note("damaged state accepted by fmi2DeSerializeFMUstate")
    inst.snapshots.append(Snapshot(ptr, inst, source.kind, state, source.time,
                                   source.values if quality == "valid" else None,
                                   source.params, quality))


def free_all(lib, inst: Instance):
    """Free the instance's snapshots without checks (the end of a sequence)."""
    for snap in inst.snapshots:
        lib.fmi2FreeFMUstate(inst.handle, byref(snap.ptr))
    inst.snapshots.clear()
