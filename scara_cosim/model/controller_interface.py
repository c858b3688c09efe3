"""The variables a controller FMU may exchange with the master: what a Python controller sees, and the torques."""

from __future__ import annotations

from .parameters import INPUT_NAMES, OUTPUT_NAMES
from .trajectory import COLUMNS

__all__ = ["MEASURED_NAMES", "REFERENCE_NAMES", "CONTROLLER_INPUT_NAMES",
           "CONTROLLER_OUTPUT_NAMES"]

#: The plant's outputs as the controller measures them (q and qd after a sweep's sensor
#: noise; x and y as the plant computes them), in the order of a Python controller's ``y``.
MEASURED_NAMES = OUTPUT_NAMES
#: The reference at the same communication point, in the order of a Python controller's ``r``.
REFERENCE_NAMES = COLUMNS
#: Every input a controller FMU may declare; it may declare any subset of them.
CONTROLLER_INPUT_NAMES = MEASURED_NAMES + REFERENCE_NAMES
#: The outputs a controller FMU must declare: the plant's inputs.
CONTROLLER_OUTPUT_NAMES = INPUT_NAMES
