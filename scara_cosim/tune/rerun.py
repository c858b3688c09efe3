"""The command line that reruns a tuning trial: ``scara-cosim run`` with the trial's controller, every gain at full precision and experiment 1's length, quoted for a shell."""

from __future__ import annotations

import shlex
from collections.abc import Mapping, Sequence

from ..study import experiment
from .spec import TuneSpec

__all__ = ["rerun_argv", "rerun_line"]


def _value(value) -> str:
    """One gain as ``run --gain`` reads it: a number, or ``a,b`` per joint; every digit
    kept (``repr``), so the rerun is the trial's run, not one near it."""
    if isinstance(value, (int, float)):
        return repr(float(value))
    return ",".join(repr(float(v)) for v in value)


def rerun_argv(spec: TuneSpec, key: str, gains: Mapping) -> list[str]:
    r"""The arguments after ``scara-cosim`` that rerun experiment 1 of ``key`` with the
    spec's fixed gains and ``gains`` on top (a trial's run, as tune.json's ``best``
    records it). The spec's torque limits (``tau``) are no option of ``run``: with them
    the rerun is the unclipped run (docs/tuning.md).

    Examples
    --------
    >>> from scara_cosim.tune import parse_tune_spec
    >>> spec = parse_tune_spec('name = "s"\ncontrollers = ["pd"]\nbudget = 2\nseed = 0\n'
    ...                        'quick = true\n[gains.pd.kp]\nlow = 1.0\nhigh = 9.0\n')
    >>> rerun_line(rerun_argv(spec, "pd", {"kp": 19.4449, "kv": [1.5, 2.0]}))
    'scara-cosim run --controller pd --t-end 13.0 --gain kp=19.4449 --gain kv=1.5,2.0'
    """
    controller = next(s for s in spec.controllers if s.key == key)
    argv = ["run", "--controller", controller.controller,
            "--t-end", repr(float(experiment(1, spec.quick).t_end))]
    for name, value in {**dict(controller.gains), **dict(gains)}.items():
        argv += ["--gain", f"{name}={_value(value)}"]
    return argv


def rerun_line(argv: Sequence[str]) -> str:
    """``argv`` as one line to paste into a POSIX shell (each word quoted by shlex)."""
    return shlex.join(["scara-cosim", *argv])
