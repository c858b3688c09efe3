"""The pythonfmu slave of the exported reference FMU: the project's flower, its 12 reference columns at the FMU's time.

pythonfmu packs this file into the reference FMU of an exported SSP (``resources/``) and
imports it as a top-level module in the host's Python. Its outputs are the row of
:meth:`scara_cosim.model.FlowerTrajectory.reference_row` (nominal kinematics) at the
FMU's current time: the start time after initialisation, ``t + h`` after ``doStep(t, h)``.
So a fixed-step master that reads the outputs after each step passes the reference at
``t_k`` along with the plant's outputs at ``t_k``.

One row costs some 0.4 ms, most of a step of the whole loop, so after a step of size h
the rows are computed a block at a time on the grid ``k h`` (the project's own grid,
``np.arange(n + 1) * dt``), and the row of the time ``t_k`` is the block's row k (the
host's ``t_k`` is ``k h`` to a few ulps: libcosim's is ``k h_ns / 1e9``).
"""

from __future__ import annotations

import numpy as np
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real

from scara_cosim.model import FlowerTrajectory, nominal_parameters
from scara_cosim.model.controller_interface import REFERENCE_NAMES

__all__ = ["ScaraReference", "BLOCK_STEPS"]

#: Rows of the reference computed at once, on the grid of the current step size.
BLOCK_STEPS = 1000
#: Relative difference below which two step sizes, or a time and a grid point, are one.
_SAME_STEP = 1e-9


class ScaraReference(Fmi2Slave):
    """The flower's reference as an FMI 2.0 co-simulation slave with no inputs."""

    author = "scara-cosim"
    description = ("scara-cosim reference: the flower's joint and task-space references "
                   "(nominal kinematics) at the FMU's time")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0
        self._flower, self._params = FlowerTrajectory(), nominal_parameters()
        self._row = None  # the row at self.time, once computed
        self._step = 0.0  # the step size of the last doStep, 0 before the first
        self._block = (0.0, 0, np.empty((0, len(REFERENCE_NAMES))))  # (h, first k, rows)
        for i, name in enumerate(REFERENCE_NAMES):
            self.register_variable(Real(
                name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                getter=lambda i=i: self._current()[i]))

    def _current(self) -> list[float]:
        if self._row is None:
            self._row = self._grid_row()
            if self._row is None:  # before the first step, or a time off the grid
                self._row = self._flower.reference_row(self.time, self._params).tolist()
        return self._row

    def _grid_row(self) -> list[float] | None:
        """The row at the grid point ``k h`` the current time is, or None when off it."""
        h, (block_h, first, rows) = self._step, self._block
        if h <= 0.0:
            return None
        if abs(h - block_h) <= _SAME_STEP * block_h:
            # libcosim's h is a difference of two times, so it varies by a few ulps
            h = block_h
        k = round(self.time / h)
        if abs(k * h - self.time) > _SAME_STEP * h:
            return None
        if block_h != h or not first <= k < first + len(rows):
            grid = np.arange(k, k + BLOCK_STEPS) * h
            rows = self._flower.joint_references(grid, self._params).rows
            self._block = (h, k, rows)
            first = k
        return rows[k - first].tolist()

    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None):
        # pythonfmu 0.7 passes the stop time and tolerance too; 0.6 only the start
        self.time = float(start_time)
        self._row = None

    def do_step(self, current_time: float, step_size: float) -> bool:
        self.time = float(current_time) + step_size
        self._step = float(step_size)
        self._row = None
        return True
