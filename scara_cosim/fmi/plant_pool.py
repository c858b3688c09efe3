"""Model-exchange instances kept open between analyses: borrowed one at a time, re-initialised on every loan."""

from __future__ import annotations

import atexit
import contextlib
import threading
from collections.abc import Iterator, Sequence
from pathlib import Path

from scara_cosim.model import PlantParameters

from .build import resolve_fmu
from .model_exchange import ModelExchangePlant

__all__ = ["IDLE_PER_FMU", "model_exchange_plant", "close_idle_plants"]

#: Idle instances kept per FMU file: one per thread that linearises at the same time.
IDLE_PER_FMU = 8

# Resolved FMU path -> (its mtime, idle instances). A loan pops an instance, so no two
# threads ever hold the same one; the lock guards only the lists.
_IDLE: dict[str, tuple[float, list[ModelExchangePlant]]] = {}
_LOCK = threading.Lock()
_WATCHED: set[str] = set()  # paths whose idle instances are closed at exit


def _key(fmu: str | Path | None) -> tuple[str, float]:
    path = resolve_fmu(fmu).resolve()
    return str(path), path.stat().st_mtime


def _take(path: str, mtime: float) -> ModelExchangePlant | None:
    stale: list[ModelExchangePlant] = []
    with _LOCK:
        entry = _IDLE.get(path)
        if entry is not None and entry[0] != mtime:
            # The FMU was rebuilt: its old instances are of another library.
            stale, entry = entry[1], None
            del _IDLE[path]
        plant = entry[1].pop() if entry and entry[1] else None
    for old in stale:
        old.close()
    return plant


def _give_back(path: str, mtime: float, plant: ModelExchangePlant) -> None:
    with _LOCK:
        entry = _IDLE.setdefault(path, (mtime, []))
        kept = entry[0] == mtime and len(entry[1]) < IDLE_PER_FMU
        if kept:
            entry[1].append(plant)
        if path not in _WATCHED:
            _WATCHED.add(path)
            # Registered after the FMU's extraction, so it runs before its folder goes.
            atexit.register(close_idle_plants, path)
    if not kept:
        plant.close()


@contextlib.contextmanager
def model_exchange_plant(x0: Sequence[float], params: PlantParameters | None = None,
                         fmu: str | Path | None = None) -> Iterator[ModelExchangePlant]:
    """A model-exchange instance opened at x0, for the ``with`` block only.

    An idle instance of the same FMU file is reset and re-initialised
    (:meth:`ModelExchangePlant.restart`), which gives exactly the results of a new
    instance without loading the FMU's library again; a new one is made only when none
    is idle (the first loan, or several threads at once). After the block the instance
    goes back to the idle ones, unless the block raised: then the instance may be in
    the FMU's error state, so it is closed.

    Parameters
    ----------
    x0, params, fmu
        As :class:`ModelExchangePlant`.

    Raises
    ------
    PlantEvaluationError
        If the FMU rejects the parameters or the start state.
    """
    path, mtime = _key(fmu)
    plant = _take(path, mtime)
    if plant is None:
        plant = ModelExchangePlant(x0, params, path)
    else:
        try:
            plant.restart(x0, params)
        except BaseException:
            plant.close()
            raise
    try:
        yield plant
    except BaseException:
        plant.close()
        raise
    _give_back(path, mtime, plant)


def close_idle_plants(fmu: str | Path | None = None) -> int:
    """Close the idle instances of one FMU file (of every file when ``fmu`` is None).

    Returns
    -------
    int
        How many were closed.
    """
    with _LOCK:
        if fmu is None:
            entries = list(_IDLE.values())
            _IDLE.clear()
        else:
            entry = _IDLE.pop(str(Path(fmu).resolve()), None)
            entries = [] if entry is None else [entry]
    plants = [p for _, idle in entries for p in idle]
    for plant in plants:
        plant.close()
    return len(plants)
